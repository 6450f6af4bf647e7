"""The episode runner: the one loop of paper Section 3.3 on the physics robot.

    sense → map and track → plan → control → physics steps → observe

It stops on arrival (base within δ/2 of the goal cell's centre), at the first
contact, at the time limit, or when the planner proves the goal unreachable.
The navigator's inputs are the lidar scans, its own pose and the goal; the
simulation's ground truth is used only to judge (contacts, clearance).
Observers (the recorder) are called by the loop and never change it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Protocol

import numpy as np

from .constants import PHYSICS_HZ
from .control.pure_pursuit import ControllerState, PurePursuitConfig, closest_segment, heading_error, pure_pursuit
from .grid import Cell
from .perception.mapping import MemoryGrid
from .perception.tracking import Tracker, TrackerConfig
from .planning import make_planner
from .planning.base import OCCUPIED, Decision, MovingObstacle, PlannerConfig
from .planning.prediction import Motion, predict
from .result import RunResult, planning_stats
from .robot_model import RobotGeometry
from .sim.lidar import Lidar, LidarConfig, Scan
from .sim.physics import Contact, Simulation
from .world import SensorConfig, World, disc_cells, load_world, sensor_problem, static_occupancy

MODES = ("physics", "grid")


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
    sample_hz: float = 20.0  # trajectory samples per second (FORMATS.md: at least every 0.05 s)
    replan_radius: float = 0.1  # re-plan when this close to the next cell's centre (no stop per cell)
    hold_tolerance: float = 0.05  # while waiting, hold within this of the cell centre (at most 0.4·δ, inside the arrival radius)
    unreachable_patience: float = 2.0  # seconds the planner must keep saying "unreachable" before the run ends
    map_hold: float = 0.5  # seconds per occupied scan a cleared cell still reads occupied to the planner (perception.mapping)
    time_limit: float | None = None  # overrides the world's
    controller: PurePursuitConfig | None = None  # default: pure pursuit at the world's V_R

    def __post_init__(self):
        for name, hz in (("control_hz", self.control_hz), ("sample_hz", self.sample_hz)):
            if hz <= 0 or abs(PHYSICS_HZ / hz - round(PHYSICS_HZ / hz)) > 1e-9:
                raise ValueError(f"{name} must divide the physics rate of {PHYSICS_HZ} Hz, got {hz}")
        self._check_sensor(self.sensor_for(None))

    _SENSOR_FIELDS = (("rays", "lidar_rays"), ("rate", "lidar_rate"), ("range_sigma", "range_sigma"), ("dropout", "dropout"))

    def sensor_for(self, world: World | None) -> SensorConfig:
        """The world's [sensor] with the fields this config sets (the defaults' without a world)."""
        base = world.sensor if world is not None else SensorConfig()
        return replace(base, **{key: getattr(self, mine) for key, mine in self._SENSOR_FIELDS if getattr(self, mine) is not None})

    def _check_sensor(self, sensor: SensorConfig, world: World | None = None) -> None:
        problem = sensor_problem(sensor, world)
        if problem is not None:
            name = dict(self._SENSOR_FIELDS).get(problem[0], problem[0])
            raise ValueError(f"sensor {name}: {problem[1]}")


@dataclass(frozen=True)
class LoopView:
    """What observers see at a control tick: the loop's state, read-only."""

    t: float
    sim: Simulation
    pose: tuple[float, float, float]
    memory: np.ndarray  # the memory grid's state (UNKNOWN / FREE / OCCUPIED)
    tracks: tuple[MovingObstacle, ...]
    decision: Decision | None
    trajectory: Sequence[tuple[float, float, float, float]]
    planner: str
    status: str  # "running" or the final status


class Observer(Protocol):
    def on_tick(self, view: LoopView) -> None: ...
    def on_end(self, view: LoopView, result: RunResult) -> None: ...


@dataclass
class _Timing:
    physics: float = 0.0
    sensing: float = 0.0
    perception: float = 0.0
    planning: float = 0.0
    control: float = 0.0
    observers: float = 0.0
    planning_ms: list = field(default_factory=list)


