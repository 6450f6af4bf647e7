"""BARN worlds (Perille, Truong, Xiao, Stone, SSRR 2020): ``grid_N.npy`` → world files.

BARN's geometry (its Gazebo worlds, checked on all of the benchmark's worlds):
grid cell (r, c) with value 1 is a cylinder of radius 0.075 m at
x = −4.425 + 0.15·r, y = 5.175 + 0.15·c; rows 0 and 29 are the side walls of
the obstacle field; corridor walls run at x = −0.075 and x = −4.425 for
y in [0, 5.1]. The robot starts at (−2.25, 3.0) facing +y; the goal is
(−2.25, 13.0).

Placement: world = BARN + (4.5, 0). The field is [0, 4.5] × [0, 14.1] m: its
x range is exactly the outer faces of the two side walls (so the field's own
boundary walls touch them) and it reaches 1.1 m past the goal. With the
default 0.15 m cell the grid is BARN's: grid cell (r, c) is world cell
(r, 34 + c). The corridor walls are boxes 0.15 m thick (the width of a wall
cell) from y = 0 to 5.1. The start (2.25, 3.0) lies on a cell corner; as for
every world, the robot spawns at its cell's centre (2.325, 3.075).

BARN's robot is a Jackal (``--robot jackal``, 0.508 x 0.430 m, a 270° lidar);
by default the world keeps the disc (0.17 m). The planners inflate the 0.15 m
grid by the robot's inscribed radius + ``[robot] safety_margin`` (default 0.05 m).

The reference path for the challenge's metric (rna_bullet/barn.py) is
``path_N.npy``: given with ``reference`` (``--path``), or found beside the
grid as ``../path_files/path_N.npy`` (the benchmark's layout). With it, and
BARN's own start and goal, the world gets ``[barn] reference_length``.
"""

from __future__ import annotations

import io
import re
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..barn import GOAL, START, optimal_time, reference_length
from ..world import BarnConfig, Box, Cylinder, RobotConfig, World, WorldError, read_input, static_occupancy
from .common import MAX_NPY_BYTES, check_cell, check_margin, finish

BARN_CELL = 0.15
CYLINDER_RADIUS = 0.075
SHIFT = (4.5, 0.0)
FIELD = (4.5, 14.1)
START_YAW = 90.0
GRID_SHAPE = (30, 30)
MAX_PATH_CELLS = GRID_SHAPE[0] * GRID_SHAPE[1]  # a path_N.npy visits each cell at most once (its first point twice)


def cylinder_center(r: int, c: int) -> tuple[float, float]:
    """BARN coordinates of grid cell (r, c)."""
    return (-4.425 + BARN_CELL * r, 5.175 + BARN_CELL * c)


