"""Independent oracles for the tests: grid shortest paths, footprint inflation and collision prediction,
written from the rules.

Nothing here calls rna_bullet's grid code (``allowed_moves``, ``move_graph``,
``inflate``, ``inflation_offsets``) or its prediction code (``motion_along``,
``predict``, ``least_margin``, ``clearance_of``, ``escape``), so a bug there
cannot hide in the oracle:

* the moves come from a table written here (ALGORITHM.md Section 1: a straight
  step costs 1, a diagonal √2, and a diagonal is legal only when both cells it
  passes between are free — no corner cutting), solved by scipy's Dijkstra;
* inflation is disc-versus-square geometry in metres: a cell is blocked when a
  disc of radius ρ + margin on its centre reaches into the square of an
  occupied cell (the closest point of the square found by clamping);
* the robot's motion is re-derived from the documented drive (the controller's
  turn law solved in closed form, reversing with its hysteresis, the lag of
  speeding up from standing, braking before a sharp bend or a turn while under way,
  waiting until a timed plan's departure), and the closest approach of the robot to
  a mover met anywhere within a window of times about the schedule is the least of
  a convex quadratic in two variables (the time along the piece and the offset in
  the window) over a box, solved from its Hessian; only the prediction's documented
  constants (TIMING_SLACK, TIMING_DRIFT, HEADING_DRIFT, DEVIATION, BRAKE_ABOVE, the
  horizons and reaches) are taken from the package, as parameters.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from rna_bullet.planning.prediction import (
    BRAKE_ABOVE,
    DEVIATION,
    HEADING_DRIFT,
    RAMP_STEP,
    TIMING_DRIFT,
    TIMING_SLACK,
    WINDOW_STEP,
)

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


def planning_blocked(occupied: np.ndarray, robot, goal, reach: float, cell: float, edge: float = 0.0) -> np.ndarray:
    """The planners' documented planning grid: occupancy inflated by ρ + margin, and the cells whose centre
    lies closer than ``edge`` (ρ) to the field's boundary (a wall in physics); raw within k cells of the goal
    (Chebyshev), the robot's own cell never blocked."""
    occupied = np.asarray(occupied, dtype=bool)
    out = inflate_disc(occupied, reach, cell)
    nx, ny = occupied.shape
    x, y = (np.arange(nx)[:, None] + 0.5) * cell, (np.arange(ny)[None, :] + 0.5) * cell
    out |= np.minimum(np.minimum(x, nx * cell - x), np.minimum(y, ny * cell - y)) < edge - 1e-9
    k = relief_cells(reach, cell)
    gi = slice(max(goal[0] - k, 0), goal[0] + k + 1)
    gj = slice(max(goal[1] - k, 0), goal[1] + k + 1)
    out[gi, gj] = occupied[gi, gj]
    out[tuple(robot)] = False
    return out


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


# --------------------------------------------------------------------------- the robot's drive (3.2 on a real robot)


@dataclass(frozen=True)
class Drive:
    """The robot's documented drive as plain numbers (ALGORITHM.md "Controller and physics"; the pure
    pursuit controller): legs at V_R; before a leg in a new direction it turns on the spot at
    ω = min(gain·α, max_rate) until the heading error α is below ``done`` (max_rate = inf: at once, the
    grid world); it drives backwards instead when that needs ``hysteresis`` less turning (``reverse``);
    from standing it speeds up at ``acceleration`` (inf: at once)."""

    speed: float
    max_rate: float = math.inf
    gain: float = 4.0
    done: float = math.radians(6)
    reverse: bool = True
    hysteresis: float = math.radians(30)
    acceleration: float = math.inf


def turn_angle(drive: Drive, heading: float, direction: float) -> float:
    """The angle the robot turns from driving along ``heading`` to driving along ``direction``: the heading
    error nose first, or tail first (π minus it) when reversing is allowed and that is better by the hysteresis."""
    dot = math.cos(heading) * math.cos(direction) + math.sin(heading) * math.sin(direction)
    cross = math.cos(heading) * math.sin(direction) - math.sin(heading) * math.cos(direction)
    nose = math.atan2(abs(cross), dot)  # in [0, π]
    tail = math.pi - nose
    return tail if drive.reverse and tail < nose - drive.hysteresis else nose


def turn_seconds(drive: Drive, angle: float) -> float:
    """Seconds the turn law dα/dt = −min(gain·α, max_rate) takes to bring the error from ``angle`` below ``done``.

    Above α* = max_rate/gain the rate is the limit and α falls linearly; below α* it decays as
    α(t) = α(t₀)·e^(−gain·(t − t₀)). So: linear down to max(α*, done), then exponential to done.
    """
    if not math.isfinite(drive.max_rate) or angle <= drive.done:
        return 0.0
    knee = max(drive.max_rate / drive.gain, drive.done)
    linear = max(angle - knee, 0.0) / drive.max_rate
    return linear + math.log(min(angle, knee) / drive.done) / drive.gain


