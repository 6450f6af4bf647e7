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
    slow_angle: float = math.radians(20)  # above this heading error the speed falls off ...
    turn_in_place_angle: float = math.radians(55)  # ... and above this the robot turns on the spot
    max_yaw_rate: float = 2.0  # rad/s
    turn_gain: float = 3.0  # ω = gain·α when turning in place
    arrive_slow_radius: float = 0.4  # metres: slow down toward the end of the path


def lookahead_point(path: np.ndarray, position, lookahead: float) -> tuple[np.ndarray, bool]:
    """The first point of the polyline at distance L_d from the robot beyond its closest point.

    Returns the point and whether it is the path's end (the circle contains the rest of the path).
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
    # Walk forward from the closest point to the first crossing of the circle.
    for k in range(k0, len(ab)):
        start_u = u[k0] if k == k0 else 0.0
        d = ab[k]
        f = a[k] - p
        qa, qb, qc = d @ d, 2 * (f @ d), f @ f - lookahead**2
        disc = qb * qb - 4 * qa * qc
        if qa > 0 and disc >= 0:
            t = (-qb + math.sqrt(disc)) / (2 * qa)  # the exit of the circle along the segment
            if start_u - 1e-12 <= t <= 1.0:
                return a[k] + t * d, False
    return path[-1], True


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def pure_pursuit(pose, path: np.ndarray, cfg: PurePursuitConfig) -> tuple[float, float]:
    """(v, ω) that steer the robot at ``pose`` = (x, y, yaw) along ``path`` ((N, 2) metres)."""
    x, y, yaw = pose
    target, at_end = lookahead_point(path, (x, y), cfg.lookahead)
    dx, dy = target[0] - x, target[1] - y
    dist = math.hypot(dx, dy)
    if dist < 1e-6:
        return 0.0, 0.0
    alpha = wrap_angle(math.atan2(dy, dx) - yaw)
    if abs(alpha) >= cfg.turn_in_place_angle:
        return 0.0, float(np.clip(cfg.turn_gain * alpha, -cfg.max_yaw_rate, cfg.max_yaw_rate))
    v = cfg.speed
    if abs(alpha) > cfg.slow_angle:
        v *= max(0.2, math.cos(abs(alpha) - cfg.slow_angle) ** 2 * (cfg.turn_in_place_angle - abs(alpha)) / (cfg.turn_in_place_angle - cfg.slow_angle))
    if at_end:
        v = min(v, cfg.speed * max(0.25, dist / cfg.arrive_slow_radius))
    ld = max(dist, 1e-3)
    kappa = 2.0 * math.sin(alpha) / ld
    omega = kappa * v
    if abs(omega) > cfg.max_yaw_rate:  # keep the curvature, lower the speed
        v *= cfg.max_yaw_rate / abs(omega)
        omega = math.copysign(cfg.max_yaw_rate, omega)
    return v, omega
