"""Property-based tests (hypothesis): whatever a world file or an importer input holds, loading it gives a
World or one line naming the file, never another exception; accepted worlds keep the limits, round-trip,
and run. Plus the quick CI run of scripts/fuzz_worlds.py (the long one is run by hand: see its docstring)."""

from __future__ import annotations

import datetime
import io
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rna_bullet.episode import RunConfig, run
from rna_bullet.importers import import_map
from rna_bullet.result import validate_result_dict
from rna_bullet.world import (
    MAX_GRID_CELLS,
    MAX_INFLATION_CELLS,
    MAX_LENGTH,
    MAX_MOVER_SPEED,
    MAX_ROBOT_SPEED,
    MAX_TIME_LIMIT,
    MIN_CELL,
    MIN_ROBOT_SPEED,
    WorldError,
    dump_world,
    load_world,
    printable,
    world_from_dict,
)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
from fuzz_worlds import Raw, toml_text

FAST = settings(max_examples=120, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

# --------------------------------------------------------------------------- strategies

edge_numbers = st.one_of(
    st.sampled_from([0, -0.0, 1, -1, 2**53 + 1, 10**400, -(10**400), 1e308, -1e308, 5e-324, math.inf, -math.inf, math.nan,
                     1e-9, 1e9, MAX_LENGTH, MAX_LENGTH * 1.001, MIN_CELL * 0.999, MIN_ROBOT_SPEED, MAX_ROBOT_SPEED, MAX_MOVER_SPEED * 1.01,
                     MAX_TIME_LIMIT * 1.01]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.builds(Raw, st.integers(4301, 4500).map(lambda n: "9" * n)),  # tomllib's digit limit
    st.builds(Raw, st.integers(900, 2500).map(lambda d: "[" * d + "]" * d)),  # nesting beyond the parser's recursion
)
scalars = st.one_of(edge_numbers, st.booleans(), st.text(max_size=30), st.datetimes(min_value=datetime.datetime(1900, 1, 1)))
values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=3), max_leaves=8)
odd_keys = st.one_of(st.text(min_size=1, max_size=20), st.just("k" * 100_000), st.just("new\nline"), st.sampled_from(["colour", "Size", "size "]))


def _clear_of_endpoints(box: dict, w: dict, cell: float) -> bool:
    """Whether the box's circumscribed disc keeps off the start's and the goal's cell squares."""
    reach = math.hypot(*box["size"]) / 2
    for p in (w["start"], w["goal"]):
        lo = [math.floor(v / cell) * cell for v in p]
        dx = max(lo[0] - box["center"][0], 0.0, box["center"][0] - lo[0] - cell)
        dy = max(lo[1] - box["center"][1], 0.0, box["center"][1] - lo[1] - cell)
        if math.hypot(dx, dy) <= reach:
            return False
    return True


