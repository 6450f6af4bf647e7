"""World files (FORMATS.md): TOML → frozen dataclasses, validation, and mover motion.

Everything here is pure Python/numpy: the simulation builds bodies from a
:class:`World`, the grid-world mode and the tests use its geometry, and the
navigator never sees it (it learns obstacles from its own scans).
"""

from __future__ import annotations

import bisect
import itertools
import math
import tomllib
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from .constants import MAX_RAYS, PHYSICS_HZ, WALL_HEIGHT
from .grid import GridSpec
from .robot_model import RobotGeometry, ray_start_offset

SHIPPED_WORLDS = Path(__file__).resolve().parent / "worlds"

DEFAULT_CELL = 0.5
DEFAULT_HEIGHT = 1.0
DEFAULT_SPEED = 0.5
DEFAULT_VISUAL_RANGE = 6
DEFAULT_SAFETY_MARGIN = 0.05


class WorldError(ValueError):
    """A world file that cannot be used; the message is one line: file: field: problem."""

    def __init__(self, file: str, fieldname: str, problem: str):
        self.file, self.field, self.problem = file, fieldname, problem
        where = f"{file}: {fieldname}: " if fieldname else f"{file}: "
        super().__init__(where + problem)


@dataclass(frozen=True)
class RobotConfig:
    """The [robot] table: the navigator's speed and visual domain (paper Section 2)."""

    speed: float = DEFAULT_SPEED
    visual_range: int = DEFAULT_VISUAL_RANGE
    vd_shape: str = "square"
    neighbourhood: int = 8
    safety_margin: float = DEFAULT_SAFETY_MARGIN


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
    """A cylinder moved by script along a polyline (FORMATS.md): position is a pure function of t."""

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

    def _arc(self, t: float) -> tuple[float, float]:
        """Arc length along the polyline at time t, and the direction of travel (+1/−1)."""
        length = self.length
        s = self.phase + self.speed * t
        if self.mode == "loop":
            return s % length, 1.0
        s = s % (2 * length)
        return (s, 1.0) if s <= length else (2 * length - s, -1.0)

    def _locate(self, s: float) -> tuple[tuple[float, float], tuple[float, float]]:
        """The point at arc length s and the unit direction of its segment."""
        pts, ends = self._walk
        k = min(max(bisect.bisect_left(ends, s) - 1, 0), len(pts) - 2)
        while ends[k + 1] - ends[k] == 0.0 and k < len(pts) - 2:
            k += 1
        seg = ends[k + 1] - ends[k]
        (ax, ay), (bx, by) = pts[k], pts[k + 1]
        if seg == 0.0:
            return (ax, ay), (0.0, 0.0)
        u = (s - ends[k]) / seg
        return (ax + u * (bx - ax), ay + u * (by - ay)), ((bx - ax) / seg, (by - ay) / seg)

    def position(self, t: float) -> tuple[float, float]:
        """The point at arc length phase + speed·t, back and forth ("pingpong") or around ("loop")."""
        return self._locate(self._arc(t)[0])[0]

    def velocity(self, t: float) -> tuple[float, float]:
        """The mover's velocity at time t (the derivative of :meth:`position`)."""
        s, sign = self._arc(t)
        _, d = self._locate(s)
        return (sign * self.speed * d[0], sign * self.speed * d[1])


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
        """time_limit, or by default four times the field's perimeter walk at V_R, at least 60 s."""
        if self.time_limit is not None:
            return self.time_limit
        return max(60.0, 4.0 * (self.size[0] + self.size[1]) / self.robot.speed)

    @property
    def is_dynamic(self) -> bool:
        return bool(self.movers)


# --------------------------------------------------------------------------- geometry


def box_cell_overlap(box: Box, grid: GridSpec) -> np.ndarray:
    """Bool grid of the cells whose square overlaps the (possibly rotated) box with positive area."""
    out = np.zeros(grid.shape, dtype=bool)
    corners = box.corners()
    lo = np.floor(corners.min(axis=0) / grid.cell).astype(int)
    hi = np.ceil(corners.max(axis=0) / grid.cell).astype(int)
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, grid.shape)
    if np.any(hi <= lo):
        return out
    ii, jj = np.meshgrid(np.arange(lo[0], hi[0]), np.arange(lo[1], hi[1]), indexing="ij")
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
    out[lo[0] : hi[0], lo[1] : hi[1]] = ~sep
    return out


