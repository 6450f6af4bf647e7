"""The episode: the one loop of paper Section 3.3, over a backend that simulates the world.

    sense → perceive (map, tracks) → decide → command → advance time and judge → observe

One :class:`Episode` runs both modes: the backend (:class:`Backend`) is PyBullet
physics (:class:`rna_bullet.sim.backend.PhysicsBackend`) or the paper's grid world
(:class:`rna_bullet.gridworld.GridBackend`); the perception (:mod:`rna_bullet.perception`)
is the lidar's or the grid world's exact visual domain. Everything else is shared:
the planner (built from the registry, :func:`rna_bullet.planning.make_planner`),
when to decide, the route handed to the backend, the unreachable rule, the time
limit, the result (one builder; mode-specific numbers in ``extras``) and the
observers, which see a read-only :class:`LoopView`.

A tick is one control period (physics: 1/control_hz; grid world: one cell step
or one wait). The rules, in the order a tick applies them:

* **decide** on the first tick, when the robot nears the next cell's centre
  (``replan_radius``), after every observation while it waits, and, after an
  observation, when it was pushed off the route's cells, a cell of the route is
  found blocked, or a tracked mover will cut the route (3.2,
  :func:`rna_bullet.planning.prediction.route_is_safe`); a controller (a planner
  registered with ``drives=True``, e.g. ``dwa``) is asked for a wheel command every
  period instead, and a caller of ``tick(command)`` drives itself;
* **unreachable**: the planner says so on the planning map and again on the
  evidence alone (a held cell only steadies the plan), for ``unreachable_patience``
  seconds in a row; meanwhile the robot holds its cell;
* **judge**: the backend ends the run at the first contact (``collision``); then,
  where the robot stands at the end of the period (and at the spawn):
  **arrival**, the base within δ/2 of the goal cell's centre (the grid world's
  robot stands on cell centres, so there: on the goal cell; with
  ``RunConfig.goal_radius``, as the BARN protocol has it: within that of the
  world's goal point), else the **time
  limit** (the physics backend never steps past it; a grid step may end after it)
  and ``max_decisions`` (``timeout``).

The navigator's inputs are the observations, its own pose and the goal; the
backend's ground truth is used only to judge (contacts, clearance).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from .contract import (  # the loop's public types, from the contract its backends share (re-exported here)
    Backend,
    Command,
    CommandError,
    Judgement,  # noqa: F401
    Route,
    RunConfig,
    Velocity,
    Verdict,  # noqa: F401
    WheelSpeeds,  # noqa: F401
)
from .control.collision_check import KnownMap
from .control.pure_pursuit import closest_segment
from .oscillation import revisits
from .planning import make_planner, planner_spec
from .planning.base import Decision, Planner, PlannerConfig
from .planning.prediction import route_is_safe
from .result import RunResult, error_result, planning_stats
from .robot_model import RobotModel
from .types import OCCUPIED, Cell, MovingObstacle, Scan
from .world import World, field_edge_distance, load_world, static_occupancy

MODES = ("physics", "grid")


# ---------------------------------------------------------------------------- observers


@dataclass(frozen=True)
class LoopView:
    """What observers see at a control tick: the loop's state, read-only (no live simulation handle)."""

    t: float
    pose: tuple[float, float, float]
    memory: np.ndarray  # the memory grid's state (UNKNOWN / FREE / OCCUPIED)
    tracks: tuple[MovingObstacle, ...]
    decision: Decision | None
    trajectory: Sequence[tuple[float, float, float, float]]
    planner: str
    status: str  # "running" or the final status
    world: World | None = None
    mode: str = "physics"
    robot_radius: float = 0.17
    scene: Any = None  # physics: the backend's camera (sim.camera.SimScene); grid world: None
    velocity: tuple[float, float] = (0.0, 0.0)  # the base's measured (forward m/s, yaw rate rad/s): its odometry
    scan: Scan | None = None  # physics: the latest lidar scan perception took in (types.Scan); grid world: None


class Observer(Protocol):
    def on_tick(self, view: LoopView) -> None: ...
    def on_end(self, view: LoopView, result: RunResult) -> None: ...


# ---------------------------------------------------------------------------- the episode


def _takes(planner, keyword: str) -> bool:
    """Does the planner's ``decide`` take this keyword (by name, or any keyword)?"""
    import inspect

    try:
        params = inspect.signature(planner.decide).parameters.values()
    except (TypeError, ValueError, AttributeError):
        return False
    return any(p.name == keyword or p.kind is inspect.Parameter.VAR_KEYWORD for p in params)


