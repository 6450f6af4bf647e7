"""Recordings and pictures: the MP4 of a run (frames, size, text, legends, heading, camera), the --plot picture
(PNG / SVG / PDF, the trajectory where the robot went, contacts), summary.png, and that recording changes nothing."""

from __future__ import annotations

import dataclasses
import math
import re
import xml.etree.ElementTree as ET
from types import SimpleNamespace

import imageio.v2 as iio
import matplotlib.text
import numpy as np
import pytest
from matplotlib.colors import to_rgb
from PIL import Image

from rna_bullet.planning.base import FREE, OCCUPIED, UNKNOWN, Decision, MovingObstacle
from rna_bullet.record import draw
from rna_bullet.record import panel as panel_mod
from rna_bullet.record.figures import DPI, figure_rgb
from rna_bullet.record.panel import PATH, SCALE_C, PlannerPanel
from rna_bullet.record.plot import CONTACT_C, GOAL_SIZE, MOVER_C, ROBOT_C, PlotConfig, plot_run, run_figure
from rna_bullet.record.summary import SIZE, STATUS_COLOURS, planner_colours, summary_figure, write_summary_png
from rna_bullet.record.topview import GOAL_MARKER, START_MARKER, TopView
from rna_bullet.record.video import (
    HEADING_ARROW,
    MIN_ROBOT_PX,
    SCENE_LEGEND,
    SceneCamera,
    VideoConfig,
    VideoRecorder,
    ground_pixels,
    resolve_view,
)
from rna_bullet.sim.camera import SimScene
from rna_bullet.sim.physics import Simulation
from rna_bullet.world import load_world, resolve_world_path, world_from_dict

FPS = 10.0
WIDTH, HEIGHT = 400, 320  # each panel's width, the frame's height


