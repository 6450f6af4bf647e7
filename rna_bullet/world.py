"""World files (docs/world-format.md): TOML → frozen dataclasses, validation, and mover motion.

Everything here is pure Python/numpy: the simulation builds bodies from a
:class:`World`, the grid-world mode and the tests use its geometry, and the
navigator never sees it (it learns obstacles from its own scans).
"""

from __future__ import annotations

import difflib
import itertools
import json
import math
import os
import reprlib
import stat
import tomllib
import unicodedata
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from .constants import MAX_RAYS, PHYSICS_HZ, WALL_HEIGHT, WALL_THICKNESS, ray_start_offset
from .grid import GridSpec
from .robot_model import RobotGeometry
from .text import printable

SHIPPED_WORLDS = Path(__file__).resolve().parent / "worlds"

DEFAULT_CELL = 0.5
DEFAULT_HEIGHT = 1.0
DEFAULT_SPEED = 0.5
DEFAULT_VISUAL_RANGE = 6
DEFAULT_SAFETY_MARGIN = 0.05


# --------------------------------------------------------------------------- limits
# Documented in docs/world-format.md, "Limits": each keeps a run's memory and time bounded
# (a run on the largest grid stays under 600 MB; see the section for the measurements).

MAX_FILE_BYTES = 2 * 2**20  # a world file (parsing takes about 2.5 s per MiB)
MAX_GRID_CELLS = 2_000_000  # nx · ny of the δ-grid
MIN_CELL, MAX_CELL = 0.01, 10.0  # δ, metres
MIN_LENGTH, MAX_LENGTH = 0.001, 100_000.0  # sizes, radii: at least; every length and coordinate: at most (metres)
MAX_HEIGHT = 100.0  # metres
MIN_ROBOT_SPEED, MAX_ROBOT_SPEED = 0.05, 2.0  # V_R, m/s
MAX_MOVER_SPEED = 5.0  # m/s
MAX_SAFETY_MARGIN = 1.0  # metres
MAX_INFLATION_CELLS = 10  # (footprint + safety_margin) / δ: the planners' inflation radius in cells
MIN_TIME_LIMIT, MAX_TIME_LIMIT = 0.1, 36_000.0  # simulated seconds (also caps the default)
MAX_OBSTACLES = 20_000  # boxes + cylinders
MAX_MOVERS = 100
MAX_WAYPOINTS = 100  # per mover
MAX_NAME = 200  # characters of the name and of each tag
MAX_TAGS = 64
MAX_DESCRIPTION = 10_000  # characters


class WorldError(ValueError):
    """A world file that cannot be used; the message is one line: file: field: problem.

    The parts are made printable and shortened (:func:`printable`), so an odd file name or a
    100,000-character key still gives one short line.
    """

    def __init__(self, file: str, fieldname: str, problem: str):
        self.file, self.field, self.problem = file, fieldname, problem
        where = f"{printable(file, 200)}: " + (f"{printable(fieldname, 80)}: " if fieldname else "")
        super().__init__(where + printable(problem, 400))


@dataclass(frozen=True)
class RobotConfig:
    """The [robot] table: the navigator's speed and visual domain (paper Section 2), and which robot it is.

    ``model`` is a shipped robot's name ("disc", "jackal") or the absolute path of a URDF (the loader
    resolves a path relative to the world file); :attr:`World.robot_model` reads it (robot_model.py).
    """

    speed: float = DEFAULT_SPEED
    visual_range: int = DEFAULT_VISUAL_RANGE
    vd_shape: str = "square"
    neighbourhood: int = 8
    safety_margin: float = DEFAULT_SAFETY_MARGIN
    model: str = "disc"


@dataclass(frozen=True)
class BarnConfig:
    """The [barn] table of an imported BARN world: what the challenge's metric needs (rna_bullet/barn.py)."""

    reference_length: float  # metres: BARN's reference path (path_N.npy) with its start and goal added at its ends


@dataclass(frozen=True)
class SensorConfig:
    """The [sensor] table: the planar lidar (ALGORITHM.md Section 2) and its imperfections.

    The one place of the sensor's defaults: the lidar (sim/lidar.py), the runner
    and the command line start from a world's :class:`SensorConfig` and override it.
    """

    rays: int = 360  # rays per 360° sweep
    rate: float = 10.0  # scans per second; divides the physics rate
    range: float | None = None  # metres from the robot's base; None: the visual domain's reach (LidarConfig.for_world)
    height: float = 0.2  # metres above the ground: below every obstacle's top (default height 1 m)
    range_sigma: float = 0.0  # Gaussian range noise, metres
    dropout: float = 0.0  # fraction of rays that return nothing
    fov: float = 360.0  # degrees of the sweep, centred on the robot's heading (the Jackal's lidar: 270)

    @property
    def noisy(self) -> bool:
        """Does the seed change what the robot senses? (Only the noise and the dropout draw on it.)"""
        return self.range_sigma > 0 or self.dropout > 0


@dataclass(frozen=True)
class Box:
    center: tuple[float, float]
    size: tuple[float, float]
    yaw: float = 0.0
    height: float = DEFAULT_HEIGHT

    def corners(self) -> np.ndarray:
        """The four corners in the plane, counter-clockwise, shape (4, 2)."""
        c, s = math.cos(math.radians(self.yaw)), math.sin(math.radians(self.yaw))
        hx, hy = self.size[0] / 2, self.size[1] / 2
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.asarray(self.center)


@dataclass(frozen=True)
class Cylinder:
    center: tuple[float, float]
    radius: float
    height: float = DEFAULT_HEIGHT


