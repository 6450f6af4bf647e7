"""The numbers of the simulated world that code outside ``sim/`` needs, without importing PyBullet.

Loading and checking a world (world.sensor_problem), plotting it (record/plot.py) and
drawing its legend (record/video.py) use these; sim/ builds the PyBullet world from them.
"""

from __future__ import annotations

#: Physics steps per simulated second (sim/physics.py steps at this fixed rate).
PHYSICS_HZ = 240
#: Height and thickness of the boundary walls (metres), when a world has walls.
WALL_HEIGHT = 1.0
WALL_THICKNESS = 0.2
#: The most rays one PyBullet ``rayTestBatch`` casts (``pybullet.MAX_RAY_INTERSECTION_BATCH_SIZE``,
#: checked against PyBullet by tests/test_lidar.py): the most rays a [sensor] may have.
MAX_RAYS = 16384
#: Metres between the robot's footprint and a mover below which a person would be uncomfortable: CrowdNav's
#: discomfort distance (Chen et al., ICRA 2019). The judges report the share of the run's time spent closer.
DISCOMFORT_DISTANCE = 0.2
#: The bodies' colours (RGBA) in the PyBullet scene, and so in the recordings' legend.
SCENE_COLOURS = {
    "wall": (0.55, 0.55, 0.55, 1.0),
    "box": (0.80, 0.55, 0.30, 1.0),
    "cylinder": (0.45, 0.65, 0.35, 1.0),
    "mover": (0.85, 0.20, 0.20, 1.0),
    "ground": (0.92, 0.92, 0.90, 1.0),
}


def ray_start_offset(footprint_radius: float) -> float:
    """Where the lidar's rays start, metres from the base: just outside the robot's footprint, so it never sees itself."""
    return footprint_radius + 0.02