def run(
    world: World | str | Path,
    planner: str = "rna",
    seed: int = 0,
    mode: str = "physics",
    config: RunConfig | None = None,
    observers: Sequence[Observer] = (),
) -> RunResult:
    """Run one episode and return its :class:`RunResult` (FORMATS.md).

    ``world`` is a :class:`World` or the path of a world file; ``planner`` one of
    ``rna_bullet.PLANNERS``; ``mode`` "physics" (PyBullet) or "grid" (the paper's grid world).
    """
    if not isinstance(world, World):
        world = load_world(world)
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; known: {', '.join(MODES)}")
    config = config or RunConfig()
    if mode == "grid":
        from .gridworld import run_gridworld

        return run_gridworld(world, planner=planner, seed=seed)  # the robot's footprint from the URDF, as in physics
    return _PhysicsEpisode(world, planner, seed, config, observers).run()


class _PhysicsEpisode:
    """One run in physics; state lives here so the loop body stays readable."""

    def __init__(self, world: World, planner: str, seed: int, config: RunConfig, observers: Sequence[Observer]):
        self.world, self.planner_name, self.seed, self.config = world, planner, seed, config
        self.observers = tuple(observers)
        self.rng = np.random.default_rng(seed)
        geom = RobotGeometry.from_urdf()
        self.grid = world.grid
        self.control = config.controller or PurePursuitConfig(speed=world.robot.speed)
        # The planner's prediction counts the time the robot needs to turn (3.2 on a real robot).
        self.pcfg = replace(PlannerConfig.for_world(world, geom.footprint_radius),
                            turn_rate=self.control.max_yaw_rate, reverse=self.control.allow_reverse)
        truth = static_occupancy(world) if planner == "astar-oracle" else None  # the oracle's privilege, by definition
        self.planner = make_planner(planner, self.pcfg, true_static=truth)  # bad names fail before PyBullet starts
        sensor = config.sensor_for(world)  # the world's [sensor], as the config overrides it
        config._check_sensor(sensor, world)  # before PyBullet starts
        self.sim = Simulation(world, geom)
        lidar_cfg = LidarConfig.for_world(world, footprint_radius=geom.footprint_radius, sensor=sensor, num_threads=config.lidar_threads)
        self.lidar = Lidar(self.sim.client, self.sim.robot.body_id, lidar_cfg, self.rng)
        self.memory = MemoryGrid.for_noise(self.grid, sensor.range_sigma, hold=config.map_hold)
        self.tracker = Tracker(TrackerConfig.for_noise(sensor.range_sigma))
        self.goal_cell: Cell = world.goal_cell
        self.goal_xy = self.grid.center(self.goal_cell)
        self.tracks: tuple[MovingObstacle, ...] = ()
        self.decision: Decision | None = None
        self.route: np.ndarray | None = None  # the polyline pure pursuit follows, metres
        self.route_cells: set[Cell] = set()
        self.target: Cell | None = None
        self.controller_state = ControllerState()  # turning in place, driving backwards
        self.unreachable_since: float | None = None
        self.timing = _Timing()
        self.trajectory: list[tuple[float, float, float, float]] = []
        self.decisions = 0
        self.predicted = 0
        self.predicted_points: list[tuple[float, float, float]] = []
        self.subgoals: list[tuple[float, int, int]] = []

    # ------------------------------------------------------------------ the loop

    def run(self) -> RunResult:
        wall0 = time.perf_counter()
        status, message, contacts = "timeout", "", []
        try:
            status, message, contacts = self._loop()
        except Exception as exc:  # noqa: BLE001 - a crash inside a run is a result, not a lost run
            status, message = "error", f"{type(exc).__name__}: {exc}"
        finally:
            self._sample(force=True)
            result = self._result(status, message, contacts, time.perf_counter() - wall0)
            view = self._view(result.status)
            for obs in self.observers:
                obs.on_end(view, result)
            self.sim.close()
        return result

    def _loop(self) -> tuple[str, str, list[Contact]]:
        sim, cfg = self.sim, self.config
        steps_scan = round(PHYSICS_HZ / self.lidar.config.rate_hz)
        steps_control = round(PHYSICS_HZ / cfg.control_hz)
        self.steps_sample = round(PHYSICS_HZ / cfg.sample_hz)
        limit = cfg.time_limit if cfg.time_limit is not None else self.world.effective_time_limit
        self._sample(force=True)
        scanned = False  # a scan fell between two control ticks (a rate that does not divide the control rate)
        while True:
            new_scan = sim.steps % steps_scan == 0
            if new_scan:
                self._sense()
            new_scan, scanned = new_scan or scanned, False
            pose = sim.robot.pose()
            if math.dist(pose[:2], self.goal_xy) <= self.world.cell / 2:
                sim.robot.drive(0.0, 0.0)
                return "arrived", "", []
            if self._needs_decision(pose, new_scan):
                outcome = self._decide(pose)
                if outcome is not None:
                    return outcome, "the planner proved the goal enclosed in the known map", []
            t0 = time.perf_counter()
            self._drive(pose)
            self.timing.control += time.perf_counter() - t0
            for _ in range(steps_control):
                t0 = time.perf_counter()
                contacts = sim.step()
                self.timing.physics += time.perf_counter() - t0
                if sim.steps % steps_scan == 0 and sim.steps % steps_control:
                    self._sense()
                    scanned = True
                self._sample()
                if contacts:
                    return "collision", f"touched {contacts[0].body}", contacts
                if sim.t >= limit - 1e-9:
                    return "timeout", f"time limit {limit:g} s reached", []
            if self.observers:
                t0 = time.perf_counter()
                view = self._view("running")
                for obs in self.observers:
                    obs.on_tick(view)
                self.timing.observers += time.perf_counter() - t0

    def _sense(self) -> None:
        """Sense (3.3 step 1): one lidar scan into the memory grid and the tracker."""
        t0 = time.perf_counter()
        scan: Scan = self.lidar.scan(self.sim.robot.pose(), self.sim.t)
        t1 = time.perf_counter()
        self.tracks = tuple(self.tracker.update(scan, self.memory))
        self.memory.update(scan, exclude=self.tracker.moving_indices)
        for track in self.tracks:  # the cells under a mover held its hits, not a static obstacle's
            self.memory.release(disc_cells(track.position, track.radius + self.world.cell / 2, self.grid))
        t2 = time.perf_counter()
        self.timing.sensing += t1 - t0
        self.timing.perception += t2 - t1

    def _needs_decision(self, pose, new_scan: bool) -> bool:
        if self.decision is None or self.target is None:
            return self.decision is None or new_scan  # first step, or waiting: reconsider with every scan
        cell = self.grid.cell_of(pose)
        if self._to_go(pose) < self.config.replan_radius:
            return True  # nearing the next cell: plan the next step without stopping
        if not new_scan:
            return False
        if cell not in self.route_cells:
            return True  # pushed off the planned cells
        if self.tracks and not self._route_is_safe(pose):
            return True  # a moving obstacle will cut the way being driven: plan again now (3.2)
        return any(self.memory.planning_state[c] == OCCUPIED for c in self.route_cells)  # the path ahead was found blocked

    def _route_is_safe(self, pose) -> bool:
        """Collision prediction (3.2) for the rest of the route as the robot will really drive it:
        from where it stands, after turning toward the route if it must, at V_R."""
        route = self.route
        here = np.asarray(pose[:2], dtype=float)
        k0, _ = closest_segment(route, here)
        points = np.vstack([here[None, :], route[k0 + 1 :]])
        legs = np.hypot(*np.diff(points, axis=0).T)
        turn = abs(heading_error(pose, points[1], self.control, self.controller_state.reverse)[0]) if legs[0] > 1e-6 else 0.0
        delay = turn / self.control.max_yaw_rate if turn > self.control.turn_in_place_angle else 0.0
        times = self.sim.t + delay + np.concatenate([[0.0], np.cumsum(legs)]) / self.pcfg.speed
        if delay:  # standing while it turns
            points, times = np.vstack([here[None, :], points]), np.concatenate([[self.sim.t], times])
        cells = tuple(self.grid.cell_of(q) for q in points)
        motion = Motion(cells, points, times)
        return not predict(motion, self.tracks, self.pcfg.robot_radius, self.pcfg.safety_margin)

    def _to_go(self, pose) -> float:
        """Distance still to go along the route's first leg to its end (lateral offset ignored)."""
        (ax, ay), (bx, by) = self.route[0], self.route[1]
        lx, ly = bx - ax, by - ay
        length = math.hypot(lx, ly)
        if length < 1e-9:
            return 0.0
        return length - ((pose[0] - ax) * lx + (pose[1] - ay) * ly) / length

    def _decide(self, pose) -> str | None:
        """Plan (3.3 steps 2–5) from the cell the robot is in; returns a final status or None."""
        cell = self.grid.cell_of(pose)
        t0 = time.perf_counter()
        decision = self.planner.decide(self.memory.planning_state, cell, self.goal_cell, self.tracks, self.sim.t, heading=pose[2])
        if decision.status == "unreachable" and self.memory.planning_state is not self.memory.state:
            # Held cells only steady the plan; that the goal is enclosed must follow from the evidence itself.
            decision = self.planner.decide(self.memory.state, cell, self.goal_cell, self.tracks, self.sim.t, heading=pose[2])
        dt = time.perf_counter() - t0
        self.timing.planning += dt
        self.timing.planning_ms.append(dt * 1e3)
        self.decisions += 1
        if decision.predicted_collisions:
            self.predicted += len(decision.predicted_collisions)
            self.predicted_points.extend((self.sim.t, pc.position[0], pc.position[1]) for pc in decision.predicted_collisions)
        if decision.subgoal is not None and (not self.subgoals or self.subgoals[-1][1:] != tuple(decision.subgoal)):
            self.subgoals.append((self.sim.t, int(decision.subgoal[0]), int(decision.subgoal[1])))
        self.decision = decision
        if decision.status == "unreachable":
            if self.unreachable_since is None:
                self.unreachable_since = self.sim.t
            self._hold(cell)
            if self.sim.t - self.unreachable_since >= self.config.unreachable_patience:
                return "unreachable"
            return None
        self.unreachable_since = None
        if decision.status == "move" and decision.next_cell is not None:
            cells = list(decision.path[1:]) if len(decision.path) > 1 else [decision.next_cell]
            if cells[0] != decision.next_cell:  # an evasive step off the planned path
                cells = [decision.next_cell]
            # The route runs through the centre of the robot's cell, so a bend there is rounded as planned.
            self.route = self.grid.centers(np.asarray([cell, *cells]))
            here = np.asarray(pose[:2])
            behind = float(np.dot(here - self.route[0], self.route[1] - self.route[0])) < 0
            if behind and math.dist(here, self.route[0]) > self.config.replan_radius:
                self.route = np.vstack([here[None, :], self.route])  # reach this cell's centre first
            self.route_cells = {cell, *cells}
            self.target = tuple(decision.next_cell)
        else:  # "wait" (or "arrived" by cell while the base is not yet within δ/2): hold at the cell's centre
            self._hold(cell)
        return None

    def _hold(self, cell: Cell) -> None:
        self.route = np.asarray([self.grid.center(cell)])
        self.route_cells = {cell}
        self.target = None

    def _drive(self, pose) -> None:
        """Control (3.3 step 6): pure pursuit along the route, wheel speeds from the URDF's geometry."""
        robot = self.sim.robot
        if self.route is None:
            robot.drive(0.0, 0.0)
            return
        if self.target is None and math.dist(pose[:2], self.route[-1]) < min(self.config.hold_tolerance, 0.4 * self.world.cell):
            robot.drive(0.0, 0.0)
            return
        v, omega, self.controller_state = pure_pursuit(pose, self.route, self.control, self.controller_state)
        robot.drive(v, omega)

    # ------------------------------------------------------------------ records

    def _sample(self, force: bool = False) -> None:
        sim = self.sim
        if not force and sim.steps % self.steps_sample:
            return
        if self.trajectory and abs(self.trajectory[-1][0] - sim.t) < 1e-12:
            return
        x, y, yaw = sim.robot.pose()
        self.trajectory.append((round(sim.t, 6), x, y, math.degrees(yaw)))

    def _view(self, status: str) -> LoopView:
        return LoopView(
            t=self.sim.t, sim=self.sim, pose=self.sim.robot.pose(), memory=self.memory.state, tracks=self.tracks,
            decision=self.decision, trajectory=self.trajectory, planner=self.planner_name, status=status,
        )

    def _result(self, status: str, message: str, contacts: list[Contact], wall: float) -> RunResult:
        traj = np.asarray([s[1:3] for s in self.trajectory], dtype=float).reshape(-1, 2)
        length = float(np.sum(np.hypot(*np.diff(traj, axis=0).T))) if len(traj) > 1 else 0.0
        t = self.timing
        return RunResult(
            world=self.world.name,
            world_file=self.world.source,
            planner=self.planner_name,
            seed=self.seed,
            status=status,
            sim_time=round(self.sim.t, 6),
            wall_time=wall,
            decisions=self.decisions,
            path_length=length,
            min_clearance=self.sim.min_clearance,
            robot_radius=self.sim.robot.geometry.footprint_radius,
            collisions=tuple(c.to_json() for c in contacts),
            planning_ms=planning_stats(t.planning_ms),
            predicted_collisions=self.predicted,
            trajectory=tuple(self.trajectory),
            mode="physics",
            message=message,
            subgoals=tuple(self.subgoals),
            predicted_points=tuple(self.predicted_points),
            timing={"physics": t.physics, "sensing": t.sensing, "perception": t.perception, "planning": t.planning,
                    "control": t.control, "observers": t.observers},
        )
