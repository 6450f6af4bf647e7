"""Collision prediction and avoidance with moving obstacles (paper Section 3.2).

Within one robot step every moving obstacle is taken to move in a straight line
at constant velocity, p + v·t [paper]. The robot walks the planned path at V_R
(δ or δ√2 per step) from its cell centre at time t. On each path segment the
relative motion of robot and obstacle is linear, so their closest approach has
a closed form; a collision is predicted where it falls below
robot_radius + obstacle radius + safety_margin [spec], plus the way the
obstacle covers in TIMING_SLACK seconds [beyond]: a physical robot runs off
its V_R schedule (it turns in place, accelerates, re-plans), and without that
slack a prediction that just passes lets a mover clip it. Any number of
obstacles is handled [beyond].

:func:`avoid` is the one avoidance loop every planner runs on its static local
path: predict → temporary obstacles → re-plan (a few times at most) → wait
when that is safe, else evade. Only the re-plan differs between planners (RNA
also re-chooses its sub-goal), so the planner hands it in as a callback.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..grid import Cell, GridSpec, move_allowed, move_cost, moves
from .base import Decision, MovingObstacle, PlannerConfig, PredictedCollision

WAIT_HORIZON_STEPS = 2  # waiting is safe when no collision is predicted over this many robot steps
#: Seconds by which the robot may run off its V_R schedule (turning in place, accelerating, re-planning);
#: a mover covers speed × this much more, so its collision distance grows by that.
TIMING_SLACK = 0.5


def collision_distance(mover: MovingObstacle, robot_radius: float, safety_margin: float) -> float:
    """Centre distance below which the robot and a mover are predicted to collide (3.2): the sum of
    their radii, the safety margin, and the way the mover covers in the robot's timing slack."""
    return robot_radius + mover.radius + safety_margin + math.hypot(*mover.velocity) * TIMING_SLACK


@dataclass(frozen=True)
class Motion:
    """The robot's planned motion: cell centres (metres) and the times it is at them."""

    cells: tuple[Cell, ...]
    points: np.ndarray  # (n, 2) centres
    times: np.ndarray  # (n,) absolute times


def turn_time(config: PlannerConfig, heading: float | None, a: Cell, b: Cell) -> float:
    """Seconds the robot stands in cell a turning before it can drive to b (0 without a heading)."""
    if heading is None or not math.isfinite(config.turn_rate) or a == b:
        return 0.0
    angle = abs((math.atan2(b[1] - a[1], b[0] - a[0]) - heading + math.pi) % (2 * math.pi) - math.pi)
    if config.reverse:
        angle = min(angle, math.pi - angle)
    return angle / config.turn_rate


def path_motion(path: Sequence[Cell], t0: float, grid: GridSpec, speed: float, delay: float = 0.0) -> Motion:
    """The robot's times along the path: ``delay`` seconds in its cell (turning), then one step of δ
    (straight) or δ√2 (diagonal) at V_R (3.2)."""
    cells = tuple((int(i), int(j)) for i, j in path)
    steps = [move_cost(b[0] - a[0], b[1] - a[1]) * grid.cell / speed for a, b in itertools.pairwise(cells)]
    if delay > 0 and len(cells) > 1:
        cells = cells[:1] + cells
        steps = [delay, *steps]
    times = t0 + np.concatenate([[0.0], np.cumsum(steps)])
    return Motion(cells, grid.centers(np.array(cells).reshape(-1, 2)), times)


def closest_approach(a: np.ndarray, b: np.ndarray, ta: np.ndarray, tb: np.ndarray,
                     mover: MovingObstacle) -> tuple[np.ndarray, np.ndarray]:
    """Per segment (a → b over [ta, tb]): the least robot–mover centre distance and its time."""
    p0 = np.asarray(mover.position, dtype=float)
    v = np.asarray(mover.velocity, dtype=float)
    dt = np.maximum(tb - ta, 1e-12)
    robot_v = (b - a) / dt[:, None]
    d0 = a - (p0 + v * (ta - mover.t)[:, None])  # relative position at the segment's start
    w = robot_v - v  # relative velocity
    ww = np.einsum("ij,ij->i", w, w)
    tau = np.where(ww > 1e-18, -np.einsum("ij,ij->i", d0, w) / np.maximum(ww, 1e-18), 0.0)
    tau = np.clip(tau, 0.0, tb - ta)
    dist = np.linalg.norm(d0 + w * tau[:, None], axis=1)
    return dist, ta + tau