def start_lag(drive: Drive) -> float:
    """Seconds the robot falls behind the V_R schedule when it drives off from standing: speeding up at a
    it reaches V_R after V_R/a seconds, having covered V_R²/(2a) metres instead of V_R·V_R/a, and drives
    the rest at V_R, so it arrives V_R/a − V_R/(2a) = V_R/(2a) late."""
    if not math.isfinite(drive.acceleration):
        return 0.0
    speed_up = drive.speed / drive.acceleration
    covered = drive.speed * speed_up / 2.0
    return speed_up - covered / drive.speed


def robot_motion(points, t0: float, drive: Drive, heading: float | None = None, delay: float = 0.0,
                 until: float | None = None, speed: float = 0.0, not_before=None):
    """The robot's motion along a polyline from where it stands (points[0]), as pieces (start point,
    velocity, start time, duration), by the documented rules: ``delay`` seconds standing; then, per leg,
    a stop where it must turn toward the leg (from ``heading`` before the first — none without one — and
    from the last leg's direction of travel at every bend), lengthened by the start lag whenever it
    drives off from standing (at the start, after any stop), and by the braking time V/a when it is under
    way and the turn is sharper than BRAKE_ABOVE; then the leg at V_R; at the end, standing until
    ``until``. Driving at ``speed`` along ``heading`` at the start, it goes on without a stop when the first
    leg lies within the done angle, rounds a bend up to BRAKE_ABOVE as under way, and for a sharper one
    first brakes (V²/(2a) metres along its heading in V/a seconds), then turns from rest. ``not_before``
    (per point): the robot stands there until then at the least (it waits, and starts from rest after)."""
    pts = [(float(p[0]), float(p[1])) for p in points]
    out, t = [], t0
    if delay > 0 and len(pts) > 1:
        out.append((pts[0], (0.0, 0.0), t, delay))
        t += delay
    moving, facing = speed, heading  # how fast it drives along ``facing``
    finite = math.isfinite(drive.acceleration)
    if speed > 0 and len(pts) > 1 and facing is not None and finite:
        direction = math.atan2(pts[1][1] - pts[0][1], pts[1][0] - pts[0][0])
        angle = turn_angle(drive, facing, direction)
        if angle > drive.done and angle > BRAKE_ABOVE:  # it brakes along its heading first
            brake = speed / drive.acceleration
            u = (math.cos(facing), math.sin(facing))
            out.append((pts[0], (u[0] * speed / 2.0, u[1] * speed / 2.0), t, brake))  # on average at half its speed
            t += brake
            way = speed * speed / (2.0 * drive.acceleration)
            pts[0] = (pts[0][0] + u[0] * way, pts[0][1] + u[1] * way)
            moving = 0.0
    for k, (a, b) in enumerate(itertools.pairwise(pts)):
        length = math.dist(a, b)
        if length < 1e-9:
            continue
        direction = math.atan2(b[1] - a[1], b[0] - a[0])
        angle = 0.0 if facing is None else turn_angle(drive, facing, direction)
        turning = turn_seconds(drive, angle) if facing is not None else 0.0
        if moving > 0 and angle <= drive.done:
            stop = 0.0  # it drives on
        else:
            stop = turning + start_lag(drive)
            if moving > 0 and angle > BRAKE_ABOVE and finite:
                stop += moving / drive.acceleration
        if not_before is not None and k < len(not_before) and not_before[k] > t + stop:
            stop = not_before[k] - t
        if stop > 0:
            out.append((a, (0.0, 0.0), t, stop))
            t += stop
        duration = length / drive.speed
        out.append((a, ((b[0] - a[0]) / duration, (b[1] - a[1]) / duration), t, duration))
        t += duration
        facing, moving = direction, drive.speed
    if until is not None and until > t:
        out.append((pts[-1], (0.0, 0.0), t, until - t))
    return judged_pieces(out, t0)


def judged_pieces(pieces, t0: float):
    """The motion as the pieces it is judged in (the window is taken at each one's end): cut at every
    RAMP_STEP from the decision until TIMING_SLACK seconds after it, then at every WINDOW_STEP."""
    marks, t = [], t0
    while t < t0 + TIMING_SLACK - 1e-12:
        t += RAMP_STEP
        marks.append(min(t, t0 + TIMING_SLACK))
    t = t0 + TIMING_SLACK
    end = max((ts + d for _, _, ts, d in pieces), default=t0)
    while t < end:
        t += WINDOW_STEP
        marks.append(t)
    out = []
    for p, v, ts, duration in pieces:
        cuts = [ts] + [m for m in marks if ts + 1e-9 < m < ts + duration - 1e-9] + [ts + duration]
        for a, b in itertools.pairwise(cuts):
            out.append(((p[0] + v[0] * (a - ts), p[1] + v[1] * (a - ts)), v, a, b - a))
    return out