def disc_cells(center, radius: float, grid: GridSpec) -> np.ndarray:
    """(N, 2) indices of the cells whose square overlaps the open disc."""
    lo = np.maximum(np.floor((np.asarray(center) - radius) / grid.cell).astype(int), 0)
    hi = np.minimum(np.ceil((np.asarray(center) + radius) / grid.cell).astype(int), grid.shape)
    if np.any(hi <= lo):
        return np.zeros((0, 2), dtype=np.int64)
    ii, jj = np.meshgrid(np.arange(lo[0], hi[0]), np.arange(lo[1], hi[1]), indexing="ij")
    h = grid.cell / 2
    dx = np.maximum(np.abs((ii + 0.5) * grid.cell - center[0]) - h, 0.0)
    dy = np.maximum(np.abs((jj + 0.5) * grid.cell - center[1]) - h, 0.0)
    inside = np.hypot(dx, dy) < radius - 1e-9
    return np.stack([ii[inside], jj[inside]], axis=1)


def disc_cell_overlap(center, radius: float, grid: GridSpec) -> np.ndarray:
    """Bool grid of the cells whose square overlaps the open disc."""
    out = np.zeros(grid.shape, dtype=bool)
    cells = disc_cells(center, radius, grid)
    out[cells[:, 0], cells[:, 1]] = True
    return out


def static_occupancy(world: World) -> np.ndarray:
    """The true static occupancy grid: cells overlapped by a box or a static cylinder.

    Ground truth, for the `astar-oracle` baseline and for tests; the navigator
    never reads it.
    """
    grid = world.grid
    occ = np.zeros(grid.shape, dtype=bool)
    for b in world.boxes:
        occ |= box_cell_overlap(b, grid)
    for c in world.cylinders:
        occ |= disc_cell_overlap(c.center, c.radius, grid)
    return occ


def point_in_box(p, box: Box) -> bool:
    c, s = math.cos(math.radians(box.yaw)), math.sin(math.radians(box.yaw))
    dx, dy = p[0] - box.center[0], p[1] - box.center[1]
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    return abs(lx) < box.size[0] / 2 and abs(ly) < box.size[1] / 2


# --------------------------------------------------------------------------- loading