def predict(motion: Motion, movers: Sequence[MovingObstacle], robot_radius: float,
            safety_margin: float) -> tuple[PredictedCollision, ...]:
    """The first predicted collision with each mover along the motion (at most one per mover)."""
    if len(motion.cells) < 2 or not movers:
        return ()
    a, b = motion.points[:-1], motion.points[1:]
    ta, tb = motion.times[:-1], motion.times[1:]
    found = []
    for k, m in enumerate(movers):
        dist, when = closest_approach(a, b, ta, tb, m)
        hit = np.flatnonzero(dist < collision_distance(m, robot_radius, safety_margin))
        if len(hit):
            s = int(hit[0])
            t = float(when[s])
            cell = motion.cells[s] if t - ta[s] <= tb[s] - t else motion.cells[s + 1]
            found.append(PredictedCollision(t=t, position=m.position_at(t), cell=cell, distance=float(dist[s]), mover=k))
    return tuple(sorted(found, key=lambda c: c.t))


def route_is_safe(config: PlannerConfig, points: np.ndarray, t: float, movers: Sequence[MovingObstacle], grid: GridSpec,
                  turn_delay: Callable[[np.ndarray], float] = lambda toward: 0.0) -> bool:
    """Whether the rest of a route, driven as the robot really drives it, is predicted collision-free (3.2):
    from where it stands (``points[0]``), after ``turn_delay(points[1])`` seconds turning toward it
    (standing), then along the points at V_R."""
    legs = np.hypot(*np.diff(points, axis=0).T)
    delay = turn_delay(points[1]) if legs[0] > 1e-6 else 0.0
    times = t + delay + np.concatenate([[0.0], np.cumsum(legs)]) / config.speed
    if delay:  # standing while it turns
        points, times = np.vstack([points[:1], points]), np.concatenate([[t], times])
    cells = tuple(grid.cell_of(q) for q in points)
    return not predict(Motion(cells, points, times), movers, config.robot_radius, config.safety_margin)


def temporary_obstacles(collision: PredictedCollision, mover: MovingObstacle, grid: GridSpec, robot_radius: float,
                        safety_margin: float, robot_cell: Cell) -> set[Cell]:
    """Cells blocked for this decision (3.2): the predicted collision cell and every cell whose centre
    lies within collision distance of the mover's predicted centre, never the robot's own cell."""
    reach = collision_distance(mover, robot_radius, safety_margin)
    cx, cy = collision.position
    lo = grid.cell_of((cx - reach, cy - reach))
    hi = grid.cell_of((cx + reach, cy + reach))
    ii, jj = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1), indexing="ij")
    cells = np.stack([ii.ravel(), jj.ravel()], axis=1)
    centres = grid.centers(cells)
    near = np.hypot(centres[:, 0] - cx, centres[:, 1] - cy) < reach
    out = {(int(i), int(j)) for i, j in cells[near]}
    out.add(collision.cell)
    out.discard(robot_cell)
    return out


def clearance_of(start: tuple[float, float], end: tuple[float, float], t0: float, duration: float, dwell: float,
                 movers: Sequence[MovingObstacle], robot_radius: float, safety_margin: float, delay: float = 0.0) -> float:
    """The least predicted margin (distance − collision distance) of ``delay`` seconds standing at
    start (turning), a move start → end, then a dwell.

    Positive: no collision predicted over any of it.
    """
    a = np.array([start, start, end], dtype=float)
    b = np.array([start, end, end], dtype=float)
    ta = np.array([t0, t0 + delay, t0 + delay + duration])
    tb = np.array([t0 + delay, t0 + delay + duration, t0 + delay + duration + dwell])
    worst = math.inf
    for m in movers:
        dist, _ = closest_approach(a, b, ta, tb, m)
        worst = min(worst, float(dist.min()) - collision_distance(m, robot_radius, safety_margin))
    return worst


def waiting_is_safe(robot_cell: Cell, t: float, horizon: float, movers: Sequence[MovingObstacle], grid: GridSpec,
                    robot_radius: float, safety_margin: float) -> bool:
    """Whether staying in the robot's cell for ``horizon`` seconds is predicted collision-free (3.2)."""
    c = grid.center(robot_cell)
    return clearance_of(c, c, t, 0.0, horizon, movers, robot_radius, safety_margin) > 0.0


def evasion_step(robot_cell: Cell, candidates: Sequence[Cell], t: float, step_time: float, movers: Sequence[MovingObstacle],
                 grid: GridSpec, robot_radius: float, safety_margin: float,
                 delay: Callable[[Cell], float] = lambda c: 0.0) -> tuple[Cell, float]:
    """The cell (a neighbour, or the robot's own for waiting) keeping the largest predicted distance (3.2);
    ``delay(c)``: how long the robot turns before it can drive to c."""
    start = grid.center(robot_cell)
    best, best_margin = robot_cell, -math.inf
    for c in candidates:
        duration = 0.0 if c == robot_cell else move_cost(c[0] - robot_cell[0], c[1] - robot_cell[1]) * step_time
        margin = clearance_of(start, grid.center(c), t, duration, step_time, movers, robot_radius, safety_margin,
                              0.0 if c == robot_cell else delay(c))
        if margin > best_margin:
            best, best_margin = c, margin
    return best, best_margin


