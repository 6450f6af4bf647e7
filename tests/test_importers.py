"""Importers: MovingAI (+ scen optimal lengths via the A* oracle), ROS map_server maps, BARN grids, boxes, errors, CLI."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rna_bullet.cli import main as cli_main
from rna_bullet.grid import SQRT2
from rna_bullet.importers import MapWarning, import_map
from rna_bullet.importers.boxes import rectangles, resample
from rna_bullet.importers.movingai import read_scen
from rna_bullet.importers.ros_map import FREE, OCCUPIED, UNKNOWN, classify, read_pgm
from rna_bullet.planning.astar import AStarOraclePlanner
from rna_bullet.planning.base import PlannerConfig
from rna_bullet.world import World, WorldError, load_world, static_occupancy

BENCH = Path(__file__).resolve().parents[2] / "shared" / "benchmarks"
needs_bench = pytest.mark.needs_data(BENCH)  # skipped without the data, failed when CI=true (tests/conftest.py)

PROBLEMS_PER_MAP = 20


def _movingai_maps() -> list[Path]:
    if not BENCH.is_dir():  # one placeholder, so that needs_bench skips it (or fails it under CI=true)
        return [BENCH / "movingai" / "missing.map"]
    return sorted((BENCH / "movingai" / "mapf").glob("*.map")) + sorted((BENCH / "movingai" / "street").glob("*.map"))


def _scen_for(map_path: Path) -> Path:
    for cand in (map_path.with_name(map_path.stem + "-random-1.scen"), map_path.with_name(map_path.name + ".scen")):
        if cand.exists():
            return cand
    raise FileNotFoundError(map_path)


def _spread(problems, n: int) -> list[int]:
    """Indices of n problems spread over the range of optimal lengths, the longest included."""
    order = sorted(range(len(problems)), key=lambda k: (problems[k].optimal_length, k))
    picks = np.unique(np.linspace(0, len(order) - 1, n).round().astype(int))
    return [order[p] for p in picks]


# --------------------------------------------------------------------------- MovingAI


@needs_bench
@pytest.mark.parametrize("map_path", _movingai_maps(), ids=lambda p: p.stem)
def test_movingai_oracle_matches_scen_optimal_lengths(map_path: Path):
    scen = _scen_for(map_path)
    problems = read_scen(scen)
    picks = _spread(problems, PROBLEMS_PER_MAP)
    assert len(picks) >= 20
    assert max(problems[k].optimal_length for k in picks) == max(p.optimal_length for p in problems)
    occ0 = None
    for k in picks:
        imp = import_map(map_path, scen=scen, problem=k)
        w = imp.world
        assert w.cell == 1.0
        if occ0 is None:
            # the world's boxes reproduce the map's grid exactly
            assert np.array_equal(static_occupancy(w), imp.occupancy)
            occ0 = imp.occupancy
        else:
            assert np.array_equal(imp.occupancy, occ0)
        p = problems[k]
        h = w.grid.shape[1]
        assert w.start_cell == (p.start[0], h - 1 - p.start[1])
        assert w.goal_cell == (p.goal[0], h - 1 - p.goal[1])
        # the oracle for a point robot: footprint + margin <= cell / 2, so no inflation
        cfg = PlannerConfig(cell=w.cell, shape=w.grid.shape, robot_radius=0.0, safety_margin=0.0)
        path = AStarOraclePlanner(cfg, imp.occupancy).global_path(w.start_cell, w.goal_cell)
        assert path and path[0] == w.start_cell and path[-1] == w.goal_cell
        steps = np.abs(np.diff(np.asarray(path), axis=0))
        assert steps.size == 0 or steps.max() == 1  # unit moves (a start on the goal has none)
        length = float(np.sum(np.where(steps.sum(axis=1) == 2, SQRT2, 1.0)))
        assert abs(length * w.cell - p.optimal_length) < 1e-6, (k, p, length)


def test_movingai_row_zero_is_top_and_cells_centred(tmp_path: Path):
    m = tmp_path / "tiny.map"
    m.write_text("type octile\nheight 3\nwidth 4\nmap\n@...\n....\n..T.\n")
    imp = import_map(m, start=(1, 0), goal=(3, 2), resolution=2.0)
    w = imp.world
    assert w.size == (8.0, 6.0) and w.cell == 2.0
    # map row 0 (top) holds '@' at column 0 → world cell (0, 2); 'T' at column 2, row 2 → world cell (2, 0)
    assert imp.occupancy[0, 2] and imp.occupancy[2, 0] and imp.occupancy.sum() == 2
    assert w.start == (3.0, 5.0) and w.goal == (7.0, 1.0)


# --------------------------------------------------------------------------- ROS maps


def _pgm_states_from_bytes(pgm: Path, occ_th: float, free_th: float) -> tuple[np.ndarray, np.ndarray]:
    """(occupied, unknown) straight from the PGM bytes (P5, maxval 255, optional comment line)."""
    data = pgm.read_bytes()
    m = re.match(rb"P5\s+(?:#[^\n]*\n\s*)*(\d+)\s+(\d+)\s+(\d+)\s", data)
    w, h, maxval = (int(g) for g in m.groups())
    assert maxval == 255
    v = np.frombuffer(data[m.end() : m.end() + w * h], dtype=np.uint8).reshape(h, w).astype(float)
    p = (255.0 - v) / 255.0
    occupied = p > occ_th
    unknown = ~occupied & ~(p < free_th)
    return occupied, unknown


def _yaml_thresholds(yaml: Path) -> tuple[float, float]:
    text = yaml.read_text()
    occ = float(re.search(r"occupied_thresh:\s*([\d.]+)", text).group(1))
    free = float(re.search(r"free_thresh:\s*([\d.]+)", text).group(1))
    return occ, free


ROS_CASES = [
    # yaml, start and goal (map frame) valid at 0.05 m, and at 0.25 m (the coarse grid + inflation splits these small worlds)
    ("nav2_bringup/tb3_sandbox.yaml", ((-2.0, -0.5), (1.8, 0.5)), ((-1.6, -0.9), (-1.6, 0.4))),
    ("turtlebot3/map.yaml", ((-2.0, -0.5), (1.8, 0.5)), ((-1.6, -0.9), (-1.6, 0.4))),
]


@needs_bench
@pytest.mark.parametrize("yaml_rel,fine_pts,coarse_pts", ROS_CASES, ids=[c[0] for c in ROS_CASES])
@pytest.mark.parametrize("cell", [None, 0.25])
@pytest.mark.parametrize("unknown", ["occupied", "free"])
def test_ros_map_occupied_fraction(tmp_path, yaml_rel, fine_pts, coarse_pts, cell, unknown):
    yaml = BENCH / "ros_maps" / yaml_rel
    occ_th, free_th = _yaml_thresholds(yaml)
    occupied, unk = _pgm_states_from_bytes(yaml.with_suffix(".pgm"), occ_th, free_th)
    fine = occupied | unk if unknown == "occupied" else occupied
    # image row 0 is the top: grid [i, j] with j up
    fine = np.flipud(fine).T
    start, goal = fine_pts if cell is None else coarse_pts
    imp = import_map(yaml, cell=cell, start=start, goal=goal, unknown=unknown)
    w = imp.world
    if cell is None:
        expected = fine
        assert w.cell == 0.05 and w.grid.shape == (384, 384)
    else:
        f = 5  # 0.25 / 0.05
        n = -(-384 // f)
        padded = np.full((n * f, n * f), unknown == "occupied")
        padded[:384, :384] = fine
        expected = padded.reshape(n, f, n, f).any(axis=(1, 3))
        assert w.cell == 0.25 and w.grid.shape == (n, n)
    # the written file, read back: its boxes' occupancy is the thresholded image
    out = tmp_path / "w.toml"
    assert cli_main(
        [
            "import", str(yaml), "--start", f"{start[0]},{start[1]}", "--goal", f"{goal[0]},{goal[1]}", "--unknown", unknown,
            "-o", str(out), "--quiet",
        ]
        + ([] if cell is None else ["--cell", str(cell)])
    ) == 0
    back = load_world(out)
    got = static_occupancy(back)
    assert got.shape == expected.shape
    assert got.mean() == pytest.approx(expected.mean(), abs=1e-12)
    assert np.array_equal(got, expected)
    # the origin shift: map (−10, −10) is the field's (0, 0)
    assert imp.shift == (10.0, 10.0)
    assert back.start == pytest.approx((start[0] + 10.0, start[1] + 10.0))
    if cell is None:
        assert len(back.boxes) <= 3000  # a 384 x 384 map as a few thousand boxes at most


def _write_pgm(path: Path, values: np.ndarray, kind: str, comment: bool, maxval: int = 255) -> None:
    h, w = values.shape
    head = kind + "\n" + ("# a comment line\n" if comment else "") + f"{w} {h}\n" + ("# another\n" if comment and kind == "P2" else "") + f"{maxval}\n"
    if kind == "P5":
        path.write_bytes(head.encode() + values.astype(np.uint8).tobytes())
    else:
        path.write_text(head + "\n".join(" ".join(str(int(x)) for x in row) for row in values) + "\n")


TEST_VALUES = np.array([0, 50, 100, 128, 200, 205, 230, 254, 255])
# occupied_thresh 0.65, free_thresh 0.196: p = (255 − v)/255 (or v/255 with negate)
EXPECTED = {
    ("trinary", 0): "OOUUUUFFF",  # 205: p = 0.19608 > 0.196 → unknown
    ("trinary", 1): "FUUUOOOOO",  # 50: p = 0.19608 → unknown
    ("scale", 0): "OOFFFFFFF",
    ("scale", 1): "FFFFOOOOO",
    ("raw", 0): "FFOUUUUUU",  # the value is the occupancy: < 100 free, 100 lethal, > 100 unknown; negate ignored
    ("raw", 1): "FFOUUUUUU",
}
LETTER = {"F": FREE, "O": OCCUPIED, "U": UNKNOWN}


@pytest.mark.parametrize("mode,negate", list(EXPECTED))
def test_classify_modes_and_negate(mode, negate):
    got = classify(TEST_VALUES[None, :], 255, bool(negate), 0.65, 0.196, mode)[0]
    assert "".join("FOU"[s] for s in got) == EXPECTED[(mode, negate)]


@pytest.mark.parametrize("kind", ["P5", "P2"])
@pytest.mark.parametrize("comment", [False, True])
def test_read_pgm_p5_p2_comment(tmp_path, kind, comment):
    vals = np.arange(24).reshape(4, 6) * 10
    f = tmp_path / "m.pgm"
    _write_pgm(f, vals, kind, comment)
    got, maxval = read_pgm(f)
    assert maxval == 255 and np.array_equal(got, vals)


def _tiny_ros(tmp_path: Path, mode: str | None, negate: int, kind: str, comment: bool, yaw: float = 0.0) -> Path:
    """A 3-row map at 1 m/pixel (no inflation): a free row, the test values, a free row; free = the colour of free."""
    free_px = 0 if (negate and mode != "raw") else (254 if mode != "raw" else 0)
    img = np.full((3, len(TEST_VALUES) + 2), free_px)
    img[1, 1:-1] = TEST_VALUES
    _write_pgm(tmp_path / "tiny.pgm", img, kind, comment)
    lines = ["image: tiny.pgm", "resolution: 1.0", f"origin: [-3.0, 5.0, {yaw}]", f"negate: {negate}", "occupied_thresh: 0.65", "free_thresh: 0.196"]
    if mode:
        lines.append(f"mode: {mode}")
    y = tmp_path / "tiny.yaml"
    y.write_text("# tiny test map\n" + "\n".join(lines) + "\n")
    return y


@pytest.mark.parametrize("kind", ["P5", "P2"])
@pytest.mark.parametrize("comment", [False, True])
@pytest.mark.parametrize("mode,negate", [(None, 0), ("trinary", 1), ("scale", 0), ("scale", 1), ("raw", 0)])
@pytest.mark.parametrize("unknown", ["occupied", "free"])
def test_tiny_ros_map_end_to_end(tmp_path, kind, comment, mode, negate, unknown):
    y = _tiny_ros(tmp_path, mode, negate, kind, comment)
    # start at pixel (row 0, col 0), goal at (row 0, last col): map frame x = -3 + col + 0.5, y = 5 + (2 - row) + 0.5
    imp = import_map(y, start=(-2.5, 7.5), goal=(-3 + len(TEST_VALUES) + 1.5, 7.5), unknown=unknown)
    want = EXPECTED[(mode or "trinary", negate)]
    row = imp.occupancy[1:-1, 1]  # image row 1 → grid row j = 1
    expect = np.array([c == "O" or (c == "U" and unknown == "occupied") for c in want])
    assert np.array_equal(row, expect)
    assert imp.occupancy[:, 0].sum() == 0 and imp.occupancy[:, 2].sum() == 0
    assert imp.shift == (3.0, -5.0)
    assert np.array_equal(static_occupancy(imp.world), imp.occupancy)


# --------------------------------------------------------------------------- boxes and resampling


def test_rectangles_cover_exactly_and_disjointly():
    rng = np.random.default_rng(0)
    for trial in range(30):
        shape = tuple(rng.integers(1, 40, size=2))
        occ = rng.random(shape) < rng.choice([0.1, 0.5, 0.9])
        cover = np.zeros(shape, dtype=int)
        rects = rectangles(occ)
        for i0, i1, j0, j1 in rects:
            assert i0 < i1 and j0 < j1
            cover[i0:i1, j0:j1] += 1
        assert np.array_equal(cover, occ.astype(int)), trial
        assert len(rects) <= occ.sum()


def test_resample_any_cell_and_general_ratio():
    occ = np.zeros((10, 10), dtype=bool)
    occ[3, 7] = True
    got = resample(occ, 0.05, 0.25, (2, 2))
    assert got.tolist() == [[False, True], [False, False]]
    # non-integer ratio 0.12 / 0.05 = 2.4: coarse cell k covers fine [floor(2.4k), ceil(2.4(k+1)))
    got = resample(occ, 0.05, 0.12, (5, 5))
    expect = np.zeros((5, 5), dtype=bool)
    # fine cell 3 = [0.15, 0.20) m lies in coarse cell 1 = [0.12, 0.24); fine cell 7 = [0.35, 0.40) overlaps
    # coarse cells 2 = [0.24, 0.36) and 3 = [0.36, 0.48)
    expect[1, 2] = True
    expect[1, 3] = True
    assert np.array_equal(got, expect)


@needs_bench
def test_large_maps_import_into_few_boxes():
    for yaml, s, g in (
        ("nav2_bringup/tb3_sandbox.yaml", (-2.0, -0.5), (1.8, 0.5)),
        ("nav2_bringup/depot.yaml", (2.0, 2.0), (28.0, 13.0)),
    ):
        imp = import_map(BENCH / "ros_maps" / yaml, start=s, goal=g)
        assert len(imp.world.boxes) <= 3000, (yaml, len(imp.world.boxes))


# --------------------------------------------------------------------------- BARN


@needs_bench
def test_barn_geometry_and_placement():
    grid_path = BENCH / "barn" / "grid_files" / "grid_1.npy"
    grid = np.load(grid_path)
    imp = import_map(grid_path)
    w = imp.world
    assert w.name == "barn_1" and w.cell == 0.15 and w.size == (4.5, 14.1) and imp.shift == (4.5, 0.0)
    assert len(w.cylinders) == int(grid.sum())
    centres = {c.center for c in w.cylinders}
    for r, c in np.argwhere(grid):
        assert (round(-4.425 + 0.15 * r + 4.5, 6), round(5.175 + 0.15 * c, 6)) in centres
    assert all(c.radius == 0.075 for c in w.cylinders)
    assert w.start == (2.25, 3.0) and w.goal == (2.25, 13.0) and w.start_yaw == 90.0
    # BARN grid cell (r, c) is world cell (r, 34 + c)
    occ = imp.occupancy
    assert np.array_equal(occ[:, 34:64], grid.astype(bool))
    assert occ[0, :34].all() and occ[29, :34].all()  # corridor walls
    assert not occ[:, 64:].any()


def _barn_occupancy(grid: np.ndarray, world: World) -> np.ndarray:
    """The world's cells from the BARN grid itself: BARN cell (r, c) is world cell (r, 34 + c), the corridor
    walls below it (as test_barn_geometry_and_placement establishes)."""
    occ = np.zeros(world.grid.shape, dtype=bool)
    occ[:, 34:34 + grid.shape[1]] = grid.astype(bool)
    occ[0, :34] = occ[-1, :34] = True
    return occ


def _barn_reachable(occ: np.ndarray, world: World, margin: float) -> bool:
    """Start → goal on the grid inflated by footprint + margin (disc against square, the field's edge a
    wall), 8-connected without corner cutting: the independent oracles of tests/oracles.py."""
    from oracles import inflate_disc, shortest_length

    from rna_bullet.importers import robot_footprint

    walled = np.pad(occ, 1, constant_values=True)
    blocked = inflate_disc(walled, robot_footprint() + margin, world.cell)[1:-1, 1:-1]
    return math.isfinite(shortest_length(blocked, world.start_cell, world.goal_cell))


@needs_bench
def test_all_barn_worlds_import_with_connected_endpoints_and_a_wider_margin_is_refused_where_it_disconnects():
    """Every BARN world at the default margin, and every 10th at 0.25 m: the importer accepts exactly the
    worlds whose start and goal the independent oracle finds connected, and refuses the others in one line."""
    grids = sorted((BENCH / "barn" / "grid_files").glob("grid_*.npy"), key=lambda p: int(p.stem.split("_")[1]))
    assert len(grids) >= 20
    for g in grids:
        imp = import_map(g)
        assert imp.world.robot.safety_margin == 0.05
        assert _barn_reachable(_barn_occupancy(np.load(g), imp.world), imp.world, 0.05), g.stem
    accepted = refused = 0
    for g in grids[::10]:
        world = import_map(g).world
        occ = _barn_occupancy(np.load(g), world)
        assert np.array_equal(static_occupancy(world), occ), g.stem  # what the robot drives in is that grid
        if _barn_reachable(occ, world, 0.25):
            assert import_map(g, margin=0.25).world.robot.safety_margin == 0.25
            accepted += 1
        else:
            with pytest.raises(WorldError) as exc:
                import_map(g, margin=0.25)
            assert "\n" not in str(exc.value) and g.name in str(exc.value)
            refused += 1
    assert accepted >= 3 and refused >= 3, (accepted, refused)  # both answers occur


# --------------------------------------------------------------------------- errors


def _err(tmp_path, text=None, **kw):
    with pytest.raises(WorldError) as exc:
        import_map(**kw)
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


def test_yaml_errors(tmp_path):
    (tmp_path / "m.pgm").write_bytes(b"P5\n2 2\n255\n" + bytes([254] * 4))
    base = {"image": "m.pgm", "resolution": "0.5", "origin": "[0, 0, 0]", "negate": "0", "occupied_thresh": "0.65", "free_thresh": "0.2"}

    def write(**changes):
        d = dict(base, **changes)
        y = tmp_path / "m.yaml"
        y.write_text("\n".join(f"{k}: {v}" for k, v in d.items() if v is not None) + "\n")
        return y

    cases = [
        ({"resolution": None}, "resolution: required field is missing"),
        ({"origin": "[0, 0, 0.5]"}, "origin[2]: yaw 0.5 rad is not supported"),
        ({"origin": "[0, 0]"}, "origin: must be a list [x, y, yaw]"),
        ({"negate": "2"}, "negate: must be 0 or 1"),
        ({"mode": "fancy"}, "mode: must be trinary, scale or raw"),
        ({"resolution": "-1"}, "resolution: must be positive"),
        ({"image": "nope.pgm"}, "no such image file"),
        ({"occupied_thresh": "1.5"}, "occupied_thresh: must lie in"),
    ]
    for changes, needle in cases:
        y = write(**changes)
        msg = _err(tmp_path, source=y, start=(0.2, 0.2), goal=(0.7, 0.7))
        assert needle in msg, (changes, msg)
        assert "m.yaml" in msg or "nope.pgm" in msg
    y = tmp_path / "n.yaml"
    y.write_text("image: m.pgm\norigin:\nresolution: 0.5\n")
    assert "origin: has no value" in _err(tmp_path, source=y)
    (tmp_path / "bad.pgm").write_bytes(b"P5\n4 4\n255\n" + bytes(3))
    y = write(image="bad.pgm")
    assert "bad.pgm: data: truncated" in _err(tmp_path, source=y, start=(0.2, 0.2), goal=(0.7, 0.7))


def test_endpoint_errors(tmp_path):
    m = tmp_path / "w.map"
    m.write_text("type octile\nheight 3\nwidth 5\nmap\n..@..\n..@..\n..@..\n")
    assert "is a blocked map cell" in _err(tmp_path, source=m, start=(2, 0), goal=(0, 0))
    assert "cannot be reached" in _err(tmp_path, source=m, start=(0, 0), goal=(4, 2))
    assert "outside the 5 x 3 map" in _err(tmp_path, source=m, start=(0, 0), goal=(9, 2))
    scen = tmp_path / "w.map.scen"
    scen.write_text("version 1\n0\tw.map\t5\t3\t0\t0\t1\t2\t2.41421356\n0\tother.map\t5\t3\t0\t0\t1\t2\t2\n")
    imp = import_map(m, scen=scen, problem=0)
    assert imp.world.start_cell == (0, 2) and imp.world.goal_cell == (1, 0)
    assert "problem 1: is for map 'other.map'" in _err(tmp_path, source=m, scen=scen, problem=1)
    assert "--problem: must be 0..1" in _err(tmp_path, source=m, scen=scen, problem=7)
    bad = tmp_path / "b.map"
    bad.write_text("type octile\nheight 2\nwidth 2\nmap\n.x\n..\n")
    assert "b.map: row 0: unknown terrain 'x' at column 1" in _err(tmp_path, source=bad, start=(0, 0), goal=(1, 1))
    # a fine grid: the robot's footprint + margin must clear obstacles
    (tmp_path / "f.pgm").write_bytes(b"P5\n20 20\n255\n" + bytes([254] * 400))
    (tmp_path / "f.yaml").write_text("image: f.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n")
    assert "closer than the robot's footprint + margin (0.220 m)" in _err(tmp_path, source=tmp_path / "f.yaml", start=(0.1, 0.1), goal=(0.5, 0.5))
    npy = tmp_path / "grid_3.npy"
    np.save(npy, np.zeros((5, 5), dtype=np.int64))
    assert "shape: a BARN grid is 30 x 30" in _err(tmp_path, source=npy)


def test_cli_errors_exit_2_one_line_no_traceback_no_output(tmp_path):
    m = tmp_path / "w.map"
    m.write_text("type octile\nheight 3\nwidth 5\nmap\n..@..\n..@..\n..@..\n")
    out = tmp_path / "w.toml"
    out.write_text("old\n")
    for args in (
        [str(m), "--start", "0,0", "--goal", "4,2"],  # unreachable
        [str(m), "--start", "0;0", "--goal", "4,2"],  # malformed point
        [str(tmp_path / "missing.yaml"), "--start", "0,0", "--goal", "1,1"],
        [str(m), "--start", "0,0", "--goal", "1,1", "--cell", "0.5"],  # finer than the map's cell
        [str(tmp_path / "x.png")],
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "rna_bullet.cli", "import", *args, "-o", str(out)], check=False, capture_output=True, text=True
        )
        assert proc.returncode == 2, (args, proc.stderr)
        assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("error: "), proc.stderr
        assert "Traceback" not in proc.stderr
        assert out.read_text() == "old\n"
    assert cli_main(["import", str(m), "--start", "0,0", "--goal", "1,1", "-o", str(out), "--quiet"]) == 0
    w = load_world(out)
    assert isinstance(w, World) and len(w.boxes) == 1 and w.boxes[0].size == (1.0, 3.0)
    assert not list(tmp_path.glob(".rna-tmp-*"))  # no temporary left behind


# --------------------------------------------------------------------------- limits: kinds, sizes and shapes before reading (issue 13)

YAML = "image: {image}\nresolution: {res}\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n"


def test_a_map_yaml_whose_image_is_a_directory_is_refused(tmp_path):
    (tmp_path / "imgdir").mkdir()
    (tmp_path / "m.yaml").write_text(YAML.format(image="imgdir", res=0.05))
    msg = _err(tmp_path, source=tmp_path / "m.yaml", start=(0.01, 0.01), goal=(0.05, 0.05))
    assert msg.endswith("m.yaml: image: imgdir is a directory, not an image file")


@pytest.mark.parametrize("res", ["1e-300", "1e308", "1" + "0" * 400])
def test_a_resolution_outside_the_limits_is_refused(tmp_path, res):
    (tmp_path / "m.pgm").write_bytes(b"P5\n2 2\n255\n" + bytes([254] * 4))
    (tmp_path / "m.yaml").write_text(YAML.format(image="m.pgm", res=res))
    msg = _err(tmp_path, source=tmp_path / "m.yaml", start=(0.0, 0.0), goal=(0.0, 0.0))
    assert "m.yaml: resolution: " in msg and ("lies outside the limits [0.0001, 10] m" in msg or "must be a finite number" in msg)


def test_a_pgm_header_claiming_10e11_pixels_is_refused_before_the_data_is_read(tmp_path):
    (tmp_path / "m.pgm").write_bytes(b"P5\n100000000000 1\n255\n" + bytes([254] * 4))
    (tmp_path / "m.yaml").write_text(YAML.format(image="m.pgm", res=0.05))
    msg = _err(tmp_path, source=tmp_path / "m.yaml", start=(0.0, 0.0), goal=(0.0, 0.0))
    assert "m.pgm: header: 100000000000 x 1 = 100,000,000,000 pixels exceed the limit of 16,000,000" in msg


def test_a_movingai_header_claiming_10e11_columns_is_refused_before_anything_is_allocated(tmp_path):
    import tracemalloc

    m = tmp_path / "wide.map"
    m.write_text("type octile\nheight 1\nwidth 100000000000\nmap\n....\n")
    tracemalloc.start()
    try:
        msg = _err(tmp_path, source=m, start=(0, 0), goal=(1, 0))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert "wide.map: width: 100000000000 x 1 = 100,000,000,000 map cells exceed the limit of 16,000,000" in msg
    assert peak < 10 * 2**20


@pytest.mark.parametrize("width", ["1" * 5000, "12x", "0x10", "-3"])
def test_a_movingai_width_that_is_no_plain_number_is_refused(tmp_path, width):
    m = tmp_path / "odd.map"
    m.write_text(f"type octile\nheight 1\nwidth {width}\nmap\n....\n")
    assert "odd.map: width: must be a positive whole number" in _err(tmp_path, source=m, start=(0, 0), goal=(1, 0))


def test_a_barn_npy_claiming_a_huge_shape_is_refused_from_its_header(tmp_path):
    hdr = "{'descr': '<i8', 'fortran_order': False, 'shape': (1000000, 1000000), }"
    hdr += " " * (118 - len(hdr) - 11) + "\n"
    path = tmp_path / "grid_7.npy"
    path.write_bytes(b"\x93NUMPY\x01\x00" + len(hdr).to_bytes(2, "little") + hdr.encode() + b"\0" * 64)
    assert _err(tmp_path, source=path).endswith("grid_7.npy: shape: a BARN grid is 30 x 30, got (1000000, 1000000)")


def test_a_resampled_grid_over_the_cell_limit_is_refused_before_it_is_made(tmp_path):
    m = tmp_path / "big.map"
    m.write_text("type octile\nheight 1500\nwidth 1500\nmap\n" + ("." * 1500 + "\n") * 1500)
    msg = _err(tmp_path, source=m, start=(0, 0), goal=(3, 3))
    assert "big.map: --cell: the world's grid of 1500 x 1500 = 2,250,000 cells of 1 m exceeds the limit of 2,000,000 cells" in msg


def test_an_imported_world_always_passes_check_even_from_a_long_file_name(tmp_path):
    m = tmp_path / (("n" * 220) + ".map")
    m.write_text("type octile\nheight 3\nwidth 5\nmap\n.....\n.....\n.....\n")
    out = tmp_path / "w.toml"
    assert cli_main(["import", str(m), "--start", "0,0", "--goal", "4,2", "-o", str(out), "--quiet"]) == 0
    w = load_world(out)
    assert len(w.name) <= 200 and w.name.startswith("nnn") and "..." in w.name


# --------------------------------------------------------------------------- map.yaml through PyYAML (issue 16)


def test_map_yaml_unknown_keys_are_warned_about_and_ignored_as_map_server_does(tmp_path):
    (tmp_path / "m.pgm").write_bytes(b"P5\n2 2\n255\n" + bytes([254] * 4))
    y = tmp_path / "m.yaml"
    y.write_text(YAML.format(image="m.pgm", res=0.5) + "colour: red\nextra: {nested: [1, 2]}\n")
    with pytest.warns(MapWarning) as caught:
        imp = import_map(y, start=(0.2, 0.2), goal=(0.7, 0.7))
    assert [str(w.message).split(": ")[1] for w in caught] == ["colour", "extra"]
    assert all("unknown field, ignored" in str(w.message) and "\n" not in str(w.message) for w in caught)
    assert imp.world.size == (1.0, 1.0) and not imp.world.boxes  # the map itself, all free
    proc = subprocess.run([sys.executable, "-m", "rna_bullet.cli", "import", str(y), "--start", "0.2,0.2", "--goal", "0.7,0.7",
                           "-o", str(tmp_path / "w.toml")], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    assert [line.split(": ")[0] for line in proc.stderr.splitlines()] == ["warning", "warning"]
    assert load_world(tmp_path / "w.toml").size == (1.0, 1.0)


@pytest.mark.parametrize("text, needle", [
    (YAML.format(image="m.pgm", res=0.5) + "resolution: 0.25\n", "resolution: given twice (lines 2 and 7)"),
    ("image: m.pgm\nresolution: [0.5\n", "line 3: not valid YAML"),
    ("- image: m.pgm\n", "must be a mapping of 'key: value' fields (line 1)"),
    ("image: !!python/object/apply:os.system [echo]\n", "not valid YAML"),
    ("resolution: " + "1" * 5000 + "\n", "an integer of more than 4300 digits"),
    ("a: " + "[" * 5000 + "]" * 5000 + "\n", "nested too deeply"),
])
def test_map_yaml_that_is_not_a_flat_mapping_is_refused_in_one_line(tmp_path, text, needle):
    y = tmp_path / "m.yaml"
    y.write_text(text)
    msg = _err(tmp_path, source=y, start=(0.2, 0.2), goal=(0.7, 0.7))
    assert needle in msg and msg.startswith(str(y)), msg


def test_map_yaml_block_lists_and_exponent_numbers_read_as_map_server_reads_them(tmp_path):
    (tmp_path / "m.pgm").write_bytes(b"P5\n2 2\n255\n" + bytes([254] * 4))
    y = tmp_path / "m.yaml"
    y.write_text("image: m.pgm\nresolution: 5e-1\norigin:\n  - -1.0\n  - 2e0\n  - 0\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    imp = import_map(y, start=(-0.8, 2.2), goal=(-0.3, 2.7))
    assert imp.source_cell == 0.5 and imp.shift == (1.0, -2.0)
    assert imp.world.start_cell == (0, 0) and imp.world.goal_cell == (1, 1)
