"""Perception from lidar scans (physics): the memory grid, the mover tracker and the map hold.

Per scan (docs/algorithm.md, sensing; paper 3.2): the tracker finds the moving
obstacles first, the scan then goes into the memory grid without the moving
tracks' hits, and the cells under each track are released from the map hold
(their hits were the mover's, not a static obstacle's; :meth:`MemoryGrid.release`).
The planner reads the held map (:attr:`MemoryGrid.planning_state`).
"""

from __future__ import annotations

import time

import numpy as np

from ..grid import GridSpec
from ..types import MovingObstacle, Scan
from ..world import disc_cells
from .mapping import MemoryGrid
from .tracking import Tracker, TrackerConfig


class LidarPerception:
    """:class:`~.base.Perception` of a robot with a planar lidar of range noise ``range_sigma``."""

    def __init__(self, grid: GridSpec, range_sigma: float = 0.0, hold: float = 0.5):
        self.grid, self.range_sigma, self.hold = grid, float(range_sigma), float(hold)
        self.memory = MemoryGrid.for_noise(grid, self.range_sigma, hold=self.hold)
        self.tracker = Tracker(TrackerConfig.for_noise(self.range_sigma))
        self.tracks: tuple[MovingObstacle, ...] = ()
        self.last_scan: Scan | None = None
        #: wall seconds of its two parts (the run's ``timing``: perception_tracking, perception_mapping)
        self.timing = {"perception_tracking": 0.0, "perception_mapping": 0.0}

    @property
    def state(self) -> np.ndarray:
        return self.memory.state

    @property
    def planning_map(self) -> np.ndarray:
        return self.memory.planning_state

    def update(self, scan: Scan, t: float) -> tuple[np.ndarray, tuple[MovingObstacle, ...]]:
        self.last_scan = scan
        t0 = time.perf_counter()
        self.tracks = tuple(self.tracker.update(scan, self.memory))
        t1 = time.perf_counter()
        self.memory.update(scan, exclude=self.tracker.moving_indices)
        for track in self.tracks:  # the cells under a mover held its hits, not a static obstacle's
            self.memory.release(disc_cells(track.position, track.radius + self.grid.cell / 2, self.grid))
        self.timing["perception_tracking"] += t1 - t0
        self.timing["perception_mapping"] += time.perf_counter() - t1
        return self.memory.planning_state, self.tracks

    def clear(self) -> None:
        """A new, empty memory grid (the tracker keeps its tracks)."""
        self.memory = MemoryGrid.for_noise(self.grid, self.range_sigma, hold=self.hold)