_TOP_FIELDS = {"name", "description", "tags", "size", "cell", "start", "goal", "start_yaw", "walls", "time_limit", "robot", "sensor", "box", "cylinder", "mover"}
_ROBOT_FIELDS = {"speed", "visual_range", "vd_shape", "neighbourhood", "safety_margin"}
_SENSOR_FIELDS = {"rays", "rate", "range", "height", "range_sigma", "dropout"}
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

    def number(self, value, name: str, positive: bool = False, nonnegative: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(name, f"must be a number, got {_show(value)}")
        value = float(value)
        if not math.isfinite(value):
            self.fail(name, f"must be a finite number, got {value}")
        if positive and value <= 0:
            self.fail(name, f"must be positive, got {_show(value)}")
        if nonnegative and value < 0:
            self.fail(name, f"must not be negative, got {_show(value)}")
        return value

    def point(self, value, name: str, positive: bool = False) -> tuple[float, float]:
        if not isinstance(value, list) or len(value) != 2:
            self.fail(name, f"must be a pair of numbers [x, y], got {_show(value)}")
        return (self.number(value[0], f"{name}[0]", positive), self.number(value[1], f"{name}[1]", positive))

    def entries(self, data: dict, key: str) -> list:
        value = data.get(key, [])
        if not isinstance(value, list) or not all(isinstance(e, dict) for e in value):
            self.fail(key, f"must be an array of tables ([[{key}]]), got {_show(value)}")
        return value


def _show(value) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def load_world(path: str | Path) -> World:
    """Read and validate a world file (FORMATS.md); raises :class:`WorldError` with a one-line message."""
    path = Path(path)
    file = str(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise WorldError(file, "", "no such file") from None
    except IsADirectoryError:
        raise WorldError(file, "", "is a directory, not a world file") from None
    except OSError as exc:
        raise WorldError(file, "", f"cannot be read ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise WorldError(file, "", "not valid TOML (not UTF-8 text)") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise WorldError(file, "", f"not valid TOML ({exc})") from None
    return world_from_dict(data, file=file, default_name=path.stem)


def world_from_dict(data: dict, file: str = "<memory>", default_name: str = "world") -> World:
    """Validate a parsed world table (the contents of a world file)."""
    r = _Reader(file)
    r.table(data, "", _TOP_FIELDS, ("size", "start", "goal"))

    name = data.get("name", default_name)
    if not isinstance(name, str) or not name.strip():
        r.fail("name", f"must be a non-empty string, got {_show(name)}")
    description = data.get("description", "")
    if not isinstance(description, str):
        r.fail("description", f"must be a string, got {_show(description)}")
    tags = data.get("tags", [])
    if not isinstance(tags, list) or not all(isinstance(x, str) for x in tags):
        r.fail("tags", f"must be a list of strings, got {_show(tags)}")
    size = r.point(data["size"], "size", positive=True)
    cell = r.number(data.get("cell", DEFAULT_CELL), "cell", positive=True)
    if cell > min(size):
        r.fail("cell", f"must not exceed the field's smaller side {min(size)}, got {cell}")
    start = r.point(data["start"], "start")
    goal = r.point(data["goal"], "goal")
    start_yaw = None if "start_yaw" not in data else r.number(data["start_yaw"], "start_yaw")
    walls = data.get("walls", True)
    if not isinstance(walls, bool):
        r.fail("walls", f"must be true or false, got {_show(walls)}")
    time_limit = None if "time_limit" not in data else r.number(data["time_limit"], "time_limit", positive=True)

    robot_data = data.get("robot", {})
    if not isinstance(robot_data, dict):
        r.fail("robot", f"must be a table ([robot]), got {_show(robot_data)}")
    r.table(robot_data, "robot", _ROBOT_FIELDS)
    speed = r.number(robot_data.get("speed", DEFAULT_SPEED), "robot.speed", positive=True)
    vr = robot_data.get("visual_range", DEFAULT_VISUAL_RANGE)
    if isinstance(vr, bool) or not isinstance(vr, int) or vr < 1:
        r.fail("robot.visual_range", f"must be a positive whole number of cells, got {_show(vr)}")
    vd_shape = robot_data.get("vd_shape", "square")
    if vd_shape not in ("square", "circle"):
        r.fail("robot.vd_shape", f'must be "square" or "circle", got {_show(vd_shape)}')
    nb = robot_data.get("neighbourhood", 8)
    if isinstance(nb, bool) or nb not in (4, 8):
        r.fail("robot.neighbourhood", f"must be 4 or 8, got {_show(nb)}")
    margin = r.number(robot_data.get("safety_margin", DEFAULT_SAFETY_MARGIN), "robot.safety_margin", nonnegative=True)
    robot = RobotConfig(speed=speed, visual_range=vr, vd_shape=vd_shape, neighbourhood=int(nb), safety_margin=margin)

    boxes = []
    for k, e in enumerate(r.entries(data, "box")):
        n = f"box[{k}]"
        r.table(e, n, _BOX_FIELDS, ("center", "size"))
        boxes.append(
            Box(
                center=r.point(e["center"], f"{n}.center"),
                size=r.point(e["size"], f"{n}.size", positive=True),
                yaw=r.number(e.get("yaw", 0.0), f"{n}.yaw"),
                height=r.number(e.get("height", DEFAULT_HEIGHT), f"{n}.height", positive=True),
            )
        )
    cylinders = []
    for k, e in enumerate(r.entries(data, "cylinder")):
        n = f"cylinder[{k}]"
        r.table(e, n, _CYL_FIELDS, ("center", "radius"))
        cylinders.append(
            Cylinder(
                center=r.point(e["center"], f"{n}.center"),
                radius=r.number(e["radius"], f"{n}.radius", positive=True),
                height=r.number(e.get("height", DEFAULT_HEIGHT), f"{n}.height", positive=True),
            )
        )
    movers = []
    for k, e in enumerate(r.entries(data, "mover")):
        n = f"mover[{k}]"
        r.table(e, n, _MOVER_FIELDS, ("radius", "path", "speed"))
        path = e["path"]
        if not isinstance(path, list) or len(path) < 2:
            r.fail(f"{n}.path", f"must list two or more waypoints [[x, y], ...], got {_show(path)}")
        pts = tuple(r.point(p, f"{n}.path[{q}]") for q, p in enumerate(path))
        mode = e.get("mode", "pingpong")
        if mode not in ("pingpong", "loop"):
            r.fail(f"{n}.mode", f'must be "pingpong" or "loop", got {_show(mode)}')
        mover = Mover(
            radius=r.number(e["radius"], f"{n}.radius", positive=True),
            path=pts,
            speed=r.number(e["speed"], f"{n}.speed", positive=True),
            mode=mode,
            phase=r.number(e.get("phase", 0.0), f"{n}.phase"),
            height=r.number(e.get("height", DEFAULT_HEIGHT), f"{n}.height", positive=True),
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
    )
    _check_endpoints(world, r)
    problem = sensor_problem(world.sensor, world)  # with or without a [sensor] table: it must see the obstacles
    if problem is not None:
        r.fail(f"sensor.{problem[0]}", problem[1])
    return world


def _read_sensor(data: dict, r: _Reader) -> SensorConfig:
    """The [sensor] table's fields, typed (their values are checked by :func:`sensor_problem`)."""
    table = data.get("sensor", {})
    if not isinstance(table, dict):
        r.fail("sensor", f"must be a table ([sensor]), got {_show(table)}")
    r.table(table, "sensor", _SENSOR_FIELDS)
    values = {key: r.number(table[key], f"sensor.{key}") for key in ("rate", "range", "height", "range_sigma", "dropout") if key in table}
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
    divide the physics rate, more rays than one PyBullet ``rayTestBatch``
    takes, a range that does not clear the robot's footprint or that reaches
    beyond the field, a sensor above the walls or an obstacle's top (it could
    not see them).
    """
    s = sensor
    if isinstance(s.rays, bool) or not isinstance(s.rays, int) or s.rays < 1:
        return "rays", f"must be a positive whole number of rays, got {_show(s.rays)}"
    if s.rays > MAX_RAYS:
        return "rays", f"must not exceed PyBullet's ray batch limit (MAX_RAY_INTERSECTION_BATCH_SIZE = {MAX_RAYS}), got {s.rays}"
    for key in ("rate", "range", "height", "range_sigma", "dropout"):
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
    if s.range is not None:
        start = ray_start_offset(RobotGeometry.from_urdf().footprint_radius)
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
    """Start and goal inside the field, and their cells free of static obstacles."""
    grid = world.grid
    for key, p in (("start", world.start), ("goal", world.goal)):
        if not (0 <= p[0] < world.size[0] and 0 <= p[1] < world.size[1]):
            r.fail(key, f"{list(p)} lies outside the field [0, {world.size[0]}) x [0, {world.size[1]})")
        cell = grid.cell_of(p)
        for k, b in enumerate(world.boxes):
            if point_in_box(p, b) or box_cell_overlap(b, grid)[cell]:
                r.fail(key, f"{list(p)} (cell {cell}) lies inside box[{k}]")
        for k, c in enumerate(world.cylinders):
            if math.dist(p, c.center) < c.radius or disc_cell_overlap(c.center, c.radius, grid)[cell]:
                r.fail(key, f"{list(p)} (cell {cell}) lies inside cylinder[{k}]")
    for k, m in enumerate(world.movers):
        if math.dist(world.spawn_point, m.position(0.0)) < m.radius:
            r.fail("start", f"{list(world.start)} lies inside mover[{k}] at t = 0")


def shipped_worlds() -> list[Path]:
    """The worlds shipped with the package (worlds/*.toml)."""
    return sorted(SHIPPED_WORLDS.glob("*.toml"))


def resolve_world_path(name: str | Path) -> Path:
    """A path as given, or the shipped world of that name when no such file exists."""
    p = Path(name)
    if p.exists():
        return p
    candidate = SHIPPED_WORLDS / (p.name if p.suffix == ".toml" else p.name + ".toml")
    return candidate if candidate.exists() else p


# --------------------------------------------------------------------------- writing


def _num(x: float) -> str:
    """A float as TOML writes it, without noise digits."""
    text = f"{x:.6f}".rstrip("0")
    return text + "0" if text.endswith(".") else text


def _pt(p) -> str:
    return f"[{_num(p[0])}, {_num(p[1])}]"


def dump_world(world: World) -> str:
    """The world as TOML text in the FORMATS.md layout (the inverse of :func:`load_world`)."""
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
    for key in ("speed", "visual_range", "vd_shape", "neighbourhood", "safety_margin"):
        v = getattr(rc, key)
        if v != getattr(default, key):
            robot_lines.append(f"{key} = {_quote(v) if isinstance(v, str) else (v if isinstance(v, int) else _num(v))}")
    if robot_lines:
        out += ["", "[robot]"] + robot_lines
    sensor_lines = []
    for key in ("rays", "rate", "range", "height", "range_sigma", "dropout"):
        v = getattr(world.sensor, key)
        if v != getattr(SensorConfig(), key):
            sensor_lines.append(f"{key} = {v if isinstance(v, int) else _num(v)}")
    if sensor_lines:
        out += ["", "[sensor]"] + sensor_lines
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
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def save_world(world: World, path: str | Path) -> Path:
    """Write the world file atomically (a temporary name, then rename)."""
    from .io import atomic_write_text

    return atomic_write_text(path, dump_world(world))
