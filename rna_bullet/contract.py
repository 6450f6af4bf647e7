"""The loop's contract with its backends: how a run is configured, the commands, and how a period ends.

:class:`~rna_bullet.episode.Episode` drives a :class:`Backend` with these types; the backends
(:mod:`rna_bullet.sim.backend`, :mod:`rna_bullet.gridworld`) implement it and import them from here, so
neither imports the loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from .constants import PHYSICS_HZ
from .control.pure_pursuit import PurePursuitConfig
from .planning.base import PlannerConfig
from .types import Cell, Pose
from .world import SensorConfig, World, sensor_problem


@dataclass(frozen=True)
class RunConfig:
    """How a run is carried out; the defaults are the project's standard setting."""

    # The sensor is the world's [sensor] table (world.SensorConfig); these override single fields when set.
    lidar_rays: int | None = None
    lidar_rate: float | None = None  # scans per second
    range_sigma: float | None = None  # lidar range noise, metres
    dropout: float | None = None  # fraction of dropped rays
    lidar_threads: int = 0  # rayTestBatch threads (0: all cores; rays are independent, so results do not change)
    control_hz: float = 60.0  # pure pursuit updates per second (divides 240 Hz)
    sample_hz: float = 20.0  # trajectory samples per second (docs/results.md: at least every 0.05 s)
    replan_radius: float = 0.1  # re-plan when this close to the next cell's centre (no stop per cell)
    hold_tolerance: float = 0.05  # while waiting, hold within this of the cell centre (at most 0.4·δ, inside the arrival radius)
    unreachable_patience: float = 2.0  # seconds the planner must keep saying "unreachable" before the run ends
    map_hold: float = 0.5  # seconds per occupied scan a cleared cell still reads occupied to the planner (perception.mapping)
    time_limit: float | None = None  # overrides the world's
    max_decisions: int | None = None  # end the run as "timeout" after this many decisions (None: no such limit)
    goal_radius: float | None = None  # arrival within this many metres of the world's goal point (the BARN protocol's
    #   1 m, rna_bullet/barn.py); None: the base within δ/2 of the goal cell's centre
    controller: PurePursuitConfig | None = None  # default: pure pursuit at the world's V_R

    def __post_init__(self):
        for name, hz in (("control_hz", self.control_hz), ("sample_hz", self.sample_hz)):
            if hz <= 0 or abs(PHYSICS_HZ / hz - round(PHYSICS_HZ / hz)) > 1e-9:
                raise ValueError(f"{name} must divide the physics rate of {PHYSICS_HZ} Hz, got {hz}")
        if self.max_decisions is not None and (isinstance(self.max_decisions, bool) or self.max_decisions < 0):
            raise ValueError(f"max_decisions must be a whole number >= 0 or None, got {self.max_decisions!r}")
        if self.goal_radius is not None and not (isinstance(self.goal_radius, (int, float)) and 0 < self.goal_radius < math.inf):
            raise ValueError(f"goal_radius must be a positive number of metres or None, got {self.goal_radius!r}")
        self.check_sensor(self.sensor_for(None))

    _SENSOR_FIELDS = (("rays", "lidar_rays"), ("rate", "lidar_rate"), ("range_sigma", "range_sigma"), ("dropout", "dropout"))

    def sensor_for(self, world: World | None) -> SensorConfig:
        """The world's [sensor] with the fields this config sets (the defaults' without a world)."""
        base = world.sensor if world is not None else SensorConfig()
        return replace(base, **{key: getattr(self, mine) for key, mine in self._SENSOR_FIELDS if getattr(self, mine) is not None})

    def check_sensor(self, sensor: SensorConfig, world: World | None = None) -> None:
        """A ValueError naming the field when these sensor settings are wrong (world.sensor_problem)."""
        problem = sensor_problem(sensor, world)
        if problem is not None:
            name = dict(self._SENSOR_FIELDS).get(problem[0], problem[0])
            raise ValueError(f"sensor {name}: {problem[1]}")

    def time_limit_for(self, world: World) -> float:
        return self.time_limit if self.time_limit is not None else world.effective_time_limit


# ---------------------------------------------------------------------------- commands and verdicts


@dataclass(frozen=True)
class Route:
    """Drive along these points (metres; pure pursuit in physics, cell by cell in the grid world).

    ``target`` is the next cell the planner chose; None means hold at ``points[-1]``, turned to drive off
    along ``face`` (radians) when that is given: a timed plan's wait, so that it leaves on time.
    """

    points: np.ndarray
    cells: frozenset[Cell]
    target: Cell | None
    known: Any = None  # the robot's map for the controller's footprint checks (control.collision_check.KnownMap)
    face: float | None = None


@dataclass(frozen=True)
class Velocity:
    """A unicycle command: forward speed v (m/s, negative backwards) and yaw rate ω (rad/s)."""

    v: float
    omega: float


@dataclass(frozen=True)
class WheelSpeeds:
    """The wheels' angular velocities (rad/s), left and right."""

    left: float
    right: float


Command = Route | Velocity | WheelSpeeds


class CommandError(ValueError):
    """A command the backend cannot carry out (the message is the run's error message as it stands)."""


@dataclass(frozen=True)
class Verdict:
    """How a backend's period ended the run: the status, why, and the contacts (docs/results.md ``collisions``)."""

    status: str
    message: str = ""
    contacts: tuple[dict, ...] = ()


@dataclass(frozen=True)
class Judgement:
    """The backend's measurements of a finished run (the judge's ground truth)."""

    sim_time: float
    min_clearance: float  # least distance from the footprint to a true shape or mover (inf: nothing to measure)
    extras: dict = field(default_factory=dict)  # the mode's own numbers (docs/results.md "extras")


class Backend(Protocol):
    """A simulated world the episode runs in: spawn, sense, apply a command, advance time, judge."""

    mode: str  # "physics" or "grid"
    t: float  # simulated seconds since the spawn
    trajectory: list  # [t, x, y, yaw_degrees] samples (docs/results.md), kept by the backend as time advances
    timing: dict  # wall seconds of its stages ("physics", "sensing", "control")

    def planner_config(self, base: PlannerConfig) -> PlannerConfig:
        """The planners' knowledge of how this backend's robot moves (its turn model and acceleration)."""
        ...

    def spawn(self, rng: np.random.Generator) -> Verdict | None:
        """Build the world and place the robot; a verdict when the start itself is a contact."""
        ...

    def observations(self) -> list:
        """Sense: the observations taken since the last call and now, oldest first (may be none)."""
        ...

    def pose(self) -> Pose: ...

    def velocity(self) -> tuple[float, float]:
        """The base's measured (forward speed m/s, yaw rate rad/s)."""
        ...

    def driving_heading(self, pose: Pose) -> float | None:
        """The direction the robot at ``pose`` drives in (its yaw, or the reverse while backing), for the
        predictions' turn model; None when nothing constrains it (a robot that turns at once)."""
        ...

    def apply(self, command: Command) -> None:
        """Take the command for the next period (a :class:`CommandError` when it cannot)."""
        ...

    def advance(self, until: float) -> Verdict | None:
        """One control period (never past ``until``); a verdict when it ended the run."""
        ...

    def end(self) -> None:
        """The run is over: the last trajectory sample."""
        ...

    def judgement(self) -> Judgement: ...

    def scene(self) -> Any:
        """What observers may render the true world with (a camera), or None."""
        ...

    def close(self) -> None: ...