def small_world(**extra):
    """6 × 4 m, a wall to get around: a few seconds of driving."""
    return world_from_dict({
        "name": "record-test",
        "size": [6.0, 4.0],
        "cell": 0.5,
        "start": [0.75, 0.75],
        "goal": [5.25, 3.25],
        "time_limit": 6.0,
        "box": [{"center": [3.0, 1.25], "size": [0.5, 2.5]}],
        **extra,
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


def near(img, colour, tol):
    """Mask of the pixels within ``tol`` (per channel) of ``colour``."""
    return (np.abs(img[..., :3].astype(int) - np.asarray(colour)[:3]).max(axis=-1) <= tol)


def robot_blue(img):
    """Pixels of the robot's blue body in a TinyRenderer image (lit and shaded: a range, not one colour)."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (b > 120) & (b - r > 70) & (b - g > 30)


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
    from rna_bullet.episode import run

    world = small_world()
    out = tmp_path_factory.mktemp("rec") / "nested" / "run.mp4"
    spy = Spy()
    config = VideoConfig(fps=FPS, width=WIDTH, height=HEIGHT, view="follow", text_size=15, legend=True)  # the default's text
    rec = VideoRecorder(out, world, config)
    result = run(world, planner="rna", seed=0, observers=[spy, rec])
    return SimpleNamespace(world=world, out=out, spy=spy, rec=rec, result=result, layout=config.layout, frames=read_frames(out))


def test_mp4_frames_size_and_change(recorded_run):
    out, result, frames, lay = recorded_run.out, recorded_run.result, recorded_run.frames, recorded_run.layout
    assert result.status != "error", result.message
    assert out.exists() and not [p for p in out.parent.iterdir() if p != out]  # no temporary left behind
    reader = iio.get_reader(out)
    assert reader.get_meta_data()["fps"] == pytest.approx(FPS)
    reader.close()
    assert len(frames) == expected_frames(result.sim_time, FPS)
    assert all(f.shape == (HEIGHT, 2 * WIDTH, 3) for f in frames)
    first, last = frames[0].astype(int), frames[-1].astype(int)
    scene = np.s_[lay.panel_top:lay.legend_top, :WIDTH - 1]
    planner = np.s_[lay.panel_top:lay.legend_top, WIDTH:]
    assert np.abs(first[scene] - last[scene]).mean() > 2.0  # the camera followed the robot
    assert np.abs(first[planner] - last[planner]).mean() > 2.0  # the map grew, the robot moved
    diffs = [np.abs(frames[k].astype(int) - frames[k + 1].astype(int)).mean() for k in range(len(frames) - 1)]
    assert np.mean(np.asarray(diffs) > 0.05) > 0.5  # most consecutive frames differ


def test_the_default_frame_is_at_least_1280_by_480_with_room_for_the_panels():
    config = VideoConfig()
    w, h = config.frame_size
    assert w >= 1280 and h >= 480
    lay = config.layout
    assert config.text_px == 15 and lay.legend > 0  # readable text, and room for the legends
    assert lay.caption + lay.panel + lay.legend == h and lay.panel >= 0.75 * h  # the legends and caption leave the pictures most room
    small = VideoConfig(width=96, height=64)  # a thumbnail: smaller text, no legends, the pictures keep most of the frame
    assert small.text_px < config.text_px and small.layout.legend == 0 and small.layout.panel >= 0.6 * 64


def _tick_of_frame(spy, k):
    """The tick frame k shows: the first at or after k / fps."""
    for t, path, pose in spy.ticks:
        if t >= k / FPS - 1e-9:
            return t, path, pose
    return spy.end


def test_mp4_planner_panel_shows_the_path(recorded_run):
    world, spy, frames, lay = recorded_run.world, recorded_run.spy, recorded_run.frames, recorded_run.layout
    shape = world.grid.shape
    pw, ph, top = WIDTH, lay.panel, lay.panel_top
    checked, hits = 0, 0
    for k in range(1, len(frames) - 1):
        _, path, pose = _tick_of_frame(spy, k)
        cells = [c for c in path[1:] if tuple(c) != world.goal_cell
                 and math.dist(world.grid.center(c), pose[:2]) > 0.4]  # the robot's disc and the goal's cross cover those
        for i, j in cells:
            x, y = cell_center_pixel(i, j, shape, pw, ph)
            px = frames[k][top + y, WIDTH + x].astype(int)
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
    off = [frames[k][top + y, WIDTH + x].astype(int) for x, y in (cell_center_pixel(i, j, shape, pw, ph) for i, j in far)]
    assert np.mean([np.abs(px - np.asarray(PATH)).max() <= 60 for px in off]) < 0.02


def test_mp4_has_a_legend_strip_naming_the_planner_panels_colours(recorded_run):
    frames, lay = recorded_run.frames, recorded_run.layout
    assert lay.legend > 0
    strip = panel_mod.legend(WIDTH)  # drawn once, copied into every frame
    for kind, colour, label in panel_mod.LEGEND:
        assert near(strip, colour, 0).any(), label  # every colour of the panel has its sample
    assert near(strip, (240, 240, 240), 0).sum() > 500  # and its labels
    for f in (frames[1], frames[-1]):
        shown = f[lay.legend_top:, WIDTH:].astype(int)
        assert np.abs(shown - strip.astype(int)).mean() < 6.0  # the same strip, within H.264's loss
    for kind, colour, label in panel_mod.LEGEND:
        if kind == "cell":
            assert near(frames[-1][lay.legend_top:, WIDTH:], colour, 40).sum() >= 20, label


def test_caption_text_is_readable_and_has_descenders(recorded_run):
    frames, lay = recorded_run.frames, recorded_run.layout
    caption = frames[len(frames) // 2][:lay.caption].astype(int)
    lit = caption.min(axis=2) > 150  # light text on the dark strip
    rows = np.flatnonzero(lit.any(axis=1))
    assert rows.size and rows.max() - rows.min() + 1 >= 13  # capitals to descenders: well above the old 7-pixel font
    assert lit[:, :WIDTH].sum() > 300 and lit[:, WIDTH:].sum() > 300  # text over both panels
    # letters with descenders reach below the baseline that letters without them stand on
    ascent = draw.font().getmetrics()[0]
    assert draw.text_mask("gyp")[ascent + 1:].sum() > 5 * draw.text_mask("aeo")[ascent + 1:].sum() + 5


def test_mp4_marks_the_goal_in_the_3d_panel_and_has_a_scale_bar_on_the_map(recorded_run):
    frames, lay, rec = recorded_run.frames, recorded_run.layout, recorded_run.rec
    scene = frames[-1][lay.panel_top:lay.legend_top, :WIDTH - 1]  # the end: the camera follows the robot onto the goal
    assert near(scene, GOAL_MARKER, 40).sum() >= 30  # the goal's disc around the robot (nothing else in the scene is purple)
    bar = rec.panel.scale_bar
    for f in (frames[0], frames[-1]):
        shown = f[lay.panel_top + bar.y0:lay.panel_top + bar.y1, WIDTH + bar.x0:WIDTH + bar.x1]
        assert near(shown, SCALE_C, 40).mean() > 0.9  # the bar, in every frame, within H.264's loss


def test_recording_does_not_change_the_trajectory(recorded_run):
    from rna_bullet.episode import run

    world, result = recorded_run.world, recorded_run.result
    plain = run(world, planner="rna", seed=0)
    assert len(result.trajectory) > 20
    assert plain.trajectory == result.trajectory
    assert plain.status == result.status and plain.decisions == result.decisions


# --------------------------------------------------------------------------- the --plot picture


def _to_px(fig, points):
    """Metres → (column, row) pixels of the drawn figure's map axes (rows from the top)."""
    ax = fig.axes[0]
    xy = ax.transData.transform(np.asarray(points, dtype=float).reshape(-1, 2))
    return np.column_stack([xy[:, 0], fig.bbox.height - xy[:, 1]])


def test_plot_png_has_its_size_and_the_trajectory_where_the_robot_went(recorded_run, tmp_path):
    world, result = recorded_run.world, recorded_run.result
    config = PlotConfig(width=700, height=520)
    target = tmp_path / "a" / "b" / "run.png"
    assert plot_run(world, result, target, config) == target
    with Image.open(target) as im:
        assert im.format == "PNG" and im.size == (700, 520)
    img = iio.imread(target)
    assert not [p for p in target.parent.iterdir() if p != target]  # no temporary left behind
    fig = run_figure(world, result, config)
    assert np.array_equal(figure_rgb(fig), img[..., :3])  # the file is that figure, drawn the same way each time
    lc = fig.axes[0].collections[[c.get_label() for c in fig.axes[0].collections].index("trajectory")]
    samples = np.asarray(result.trajectory[len(result.trajectory) // 4: 3 * len(result.trajectory) // 4])
    px = np.floor(_to_px(fig, samples[:, 1:3])).astype(int)
    want = np.asarray([lc.cmap(lc.norm(t))[:3] for t in samples[:, 0]]) * 255
    got = img[px[:, 1], px[:, 0], :3].astype(int)
    assert np.mean(np.abs(got - want).max(axis=1) <= 40) >= 0.8  # the colour of its moment, where the robot was
    # and not where it was not: points a metre or more from the trajectory show none of the trajectory's colours
    gx, gy = np.meshgrid(np.linspace(0.3, world.size[0] - 0.3, 25), np.linspace(0.3, world.size[1] - 0.3, 17))
    grid = np.column_stack([gx.ravel(), gy.ravel()])
    traj = np.asarray([s[1:3] for s in result.trajectory])
    far = grid[np.min(np.linalg.norm(grid[:, None] - traj[None], axis=2), axis=1) >= 1.0]
    assert len(far) > 20
    fp = np.floor(_to_px(fig, far)).astype(int)
    palette = np.asarray([lc.cmap(v)[:3] for v in np.linspace(0, 1, 64)]) * 255
    pix = img[fp[:, 1], fp[:, 0], :3].astype(int)
    assert np.mean(np.abs(pix[:, None] - palette[None]).max(axis=2).min(axis=1) <= 25) < 0.05
    # a small picture is the same one scaled down, at exactly the size asked for
    plot_run(world, result, tmp_path / "small.png", PlotConfig(width=200))
    with Image.open(tmp_path / "small.png") as im:
        assert im.size == PlotConfig(width=200).size_for(world) and im.size[0] == 200
    # default height follows the field's aspect
    assert PlotConfig(width=600).size_for(world)[1] > PlotConfig(width=600).size_for(small_world(size=[6.0, 2.0], goal=[5.25, 1.25], box=[]))[1]


def test_plot_marks_a_contact_and_the_mover_where_it_was_at_that_moment(recorded_run, tmp_path):
    world = small_world(mover=[{"radius": 0.35, "path": [[4.5, 0.6], [4.5, 3.4]], "speed": 0.5}])
    base = recorded_run.result
    t = base.trajectory[len(base.trajectory) // 2][0]
    mx, my = world.movers[0].position(t)
    contact = {"t": t, "body": "mover[0]", "position": [mx - 0.35, my]}  # on the mover's rim, toward -x
    result = dataclasses.replace(base, status="collision", collisions=(contact,))
    config = PlotConfig(width=800, height=600)
    plot_run(world, result, tmp_path / "hit.png", config)
    img = iio.imread(tmp_path / "hit.png")
    fig = run_figure(world, result, config)
    figure_rgb(fig)
    (cx, cy), (dx, dy), (ex, ey) = _to_px(fig, [contact["position"], (mx + 0.15, my - 0.15), (mx + 0.15, my + 1.2)]).astype(int)
    assert near(img[cy - 2:cy + 3, cx - 2:cx + 3], np.asarray(to_rgb(CONTACT_C)) * 255, 30).any()  # the contact's cross
    red = np.asarray(to_rgb(MOVER_C)) * 255
    assert np.abs(img[dy, dx, :3].astype(int) - red).max() <= 60  # the mover's disc at the moment of contact ...
    assert np.abs(img[ey, ex, :3].astype(int) - red).max() > 60  # ... not the faint band of its swept path elsewhere
    # without the contact, neither is drawn
    plot_run(world, base, tmp_path / "clear.png", config)
    clear = iio.imread(tmp_path / "clear.png")
    assert np.abs(clear[dy, dx, :3].astype(int) - red).max() > 60


def _by_gid(fig, gid):
    """The one artist of the figure with this gid."""
    found = fig.findobj(lambda a: a.get_gid() == gid)
    assert len(found) == 1, (gid, found)
    return found[0]


def test_plot_draws_each_mover_where_it_was_when_the_robot_passed_it(recorded_run):
    world = small_world(mover=[{"radius": 0.3, "path": [[1.0, 3.5], [5.0, 3.5]], "speed": 0.6},
                               {"radius": 0.25, "path": [[5.5, 0.5], [5.5, 3.5]], "speed": 0.3, "phase": 1.0}])
    result = recorded_run.result  # the trajectory of the world without movers: the picture only reads it
    traj = np.asarray(result.trajectory)
    fig = run_figure(world, result, PlotConfig(width=800, height=600))
    for k, mover in enumerate(world.movers):
        gaps = [math.dist(s[1:3], mover.position(s[0])) for s in traj]
        t = traj[int(np.argmin(gaps)), 0]  # the sample at which the robot was nearest to the mover's true centre
        assert math.dist(mover.position(t), mover.position(0.0)) > mover.radius  # not where it stood at t = 0
        disc = _by_gid(fig, f"mover[{k}]-passed")
        assert disc.center == pytest.approx(mover.position(t)) and disc.radius == mover.radius
        labels = [a.get_text() for a in fig.axes[0].texts]
        assert f"mover[{k}] at t = {t:.2f} s" in labels
    assert sum(re.fullmatch(r"\d+\.\d(, \d+\.\d)* s", a.get_text()) is not None for a in fig.axes[0].texts) >= 4  # faint, timed


@pytest.mark.parametrize("size", [(6.0, 4.0), (60.0, 40.0)])  # the robot 40 pixels across, and 4
def test_plot_final_heading_arrow_shows_over_the_goal_star(recorded_run, size):
    sx, sy = size
    world = small_world(size=[sx, sy], goal=[sx - 0.75, sy - 0.75], box=[])
    gx, gy = world.grid.center(world.goal_cell)
    yaw = 30.0
    end = (recorded_run.result.trajectory[-1][0], gx, gy, yaw)  # the robot stopped right on the goal's centre
    result = dataclasses.replace(recorded_run.result, trajectory=(*recorded_run.result.trajectory[:-1], end))
    fig = run_figure(world, result, PlotConfig(width=1000))
    img = figure_rgb(fig)
    star, arrow = _by_gid(fig, "goal"), _by_gid(fig, "final-heading")
    assert arrow.get_zorder() > star.get_zorder()
    (cx, cy), = _to_px(fig, [(gx, gy)])
    star_px = math.sqrt(GOAL_SIZE) / 2 * fig.dpi / 72  # the star's radius in pixels
    d = np.array([math.cos(math.radians(yaw)), -math.sin(math.radians(yaw))])  # rows grow downward
    beyond = [img[int(cy + d[1] * r), int(cx + d[0] * r)] for r in np.arange(star_px + 2, star_px + 12)]
    navy = np.asarray(to_rgb(ROBOT_C)) * 255
    assert sum(np.abs(px.astype(int) - navy).max() <= 40 for px in beyond) >= 4  # the arrow reaches out past the star


@pytest.mark.parametrize("suffix", [".svg", ".pdf"])
def test_plot_vector_output_when_the_file_name_asks(recorded_run, tmp_path, suffix):
    world, result = recorded_run.world, recorded_run.result
    config = PlotConfig(width=1200, height=800)
    target = tmp_path / f"run{suffix}"
    plot_run(world, result, target, config)
    data = target.read_bytes()
    points = (1200 * 72 / DPI, 800 * 72 / DPI)
    if suffix == ".svg":
        root = ET.fromstring(data)
        assert root.tag.endswith("svg")
        assert (float(root.get("width").removesuffix("pt")), float(root.get("height").removesuffix("pt"))) == pytest.approx(points)
        assert len(root.findall(".//{http://www.w3.org/2000/svg}path")) > 50  # drawn as vectors, not one embedded picture
    else:
        assert data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF")
        box = re.findall(rb"/MediaBox \[\s*0 0 ([\d.]+) ([\d.]+)\s*\]", data)
        assert len(box) == 1 and tuple(map(float, box[0])) == pytest.approx(points)  # one page of that size
    plot_run(world, result, tmp_path / f"again{suffix}", config)
    assert (tmp_path / f"again{suffix}").read_bytes() == data  # same run, same file (no date in it)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([f"run{suffix}", f"again{suffix}"])


def test_plot_refuses_other_formats_and_leaves_no_file_when_drawing_fails(recorded_run, tmp_path, monkeypatch):
    world, result = recorded_run.world, recorded_run.result
    with pytest.raises(ValueError, match=r"\.png"):
        plot_run(world, result, tmp_path / "run.jpg")
    from PIL import Image as PILImage

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(PILImage.Image, "save", boom)
    with pytest.raises(OSError):
        plot_run(world, result, tmp_path / "run.png", PlotConfig(width=400))
    assert list(tmp_path.iterdir()) == []


def test_cli_plot_takes_png_svg_pdf_and_refuses_the_rest(tmp_path, capsys):
    from rna_bullet.cli import main

    world = tmp_path / "w.toml"
    world.write_text('name = "tiny"\nsize = [4.0, 3.0]\ncell = 0.5\nstart = [0.75, 0.75]\ngoal = [3.25, 2.25]\ntime_limit = 8.0\n')
    assert main(["run", str(world), "--plot", str(tmp_path / "p.jpg"), "--quiet"]) == 2
    assert ".png or .svg or .pdf" in capsys.readouterr().err
    assert main(["run", str(world), "--plot", str(tmp_path / "p.svg"), "--quiet"]) == 0
    assert ET.parse(tmp_path / "p.svg").getroot().tag.endswith("svg")


# --------------------------------------------------------------------------- summary.png


FAST_MS = [0.05 * 1.5 ** k for k in range(6)]  # 0.05 to 0.38 ms


def _rows():
    """results.csv rows for two planners on two categories, by hand."""
    rows = []

    def row(planner, status, category, ratio, ms, seed):
        arrived = status == "arrived"
        return {"world": f"{category}_w", "category": category, "planner": planner, "seed": seed, "mode": "grid", "status": status,
                "length_ratio": ratio if arrived else None, "time_ratio": 1.5 * ratio if arrived else None,
                "planning_ms_p50": ms, "planning_ms_p95": 2 * ms}

    for k, ms in enumerate(FAST_MS):  # "fast": 6 arrived, 2 collisions
        rows.append(row("fast", "arrived", "maze" if k % 2 else "open", 1.05 + 0.02 * k, ms, k))
    rows += [row("fast", "collision", "open", None, 0.1, 6), row("fast", "collision", "maze", None, 0.3, 7)]
    for k in range(4):  # "slow": 2 arrived, 1 timeout, 1 unreachable; 20–50 ms
        status = ("arrived", "arrived", "timeout", "unreachable")[k]
        rows.append(row("slow", status, "maze" if k % 2 else "open", 1.3 + 0.1 * k, 20.0 + 10 * k, k))
    return rows


def test_summary_png_shows_outcomes_in_proportion_and_planning_time_on_a_log_scale(tmp_path):
    rows = _rows()
    target = tmp_path / "summary.png"
    write_summary_png(rows, ["fast", "slow"], target)
    with Image.open(target) as im:
        assert im.format == "PNG" and im.size == SIZE
    img = iio.imread(target)[..., :3]
    fig = summary_figure(rows, ["fast", "slow"])
    assert np.array_equal(figure_rgb(fig), img)
    outcome, planning = fig.axes[0], fig.axes[1]

    def bar_pixels(status):
        """Pixels of an outcome's colour inside the outcome chart."""
        b = outcome.get_window_extent()
        x0, x1, y0, y1 = int(b.x0), int(b.x1), int(SIZE[1] - b.y1), int(SIZE[1] - b.y0)
        return near(img[y0:y1, x0:x1], np.asarray(to_rgb(STATUS_COLOURS[status])) * 255, 2).sum()

    arrived, collision, timeout = bar_pixels("arrived"), bar_pixels("collision"), bar_pixels("timeout")
    assert collision > 0 and timeout > 0
    assert arrived / collision == pytest.approx(8 / 2, rel=0.15)  # 8 arrived runs, 2 collisions: bar lengths in proportion
    assert collision / timeout == pytest.approx(2 / 1, rel=0.15)
    # log scale: the fast planner's box (about 0.1 to 0.25 ms) is tall, not squashed flat below the slow one's 20 to 50 ms
    q1, q3 = np.percentile(FAST_MS + [0.1, 0.3], [25, 75])
    (_, ya), (_, yb) = planning.transData.transform([(0, q1), (0, q3)])
    assert abs(yb - ya) > 0.1 * planning.get_window_extent().height  # linear up to 50 ms, it would be 0.3 % of it
    colour = planner_colours(["fast", "slow"])["fast"]
    face = np.round(255 * (np.asarray(colour[:3]) * 0.35 + 0.65)).astype(int)  # the box's face: 35 % over white
    col = int(planning.transData.transform((0, 0.2))[0])
    assert near(img[:, col - 3:col + 4], face, 3).sum() > 7 * 20  # and it is drawn: a column of the box's colour
    captions = " ".join(t.get_text() for t in fig.findobj(matplotlib.text.Text))
    assert "whiskers" in captions and "median" in captions


def _drawn_tick_labels(ax_axis, minor: bool):
    """The non-empty tick labels of an axis as drawn (the figure must have been drawn)."""
    return [t.get_text() for t in ax_axis.get_ticklabels(minor=minor) if t.get_text()]


def test_summary_counts_runs_in_whole_numbers_and_labels_log_ticks_as_plain_numbers():
    few = [r for r in _rows() if r["seed"] < 1]  # one or two runs per planner: matplotlib would tick 0, 0.25, ... 2
    for k, r in enumerate(few):
        r["planning_ms_p50"] = 2.0 + 0.4 * k  # within one decade: matplotlib labels minor ticks ("2×10⁰", "3×10⁰")
    for rows, minor_labels in ((few, True), (_rows(), False)):
        fig = summary_figure(rows, ["fast", "slow"])
        figure_rgb(fig)
        outcome, planning = fig.axes[0], fig.axes[1]
        ticks = [v for v in outcome.get_xticks() if outcome.get_xlim()[0] <= v <= outcome.get_xlim()[1]]
        assert len(ticks) >= 2 and all(float(v).is_integer() for v in ticks), ticks
        labels = _drawn_tick_labels(planning.yaxis, False) + _drawn_tick_labels(planning.yaxis, True)
        assert labels and not any(c in label for label in labels for c in "×^$\\{"), labels
        assert all(float(label) > 0 for label in labels)  # plain numbers: "0.1", "1", "10", "2", "3"
        assert bool(_drawn_tick_labels(planning.yaxis, True)) == minor_labels


def test_summary_legend_and_caption_have_room_of_their_own():
    fig = summary_figure(_rows(), ["fast", "slow"])
    figure_rgb(fig)
    renderer = fig.canvas.get_renderer()
    legend = next(a for a in fig.axes if a.get_legend() is not None and a.get_legend().get_title().get_text() == "planners")
    key = legend.get_legend().get_window_extent(renderer)
    caption = _by_gid(fig, "caption").get_window_extent(renderer)
    charts = min(ax.get_tightbbox(renderer).y0 for ax in fig.axes[:4])
    assert caption.y0 >= 0 and caption.y1 + 4 <= key.y0 and key.y1 + 4 <= charts  # stacked, apart, nothing cut off


def test_summary_keeps_a_planner_without_arrivals_in_the_ratio_charts():
    rows = _rows() + [{**r, "planner": "stuck", "status": "timeout", "length_ratio": None, "time_ratio": None}
                      for r in _rows() if r["planner"] == "slow"]
    rows = [r for r in rows if not (r["planner"] == "slow" and r["category"] == "maze")]  # "slow" ran no maze
    fig = summary_figure(rows, ["fast", "stuck", "slow"])
    for ax in fig.axes[2:4]:
        ticks = [t.get_text().split()[0] for t in ax.get_xticklabels()]
        assert ticks == ["maze", "open"]
        width = 0.8 / 3
        for cat, ci in (("maze", 0), ("open", 1)):
            found = [t for t in ax.texts if t.get_gid() == f"empty-slot:stuck:{cat}"]
            assert len(found) == 1 and found[0].get_text() == "no arrivals"
            assert found[0].get_position()[0] == pytest.approx(ci - 0.4 + width * 1.5)  # its own slot, the middle one
        assert [t.get_text() for t in ax.texts if t.get_gid() == "empty-slot:slow:maze"] == ["no runs"]
        assert not [t for t in ax.texts if str(t.get_gid()).startswith("empty-slot:fast")]  # boxes need no note


def test_summary_png_of_no_runs_is_still_a_picture(tmp_path):
    write_summary_png([], ["rna"], tmp_path / "s.png")
    with Image.open(tmp_path / "s.png") as im:
        assert im.size == SIZE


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
        base = {"t": t, "scene": SimScene(sim.client), "world": world, "robot_radius": sim.robot.geometry.footprint_radius,
                "pose": sim.robot.pose(), "memory": memory, "tracks": (track,), "decision": decision,
                "trajectory": [(0.0, 0.75, 0.75, 0.0)], "planner": "rna", "status": "running", "mode": "physics"}
        return SimpleNamespace(**(base | kw))

    yield world, view, memory, decision, sim
    sim.close()


def test_panel_draws_each_layer_where_the_geometry_says(fake):
    world, view, _, decision, _ = fake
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
    assert at(9, 4) == panel_mod.UNKNOWN_C  # (the bottom right corner holds the scale bar)
    assert at(8, 6) == panel_mod.FREE_C
    assert at(4, 1) == panel_mod.TEMPORARY
    marked = np.array(panel_mod.FREE_C) * (1 - panel_mod.MARKED_ALPHA) + np.array(panel_mod.MARKED) * panel_mod.MARKED_ALPHA
    assert np.abs(np.array(at(1, 4)) - marked).max() <= 1
    # the track's velocity arrow points up from (4.25, 0.75): 0.5 m ahead, cell (8, 2) shows the track colour
    assert (img == np.asarray(panel_mod.TRACK)).all(axis=2).sum() > 10
    # goal, movers and predicted collisions are told apart by colour
    assert len({panel_mod.GOAL, panel_mod.TRACK, panel_mod.PREDICTED, panel_mod.PATH, panel_mod.TRAJECTORY}) == 5


@pytest.mark.parametrize("yaw_deg", [0.0, 90.0, 200.0, -45.0])
def test_panel_robot_shows_its_heading(fake, yaw_deg):
    world, view, *_ = fake
    pw, ph = 240, 160
    x, y = 2.0, 2.5
    img = PlannerPanel(world, pw, ph).render(view(0.0, pose=(x, y, math.radians(yaw_deg)), tracks=(), decision=None,
                                                  trajectory=[]))
    g = PlannerPanel(world, pw, ph).geom
    cx, cy = g.to_px((x, y))
    rows, cols = np.nonzero((img == np.asarray(panel_mod.HEADING)).all(axis=2))
    assert len(rows) >= 8
    v = np.column_stack([cols + 0.5 - cx, rows + 0.5 - cy])
    d = np.hypot(v[:, 0], v[:, 1])
    assert d.max() > 0.6 * panel_mod.ROBOT_MIN_PX
    tip = v[d >= 0.9 * d.max()].mean(axis=0)  # the arrowhead's farthest pixels: its tip
    ahead = np.array([math.cos(math.radians(yaw_deg)), -math.sin(math.radians(yaw_deg))])  # image rows grow downward
    assert tip @ ahead / np.hypot(*tip) > 0.9


def test_scene_camera_projects_onto_the_robot_and_draws_its_heading_ahead_of_it(fake):
    world, _, _, _, sim = fake
    config = VideoConfig(width=480, height=360, view="world")
    cam = SceneCamera(world, config)
    pose = sim.robot.pose()
    img = cam.render(SimScene(sim.client), pose)
    (px, py), = cam.project([(pose[0], pose[1], 0.07)])
    blue = robot_blue(img)
    rows, cols = np.nonzero(blue)
    assert len(rows) > 10
    assert math.dist((px, py), (cols.mean(), rows.mean())) < 3.0  # the projection lands on the rendered robot
    cam.draw_heading(img, pose)
    rows, cols = np.nonzero(near(img, HEADING_ARROW, 10))
    (hx, hy), = cam.project([(pose[0] + math.cos(pose[2]), pose[1] + math.sin(pose[2]), 0.07)])
    toward = np.array([hx - px, hy - py]) / math.hypot(hx - px, hy - py)
    assert len(rows) > 10 and (np.column_stack([cols - px, rows - py]) @ toward).mean() > 3.0


def test_scene_camera_marks_the_start_and_goal_on_the_ground_behind_what_stands_on_them(fake):
    world, _, _, _, sim = fake
    cam = SceneCamera(world, VideoConfig(width=480, height=360, view="world"))
    pose = sim.robot.pose()  # on the start
    img = cam.render(SimScene(sim.client), pose)
    before = img.copy()
    cam.draw_markers(img)
    changed = (img != before).any(axis=2)
    assert changed.sum() > 100 and ground_pixels(before)[changed].all()  # painted on the ground only
    assert robot_blue(img).sum() == robot_blue(before).sum() > 10  # the robot on the start stays in front of its disc
    gx, gy = world.grid.center(world.goal_cell)
    sx, sy = world.spawn_point
    ring = 1.14 * sim.robot.geometry.footprint_radius  # on the start's disc (its fill: 1.28 footprints), outside the robot, toward the camera
    (gc, gr), (sc, sr) = cam.project([(gx, gy, 0.0), (sx, sy - ring, 0.0)]).astype(int)
    assert tuple(img[gr, gc]) == GOAL_MARKER and tuple(img[sr, sc]) == START_MARKER
    assert tuple(before[gr, gc]) != GOAL_MARKER and tuple(before[sr, sc]) != START_MARKER
    assert {"start", "goal"} <= {label for *_, label in SCENE_LEGEND}


def test_scene_camera_leaves_out_a_marker_behind_it():
    world = small_world(size=[6.0, 10.0], goal=[1.25, 7.75], box=[])
    sim = Simulation(world)
    try:
        cam = SceneCamera(world, VideoConfig(width=320, height=240, view="follow"))
        pose = (0.75, 0.75 + 2.57 + 3.65, 0.0)  # the camera 2.57 m back, 3.06 m up, 50° down: the start on its plane, half behind it
        img = cam.render(SimScene(sim.client), pose)
        before = img.copy()
        cam.draw_markers(img)
        rows, cols = np.nonzero((img != before).any(axis=2))
        (gc, gr), = cam.project([world.grid.center(world.goal_cell) + (0.0,)])
        assert len(rows) > 50  # the goal's disc, in view
        reach = 2.0 * cam.pixels_per_metre()  # and nothing further from it: no mirror image of the start
        assert np.hypot(cols - gc, rows - gr).max() < reach
    finally:
        sim.close()


def test_top_view_marks_the_start_and_goal_and_has_the_panels_scale_bar(fake):
    world, view, *_ = fake
    top = TopView(world, 320, 240)
    img = top.render(view(0.0, pose=(3.0, 3.5, 0.0)))
    (gc, gr), (sc, sr) = top.geom.to_px([world.grid.center(world.goal_cell), world.spawn_point]).astype(int)
    assert tuple(img[gr, gc]) == GOAL_MARKER and tuple(img[sr, sc]) == START_MARKER
    assert top.scale_bar == PlannerPanel(world, 320, 240).scale_bar  # the same geometry, the same bar
    assert (img[top.scale_bar.y0:top.scale_bar.y1, top.scale_bar.x0:top.scale_bar.x1] == SCALE_C).all()


@pytest.mark.parametrize(("size", "metres"), [((6.0, 4.0), 1.0), ((60.0, 40.0), 10.0), ((3.0, 2.0), 0.5)])
def test_panel_scale_bar_is_a_round_length_in_the_corner_away_from_start_and_goal(fake, size, metres):
    _, view, *_ = fake
    sx, sy = size
    world = small_world(size=[sx, sy], start=[0.75, 0.75], goal=[sx - 0.75, sy - 0.75], box=[])
    panel = PlannerPanel(world, 400, 300)
    g, bar = panel.geom, panel.scale_bar
    ppm = g.scale / g.cell
    assert bar.metres == metres and bar.label == f"{metres:g} m"
    assert bar.x1 - bar.x0 == round(metres * ppm) <= 0.25 * g.shape[0] * g.scale  # the bar is that many metres of the map
    nx, ny = g.shape
    bx0, by0, bx1, by1 = bar.box
    left, right, bottom = g.ox + 4, g.ox + nx * g.scale - 4, min(g.oy + ny * g.scale, 300) - 4  # the field, inset 4 pixels
    assert (bx1, by1) == (right, bottom)  # the bottom right corner: the start is bottom left, the goal top right
    memory = np.full(world.grid.shape, FREE, dtype=np.uint8)
    img = panel.render(view(0.0, world=world, memory=memory, pose=(1.0, 1.0, 0.0), tracks=(), decision=None, trajectory=[]))
    assert (img[bar.y0:bar.y1, bar.x0:bar.x1] == SCALE_C).all()
    assert (img[by0:bar.y0, bx0:bx1] == SCALE_C).all(axis=2).sum() > 20  # its label, above it
    assert not (img[:, :bx0] == SCALE_C).all(axis=2).any()  # and nothing else of its colour
    flipped = PlannerPanel(small_world(size=[sx, sy], start=[sx - 0.75, 0.75], goal=[0.75, sy - 0.75], box=[]), 400, 300)
    assert (flipped.scale_bar.box[0], flipped.scale_bar.box[3]) == (left, bottom)  # start bottom right: the bar bottom left


def test_auto_view_shows_the_whole_field_only_when_the_robot_is_big_enough_there(fake):
    world, *_ = fake
    big = small_world(size=[60.0, 40.0], goal=[55.25, 35.25])
    assert resolve_view(world, VideoConfig()) == "world"
    assert resolve_view(big, VideoConfig()) == "follow"
    assert resolve_view(load_world(resolve_world_path("default")), VideoConfig()) == "world"  # the shipped default fits
    assert resolve_view(world, VideoConfig(view="follow")) == "follow"
    # what "big enough" means, measured in TinyRenderer's own image of the whole field
    for w, expected in ((world, True), (big, False)):
        s = Simulation(w)
        try:
            cam = SceneCamera(w, VideoConfig(), "world")
            cols = np.nonzero(robot_blue(cam.render(SimScene(s.client), s.robot.pose())).any(axis=0))[0]
            across = cols.max() - cols.min() + 1 if len(cols) else 0
            assert (across >= MIN_ROBOT_PX) == expected, (w.size, across)
        finally:
            s.close()


def test_frame_count_at_a_rate_that_does_not_divide_the_control_rate(fake, tmp_path):
    world, view, *_ = fake
    out = tmp_path / "seven.mp4"
    rec = VideoRecorder(out, world, VideoConfig(fps=7.0, width=64, height=48, legend=False, text_size=8, threaded=False))
    ticks = [k / 60 for k in range(1, 60 * 3 + 23)]  # 3.35 s of ticks at 60 Hz
    for t in ticks:
        rec.on_tick(view(t))
    rec.on_end(view(ticks[-1] + 1 / 240, status="timeout"), None)
    n = len(read_frames(out))
    assert n == expected_frames(ticks[-1] + 1 / 240, 7.0) == rec.stats["frames"]
    assert rec.stats["rendered"] <= n + 1  # one render per frame, plus the final state's


def test_interrupted_or_abandoned_recordings_leave_no_file(fake, tmp_path):
    world, view, *_ = fake
    small = VideoConfig(width=64, height=48, legend=False, text_size=8)
    out = tmp_path / "ctrl_c.mp4"
    rec = VideoRecorder(out, world, small)
    for k in range(1, 30):
        rec.on_tick(view(k / 60))
    assert list(tmp_path.iterdir())  # streaming into a temporary file
    with pytest.raises(KeyboardInterrupt):
        try:
            raise KeyboardInterrupt
        finally:  # as Episode.run calls on_end while Ctrl-C propagates
            rec.on_end(view(0.5), None)
    assert list(tmp_path.iterdir()) == []

    rec = VideoRecorder(tmp_path / "dropped.mp4", world, small)
    rec.on_tick(view(0.2))
    rec.close()
    assert list(tmp_path.iterdir()) == []

    rec = VideoRecorder(tmp_path / "broken.mp4", world, small)
    rec.on_tick(view(0.2))

    def boom(view):
        raise RuntimeError("drawing failed")

    rec.panel.render = boom  # drawing fails mid-run
    with pytest.raises(RuntimeError):
        rec.on_tick(view(0.4))
    assert list(tmp_path.iterdir()) == []


def test_video_config_is_validated():
    for bad in ({"width": 321}, {"height": 10}, {"fps": 0}, {"view": "top"}, {"text_size": 2},
                {"width": 64, "height": 48, "legend": True}):  # legends asked for where they leave no room
        with pytest.raises(ValueError):
            VideoConfig(**bad)

