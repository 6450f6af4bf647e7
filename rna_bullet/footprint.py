"""A rectangular robot on the δ-grid: the cells its footprint polygon sweeps along poses and while it turns.

Nav2's way for a robot that is not a disc (its footprint collision checker):
plan on the grid inflated by the *inscribed* radius — a necessary condition,
since the robot cannot pass where even its inscribed disc does not fit — and
then check the footprint *polygon* along the planned poses, including each
turn on the spot, against the occupied cells. Inflating by the circumscribed
radius instead is simple and safe but closes gaps the robot fits through
(docs/world-format.md, "[robot] model", gives what it costs on BARN).

The sweep of a convex polygon moving from pose a to pose b (position and
heading interpolated linearly) lies inside the convex hull of the polygon at
a and at b, widened by the sagitta R·(1 − cos(Δθ/2)) of the arc its farthest
vertex (at R from the base) turns through: each vertex's path deviates from
its chord by at most that. Steps are split so Δθ ≤ ``max_turn``. A cell
touches the sweep when no separating axis (x, y, the hull's edge normals)
parts its square from the widened hull by more than the widening: never a
cell within reach is missed; a cell diagonally off a hull corner may be
counted that lies up to (√2 − 1)·widening beyond it.

Pure numpy; the planners' wiring (which poses, which cells count as blocked)
is the loop's.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .grid import GridSpec
from .robot_model import Footprint

#: The largest heading change per swept step (radians); the sweep's widening is R·(1 − cos(MAX_TURN/2)).
MAX_TURN = math.radians(5.0)
_EPS = 1e-9


def placed(footprint: Footprint, pose, sides: int = 32) -> np.ndarray:
    """The footprint polygon (K, 2) in world metres at ``pose`` = (x, y, yaw in radians)."""
    return _place(footprint.polygon(sides), pose)


def _place(polygon: np.ndarray, pose) -> np.ndarray:
    """A base-frame polygon moved to ``pose`` (x, y, yaw in radians)."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return polygon @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def boundary_distance(polygon: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """How far from the base the convex, counter-clockwise polygon's boundary lies in each direction (radians,
    base frame); the base must lie inside it (e.g. where the lidar's rays start: just beyond the outline)."""
    a = np.asarray(polygon, dtype=float)
    e = np.roll(a, -1, axis=0) - a
    n = np.column_stack([e[:, 1], -e[:, 0]]) / np.hypot(e[:, 0], e[:, 1])[:, None]  # outward normals
    u = np.column_stack([np.cos(angles), np.sin(angles)])
    along = u @ n.T  # (rays, edges)
    reach = np.einsum("kc,kc->k", n, a)  # each edge's distance from the base along its normal
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(along > 1e-12, reach[None, :] / along, np.inf)
    return t.min(axis=1)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of (N, 2) points, counter-clockwise, without collinear points (Andrew's monotone chain).

    Plain Python floats: the hulls are of two footprints (8 to 64 points) and are taken at the control rate."""
    pts = sorted(set(map(tuple, np.asarray(points, dtype=float).reshape(-1, 2).tolist())))
    if len(pts) <= 2:
        return np.array(pts, dtype=float).reshape(-1, 2)

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], p) <= 1e-15:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1], dtype=float)


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def polygon_cells(vertices: np.ndarray, grid: GridSpec, margin: float = 0.0
                  ) -> tuple[tuple[tuple[int, int], tuple[int, int]], np.ndarray, bool]:
    """The cells a convex polygon (widened by ``margin`` metres) touches, by the separating axis test.

    Returns the window ((i0, j0), (i1, j1)) of the grid it covers (half-open, clipped to the grid), a bool
    mask of that window, and whether the widened polygon reaches outside the grid. With ``margin`` 0 a cell
    counts when it overlaps the polygon with positive area (as the world's box and disc masks count).
    """
    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    d = grid.cell
    lo, hi = v.min(axis=0) - margin, v.max(axis=0) + margin
    outside = bool(lo[0] < -_EPS or lo[1] < -_EPS or hi[0] > grid.shape[0] * d + _EPS or hi[1] > grid.shape[1] * d + _EPS)
    i0, j0 = (max(math.floor(lo[k] / d), 0) for k in (0, 1))
    i1 = min(math.ceil(hi[0] / d), grid.shape[0])
    j1 = min(math.ceil(hi[1] / d), grid.shape[1])
    if i1 <= i0 or j1 <= j0:
        return ((i0, j0), (i0, j0)), np.zeros((0, 0), dtype=bool), outside
    cx = (np.arange(i0, i1)[:, None] + 0.5) * d
    cy = (np.arange(j0, j1)[None, :] + 0.5) * d
    h = d / 2
    axes = [(1.0, 0.0), (0.0, 1.0)]
    if len(v) >= 3:
        edges = np.roll(v, -1, axis=0) - v
        for ex, ey in edges:
            n = math.hypot(ex, ey)
            if n > 1e-12:
                axes.append((ey / n, -ex / n))
    touch = np.ones((i1 - i0, j1 - j0), dtype=bool)
    for ax, ay in axes:
        proj = v @ np.array([ax, ay])
        pmin, pmax = float(proj.min()), float(proj.max())
        centre = cx * ax + cy * ay
        half = h * (abs(ax) + abs(ay))
        touch &= (centre - half < pmax + margin - _EPS) & (centre + half > pmin - margin + _EPS)
    return ((i0, j0), (i1, j1)), touch, outside


def _steps(poses, max_turn: float):
    """(k, a, b) for every step poses[k] → poses[k + 1], split so each piece turns at most ``max_turn``
    (the shorter way round); a single pose is one step that stands still."""
    p = np.asarray(poses, dtype=float).reshape(-1, 3)
    if len(p) == 1:
        yield 0, p[0], p[0]
        return
    for k, (a, b) in enumerate(itertools.pairwise(p)):
        turn = math.remainder(b[2] - a[2], 2 * math.pi)
        n = max(1, math.ceil(abs(turn) / max_turn - 1e-12))
        for m in range(n):
            u0, u1 = m / n, (m + 1) / n
            yield k, a + u0 * np.array([b[0] - a[0], b[1] - a[1], turn]), a + u1 * np.array([b[0] - a[0], b[1] - a[1], turn])


def _sweeps(grid: GridSpec, footprint: Footprint, poses, margin: float, max_turn: float):
    """(step index, window, mask, outside) of every piece's widened hull, in order along the poses."""
    polygon = footprint.polygon()  # once per sweep; each piece's end pose is the next one's start
    reach = float(np.hypot(*polygon.T).max())  # the farthest vertex from the base
    last_pose, last_placed = None, None
    for k, a, b in _steps(poses, max_turn):
        widen = margin + reach * (1.0 - math.cos(abs(b[2] - a[2]) / 2))
        at_a = last_placed if last_pose is not None and np.array_equal(a, last_pose) else _place(polygon, a)
        last_pose, last_placed = b, _place(polygon, b)
        hull = convex_hull(np.vstack([at_a, last_placed]))
        win, mask, outside = polygon_cells(hull, grid, widen)
        yield k, win, mask, outside


def swept_cells(grid: GridSpec, footprint: Footprint, poses, margin: float = 0.0, max_turn: float = MAX_TURN) -> np.ndarray:
    """Bool grid of the cells the footprint (widened by ``margin``) sweeps along ``poses`` ((N, 3): x, y, yaw)."""
    out = np.zeros(grid.shape, dtype=bool)
    for _, ((i0, j0), (i1, j1)), mask, _ in _sweeps(grid, footprint, poses, margin, max_turn):
        out[i0:i1, j0:j1] |= mask
    return out


def first_collision(blocked: np.ndarray, grid: GridSpec, footprint: Footprint, poses, margin: float = 0.0,
                    max_turn: float = MAX_TURN, outside_blocked: bool = True) -> int | None:
    """The index k of the first step poses[k] → poses[k + 1] whose sweep touches a blocked cell (or leaves
    the grid, when ``outside_blocked``); None when the whole sweep is clear. One pose: 0 or None."""
    blocked = np.asarray(blocked, dtype=bool)
    for k, ((i0, j0), (i1, j1)), mask, outside in _sweeps(grid, footprint, poses, margin, max_turn):
        if (outside and outside_blocked) or (mask & blocked[i0:i1, j0:j1]).any():
            return k
    return None


def path_collides(blocked: np.ndarray, grid: GridSpec, footprint: Footprint, poses, margin: float = 0.0, **kwargs) -> bool:
    """Whether the footprint swept along ``poses`` touches a blocked cell (see :func:`first_collision`)."""
    return first_collision(blocked, grid, footprint, poses, margin, **kwargs) is not None


def turn_collides(blocked: np.ndarray, grid: GridSpec, footprint: Footprint, position, yaw_from: float, yaw_to: float,
                  margin: float = 0.0, **kwargs) -> bool:
    """Whether turning on the spot at ``position`` from ``yaw_from`` to ``yaw_to`` (the shorter way) touches a blocked cell."""
    x, y = position
    return path_collides(blocked, grid, footprint, [(x, y, yaw_from), (x, y, yaw_to)], margin, **kwargs)


def poses_along(points, start_yaw: float | None = None, reverse: bool = False) -> np.ndarray:
    """The poses (M, 3) of a differential drive following a polyline: at each vertex it turns on the spot
    to the next leg's heading (from ``start_yaw`` at the first, if given), then drives the leg straight.
    ``reverse``: it drives backwards (its heading opposite to the direction of travel)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    out = []
    yaw = start_yaw
    for a, b in itertools.pairwise(pts):
        if float(np.hypot(*(b - a))) < 1e-12:
            continue
        heading = math.atan2(b[1] - a[1], b[0] - a[0]) + (math.pi if reverse else 0.0)
        if yaw is not None:
            heading = yaw + math.remainder(heading - yaw, 2 * math.pi)  # unwrapped: the shorter turn
            out.append((a[0], a[1], yaw))
        out.append((a[0], a[1], heading))
        out.append((b[0], b[1], heading))
        yaw = heading
    if not out:
        return np.array([[pts[0, 0], pts[0, 1], start_yaw or 0.0]])
    keep = [out[0]] + [q for p, q in itertools.pairwise(out) if not np.allclose(p, q)]
    return np.array(keep, dtype=float)
