"""Collision prediction with moving obstacles (paper Section 3.2): the robot's motion, the movers', and where they meet.

Within one robot step every moving obstacle is taken to move in a straight line
at constant velocity, p + v·t [paper]. The robot walks the planned path at V_R
(δ or δ√2 per step) [paper]; on a physical robot [beyond] it does so from
where it stands: braking first when it drives off another way, turning on the
spot toward the path (and at every sharp bend) as its controller does, with the
lag of speeding up from standstill (:func:`motion_along`, the one motion model
of every prediction: the planners' path check, the timed search's and the loop's
check of the route it drives, :func:`route_is_safe`).

A collision is predicted where the robot comes closer to a mover than
robot_radius + obstacle radius + safety_margin [spec] plus the measured
allowances [beyond]: the robot's DEVIATION from its predicted way, the mover's
HEADING_DRIFT, and a window of times about the robot's schedule
(:func:`timing_window`: TIMING_SLACK seconds, growing by TIMING_DRIFT of the time
ahead) at which it may meet the mover, which sweeps the mover's disc into a
capsule along its velocity. On each piece of the motion the relative motion is
linear, so the least distance over the piece and the window has a closed form
(:func:`window_approach`). A :class:`Caution` says how much of the allowances a
check keeps (all of them but in an emergency). Any number of obstacles is handled
[beyond].

The avoidance loop that uses all this is :mod:`.avoidance`; the timed search,
:mod:`.safe_interval`. :func:`escape` is the loop's last resort when nothing is
clear: back away along the heading, drive to a neighbour or two cells straight
on, or stand, whichever keeps the largest predicted margin.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..grid import Cell, GridSpec, move_allowed, moves, traverse_rays
from .base import MovingObstacle, PlannerConfig, PredictedCollision

#: Seconds (not steps: on a 0.15 m grid three steps are 0.9 s): waiting is safe when no collision is
#: predicted for this long; an escape is judged over ESCAPE_HORIZON seconds (its turn, its drive, then
#: standing) and drives straight for ESCAPE_REACH metres (at least one cell).
WAIT_HORIZON = 3.0
ESCAPE_HORIZON = 4.0
ESCAPE_REACH = (0.5, 1.0)
#: Seconds by which the robot may run off its schedule (turning in place, accelerating, re-planning): the robot
#: is taken to meet each mover anywhere in a window of ± this much time about the schedule, so a mover's
#: predicted disc is swept this far forwards and backwards along its velocity (a capsule, not a bigger disc).
#: Measured on development crossings (the crossing suite's recipe, other seeds) against the motion model: the robot is within ±0.14 m of where the model has
#: it along its way (5th to 95th percentile, the first second after a decision: ±0.14 s at 1 m/s).
TIMING_SLACK = 0.3
#: ... and the window grows by this fraction of the time ahead: the further ahead, the less sure the schedule
#: (the robot's, which re-plans, and the tracked mover's speed, which is an estimate: 0.045 m/s at the 90th
#: percentile of its error along the motion, measured on development crossings).
TIMING_DRIFT = 0.05
#: A tracked velocity's direction is an estimate too: the mover's disc grows by this share of the way it
#: covers in the time ahead, across its motion as along it (measured: 0.027 of its speed at the 90th percentile).
HEADING_DRIFT = 0.05
#: Metres the robot may be off the motion the prediction gives it, across its way: pure pursuit rounds the cell
#: path's bends (measured on development crossings: 0.07 m at the 99th percentile in the first second).
DEVIATION = 0.1


@dataclass(frozen=True)
class Caution:
    """How much of the prediction's allowances a search keeps: ``scale`` of the timing window and the heading
    drift, ``deviation`` of the robot's own DEVIATION."""

    scale: float = 1.0
    deviation: float = 1.0


#: The prediction as it stands (every check of a path or a route uses it).
NORMAL = Caution()
#: For an emergency, when nothing is clear with the allowances: half the timing window, then none (the robot's
#: own deviation kept: it is measured, not a guess), then the bare prediction.
TIGHT = Caution(scale=0.5)
UNTIMED = Caution(scale=0.0)
BARE = Caution(scale=0.0, deviation=0.0)
#: The searches of a decision, in turn, until one is clear. (A comfortable distance first, CrowdNav's 0.2 m
#: between the bodies, cost arrivals: on 200 crossings of the development set 176 arrived with it, 184 without.)
CAUTIONS = (NORMAL, TIGHT, UNTIMED, BARE)


