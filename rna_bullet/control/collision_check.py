"""The regulated controller's footprint checks on the robot's known map (Nav2 RPP's collision detection).

The planners keep the footprint's inscribed disc (and the safety margin) off
obstacles at the cell centres of their paths, as Nav2 plans for a footprint that
is not a disc: what every pose of the robot needs. Whether its real outline
clears the obstacles, as it drives, brakes and turns on the spot, the controller
checks: every control period the regulated controller (control/pure_pursuit.py) checks
the footprint polygon (rna_bullet/footprint.py) against the cells its own map
knows to be occupied:

* :func:`clearance`: the distance from the footprint to the nearest known
  occupied cell, for the proximity constraint (the robot slows where it is small);
* :func:`safe_speed`: the fastest speed along the commanded arc from which the
  robot still stops, at its acceleration limit, before its footprint reaches a
  known occupied cell or one it has never seen (what it has seen free ahead
  bounds the stopping distance: it never outruns its sensor);
* :func:`turn_direction`: which way a turn on the spot sweeps no known occupied
  cell, the shorter way first;
* :func:`turn_shift`: when neither does, how far to drive straight first so one does.

Cells the footprint already overlaps where the robot stands are not counted
(it may always move off them), and cells outside the field count as occupied.
Pure numpy; the map is the memory grid's (``types.OCCUPIED``), never the world's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..footprint import first_collision, placed, swept_cells
from ..grid import GridSpec
from ..robot_model import Footprint
from ..types import OCCUPIED, UNKNOWN

#: Arc length between two checked poses (metres): a coarse pass, then the piece that collides finely.
COARSE_STEP, STEP = 0.15, 0.02
#: The heading change per swept piece (radians): the sweep's widening for it, R·(1 − cos(TURN_STEP/2)), is
#: 2.9 mm for the Jackal's 0.333 m (footprint.py).
TURN_STEP = math.radians(15.0)
#: What the checks keep free beyond the stopping distance (metres): the robot's own tracking of the arc.
SLACK = 0.02
#: What a turn on the spot keeps free around the swept footprint (metres): a real turn is not about a fixed point
#: (the base slips a few millimetres: on a BARN run a corner touched 5 mm beyond its 0.333 m reach), and the robot
#: starts it while still rolling at up to CREEP.
TURN_SLACK = 0.01
#: The straight moves tried, each way (back first), before a turn on the spot that is blocked both ways (metres):
#: up to 0.3 m, Nav2's back-up recovery.
SHIFTS = tuple(0.03 * k for k in range(1, 11))
#: m/s: the speed of those moves, and the speed below which a turn on the spot may begin (what the robot rolls on
#: from it, 1.2 mm for the Jackal's 4 m/s², is within TURN_SLACK).
CREEP = 0.1


@dataclass(frozen=True)
class KnownMap:
    """What the checks read: the robot's memory grid (UNKNOWN / FREE / OCCUPIED) and its footprint."""

    state: np.ndarray
    grid: GridSpec
    footprint: Footprint


@dataclass(frozen=True)
class _Window:
    """The known occupied cells around a point as their own small grid (outside the field: occupied)."""

    blocked: np.ndarray
    grid: GridSpec
    offset: np.ndarray  # the window's origin in world metres


def _window(known: KnownMap, centre, reach: float, pose=None, unknown: bool = False) -> _Window:
    """``unknown``: cells never seen count as occupied too (where the robot may drive: what it has seen free)."""
    d = known.grid.cell
    nx, ny = known.grid.shape
    i0, j0 = math.floor((centre[0] - reach) / d), math.floor((centre[1] - reach) / d)
    i1, j1 = math.ceil((centre[0] + reach) / d), math.ceil((centre[1] + reach) / d)
    blocked = np.ones((i1 - i0, j1 - j0), dtype=bool)
    a0, b0, a1, b1 = max(i0, 0), max(j0, 0), min(i1, nx), min(j1, ny)
    if a1 > a0 and b1 > b0:
        part = known.state[a0:a1, b0:b1]
        blocked[a0 - i0:a1 - i0, b0 - j0:b1 - j0] = (part == OCCUPIED) | (part == UNKNOWN) if unknown else part == OCCUPIED
    win = _Window(blocked, GridSpec(cell=d, shape=blocked.shape), np.array([i0 * d, j0 * d]))
    if pose is not None:  # the cells the footprint overlaps where the robot stands do not count
        blocked &= ~swept_cells(win.grid, known.footprint, [_local(win, pose)])
    return win


def _local(win: _Window, pose) -> tuple[float, float, float]:
    return (pose[0] - win.offset[0], pose[1] - win.offset[1], pose[2])


def _reach(known: KnownMap) -> float:
    return known.footprint.circumscribed_radius + known.grid.cell


def arc(pose, curvature: float, length: float, step: float = STEP) -> np.ndarray:
    """Poses (N, 3) along the arc of ``curvature`` (1/m) from ``pose``, ``length`` metres of it (negative:
    backwards, the heading kept), every ``step`` metres and at its end."""
    x, y, yaw = (float(v) for v in pose)
    n = max(1, math.ceil(abs(length) / step))
    u = np.linspace(0.0, length, n + 1)
    if abs(curvature) < 1e-9:
        return np.column_stack([x + u * math.cos(yaw), y + u * math.sin(yaw), np.full_like(u, yaw)])
    th = yaw + curvature * u
    return np.column_stack([x + (np.sin(th) - math.sin(yaw)) / curvature, y - (np.cos(th) - math.cos(yaw)) / curvature, th])


