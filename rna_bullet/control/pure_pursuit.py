"""Pure pursuit for the differential drive: pose + planned polyline → (v, ω).

The look-ahead point is where a circle of radius L_d about the robot first
leaves the path polyline; the curvature that reaches it is κ = 2·sin(α)/L_d
with α the bearing of that point in the robot's frame (Coulter 1992). The
robot drives at V_R, slows as |α| grows and turns in place when |α| is large
(docs/algorithm.md, "Controller and physics"). A differential drive drives as well
backwards as forwards: when the path lies behind, the robot reverses along it
rather than turning round (as Nav2's regulated pure pursuit may), which halves
the worst turn in place and keeps it from dawdling on the spot when a moving
obstacle makes it step back. numpy only.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PurePursuitConfig:
    speed: float = 0.5  # V_R, m/s
    lookahead: float = 0.3  # L_d, metres: below δ so the robot hugs the cell path
    slow_angle: float = math.radians(10)  # above this heading error the speed falls off ...
    turn_in_place_angle: float = math.radians(30)  # ... above this the robot turns on the spot ...
    turn_done_angle: float = math.radians(6)  # ... until the heading error is below this (hysteresis)
    max_yaw_rate: float = 2.0  # rad/s
    turn_gain: float = 4.0  # ω = gain·α when turning in place
    arrive_slow_radius: float = 0.4  # metres: slow down toward the end of the path
    allow_reverse: bool = True  # drive backwards when the path lies behind
    reverse_hysteresis: float = math.radians(30)  # change direction only for this much less heading error


@dataclass(frozen=True)
class ControllerState:
    """The controller's memory between calls: turning on the spot, and driving backwards."""

    turning: bool = False
    reverse: bool = False


def heading_error(pose, target, cfg: PurePursuitConfig, reverse: bool) -> tuple[float, bool]:
    """The bearing α of the target from the robot's driving direction, and whether that is backwards.

    The direction changes only when the other one is better by ``reverse_hysteresis``.
    """
    forward = wrap_angle(math.atan2(target[1] - pose[1], target[0] - pose[0]) - pose[2])
    backward = wrap_angle(forward + math.pi)
    if cfg.allow_reverse:
        if reverse and abs(forward) < abs(backward) - cfg.reverse_hysteresis:
            reverse = False
        elif not reverse and abs(backward) < abs(forward) - cfg.reverse_hysteresis:
            reverse = True
    else:
        reverse = False
    return (backward if reverse else forward), reverse


def lookahead_point(path, position, lookahead: float, capture=math.inf) -> tuple[tuple[float, float], bool]:
    """The point of the polyline at distance L_d from the robot, ahead of its closest point.

    The look-ahead point does not pass the next vertex until the robot is
    within ``capture`` of it (``capture`` may be a function of the bend at that
    vertex, in radians), so the robot never cuts a corner of the cell path by
    more than that: the cells beside a bend may be obstacles. Returns the point
    and whether it is the path's end. Plain Python: the routes are a few cells
    long and this runs at the control rate.
    """
    pts = [(float(q[0]), float(q[1])) for q in path]
    px, py = float(position[0]), float(position[1])
    if len(pts) == 1:
        return pts[0], True
    k0, segs = closest_segment(pts, (px, py))
    for k in range(k0, len(segs)):
        ax, ay, dx, dy, u = segs[k]
        start_u = u if k == k0 else 0.0
        fx, fy = ax - px, ay - py
        qa, qb, qc = dx * dx + dy * dy, 2 * (fx * dx + fy * dy), fx * fx + fy * fy - lookahead**2
        disc = qb * qb - 4 * qa * qc
        if qa > 0 and disc >= 0:
            t = (-qb + math.sqrt(disc)) / (2 * qa)  # where the segment leaves the circle
            if start_u - 1e-12 <= t <= 1.0:
                return (ax + t * dx, ay + t * dy), False
        if k + 1 < len(segs):  # the circle holds the vertex ahead: may the carrot round it yet?
            bend = abs(wrap_angle(math.atan2(segs[k + 1][3], segs[k + 1][2]) - math.atan2(dy, dx)))
            radius = capture(bend) if callable(capture) else capture
            vx, vy = ax + dx, ay + dy
            if math.hypot(vx - px, vy - py) > radius:
                return (vx, vy), False
    return pts[-1], True


def closest_segment(path, position) -> tuple[int, list[tuple[float, float, float, float, float]]]:
    """The index of the polyline segment nearest to the point, and every segment as
    (ax, ay, dx, dy, u): its start, its direction vector, and where along it (0..1) the point projects."""
    px, py = float(position[0]), float(position[1])
    pts = [(float(q[0]), float(q[1])) for q in path]
    segs = []
    k0, best = 0, math.inf
    for k, ((ax, ay), (bx, by)) in enumerate(itertools.pairwise(pts)):
        dx, dy = bx - ax, by - ay
        u = min(max(((px - ax) * dx + (py - ay) * dy) / max(dx * dx + dy * dy, 1e-18), 0.0), 1.0)
        d = math.hypot(ax + u * dx - px, ay + u * dy - py)
        segs.append((ax, ay, dx, dy, u))
        if d < best:
            k0, best = k, d
    return k0, segs


def corner_capture(bend: float) -> float:
    """How near a vertex the robot must come before the carrot rounds it: 15 cm for gentle bends, 5 cm for sharp."""
    return 0.15 if bend <= math.radians(50) else 0.05


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def pure_pursuit(pose, path: np.ndarray, cfg: PurePursuitConfig, state: ControllerState = ControllerState()
                 ) -> tuple[float, float, ControllerState]:
    """(v, ω, state) that steer the robot at ``pose`` = (x, y, yaw) along ``path`` ((N, 2) metres).

    ``state`` is what the previous call returned (turning in place; reversing).
    v < 0 drives backwards; α is then measured from the robot's rear.
    """
    x, y, _ = pose
    target, at_end = lookahead_point(path, (x, y), cfg.lookahead, corner_capture)
    dist = math.hypot(target[0] - x, target[1] - y)
    if dist < 1e-6:
        return 0.0, 0.0, ControllerState(False, state.reverse)
    alpha, reverse = heading_error(pose, target, cfg, state.reverse)
    turning = abs(alpha) >= (cfg.turn_done_angle if state.turning else cfg.turn_in_place_angle)
    if turning:
        omega = float(np.clip(cfg.turn_gain * alpha, -cfg.max_yaw_rate, cfg.max_yaw_rate))
        return 0.0, omega, ControllerState(True, reverse)
    v = cfg.speed
    if abs(alpha) > cfg.slow_angle:  # linearly down to 30 % at the turn-in-place angle
        v *= 1.0 - 0.7 * (abs(alpha) - cfg.slow_angle) / (cfg.turn_in_place_angle - cfg.slow_angle)
    if at_end:
        v = min(v, cfg.speed * max(0.25, dist / cfg.arrive_slow_radius))
    ld = max(dist, 1e-3)
    kappa = 2.0 * math.sin(alpha) / ld
    omega = kappa * v  # the yaw rate that bends the driving direction toward the target, either way round
    if abs(omega) > cfg.max_yaw_rate:  # keep the curvature, lower the speed
        v *= cfg.max_yaw_rate / abs(omega)
        omega = math.copysign(cfg.max_yaw_rate, omega)
    return (-v if reverse else v), omega, ControllerState(False, reverse)
