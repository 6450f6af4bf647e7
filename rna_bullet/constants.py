"""The numbers of the simulated world that code outside ``sim/`` needs, without importing PyBullet.

Loading and checking a world (world.sensor_problem) uses these; sim/ builds the PyBullet world from them.
"""

from __future__ import annotations

#: Physics steps per simulated second (sim/physics.py steps at this fixed rate).
PHYSICS_HZ = 240
#: Height and thickness of the boundary walls (metres), when a world has walls.
WALL_HEIGHT = 1.0
WALL_THICKNESS = 0.2
#: The most rays one PyBullet ``rayTestBatch`` casts (``pybullet.MAX_RAY_INTERSECTION_BATCH_SIZE``,
#: checked against PyBullet by tests/test_sensor.py): the most rays a [sensor] may have.
MAX_RAYS = 16384