def free_length(known: KnownMap, pose, curvature: float, length: float, unknown: bool = False) -> float:
    """How far (metres, ≤ |length|) the footprint drives along the arc before it overlaps a known occupied cell
    (``unknown``: or a cell never seen)."""
    win = _window(known, pose[:2], abs(length) + _reach(known), pose, unknown)
    shift = np.r_[win.offset, 0.0]
    coarse = arc(pose, curvature, length, COARSE_STEP)
    k = first_collision(win.blocked, win.grid, known.footprint, coarse - shift, max_turn=TURN_STEP)
    if k is None:
        return abs(length)
    piece = abs(length) / (len(coarse) - 1)
    fine = arc(coarse[k], curvature, math.copysign(piece, length), STEP)
    m = first_collision(win.blocked, win.grid, known.footprint, fine - shift, max_turn=TURN_STEP)
    return piece * (k + (1.0 if m is None else m / (len(fine) - 1)))


def stopping_length(speed: float, max_acceleration: float, period: float) -> float:
    """Metres the robot covers holding ``speed`` for one control period, then braking at its limit."""
    return abs(speed) * period + speed * speed / (2.0 * max_acceleration)


def safe_speed(known: KnownMap, pose, v: float, omega: float, max_acceleration: float, period: float) -> float:
    """The largest |v'| ≤ |v| on the curvature ω/v from which the robot stops before its footprint meets a
    known occupied cell or one it has never seen (it does not outrun its sensor): |v'|·period + v'²/(2·a) + SLACK
    ≤ the free length along the arc."""
    if v == 0.0:
        return 0.0
    need = stopping_length(v, max_acceleration, period) + SLACK
    free = free_length(known, pose, omega / v, math.copysign(need, v), unknown=True)
    if free >= need - 1e-12:
        return abs(v)
    room = max(free - SLACK, 0.0)
    a, t = max_acceleration, period
    return min(abs(v), a * (-t + math.sqrt(t * t + 2.0 * room / a)))  # the root of v·t + v²/(2a) = room


def turn_is_free(known: KnownMap, pose, turn: float) -> bool:
    """Whether turning on the spot by ``turn`` radians (its sign the direction) sweeps no known occupied cell."""
    win = _window(known, pose[:2], _reach(known) + TURN_SLACK, pose)
    x, y, yaw = _local(win, pose)
    return first_collision(win.blocked, win.grid, known.footprint, [(x, y, yaw), (x, y, yaw + turn)], TURN_SLACK,
                           max_turn=TURN_STEP) is None


def _sweeps_once(turn: float) -> list[float]:
    """The two ways of turning by ``turn`` (the shorter first), as signed angles."""
    other = turn - math.copysign(2.0 * math.pi, turn)
    return [turn, other] if abs(turn) <= abs(other) else [other, turn]


def turn_direction(known: KnownMap, pose, turn: float, prefer: int = 0) -> int:
    """+1 (counter-clockwise) or −1 for a turn on the spot by ``turn`` that sweeps no known occupied cell,
    ``prefer``'s direction first when given (a turn under way keeps its way), else the shorter; 0 if neither."""
    ways = _sweeps_once(turn)
    if prefer:
        ways.sort(key=lambda a: 0 if math.copysign(1, a) == prefer else 1)
    for a in ways:
        if turn_is_free(known, pose, a):
            return 1 if a > 0 else -1
    return 0


def turn_shift(known: KnownMap, pose, turn: float) -> float | None:
    """The shortest straight move s (metres, along the heading; negative backwards, tried first) of SHIFTS after
    which the turn by ``turn`` is free one way or the other, the move itself free; None when there is none."""
    x, y, yaw = pose
    for s in SHIFTS:
        for signed in (-s, s):
            if free_length(known, pose, 0.0, math.copysign(s + SLACK, signed)) < s + SLACK - 1e-9:
                continue
            there = (x + signed * math.cos(yaw), y + signed * math.sin(yaw), yaw)
            if turn_direction(known, there, turn):
                return signed
    return None


def clearance(known: KnownMap, pose, reach: float) -> float:
    """Distance (metres) from the footprint polygon at ``pose`` to the nearest known occupied cell within
    ``reach`` of it (inf beyond): 0 when they overlap."""
    polygon = placed(known.footprint, pose)
    win = _window(known, pose[:2], reach + _reach(known))
    cells = np.argwhere(win.blocked)
    if len(cells) == 0:
        return math.inf
    d, h = win.grid.cell, win.grid.cell / 2
    centres = (cells + 0.5) * d + win.offset
    # polygon vertices to the squares
    dx = np.abs(polygon[:, None, 0] - centres[None, :, 0]) - h
    dy = np.abs(polygon[:, None, 1] - centres[None, :, 1]) - h
    best = float(np.hypot(np.maximum(dx, 0.0), np.maximum(dy, 0.0)).min())
    # the squares' corners to the polygon's edges
    corners = (centres[:, None, :] + h * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])[None]).reshape(-1, 2)
    a = polygon
    e = np.roll(polygon, -1, axis=0) - a
    rel = corners[:, None, :] - a[None]
    u = np.clip(np.einsum("mkc,kc->mk", rel, e) / np.einsum("kc,kc->k", e, e), 0.0, 1.0)
    best = min(best, float(np.hypot(*(rel - u[..., None] * e[None]).transpose(2, 0, 1)).min()))
    cross = e[None, :, 0] * rel[..., 1] - e[None, :, 1] * rel[..., 0]  # e × rel (z), per corner and edge
    inside = (cross >= 0).all(axis=1)  # a corner inside the counter-clockwise polygon
    overlap = ((np.abs(centres[:, None, 0] - polygon[None, :, 0]) < h) & (np.abs(centres[:, None, 1] - polygon[None, :, 1]) < h)).any()
    if inside.any() or overlap:
        return 0.0
    return best if best <= reach else math.inf
