"""What the importers share: the limits on a source map, the checks of the options, the world a grid
becomes (:func:`grid_world`) and its last step (:func:`finish`). The importers import it; the package
imports them (:func:`rna_bullet.importers.import_map`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..text import counted
from ..world import (
    DEFAULT_SAFETY_MARGIN,
    DEFAULT_SPEED,
    MAX_CELL,
    MAX_GRID_CELLS,
    MAX_ROBOT_SPEED,
    MAX_SAFETY_MARGIN,
    MIN_CELL,
    MIN_ROBOT_SPEED,
    RobotConfig,
    World,
    WorldError,
    check_limits,
    default_world_name,
    dump_world,
    parse_toml,
    robot_model_name,
    world_from_dict,
)
from .boxes import boxes_from_occupancy, check_endpoints, resample

UNKNOWN_CHOICES = ("free", "occupied")

# Limits on the importers' inputs (docs/world-format.md, "Limits"), checked before anything is allocated.
MAX_MAP_PIXELS = 16_000_000  # pixels or map cells of a source map (e.g. 4000 x 4000)
MAX_P2_PIXELS = 4_000_000  # an ASCII (P2) PGM is parsed as text: smaller
MAX_MAP_BYTES = 64 * 2**20  # a map image, a MovingAI .map or .scen file
MAX_YAML_BYTES = 2**20  # a map.yaml
MAX_NPY_BYTES = 2**20  # a BARN grid_N.npy (30 x 30)
MIN_RESOLUTION = 1e-4  # metres per pixel or map cell (resample to a world cell of at least MIN_CELL with --cell)


class MapWarning(UserWarning):
    """Something in a source map that the importer ignores, as the map's own tools do (an unknown map.yaml key).

    Issued with :func:`warnings.warn`; ``rna-bullet import`` prints each as one ``warning:`` line on stderr.
    """


@dataclass(frozen=True)
class Imported:
    """An imported map: the world, its grids and how it was placed."""

    world: World
    occupancy: np.ndarray  # bool (nx, ny) at world.cell: the world's static occupancy
    blocked: np.ndarray  # the inflated planning grid the endpoints were checked on (boundary as wall)
    shift: tuple[float, float]  # world coordinates = source coordinates + shift (metres)
    source_cell: float  # the map's native cell, metres
    notes: tuple[str, ...] = field(default_factory=tuple)

    def summary(self) -> str:
        w = self.world
        nx, ny = w.grid.shape
        occ = float(self.occupancy.mean()) if self.occupancy.size else 0.0
        return (
            f"{w.name}: {w.size[0]:g} x {w.size[1]:g} m, {nx} x {ny} cells of {w.cell:g} m "
            f"(native {self.source_cell:g} m), {occ:.1%} occupied, {counted(len(w.boxes), 'box', 'boxes')}, {counted(len(w.cylinders), 'cylinder')}, "
            f"shift ({self.shift[0]:g}, {self.shift[1]:g}) m"
        )


def robot_footprint(world: World | None = None) -> float:
    """The radius the planners inflate by: the inscribed radius of the world's robot model (a disc's radius;
    by default the disc's)."""
    from ..robot_model import load_model

    return (world.robot_model if world is not None else load_model()).inscribed_radius


def check_robot(robot: str | None, speed: float | None, file: str) -> RobotConfig:
    """``--robot`` and ``--speed``: a robot model that loads (a URDF path taken from the current folder) and
    a cruise speed within the world files' limits and the model's maximum; the margin is set later."""
    from ..robot_model import RobotModelError, load_model

    model = robot_model_name("disc" if robot is None else robot, file, fieldname="--robot", base=Path.cwd())
    try:
        vmax = load_model(model).max_speed
    except RobotModelError as exc:
        raise WorldError(file, "--robot", str(exc)) from None
    if speed is None:
        return RobotConfig(model=model, speed=min(DEFAULT_SPEED, vmax))
    if isinstance(speed, bool) or not (isinstance(speed, (int, float)) and math.isfinite(speed)):
        raise WorldError(file, "--speed", f"must be a number of m/s, got {speed!r}")
    if not MIN_ROBOT_SPEED <= speed <= MAX_ROBOT_SPEED:
        raise WorldError(file, "--speed", f"{speed:g} m/s lies outside the limits [{MIN_ROBOT_SPEED:g}, {MAX_ROBOT_SPEED:g}] m/s")
    if speed > vmax + 1e-9:
        raise WorldError(file, "--speed", f"{speed:g} m/s exceeds the robot model's maximum of {vmax:g} m/s")
    return RobotConfig(model=model, speed=float(speed))


def coarse_shape(fine_shape: tuple[int, int], fine: float, cell: float) -> tuple[int, int]:
    return (max(1, math.ceil(fine_shape[0] * fine / cell - 1e-9)), max(1, math.ceil(fine_shape[1] * fine / cell - 1e-9)))


def check_resolution(res, file: str, fieldname: str) -> float:
    """A map's own metres per pixel (or map cell): finite, within [MIN_RESOLUTION, MAX_CELL]."""
    if isinstance(res, bool) or not isinstance(res, (int, float)) or not math.isfinite(res) or res <= 0:
        raise WorldError(file, fieldname, f"must be a positive number of metres, got {res!r}")
    if not MIN_RESOLUTION <= res <= MAX_CELL:
        raise WorldError(file, fieldname, f"{res:g} m lies outside the limits [{MIN_RESOLUTION:g}, {MAX_CELL:g}] m")
    return float(res)


