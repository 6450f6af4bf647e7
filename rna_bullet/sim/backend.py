"""The physics backend of the episode loop: PyBullet at 240 Hz, the lidar, pure pursuit on the wheels.

A control period is ``240 / control_hz`` physics steps. Before them the
command is turned into wheel speeds once: a :class:`~rna_bullet.contract.Route`
through pure pursuit (held still within ``hold_tolerance`` of a hold point), a
:class:`~rna_bullet.contract.Velocity` or :class:`~rna_bullet.contract.WheelSpeeds`
as given. Scans are taken at the lidar's rate, at the physics step they fall on
(also between two control ticks when the rates do not divide), and handed to
the loop at its next :meth:`observations`. The trajectory is sampled every
``240 / sample_hz`` steps. The period ends the run at the first contact with a
body other than the ground; it stops stepping at the time limit.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from ..constants import PHYSICS_HZ
from ..contract import CommandError, Judgement, Route, RunConfig, Velocity, Verdict, WheelSpeeds
from ..control.pure_pursuit import ControllerState, PurePursuitConfig, face, pure_pursuit
from ..planning.base import PlannerConfig, TurnModel
from ..robot_model import RobotModel
from ..types import Scan
from ..world import World
from .camera import SimScene
from .lidar import Lidar, LidarConfig
from .physics import Simulation
from .robot import ACCELERATION


class PhysicsBackend:
    """:class:`~rna_bullet.contract.Backend` of one PyBullet world (its own DIRECT client)."""

    mode = "physics"

    def __init__(self, world: World, config: RunConfig, geometry: RobotModel | None = None):
        self.world, self.config = world, config
        self.geometry = geometry or world.robot_model
        self.sensor = config.sensor_for(world)  # the world's [sensor], as the config overrides it
        config.check_sensor(self.sensor, world)  # before PyBullet starts
        # The world's robot at its cruise speed: plain pure pursuit for a slow disc, regulated otherwise. It drives
        # backwards only with a lidar that sees behind it (a full sweep): else it would back into what it never saw.
        self.control = config.controller or PurePursuitConfig.for_robot(
            self.geometry, world.robot.speed, control_period=1.0 / config.control_hz, allow_reverse=self.sensor.fov >= 360.0)
        self.steps_control = round(PHYSICS_HZ / config.control_hz)
        self.steps_sample = round(PHYSICS_HZ / config.sample_hz)
        self.sim: Simulation | None = None
        self.trajectory: list[tuple[float, float, float, float]] = []
        #: wall seconds per stage, and the parts that are PyBullet's own: stepSimulation within physics (the rest
        #: is the simulation's bookkeeping: movers, contacts, clearance), rayTestBatch within sensing
        self.timing = {"physics": 0.0, "sensing": 0.0, "control": 0.0, "physics_stepping": 0.0, "sensing_cast": 0.0}

    def planner_config(self, base: PlannerConfig) -> PlannerConfig:
        """The planners' prediction counts the time the robot needs to turn and to accelerate (3.2 on a real
        robot): pure pursuit's turn law (its rate limit, gain, done angle, reversing with its hysteresis) and
        the acceleration from standstill: the controller's limit, the robot model's (regulated pure pursuit),
        or without one what the shipped disc's motors give (sim/robot.py ACCELERATION, measured)."""
        c = self.control
        turn = TurnModel(max_rate=c.max_yaw_rate, gain=c.turn_gain, done=c.turn_done_angle, reverse=c.allow_reverse,
                         hysteresis=c.reverse_hysteresis)
        acceleration = c.max_acceleration if math.isfinite(c.max_acceleration) else ACCELERATION
        return replace(base, turn=turn, acceleration=acceleration)

    def spawn(self, rng: np.random.Generator) -> Verdict | None:
        self.sim = Simulation(self.world, self.geometry)
        cfg = LidarConfig.for_robot(self.world, self.geometry, sensor=self.sensor,
                                    num_threads=self.config.lidar_threads)
        self.lidar = Lidar(self.sim.client, self.sim.robot.body_id, cfg, rng)
        self._scene = SimScene(self.sim.client)
        self.steps_scan = round(PHYSICS_HZ / cfg.rate_hz)
        self.controller_state = ControllerState()  # turning in place, driving backwards
        self.command = None
        self._pending: list[Scan] = []
        self._scanned_at = -1
        self._sample(force=True)
        return None

    @property
    def t(self) -> float:
        return self.sim.t

    def pose(self):
        return self.sim.robot.pose()

    def velocity(self) -> tuple[float, float]:
        return self.sim.robot.velocity()

    # ------------------------------------------------------------------ sensing

    def _scan(self) -> None:
        """One lidar scan now (3.3 step 1), for the loop's next observations()."""
        t0 = time.perf_counter()
        self._pending.append(self.lidar.scan(self.sim.robot.pose(), self.sim.t))
        self._scanned_at = self.sim.steps
        self.timing["sensing"] += time.perf_counter() - t0
        self.timing["sensing_cast"] += self.lidar.last_cast_seconds

    def observations(self) -> list[Scan]:
        if self.sim.steps % self.steps_scan == 0 and self._scanned_at != self.sim.steps:
            self._scan()
        out, self._pending = self._pending, []
        return out

    # ------------------------------------------------------------------ acting

    def driving_heading(self, pose) -> float:
        """The direction the robot at ``pose`` drives in: its yaw, or the reverse while pure pursuit drives it backwards."""
        return pose[2] + math.pi if self.controller_state.reverse else pose[2]

    def apply(self, command) -> None:
        if not isinstance(command, (Route, Velocity, WheelSpeeds)):
            raise CommandError(f"the physics backend takes a Route, Velocity or WheelSpeeds command, got {type(command).__name__}")
        self.command = command

    def _drive(self) -> None:
        """Control (3.3 step 6): the command as wheel speeds from the URDF's geometry."""
        robot, cmd = self.sim.robot, self.command
        if isinstance(cmd, WheelSpeeds):
            robot.set_wheel_speeds(cmd.left, cmd.right)
            return
        if isinstance(cmd, Velocity):
            robot.drive(cmd.v, cmd.omega)
            return
        pose = robot.pose()
        if cmd is None or cmd.points is None:
            robot.drive(0.0, 0.0)
            return
        if cmd.target is None and math.dist(pose[:2], cmd.points[-1]) < min(self.config.hold_tolerance, 0.4 * self.world.cell):
            omega = 0.0
            if cmd.face is not None:
                omega, self.controller_state = face(pose, cmd.face, self.control, self.controller_state)
            robot.drive(0.0, omega)
            return
        v, omega, self.controller_state = pure_pursuit(pose, cmd.points, self.control, self.controller_state, known=cmd.known)
        robot.drive(v, omega)

    def advance(self, until: float) -> Verdict | None:
        sim = self.sim
        t0 = time.perf_counter()
        self._drive()
        self.timing["control"] += time.perf_counter() - t0
        for _ in range(self.steps_control):
            t0 = time.perf_counter()
            contacts = sim.step()
            self.timing["physics"] += time.perf_counter() - t0
            self.timing["physics_stepping"] = sim.stepping_seconds
            if sim.steps % self.steps_scan == 0 and sim.steps % self.steps_control:
                self._scan()  # a scan between two control ticks (a rate that does not divide the control rate)
            self._sample()
            if contacts:
                return Verdict("collision", f"touched {contacts[0].body}", tuple(c.to_json() for c in contacts))
            if sim.t >= until - 1e-9:
                return None
        return None

    # ------------------------------------------------------------------ records

    def _sample(self, force: bool = False) -> None:
        sim = self.sim
        if not force and sim.steps % self.steps_sample:
            return
        if self.trajectory and abs(self.trajectory[-1][0] - sim.t) < 1e-12:
            return
        x, y, yaw = sim.robot.pose()
        self.trajectory.append((round(sim.t, 6), x, y, math.degrees(yaw)))

    def end(self) -> None:
        self._sample(force=True)

    def judgement(self) -> Judgement:
        sim, extras = self.sim, {}
        if self.world.movers:  # the movers' own judges (docs/results.md "extras"), on the true shapes
            extras = {"min_mover_distance": sim.min_mover_gap, "discomfort": sim.discomfort_steps / max(sim.steps, 1)}
        return Judgement(sim_time=round(sim.t, 6), min_clearance=sim.min_clearance, extras=extras)

    def scene(self) -> SimScene:
        return self._scene

    def close(self) -> None:
        if self.sim is not None:
            self.sim.close()
