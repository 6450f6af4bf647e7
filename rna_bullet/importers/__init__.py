"""Bring your own map: ROS map_server maps, MovingAI grid maps and BARN worlds → world files.

``import_map(source, ...)`` picks the importer by the file's suffix:

* ``.yaml`` / ``.yml`` — a ROS map_server map (:mod:`.ros_map`);
* ``.map``             — a MovingAI grid map, optionally with a ``.scen`` problem (:mod:`.movingai`);
* ``.npy``             — a BARN ``grid_N.npy`` (:mod:`.barn`).

Every importer returns an :class:`Imported`: the :class:`~rna_bullet.world.World`
(write it with :func:`rna_bullet.world.save_world`, which is atomic), the
world's static occupancy grid, the inflated planning grid used to check start
and goal, and the coordinate shift applied (world = source + shift).

Conventions common to all importers:

* The world's field starts at (0, 0); the source's coordinates are shifted
  (never rotated) so that the map's lower-left corner lands there.
* ``cell`` (``--cell``) resamples to a coarser grid: a coarse cell is occupied
  when any fine cell overlapping it is. Occupied cells become few boxes
  (:func:`.boxes.rectangles`), so the world's static occupancy reproduces the
  grid exactly. The field is padded up to whole coarse cells with the value
  unknown pixels get (``--unknown``).
* Start and goal must be free on the grid dilated by the robot's footprint
  (the inscribed radius of ``[robot] model``, a disc's radius: what the
  planners inflate by, see rna_bullet/footprint.py) plus the world's
  ``[robot] safety_margin`` — the planners' inflation of docs/algorithm.md
  Section 1 — with the field's boundary counted as a wall, and connected on
  that grid (8-connected, no corner cutting). Otherwise a one-line
  :class:`~rna_bullet.world.WorldError`.
* ``robot`` (``--robot``) and ``speed`` (``--speed``) set the world's
  ``[robot] model`` and cruise speed; by default the disc at 0.5 m/s. A shipped
  robot's lidar sets ``[sensor] fov`` (the Jackal's 270°).

Errors are :class:`~rna_bullet.world.WorldError`: one line naming the file,
the field and the problem; the command line turns them into exit code 2.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..world import WorldError, input_status
from .common import UNKNOWN_CHOICES, Imported, MapWarning, check_robot, finish, grid_world, robot_footprint


def import_map(
    source: str | Path,
    *,
    cell: float | None = None,
    start: tuple[float, float] | None = None,
    goal: tuple[float, float] | None = None,
    scen: str | Path | None = None,
    problem: int | None = None,
    unknown: str = "occupied",
    margin: float | None = None,
    resolution: float | None = None,
    name: str | None = None,
    robot: str | None = None,
    speed: float | None = None,
    reference: str | Path | None = None,
) -> Imported:
    """Import SOURCE (by suffix: .yaml/.yml ROS, .map MovingAI, .npy BARN); see the module docstring.

    ``reference``: BARN only, the reference path (``path_N.npy``) for the challenge's metric; by default the
    one beside the grid (``../path_files/path_N.npy``) when it exists."""
    path = Path(source)
    file = str(path)
    if unknown not in UNKNOWN_CHOICES:
        raise WorldError(file, "--unknown", f"must be free or occupied, got {unknown!r}")
    input_status(path, "map file")
    suffix = path.suffix.lower()
    if (scen is not None or problem is not None) and suffix != ".map":
        raise WorldError(file, "--scen", "scenario files are for MovingAI .map files only")
    if resolution is not None and suffix != ".map":
        raise WorldError(file, "--resolution", "only MovingAI maps take a resolution (ROS maps and BARN have their own)")
    if reference is not None and suffix != ".npy":
        raise WorldError(file, "--path", "only BARN grids take a reference path")
    robot_config = check_robot(robot, speed, file)
    if suffix in (".yaml", ".yml"):
        from .ros_map import import_ros_map

        out = import_ros_map(path, cell=cell, start=start, goal=goal, unknown=unknown, margin=margin, name=name, robot=robot_config)
    elif suffix == ".map":
        from .movingai import import_movingai

        out = import_movingai(path, cell=cell, start=start, goal=goal, scen=scen, problem=problem, margin=margin, resolution=resolution,
                              name=name, robot=robot_config)
    elif suffix == ".npy":
        from .barn import import_barn

        out = import_barn(path, cell=cell, start=start, goal=goal, margin=margin, name=name, robot=robot_config, reference=reference)
    else:
        raise WorldError(file, "", f"unknown map type {suffix or '(no suffix)'!r}: expected a ROS map .yaml, a MovingAI .map or a BARN grid_N.npy")
    return out


def with_name(imported: Imported, name: str) -> Imported:
    return replace(imported, world=replace(imported.world, name=name))


__all__ = ["UNKNOWN_CHOICES", "Imported", "MapWarning", "finish", "grid_world", "import_map", "robot_footprint"]