def cell_centre(c, cell: float) -> tuple[float, float]:
    """The centre of cell c in metres."""
    return ((c[0] + 0.5) * cell, (c[1] + 0.5) * cell)


def path_points(path, cell: float, position=None):
    """A cell path as the polyline the robot drives: from ``position`` (default its first cell's centre)
    through the centres of the rest."""
    first = cell_centre(path[0], cell) if position is None else (float(position[0]), float(position[1]))
    return [first] + [cell_centre(c, cell) for c in path[1:]]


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


def window(ahead: float) -> float:
    """Half the window of times about the schedule at which the robot may meet a mover ``ahead`` seconds from
    the decision: TIMING_SLACK plus TIMING_DRIFT of the time ahead, never more than the time ahead itself."""
    return min(TIMING_SLACK + TIMING_DRIFT * ahead, max(ahead, 0.0))


def collision_threshold(mover, robot_radius: float, safety_margin: float, ahead: float = 0.0) -> float:
    """The distance to a mover's swept centre line below which a collision is predicted (3.2): both radii,
    the margin, the robot's DEVIATION and HEADING_DRIFT of the way the mover covers in the time ahead
    (planning/prediction's documented constants)."""
    return robot_radius + mover.radius + safety_margin + DEVIATION + math.hypot(*mover.velocity) * HEADING_DRIFT * ahead


def windowed_approach(p, v, q, u, duration: float, half: float) -> tuple[float, float]:
    """The robot at p + v·τ (τ in [0, duration]) and a mover met at its time shifted by s in [−half, half],
    at q + u·(τ + s): the τ of their least distance and that distance. The squared distance
    |d + w·τ − u·s|² (d = p − q, w = v − u) is a convex quadratic in (τ, s): its minimum over the box is the
    unconstrained one when that lies inside, else the least over the box's four edges (each a parabola)."""
    d = np.array([p[0] - q[0], p[1] - q[1]], dtype=float)
    w = np.array([v[0] - u[0], v[1] - u[1]], dtype=float)
    m = -np.array([u[0], u[1]], dtype=float)

    def f(tau, s):
        return float(np.hypot(*(d + w * tau + m * s)))

    best = None
    hessian = np.array([[w @ w, w @ m], [w @ m, m @ m]])
    grad = np.array([w @ d, m @ d])
    if abs(np.linalg.det(hessian)) > 1e-12:
        tau, s = np.linalg.solve(hessian, -grad)
        if 0.0 <= tau <= duration and -half <= s <= half:
            best = (float(tau), f(tau, s))
    # edges: s = ±half (τ free in [0, duration]) and τ = 0, duration (s free in [−half, half])
    for s in (-half, half):
        a = w @ w
        tau = 0.0 if a == 0.0 else min(max(-float(w @ (d + m * s)) / a, 0.0), duration)
        cand = (tau, f(tau, s))
        best = cand if best is None or cand[1] < best[1] else best
    for tau in (0.0, duration):
        a = m @ m
        s = 0.0 if a == 0.0 else min(max(-float(m @ (d + w * tau)) / a, -half), half)
        cand = (tau, f(tau, s))
        best = cand if best is None or cand[1] < best[1] else best
    return best


def approaches(segments, mover, t0: float | None = None):
    """Per motion piece: (absolute time, distance) of the robot's closest approach to the mover's swept
    centre line, the window taken at the piece's end (``t0``, default the first piece's start: no time ahead)."""
    t0 = segments[0][2] if t0 is None else t0
    out = []
    for p, v, ts, duration in segments:
        q = (mover.position[0] + mover.velocity[0] * (ts - mover.t), mover.position[1] + mover.velocity[1] * (ts - mover.t))
        tau, dist = windowed_approach(p, v, q, mover.velocity, duration, window(ts + duration - t0))
        out.append((ts + tau, dist))
    return out


def piece_margins(segments, mover, robot_radius: float, safety_margin: float, t0: float | None = None):
    """Per piece: (time, distance, threshold) of the closest approach, the window and the threshold's drift
    taken at the piece's end, ``t0`` (default the first piece's start: the decision) counting as no time ahead."""
    t0 = segments[0][2] if t0 is None else t0
    return [(t, d, collision_threshold(mover, robot_radius, safety_margin, ts + duration - t0))
            for (t, d), (_p, _v, ts, duration) in zip(approaches(segments, mover, t0), segments, strict=True)]


