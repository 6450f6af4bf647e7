"""Collision prediction and avoidance with moving obstacles (paper Section 3.2).

Within one robot step every moving obstacle is taken to move in a straight line
at constant velocity, p + v·t [paper]. The robot walks the planned path at V_R
(δ or δ√2 per step) from its cell centre at time t. On each path segment the
relative motion of robot and obstacle is linear, so their closest approach has
a closed form; a collision is predicted where it falls below
robot_radius + obstacle radius + safety_margin [spec]. Any number of obstacles
is handled [beyond].
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..grid import Cell, GridSpec, move_cost
from .base import MovingObstacle, PredictedCollision


@dataclass(frozen=True)
class Motion:
    """The robot's planned motion: cell centres (metres) and the times it is at them."""

    cells: tuple[Cell, ...]
    points: np.ndarray  # (n, 2) centres
    times: np.ndarray  # (n,) absolute times


def path_motion(path: Sequence[Cell], t0: float, grid: GridSpec, speed: float) -> Motion:
    """The robot's times along the path: one step of δ (straight) or δ√2 (diagonal) at V_R (3.2)."""
    cells = tuple((int(i), int(j)) for i, j in path)
    steps = [move_cost(b[0] - a[0], b[1] - a[1]) * grid.cell / speed for a, b in itertools.pairwise(cells)]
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
        hit = np.flatnonzero(dist < robot_radius + m.radius + safety_margin)
        if len(hit):
            s = int(hit[0])
            t = float(when[s])
            cell = motion.cells[s] if t - ta[s] <= tb[s] - t else motion.cells[s + 1]
            found.append(PredictedCollision(t=t, position=m.position_at(t), cell=cell, distance=float(dist[s]), mover=k))
    return tuple(sorted(found, key=lambda c: c.t))


def temporary_obstacles(collision: PredictedCollision, mover: MovingObstacle, grid: GridSpec, robot_radius: float,
                        safety_margin: float, robot_cell: Cell) -> set[Cell]:
    """Cells blocked for this decision (3.2): the predicted collision cell and every cell whose centre
    lies within collision distance of the mover's predicted centre, never the robot's own cell."""
    reach = robot_radius + mover.radius + safety_margin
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
                 movers: Sequence[MovingObstacle], robot_radius: float, safety_margin: float) -> float:
    """The least predicted margin (distance − collision distance) of a move start → end then a dwell.

    Positive: no collision predicted over the move and the dwell after it.
    """
    a = np.array([start, end], dtype=float)
    b = np.array([end, end], dtype=float)
    ta = np.array([t0, t0 + duration])
    tb = np.array([t0 + duration, t0 + duration + dwell])
    worst = math.inf
    for m in movers:
        dist, _ = closest_approach(a, b, ta, tb, m)
        worst = min(worst, float(dist.min()) - (robot_radius + m.radius + safety_margin))
    return worst


def waiting_is_safe(robot_cell: Cell, t: float, horizon: float, movers: Sequence[MovingObstacle], grid: GridSpec,
                    robot_radius: float, safety_margin: float) -> bool:
    """Whether staying in the robot's cell for ``horizon`` seconds is predicted collision-free (3.2)."""
    c = grid.center(robot_cell)
    return clearance_of(c, c, t, 0.0, horizon, movers, robot_radius, safety_margin) > 0.0


def evasion_step(robot_cell: Cell, candidates: Sequence[Cell], t: float, step_time: float, movers: Sequence[MovingObstacle],
                 grid: GridSpec, robot_radius: float, safety_margin: float) -> tuple[Cell, float]:
    """The cell (a neighbour, or the robot's own for waiting) keeping the largest predicted distance (3.2)."""
    start = grid.center(robot_cell)
    best, best_margin = robot_cell, -math.inf
    for c in candidates:
        duration = 0.0 if c == robot_cell else move_cost(c[0] - robot_cell[0], c[1] - robot_cell[1]) * step_time
        margin = clearance_of(start, grid.center(c), t, duration, step_time, movers, robot_radius, safety_margin)
        if margin > best_margin:
            best, best_margin = c, margin
    return best, best_margin
