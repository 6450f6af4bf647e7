"""Independent oracles for the tests: grid shortest paths and footprint inflation, written from the rules.

Nothing here calls rna_bullet's grid code (``allowed_moves``, ``move_graph``,
``inflate``, ``inflation_offsets``), so a bug there cannot hide in the oracle:

* the moves come from a table written here (ALGORITHM.md Section 1: a straight
  step costs 1, a diagonal √2, and a diagonal is legal only when both cells it
  passes between are free — no corner cutting), solved by scipy's Dijkstra;
* inflation is disc-versus-square geometry in metres: a cell is blocked when a
  disc of radius ρ + margin on its centre reaches into the square of an
  occupied cell (the closest point of the square found by clamping).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

SQRT2 = math.sqrt(2.0)

#: The move rules: (di, dj) → length in cells, per neighbourhood.
MOVE_RULES: dict[int, dict[tuple[int, int], float]] = {
    4: {(1, 0): 1.0, (-1, 0): 1.0, (0, 1): 1.0, (0, -1): 1.0},
    8: {(1, 0): 1.0, (-1, 0): 1.0, (0, 1): 1.0, (0, -1): 1.0,
        (1, 1): SQRT2, (1, -1): SQRT2, (-1, 1): SQRT2, (-1, -1): SQRT2},
}


def legal_moves(blocked: np.ndarray, neighbourhood: int = 8):
    """Every legal move as arrays (from i, from j, to i, to j, length)."""
    free = ~np.asarray(blocked, dtype=bool)
    nx, ny = free.shape
    ii, jj = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij"))
    parts = []
    for (di, dj), length in MOVE_RULES[neighbourhood].items():
        ti, tj = ii + di, jj + dj
        on = (ti >= 0) & (ti < nx) & (tj >= 0) & (tj < ny)
        ai, aj, bi, bj = ii[on], jj[on], ti[on], tj[on]
        ok = free[ai, aj] & free[bi, bj]
        if di and dj:  # both cells the diagonal passes between must be free
            ok &= free[bi, aj] & free[ai, bj]
        parts.append((ai[ok], aj[ok], bi[ok], bj[ok], np.full(int(ok.sum()), length)))
    return tuple(np.concatenate(p) for p in zip(*parts, strict=True))


def distances_from(blocked: np.ndarray, source, neighbourhood: int = 8) -> np.ndarray:
    """Shortest path lengths in cells from ``source`` to every cell (inf: none), shape of ``blocked``."""
    nx, ny = np.shape(blocked)
    ai, aj, bi, bj, w = legal_moves(blocked, neighbourhood)
    graph = csr_matrix((w, (ai * ny + aj, bi * ny + bj)), shape=(nx * ny, nx * ny))
    d = dijkstra(graph, indices=int(source[0]) * ny + int(source[1])).reshape(nx, ny)
    if np.asarray(blocked, dtype=bool)[tuple(source)]:
        d[:] = np.inf  # a blocked source reaches nothing, not even itself
    return d


def shortest_length(blocked: np.ndarray, start, goal, neighbourhood: int = 8) -> float:
    """Shortest start → goal length in cells on the grid (inf when there is none)."""
    if np.asarray(blocked, dtype=bool)[tuple(goal)]:
        return math.inf
    return float(distances_from(blocked, start, neighbourhood)[tuple(goal)])


def walk_length(cells) -> float:
    """The length in cells of a walk of neighbouring cells (straight 1, diagonal √2)."""
    total = 0.0
    for a, b in itertools.pairwise(cells):
        di, dj = abs(b[0] - a[0]), abs(b[1] - a[1])
        assert max(di, dj) == 1, (a, b)
        total += SQRT2 if di and dj else 1.0
    return total


def inflate_disc(occupied: np.ndarray, reach: float, cell: float) -> np.ndarray:
    """Cells whose centre lies closer than ``reach`` metres to the square of an occupied cell."""
    occupied = np.asarray(occupied, dtype=bool)
    nx, ny = occupied.shape
    out = occupied.copy()
    oi, oj = np.nonzero(occupied)
    m = math.ceil(reach / cell) + 1  # generously wide: the geometry below decides
    for di in range(-m, m + 1):
        for dj in range(-m, m + 1):
            ci, cj = oi + di, oj + dj
            on = (ci >= 0) & (ci < nx) & (cj >= 0) & (cj < ny)
            ci, cj, si, sj = ci[on], cj[on], oi[on], oj[on]
            cx, cy = (ci + 0.5) * cell, (cj + 0.5) * cell  # the disc's centre
            px = np.clip(cx, si * cell, (si + 1) * cell)  # the square's closest point to it
            py = np.clip(cy, sj * cell, (sj + 1) * cell)
            near = np.hypot(cx - px, cy - py) < reach - 1e-9
            out[ci[near], cj[near]] = True
    return out


def relief_cells(reach: float, cell: float) -> int:
    """How many cells around the goal keep their raw occupancy (ALGORITHM.md Section 1's k)."""
    return 0 if reach <= cell / 2 else math.ceil(reach / cell - 0.5 - 1e-12)


def planning_blocked(occupied: np.ndarray, robot, goal, reach: float, cell: float) -> np.ndarray:
    """The planners' documented planning grid: occupancy inflated by ρ + margin, raw within k cells of
    the goal (Chebyshev), the robot's own cell never blocked."""
    occupied = np.asarray(occupied, dtype=bool)
    out = inflate_disc(occupied, reach, cell)
    k = relief_cells(reach, cell)
    gi = slice(max(goal[0] - k, 0), goal[0] + k + 1)
    gj = slice(max(goal[1] - k, 0), goal[1] + k + 1)
    out[gi, gj] = occupied[gi, gj]
    out[tuple(robot)] = False
    return out


# --------------------------------------------------------------------------- moving discs (paper Section 3.2)


def closest_approach(p, v, q, u, duration: float) -> tuple[float, float]:
    """Two points moving at constant velocity, p + v·τ and q + u·τ for τ in [0, duration]: the τ of
    their least distance and that distance. |d + w·τ|² = a·τ² + 2b·τ + c is a parabola in τ
    (d = p − q, w = v − u, a = w·w, b = d·w), least at τ = −b/a, clamped to the interval."""
    dx, dy = p[0] - q[0], p[1] - q[1]
    wx, wy = v[0] - u[0], v[1] - u[1]
    a = wx * wx + wy * wy
    tau = 0.0 if a == 0.0 else min(max(-(dx * wx + dy * wy) / a, 0.0), duration)
    return tau, math.hypot(dx + wx * tau, dy + wy * tau)


def turn_delay(heading: float | None, a, b, turn_rate: float, reverse: bool = True) -> float:
    """Seconds a differential drive facing ``heading`` turns on the spot before it drives from cell a to b
    (it may back up when reversing is allowed, so it never turns more than 90° then)."""
    if heading is None or not math.isfinite(turn_rate) or tuple(a) == tuple(b):
        return 0.0
    angle = abs(math.remainder(math.atan2(b[1] - a[1], b[0] - a[0]) - heading, 2 * math.pi))
    if reverse:
        angle = min(angle, math.pi - angle)
    return angle / turn_rate


def robot_segments(path, t0: float, cell: float, speed: float, delay: float = 0.0, dwell: float = 0.0):
    """The robot's planned motion as (start point, velocity, start time, duration) pieces: ``delay``
    seconds standing on its first cell's centre (turning), one cell per step at V_R (δ straight,
    δ√2 diagonal), then ``dwell`` seconds standing on the last cell."""
    centres = [((i + 0.5) * cell, (j + 0.5) * cell) for i, j in path]
    out, t = [], t0
    if delay > 0 and len(path) > 1:
        out.append((centres[0], (0.0, 0.0), t, delay))
        t += delay
    for a, b in itertools.pairwise(centres):
        duration = math.dist(a, b) / speed
        out.append((a, ((b[0] - a[0]) / duration, (b[1] - a[1]) / duration), t, duration))
        t += duration
    if dwell > 0:
        out.append((centres[-1], (0.0, 0.0), t, dwell))
    return out


def collision_threshold(mover, robot_radius: float, safety_margin: float) -> float:
    """The centre distance below which a collision is predicted (3.2): both radii, the margin, and the
    way the mover covers in the prediction's timing slack (planning/prediction.TIMING_SLACK)."""
    from rna_bullet.planning.prediction import TIMING_SLACK

    return robot_radius + mover.radius + safety_margin + math.hypot(*mover.velocity) * TIMING_SLACK


def approaches(segments, mover):
    """Per motion piece: (absolute time, distance) of the robot's closest approach to the mover."""
    out = []
    for p, v, ts, duration in segments:
        q = (mover.position[0] + mover.velocity[0] * (ts - mover.t), mover.position[1] + mover.velocity[1] * (ts - mover.t))
        tau, dist = closest_approach(p, v, q, mover.velocity, duration)
        out.append((ts + tau, dist))
    return out


def least_margin(segments, movers, robot_radius: float, safety_margin: float) -> float:
    """The least (distance − collision threshold) over the motion and every mover; > 0: no collision."""
    worst = math.inf
    for m in movers:
        thr = collision_threshold(m, robot_radius, safety_margin)
        worst = min([worst] + [d - thr for _, d in approaches(segments, m)])
    return worst


def move_is_legal(blocked: np.ndarray, a, b, neighbourhood: int = 8) -> bool:
    """Whether the step a → b is one of the move table's and legal on the grid (free cells, no corner cut)."""
    di, dj = b[0] - a[0], b[1] - a[1]
    nx, ny = np.shape(blocked)
    if (di, dj) not in MOVE_RULES[neighbourhood] or not (0 <= b[0] < nx and 0 <= b[1] < ny):
        return False
    if blocked[tuple(a)] or blocked[tuple(b)]:
        return False
    return not (di and dj) or not (blocked[b[0], a[1]] or blocked[a[0], b[1]])


def footprint_cells(reach: float, cell: float) -> int:
    """How many cells one occupied cell blocks once inflated (itself included)."""
    m = math.ceil(reach / cell) + 1
    one = np.zeros((2 * m + 1, 2 * m + 1), dtype=bool)
    one[m, m] = True
    return int(inflate_disc(one, reach, cell).sum())
