"""The neutral types every layer shares: cells, cell states, sensor scans and tracked movers.

Perception produces them, planning and control read them, the backends (sim/,
gridworld.py) fill them; this module imports numpy only, so no layer depends on
another for its vocabulary (docs/architecture.md; the data flow world → sim → sensor →
grid map → planner → controller).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: A grid cell (i, j): i the column (x), j the row (y); see :mod:`rna_bullet.grid`.
Cell = tuple[int, int]

#: A pose (x, y in metres, yaw in radians).
Pose = tuple[float, float, float]

# Cell states of the memory grid (perception produces it, planners read it).
UNKNOWN = np.uint8(0)
FREE = np.uint8(1)
OCCUPIED = np.uint8(2)


@dataclass(frozen=True)
class MovingObstacle:
    """A tracked moving obstacle as perception hands it over (paper 3.2): all in metres and seconds."""

    position: tuple[float, float]
    velocity: tuple[float, float]
    radius: float
    t: float  # the time the estimate refers to

    def position_at(self, t: float) -> tuple[float, float]:
        """Constant-velocity extrapolation p + v·(t − t0)."""
        dt = t - self.t
        return (self.position[0] + self.velocity[0] * dt, self.position[1] + self.velocity[1] * dt)


@dataclass(frozen=True)
class Scan:
    """One lidar sweep (docs/algorithm.md, sensing). Arrays have one entry per ray.

    ``angles``: world-frame bearing of each ray (radians); ``ranges``: distance
    from ``origin`` to the hit, ``max_range`` when nothing lies within range,
    NaN for a dropped ray; ``hit``: the ray hit something within range;
    ``points``: (N, 2) world coordinates origin + range·(cos, sin), NaN where
    dropped (so a point keeps its ray's index); ``closed``: the rays sweep the
    full circle, so the last neighbours the first (a partial field of view's
    ends do not meet: nothing is seen between them); ``directions``: (N, 2) the
    unit vectors (cos, sin) of the bearings, as the points were computed.
    """

    t: float
    origin: tuple[float, float]
    angles: np.ndarray
    ranges: np.ndarray
    hit: np.ndarray
    points: np.ndarray
    max_range: float
    closed: bool = True
    directions: np.ndarray | None = None

    @property
    def hit_points(self) -> np.ndarray:
        return self.points[self.hit]


@dataclass(frozen=True)
class VDObservation:
    """What the grid world's robot senses (paper Section 2): the exact state of every cell of its
    visual domain, and every mover whose centre lies in it, with its true position and velocity."""

    t: float
    box: tuple[slice, slice]  # the window of cells around the robot
    mask: np.ndarray  # the VD cells of the window (bool)
    states: np.ndarray  # FREE / OCCUPIED of the masked cells, in mask order
    movers: tuple[MovingObstacle, ...]
