"""Recordings: the MP4 of a run (frame count, size, content), the PNG picture, and that recording changes nothing."""

from __future__ import annotations

import math
from types import SimpleNamespace

import imageio.v2 as iio
import numpy as np
import pytest

from rna_bullet.planning.base import FREE, OCCUPIED, UNKNOWN, Decision, MovingObstacle
from rna_bullet.record import panel as panel_mod
from rna_bullet.record.panel import PATH, PlannerPanel
from rna_bullet.record.plot import STRIP, TRAJECTORY, PlotConfig, plot_run
from rna_bullet.record.video import CAPTION_HEIGHT, VideoConfig, VideoRecorder
from rna_bullet.sim.physics import Simulation
from rna_bullet.world import world_from_dict

FPS = 10.0
WIDTH, HEIGHT = 240, 192  # each panel's width, the frame's height


def small_world():
    """6 × 4 m, a wall to get around: a few seconds of driving."""
    return world_from_dict({
        "name": "record-test",
        "size": [6.0, 4.0],
        "cell": 0.5,
        "start": [0.75, 0.75],
        "goal": [5.25, 3.25],
        "time_limit": 6.0,
        "box": [{"center": [3.0, 1.25], "size": [0.5, 2.5]}],
    }, file="<test>")


def expected_frames(sim_time: float, fps: float) -> int:
    """Frames at t = k/fps for every k/fps within the run (the first at t = 0)."""
    return math.floor(sim_time * fps + 1e-9) + 1


def cell_center_pixel(i, j, shape, panel_w, panel_h):
    """Where the centre of cell (i, j) falls in a planner panel: the geometry documented in record/panel.py."""
    nx, ny = shape
    s = min(panel_w / nx, panel_h / ny)
    if s >= 1:
        s = math.floor(s)
    ox, oy = math.floor((panel_w - nx * s) / 2), math.floor((panel_h - ny * s) / 2)
    return math.floor(ox + (i + 0.5) * s), math.floor(oy + (ny - j - 0.5) * s)


def read_frames(path):
    """Every frame of a video file, decoded (iterated: the reader's length is unknown, inf, for a stream)."""
    reader = iio.get_reader(path)
    try:
        return [np.asarray(f) for f in reader.iter_data()]
    finally:
        reader.close()


class Spy:
    """An observer that remembers what each tick showed."""

    def __init__(self):
        self.ticks = []

    def on_tick(self, view):
        path = tuple(view.decision.path) if view.decision is not None else ()
        self.ticks.append((view.t, path, tuple(view.pose)))

    def on_end(self, view, result):
        self.end = (view.t, tuple(view.decision.path) if view.decision is not None else (), tuple(view.pose))


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory):
    from rna_bullet.runner import run

    world = small_world()
    out = tmp_path_factory.mktemp("rec") / "nested" / "run.mp4"
    spy = Spy()
    rec = VideoRecorder(out, world, VideoConfig(fps=FPS, width=WIDTH, height=HEIGHT, view="follow"))
    result = run(world, planner="rna", seed=0, observers=[spy, rec])
    return SimpleNamespace(world=world, out=out, spy=spy, rec=rec, result=result)


def test_mp4_frames_size_and_change(recorded_run):
    out, result = recorded_run.out, recorded_run.result
    assert result.status != "error", result.message
    assert out.exists() and not [p for p in out.parent.iterdir() if p != out]  # no temporary left behind
    reader = iio.get_reader(out)
    assert reader.get_meta_data()["fps"] == pytest.approx(FPS)
    reader.close()
    frames = read_frames(out)
    assert len(frames) == expected_frames(result.sim_time, FPS)
    assert all(f.shape == (HEIGHT, 2 * WIDTH, 3) for f in frames)
    first, last = frames[0].astype(int), frames[-1].astype(int)
    scene = np.s_[CAPTION_HEIGHT:, :WIDTH - 1]
    planner = np.s_[CAPTION_HEIGHT:, WIDTH:]
    assert np.abs(first[scene] - last[scene]).mean() > 2.0  # the camera followed the robot
    assert np.abs(first[planner] - last[planner]).mean() > 2.0  # the map grew, the robot moved
    diffs = [np.abs(frames[k].astype(int) - frames[k + 1].astype(int)).mean() for k in range(len(frames) - 1)]
    assert np.mean(np.asarray(diffs) > 0.05) > 0.5  # most consecutive frames differ


