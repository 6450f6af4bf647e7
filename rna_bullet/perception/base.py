"""The perception interface: one observation in, the planner's map and the tracked movers out.

A perception owns the robot's memory grid and what it keeps beside it (tracks,
holds); the episode loop (rna_bullet.episode) calls :meth:`Perception.update`
with every observation its backend senses, in the order they were taken, and
hands the planner what it returns. Implementations: :class:`~.scans.LidarPerception`
(ray scans → memory grid + tracker, physics) and :class:`~.exact.ExactPerception`
(the grid world's exact visual domain).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..types import MovingObstacle


class Perception(Protocol):
    #: The memory grid's state, uint8 (nx, ny): UNKNOWN / FREE / OCCUPIED from the evidence alone.
    state: np.ndarray

    def update(self, observation, t: float) -> tuple[np.ndarray, tuple[MovingObstacle, ...]]:
        """Fold one observation taken at time t in; returns (planning map, tracks).

        The planning map is what planners read (the state, plus cells a perception still holds
        occupied); :attr:`state` is the evidence alone, for the loop's unreachable recheck.
        """
        ...

    @property
    def planning_map(self) -> np.ndarray:
        """What planners read now (the last :meth:`update`'s planning map)."""
        ...

    def clear(self) -> None:
        """Forget the map (a controller's recovery asks for it: move_base's clear-costmap)."""
        ...
