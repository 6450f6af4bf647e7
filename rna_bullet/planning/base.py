"""The interface every planner implements: memory grid + robot + goal + tracks → Decision.

Pure numpy. The episode loop (rna_bullet.episode), in physics and in the grid world alike, calls
``Planner.decide`` once per robot step (paper Section 3.3) and acts on the
returned :class:`Decision`; recordings and logs read the rest of it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..types import FREE, OCCUPIED, UNKNOWN, Cell, MovingObstacle

__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "Cell", "Decision", "MovingObstacle", "Planner", "PlannerConfig", "PredictedCollision"]


@dataclass(frozen=True)
class TurnModel:
    """How the robot turns before it drives off in a new direction: the one turn-time model of every
    prediction (planners and the episode's route check), the pure pursuit controller's law.

    The robot turns on the spot at min(gain·α, max_rate) until the heading error α is below ``done``;
    a differential drive reverses instead when that needs ``hysteresis`` less turning (ALGORITHM.md,
    "Controller and physics"). ``max_rate = inf`` turns at once (the grid world).
    """

    max_rate: float = math.inf  # rad/s
    gain: float = 4.0  # 1/s
    done: float = math.radians(6)
    reverse: bool = True
    hysteresis: float = math.radians(30)

    def angle(self, heading: float, direction: float) -> float:
        """The angle (radians) the robot turns from driving heading ``heading`` to drive along ``direction``."""
        forward = abs((direction - heading + math.pi) % (2 * math.pi) - math.pi)
        backward = math.pi - forward
        return backward if self.reverse and backward < forward - self.hysteresis else forward

    def seconds(self, angle: float) -> float:
        """Seconds a turn by ``angle`` takes: at the rate limit down to max_rate/gain, then exponentially to ``done``
        (at the rate limit all the way when max_rate/gain is below ``done``)."""
        if not math.isfinite(self.max_rate) or angle <= self.done:
            return 0.0
        knee = max(self.max_rate / self.gain, self.done)
        if angle > knee:
            return (angle - knee) / self.max_rate + math.log(knee / self.done) / self.gain
        return math.log(angle / self.done) / self.gain


@dataclass(frozen=True)
class PlannerConfig:
    """What a planner knows of the robot and its grid (from the world's [robot] table and the URDF)."""

    cell: float = 0.5  # δ in metres
    shape: tuple[int, int] = (1, 1)  # (nx, ny) of the whole field's grid
    visual_range: int = 6  # r, in cells
    vd_shape: str = "square"  # or "circle"
    neighbourhood: int = 8
    speed: float = 0.5  # V_R, m/s
    robot_radius: float = 0.17  # footprint radius ρ, metres
    safety_margin: float = 0.05  # metres, for inflation and collision prediction
    max_replans: int = 3  # 3.2: re-plan a few times at most
    turn: TurnModel = TurnModel()  # how long it turns before driving off (default: at once, as in the grid world)
    acceleration: float = math.inf  # m/s² from standstill to V_R (inf: at once, as in the grid world)

    @classmethod
    def for_world(cls, world, robot_radius: float) -> PlannerConfig:
        """The planner's knowledge of a world: its grid and [robot] table, and the robot's footprint radius.

        ``world`` is duck-typed (``cell``, ``grid.shape`` and ``robot`` with visual_range,
        vd_shape, neighbourhood, speed and safety_margin), as :class:`rna_bullet.world.World` has.
        """
        r = world.robot
        return cls(
            cell=world.cell,
            shape=world.grid.shape,
            visual_range=r.visual_range,
            vd_shape=r.vd_shape,
            neighbourhood=r.neighbourhood,
            speed=r.speed,
            robot_radius=robot_radius,
            safety_margin=r.safety_margin,
        )


@dataclass(frozen=True)
class PredictedCollision:
    """A collision predicted on the planned path (3.2)."""

    t: float  # absolute time of closest approach
    position: tuple[float, float]  # the obstacle's predicted centre then, metres
    cell: Cell  # the path cell the robot occupies then
    distance: float  # closest approach of the centres, metres
    mover: int  # index into the movers list given to decide()


@dataclass(frozen=True)
class Decision:
    """Everything one planning step decided (for the loop, recordings, logs and tests)."""

    status: str  # "move" | "wait" | "arrived" | "unreachable"
    next_cell: Cell | None  # the cell to drive to; None unless status == "move"
    path: tuple[Cell, ...] = ()  # the final local path, robot cell first
    subgoal: Cell | None = None  # the local target (the goal itself when it is in VD)
    marked: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))  # cells the ants marked
    temporary_obstacles: tuple[Cell, ...] = ()  # predicted collision cells blocked for this decision
    predicted_collisions: tuple[PredictedCollision, ...] = ()
    replans: int = 0  # how many times MSAC planned again after a prediction
    evaded: bool = False  # True when no safe path remained and the robot stepped aside
    timed: bool = False  # a step of a timed plan among movers (planning/safe_interval.py): driven from where it stands


class Planner(Protocol):
    """A navigator behind the common interface, chosen by name (see ``planning.make_planner``)."""

    name: str

    def decide(
        self,
        memory: np.ndarray,  # uint8 (nx, ny): UNKNOWN / FREE / OCCUPIED
        robot_cell: Cell,
        goal_cell: Cell,
        movers: Sequence[MovingObstacle],
        t: float,
        heading: float | None = None,  # the robot's driving heading (radians), for the time it needs to turn
        position: tuple[float, float] | None = None,  # where the robot stands (metres; default its cell's centre)
        speed: float = 0.0,  # how fast it drives along that heading now (m/s): the loop passes it when decide takes it
    ) -> Decision: ...