def _read_npy(path: Path, what: str, check_header) -> np.ndarray:
    """An integer .npy array, its header (shape, dtype) read and given to ``check_header(shape)`` first, so
    a file that claims a huge shape or holds objects is refused before its data is read; never unpickled."""
    file = str(path)
    raw = read_input(path, MAX_NPY_BYTES, what)
    fh = io.BytesIO(raw)
    try:
        version = np.lib.format.read_magic(fh)
        read_header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        shape, _fortran, dtype = read_header(fh)
    except (ValueError, OSError, EOFError, SyntaxError, RecursionError, TypeError) as exc:
        raise WorldError(file, "", f"not a numpy .npy array ({str(exc)[:60]})") from None
    check_header(tuple(shape))
    if dtype.hasobject or dtype.kind not in "biu":
        raise WorldError(file, "dtype", f"{what} holds integers, got dtype {dtype}")
    try:
        return np.load(io.BytesIO(raw), allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise WorldError(file, "", f"not a numpy .npy array ({str(exc)[:60]})") from None


def read_grid(path: Path) -> np.ndarray:
    """The 30 x 30 grid of a grid_N.npy (0 free, 1 obstacle)."""
    file = str(path)

    def check(shape):
        if shape != GRID_SHAPE:
            raise WorldError(file, "shape", f"a BARN grid is {GRID_SHAPE[0]} x {GRID_SHAPE[1]}, got {shape}")

    grid = _read_npy(path, "a BARN grid_N.npy file", check)
    if not np.isin(grid, (0, 1)).all():
        raise WorldError(file, "values", "a BARN grid holds 0 (free) and 1 (obstacle) only")
    return grid.astype(bool)


def read_path(path: Path) -> np.ndarray:
    """The reference path of a path_N.npy: (N, 2) grid cells (row, column) of the 30 x 30 grid, N ≥ 2."""
    file = str(path)

    def check(shape):
        if len(shape) != 2 or shape[1] != 2 or not 2 <= shape[0] <= MAX_PATH_CELLS + 1:
            raise WorldError(file, "shape", f"a BARN reference path is (N, 2) cells with 2 <= N <= {MAX_PATH_CELLS + 1}, got {shape}")

    cells = _read_npy(path, "a BARN path_N.npy file", check)
    if not ((cells >= 0) & (cells < np.array(GRID_SHAPE))).all():
        raise WorldError(file, "values", f"a BARN reference path holds cells (row, column) of the {GRID_SHAPE[0]} x {GRID_SHAPE[1]} grid")
    return cells.astype(np.int64)


def reference_file(grid_path: Path) -> Path | None:
    """``../path_files/path_N.npy`` beside ``grid_files/grid_N.npy`` (the benchmark's layout), if it exists."""
    m = re.fullmatch(r"grid_(\d+)", grid_path.stem)
    if m is None:
        return None
    candidate = grid_path.parent.parent / "path_files" / f"path_{m.group(1)}.npy"
    return candidate if candidate.is_file() else None


def import_barn(path, *, cell=None, start=None, goal=None, margin=None, name=None, robot: RobotConfig | None = None,
                reference=None) -> object:
    path = Path(path)
    file = str(path)
    grid = read_grid(path)
    if reference is not None and (start is not None or goal is not None):
        raise WorldError(str(reference), "--path", "the reference path is for BARN's own start and goal: give --path or --start/--goal")
    if reference is None and start is None and goal is None:
        reference = reference_file(path)
    barn = None
    notes = ()
    if reference is not None:
        length = reference_length(read_path(Path(reference)))
        barn = BarnConfig(reference_length=round(length, 6))
        notes = (f"reference path {Path(reference).name}: {length:.3f} m with BARN's start and goal, OT = {optimal_time(length):.3f} s at 2 m/s",)
    cell = check_cell(cell, BARN_CELL, file)
    margin = check_margin(margin, file)
    m = re.search(r"(\d+)", path.stem)
    name = name or (f"barn_{m.group(1)}" if m else path.stem)
    sx, sy = SHIFT
    cylinders = tuple(
        Cylinder(center=(round(x + sx, 6), round(y + sy, 6)), radius=CYLINDER_RADIUS)
        for (r, c) in np.argwhere(grid).tolist()
        for x, y in (cylinder_center(r, c),)
    )
    walls = tuple(
        Box(center=(round(x + sx, 6), 2.55 + sy), size=(BARN_CELL, 5.1)) for x in (-4.425, -0.075)
    )
    src_start = START if start is None else start
    src_goal = GOAL if goal is None else goal
    w_start = (src_start[0] + sx, src_start[1] + sy)
    w_goal = (src_goal[0] + sx, src_goal[1] + sy)
    for fieldname, p, q in (("--start", w_start, src_start), ("--goal", w_goal, src_goal)):
        if not (0 <= p[0] < FIELD[0] and 0 <= p[1] < FIELD[1]):
            raise WorldError(file, fieldname, f"({q[0]:g}, {q[1]:g}) lies outside the field [-4.5, 0) x [0, 14.1) (BARN coordinates)")
    world = World(
        name=name,
        size=FIELD,
        start=w_start,
        goal=w_goal,
        cell=cell,
        start_yaw=START_YAW if start is None and goal is None else None,
        robot=replace(robot or RobotConfig(), safety_margin=margin),
        boxes=walls,
        cylinders=cylinders,
        source=file,
        description=(
            f"BARN world {path.stem} (Perille et al. 2020): cylinders r = 0.075 m on BARN's 0.15 m grid, "
            f"corridor walls; world = BARN + ({sx:g}, {sy:g}) m; start {list(src_start)}, goal {list(src_goal)} in BARN coordinates"
        ),
        tags=("imported", "barn"),
        barn=barn,
    )
    occ = static_occupancy(world)
    return finish(
        world,
        occ,
        file,
        SHIFT,
        BARN_CELL,
        margin,
        "--start",
        "--goal",
        lambda x, y, c: f"({x:g}, {y:g}) (BARN coordinates; cell {c})",
        (f"shift: world = BARN + ({sx:g}, {sy:g}) m; BARN grid cell (r, c) → world cell (r, 34 + c) at 0.15 m", *notes),
    )
