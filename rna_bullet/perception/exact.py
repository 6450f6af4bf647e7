"""The grid world's perception (paper Section 2): the visual domain's cells and movers, exactly.

Each observation (:class:`~rna_bullet.types.VDObservation`) gives the true
static state of every cell of the VD and the movers whose centre lies in it;
the memory grid keeps what was seen. Nothing is held: the planning map is the
memory itself.
"""

from __future__ import annotations

import numpy as np

from ..grid import GridSpec
from ..types import UNKNOWN, MovingObstacle, VDObservation


class ExactPerception:
    """:class:`~.base.Perception` of the grid world's robot."""

    def __init__(self, grid: GridSpec):
        self.state = np.full(grid.shape, UNKNOWN, dtype=np.uint8)
        self.tracks: tuple[MovingObstacle, ...] = ()

    @property
    def planning_map(self) -> np.ndarray:
        return self.state

    def update(self, observation: VDObservation, t: float) -> tuple[np.ndarray, tuple[MovingObstacle, ...]]:
        self.state[observation.box][observation.mask] = observation.states
        self.tracks = observation.movers
        return self.state, self.tracks

    def clear(self) -> None:
        self.state[:] = UNKNOWN
