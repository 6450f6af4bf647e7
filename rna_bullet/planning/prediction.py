"""Collision prediction and avoidance with moving obstacles (paper Section 3.2).

Within one robot step every moving obstacle is taken to move in a straight line
at constant velocity, p + v·t [paper]. The robot walks the planned path at V_R
(δ or δ√2 per step) [paper]; on a physical robot [beyond] it does so from
where it stands, first turning on the spot toward the path (and at every bend)
as its controller does, with the lag of speeding up from standstill
(:func:`motion_along`, the one motion model of every prediction: the planners'
path check and the episode's check of the route it drives, :func:`route_is_safe`).
On each piece of the motion the relative motion of robot and obstacle is
linear, so their closest approach has a closed form; a collision is predicted
where it falls below robot_radius + obstacle radius + safety_margin [spec],
plus the way the obstacle covers in TIMING_SLACK seconds, growing by
TIMING_DRIFT of the time ahead [beyond]: a physical robot runs off its
schedule (it re-plans) and a tracked velocity is an estimate. Any number of
obstacles is handled [beyond].

:func:`avoid` is the one avoidance loop every planner runs on its static local
path: predict → temporary obstacles → re-plan (a few times at most) → wait
where the robot stands when that is predicted safe, else escape (:func:`escape`:
back away along the heading, a neighbour, two cells straight on, or stand,
whichever keeps the largest predicted margin). Waiting is judged with the same
prediction as moving. Only the re-plan differs between planners (RNA also
re-chooses its sub-goal), so the planner hands it in as a callback.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..grid import Cell, GridSpec, move_allowed, moves, traverse_rays
from .base import Decision, MovingObstacle, PlannerConfig, PredictedCollision

#: Seconds (not steps: on a 0.15 m grid three steps are 0.9 s): waiting is safe when no collision is
#: predicted for this long; an escape is judged over ESCAPE_HORIZON seconds (its turn, its drive, then
#: standing) and drives straight for ESCAPE_REACH metres (at least one cell).
WAIT_HORIZON = 3.0
ESCAPE_HORIZON = 4.0
ESCAPE_REACH = (0.5, 1.0)
#: Seconds by which the robot may run off its V_R schedule (turning in place, accelerating, re-planning);
#: a mover covers speed × this much more, so its collision distance grows by that.
TIMING_SLACK = 0.5
#: ... and the slack grows by this fraction of the time ahead: the further ahead, the less sure the schedule
#: (the robot's, which re-plans, and the tracked mover's, whose velocity is an estimate).
TIMING_DRIFT = 0.1


def collision_distance(mover: MovingObstacle, robot_radius: float, safety_margin: float, ahead: float | np.ndarray = 0.0):
    """Centre distance below which the robot and a mover are predicted to collide (3.2): the sum of
    their radii, the safety margin, and the way the mover covers in the robot's timing slack
    (TIMING_SLACK plus TIMING_DRIFT of the ``ahead`` seconds from now)."""
    return robot_radius + mover.radius + safety_margin + math.hypot(*mover.velocity) * (TIMING_SLACK + TIMING_DRIFT * ahead)


@dataclass(frozen=True)
class Motion:
    """The robot's planned motion: points (metres; cell centres along a path) and the times it is at them."""

    cells: tuple[Cell, ...]
    points: np.ndarray  # (n, 2)
    times: np.ndarray  # (n,) absolute times; a point repeated is the robot standing (turning)