@dataclass(frozen=True)
class Mover:
    """A cylinder moved by script along a polyline (docs/world-format.md, [[mover]]): position is a pure function of t."""

    radius: float
    path: tuple[tuple[float, float], ...]
    speed: float
    mode: str = "pingpong"
    phase: float = 0.0
    height: float = DEFAULT_HEIGHT

    @cached_property
    def _walk(self) -> tuple[tuple[tuple[float, float], ...], tuple[float, ...]]:
        """The walked polyline (closed for "loop") and the arc length at each of its vertices."""
        pts = list(self.path) + ([self.path[0]] if self.mode == "loop" else [])
        ends = [0.0]
        for a, b in itertools.pairwise(pts):
            ends.append(ends[-1] + math.hypot(b[0] - a[0], b[1] - a[1]))
        return tuple(pts), tuple(ends)

    @property
    def length(self) -> float:
        """Length L of the walked polyline (the closed polygon for "loop")."""
        return self._walk[1][-1]

    @cached_property
    def _table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The walk as arrays: vertices, arc length at each, and per segment the one a point on it is placed
        on (itself, or the next with a length: a repeated waypoint makes a segment of none)."""
        pts, ends = self._walk
        vertices, arc = np.array(pts, dtype=float), np.array(ends, dtype=float)
        placed = np.arange(len(pts) - 1)
        for k in range(len(pts) - 3, -1, -1):
            if arc[k + 1] - arc[k] == 0.0:
                placed[k] = placed[k + 1]
        return vertices, arc, placed

    def _arcs(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Arc length along the polyline at times t, and the direction of travel (+1/−1)."""
        length = self.length
        s = self.phase + self.speed * t
        if self.mode == "loop":
            return s % length, np.ones_like(s)
        s = s % (2 * length)
        back = s > length
        return np.where(back, 2 * length - s, s), np.where(back, -1.0, 1.0)

    def _locate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The points at arc lengths s, and the unit directions of their segments ((0, 0) on one of no length)."""
        vertices, arc, placed = self._table
        k = placed[np.clip(np.searchsorted(arc, s, side="left") - 1, 0, len(vertices) - 2)]
        a, b = vertices[k], vertices[k + 1]
        seg = arc[k + 1] - arc[k]
        none = seg == 0.0
        seg = np.where(none, 1.0, seg)
        u = (s - arc[k]) / seg
        xy = a + u[:, None] * (b - a)
        d = (b - a) / seg[:, None]
        if none.any():
            xy[none], d[none] = a[none], 0.0
        return xy, d

    def positions(self, t) -> np.ndarray:
        """The points at arc length phase + speed·t for an array of times, (N, 2): back and forth
        ("pingpong") or around ("loop")."""
        return self._locate(self._arcs(np.asarray(t, dtype=float).reshape(-1))[0])[0]

    def position(self, t: float) -> tuple[float, float]:
        """The point at time t (:meth:`positions` of one time)."""
        x, y = self.positions(t)[0].tolist()
        return x, y

    def velocity(self, t: float) -> tuple[float, float]:
        """The mover's velocity at time t (the derivative of :meth:`position`)."""
        s, sign = self._arcs(np.array([float(t)]))
        _, d = self._locate(s)
        vx, vy = (sign[0] * self.speed * d[0]).tolist()
        return vx, vy


@dataclass(frozen=True)
class World:
    """A validated world file."""

    name: str
    size: tuple[float, float]
    start: tuple[float, float]
    goal: tuple[float, float]
    cell: float = DEFAULT_CELL
    start_yaw: float | None = None
    walls: bool = True
    time_limit: float | None = None
    robot: RobotConfig = field(default_factory=RobotConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    boxes: tuple[Box, ...] = ()
    cylinders: tuple[Cylinder, ...] = ()
    movers: tuple[Mover, ...] = ()
    source: str = "<memory>"
    description: str = ""
    tags: tuple[str, ...] = ()  # e.g. "trap", "dynamic": what the world is meant to exercise
    barn: BarnConfig | None = None  # BARN's reference length, for the challenge's metric

    @cached_property
    def robot_model(self):
        """The :class:`~rna_bullet.robot_model.RobotModel` of ``[robot] model`` (read once per World)."""
        from .robot_model import load_model

        return load_model(self.robot.model)

    @property
    def grid(self) -> GridSpec:
        return GridSpec.for_field(self.size, self.cell)

    @property
    def start_cell(self) -> tuple[int, int]:
        return self.grid.cell_of(self.start)

    @property
    def goal_cell(self) -> tuple[int, int]:
        return self.grid.cell_of(self.goal)

    @property
    def spawn_point(self) -> tuple[float, float]:
        """Where the robot starts: the centre of the start cell."""
        return self.grid.center(self.start_cell)

    @property
    def spawn_yaw(self) -> float:
        """Initial heading in degrees: start_yaw, or facing the goal."""
        if self.start_yaw is not None:
            return self.start_yaw
        sx, sy = self.spawn_point
        return math.degrees(math.atan2(self.goal[1] - sy, self.goal[0] - sx))

    @property
    def effective_time_limit(self) -> float:
        """time_limit, or by default four times the field's perimeter walk at V_R, at least 60 s
        and at most :data:`MAX_TIME_LIMIT`."""
        if self.time_limit is not None:
            return self.time_limit
        return min(MAX_TIME_LIMIT, max(60.0, 4.0 * (self.size[0] + self.size[1]) / self.robot.speed))


# --------------------------------------------------------------------------- geometry


Window = tuple[tuple[int, int], tuple[int, int]]  # a half-open cell range [lo, hi) per axis


def _window(lo_xy, hi_xy, grid: GridSpec, within: Window | None) -> Window | None:
    """The cells [lo, hi) whose squares the box [lo_xy, hi_xy] (metres) may overlap, clipped to the grid
    (and to ``within``); None when empty. Clipped in floats first, so any coordinate is safe."""
    (a0, b0), (a1, b1) = ((0, 0), grid.shape) if within is None else within
    bounds = ((max(a0, 0), min(a1, grid.shape[0])), (max(b0, 0), min(b1, grid.shape[1])))
    lo, hi = [], []
    for v0, v1, (m, n) in zip(lo_xy, hi_xy, bounds):
        q0, q1 = v0 / grid.cell, v1 / grid.cell
        if not (q0 <= q1):  # NaN
            return None
        lo.append(math.floor(min(max(q0, m), n)))
        hi.append(math.ceil(min(max(q1, m), n)))
    if hi[0] <= lo[0] or hi[1] <= lo[1]:
        return None
    return (lo[0], lo[1]), (hi[0], hi[1])


def box_mask(box: Box, grid: GridSpec, within: Window | None = None) -> tuple[Window, np.ndarray] | None:
    """The cells whose square overlaps the (possibly rotated) box with positive area, as a bool mask of the
    box's bounding window (clipped to the grid, or to ``within``); None when it overlaps none."""
    corners = box.corners()
    win = _window(corners.min(axis=0), corners.max(axis=0), grid, within)
    if win is None:
        return None
    (i0, j0), (i1, j1) = win
    ii, jj = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1), indexing="ij")
    cx = (ii + 0.5) * grid.cell
    cy = (jj + 0.5) * grid.cell
    h = grid.cell / 2
    eps = 1e-9
    # Separating axis theorem: the cell's axes (x, y) and the box's two axes.
    sep = (corners[:, 0].max() <= cx - h + eps) | (corners[:, 0].min() >= cx + h - eps)
    sep |= (corners[:, 1].max() <= cy - h + eps) | (corners[:, 1].min() >= cy + h - eps)
    c, s = math.cos(math.radians(box.yaw)), math.sin(math.radians(box.yaw))
    for ax, half in (((c, s), box.size[0] / 2), ((-s, c), box.size[1] / 2)):
        centre_proj = (cx - box.center[0]) * ax[0] + (cy - box.center[1]) * ax[1]
        cell_half = h * (abs(ax[0]) + abs(ax[1]))
        sep |= np.abs(centre_proj) >= half + cell_half - eps
    return win, ~sep


def disc_mask(center, radius: float, grid: GridSpec, within: Window | None = None) -> tuple[Window, np.ndarray] | None:
    """The cells whose square overlaps the open disc, as a bool mask of its bounding window (as :func:`box_mask`)."""
    win = _window((center[0] - radius, center[1] - radius), (center[0] + radius, center[1] + radius), grid, within)
    if win is None:
        return None
    (i0, j0), (i1, j1) = win
    ii, jj = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1), indexing="ij")
    h = grid.cell / 2
    dx = np.maximum(np.abs((ii + 0.5) * grid.cell - center[0]) - h, 0.0)
    dy = np.maximum(np.abs((jj + 0.5) * grid.cell - center[1]) - h, 0.0)
    return win, np.hypot(dx, dy) < radius - 1e-9