def clearance(mover: MovingObstacle, robot_radius: float, safety_margin: float, ahead: float | np.ndarray = 0.0):
    """Centre distance below which the robot and a mover's swept disc are predicted to collide (3.2): the sum
    of their radii, the safety margin, the robot's DEVIATION and HEADING_DRIFT of the way the mover covers in
    ``ahead`` seconds."""
    return robot_radius + mover.radius + safety_margin + DEVIATION + math.hypot(*mover.velocity) * HEADING_DRIFT * ahead


#: Seconds: a predicted motion is judged in pieces of at most this long, the window taken at each one's end;
#: while the window still grows (its first TIMING_SLACK seconds), in pieces of at most RAMP_STEP.
WINDOW_STEP = 0.25
RAMP_STEP = 0.05


def timing_window(ahead: float | np.ndarray) -> float | np.ndarray:
    """Half the window of times (seconds) about the schedule at which the robot may meet a mover ``ahead``
    seconds from now: TIMING_SLACK plus TIMING_DRIFT of the time ahead, but never more than the time ahead
    (now the robot is where it stands: it cannot be off its schedule by more than the time that passed)."""
    return np.minimum(TIMING_SLACK + TIMING_DRIFT * ahead, np.maximum(ahead, 0.0))


def collision_distance(mover: MovingObstacle, robot_radius: float, safety_margin: float, ahead: float | np.ndarray = 0.0):
    """The reach of a mover's predicted collision: the centre distance that holds its whole swept disc (its
    :func:`clearance` plus the way it covers in the :func:`timing_window`), for the temporary obstacles."""
    speed = math.hypot(*mover.velocity)
    return clearance(mover, robot_radius, safety_margin, ahead) + speed * timing_window(ahead)