def check_cell(cell: float | None, native: float, file: str, native_field: str = "resolution") -> float:
    """``--cell``: default the native cell; otherwise not finer than it. The world's cell lies within [MIN_CELL, MAX_CELL]."""
    if cell is None:
        if native < MIN_CELL:
            raise WorldError(file, native_field, f"{native:g} m is finer than the world's smallest cell of {MIN_CELL:g} m (give a coarser --cell)")
        return native
    if isinstance(cell, bool) or not (isinstance(cell, (int, float)) and math.isfinite(cell) and cell > 0):
        raise WorldError(file, "--cell", f"must be a positive number of metres, got {cell!r}")
    if cell < native * (1 - 1e-9):
        raise WorldError(file, "--cell", f"{cell:g} m is finer than the map's own cell of {native:g} m (only coarser resampling is supported)")
    if not MIN_CELL <= cell <= MAX_CELL:
        raise WorldError(file, "--cell", f"{cell:g} m lies outside the limits [{MIN_CELL:g}, {MAX_CELL:g}] m")
    return float(cell)


def check_margin(margin: float | None, file: str) -> float:
    if margin is None:
        return DEFAULT_SAFETY_MARGIN
    if not (math.isfinite(margin) and 0 <= margin <= MAX_SAFETY_MARGIN):
        raise WorldError(file, "--margin", f"must be a number of metres within [0, {MAX_SAFETY_MARGIN:g}], got {margin!r}")
    return float(margin)


def check_map_shape(rows: int, cols: int, file: str, fieldname: str, limit: int = MAX_MAP_PIXELS, unit: str = "pixels") -> None:
    """A source map's declared size, refused before anything of that size is allocated or read."""
    if rows * cols > limit:
        raise WorldError(file, fieldname, f"{cols} x {rows} = {rows * cols:,} {unit} exceed the limit of {limit:,}")


def grid_world(
    *,
    file: str,
    name: str,
    occ_fine: np.ndarray,
    pad_occupied: bool,
    fine: float,
    cell: float,
    start: tuple[float, float],
    goal: tuple[float, float],
    shift: tuple[float, float],
    margin: float,
    start_field: str,
    goal_field: str,
    describe_source,
    description: str,
    tags: tuple[str, ...],
    notes: tuple[str, ...] = (),
    start_yaw: float | None = None,
    robot_radius: float | None = None,
    robot: RobotConfig | None = None,
) -> Imported:
    """A world of boxes from a fine occupancy grid (origin at the field's origin), start and goal in world metres."""
    shape = coarse_shape(occ_fine.shape, fine, cell)
    if shape[0] * shape[1] > MAX_GRID_CELLS:  # before the resampled grid is allocated
        raise WorldError(file, "--cell", f"the world's grid of {shape[0]} x {shape[1]} = {shape[0] * shape[1]:,} cells of {cell:g} m "
                                         f"exceeds the limit of {MAX_GRID_CELLS:,} cells (give a coarser --cell)")
    need = (math.ceil(shape[0] * cell / fine - 1e-9), math.ceil(shape[1] * cell / fine - 1e-9))
    if need != occ_fine.shape:
        padded = np.full((max(need[0], occ_fine.shape[0]), max(need[1], occ_fine.shape[1])), pad_occupied, dtype=bool)
        padded[: occ_fine.shape[0], : occ_fine.shape[1]] = occ_fine
        occ_fine = padded
    occ = resample(occ_fine, fine, cell, shape) if cell != fine else occ_fine[: shape[0], : shape[1]].copy()
    size = (shape[0] * cell, shape[1] * cell)
    for fieldname, p in ((start_field, start), (goal_field, goal)):
        if not (0 <= p[0] < size[0] and 0 <= p[1] < size[1]):
            src = (p[0] - shift[0], p[1] - shift[1])
            raise WorldError(
                file,
                fieldname,
                f"({src[0]:g}, {src[1]:g}) lies outside the map [{-shift[0]:g}, {size[0] - shift[0]:g}) x [{-shift[1]:g}, {size[1] - shift[1]:g})",
            )
    world = World(
        name=name,
        size=size,
        start=start,
        goal=goal,
        cell=cell,
        start_yaw=start_yaw,
        robot=replace(robot or RobotConfig(), safety_margin=margin),
        boxes=boxes_from_occupancy(occ, cell),
        source=file,
        description=description,
        tags=tags,
    )
    return finish(world, occ, file, shift, fine, margin, start_field, goal_field, describe_source, notes, robot_radius)


def finish(world, occ, file, shift, fine, margin, start_field, goal_field, describe_source, notes, robot_radius=None) -> Imported:
    """Check start and goal on the inflated grid (see the module docstring) and package the result."""
    from ..robot_model import lidar_fov

    # the robot's own lidar: a shipped robot's field of view (the Jackal's 270°), else the default 360°
    world = replace(world, name=default_world_name(world.name), sensor=replace(world.sensor, fov=lidar_fov(world.robot.model)))
    check_limits(world, file)  # the world file's limits (inflation in cells, obstacle count, ...) before the grids are inflated
    grid = world.grid
    radius = robot_footprint(world) if robot_radius is None else robot_radius

    def describe(c):
        x, y = grid.center(c)
        return describe_source(x - shift[0], y - shift[1], c)

    blocked = check_endpoints(occ, world.cell, world.start_cell, world.goal_cell, radius, margin, file, start_field, goal_field, describe)
    # What will be written must load: every rule and limit of world files, checked on the TOML text itself.
    world_from_dict(parse_toml(dump_world(world), file), file=file, default_name=world.name)
    return Imported(world=world, occupancy=occ, blocked=blocked, shift=shift, source_cell=fine, notes=tuple(notes))
