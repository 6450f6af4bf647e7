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

BARN's robot (a Jackal) is larger than ours: the planners inflate the
0.15 m grid by the footprint (0.17 m) + ``[robot] safety_margin`` (default 0.05 m).
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np

from ..world import Box, Cylinder, RobotConfig, World, WorldError, read_input, static_occupancy
from . import MAX_NPY_BYTES, check_cell, check_margin, finish

BARN_CELL = 0.15
CYLINDER_RADIUS = 0.075
SHIFT = (4.5, 0.0)
FIELD = (4.5, 14.1)
START = (-2.25, 3.0)
GOAL = (-2.25, 13.0)
START_YAW = 90.0
GRID_SHAPE = (30, 30)


def cylinder_center(r: int, c: int) -> tuple[float, float]:
    """BARN coordinates of grid cell (r, c)."""
    return (-4.425 + BARN_CELL * r, 5.175 + BARN_CELL * c)


def read_grid(path: Path) -> np.ndarray:
    """The 30 x 30 grid of a grid_N.npy. The .npy header (shape, dtype) is read and checked first, so a
    file that claims a huge shape or holds objects is refused before its data is read; never unpickled."""
    file = str(path)
    raw = read_input(path, MAX_NPY_BYTES, "BARN grid_N.npy file")
    fh = io.BytesIO(raw)
    try:
        version = np.lib.format.read_magic(fh)
        read_header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        shape, _fortran, dtype = read_header(fh)
    except (ValueError, OSError, EOFError, SyntaxError, RecursionError, TypeError) as exc:
        raise WorldError(file, "", f"not a numpy .npy array ({str(exc)[:60]})") from None
    if tuple(shape) != GRID_SHAPE:
        raise WorldError(file, "shape", f"a BARN grid is {GRID_SHAPE[0]} x {GRID_SHAPE[1]}, got {tuple(shape)}")
    if dtype.hasobject or dtype.kind not in "biu":
        raise WorldError(file, "dtype", f"a BARN grid holds integers 0 and 1, got dtype {dtype}")
    try:
        grid = np.load(io.BytesIO(raw), allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise WorldError(file, "", f"not a numpy .npy array ({str(exc)[:60]})") from None
    if not np.isin(grid, (0, 1)).all():
        raise WorldError(file, "values", "a BARN grid holds 0 (free) and 1 (obstacle) only")
    return grid.astype(bool)


def import_barn(path, *, cell=None, start=None, goal=None, margin=None, name=None) -> object:
    path = Path(path)
    file = str(path)
    grid = read_grid(path)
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
        robot=RobotConfig(safety_margin=margin),
        boxes=walls,
        cylinders=cylinders,
        source=file,
        description=(
            f"BARN world {path.stem} (Perille et al. 2020): cylinders r = 0.075 m on BARN's 0.15 m grid, "
            f"corridor walls; world = BARN + ({sx:g}, {sy:g}) m; start {list(src_start)}, goal {list(src_goal)} in BARN coordinates"
        ),
        tags=("imported", "barn"),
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
        (f"shift: world = BARN + ({sx:g}, {sy:g}) m; BARN grid cell (r, c) → world cell (r, 34 + c) at 0.15 m",),
    )