def motion_along(points: np.ndarray, t0: float, grid: GridSpec, config: PlannerConfig, heading: float | None,
                 delay: float = 0.0) -> Motion:
    """How the robot really drives a polyline from where it stands (points[0]): ``delay`` seconds
    standing, a turn from its driving ``heading`` toward the first leg and at every bend (the
    turn model of ``config``), the lag of accelerating from standstill after each, and V_R on
    the legs (3.2 [beyond]: the paper's robot moves one cell per step at V_R)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    lag = config.speed / (2.0 * config.acceleration) if math.isfinite(config.acceleration) else 0.0
    out, times = [pts[0]], [t0]
    t = t0 + delay
    if delay > 0 and len(pts) > 1:
        out.append(pts[0])
        times.append(t)
    still = True  # standing: the next leg starts from rest
    drive = heading
    for a, b in itertools.pairwise(pts):
        leg = float(np.hypot(*(b - a)))
        if leg < 1e-9:
            continue
        direction = math.atan2(b[1] - a[1], b[0] - a[0])
        stand = config.turn.seconds(config.turn.angle(drive, direction)) if drive is not None else 0.0
        if stand > 0:
            still = True
        stand += lag if still else 0.0
        if stand > 0:
            t += stand
            out.append(a)
            times.append(t)
        t += leg / config.speed
        out.append(b)
        times.append(t)
        drive = direction  # the driving heading is the direction of travel, forwards or backwards
        still = False
    pts_out = np.asarray(out)
    return Motion(tuple(grid.cell_of(q) for q in pts_out), pts_out, np.asarray(times))


def path_motion(path: Sequence[Cell], t0: float, grid: GridSpec, speed: float, delay: float = 0.0) -> Motion:
    """The robot's times along a cell path from its first cell's centre: ``delay`` seconds standing
    (turning), then one step of δ (straight) or δ√2 (diagonal) at V_R (3.2), turning at once."""
    cells = np.array([(int(i), int(j)) for i, j in path]).reshape(-1, 2)
    return motion_along(grid.centers(cells), t0, grid, PlannerConfig(cell=grid.cell, speed=speed), None, delay)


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


def _margins(motion: Motion, mover: MovingObstacle, robot_radius: float, safety_margin: float):
    """Per segment of the motion: closest approach − collision distance (at the segment's end), and its time."""
    a, b = motion.points[:-1], motion.points[1:]
    ta, tb = motion.times[:-1], motion.times[1:]
    dist, when = closest_approach(a, b, ta, tb, mover)
    return dist - collision_distance(mover, robot_radius, safety_margin, tb - motion.times[0]), dist, when


def predict(motion: Motion, movers: Sequence[MovingObstacle], robot_radius: float,
            safety_margin: float) -> tuple[PredictedCollision, ...]:
    """The first predicted collision with each mover along the motion (at most one per mover)."""
    if len(motion.points) < 2 or not movers:
        return ()
    ta, tb = motion.times[:-1], motion.times[1:]
    found = []
    for k, m in enumerate(movers):
        margin, dist, when = _margins(motion, m, robot_radius, safety_margin)
        hit = np.flatnonzero(margin < 0)
        if len(hit):
            s = int(hit[0])
            t = float(when[s])
            cell = motion.cells[s] if t - ta[s] <= tb[s] - t else motion.cells[s + 1]
            found.append(PredictedCollision(t=t, position=m.position_at(t), cell=cell, distance=float(dist[s]), mover=k))
    return tuple(sorted(found, key=lambda c: c.t))


def least_margin(motion: Motion, movers: Sequence[MovingObstacle], robot_radius: float, safety_margin: float) -> float:
    """The least predicted margin (distance − collision distance) over the motion and every mover; inf without movers."""
    if len(motion.points) < 2:
        return math.inf
    return min((float(_margins(motion, m, robot_radius, safety_margin)[0].min()) for m in movers), default=math.inf)


def route_is_safe(config: PlannerConfig, points: np.ndarray, t: float, heading: float | None,
                  movers: Sequence[MovingObstacle], grid: GridSpec) -> bool:
    """Whether the rest of a route, driven as the robot really drives it from where it stands
    (points[0], driving heading ``heading``), is predicted collision-free (3.2)."""
    motion = motion_along(points, t, grid, config, heading)
    return not predict(motion, movers, config.robot_radius, config.safety_margin)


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
    points = np.array([start, start, end, end], dtype=float)
    times = t0 + np.cumsum([0.0, delay, duration, dwell])
    return least_margin(Motion(((0, 0),) * 4, points, times), movers, robot_radius, safety_margin)


def waiting_is_safe(robot_cell: Cell, t: float, horizon: float, movers: Sequence[MovingObstacle], grid: GridSpec,
                    robot_radius: float, safety_margin: float, position: tuple[float, float] | None = None) -> bool:
    """Whether standing where the robot is (its cell's centre by default) for ``horizon`` seconds is
    predicted collision-free (3.2)."""
    c = grid.center(robot_cell) if position is None else position
    return clearance_of(c, c, t, 0.0, horizon, movers, robot_radius, safety_margin) > 0.0


def escape_options(config: PlannerConfig, static: np.ndarray, origin: Cell, robot: Cell, position: np.ndarray,
                   heading: float | None) -> list[Cell]:
    """The cells an escape may drive to straight from where the robot stands: ESCAPE_REACH metres (whole
    cells, at least one) along each admissible move, and that far along its heading both ways (the drive
    reverses without turning). Every cell the straight line meets (a corner touched included) must be free
    of static obstacles."""
    c = config
    reach = [max(1, round(r / c.cell)) for r in ESCAPE_REACH]
    local = (robot[0] - origin[0], robot[1] - origin[1])
    out = []
    for di, dj in moves(c.neighbourhood):
        k, at = 0, local
        while k < max(reach):
            if not move_allowed(static, at, di, dj):
                break
            k, at = k + 1, (at[0] + di, at[1] + dj)
            if k in reach:
                out.append((robot[0] + k * di, robot[1] + k * dj))
    if heading is not None:
        u = np.array([math.cos(heading), math.sin(heading)])
        for s in (*(-r for r in reversed(ESCAPE_REACH)), *ESCAPE_REACH):
            out.append(tuple(int(v) for v in np.floor((position + s * u) / c.cell)))
    seen, keep = set(), []
    for cell in out:
        if cell in seen or cell == robot:
            continue
        seen.add(cell)
        if _line_free(static, origin, position, (np.asarray(cell) + 0.5) * c.cell, c.cell):
            keep.append(cell)
    return keep


def _line_free(static: np.ndarray, origin: Cell, a: np.ndarray, b: np.ndarray, cell: float) -> bool:
    """No static-blocked window cell on the straight line a → b, all inside the window. A cell is on the line
    when the line touches it, a corner included (so, like a diagonal move, it cuts no corner): the grid's one
    traversal (Amanatides–Woo) of the line shifted a hair (1e-9 δ) to either side."""
    lo = np.asarray(origin)
    upto = GridSpec(cell=cell, shape=(int(lo[0]) + static.shape[0], int(lo[1]) + static.shape[1]))  # to the window's far side
    d = b - a
    hair = np.array([-d[1], d[0]]) * (1e-9 * cell / max(float(np.hypot(*d)), 1e-12))
    crossed = traverse_rays(upto, np.stack([a + hair, a - hair]), np.stack([b + hair, b - hair]))
    ij = np.stack([crossed.i, crossed.j], axis=1) - lo
    if int(crossed.last.sum()) < 2 or (ij < 0).any():  # an end beyond the far side, or a cell before the window
        return False
    return not static[ij[:, 0], ij[:, 1]].any()


def escape(config: PlannerConfig, grid: GridSpec, static: np.ndarray, origin: Cell, robot: Cell,
           movers: Sequence[MovingObstacle], t: float, heading: float | None = None,
           position: tuple[float, float] | None = None) -> tuple[Cell, float]:
    """The escape (3.2 [beyond]) that keeps the largest predicted margin from every mover over
    ESCAPE_HORIZON seconds: standing where it is (the robot's own cell is returned), or driving
    straight to one of :func:`escape_options` — turning first as the turn model says, then standing
    there — judged with the same prediction as a normal step. Returns the cell and its margin."""
    c = config
    here = np.asarray(grid.center(robot) if position is None else position, dtype=float)
    end = t + ESCAPE_HORIZON
    stay = Motion((robot, robot), np.array([here, here]), np.array([t, end]))
    best, best_margin = robot, least_margin(stay, movers, c.robot_radius, c.safety_margin)
    for cell in escape_options(c, static, origin, robot, here, heading):
        motion = motion_along(np.array([here, grid.center(cell)]), t, grid, c, heading)
        if motion.times[-1] < end:
            motion = Motion(motion.cells + motion.cells[-1:], np.vstack([motion.points, motion.points[-1:]]),
                            np.append(motion.times, end))
        margin = least_margin(motion, movers, c.robot_radius, c.safety_margin)
        if margin > best_margin + 1e-9:
            best, best_margin = cell, margin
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
          heading: float | None = None, position: tuple[float, float] | None = None) -> Avoidance:
    """The collision-avoidance loop of one decision (paper 3.2), shared by every planner.

    ``static`` is the static blocked grid of a window of the field whose cell (0, 0)
    is the field cell ``origin`` (the window must hold the robot's neighbours);
    ``path`` is the planner's static path in field cells, robot first (() when it
    has none). Collisions with the movers are predicted along the path as the
    robot will drive it (:func:`motion_along`: from ``position``, by default its
    cell's centre, turning from its driving ``heading`` first and at every bend);
    the cells around each predicted collision become temporary obstacles, and
    ``replan(blocked)`` — ``blocked`` being ``static`` plus every temporary
    obstacle so far, in window coordinates — returns the next path in field
    cells (() when there is none), ``config.max_replans`` times at most. The
    first path with no predicted collision is taken. With none left the robot
    waits where it stands when that is predicted safe for WAIT_HORIZON
    seconds; else it escapes (:func:`escape`): backs away along its heading,
    drives to a neighbour or two cells straight on, or stands, whichever keeps
    the largest predicted margin from every mover.
    """
    c = config
    current = tuple(path)
    if not movers and current:
        return Avoidance("move", current[1], current, (), (), 0, False)
    here = np.asarray(grid.center(robot) if position is None else position, dtype=float)
    temporary: set[Cell] = set()
    collisions: list[PredictedCollision] = []
    replans = 0
    while current:
        points = np.vstack([here[None, :], grid.centers(np.asarray(current[1:]).reshape(-1, 2))])
        found = predict(motion_along(points, t, grid, c, heading), movers, c.robot_radius, c.safety_margin)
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

    # No collision-free path: wait where it stands if that is safe, else escape.
    seen = (tuple(sorted(temporary)), tuple(collisions), replans)
    if waiting_is_safe(robot, t, WAIT_HORIZON, movers, grid, c.robot_radius, c.safety_margin, tuple(here)):
        return Avoidance("wait", None, (robot,), *seen, False)
    best, _ = escape(c, grid, static, origin, robot, movers, t, heading, tuple(here))
    if best == robot:
        return Avoidance("wait", None, (robot,), *seen, True)
    return Avoidance("move", best, (robot, best), *seen, True)