def _as_grid(found: tuple[Window, np.ndarray] | None, grid: GridSpec) -> np.ndarray:
    out = np.zeros(grid.shape, dtype=bool)
    if found is not None:
        ((i0, j0), (i1, j1)), mask = found
        out[i0:i1, j0:j1] = mask
    return out


def box_cell_overlap(box: Box, grid: GridSpec) -> np.ndarray:
    """Bool grid of the cells whose square overlaps the (possibly rotated) box with positive area."""
    return _as_grid(box_mask(box, grid), grid)


def disc_cells(center, radius: float, grid: GridSpec) -> np.ndarray:
    """(N, 2) indices of the cells whose square overlaps the open disc."""
    found = disc_mask(center, radius, grid)
    if found is None:
        return np.zeros((0, 2), dtype=np.int64)
    (lo, _), mask = found
    return np.argwhere(mask) + np.asarray(lo, dtype=np.int64)


def disc_cell_overlap(center, radius: float, grid: GridSpec) -> np.ndarray:
    """Bool grid of the cells whose square overlaps the open disc."""
    return _as_grid(disc_mask(center, radius, grid), grid)


def _shape_masks(world: World, grid: GridSpec, within: Window | None = None):
    """(name, window mask or None) of every static obstacle, boxes first, in file order."""
    for k, b in enumerate(world.boxes):
        yield f"box[{k}]", box_mask(b, grid, within)
    for k, c in enumerate(world.cylinders):
        yield f"cylinder[{k}]", disc_mask(c.center, c.radius, grid, within)


def static_labels(world: World) -> tuple[np.ndarray, list[str]]:
    """Per cell: −1 when free, else the index into the names ("box[3]", ...) of the first static obstacle
    covering it. One grid in all, each shape filled within its own window."""
    grid = world.grid
    labels = np.full(grid.shape, -1, dtype=np.int32)
    names: list[str] = []
    for name, found in _shape_masks(world, grid):
        if found is not None:
            ((i0, j0), (i1, j1)), mask = found
            view = labels[i0:i1, j0:j1]
            view[mask & (view < 0)] = len(names)
        names.append(name)
    return labels, names


def static_occupancy(world: World) -> np.ndarray:
    """The true static occupancy grid: cells overlapped by a box or a static cylinder.

    Ground truth, for the `astar-oracle` baseline and for tests; the navigator
    never reads it.
    """
    grid = world.grid
    occ = np.zeros(grid.shape, dtype=bool)
    for _, found in _shape_masks(world, grid):
        if found is not None:
            ((i0, j0), (i1, j1)), mask = found
            occ[i0:i1, j0:j1] |= mask
    return occ


