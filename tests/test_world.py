"""World files: every validation rule of FORMATS.md refuses a bad file with one line naming file, field and entry."""

from __future__ import annotations

import itertools
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from rna_bullet.world import Mover, WorldError, dump_world, load_world, shipped_worlds, static_occupancy

GOOD = """
size = [10.0, 8.0]
start = [1.25, 1.25]
goal = [8.75, 6.75]

[[box]]
center = [5.0, 4.0]
size = [1.0, 2.0]

[[cylinder]]
center = [3.0, 6.0]
radius = 0.4

[[mover]]
radius = 0.3
path = [[7.0, 1.0], [7.0, 7.0]]
speed = 0.4
"""


def write(tmp_path, text: str, name: str = "w.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def replace(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def test_good_world_loads_with_defaults(tmp_path):
    w = load_world(write(tmp_path, GOOD, "good_world.toml"))
    assert w.name == "good_world"
    assert w.cell == 0.5 and w.walls is True and w.robot.speed == 0.5 and w.robot.visual_range == 6
    assert w.grid.shape == (20, 16)
    assert w.spawn_point == (1.25, 1.25)
    expected_yaw = math.degrees(math.atan2(6.75 - 1.25, 8.75 - 1.25))
    assert w.spawn_yaw == pytest.approx(expected_yaw)
    assert len(w.boxes) == 1 and len(w.cylinders) == 1 and len(w.movers) == 1


# (description, text transformation, field the message must name)
BAD = [
    ("not TOML", lambda t: t + "\nthis is = = not toml\n", "not valid TOML"),
    ("missing size", lambda t: replace(t, "size = [10.0, 8.0]\n", ""), "size: required"),
    ("missing start", lambda t: replace(t, "start = [1.25, 1.25]\n", ""), "start: required"),
    ("missing goal", lambda t: replace(t, "goal = [8.75, 6.75]\n", ""), "goal: required"),
    ("box without size", lambda t: replace(t, "size = [1.0, 2.0]\n", ""), "box[0].size: required"),
    ("box without center", lambda t: replace(t, "center = [5.0, 4.0]\n", ""), "box[0].center: required"),
    ("cylinder without radius", lambda t: replace(t, "radius = 0.4\n", ""), "cylinder[0].radius: required"),
    ("mover without path", lambda t: replace(t, "path = [[7.0, 1.0], [7.0, 7.0]]\n", ""), "mover[0].path: required"),
    ("mover without speed", lambda t: replace(t, "speed = 0.4\n", ""), "mover[0].speed: required"),
    ("size of wrong type", lambda t: replace(t, "size = [10.0, 8.0]", 'size = "big"'), "size: must be a pair"),
    ("cell of wrong type", lambda t: "cell = \"half\"\n" + t, "cell: must be a number"),
    ("walls of wrong type", lambda t: "walls = 1\n" + t, "walls: must be true or false"),
    ("boolean as a number", lambda t: "time_limit = true\n" + t, "time_limit: must be a number"),
    ("visual range not whole", lambda t: t.replace("[[box]]", "[robot]\nvisual_range = 2.5\n\n[[box]]", 1), "robot.visual_range"),
    ("vd shape unknown", lambda t: t.replace("[[box]]", '[robot]\nvd_shape = "hexagon"\n\n[[box]]', 1), "robot.vd_shape"),
    ("neighbourhood not 4 or 8", lambda t: t.replace("[[box]]", "[robot]\nneighbourhood = 6\n\n[[box]]", 1), "robot.neighbourhood"),
    ("box center of wrong type", lambda t: replace(t, "center = [5.0, 4.0]", 'center = ["a", 4.0]'), "box[0].center[0]: must be a number"),
    ("mover path too short", lambda t: replace(t, "path = [[7.0, 1.0], [7.0, 7.0]]", "path = [[7.0, 1.0]]"), "mover[0].path"),
    ("mover mode unknown", lambda t: replace(t, "speed = 0.4\n", 'speed = 0.4\nmode = "bounce"\n'), "mover[0].mode"),
    ("unknown top-level field", lambda t: "colour = \"red\"\n" + t, "colour: unknown field"),
    ("unknown entry field", lambda t: replace(t, "radius = 0.4\n", "radius = 0.4\nmass = 3\n"), "cylinder[0].mass: unknown field"),
    ("start outside the field", lambda t: replace(t, "start = [1.25, 1.25]", "start = [11.0, 1.25]"), "start: [11.0, 1.25] lies outside"),
    ("goal outside the field", lambda t: replace(t, "goal = [8.75, 6.75]", "goal = [8.75, -1.0]"), "goal: [8.75, -1.0] lies outside"),
    ("start inside a box", lambda t: replace(t, "start = [1.25, 1.25]", "start = [5.2, 4.3]"), "start: [5.2, 4.3] (cell (10, 8)) lies inside box[0]"),
    ("goal inside a cylinder", lambda t: replace(t, "goal = [8.75, 6.75]", "goal = [3.1, 6.1]"), "goal: [3.1, 6.1] (cell (6, 12)) lies inside cylinder[0]"),
    ("non-positive size", lambda t: replace(t, "size = [10.0, 8.0]", "size = [10.0, 0.0]"), "size[1]: must be positive"),
    ("non-positive cell", lambda t: "cell = -0.5\n" + t, "cell: must be positive"),
    ("non-positive robot speed", lambda t: t.replace("[[box]]", "[robot]\nspeed = 0\n\n[[box]]", 1), "robot.speed: must be positive"),
    ("non-positive mover speed", lambda t: replace(t, "speed = 0.4", "speed = -0.4"), "mover[0].speed: must be positive"),
    ("non-positive cylinder radius", lambda t: replace(t, "radius = 0.4", "radius = 0.0"), "cylinder[0].radius: must be positive"),
    ("non-positive mover radius", lambda t: replace(t, "radius = 0.3", "radius = -0.3"), "mover[0].radius: must be positive"),
    ("non-positive box size", lambda t: replace(t, "size = [1.0, 2.0]", "size = [1.0, 0.0]"), "box[0].size[1]: must be positive"),
    ("infinite number", lambda t: replace(t, "speed = 0.4", "speed = inf"), "mover[0].speed: must be a finite number"),
    ("mover waypoint outside", lambda t: replace(t, "[7.0, 7.0]]", "[7.0, 9.0]]"), "mover[0].path[1]: waypoint"),
    ("mover path of zero length", lambda t: replace(t, "[[7.0, 1.0], [7.0, 7.0]]", "[[7.0, 1.0], [7.0, 1.0]]"), "mover[0].path: waypoints"),
]


@pytest.mark.parametrize("what,transform,expected", BAD, ids=[b[0] for b in BAD])
def test_bad_world_is_refused_with_one_line_naming_file_and_field(tmp_path, what, transform, expected):
    path = write(tmp_path, transform(GOOD))
    with pytest.raises(WorldError) as info:
        load_world(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    assert expected in message


def test_second_entry_is_named_by_its_zero_based_index(tmp_path):
    text = GOOD + "\n[[box]]\ncenter = [2.0, 4.0]\nsize = [1.0, -2.0]\n"
    with pytest.raises(WorldError, match=r"box\[1\]\.size\[1\]: must be positive"):
        load_world(write(tmp_path, text))


def test_binary_garbage_is_refused_as_not_toml(tmp_path):
    path = tmp_path / "garbage.toml"
    path.write_bytes(np.random.default_rng(0).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    with pytest.raises(WorldError, match="not valid TOML"):
        load_world(path)


def test_missing_file_and_directory_are_refused(tmp_path):
    with pytest.raises(WorldError, match="no such file"):
        load_world(tmp_path / "nope.toml")
    with pytest.raises(WorldError, match="is a directory"):
        load_world(tmp_path)


@pytest.mark.parametrize("path", shipped_worlds(), ids=lambda p: p.stem)
def test_shipped_world_loads_round_trips_and_has_free_start_and_goal(path, tmp_path):
    w = load_world(path)
    occ = static_occupancy(w)
    assert not occ[w.start_cell] and not occ[w.goal_cell]
    again = load_world(write(tmp_path, dump_world(w), path.name))
    assert again.boxes == w.boxes and again.cylinders == w.cylinders and again.movers == w.movers
    assert (again.size, again.start, again.goal, again.robot, again.tags) == (w.size, w.start, w.goal, w.robot, w.tags)


def test_shipped_worlds_cover_the_mission():
    names = {p.stem for p in shipped_worlds()}
    assert {"default", "open_field", "clutter", "corridor", "u_trap", "rooms", "maze", "crossing", "dynamic_dense"} <= names
    u = load_world(next(p for p in shipped_worlds() if p.stem == "u_trap"))
    # The trap is larger than the visual domain (2r+1 cells) in its opening.
    occ = static_occupancy(u)
    cols = np.nonzero(occ.any(axis=1))[0]
    rows = np.nonzero(occ.any(axis=0))[0]
    assert rows.max() - rows.min() - 1 > 2 * u.robot.visual_range + 1
    assert cols.max() - cols.min() > u.robot.visual_range


def test_trap_tag_marks_exactly_the_worlds_whose_straight_line_meets_an_obstacle_larger_than_the_vd():
    """"trap" is a property of the geometry, checked here, not a label fitted to the results."""
    from scipy.ndimage import label

    from rna_bullet.grid import traverse_rays

    for path in shipped_worlds():
        w = load_world(path)
        occ = static_occupancy(w)
        parts, _ = label(occ, structure=np.ones((3, 3)))
        line = traverse_rays(w.grid, w.grid.center(w.start_cell), np.array([w.grid.center(w.goal_cell)]))
        vd = 2 * w.robot.visual_range + 1
        crossing_parts = set(parts[line.i, line.j]) - {0}
        large = False
        for k in crossing_parts:
            ii, jj = np.nonzero(parts == k)
            large |= max(ii.max() - ii.min() + 1, jj.max() - jj.min() + 1) > vd
        assert large == ("trap" in w.tags), path.stem


def test_static_occupancy_marks_cells_a_box_overlaps_and_not_its_neighbours():
    from rna_bullet.world import Box, World, box_cell_overlap

    w = World(name="t", size=(5.0, 5.0), start=(0.25, 0.25), goal=(4.75, 4.75), boxes=(Box(center=(2.5, 2.25), size=(1.0, 0.5)),))
    occ = static_occupancy(w)
    assert set(zip(*np.nonzero(occ))) == {(4, 4), (5, 4)}
    rotated = Box(center=(2.5, 2.5), size=(1.0, 0.1), yaw=45.0)
    cells = set(zip(*np.nonzero(box_cell_overlap(rotated, w.grid))))
    assert {(4, 4), (5, 5)} <= cells and (4, 5) in cells and (5, 4) in cells and len(cells) == 4


def test_cli_check_exits_0_on_shipped_worlds_and_2_on_bad_ones(tmp_path):
    exe = [sys.executable, "-m", "rna_bullet.cli", "check"]
    ok = subprocess.run(exe + [str(p) for p in shipped_worlds()], capture_output=True, text=True, check=False)
    assert ok.returncode == 0, ok.stderr
    assert len(ok.stdout.strip().splitlines()) == len(shipped_worlds())
    assert "cells of 0.5 m" in ok.stdout
    bad = write(tmp_path, replace(GOOD, "radius = 0.3", "radius = -1"), "bad.toml")
    garbage = tmp_path / "garbage.toml"
    garbage.write_bytes(bytes(range(256)) * 8)
    for path, field in ((bad, "mover[0].radius"), (garbage, "not valid TOML")):
        res = subprocess.run(exe + [str(path)], capture_output=True, text=True, check=False)
        assert res.returncode == 2
        assert res.stdout == ""
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and str(path) in lines[0] and field in lines[0]
        assert "Traceback" not in res.stderr


# --------------------------------------------------------------------------- limits and parser errors (issue 13)

ROBOT = "\n[robot]\n"
LIMITS = [
    ("an integer beyond float range", lambda t: "cell = 1" + "0" * 400 + "\n" + t, "cell: must be a finite number, got an integer of 401 digits"),
    ("an integer of more than 4300 digits", lambda t: "cell = 1" + "0" * 4400 + "\n" + t, "not valid TOML for a world (an integer of more than 4300 digits)"),
    ("2000-deep arrays", lambda t: "tags = " + "[" * 2000 + "]" * 2000 + "\n" + t, "nested too deeply"),
    ("size 1e308", lambda t: replace(t, "size = [10.0, 8.0]", "size = [1e308, 1e308]"), "size[0]: 1e+308 m exceeds the limit of 100000 m"),
    ("cell 5e-324", lambda t: "cell = 5e-324\n" + t, "cell: 4.94066e-324 m is below the limit of 0.01 m"),
    ("1e8 x 1e8 cells", lambda t: "cell = 1.0\n" + replace(t, "size = [10.0, 8.0]", "size = [100000.0, 100000.0]"),
     "cell: the grid of 100000 x 100000 = 10,000,000,000 cells exceeds the limit of 2,000,000 cells"),
    ("2000 x 2000 m at 0.05 m", lambda t: "cell = 0.05\n" + replace(t, "size = [10.0, 8.0]", "size = [2000.0, 2000.0]"),
     "cell: the grid of 40000 x 40000 = 1,600,000,000 cells exceeds the limit of 2,000,000 cells"),
    ("robot speed 1e-9", lambda t: t + ROBOT + "speed = 1e-9\n", "robot.speed: 1e-09 m/s is below the limit of 0.05 m/s"),
    ("mover speed 1e6", lambda t: replace(t, "speed = 0.4", "speed = 1e6"), "mover[0].speed: 1e+06 m/s exceeds the limit of 5 m/s"),
    ("visual range 1e9", lambda t: t + ROBOT + "visual_range = 1000000000\n", "robot.visual_range: 1000000000 cells exceeds the limit of the grid's larger side (20 cells)"),
    ("safety margin 1e6", lambda t: t + ROBOT + "safety_margin = 1e6\n", "robot.safety_margin: 1e+06 m exceeds the limit of 1 m"),
    ("inflation over 10 cells", lambda t: "cell = 0.02\n" + t, "cell: the planners' inflation radius (footprint + safety_margin = 0.22 m) spans 11.0 cells"),
    ("time limit 1e9", lambda t: "time_limit = 1e9\n" + t, "time_limit: 1e+09 s exceeds the limit of 36000 s"),
    ("a tiny radius", lambda t: replace(t, "radius = 0.4", "radius = 1e-300"), "cylinder[0].radius: 1e-300 m is below the limit of 0.001 m"),
    ("a name on two lines", lambda t: 'name = "two\\nlines"\n' + t, "name: must be one line without control characters"),
    ("too many waypoints", lambda t: replace(t, "path = [[7.0, 1.0], [7.0, 7.0]]", "path = [" + ", ".join(["[7.0, 1.0]"] * 101) + "]"),
     "mover[0].path: 101 waypoints exceed the limit of 100"),
]


@pytest.mark.parametrize("what,transform,expected", LIMITS, ids=[c[0] for c in LIMITS])
def test_limits_and_parser_failures_are_refused_in_one_line_naming_file_field_and_limit(tmp_path, what, transform, expected):
    test_bad_world_is_refused_with_one_line_naming_file_and_field(tmp_path, what, transform, expected)


def test_too_many_obstacles_are_refused_before_they_are_read():
    from rna_bullet.world import MAX_OBSTACLES, world_from_dict

    data = {"size": [10.0, 8.0], "start": [1.0, 1.0], "goal": [9.0, 7.0], "box": [{"center": "not even read"}] * (MAX_OBSTACLES + 1)}
    with pytest.raises(WorldError, match=r"box: 20001 entries exceed the limit of 20000"):
        world_from_dict(data, file="many.toml")


def test_a_file_over_the_size_limit_and_a_fifo_are_refused_without_reading_them(tmp_path):
    import os

    from rna_bullet.world import MAX_FILE_BYTES

    big = tmp_path / "big.toml"
    big.write_text(GOOD + "#" * MAX_FILE_BYTES)
    with pytest.raises(WorldError, match="exceed the limit of 2,097,152 bytes"):
        load_world(big)
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)  # opening it would block until a writer comes
    with pytest.raises(WorldError, match="is not a regular file"):
        load_world(fifo)


def test_the_default_time_limit_is_capped():
    from rna_bullet.world import MAX_TIME_LIMIT, world_from_dict

    w = world_from_dict({"size": [700.0, 700.0], "start": [1.0, 1.0], "goal": [690.0, 690.0], "robot": {"speed": 0.05}})
    assert 4 * 1400 / 0.05 > MAX_TIME_LIMIT and w.effective_time_limit == MAX_TIME_LIMIT


def test_a_file_stem_that_is_no_valid_name_is_escaped_and_shortened(tmp_path):
    w = load_world(write(tmp_path, GOOD, ("n" * 240) + "\x1b.toml"))
    assert len(w.name) <= 200 and "..." in w.name and "\x1b" not in w.name


def test_check_builds_no_grid_per_obstacle(tmp_path, monkeypatch):
    """Start and goal are tested against each shape on their one cell: no whole-grid mask is made while loading."""
    import rna_bullet.world as world_mod

    def no_grid(*a, **k):
        raise AssertionError("a whole grid was built while loading")

    for name in ("_as_grid", "static_occupancy", "static_labels"):
        monkeypatch.setattr(world_mod, name, no_grid)
    boxes = "".join(f"\n[[box]]\ncenter = [{2 + (k % 7)}.1, {1 + k // 7}.3]\nsize = [0.3, 0.2]\nyaw = {k * 7}\n" for k in range(40))
    text = GOOD.replace("[[box]]", boxes.lstrip("\n") + "\n[[box]]", 1)
    assert len(load_world(write(tmp_path, text)).boxes) == 41
    with pytest.raises(WorldError, match=r"lies inside box\[40\]"):  # the original box, now the last one
        load_world(write(tmp_path, replace(text, "start = [1.25, 1.25]", "start = [4.7, 3.6]"), "in.toml"))


def test_windowed_static_occupancy_and_labels_equal_the_union_of_whole_grid_masks():
    from rna_bullet.world import Box, Cylinder, World, box_cell_overlap, disc_cell_overlap, static_labels

    rng = np.random.default_rng(3)
    boxes = tuple(Box(tuple(rng.uniform(-1, 11, 2)), tuple(rng.uniform(0.1, 3, 2)), float(rng.uniform(-180, 180))) for _ in range(30))
    cyls = tuple(Cylinder(tuple(rng.uniform(-1, 11, 2)), float(rng.uniform(0.1, 2))) for _ in range(20))
    w = World(name="w", size=(10.0, 8.0), start=(0.1, 0.1), goal=(9.9, 7.9), cell=0.25, boxes=boxes, cylinders=cyls)
    expect = np.zeros(w.grid.shape, dtype=bool)
    first = np.full(w.grid.shape, -1)
    for k, mask in enumerate([box_cell_overlap(b, w.grid) for b in boxes] + [disc_cell_overlap(c.center, c.radius, w.grid) for c in cyls]):
        first[mask & (first < 0)] = k
        expect |= mask
    labels, names = static_labels(w)
    assert np.array_equal(static_occupancy(w), expect) and np.array_equal(labels, first)
    assert names[:2] == ["box[0]", "box[1]"] and names[-1] == "cylinder[19]"


def test_dump_world_escapes_descriptions_so_they_load_back(tmp_path):
    from dataclasses import replace as dc_replace

    w = load_world(write(tmp_path, GOOD))
    odd = dc_replace(w, description='two\nlines, "quotes", a tab\t, DEL \x7f, ünï©ødé', tags=("a b",))
    path = tmp_path / "odd.toml"
    path.write_text(dump_world(odd))
    back = load_world(path)
    assert back.description == odd.description and back.tags == ("a b",)


def test_field_edge_distance_inside_and_outside():
    from rna_bullet.world import World, field_edge_distance

    w = World(name="w", size=(10.0, 8.0), start=(1.0, 1.0), goal=(9.0, 7.0))
    assert field_edge_distance(w, [(1.0, 3.0), (5.0, 4.0)]) == pytest.approx(1.0)
    assert field_edge_distance(w, [(13.0, 12.0)]) == pytest.approx(5.0)  # outside: the distance to the corner


def _walked_point(m, t):
    """Oracle: the mover's point and velocity at time t, walked segment by segment in plain Python."""
    pts = list(m.path) + ([m.path[0]] if m.mode == "loop" else [])
    ends = [0.0]
    for (ax, ay), (bx, by) in itertools.pairwise(pts):
        ends.append(ends[-1] + math.hypot(bx - ax, by - ay))
    length, s = ends[-1], m.phase + m.speed * t
    if m.mode == "loop":
        s, sign = s % length, 1.0
    else:
        s = s % (2 * length)
        s, sign = (s, 1.0) if s <= length else (2 * length - s, -1.0)
    k = next((k for k in range(len(pts) - 1) if ends[k] <= s <= ends[k + 1] and ends[k + 1] > ends[k]), len(pts) - 2)
    (ax, ay), (bx, by) = pts[k], pts[k + 1]
    seg = ends[k + 1] - ends[k]
    u = (s - ends[k]) / seg
    return (ax + u * (bx - ax), ay + u * (by - ay)), (sign * m.speed * (bx - ax) / seg, sign * m.speed * (by - ay) / seg)


@pytest.mark.parametrize("mode", ["pingpong", "loop"])
def test_mover_positions_at_many_times_are_the_walked_points_repeated_waypoints_included(mode):
    m = Mover(radius=0.3, path=((1.0, 1.0), (4.0, 1.0), (4.0, 1.0), (4.0, 5.0), (2.0, 6.5)), speed=0.7, mode=mode, phase=0.4)
    ts = np.arange(0, 6000) / 240.0
    got = m.positions(ts)
    assert got.shape == (len(ts), 2)
    for t, xy in zip(ts[::7], got[::7]):
        want, v = _walked_point(m, float(t))
        assert xy == pytest.approx(want, abs=1e-12)
        assert m.position(float(t)) == tuple(xy.tolist())  # one time is the batch's own number
        assert m.velocity(float(t)) == pytest.approx(v, abs=1e-12)