@dataclass(frozen=True)
class Avoidance:
    """What the avoidance loop (3.2) decided: the step, and what it predicted and blocked on the way."""

    status: str  # "move" | "wait"
    next_cell: Cell | None  # None unless status == "move"
    path: tuple[Cell, ...]  # the final safe path, or (robot,) when waiting, or (robot, cell) when evading
    temporary_obstacles: tuple[Cell, ...]  # sorted
    predicted_collisions: tuple[PredictedCollision, ...]  # every prediction, over all (re-)plans
    replans: int  # how many times the path was planned again after a prediction
    evaded: bool  # True when no safe path remained and the robot stepped aside (or stayed) by predicted distance

    def decision(self, subgoal: Cell | None, **extra) -> Decision:
        """The planner's :class:`Decision` for this outcome (``extra``: e.g. MSAC's ``marked`` cells)."""
        return Decision(status=self.status, next_cell=self.next_cell, path=self.path, subgoal=subgoal,
                        temporary_obstacles=self.temporary_obstacles, predicted_collisions=self.predicted_collisions,
                        replans=self.replans, evaded=self.evaded, **extra)


def avoid(config: PlannerConfig, grid: GridSpec, static: np.ndarray, origin: Cell, robot: Cell, path: Sequence[Cell],
          movers: Sequence[MovingObstacle], t: float, replan: Callable[[np.ndarray], Sequence[Cell]],
          heading: float | None = None) -> Avoidance:
    """The collision-avoidance loop of one decision (paper 3.2), shared by every planner.

    ``static`` is the static blocked grid of a window of the field whose cell (0, 0)
    is the field cell ``origin`` (the window must hold the robot's neighbours);
    ``path`` is the planner's static path in field cells, robot first (() when it
    has none). Collisions with the movers are predicted along the path; the
    cells around each predicted collision become temporary obstacles, and
    ``replan(blocked)`` — ``blocked`` being ``static`` plus every temporary
    obstacle so far, in window coordinates — returns the next path in field
    cells (() when there is none), ``config.max_replans`` times at most. The
    first path with no predicted collision is taken. With none left the robot
    waits when waiting is predicted safe for WAIT_HORIZON_STEPS steps, else it
    takes the neighbouring cell (or its own) that keeps the largest predicted
    distance from the movers. With the robot's ``heading`` (and a finite
    ``config.turn_rate``), every prediction counts the time it first stands
    turning toward its first step.
    """
    c = config
    current = tuple(path)
    if not movers and current:
        return Avoidance("move", current[1], current, (), (), 0, False)
    temporary: set[Cell] = set()
    collisions: list[PredictedCollision] = []
    replans = 0
    while current:
        delay = turn_time(c, heading, current[0], current[1]) if len(current) > 1 else 0.0
        found = predict(path_motion(current, t, grid, c.speed, delay), movers, c.robot_radius, c.safety_margin)
        if not found:
            return Avoidance("move", current[1], current, tuple(sorted(temporary)), tuple(collisions), replans, False)
        collisions.extend(found)
        if replans >= c.max_replans:
            break
        for col in found:  # the predicted collision cells become static obstacles for this decision
            temporary |= temporary_obstacles(col, movers[col.mover], grid, c.robot_radius, c.safety_margin, robot)
        blocked = static.copy()
        for i, j in temporary:
            i, j = i - origin[0], j - origin[1]
            if 0 <= i < blocked.shape[0] and 0 <= j < blocked.shape[1]:
                blocked[i, j] = True
        replans += 1
        current = tuple(replan(blocked))

    # No collision-free path: wait if that is safe, else step to the safest neighbouring cell.
    seen = (tuple(sorted(temporary)), tuple(collisions), replans)
    step_time = c.cell / c.speed
    if waiting_is_safe(robot, t, WAIT_HORIZON_STEPS * step_time, movers, grid, c.robot_radius, c.safety_margin):
        return Avoidance("wait", None, (robot,), *seen, False)
    local = (robot[0] - origin[0], robot[1] - origin[1])
    options = [robot] + [(robot[0] + di, robot[1] + dj) for di, dj in moves(c.neighbourhood)
                         if move_allowed(static, local, di, dj)]
    best, _ = evasion_step(robot, options, t, step_time, movers, grid, c.robot_radius, c.safety_margin,
                           lambda cell: turn_time(c, heading, robot, cell))
    if best == robot:
        return Avoidance("wait", None, (robot,), *seen, True)
    return Avoidance("move", best, (robot, best), *seen, True)