def window_approach(a: np.ndarray, b: np.ndarray, ta: np.ndarray, tb: np.ndarray, p0: np.ndarray, v: np.ndarray,
                    tm: np.ndarray, slack: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The least distance between the robot on a segment (a at ta → b at tb, at constant velocity) and a mover
    (p0 at tm, velocity v) met at any time within ± ``slack`` of the robot's own; and the robot's time then.

    With τ in [0, T] along the segment and u in [−slack, slack] the offset of the mover's time, their
    difference is d0 + W·τ − v·u (d0 at τ = u = 0, W the relative velocity): a parallelogram in the
    plane, its least norm 0 when it holds the origin, else on one of its four edges. Broadcasts over
    leading axes (points and velocities in the last axis)."""
    a, b, p0, v = (np.asarray(x, dtype=float) for x in (a, b, p0, v))
    T = np.maximum(tb - ta, 0.0)
    dur = np.maximum(T, 1e-12)
    vx, vy = v[..., 0], v[..., 1]
    wx, wy = (b[..., 0] - a[..., 0]) / dur - vx, (b[..., 1] - a[..., 1]) / dur - vy  # W, the relative velocity
    lag = ta - tm
    dx, dy = a[..., 0] - (p0[..., 0] + vx * lag), a[..., 1] - (p0[..., 1] + vy * lag)  # d0
    s = np.asarray(slack, dtype=float)
    sx, sy = -vx * s, -vy * s  # the mover's side of the window, U·s (U = −v)
    tx, ty = wx * T, wy * T  # W·T

    def edge(px, py, qx, qy):
        """Distance from the origin to the segment p → p + q, and where along it (0..1) it is nearest."""
        qq = qx * qx + qy * qy
        lam = np.clip(-(px * qx + py * qy) / np.maximum(qq, 1e-24), 0.0, 1.0)
        lam = np.where(qq > 1e-24, lam, 0.0)
        return np.hypot(px + lam * qx, py + lam * qy), lam

    d1, l1 = edge(dx - sx, dy - sy, tx, ty)
    d2, l2 = edge(dx + sx, dy + sy, tx, ty)
    d3, _ = edge(dx - sx, dy - sy, 2 * sx, 2 * sy)
    d4, _ = edge(dx + tx - sx, dy + ty - sy, 2 * sx, 2 * sy)
    best = np.minimum(np.minimum(d1, d2), np.minimum(d3, d4))
    tau = np.where(best == d1, l1 * T, np.where(best == d2, l2 * T, np.where(best == d3, 0.0, T)))
    det = wx * -vy - -vx * wy  # W × U
    ok = np.abs(det) > 1e-12
    safe = np.where(ok, det, 1.0)
    tau_in = (-dx * -vy + -vx * dy) / safe
    u_in = (-wx * dy + dx * wy) / safe
    inside = ok & (tau_in >= 0) & (tau_in <= T) & (np.abs(u_in) <= s)
    return np.where(inside, 0.0, best), ta + np.where(inside, tau_in, tau)


@dataclass(frozen=True)
class Motion:
    """The robot's planned motion: points (metres; cell centres along a path) and the times it is at them."""

    cells: tuple[Cell, ...]
    points: np.ndarray  # (n, 2)
    times: np.ndarray  # (n,) absolute times; a point repeated is the robot standing (turning)


def stopping(position, heading: float | None, speed: float, config: PlannerConfig) -> tuple[np.ndarray, float]:
    """Where a robot driving at ``speed`` (m/s along its driving ``heading``) comes to rest when it brakes at
    its acceleration, and how many seconds that takes (where it is and 0 when it stands)."""
    here = np.asarray(position, dtype=float)
    if speed <= 0.0 or heading is None or not math.isfinite(config.acceleration):
        return here, 0.0
    way = speed * speed / (2.0 * config.acceleration)
    return here + way * np.array([math.cos(heading), math.sin(heading)]), speed / config.acceleration


def drives_on(config: PlannerConfig, heading: float | None, speed: float, direction: float) -> bool:
    """Does a robot driving at ``speed`` along ``heading`` go on along ``direction`` without stopping (within
    the turn model's done angle)?"""
    return speed > 0.0 and heading is not None and config.turn.angle(heading, direction) <= config.turn.done


#: A robot under way rounds a bend up to this angle (pure pursuit turns its look-ahead round it, measured: a 45°
#: bend costs it the turn and the start, as from rest); a sharper one it brakes for first (measured: a 90° bend
#: costs the braking time more).
BRAKE_ABOVE = math.radians(60)


def start_delay(config: PlannerConfig, heading: float | None, direction: float, speed: float) -> tuple[float, bool]:
    """Seconds before a robot driving at ``speed`` along ``heading`` (0: standing) drives off along ``direction``
    at V_R, and whether it must brake to a stop first (then it rolls on: :func:`stopping`). Straight on (within the
    done angle): none; a bend up to BRAKE_ABOVE: the turn and the start from rest; a sharper one, or from
    standing: the same after braking."""
    if drives_on(config, heading, speed, direction):
        return 0.0, False
    angle = config.turn.angle(heading, direction) if heading is not None else 0.0
    lag = config.speed / (2.0 * config.acceleration) if math.isfinite(config.acceleration) else 0.0
    delay = config.turn.seconds(angle) + lag
    brake = speed > 0.0 and angle > BRAKE_ABOVE and math.isfinite(config.acceleration)
    return delay + (speed / config.acceleration if brake else 0.0), brake


def motion_along(points: np.ndarray, t0: float, grid: GridSpec, config: PlannerConfig, heading: float | None,
                 delay: float = 0.0, not_before: Sequence[float] | None = None, until: float | None = None,
                 speed: float = 0.0) -> Motion:
    """How the robot really drives a polyline from where it stands (points[0]): ``delay`` seconds
    standing, a turn from its driving ``heading`` toward the first leg and at every bend (the
    turn model of ``config``), the lag of accelerating from standstill after each, and V_R on
    the legs (3.2 [beyond]: the paper's robot moves one cell per step at V_R). A robot already
    driving at ``speed`` along its heading drives on when the first leg goes that way; else it
    first brakes to a stop (:func:`stopping`).

    A timed plan (:mod:`.safe_interval`) adds ``not_before``: per point, the earliest time the robot
    drives off from it at V_R (it stands there until then, and starts from rest), and ``until``: it
    stands at the last point until then."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    lag = config.speed / (2.0 * config.acceleration) if math.isfinite(config.acceleration) else 0.0
    out, times = [pts[0]], [t0]
    t = t0 + delay
    if delay > 0 and len(pts) > 1:
        out.append(pts[0])
        times.append(t)
    drive, moving = heading, speed  # its driving heading, and how fast it drives along it
    if speed > 0.0 and len(pts) > 1:
        _, brake = start_delay(config, heading, math.atan2(pts[1][1] - pts[0][1], pts[1][0] - pts[0][0]), speed)
        if brake:  # it brakes to a stop first, rolling on along its heading
            stop, seconds = stopping(pts[0], heading, speed, config)
            t += seconds
            out.append(stop)
            times.append(t)
            pts = np.vstack([stop[None, :], pts[1:]])
            moving = 0.0
    for k, (a, b) in enumerate(itertools.pairwise(pts)):
        leg = float(np.hypot(*(b - a)))
        if leg < 1e-9:
            continue
        direction = math.atan2(b[1] - a[1], b[0] - a[0])
        if drive is None:
            stand = lag if moving <= 0.0 else 0.0
        else:
            stand, _ = start_delay(config, drive, direction, moving)
        if not_before is not None and k < len(not_before) and not_before[k] > t + stand:
            stand = not_before[k] - t  # it waits, then starts from rest (the lag is in the wait)
        if stand > 0:
            t += stand
            out.append(a)
            times.append(t)
        t += leg / config.speed
        out.append(b)
        times.append(t)
        drive = direction  # the driving heading is the direction of travel, forwards or backwards
        moving = config.speed
    if until is not None and until > t:
        out.append(pts[-1])
        times.append(until)
    pts_out, times_out = _fine(np.asarray(out), np.asarray(times))
    return Motion(tuple(grid.cell_of(q) for q in pts_out), pts_out, times_out)


def _fine(points: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The motion cut into the pieces it is judged in: the timing window is taken at each piece's end, so a long
    piece would let it reach back past the present (see :func:`timing_window`). Pieces of at most RAMP_STEP
    seconds while the window still grows with the time ahead (the first TIMING_SLACK seconds), of at most
    WINDOW_STEP after."""
    if len(times) < 2:
        return points, times
    t0, ramp = times[0], times[0] + TIMING_SLACK
    cuts = np.concatenate([np.arange(t0, min(ramp, times[-1]), RAMP_STEP), np.arange(ramp, times[-1], WINDOW_STEP)])
    cuts = np.union1d(cuts[cuts > t0 + 1e-9], times)
    k = np.clip(np.searchsorted(times, cuts, side="right") - 1, 0, len(times) - 2)
    span = np.maximum(times[k + 1] - times[k], 1e-12)
    u = np.clip((cuts - times[k]) / span, 0.0, 1.0)
    return points[k] + u[:, None] * (points[k + 1] - points[k]), cuts


def path_motion(path: Sequence[Cell], t0: float, grid: GridSpec, speed: float, delay: float = 0.0) -> Motion:
    """The robot's times along a cell path from its first cell's centre: ``delay`` seconds standing
    (turning), then one step of δ (straight) or δ√2 (diagonal) at V_R (3.2), turning at once."""
    cells = np.array([(int(i), int(j)) for i, j in path]).reshape(-1, 2)
    return motion_along(grid.centers(cells), t0, grid, PlannerConfig(cell=grid.cell, speed=speed), None, delay)


def closest_approach(a: np.ndarray, b: np.ndarray, ta: np.ndarray, tb: np.ndarray,
                     mover: MovingObstacle) -> tuple[np.ndarray, np.ndarray]:
    """Per segment (a → b over [ta, tb]): the least robot–mover centre distance and its time (no timing window)."""
    p0 = np.asarray(mover.position, dtype=float)
    v = np.asarray(mover.velocity, dtype=float)
    return window_approach(a, b, ta, tb, p0, v, np.full(len(ta), mover.t), np.zeros(len(ta)))


def _margins(motion: Motion, movers: Sequence[MovingObstacle], robot_radius: float, safety_margin: float,
             caution: Caution | None = None):
    """(M, S), per mover and segment of the motion: the least distance to the mover's swept disc − its clearance
    (both at the segment's end; the allowances as ``caution`` keeps them, all by default), that distance, and
    the time of that approach."""
    caution = caution or NORMAL
    a, b = motion.points[:-1], motion.points[1:]
    ta, tb = motion.times[:-1], motion.times[1:]
    ahead = tb - motion.times[0]
    p, v, tm, radius = _mover_arrays(movers)
    dist, when = window_approach(a[None], b[None], ta[None], tb[None], p[:, None], v[:, None], tm[:, None],
                                 caution.scale * timing_window(ahead)[None])
    speed = np.hypot(v[:, 0], v[:, 1])[:, None]
    need = (robot_radius + radius[:, None] + safety_margin + caution.deviation * DEVIATION
            + caution.scale * speed * HEADING_DRIFT * ahead[None])
    return dist - need, dist, when


def _mover_arrays(movers: Sequence[MovingObstacle]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Positions (M, 2), velocities (M, 2), estimate times (M,) and radii (M,) of the movers."""
    p = np.array([m.position for m in movers], dtype=float).reshape(-1, 2)
    v = np.array([m.velocity for m in movers], dtype=float).reshape(-1, 2)
    return p, v, np.array([m.t for m in movers], dtype=float), np.array([m.radius for m in movers], dtype=float)


def _need(mover: MovingObstacle, config: PlannerConfig, caution: Caution, ahead: np.ndarray) -> np.ndarray:
    """The clearance a search asks of a mover ``ahead`` seconds from the decision, with ``caution``."""
    speed = math.hypot(*mover.velocity)
    return (config.robot_radius + mover.radius + config.safety_margin
            + caution.deviation * DEVIATION + caution.scale * speed * HEADING_DRIFT * ahead)


def _sweep(mover: MovingObstacle, times: np.ndarray, t0: float, window: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ends (K, 2) of the mover's swept disc's centre line at each time: where it is ``window`` seconds before
    and after."""
    p = np.asarray(mover.position, dtype=float)
    v = np.asarray(mover.velocity, dtype=float)
    centre = p + v * (times - mover.t)[:, None]
    return centre - v * window[:, None], centre + v * window[:, None]


def driving_unsafe(starts: np.ndarray, ends: np.ndarray, seconds: np.ndarray, times: np.ndarray,
                   movers: Sequence[MovingObstacle], config: PlannerConfig, t0: float, step: float,
                   caution: Caution = NORMAL) -> np.ndarray:
    """(E, K): a collision is predicted (3.2) on the straight drive e, starts[e] → ends[e] in seconds[e]
    (0: standing there), begun at lattice time times[k]; the timing window widened by half the lattice
    ``step`` (so the lattice covers the times between its points) and taken at the drive's end, the heading
    drift WINDOW_STEP later still (where a predicted motion's piece may end: the plan must pass
    :func:`predict`). Only the movers whose sweep over the times comes within reach are measured."""
    a = np.asarray(starts, dtype=float).reshape(-1, 2)
    b = np.asarray(ends, dtype=float).reshape(-1, 2)
    times = np.asarray(times, dtype=float)
    dur = np.asarray(seconds, dtype=float).reshape(-1)
    if not movers:
        return np.zeros((len(a), len(times)), dtype=bool)
    ahead = times[None, :] - t0 + dur[:, None]  # (E, K)
    window = caution.scale * timing_window(ahead) + step / 2.0
    lo_d, hi_d = np.minimum(a, b).min(axis=0), np.maximum(a, b).max(axis=0)
    p, v, tm, radius = _mover_arrays(movers)
    # the movers whose sweep over the times comes within reach of the drives at all
    w = float(window.max())
    span = (times[0] - tm - w, times[-1] + float(dur.max()) - tm + w)
    first, last = p + v * span[0][:, None], p + v * span[1][:, None]
    speed = np.hypot(v[:, 0], v[:, 1])
    reach = (config.robot_radius + radius + config.safety_margin + caution.deviation * DEVIATION
             + caution.scale * speed * HEADING_DRIFT * (float(ahead.max()) + WINDOW_STEP))
    near = np.flatnonzero(((np.maximum(first, last) + reach[:, None] >= lo_d) & (np.minimum(first, last) - reach[:, None] <= hi_d)).all(axis=1))
    if near.size == 0:
        return np.zeros((len(a), len(times)), dtype=bool)
    p, v, tm, radius, speed = p[near], v[near], tm[near], radius[near], speed[near]
    ta = np.broadcast_to(times[None, None, :], (near.size, len(a), len(times)))
    dist, _ = window_approach(a[None, :, None, :], b[None, :, None, :], ta, ta + dur[None, :, None], p[:, None, None, :],
                              v[:, None, None, :], tm[:, None, None], window[None])
    need = (config.robot_radius + radius[:, None, None] + config.safety_margin + caution.deviation * DEVIATION
            + caution.scale * speed[:, None, None] * HEADING_DRIFT * (ahead[None] + WINDOW_STEP))
    return (dist < need).any(axis=0)


def standing_unsafe(points: np.ndarray, times: np.ndarray, movers: Sequence[MovingObstacle], config: PlannerConfig,
                    t0: float, step: float, caution: Caution = NORMAL) -> np.ndarray:
    """(P, K): a collision is predicted (3.2) for the robot standing at point p at lattice time times[k]
    (the timing window widened by half the lattice ``step``): its distance to the mover's swept centre line
    then, for the points near that sweep only."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    times = np.asarray(times, dtype=float)
    out = np.zeros((len(pts), len(times)), dtype=bool)
    ahead = times - t0
    for m in movers:
        need = _need(m, config, caution, ahead + WINDOW_STEP)  # (K,)
        first, last = _sweep(m, times, t0, caution.scale * timing_window(ahead) + step / 2.0)
        reach = float(need.max())
        lo = np.minimum(first.min(axis=0), last.min(axis=0)) - reach
        hi = np.maximum(first.max(axis=0), last.max(axis=0)) + reach
        near = np.flatnonzero(((pts >= lo) & (pts <= hi)).all(axis=1))
        if near.size == 0:
            continue
        q = pts[near][:, None, :]  # (N, 1, 2)
        d = (last - first)[None, :, :]  # (1, K, 2)
        dd = np.maximum(np.einsum("...i,...i->...", d, d), 1e-18)
        u = np.clip(np.einsum("...i,...i->...", q - first[None], d) / dd, 0.0, 1.0)
        gap = np.hypot(*(q - first[None] - u[..., None] * d).transpose(2, 0, 1))
        out[near] |= gap < need[None, :]
    return out


def predict(motion: Motion, movers: Sequence[MovingObstacle], robot_radius: float,
            safety_margin: float, caution: Caution | None = None) -> tuple[PredictedCollision, ...]:
    """The first predicted collision with each mover along the motion (at most one per mover); with the
    allowances ``caution`` keeps (all of them by default)."""
    if len(motion.points) < 2 or not movers:
        return ()
    ta, tb = motion.times[:-1], motion.times[1:]
    margin, dist, when = _margins(motion, movers, robot_radius, safety_margin, caution)
    found = []
    for k in np.flatnonzero((margin < 0).any(axis=1)):
        s = int(np.argmax(margin[k] < 0))
        t = float(when[k, s])
        cell = motion.cells[s] if t - ta[s] <= tb[s] - t else motion.cells[s + 1]
        found.append(PredictedCollision(t=t, position=movers[k].position_at(t), cell=cell, distance=float(dist[k, s]),
                                        mover=int(k)))
    return tuple(sorted(found, key=lambda c: c.t))


def least_margin(motion: Motion, movers: Sequence[MovingObstacle], robot_radius: float, safety_margin: float) -> float:
    """The least predicted margin (distance − collision distance) over the motion and every mover; inf without movers."""
    if len(motion.points) < 2 or not movers:
        return math.inf
    return float(_margins(motion, movers, robot_radius, safety_margin)[0].min())


def route_is_safe(config: PlannerConfig, points: np.ndarray, t: float, heading: float | None,
                  movers: Sequence[MovingObstacle], grid: GridSpec, speed: float = 0.0) -> bool:
    """Whether the rest of a route, driven as the robot really drives it from where it stands
    (points[0], driving heading ``heading`` at ``speed``), is predicted collision-free (3.2)."""
    motion = motion_along(points, t, grid, config, heading, speed=speed)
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
    points, times = _fine(np.array([start, start, end, end], dtype=float), t0 + np.cumsum([0.0, delay, duration, dwell]))
    return least_margin(Motion(((0, 0),) * len(points), points, times), movers, robot_radius, safety_margin)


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
    points, times = _fine(np.array([here, here]), np.array([t, end]))
    stay = Motion((robot,) * len(points), points, times)
    best, best_margin = robot, least_margin(stay, movers, c.robot_radius, c.safety_margin)
    for cell in escape_options(c, static, origin, robot, here, heading):
        motion = motion_along(np.array([here, grid.center(cell)]), t, grid, c, heading, until=end)
        margin = least_margin(motion, movers, c.robot_radius, c.safety_margin)
        if margin > best_margin + 1e-9:
            best, best_margin = cell, margin
    return best, best_margin