def least_margin(segments, movers, robot_radius: float, safety_margin: float, t0: float | None = None) -> float:
    """The least (distance − collision threshold) over the motion and every mover; > 0: no collision."""
    worst = math.inf
    for m in movers:
        worst = min([worst] + [d - thr for _, d, thr in piece_margins(segments, m, robot_radius, safety_margin, t0)])
    return worst


# --------------------------------------------------------------------------- escapes (3.2 [beyond])


def crossed_cells(a, b, cell: float) -> set[tuple[int, int]]:
    """Every cell whose square the segment a → b meets, a corner only touched included (driving through a
    corner cuts it, which the move table forbids a diagonal), each square grown by 1e-9 δ against rounding:
    the separating-axis test (the squares' axes, then the segment's normal) on the cells of its bounding box."""
    eps = 1e-9 * cell
    normal = (a[1] - b[1], b[0] - a[0])
    out = set()
    for i in range(math.floor(min(a[0], b[0]) / cell) - 1, math.floor(max(a[0], b[0]) / cell) + 2):
        for j in range(math.floor(min(a[1], b[1]) / cell) - 1, math.floor(max(a[1], b[1]) / cell) + 2):
            x0, x1, y0, y1 = i * cell - eps, (i + 1) * cell + eps, j * cell - eps, (j + 1) * cell + eps
            if max(a[0], b[0]) < x0 or min(a[0], b[0]) > x1 or max(a[1], b[1]) < y0 or min(a[1], b[1]) > y1:
                continue
            side = [normal[0] * (x - a[0]) + normal[1] * (y - a[1]) for x in (x0, x1) for y in (y0, y1)]
            if min(side) <= 0.0 <= max(side):
                out.add((i, j))
    return out


def wall_gap(points, blocked: np.ndarray, cell: float) -> float:
    """The least distance (metres) from the polyline through ``points`` to any blocked cell's square: 0 when it
    meets one (:func:`crossed_cells`), else the least of each square's corners to each segment and each
    segment's ends to each square (for convex shapes apart, one of those is the nearest pair)."""
    best = math.inf
    squares = [(i * cell, (i + 1) * cell, j * cell, (j + 1) * cell) for i, j in zip(*np.nonzero(blocked))]
    for a, b in itertools.pairwise([tuple(map(float, q)) for q in points]):
        if any(blocked[c] for c in crossed_cells(a, b, cell)
               if 0 <= c[0] < blocked.shape[0] and 0 <= c[1] < blocked.shape[1]):
            return 0.0
        d = (b[0] - a[0], b[1] - a[1])
        dd = max(d[0] * d[0] + d[1] * d[1], 1e-24)
        for x0, x1, y0, y1 in squares:
            for x, y in ((x0, y0), (x0, y1), (x1, y0), (x1, y1)):
                u = min(max(((x - a[0]) * d[0] + (y - a[1]) * d[1]) / dd, 0.0), 1.0)
                best = min(best, math.hypot(a[0] + u * d[0] - x, a[1] + u * d[1] - y))
            for px, py in (a, b):
                best = min(best, math.hypot(max(x0 - px, 0.0, px - x1), max(y0 - py, 0.0, py - y1)))
    return best


def escape_choices(blocked: np.ndarray, robot, position, heading: float | None, cell: float, reach,
                   neighbourhood: int = 8) -> list[tuple[int, int]]:
    """The cells an escape may drive to by the documented rule (planning/prediction's escape): for each
    reach in metres, that many whole cells (at least one) of one move repeated, every step a legal move
    of the move table; and the cells ``reach`` metres from where the robot stands along its heading, both
    ways. The straight line from where it stands to the cell's centre must run over free cells of the
    grid only. The robot's own cell is standing, not an escape."""
    nx, ny = np.shape(blocked)
    steps = {max(1, round(r / cell)) for r in reach}
    found = set()
    for di, dj in MOVE_RULES[neighbourhood]:
        at = tuple(robot)
        for k in range(1, max(steps) + 1):
            nxt = (at[0] + di, at[1] + dj)
            if not move_is_legal(blocked, at, nxt, neighbourhood):
                break
            at = nxt
            if k in steps:
                found.add(at)
    if heading is not None:
        for r in reach:
            for way in (1.0, -1.0):
                x = position[0] + way * r * math.cos(heading)
                y = position[1] + way * r * math.sin(heading)
                found.add((math.floor(x / cell), math.floor(y / cell)))
    found.discard(tuple(robot))
    keep = []
    for c in sorted(found):
        crossed = crossed_cells(position, cell_centre(c, cell), cell)
        if all(0 <= i < nx and 0 <= j < ny and not blocked[i, j] for i, j in crossed):
            keep.append(c)
    return keep