def _backend_for(mode: str, world: World, config: RunConfig, geometry: RobotModel) -> Backend:
    if mode == "physics":
        from .sim.backend import PhysicsBackend

        return PhysicsBackend(world, config, geometry)
    from .gridworld import GridBackend

    return GridBackend(world, geometry.footprint_radius)


def _perception_for(backend: Backend, world: World, config: RunConfig):
    if backend.mode == "grid":
        from .perception.exact import ExactPerception

        return ExactPerception(world.grid)
    from .perception.scans import LidarPerception

    return LidarPerception(world.grid, config.sensor_for(world).range_sigma, hold=config.map_hold)


class Episode:
    """One navigation episode: :meth:`reset`, then :meth:`tick` until it returns a status, then :meth:`result`.

    ``planner`` is a registry name (a fresh planner per reset) or a ready
    :class:`~rna_bullet.planning.base.Planner` (used as it is); ``backend`` a mode
    ("physics", "grid"), a :class:`Backend` of one's own, or a factory of one (called
    at every reset: a backend instance serves one run).
    """

    def __init__(self, world: World | str | Path, planner: str | Planner = "rna", config: RunConfig | None = None,
                 observers: Sequence[Observer] = (), backend: str | Any = "physics"):
        self.world = world if isinstance(world, World) else load_world(world)
        if isinstance(backend, str) and backend not in MODES:
            raise ValueError(f"unknown mode {backend!r}; known: {', '.join(MODES)}")
        if isinstance(planner, str):
            self.spec = planner_spec(planner)  # an unknown name fails here, before anything runs
            self.planner_name = planner
            if isinstance(backend, str) and backend not in self.spec.modes:
                raise ValueError(f"planner {planner!r} drives the wheels itself (a controller): it runs in physics, "
                                 f"not in the grid world, which moves cell by cell")
        else:
            self.spec, self.planner_name = None, getattr(planner, "name", type(planner).__name__)
        self._planner_arg = planner
        self.config = config or RunConfig()
        self.observers = tuple(observers)
        self._backend_arg = backend
        self.mode = backend if isinstance(backend, str) else getattr(backend, "mode", "custom")
        self.geometry: RobotModel = self.world.robot_model  # the world's [robot] model: everything the loop knows of the robot
        self.backend: Backend | None = None
        self.status: str | None = None
        self._result: RunResult | None = None
        self._end_view: LoopView | None = None

    # ------------------------------------------------------------------ reset

    def reset(self, seed: int = 0) -> None:
        """Start (again): a new backend world, perception and (named) planner, the seed's generator."""
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a whole number >= 0, got {seed!r}")
        self.close()
        self.seed = int(seed)
        self.wall0 = time.perf_counter()
        self.status, self.message, self._result, self._end_view = None, "", None, None
        self.collisions: tuple[dict, ...] = ()
        self.limit = self.config.time_limit_for(self.world)
        self.grid = self.world.grid
        self.goal_cell: Cell = self.world.goal_cell
        self.goal_xy = self.grid.center(self.goal_cell)
        self.tracks: tuple[MovingObstacle, ...] = ()
        self.decision: Decision | None = None
        self.route: np.ndarray | None = None  # the polyline handed to the backend, metres
        self.route_cells: frozenset[Cell] = frozenset()
        self.target: Cell | None = None
        self.face: float | None = None  # a hold's heading to turn to (a timed plan's wait)
        self.unreachable_since: float | None = None
        self._last_command = None  # a controller's latest command (drives=True)
        self.decisions = self.predicted = 0
        self.side_changes, self._side = 0, 0  # the evasion's side of the way to the goal, and how often it changed
        self.predicted_points: list[tuple[float, float, float]] = []
        self.subgoals: list[tuple[float, int, int]] = []
        self.planning_ms: list[float] = []
        self.timing = {"perception": 0.0, "planning": 0.0, "observers": 0.0}
        self.perception = self.planning_map = None
        try:
            self.backend = self._make_backend()
            # Nav2's way for a footprint that is not a disc: plan on the inscribed radius (what any pose needs), and
            # the controller checks the footprint itself while it brakes and turns (control/collision_check.py)
            base = PlannerConfig.for_world(self.world, self.geometry.inscribed_radius)
            self.pcfg = self.backend.planner_config(base)
            if self.spec is not None:
                truth = static_occupancy(self.world) if self.spec.needs_true_map else None  # the oracle's privilege
                self.planner = make_planner(self.planner_name, self.pcfg, true_static=truth)
            else:
                self.planner = self._planner_arg
            self._speed_kw = _takes(self.planner, "speed")  # a planner of one's own may not take the robot's speed
            rng = np.random.default_rng(self.seed)
            verdict = self.backend.spawn(rng)
            self.perception = _perception_for(self.backend, self.world, self.config)
            self.planning_map = self.perception.state
        except Exception as exc:  # noqa: BLE001 - a run that cannot start is an "error" result
            self._fail_to_start(f"{type(exc).__name__}: {exc}")
            return
        self.timing["setup"] = time.perf_counter() - self.wall0  # the world built, the planner and perception made
        outcome = (verdict.status, verdict.message, verdict.contacts) if verdict is not None else self._judge()
        if outcome is not None:  # a contact at the start, or the start is the goal
            self._finish(*outcome)

    def _make_backend(self) -> Backend:
        arg = self._backend_arg
        if isinstance(arg, str):
            return _backend_for(arg, self.world, self.config, self.geometry)
        return arg if hasattr(arg, "spawn") and not isinstance(arg, type) else arg()  # an instance, or a factory

    # ------------------------------------------------------------------ the loop

    def run(self, seed: int = 0) -> RunResult:
        """:meth:`reset`, then :meth:`tick` until the run ends; its result."""
        self.reset(seed)
        try:
            while self.tick() is None:
                pass
        finally:
            if self.status is None:  # interrupted (Ctrl-C): observers still see the end, the world is closed
                self._finish("error", "interrupted", ())
        return self.result()

    def tick(self, command: Command | None = None) -> str | None:
        """One control period; the final status when the run ended, else None.

        With ``command`` the caller drives (a :class:`Velocity`, :class:`WheelSpeeds` or
        :class:`Route`) and the planner is not asked; otherwise the planner decides.
        """
        if self.status is not None:
            return self.status
        try:
            outcome = self._tick(command)
        except CommandError as exc:
            outcome = ("error", str(exc), ())
        except Exception as exc:  # noqa: BLE001 - a crash inside a run is a result, not a lost run
            outcome = ("error", f"{type(exc).__name__}: {exc}", ())
        if outcome is not None:
            self._finish(*outcome)
        return self.status

    def sense(self) -> bool:
        """Sense (3.3 step 1): the backend's new observations into perception; whether there were any."""
        observations = self.backend.observations()
        if observations:
            t0 = time.perf_counter()
            for obs in observations:
                self.planning_map, self.tracks = self.perception.update(obs, obs.t)
            self.timing["perception"] += time.perf_counter() - t0
        return bool(observations)

    def _judge(self):
        """Arrival, then the time limit and the decision limit, where the robot stands now."""
        here = self.backend.pose()[:2]
        if self.config.goal_radius is None:
            arrived = math.dist(here, self.goal_xy) <= self.world.cell / 2
        else:
            arrived = math.dist(here, self.world.goal) <= self.config.goal_radius
        if arrived:
            return "arrived", "", ()
        if self.backend.t >= self.limit - 1e-9:
            return "timeout", f"time limit {self.limit:g} s reached", ()
        if self.config.max_decisions is not None and self.decisions >= self.config.max_decisions:
            return "timeout", f"decision limit {self.config.max_decisions} reached", ()
        return None

    def _tick(self, command: Command | None):
        b = self.backend
        observed = self.sense()
        pose = b.pose()
        if command is None and self.spec is not None and self.spec.drives:
            outcome, command = self._control(pose)
            if outcome is not None:
                return outcome
        if command is None:
            if self._needs_decision(pose, observed):
                outcome = self._decide(pose)
                if outcome is not None:
                    return outcome
            command = Route(self.route, self.route_cells, self.target, KnownMap(self.planning_map, self.grid, self.geometry.outline),
                            face=self.face if self.target is None else None)
        b.apply(command)
        verdict = b.advance(self.limit)
        if verdict is not None:
            return verdict.status, verdict.message, verdict.contacts
        outcome = self._judge()
        if outcome is not None:
            return outcome
        if self.observers:
            t0 = time.perf_counter()
            view = self.view("running")
            for obs in self.observers:
                obs.on_tick(view)
            self.timing["observers"] += time.perf_counter() - t0
        return None

    # ------------------------------------------------------------------ deciding

    def _needs_decision(self, pose, new_obs: bool) -> bool:
        if self.decision is None or self.target is None:
            return self.decision is None or new_obs  # first step, or waiting: reconsider with every observation
        if self._to_go(pose) < self.config.replan_radius:
            return True  # nearing the next cell: plan the next step without stopping
        if not new_obs:
            return False
        if self.grid.cell_of(pose) not in self.route_cells:
            return True  # pushed off the planned cells
        if self.tracks and not self._route_is_safe(pose):
            return True  # a moving obstacle will cut the way being driven: plan again now (3.2)
        return any(self.planning_map[c] == OCCUPIED for c in self.route_cells)  # the path ahead was found blocked

    def _route_is_safe(self, pose) -> bool:
        """Collision prediction (3.2) for the rest of the route as the robot will really drive it: from where
        it stands, turning toward the route if it must (planning.prediction.route_is_safe)."""
        here = np.asarray(pose[:2], dtype=float)
        k0, _ = closest_segment(self.route, here)
        points = np.vstack([here[None, :], self.route[k0 + 1 :]])
        return route_is_safe(self.pcfg, points, self.backend.t, self.backend.driving_heading(pose), self.tracks, self.grid,
                             self._speed_along(pose))

    def _speed_along(self, pose) -> float:
        """How fast the robot drives along its driving heading now (m/s; 0 when it moves against it)."""
        heading = self.backend.driving_heading(pose)
        if heading is None:
            return 0.0
        v = self.backend.velocity()[0]
        return max(0.0, v * math.cos(heading - pose[2]))

    def _to_go(self, pose) -> float:
        """Distance still to go along the route's first leg to its end (lateral offset ignored)."""
        (ax, ay), (bx, by) = self.route[0], self.route[1]
        lx, ly = bx - ax, by - ay
        length = math.hypot(lx, ly)
        if length < 1e-9:
            return 0.0
        return length - ((pose[0] - ax) * lx + (pose[1] - ay) * ly) / length

    def _decide(self, pose):
        """Plan (3.3 steps 2–5) from the cell the robot is in; returns a final outcome or None."""
        cell = self.grid.cell_of(pose)
        t = self.backend.t
        t0 = time.perf_counter()
        where = {"heading": self.backend.driving_heading(pose), "position": (pose[0], pose[1])}
        if self._speed_kw:
            where["speed"] = self._speed_along(pose)
        decision = self.planner.decide(self.planning_map, cell, self.goal_cell, self.tracks, t, **where)
        evidence = self.perception.state
        if decision.status == "unreachable" and self.planning_map is not evidence:
            # Held cells only steady the plan; that the goal is enclosed must follow from the evidence itself.
            decision = self.planner.decide(evidence, cell, self.goal_cell, self.tracks, t, **where)
        dt = time.perf_counter() - t0
        self.timing["planning"] += dt
        self.planning_ms.append(dt * 1e3)
        self.decisions += 1
        if decision.predicted_collisions:
            self.predicted += len(decision.predicted_collisions)
            self.predicted_points.extend((t, pc.position[0], pc.position[1]) for pc in decision.predicted_collisions)
        if decision.subgoal is not None and (not self.subgoals or self.subgoals[-1][1:] != tuple(decision.subgoal)):
            self.subgoals.append((t, int(decision.subgoal[0]), int(decision.subgoal[1])))
        self.decision = decision
        self._note_side(decision, pose)
        if decision.status not in ("move", "wait", "arrived", "unreachable"):
            raise CommandError(f"unknown decision status {decision.status!r}")
        if decision.status == "unreachable":
            if self.unreachable_since is None:
                self.unreachable_since = t
            self._hold(cell)
            if t - self.unreachable_since >= self.config.unreachable_patience:
                return "unreachable", "the planner proved the goal enclosed in the known map", ()
            return None
        self.unreachable_since = None
        if decision.status == "move" and decision.next_cell is not None and (decision.evaded or decision.timed):
            # An escape from a mover, or a timed plan's drive: from where the robot stands, as it was predicted.
            here = np.asarray(pose[:2], dtype=float)
            ahead = [decision.next_cell] if decision.evaded else list(decision.path[1:])
            end = np.asarray(self.grid.center(decision.next_cell), dtype=float)
            self.route = np.vstack([here, self.grid.centers(np.asarray(ahead))])
            steps = np.linspace(0.0, 1.0, 9)[:, None]
            self.route_cells = frozenset({cell, *ahead, *(self.grid.cell_of(q) for q in here + (end - here) * steps)})
            self.target = tuple(decision.next_cell)
        elif decision.status == "move" and decision.next_cell is not None:
            cells = list(decision.path[1:]) if len(decision.path) > 1 else [decision.next_cell]
            if cells[0] != decision.next_cell:  # an evasive step off the planned path
                cells = [decision.next_cell]
            # The route runs through the centre of the robot's cell, so a bend there is rounded as planned.
            self.route = self.grid.centers(np.asarray([cell, *cells]))
            here = np.asarray(pose[:2])
            behind = float(np.dot(here - self.route[0], self.route[1] - self.route[0])) < 0
            if behind and math.dist(here, self.route[0]) > self.config.replan_radius:
                self.route = np.vstack([here[None, :], self.route])  # reach this cell's centre first
            self.route_cells = frozenset({cell, *cells})
            self.target = tuple(decision.next_cell)
        elif decision.status == "wait" and decision.timed and len(decision.path) > 1:
            # a timed plan's wait: where it stands, turned to drive off toward its next cell when the wait is over
            ahead = self.grid.center(decision.path[1])
            self._hold(cell, pose, face=math.atan2(ahead[1] - pose[1], ahead[0] - pose[0]))
        elif decision.status == "wait" and (decision.predicted_collisions or decision.evaded or decision.timed):
            self._hold(cell, pose)  # waiting for a mover: where it stands, as the prediction judged it
        else:  # "wait" (or "arrived" by cell while the base is not yet within δ/2): hold at the cell's centre
            self._hold(cell)
        return None

    def _note_side(self, decision: Decision, pose) -> None:
        """Count the times an evasion from movers (an escape, or a timed plan's step) changes the side of the straight
        way to the goal it goes to: dithering between two ways round is what this counts."""
        if decision.status != "move" or decision.next_cell is None or not (decision.evaded or decision.timed):
            return
        nx, ny = self.grid.center(decision.next_cell)
        gx, gy = self.goal_xy[0] - pose[0], self.goal_xy[1] - pose[1]
        cross = gx * (ny - pose[1]) - gy * (nx - pose[0])
        side = (cross > 1e-9) - (cross < -1e-9)
        if side:
            self.side_changes += self._side not in (0, side)
            self._side = side

    def _control(self, pose):
        """A controller's wheel command for this period (planners registered with ``drives``, e.g. dwa)."""
        b, t = self.backend, self.backend.t
        t0 = time.perf_counter()
        cmd = self.planner.command(pose, b.velocity(), self.planning_map, self.tracks, self.goal_xy, t)
        fresh = cmd is not self._last_command  # it decides at its own rate and holds the command between
        if fresh and cmd.status == "unreachable" and self.planning_map is not self.perception.state:
            # Held cells only steady the plan; that the goal is enclosed must follow from the evidence itself.
            enclosed = not self.planner.global_plan(self.perception.state, pose[:2], self.goal_xy)
        else:
            enclosed = cmd.status == "unreachable"
        dt = time.perf_counter() - t0
        self.timing["planning"] += dt
        if fresh:
            self._last_command = cmd
            self.decisions += 1
            self.planning_ms.append(dt * 1e3)
            if cmd.clear_map:  # its recovery: perception forgets the map
                self.perception.clear()
                self.planning_map = self.perception.planning_map
            if enclosed:
                if self.unreachable_since is None:
                    self.unreachable_since = t
            else:
                self.unreachable_since = None
        if self.unreachable_since is not None and t - self.unreachable_since >= self.config.unreachable_patience:
            return ("unreachable", "the planner proved the goal enclosed in the known map", ()), None
        return None, Velocity(cmd.v, cmd.omega)

    def _hold(self, cell: Cell, pose=None, face: float | None = None) -> None:
        """Stand still at the cell's centre, or where the robot is when ``pose`` is given (turned to ``face``)."""
        self.route = np.asarray([self.grid.center(cell) if pose is None else pose[:2]], dtype=float)
        self.route_cells = frozenset({cell})
        self.target = None
        self.face = face

    # ------------------------------------------------------------------ the end

    def view(self, status: str | None = None) -> LoopView:
        """The loop's state now, read-only (once the run has ended: its final state)."""
        if self._end_view is not None:
            return self._end_view
        b = self.backend
        return LoopView(
            t=b.t, pose=b.pose(), memory=self.perception.state, tracks=self.tracks, decision=self.decision,
            trajectory=b.trajectory, planner=self.planner_name, status=status or self.status or "running",
            world=self.world, mode=b.mode, robot_radius=self.geometry.footprint_radius, scene=b.scene(),
            velocity=b.velocity(), scan=getattr(self.perception, "last_scan", None),
        )

    def _fail_to_start(self, message: str) -> None:
        self.status, self.message = "error", message
        self._result = error_result(self.world, self.planner_name, self.seed, self.mode, message, time.perf_counter() - self.wall0)
        if self.backend is not None:
            self.backend.close()

    def _finish(self, status: str, message: str, contacts: tuple[dict, ...]) -> None:
        self.status, self.message, self.collisions = status, message, tuple(contacts)
        try:
            self.backend.end()
            self._result = self._build_result(time.perf_counter() - self.wall0)
        finally:  # observers hear of the end even when it came by an interrupt (a recorder then drops its file)
            try:
                view = self.view(status)
                self._end_view = replace(view, scene=None)  # what view() says from now on: the world is closed below
                for obs in self.observers:
                    obs.on_end(view, self._result)
            finally:
                self.backend.close()

    def _build_result(self, wall: float) -> RunResult:
        """The one result builder (docs/results.md), for every backend."""
        b = self.backend
        judged = b.judgement()
        traj = np.asarray([s[1:3] for s in b.trajectory], dtype=float).reshape(-1, 2)
        length = float(np.sum(np.hypot(*np.diff(traj, axis=0).T))) if len(traj) > 1 else 0.0
        radius = self.geometry.footprint_radius
        clearance = judged.min_clearance
        if not math.isfinite(clearance):  # nothing to measure against (no walls, obstacles or movers): the field's edge
            clearance = field_edge_distance(self.world, traj) - radius
        return RunResult(
            world=self.world.name, world_file=self.world.source, planner=self.planner_name, seed=self.seed,
            status=self.status, sim_time=judged.sim_time, wall_time=wall, decisions=self.decisions, path_length=length,
            min_clearance=clearance, robot_radius=radius, collisions=self.collisions,
            planning_ms=planning_stats(self.planning_ms), predicted_collisions=self.predicted,
            trajectory=tuple(b.trajectory), mode=b.mode, message=self.message, subgoals=tuple(self.subgoals),
            predicted_points=tuple(self.predicted_points), timing=dict(b.timing) | self.timing | dict(getattr(self.perception, "timing", {})),
            extras=dict(judged.extras) | self._planner_extras() | self._mover_extras()
            | {"revisits": revisits(b.trajectory, self.world.grid)},
        )

    def _mover_extras(self) -> dict:
        """The loop's own number among movers (docs/results.md "extras"): how often the evasion changed side."""
        return {"evasion_side_changes": self.side_changes} if self.world.movers else {}

    def _planner_extras(self) -> dict:
        """The planner's own counters (a planner with an ``extras()`` method, as dwa's recoveries)."""
        extras = getattr(self.planner, "extras", None)
        return dict(extras()) if callable(extras) else {}

    def result(self) -> RunResult:
        """The run's result, once it has ended."""
        if self._result is None:
            raise RuntimeError("the episode has not ended yet: tick() until it returns a status")
        return self._result

    def close(self) -> None:
        """Release the backend (PyBullet's client) of a run left unfinished."""
        if self.backend is not None:
            self.backend.close()


def run(
    world: World | str | Path,
    planner: str | Planner = "rna",
    seed: int = 0,
    mode: str = "physics",
    config: RunConfig | None = None,
    observers: Sequence[Observer] = (),
) -> RunResult:
    """Run one episode and return its :class:`RunResult` (docs/results.md).

    ``world`` is a :class:`World` or the path of a world file; ``planner`` a registered
    planner's name (``rna_bullet.planning.planner_names()``) or a planner object; ``mode``
    "physics" (PyBullet) or "grid" (the paper's grid world). Bad arguments raise a ValueError
    before anything runs; whatever goes wrong after that is a result of status "error".
    """
    return Episode(world, planner, config, observers, backend=mode).run(seed)
