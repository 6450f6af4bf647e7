"""Pure pursuit for the differential drive: pose + planned polyline → (v, ω).

The look-ahead point is where a circle of radius L_d about the robot first
leaves the path polyline; the curvature that reaches it is κ = 2·sin(α)/L_d
with α the bearing of that point in the robot's frame (Coulter 1992). The
robot drives at V_R, slows as |α| grows and turns in place when |α| is large
(ALGORITHM.md, "Controller and physics"). numpy only.
"""

from __future__ import annotations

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
    turn_gain: float = 3.0  # ω = gain·α when turning in place
    arrive_slow_radius: float = 0.4  # metres: slow down toward the end of the path


def lookahead_point(path: np.ndarray, position, lookahead: float, capture: float = math.inf) -> tuple[np.ndarray, bool]:
    """The point of the polyline at distance L_d from the robot, ahead of its closest point.

    The look-ahead point does not pass the next vertex until the robot is
    within ``capture`` of it (``capture`` may be a function of the bend at that
    vertex, in radians), so the robot never cuts a corner of the cell path by
    more than that: the cells beside a bend may be obstacles. Returns the point
    and whether it is the path's end.
    """
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    p = np.asarray(position, dtype=float)
    if len(path) == 1:
        return path[0], True
    a, b = path[:-1], path[1:]
    ab = b - a
    seg_len2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18)
    u = np.clip(np.einsum("ij,ij->i", p - a, ab) / seg_len2, 0.0, 1.0)
    closest = a + u[:, None] * ab
    k0 = int(np.argmin(np.hypot(*(closest - p).T)))
    for k in range(k0, len(ab)):
        start_u = u[k0] if k == k0 else 0.0
        d, f = ab[k], a[k] - p
        qa, qb, qc = d @ d, 2 * (f @ d), f @ f - lookahead**2
        disc = qb * qb - 4 * qa * qc
        if qa > 0 and disc >= 0:
            t = (-qb + math.sqrt(disc)) / (2 * qa)  # where the segment leaves the circle
            if start_u - 1e-12 <= t <= 1.0:
                return a[k] + t * d, False
        if k + 1 < len(ab):  # the circle holds the vertex b[k]: may the carrot round it yet?
            bend = abs(wrap_angle(math.atan2(ab[k + 1][1], ab[k + 1][0]) - math.atan2(d[1], d[0])))
            radius = capture(bend) if callable(capture) else capture
            if np.hypot(*(b[k] - p)) > radius:
                return b[k].copy(), False
    return path[-1], True


def corner_capture(bend: float) -> float:
    """How near a vertex the robot must come before the carrot rounds it: 15 cm for gentle bends, 5 cm for sharp."""
    return 0.15 if bend <= math.radians(50) else 0.05


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def pure_pursuit(pose, path: np.ndarray, cfg: PurePursuitConfig, turning: bool = False) -> tuple[float, float, bool]:
    """(v, ω, turning) that steer the robot at ``pose`` = (x, y, yaw) along ``path`` ((N, 2) metres).

    ``turning`` is the controller's one bit of state: whether it is turning in
    place; pass back what the previous call returned.
    """
    x, y, yaw = pose
    target, at_end = lookahead_point(path, (x, y), cfg.lookahead, corner_capture)
    dx, dy = target[0] - x, target[1] - y
    dist = math.hypot(dx, dy)
    if dist < 1e-6:
        return 0.0, 0.0, False
    alpha = wrap_angle(math.atan2(dy, dx) - yaw)
    turning = abs(alpha) >= (cfg.turn_done_angle if turning else cfg.turn_in_place_angle)
    if turning:
        return 0.0, float(np.clip(cfg.turn_gain * alpha, -cfg.max_yaw_rate, cfg.max_yaw_rate)), True
    v = cfg.speed
    if abs(alpha) > cfg.slow_angle:  # linearly down to 30 % at the turn-in-place angle
        v *= 1.0 - 0.7 * (abs(alpha) - cfg.slow_angle) / (cfg.turn_in_place_angle - cfg.slow_angle)
    if at_end:
        v = min(v, cfg.speed * max(0.25, dist / cfg.arrive_slow_radius))
    ld = max(dist, 1e-3)
    kappa = 2.0 * math.sin(alpha) / ld
    omega = kappa * v
    if abs(omega) > cfg.max_yaw_rate:  # keep the curvature, lower the speed
        v *= cfg.max_yaw_rate / abs(omega)
        omega = math.copysign(cfg.max_yaw_rate, omega)
    return v, omega, False