def field_edge_distance(world: World, points) -> float:
    """Smallest distance from the points (N, 2) to the edge of the field [0, size_x] x [0, size_y]."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if not len(pts):
        return math.inf
    inside = np.minimum.reduce([pts[:, 0], pts[:, 1], world.size[0] - pts[:, 0], world.size[1] - pts[:, 1]])
    outside = np.hypot(np.maximum.reduce([-pts[:, 0], pts[:, 0] - world.size[0], np.zeros(len(pts))]),
                       np.maximum.reduce([-pts[:, 1], pts[:, 1] - world.size[1], np.zeros(len(pts))]))
    return float(np.min(np.where(inside >= 0, inside, outside)))


class StaticGeometry:
    """Exact planar distances to a world's static shapes (walls, boxes, cylinders): the one clearance
    measure of both backends (the judge's ground truth; the navigator never reads it)."""

    def __init__(self, world: World):
        self.world = world
        b = world.boxes
        self.box_c = np.array([x.center for x in b], dtype=float).reshape(-1, 2)
        self.box_h = np.array([x.size for x in b], dtype=float).reshape(-1, 2) / 2
        yaw = np.radians([x.yaw for x in b])
        self.box_cos, self.box_sin = np.cos(yaw), np.sin(yaw)
        self.cyl_c = np.array([x.center for x in world.cylinders], dtype=float).reshape(-1, 2)
        self.cyl_r = np.array([x.radius for x in world.cylinders], dtype=float)

    def distance(self, xy) -> float:
        """Signed distance from the point to the nearest static shape (negative inside one)."""
        x, y = xy
        best = math.inf
        if self.world.walls:
            best = min(x, y, self.world.size[0] - x, self.world.size[1] - y)
        if len(self.box_c):
            dx, dy = x - self.box_c[:, 0], y - self.box_c[:, 1]
            lx = np.abs(self.box_cos * dx + self.box_sin * dy) - self.box_h[:, 0]
            ly = np.abs(-self.box_sin * dx + self.box_cos * dy) - self.box_h[:, 1]
            outside = np.hypot(np.maximum(lx, 0), np.maximum(ly, 0))
            inside = np.minimum(np.maximum(lx, ly), 0)
            best = min(best, float(np.min(outside + inside)))
        if len(self.cyl_c):
            best = min(best, float(np.min(np.hypot(self.cyl_c[:, 0] - x, self.cyl_c[:, 1] - y) - self.cyl_r)))
        return best

    def distances(self, points) -> np.ndarray:
        """:meth:`distance` of each of the points (N, 2) at once."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        x, y = pts[:, 0:1], pts[:, 1:2]
        best = np.full(len(pts), math.inf)
        if self.world.walls:
            best = np.minimum.reduce([best, x[:, 0], y[:, 0], self.world.size[0] - x[:, 0], self.world.size[1] - y[:, 0]])
        if len(self.box_c):
            dx, dy = x - self.box_c[:, 0], y - self.box_c[:, 1]
            lx = np.abs(self.box_cos * dx + self.box_sin * dy) - self.box_h[:, 0]
            ly = np.abs(-self.box_sin * dx + self.box_cos * dy) - self.box_h[:, 1]
            d = np.hypot(np.maximum(lx, 0), np.maximum(ly, 0)) + np.minimum(np.maximum(lx, ly), 0)
            best = np.minimum(best, d.min(axis=1))
        if len(self.cyl_c):
            best = np.minimum(best, (np.hypot(self.cyl_c[:, 0] - x, self.cyl_c[:, 1] - y) - self.cyl_r).min(axis=1))
        return best


def wall_boxes(world: World) -> tuple[Box, ...]:
    """The field's boundary walls as boxes just outside it (none when ``walls = false``): bottom, top, left, right."""
    if not world.walls:
        return ()
    sx, sy = world.size
    t = WALL_THICKNESS
    sides = ((sx / 2, -t / 2, sx / 2 + t, t / 2), (sx / 2, sy + t / 2, sx / 2 + t, t / 2),
             (-t / 2, sy / 2, t / 2, sy / 2), (sx + t / 2, sy / 2, t / 2, sy / 2))
    return tuple(Box(center=(cx, cy), size=(2 * hx, 2 * hy), height=WALL_HEIGHT) for cx, cy, hx, hy in sides)


def point_in_box(p, box: Box) -> bool:
    c, s = math.cos(math.radians(box.yaw)), math.sin(math.radians(box.yaw))
    dx, dy = p[0] - box.center[0], p[1] - box.center[1]
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    return abs(lx) < box.size[0] / 2 and abs(ly) < box.size[1] / 2


# --------------------------------------------------------------------------- loading

_TOP_FIELDS = {"name", "description", "tags", "size", "cell", "start", "goal", "start_yaw", "walls", "time_limit", "robot", "sensor", "box", "cylinder",
               "mover", "barn"}
_ROBOT_FIELDS = {"speed", "visual_range", "vd_shape", "neighbourhood", "safety_margin", "model"}
_SENSOR_FIELDS = {"rays", "rate", "range", "height", "range_sigma", "dropout", "fov"}
_BARN_FIELDS = {"reference_length"}
_BOX_FIELDS = {"center", "size", "yaw", "height"}
_CYL_FIELDS = {"center", "radius", "height"}
_MOVER_FIELDS = {"radius", "path", "speed", "mode", "phase", "height"}


class _Reader:
    """Typed field access with one-line errors naming the file and the field."""

    def __init__(self, file: str):
        self.file = file

    def fail(self, fieldname: str, problem: str):
        raise WorldError(self.file, fieldname, problem)

    def table(self, data: dict, name: str, allowed: set[str], required: tuple[str, ...] = ()):
        unknown = sorted(set(data) - allowed)
        if unknown:
            self.fail(f"{name}.{unknown[0]}" if name else unknown[0], f"unknown field (known: {', '.join(sorted(allowed))})")
        for key in required:
            if key not in data:
                self.fail(f"{name}.{key}" if name else key, "required field is missing")

    def number(self, value, name: str, positive: bool = False, nonnegative: bool = False,
               lo: float | None = None, hi: float | None = None, unit: str = "m") -> float:
        """A finite float; ``lo``/``hi`` are limits of docs/world-format.md (named in the message)."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(name, f"must be a number, got {_show(value)}")
        try:
            value = float(value)
        except OverflowError:
            self.fail(name, f"must be a finite number, got an integer of {int(value.bit_length() * math.log10(2)) + 1} digits")
        if not math.isfinite(value):
            self.fail(name, f"must be a finite number, got {value}")
        if positive and value <= 0:
            self.fail(name, f"must be positive, got {_show(value)}")
        if nonnegative and value < 0:
            self.fail(name, f"must not be negative, got {_show(value)}")
        if lo is not None and value < lo:
            self.fail(name, f"{value:g} {unit} is below the limit of {lo:g} {unit}")
        if hi is not None and value > hi:
            self.fail(name, f"{value:g} {unit} exceeds the limit of {hi:g} {unit}")
        return value

    def length(self, value, name: str, positive: bool = False) -> float:
        """A length (at least MIN_LENGTH when ``positive``) or a coordinate, at most MAX_LENGTH in size."""
        return self.number(value, name, positive, lo=MIN_LENGTH if positive else -MAX_LENGTH, hi=MAX_LENGTH)

    def point(self, value, name: str, positive: bool = False) -> tuple[float, float]:
        if not isinstance(value, list) or len(value) != 2:
            self.fail(name, f"must be a pair of numbers [x, y], got {_show(value)}")
        return (self.length(value[0], f"{name}[0]", positive), self.length(value[1], f"{name}[1]", positive))

    def entries(self, data: dict, key: str, limit: int) -> list:
        value = data.get(key, [])
        if not isinstance(value, list) or not all(isinstance(e, dict) for e in value):
            self.fail(key, f"must be an array of tables ([[{key}]]), got {_show(value)}")
        if len(value) > limit:
            self.fail(key, f"{len(value)} entries exceed the limit of {limit}")
        return value

    def text(self, value, name: str, limit: int, one_line: bool = True) -> str:
        """A string of at most ``limit`` characters; ``one_line``: no control characters or line breaks."""
        if not isinstance(value, str):
            self.fail(name, f"must be a string, got {_show(value)}")
        if len(value) > limit:
            self.fail(name, f"{len(value)} characters exceed the limit of {limit}")
        if one_line and any(unicodedata.category(ch) in ("Cc", "Cs", "Zl", "Zp") for ch in value):
            self.fail(name, f"must be one line without control characters, got {_show(value)}")
        return value


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxstring, _REPR.maxother, _REPR.maxlist, _REPR.maxdict = 2, 36, 36, 4, 4


def _show(value) -> str:
    """A short repr of a value for a message: nesting, long strings and long lists cut (reprlib)."""
    text = _REPR.repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def load_world(path: str | Path) -> World:
    """Read and validate a world file (docs/world-format.md), or the shipped world of that name ("default", "maze.toml").

    Raises :class:`WorldError` with a one-line message; for a name that is neither a file nor a
    shipped world, the message suggests the close shipped names and lists them all.
    """
    path = resolve_world_path(path)
    try:
        raw = read_input(path, MAX_FILE_BYTES, "world file")
    except WorldError as exc:
        if exc.problem != "no such file":
            raise
        raise WorldError(exc.file, "", unknown_world_problem(path)) from None
    return world_from_dict(parse_toml(raw, str(path)), file=str(path), default_name=path.stem)


def input_status(path: str | Path, what: str) -> os.stat_result:
    """The stat of an input file that exists and is a regular file; a one-line :class:`WorldError` otherwise
    (a folder, a FIFO or a device, a name too long for the system, no permission, ...)."""
    file = str(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise WorldError(file, "", "no such file") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the name
        raise WorldError(file, "", f"cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise WorldError(file, "", f"is a directory, not a {what}")
    if not stat.S_ISREG(st.st_mode):
        raise WorldError(file, "", f"is not a regular file (a {what} is expected)")
    return st


def read_input(path: str | Path, limit: int, what: str) -> bytes:
    """The bytes of an input file, checked before it is read: it exists, is a regular file (not a folder,
    a FIFO or a device, which could block or never end) and holds at most ``limit`` bytes.
    Every failure is a one-line :class:`WorldError`; the world loader and the importers all read through here."""
    path = Path(path)
    file = str(path)
    st = input_status(path, what)
    if st.st_size > limit:
        raise WorldError(file, "", f"{st.st_size:,} bytes exceed the limit of {limit:,} bytes for a {what}")
    try:
        with open(path, "rb") as fh:
            raw = fh.read(min(limit, st.st_size) + 1)  # (read(n) allocates n bytes at once)
    except OSError as exc:
        raise WorldError(file, "", f"cannot be read ({exc.strerror or type(exc).__name__})") from None
    if len(raw) > st.st_size:
        raise WorldError(file, "", "changed while it was read")
    return raw


def parse_toml(raw: bytes | str, file: str) -> dict:
    """TOML text → dict; every way the parser can fail (syntax, encoding, an integer of more than
    4300 digits, nesting too deep for the parser) becomes a one-line :class:`WorldError`."""
    try:
        text = raw.decode("utf-8") if isinstance(raw, bytes) else raw
    except UnicodeDecodeError:
        raise WorldError(file, "", "not valid TOML (not UTF-8 text)") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise WorldError(file, "", f"not valid TOML ({exc})") from None
    except ValueError as exc:  # int("1" * 5000): the interpreter's digit limit for integers
        why = "an integer of more than 4300 digits" if "digits" in str(exc) else str(exc)
        raise WorldError(file, "", f"not valid TOML for a world ({why})") from None
    except RecursionError:
        raise WorldError(file, "", "not valid TOML for a world (arrays or tables nested too deeply)") from None


def world_from_dict(data: dict, file: str = "<memory>", default_name: str = "world") -> World:
    """Validate a parsed world table (the contents of a world file)."""
    r = _Reader(file)
    r.table(data, "", _TOP_FIELDS, ("size", "start", "goal"))

    name = r.text(data["name"], "name", MAX_NAME) if "name" in data else default_world_name(default_name)
    if not name.strip():
        r.fail("name", f"must be a non-empty string, got {_show(name)}")
    description = r.text(data.get("description", ""), "description", MAX_DESCRIPTION, one_line=False)
    tags = data.get("tags", [])
    if not isinstance(tags, list) or not all(isinstance(x, str) for x in tags):
        r.fail("tags", f"must be a list of strings, got {_show(tags)}")
    if len(tags) > MAX_TAGS:
        r.fail("tags", f"{len(tags)} tags exceed the limit of {MAX_TAGS}")
    tags = [r.text(x, f"tags[{k}]", MAX_NAME) for k, x in enumerate(tags)]
    size = r.point(data["size"], "size", positive=True)
    cell = r.number(data.get("cell", DEFAULT_CELL), "cell", positive=True, lo=MIN_CELL, hi=MAX_CELL)
    if cell > min(size):
        r.fail("cell", f"must not exceed the field's smaller side {min(size)}, got {cell}")
    start = r.point(data["start"], "start")
    goal = r.point(data["goal"], "goal")
    start_yaw = None if "start_yaw" not in data else r.number(data["start_yaw"], "start_yaw")
    walls = data.get("walls", True)
    if not isinstance(walls, bool):
        r.fail("walls", f"must be true or false, got {_show(walls)}")
    time_limit = None if "time_limit" not in data else r.number(
        data["time_limit"], "time_limit", positive=True, lo=MIN_TIME_LIMIT, hi=MAX_TIME_LIMIT, unit="s")

    robot_data = data.get("robot", {})
    if not isinstance(robot_data, dict):
        r.fail("robot", f"must be a table ([robot]), got {_show(robot_data)}")
    r.table(robot_data, "robot", _ROBOT_FIELDS)
    model = robot_model_name(robot_data.get("model", "disc"), file, r)
    speed = r.number(robot_data.get("speed", DEFAULT_SPEED), "robot.speed", positive=True, lo=MIN_ROBOT_SPEED, hi=MAX_ROBOT_SPEED, unit="m/s")
    vr = robot_data.get("visual_range", DEFAULT_VISUAL_RANGE)
    if isinstance(vr, bool) or not isinstance(vr, int) or vr < 1:
        r.fail("robot.visual_range", f"must be a positive whole number of cells, got {_show(vr)}")
    vd_shape = robot_data.get("vd_shape", "square")
    if vd_shape not in ("square", "circle"):
        r.fail("robot.vd_shape", f'must be "square" or "circle", got {_show(vd_shape)}')
    nb = robot_data.get("neighbourhood", 8)
    if isinstance(nb, bool) or nb not in (4, 8):
        r.fail("robot.neighbourhood", f"must be 4 or 8, got {_show(nb)}")
    margin = r.number(robot_data.get("safety_margin", DEFAULT_SAFETY_MARGIN), "robot.safety_margin", nonnegative=True, hi=MAX_SAFETY_MARGIN)
    robot = RobotConfig(speed=speed, visual_range=vr, vd_shape=vd_shape, neighbourhood=int(nb), safety_margin=margin, model=model)
    barn = None
    if "barn" in data:
        if not isinstance(data["barn"], dict):
            r.fail("barn", f"must be a table ([barn]), got {_show(data['barn'])}")
        r.table(data["barn"], "barn", _BARN_FIELDS, ("reference_length",))
        barn = BarnConfig(reference_length=r.length(data["barn"]["reference_length"], "barn.reference_length", positive=True))

    boxes = []
    box_entries, cyl_entries = r.entries(data, "box", MAX_OBSTACLES), r.entries(data, "cylinder", MAX_OBSTACLES)
    if len(box_entries) + len(cyl_entries) > MAX_OBSTACLES:
        r.fail("cylinder", f"{len(box_entries)} boxes and {len(cyl_entries)} cylinders exceed the limit of {MAX_OBSTACLES} static obstacles")
    for k, e in enumerate(box_entries):
        n = f"box[{k}]"
        r.table(e, n, _BOX_FIELDS, ("center", "size"))
        boxes.append(
            Box(
                center=r.point(e["center"], f"{n}.center"),
                size=r.point(e["size"], f"{n}.size", positive=True),
                yaw=r.number(e.get("yaw", 0.0), f"{n}.yaw"),
                height=r.number(e.get("height", DEFAULT_HEIGHT), f"{n}.height", positive=True, lo=MIN_LENGTH, hi=MAX_HEIGHT),
            )
        )
    cylinders = []
    for k, e in enumerate(cyl_entries):
        n = f"cylinder[{k}]"
        r.table(e, n, _CYL_FIELDS, ("center", "radius"))
        cylinders.append(
            Cylinder(
                center=r.point(e["center"], f"{n}.center"),
                radius=r.length(e["radius"], f"{n}.radius", positive=True),
                height=r.number(e.get("height", DEFAULT_HEIGHT), f"{n}.height", positive=True, lo=MIN_LENGTH, hi=MAX_HEIGHT),
            )
        )
    movers = []
    for k, e in enumerate(r.entries(data, "mover", MAX_MOVERS)):
        n = f"mover[{k}]"
        r.table(e, n, _MOVER_FIELDS, ("radius", "path", "speed"))
        path = e["path"]
        if not isinstance(path, list) or len(path) < 2:
            r.fail(f"{n}.path", f"must list two or more waypoints [[x, y], ...], got {_show(path)}")
        if len(path) > MAX_WAYPOINTS:
            r.fail(f"{n}.path", f"{len(path)} waypoints exceed the limit of {MAX_WAYPOINTS}")
        pts = tuple(r.point(p, f"{n}.path[{q}]") for q, p in enumerate(path))
        mode = e.get("mode", "pingpong")
        if mode not in ("pingpong", "loop"):
            r.fail(f"{n}.mode", f'must be "pingpong" or "loop", got {_show(mode)}')
        mover = Mover(
            radius=r.length(e["radius"], f"{n}.radius", positive=True),
            path=pts,
            speed=r.number(e["speed"], f"{n}.speed", positive=True, hi=MAX_MOVER_SPEED, unit="m/s"),
            mode=mode,
            phase=r.length(e.get("phase", 0.0), f"{n}.phase"),
            height=r.number(e.get("height", DEFAULT_HEIGHT), f"{n}.height", positive=True, lo=MIN_LENGTH, hi=MAX_HEIGHT),
        )
        if mover.length <= 0:
            r.fail(f"{n}.path", "waypoints must not all coincide (the path has zero length)")
        for q, p in enumerate(pts):
            if not (0 <= p[0] <= size[0] and 0 <= p[1] <= size[1]):
                r.fail(f"{n}.path[{q}]", f"waypoint {list(p)} lies outside the field [0, {size[0]}] x [0, {size[1]}]")
        movers.append(mover)

    world = World(
        name=name,
        size=size,
        cell=cell,
        start=start,
        goal=goal,
        start_yaw=start_yaw,
        walls=walls,
        time_limit=time_limit,
        robot=robot,
        sensor=_read_sensor(data, r),
        boxes=tuple(boxes),
        cylinders=tuple(cylinders),
        movers=tuple(movers),
        source=file,
        description=description,
        tags=tuple(tags),
        barn=barn,
    )
    check_limits(world, file)
    _check_endpoints(world, r)
    problem = sensor_problem(world.sensor, world)  # with or without a [sensor] table: it must see the obstacles
    if problem is not None:
        r.fail(f"sensor.{problem[0]}", problem[1])
    return world


def check_limits(world: World, file: str | None = None) -> None:
    """The limits of docs/world-format.md on the world as a whole: grid size, obstacle counts, the
    visual range against the grid and the planners' inflation radius in cells (WorldError otherwise).

    :func:`world_from_dict` checks the per-field limits as it reads; the importers, which build a
    :class:`World` themselves, call this too.
    """
    r = _Reader(file or world.source)
    model = check_robot_model(world, file)
    cells = (world.size[0] / world.cell) * (world.size[1] / world.cell)
    if not (math.isfinite(cells) and cells < 1e30):  # only for a World made in code: files have bounded sizes and cells
        r.fail("cell", f"the grid of {world.size[0]:g} x {world.size[1]:g} m in cells of {world.cell:g} m exceeds the limit of {MAX_GRID_CELLS:,} cells")
    nx, ny = GridSpec.for_field(world.size, world.cell).shape
    if nx * ny > MAX_GRID_CELLS:
        r.fail("cell", f"the grid of {nx} x {ny} = {nx * ny:,} cells exceeds the limit of {MAX_GRID_CELLS:,} cells (a coarser cell or a smaller field)")
    if len(world.boxes) + len(world.cylinders) > MAX_OBSTACLES:
        r.fail("box", f"{len(world.boxes)} boxes and {len(world.cylinders)} cylinders exceed the limit of {MAX_OBSTACLES} static obstacles")
    if len(world.movers) > MAX_MOVERS:
        r.fail("mover", f"{len(world.movers)} movers exceed the limit of {MAX_MOVERS}")
    if world.robot.visual_range > max(nx, ny, DEFAULT_VISUAL_RANGE):  # a larger VD sees nothing more, but its lidar reaches far
        r.fail("robot.visual_range", f"{world.robot.visual_range} cells exceeds the limit of the grid's larger side ({max(nx, ny)} cells"
                                     f"{f', or the default {DEFAULT_VISUAL_RANGE}' if max(nx, ny) < DEFAULT_VISUAL_RANGE else ''})")
    reach = model.footprint_radius + world.robot.safety_margin
    if reach / world.cell > MAX_INFLATION_CELLS + 1e-9:
        r.fail("cell", f"the planners' inflation radius (footprint + safety_margin = {reach:g} m) spans {reach / world.cell:.1f} cells "
                       f"of {world.cell:g} m, over the limit of {MAX_INFLATION_CELLS} (a coarser cell or a smaller robot.safety_margin)")


def robot_model_name(value, file: str, r: _Reader | None = None, fieldname: str = "robot.model", base: Path | None = None) -> str:
    """``[robot] model`` as the World keeps it: a shipped robot's name, or a URDF's absolute path (a relative
    one is taken from ``base``, by default the world file's folder, or the current one for a world made in code)."""
    from .robot_model import MODELS

    r = r or _Reader(file)
    if not isinstance(value, str) or not value.strip():
        r.fail(fieldname, f'must be "disc", "jackal" or the path of a URDF file, got {_show(value)}')
    if value in MODELS:
        return value
    if any(unicodedata.category(ch) in ("Cc", "Cs") for ch in value):
        r.fail(fieldname, f"must be a file name without control characters, got {_show(value)}")
    if base is None:
        base = Path(file).parent if file and not file.startswith("<") else Path(".")
    p = Path(value)
    return os.path.abspath(p if p.is_absolute() else base / p)


def check_robot_model(world: World, file: str | None = None):
    """The world's robot model, read and checked: a URDF it can use (one-line :class:`WorldError` on
    ``robot.model`` otherwise) that reaches the world's cruise speed (else on ``robot.speed``)."""
    from .robot_model import RobotModelError

    r = _Reader(file or world.source)
    try:
        model = world.robot_model
    except RobotModelError as exc:
        problem = str(exc)
    else:
        problem = None
    if problem is not None:
        r.fail("robot.model", problem)
    if world.robot.speed > model.max_speed + 1e-9:
        r.fail("robot.speed", f"{world.robot.speed:g} m/s exceeds the robot model's maximum of {model.max_speed:g} m/s "
                              f"(wheel <limit velocity> {model.max_wheel_speed:g} rad/s x radius {model.wheel_radius:g} m)")
    return model


def default_world_name(stem: str) -> str:
    """A name made from a file's stem: as it is when it is a valid name, else escaped and shortened (:func:`printable`)."""
    ok = 0 < len(stem) <= MAX_NAME and stem.strip() and not any(unicodedata.category(ch) in ("Cc", "Cs", "Zl", "Zp") for ch in stem)
    return stem if ok else (printable(stem, MAX_NAME) if stem.strip() else "world")


def _read_sensor(data: dict, r: _Reader) -> SensorConfig:
    """The [sensor] table's fields, typed (their values are checked by :func:`sensor_problem`)."""
    table = data.get("sensor", {})
    if not isinstance(table, dict):
        r.fail("sensor", f"must be a table ([sensor]), got {_show(table)}")
    r.table(table, "sensor", _SENSOR_FIELDS)
    values = {key: r.number(table[key], f"sensor.{key}") for key in ("rate", "range", "height", "range_sigma", "dropout", "fov") if key in table}
    if "rays" in table:
        rays = table["rays"]
        if isinstance(rays, bool) or not isinstance(rays, int):
            r.fail("sensor.rays", f"must be a whole number of rays, got {_show(rays)}")
        values["rays"] = rays
    return SensorConfig(**values)


def sensor_problem(sensor: SensorConfig, world: World | None = None) -> tuple[str, str] | None:
    """The first thing wrong with these sensor settings, as (field, problem), or None.

    One check for a world's [sensor] table and for the settings that override
    it (RunConfig, ``--noise``): NaN or negative values, a rate that does not
    divide the physics rate, a field of view outside (0, 360] degrees, more rays than one PyBullet ``rayTestBatch``
    takes, a range that does not clear the robot's footprint or that reaches
    beyond the field, a sensor above the walls or an obstacle's top (it could
    not see them).
    """
    s = sensor
    if isinstance(s.rays, bool) or not isinstance(s.rays, int) or s.rays < 1:
        return "rays", f"must be a positive whole number of rays, got {_show(s.rays)}"
    if s.rays > MAX_RAYS:
        return "rays", f"must not exceed PyBullet's ray batch limit (MAX_RAY_INTERSECTION_BATCH_SIZE = {MAX_RAYS}), got {s.rays}"
    for key in ("rate", "range", "height", "range_sigma", "dropout", "fov"):
        v = getattr(s, key)
        if v is None and key == "range":
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            return key, f"must be a finite number, got {_show(v)}"
        if v < 0:
            return key, f"must not be negative, got {_show(v)}"
    if s.rate <= 0 or s.rate > PHYSICS_HZ or abs(PHYSICS_HZ / s.rate - round(PHYSICS_HZ / s.rate)) > 1e-9:
        return "rate", f"must divide the physics rate of {PHYSICS_HZ} Hz (240 / rate a whole number), got {_show(s.rate)}"
    if s.height <= 0:
        return "height", f"must be positive (metres above the ground), got {_show(s.height)}"
    if not s.dropout < 1:
        return "dropout", f"must be a fraction in [0, 1), got {_show(s.dropout)}"
    if not 0 < s.fov <= 360:
        return "fov", f"must be a sweep of more than 0 and at most 360 degrees, got {_show(s.fov)}"
    if s.range is not None:
        start = ray_start_offset((world.robot_model if world is not None else RobotGeometry.from_urdf()).footprint_radius)
        if s.range <= start:
            return "range", f"must exceed {start:g} m, where the rays start outside the robot's footprint, got {_show(s.range)}"
    if world is None:
        return None
    if s.range is not None and s.range > math.hypot(*world.size):
        return "range", f"{_show(s.range)} m reaches beyond the field (its diagonal is {math.hypot(*world.size):.2f} m)"
    tops = [("the walls", WALL_HEIGHT)] if world.walls else []
    tops += [(f"box[{k}]", b.height) for k, b in enumerate(world.boxes)]
    tops += [(f"cylinder[{k}]", c.height) for k, c in enumerate(world.cylinders)]
    tops += [(f"mover[{k}]", m.height) for k, m in enumerate(world.movers)]
    for what, top in tops:
        if s.height >= top:
            return "height", f"{_show(s.height)} m is not below the top of {what} ({top:g} m): the lidar would not see it"
    return None


def _check_endpoints(world: World, r: _Reader) -> None:
    """Start and goal inside the field, and their cells free of static obstacles: the shapes near the
    cell are found at once (bounding discs), then each is tested on that one cell (no grid per shape)."""
    grid = world.grid
    shapes = list(world.boxes) + list(world.cylinders)
    names = [f"box[{k}]" for k in range(len(world.boxes))] + [f"cylinder[{k}]" for k in range(len(world.cylinders))]
    centres = np.array([s.center for s in shapes], dtype=float).reshape(-1, 2)
    reach = np.array([math.hypot(*b.size) / 2 for b in world.boxes] + [c.radius for c in world.cylinders], dtype=float)
    for key, p in (("start", world.start), ("goal", world.goal)):
        if not (0 <= p[0] < world.size[0] and 0 <= p[1] < world.size[1]):
            r.fail(key, f"{list(p)} lies outside the field [0, {world.size[0]}) x [0, {world.size[1]})")
        cell = grid.cell_of(p)
        within = (cell, (cell[0] + 1, cell[1] + 1))
        mid = np.asarray(grid.center(cell))
        near = np.flatnonzero(np.hypot(*(centres - mid).T) < reach + grid.cell + math.dist(p, mid)) if len(shapes) else ()
        for k in near:
            shape = shapes[k]
            if isinstance(shape, Box):
                inside, found = point_in_box(p, shape), box_mask(shape, grid, within)
            else:
                inside, found = math.dist(p, shape.center) < shape.radius, disc_mask(shape.center, shape.radius, grid, within)
            if inside or (found is not None and found[1].any()):
                r.fail(key, f"{list(p)} (cell {cell}) lies inside {names[k]}")
    for k, m in enumerate(world.movers):
        if math.dist(world.spawn_point, m.position(0.0)) < m.radius:
            r.fail("start", f"{list(world.start)} lies inside mover[{k}] at t = 0")


def shipped_worlds() -> list[Path]:
    """The worlds shipped with the package (worlds/*.toml; the benchmark suite is the folder worlds/bench)."""
    return sorted(SHIPPED_WORLDS.glob("*.toml"))


def _shipped(name: str) -> Path | None:
    """The shipped world file (or folder, as "bench") of a bare name, or None."""
    if name in ("", ".", "..") or "\0" in name:
        return None
    for candidate in (SHIPPED_WORLDS / name, SHIPPED_WORLDS / f"{name}.toml"):
        if os.path.exists(candidate) and (candidate.suffix == ".toml" or os.path.isdir(candidate)):
            return candidate
    return None


def resolve_world_path(name: str | Path) -> Path:
    """A path as given when it exists; else, for a bare name ("maze", "maze.toml", "bench"), the shipped
    world file or folder of that name (also below the shipped folder: "bench/dynamic"); else the path as given (whose reading then fails)."""
    p = Path(name)
    if os.path.exists(p):  # (os.path.exists, unlike Path.exists, says False for a name too long instead of raising)
        return p
    if not p.is_absolute() and ".." not in p.parts:  # "maze", or a shipped folder's world or folder: "bench/dynamic"
        return _shipped(p.as_posix()) or p
    return p


def unknown_world_problem(name: str | Path, what: str = "no such file") -> str:
    """Why ``name`` names no world, for a one-line error: the close shipped names (difflib) and all of them."""
    p = Path(name)
    names = [q.stem for q in shipped_worlds()]
    if len(p.parts) > 1:  # a path: no guessing, unless the file's name is a shipped one
        hint = f" (a shipped world has that name: give it as {p.stem})" if _shipped(p.name) else ""
        return f"{what}{hint}"
    close = difflib.get_close_matches(p.stem, names, n=3, cutoff=0.6)
    guess = f"did you mean {' or '.join(close)}? " if close else ""
    return f"{what}, nor a shipped world of that name ({guess}shipped: {', '.join(names)}; rna-bullet list describes them)"


# --------------------------------------------------------------------------- warnings


def mover_obstacle_crossings(world: World) -> list[tuple[int, int, list[str]]]:
    """Where a mover's scripted path runs through static obstacles: (mover, segment, obstacle names) for
    each segment along which the mover's disc overlaps a box or a static cylinder (segment k joins
    path[k] to path[k + 1]; for a "loop", the last joins the last waypoint to the first).

    Movers are scripted and pass through anything in their way, so such a world is accepted, but
    ``rna-bullet check`` warns about it. Exact geometry: segment-to-disc and segment-to-rotated-box
    distances against the mover's radius.
    """
    boxes, cyls = world.boxes, world.cylinders
    if not world.movers or not (boxes or cyls):
        return []
    names = [f"box[{k}]" for k in range(len(boxes))] + [f"cylinder[{k}]" for k in range(len(cyls))]
    b_c = np.array([b.center for b in boxes], dtype=float).reshape(-1, 2)
    b_h = np.array([b.size for b in boxes], dtype=float).reshape(-1, 2) / 2
    b_yaw = np.radians(np.array([b.yaw for b in boxes], dtype=float))
    cos, sin = np.cos(b_yaw), np.sin(b_yaw)
    c_c = np.array([c.center for c in cyls], dtype=float).reshape(-1, 2)
    c_r = np.array([c.radius for c in cyls], dtype=float)
    found = []
    for m, mover in enumerate(world.movers):
        pts = list(mover.path) + ([mover.path[0]] if mover.mode == "loop" else [])
        for k, (a, b) in enumerate(itertools.pairwise(pts)):
            a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
            # boxes: the segment in each box's frame, against the axis-aligned rectangle [-h, h]
            la = np.stack([cos * (a[0] - b_c[:, 0]) + sin * (a[1] - b_c[:, 1]), -sin * (a[0] - b_c[:, 0]) + cos * (a[1] - b_c[:, 1])], 1)
            lb = np.stack([cos * (b[0] - b_c[:, 0]) + sin * (b[1] - b_c[:, 1]), -sin * (b[0] - b_c[:, 0]) + cos * (b[1] - b_c[:, 1])], 1)
            d_box = _segment_rectangle_distance(la, lb, b_h)
            d_cyl = point_segment_distance(c_c, a, b) - c_r
            hit = np.flatnonzero(np.concatenate([d_box, d_cyl]) < mover.radius - 1e-9)
            if len(hit):
                found.append((m, k, [names[q] for q in hit]))
    return found


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances from points p (N, 2) to the segment a-b (each of a, b: (2,) or (N, 2))."""
    ab = b - a
    den = np.sum(ab * ab, axis=-1)
    u = np.clip(np.sum((p - a) * ab, axis=-1) / np.where(den > 0, den, 1.0), 0.0, 1.0)
    return np.hypot(*(p - (a + u[..., None] * ab)).T)


def _segment_rectangle_distance(a: np.ndarray, b: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Distances between segments a-b (N, 2 each) and the rectangles [-h, h] (N, 2); 0 where they meet."""
    # do they meet? Liang-Barsky clipping of the segment to the rectangle
    d = b - a
    t0, t1 = np.zeros(len(a)), np.ones(len(a))
    for axis in (0, 1):
        for sign in (-1.0, 1.0):  # the half-planes sign·x <= h
            num = h[:, axis] - sign * a[:, axis]
            den = sign * d[:, axis]
            with np.errstate(divide="ignore", invalid="ignore"):
                t = num / den
            t1 = np.where(den > 0, np.minimum(t1, t), t1)
            t0 = np.where(den < 0, np.maximum(t0, t), t0)
            t1 = np.where((den == 0) & (num < 0), -1.0, t1)  # parallel and outside
    meets = t0 <= t1
    # otherwise: the least of the endpoints' distances to the rectangle and the corners' to the segment
    def to_rect(p):
        return np.hypot(*np.maximum(np.abs(p) - h, 0.0).T)

    best = np.minimum(to_rect(a), to_rect(b))
    for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        corner = h * np.array([sx, sy], dtype=float)
        best = np.minimum(best, point_segment_distance(corner, a, b))
    return np.where(meets, 0.0, best)


# --------------------------------------------------------------------------- writing


def _num(x: float) -> str:
    """A float as TOML writes it, without noise digits."""
    text = f"{x:.6f}".rstrip("0")
    return text + "0" if text.endswith(".") else text


def _pt(p) -> str:
    return f"[{_num(p[0])}, {_num(p[1])}]"


def dump_world(world: World) -> str:
    """The world as TOML text in the layout of docs/world-format.md (the inverse of :func:`load_world`)."""
    out = [f"name = {_quote(world.name)}"]
    if world.description:
        out.append(f"description = {_quote(world.description)}")
    if world.tags:
        out.append("tags = [" + ", ".join(_quote(t) for t in world.tags) + "]")
    out += [f"size = {_pt(world.size)}", f"cell = {_num(world.cell)}", f"start = {_pt(world.start)}", f"goal = {_pt(world.goal)}"]
    if world.start_yaw is not None:
        out.append(f"start_yaw = {_num(world.start_yaw)}")
    if not world.walls:
        out.append("walls = false")
    if world.time_limit is not None:
        out.append(f"time_limit = {_num(world.time_limit)}")
    rc, default = world.robot, RobotConfig()
    robot_lines = []
    for key in ("model", "speed", "visual_range", "vd_shape", "neighbourhood", "safety_margin"):
        v = getattr(rc, key)
        if v != getattr(default, key):
            robot_lines.append(f"{key} = {_quote(v) if isinstance(v, str) else (v if isinstance(v, int) else _num(v))}")
    if robot_lines:
        out += ["", "[robot]"] + robot_lines
    sensor_lines = []
    for key in ("rays", "rate", "range", "height", "range_sigma", "dropout", "fov"):
        v = getattr(world.sensor, key)
        if v != getattr(SensorConfig(), key):
            sensor_lines.append(f"{key} = {v if isinstance(v, int) else _num(v)}")
    if sensor_lines:
        out += ["", "[sensor]"] + sensor_lines
    if world.barn is not None:
        out += ["", "[barn]", f"reference_length = {_num(world.barn.reference_length)}"]
    for b in world.boxes:
        out += ["", "[[box]]", f"center = {_pt(b.center)}", f"size = {_pt(b.size)}"]
        if b.yaw:
            out.append(f"yaw = {_num(b.yaw)}")
        if b.height != DEFAULT_HEIGHT:
            out.append(f"height = {_num(b.height)}")
    for c in world.cylinders:
        out += ["", "[[cylinder]]", f"center = {_pt(c.center)}", f"radius = {_num(c.radius)}"]
        if c.height != DEFAULT_HEIGHT:
            out.append(f"height = {_num(c.height)}")
    for m in world.movers:
        out += ["", "[[mover]]", f"radius = {_num(m.radius)}", "path = [" + ", ".join(_pt(q) for q in m.path) + "]"]
        out += [f"speed = {_num(m.speed)}", f'mode = "{m.mode}"']
        if m.phase:
            out.append(f"phase = {_num(m.phase)}")
        if m.height != DEFAULT_HEIGHT:
            out.append(f"height = {_num(m.height)}")
    return "\n".join(out) + "\n"


def _quote(text: str) -> str:
    """A TOML basic string (JSON's escapes are TOML's, and DEL must be escaped too)."""
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def save_world(world: World, path: str | Path) -> Path:
    """Write the world file atomically (a temporary name, then rename)."""
    from .io import atomic_write_text

    return atomic_write_text(path, dump_world(world))