@st.composite
def valid_worlds(draw, max_cells: int = MAX_GRID_CELLS):
    """Worlds that load (start, goal and a few shapes well apart), small enough to run quickly."""
    cell = draw(st.sampled_from([0.25, 0.5, 1.0]))
    sx = draw(st.floats(3.0, 20.0)).__round__(2)
    sy = draw(st.floats(3.0, 20.0)).__round__(2)
    w = {"size": [sx, sy], "cell": cell, "start": [0.5 * cell, 0.5 * cell], "goal": [sx - 0.5 * cell, sy - 0.5 * cell]}
    if draw(st.booleans()):
        w["robot"] = {"speed": draw(st.floats(MIN_ROBOT_SPEED, MAX_ROBOT_SPEED)), "visual_range": draw(st.integers(1, min(8, int(max(sx, sy) // cell)))),
                      "vd_shape": draw(st.sampled_from(["square", "circle"])), "neighbourhood": draw(st.sampled_from([4, 8]))}
    # a box's centre is at least 0.4·sx − δ along x from the start's and the goal's cells, so a box of side
    # below √2 of that, turned any way, stays clear of both (a larger one may cover the goal's cell at sx = 3)
    side = min(1.0, 0.99 * math.sqrt(2) * (0.4 * sx - cell))
    w["box"] = [{"center": [draw(st.floats(0.4, 0.6)) * sx, draw(st.floats(0.2, 0.8)) * sy],
                 "size": [draw(st.floats(0.1, side)), draw(st.floats(0.1, side))], "yaw": draw(st.floats(-90, 90))}
                for _ in range(draw(st.integers(0, 3)))]
    w["box"] = [b for b in w["box"] if _clear_of_endpoints(b, w, cell)]  # start and goal must stay free to load
    w["mover"] = [{"radius": draw(st.floats(0.1, 0.4)), "speed": draw(st.floats(0.1, MAX_MOVER_SPEED)),
                   "path": [[0.5 * sx, 0.3 * sy], [0.5 * sx, 0.7 * sy]]} for _ in range(draw(st.integers(0, 2)))]
    w["walls"] = draw(st.booleans())
    return {k: v for k, v in w.items() if v != []}


@st.composite
def mutated_worlds(draw):
    """A valid world with 1-3 mutations: a field set to an edge value or any value, removed, or an odd key added."""
    w = draw(valid_worlds())
    for _ in range(draw(st.integers(1, 3))):
        tables = [w] + [v for v in w.values() if isinstance(v, dict)] + [e for v in w.values() if isinstance(v, list) for e in v if isinstance(e, dict)]
        table = draw(st.sampled_from(tables))
        op = draw(st.integers(0, 2))
        if op == 0 and table:
            table[draw(st.sampled_from(sorted(table)))] = draw(st.one_of(edge_numbers, values))
        elif op == 1 and table:
            del table[draw(st.sampled_from(sorted(table)))]
        else:
            table[draw(odd_keys)] = draw(values)
    return w


def one_line_naming(path, exc: WorldError) -> None:
    msg = str(exc)
    assert "\n" not in msg and "\r" not in msg
    assert msg.startswith(printable(str(path), 200) + ": ")
    assert len(msg) < 1000


# --------------------------------------------------------------------------- world files


@FAST
@given(w=mutated_worlds())
def test_any_world_file_loads_or_is_refused_in_one_line_naming_the_file(tmp_path, w):
    path = tmp_path / "fuzz.toml"
    path.write_text(toml_text(w), encoding="utf-8")
    try:
        world = load_world(path)
    except WorldError as exc:
        one_line_naming(path, exc)
    else:  # accepted: every limit holds
        nx, ny = world.grid.shape
        assert nx * ny <= MAX_GRID_CELLS
        assert MIN_ROBOT_SPEED <= world.robot.speed <= MAX_ROBOT_SPEED
        assert all(0 < m.speed <= MAX_MOVER_SPEED for m in world.movers)
        assert (0.17 + world.robot.safety_margin) / world.cell <= MAX_INFLATION_CELLS + 1e-9
        assert world.effective_time_limit <= MAX_TIME_LIMIT


@FAST
@given(data=st.binary(max_size=400))
def test_any_bytes_load_or_are_refused_in_one_line(tmp_path, data):
    path = tmp_path / "bytes.toml"
    path.write_bytes(data)
    try:
        load_world(path)
    except WorldError as exc:
        one_line_naming(path, exc)


@FAST
@given(data=st.dictionaries(st.text(max_size=12), values, max_size=6), base=valid_worlds())
def test_world_from_dict_takes_any_parsed_value_without_raising_anything_else(data, base):
    try:
        world_from_dict({**base, **data}, file="x.toml")
    except WorldError as exc:
        one_line_naming("x.toml", exc)


@FAST
@given(w=valid_worlds())
def test_accepted_worlds_round_trip_through_dump_world(tmp_path, w):
    path = tmp_path / "w.toml"
    path.write_text(toml_text(w))
    world = load_world(path)
    again = tmp_path / "again.toml"
    again.write_text(dump_world(world))
    back = load_world(again)
    assert back.grid.shape == world.grid.shape and len(back.boxes) == len(world.boxes) and len(back.movers) == len(world.movers)
    assert back.start == pytest.approx(world.start, abs=1e-6) and back.goal == pytest.approx(world.goal, abs=1e-6)


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(w=valid_worlds(), planner=st.sampled_from(["rna", "dstar-lite"]))
def test_accepted_worlds_give_a_valid_result_in_a_short_grid_run(w, planner):
    world = world_from_dict(w)
    result = run(world, planner=planner, mode="grid", config=RunConfig(max_decisions=15))
    assert validate_result_dict(result.to_dict()) == []  # min_clearance a number, two or more samples, ...


@FAST
@given(text=st.text(max_size=400), limit=st.integers(10, 300))
def test_printable_is_one_line_and_bounded(text, limit):
    out = printable(text, limit)
    assert out.isprintable() and len(out) <= limit


# --------------------------------------------------------------------------- importer inputs


def _import_refused_or_ok(path, **kw) -> None:
    try:
        import_map(path, **kw)
    except WorldError as exc:
        assert "\n" not in str(exc) and len(str(exc)) < 1000


@FAST
@given(header=st.lists(st.sampled_from(["type octile", "type hex", "height 3", "width 4", "height 100000000000", "width ²",
                                        "width 00", "height -1", "map", "weird line", "width " + "9" * 5000]), max_size=6),
       rows=st.lists(st.text(alphabet=".@TGx é", max_size=6), max_size=5))
def test_movingai_maps_import_or_are_refused_in_one_line(tmp_path, header, rows):
    path = tmp_path / "m.map"
    path.write_text("\n".join(header + rows) + "\n", encoding="utf-8")
    _import_refused_or_ok(path, start=(0, 0), goal=(1, 0))


@FAST
@given(shape=st.lists(st.sampled_from([0, 1, 30, 10**6, 2**40]), min_size=0, max_size=3), descr=st.sampled_from(["<i8", "|b1", "<f8", "|O", "<U3"]),
       tail=st.binary(max_size=64))
def test_barn_npy_headers_are_checked_before_the_data_is_read(tmp_path, shape, descr, tail):
    hdr = f"{{'descr': '{descr}', 'fortran_order': False, 'shape': {tuple(shape)}, }}"
    hdr += " " * (118 - len(hdr) - 11) + "\n"
    path = tmp_path / "grid_3.npy"
    path.write_bytes(b"\x93NUMPY\x01\x00" + len(hdr).to_bytes(2, "little") + hdr.encode() + tail)
    _import_refused_or_ok(path)


@FAST
@given(lines=st.lists(st.sampled_from(["image: m.pgm", "image: .", "image: missing.pgm", "resolution: 0.05", "resolution: 1e-300",
                                       "resolution: 1e308", "resolution: " + "1" * 500, "origin: [0, 0, 0]", "origin: [1e400, 0, 0]",
                                       "negate: 0", "negate: 2", "occupied_thresh: 0.65", "free_thresh: 0.2", "mode: raw", "mode: [a]",
                                       "  nested: 1", "a: {b: 1}", "x" * 3000 + ": 1"]), max_size=9),
       pgm=st.sampled_from([b"P5\n3 2\n255\n" + bytes([254] * 6), b"P5\n100000000000 1\n255\n\xfe", b"P2\n2 1\n255\n254 0\n", b"P6\n", b""]))
@pytest.mark.filterwarnings("ignore::rna_bullet.importers.MapWarning")  # unknown keys ("a", "nested") are ignored with a warning
def test_ros_maps_import_or_are_refused_in_one_line(tmp_path, lines, pgm):
    (tmp_path / "m.pgm").write_bytes(pgm)
    path = tmp_path / "map.yaml"
    path.write_text("\n".join(lines) + "\n")
    _import_refused_or_ok(path, start=(0.01, 0.01), goal=(0.12, 0.07))


def test_object_npy_is_never_unpickled(tmp_path):
    buf = io.BytesIO()
    grid = np.full((30, 30), None, dtype=object)
    grid[0, 0] = _Marker()
    np.save(buf, grid, allow_pickle=True)
    path = tmp_path / "grid_5.npy"
    path.write_bytes(buf.getvalue())
    _Marker.unpickled = False
    with pytest.raises(WorldError, match="dtype"):
        import_map(path)
    assert _Marker.unpickled is False


class _Marker:
    unpickled = False

    def __setstate__(self, state):
        type(self).unpickled = True


# --------------------------------------------------------------------------- the script, quickly


def test_fuzz_script_quick_run_finds_no_traceback_hang_or_bad_refusal():
    """CI's quick version of scripts/fuzz_worlds.py: 80 generated files, each in a memory-capped child."""
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "fuzz_worlds.py"), "80", "--seed", "7", "--quiet", "--timeout", "60"],
                         capture_output=True, text=True, check=False, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "tracebacks 0, hangs over 60 s 0, crashes 0, bad refusals 0, bad results 0" in res.stdout