def _tick_of_frame(spy, k):
    """The tick frame k shows: the first at or after k / fps."""
    for t, path, pose in spy.ticks:
        if t >= k / FPS - 1e-9:
            return t, path, pose
    return spy.end


def test_mp4_planner_panel_shows_the_path(recorded_run):
    world, out, spy = recorded_run.world, recorded_run.out, recorded_run.spy
    frames = read_frames(out)
    shape = world.grid.shape
    pw, ph = WIDTH, HEIGHT - CAPTION_HEIGHT
    checked, hits = 0, 0
    for k in range(1, len(frames) - 1):
        _, path, pose = _tick_of_frame(spy, k)
        cells = [c for c in path[1:] if tuple(c) != world.goal_cell
                 and math.dist(world.grid.center(c), pose[:2]) > 0.4]  # the robot's disc and the goal's cross cover those
        for i, j in cells:
            x, y = cell_center_pixel(i, j, shape, pw, ph)
            px = frames[k][CAPTION_HEIGHT + y, WIDTH + x].astype(int)
            checked += 1
            hits += int(np.abs(px - np.asarray(PATH)).max() <= 60)  # H.264 is lossy: near the colour, not exact
    assert checked >= 10, "the run should plan paths with cells to check"
    assert hits / checked >= 0.9
    # and the path colour is not everywhere: cells two or more away from the path do not show it
    k = len(frames) // 2
    _, path, _ = _tick_of_frame(spy, k)
    far = [(i, j) for i in range(shape[0]) for j in range(shape[1])
           if min(max(abs(i - a), abs(j - b)) for a, b in path) >= 2] if path else []
    assert far
    off = [frames[k][CAPTION_HEIGHT + y, WIDTH + x].astype(int) for x, y in (cell_center_pixel(i, j, shape, pw, ph) for i, j in far)]
    assert np.mean([np.abs(px - np.asarray(PATH)).max() <= 60 for px in off]) < 0.02


def test_recording_does_not_change_the_trajectory(recorded_run):
    from rna_bullet.runner import run

    world, result = recorded_run.world, recorded_run.result
    plain = run(world, planner="rna", seed=0)
    assert len(result.trajectory) > 20
    assert plain.trajectory == result.trajectory
    assert plain.status == result.status and plain.decisions == result.decisions


def test_png_of_a_run(recorded_run, tmp_path):
    world, result = recorded_run.world, recorded_run.result
    target = tmp_path / "a" / "b" / "run.png"
    plot_run(world, result, target, PlotConfig(width=420, height=300))
    img = iio.imread(target)
    assert img.shape[:2] == (300, 420)
    assert not [p for p in target.parent.iterdir() if p != target]
    # the trajectory is drawn where it went: most samples land on trajectory-coloured pixels
    nx, ny = world.grid.shape
    mw, mh = 420, 300 - 2 * STRIP
    s = min(mw / nx, mh / ny)
    s = math.floor(s) if s >= 1 else s
    ox, oy = math.floor((mw - nx * s) / 2), math.floor((mh - ny * s) / 2)
    on = 0
    samples = result.trajectory[len(result.trajectory) // 4: 3 * len(result.trajectory) // 4]
    for _, x, y, _ in samples:
        col, row = math.floor(ox + x / world.cell * s), math.floor(STRIP + oy + (ny - y / world.cell) * s)
        on += int(np.abs(img[row, col, :3].astype(int) - np.asarray(TRAJECTORY)).max() <= 10)
    assert on / len(samples) >= 0.8
    # default height follows the field's aspect
    plot_run(world, result, tmp_path / "auto.png", PlotConfig(width=300))
    assert iio.imread(tmp_path / "auto.png").shape[:2] == (round(300 * world.size[1] / world.size[0]) + 2 * STRIP, 300)


# --------------------------------------------------------------------------- without the runner


@pytest.fixture()
def fake(tmp_path):
    """A Simulation of the small world and a view factory with a hand-made decision."""
    world = small_world()
    sim = Simulation(world)
    memory = np.full(world.grid.shape, FREE, dtype=np.uint8)
    memory[6, 0:5] = OCCUPIED
    memory[9:, :] = UNKNOWN
    path = ((1, 1), (2, 2), (3, 3), (4, 4), (5, 5), (6, 6))
    decision = Decision("move", (2, 2), path=path, subgoal=(6, 6), marked=np.array([[1, 4], [2, 5]]),
                        temporary_obstacles=((4, 1),))
    track = MovingObstacle(position=(4.25, 0.75), velocity=(0.0, 0.5), radius=0.3, t=0.0)

    def view(t, **kw):
        base = {"t": t, "sim": sim, "pose": sim.robot.pose(), "memory": memory, "tracks": (track,), "decision": decision,
                "trajectory": [(0.0, 0.75, 0.75, 0.0)], "planner": "rna", "status": "running"}
        return SimpleNamespace(**(base | kw))

    yield world, view, memory, decision
    sim.close()


def test_panel_draws_each_layer_where_the_geometry_says(fake):
    world, view, _, decision = fake
    pw, ph = 200, 160
    img = PlannerPanel(world, pw, ph).render(view(0.0))
    assert img.shape == (ph, pw, 3) and img.dtype == np.uint8
    shape = world.grid.shape

    def at(i, j):
        x, y = cell_center_pixel(i, j, shape, pw, ph)
        return tuple(int(v) for v in img[y, x])

    for c in decision.path[2:-1]:
        assert at(*c) == PATH
    assert at(6, 2) == panel_mod.OCCUPIED_C
    assert at(10, 1) == panel_mod.UNKNOWN_C
    assert at(8, 6) == panel_mod.FREE_C
    assert at(4, 1) == panel_mod.TEMPORARY
    marked = np.array(panel_mod.FREE_C) * (1 - panel_mod.MARKED_ALPHA) + np.array(panel_mod.MARKED) * panel_mod.MARKED_ALPHA
    assert np.abs(np.array(at(1, 4)) - marked).max() <= 1
    # the track's velocity arrow points up from (4.25, 0.75): 0.5 m ahead, cell (8, 2) shows the track colour
    assert (img == np.asarray(panel_mod.TRACK)).all(axis=2).sum() > 10


def test_frame_count_at_a_rate_that_does_not_divide_the_control_rate(fake, tmp_path):
    world, view, *_ = fake
    out = tmp_path / "seven.mp4"
    rec = VideoRecorder(out, world, VideoConfig(fps=7.0, width=64, height=48, threaded=False))  # the unthreaded writer too
    ticks = [k / 60 for k in range(1, 60 * 3 + 23)]  # 3.35 s of ticks at 60 Hz
    for t in ticks:
        rec.on_tick(view(t))
    rec.on_end(view(ticks[-1] + 1 / 240, status="timeout"), None)
    n = len(read_frames(out))
    assert n == expected_frames(ticks[-1] + 1 / 240, 7.0) == rec.stats["frames"]
    assert rec.stats["rendered"] <= n + 1  # one render per frame, plus the final state's


def test_interrupted_or_abandoned_recordings_leave_no_file(fake, tmp_path):
    world, view, *_ = fake
    out = tmp_path / "ctrl_c.mp4"
    rec = VideoRecorder(out, world, VideoConfig(width=64, height=48))
    for k in range(1, 30):
        rec.on_tick(view(k / 60))
    assert list(tmp_path.iterdir())  # streaming into a temporary file
    with pytest.raises(KeyboardInterrupt):
        try:
            raise KeyboardInterrupt
        finally:  # as runner.run calls on_end while Ctrl-C propagates
            rec.on_end(view(0.5), None)
    assert list(tmp_path.iterdir()) == []

    rec = VideoRecorder(tmp_path / "dropped.mp4", world, VideoConfig(width=64, height=48))
    rec.on_tick(view(0.2))
    rec.close()
    assert list(tmp_path.iterdir()) == []

    rec = VideoRecorder(tmp_path / "broken.mp4", world, VideoConfig(width=64, height=48))
    rec.on_tick(view(0.2))

    def boom(view):
        raise RuntimeError("drawing failed")

    rec.panel.render = boom  # drawing fails mid-run
    with pytest.raises(RuntimeError):
        rec.on_tick(view(0.4))
    assert list(tmp_path.iterdir()) == []


def test_video_config_is_validated():
    for bad in ({"width": 321}, {"height": 10}, {"fps": 0}, {"view": "top"}):
        with pytest.raises(ValueError):
            VideoConfig(**bad)
