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

``regulate`` turns on Nav2's regulated pure pursuit (Macenski et al., "Regulated
Pure Pursuit for Robot Path Tracking", 2023; nav2_regulated_pure_pursuit_controller)
for a robot that drives fast: the look-ahead grows with speed
(:func:`lookahead_distance`), the speed falls on tight curvature
(:func:`curvature_speed`) and near known obstacles (:func:`proximity_speed`,
from the clearance the loop measures on its map), and the command changes no
faster than the robot's acceleration limits allow (:func:`limit_acceleration`,
as Nav2's velocity smoother with scaled velocities). Off (the default), the
controller is exactly the fixed-look-ahead one above.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from . import collision_check as cc

#: Cruise speeds above this (m/s) get regulated pure pursuit by default (PurePursuitConfig.for_robot): at the
#: disc's 0.5 m/s the fixed 0.3 m look-ahead tracks the cell path within centimetres; at 2 m/s it overshoots
#: every bend (tests/test_pure_pursuit.py), and the robot's braking distance is no longer negligible.
REGULATE_ABOVE = 1.0
#: m/s: the plain controller's turn law (max_yaw_rate, turn_gain) is the disc's at this cruise speed; a faster
#: plain robot turns as much faster (for_robot), so a mover as fast as the robot is not met while it turns.
TURN_SCALE_FROM = 0.5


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
    # Regulated pure pursuit (Nav2's parameter names and defaults in the comments); used only when ``regulate``.
    regulate: bool = False
    lookahead_time: float = 1.5  # s: L_d = |v|·lookahead_time (lookahead_time) ...
    min_lookahead: float = 0.3  # ... clamped to [min_lookahead_dist, max_lookahead_dist]
    max_lookahead: float = 0.9
    curvature_lookahead: float = 0.6  # m: the curvature that regulates the speed is the one toward the path point this far
    #   ahead, so the robot slows before a bend, not in it (use_fixed_curvature_lookahead, curvature_lookahead_dist)
    min_turn_radius: float = 0.9  # m: below this path radius the speed falls with it (regulated_linear_scaling_min_radius)
    min_regulated_speed: float = 0.25  # m/s: the regulated speed's floor (regulated_linear_scaling_min_speed)
    slow_distance: float = 0.6  # m: nearer a known obstacle than this the speed falls with the distance (cost_scaling_dist,
    #   which Nav2 measures from the base: for_robot takes the footprint's inscribed radius off, as ours is from the footprint)
    slow_gain: float = 1.0  # (cost_scaling_gain)
    max_acceleration: float = math.inf  # m/s², from the robot model
    max_yaw_acceleration: float = math.inf  # rad/s², from the robot model
    control_period: float = 1.0 / 60.0  # s between calls: what the acceleration limits allow per call

    @classmethod
    def for_robot(cls, model, speed: float, regulate: bool | None = None, **overrides) -> PurePursuitConfig:
        """The controller of a robot model (robot_model.RobotModel) at cruise speed ``speed`` (at most its maximum).

        ``regulate`` None: regulated above REGULATE_ABOVE m/s (a fast robot) or for a footprint that is not a disc
        (its footprint checks, collision_check.py), plain for a disc up to that speed. Plain: the
        fixed-look-ahead controller; above the 0.5 m/s its turn law was made for (2 rad/s, gain 4/s) it turns
        as much faster as it drives (TURN_SCALE_FROM: the same turn per metre it could drive), its yaw rate
        capped by the model's. Regulated: the yaw rate
        that turns the robot on the spot with its wheels at the cruise speed, 2·speed / track, the model's
        acceleration limits, and the proximity constraint's distance from the footprint.
        """
        if speed > model.max_speed + 1e-9:
            raise ValueError(f"speed {speed:g} m/s exceeds the robot model's maximum of {model.max_speed:g} m/s")
        if regulate is None:
            regulate = speed > REGULATE_ABOVE or model.outline.kind != "disc"
        base = cls()
        if not regulate:
            scale = max(1.0, speed / TURN_SCALE_FROM)
            fields = {"speed": speed, "max_yaw_rate": min(scale * base.max_yaw_rate, model.max_yaw_rate),
                      "turn_gain": scale * base.turn_gain}
        else:
            fields = {"speed": speed, "regulate": True, "max_yaw_rate": min(2.0 * speed / model.track_width, model.max_yaw_rate),
                      "max_acceleration": model.max_acceleration, "max_yaw_acceleration": model.max_yaw_acceleration,
                      "slow_distance": max(base.slow_distance - model.inscribed_radius, 0.0)}
        return cls(**{**fields, **overrides})


@dataclass(frozen=True)
class ControllerState:
    """The controller's memory between calls: turning on the spot, driving backwards, and (regulated) the last command."""

    turning: bool = False
    reverse: bool = False
    v: float = 0.0  # the last command (regulated only: the acceleration limits start from it)
    omega: float = 0.0
    turn_way: int = 0  # regulated, with a known map: the way (+1 / −1) a turn on the spot under way goes; 0 the shorter


# --------------------------------------------------------------------------- regulation (Nav2 RPP heuristics)


def lookahead_distance(speed: float, cfg: PurePursuitConfig) -> float:
    """L_d: the fixed ``lookahead``, or (regulated) |v|·lookahead_time clamped to [min_lookahead, max_lookahead]."""
    if not cfg.regulate:
        return cfg.lookahead
    return min(max(abs(speed) * cfg.lookahead_time, cfg.min_lookahead), cfg.max_lookahead)


def curvature_speed(v: float, curvature: float, min_radius: float) -> float:
    """Nav2's curvature constraint: on a path radius r = 1/|κ| below ``min_radius``, v·r / min_radius."""
    radius = math.inf if curvature == 0 else abs(1.0 / curvature)
    return v * radius / min_radius if radius < min_radius else v


def proximity_speed(v: float, clearance: float, slow_distance: float, gain: float = 1.0) -> float:
    """Nav2's cost constraint, on the distance itself: nearer than ``slow_distance`` to the closest known
    obstacle, v·gain·clearance / slow_distance (Nav2 recovers that distance from the inflation cost)."""
    if clearance < slow_distance:
        return v * gain * max(clearance, 0.0) / slow_distance
    return v


def stopping_speed(distance: float, max_acc: float, end_speed: float = 0.0) -> float:
    """The highest speed from which the robot can still slow to ``end_speed`` within ``distance``: √(v_end² + 2·a·d)."""
    return math.sqrt(end_speed * end_speed + 2.0 * max_acc * max(distance, 0.0))


def distance_to_stop(path, position) -> float:
    """How far along the path, from the robot's closest point, lies the first place it must stop: a vertex that
    bends by more than SHARP_BEND (it turns there on the spot) or the path's end."""
    pts = [(float(q[0]), float(q[1])) for q in path]
    if len(pts) < 2:
        return math.dist(pts[0], (float(position[0]), float(position[1])))
    k0, segs = closest_segment(pts, position)
    _, _, dx, dy, u = segs[k0]
    ahead = (1.0 - u) * math.hypot(dx, dy)
    heading = math.atan2(dy, dx) if dx or dy else None
    for _, _, dx, dy, _ in segs[k0 + 1:]:
        if not (dx or dy):
            continue
        if heading is not None and abs(wrap_angle(math.atan2(dy, dx) - heading)) > SHARP_BEND:
            return ahead
        heading = math.atan2(dy, dx)
        ahead += math.hypot(dx, dy)
    return ahead


def regulated_speed(v: float, curvature: float, clearance: float, cfg: PurePursuitConfig) -> float:
    """The speed after both constraints, as Nav2 applies them: the lower of the two, at least
    ``min_regulated_speed``, at most ``v``."""
    slowed = min(curvature_speed(v, curvature, cfg.min_turn_radius), proximity_speed(v, clearance, cfg.slow_distance, cfg.slow_gain))
    return min(max(slowed, cfg.min_regulated_speed), v)


def limit_acceleration(v: float, omega: float, v_prev: float, omega_prev: float, max_acc: float, max_yaw_acc: float,
                       dt: float) -> tuple[float, float]:
    """The command (v, ω) moved from the previous one by no more than the acceleration limits allow in ``dt``.

    As Nav2's velocity smoother with scaled velocities: the command is first scaled by the factor η that
    brings its most limited component within reach (so ω/v, the curvature, is kept), then each component
    is clamped (in case η pushed another out of its own reach).
    """
    eta = 1.0
    for cmd, prev, acc in ((v, v_prev, max_acc), (omega, omega_prev, max_yaw_acc)):
        step = acc * dt
        if abs(cmd - prev) > step and cmd != 0.0:
            reachable = prev + math.copysign(step, cmd - prev)
            ratio = reachable / cmd
            if 0.0 < ratio and abs(1.0 - ratio) > abs(1.0 - eta):
                eta = ratio
    out = []
    for cmd, prev, acc in ((v * eta, v_prev, max_acc), (omega * eta, omega_prev, max_yaw_acc)):
        step = acc * dt
        out.append(min(max(cmd, prev - step), prev + step))
    return out[0], out[1]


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
    pts = _points(path)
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


def _points(path) -> list[tuple[float, float]]:
    """The polyline's points as Python floats (an array's at C speed)."""
    if isinstance(path, np.ndarray) and path.dtype == np.float64:
        return list(map(tuple, path[:, :2].tolist()))
    return [(float(q[0]), float(q[1])) for q in path]


def closest_segment(path, position) -> tuple[int, list[tuple[float, float, float, float, float]]]:
    """The index of the polyline segment nearest to the point, and every segment as
    (ax, ay, dx, dy, u): its start, its direction vector, and where along it (0..1) the point projects."""
    px, py = float(position[0]), float(position[1])
    pts = _points(path)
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


SHARP_BEND = math.radians(50)  # a sharper bend is rounded late (corner_capture), so the robot turns there on the spot


def corner_capture(bend: float) -> float:
    """How near a vertex the robot must come before the carrot rounds it: 15 cm for gentle bends, 5 cm for sharp."""
    return 0.15 if bend <= SHARP_BEND else 0.05


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def pure_pursuit(pose, path: np.ndarray, cfg: PurePursuitConfig, state: ControllerState = ControllerState(),
                 clearance: float = math.inf, known=None) -> tuple[float, float, ControllerState]:
    """(v, ω, state) that steer the robot at ``pose`` = (x, y, yaw) along ``path`` ((N, 2) metres).

    ``state`` is what the previous call returned (turning in place; reversing; the last command).
    v < 0 drives backwards; α is then measured from the robot's rear. Regulated only: ``clearance``, the
    distance from the robot's footprint to the nearest obstacle it knows of (when ``known`` is not given);
    ``known``, the robot's map (control/collision_check.KnownMap), for the footprint checks and the clearance.
    """
    if cfg.regulate:
        return _regulated(pose, path, cfg, state, clearance, known)
    return _pursue(pose, path, cfg, state, cfg.lookahead)[:3]


def face(pose, heading: float, cfg: PurePursuitConfig, state: ControllerState = ControllerState()
         ) -> tuple[float, ControllerState]:
    """(ω, state) that turn the robot on the spot to drive off along ``heading`` (radians): forwards, or backwards
    when that turns less by the reverse hysteresis, by the turn law (gain, rate limit, done angle)."""
    target = (pose[0] + math.cos(heading), pose[1] + math.sin(heading))
    alpha, reverse = heading_error(pose, target, cfg, state.reverse)
    if abs(alpha) < cfg.turn_done_angle:
        return 0.0, ControllerState(False, reverse, 0.0, 0.0)
    return float(np.clip(cfg.turn_gain * alpha, -cfg.max_yaw_rate, cfg.max_yaw_rate)), ControllerState(True, reverse, 0.0, 0.0)


def _regulated(pose, path, cfg: PurePursuitConfig, state: ControllerState, clearance: float, known
               ) -> tuple[float, float, ControllerState]:
    """Regulated pure pursuit: the look-ahead from the last speed, both speed constraints, the footprint checks
    on the known map (collision_check), the acceleration limits."""
    if known is not None:
        clearance = cc.clearance(known, pose, cfg.slow_distance)
    v, omega, nxt, alpha = _pursue(pose, path, cfg, state, lookahead_distance(state.v, cfg), clearance)
    way = 0
    if known is not None:
        v, omega, way = _checked(pose, v, omega, nxt, alpha, state, cfg, known)
    v, omega = limit_acceleration(v, omega, state.v, state.omega, cfg.max_acceleration, cfg.max_yaw_acceleration, cfg.control_period)
    return v, omega, ControllerState(nxt.turning, nxt.reverse, v, omega, way)


def _checked(pose, v: float, omega: float, nxt: ControllerState, alpha: float, state: ControllerState, cfg: PurePursuitConfig,
             known) -> tuple[float, float, int]:
    """The command after the footprint checks (collision_check), and the way a turn on the spot goes.

    Driving: no faster than it can stop in what is free along its arc. Turning on the spot: once it has
    braked (straight) to collision_check.CREEP or below (what it rolls on from there is within the turn check's
    margin, TURN_SLACK), the way that sweeps no known occupied cell, the shorter first (a turn under way keeps
    its way); neither: a straight move of up to 0.3 m first, at CREEP, the shortest that frees one; none: stand."""
    if not nxt.turning:
        speed = cc.safe_speed(known, pose, v, omega, cfg.max_acceleration, cfg.control_period)
        if abs(v) > speed:
            omega, v = omega * speed / abs(v), math.copysign(speed, v)
        return v, omega, 0
    creep = min(cc.CREEP, cfg.speed)
    if abs(state.v) > creep + 1e-9:
        return 0.0, 0.0, state.turn_way  # brake straight first: a turn while it still rolls sweeps more than either
    way = cc.turn_direction(known, pose, alpha, prefer=state.turn_way if state.turning else 0)
    if way:
        left = abs(alpha) if way == (1 if alpha > 0 else -1) else 2.0 * math.pi - abs(alpha)  # the angle still to turn
        return 0.0, way * min(cfg.turn_gain * left, cfg.max_yaw_rate), way
    shift = cc.turn_shift(known, pose, alpha)
    if shift is None:
        return 0.0, 0.0, 0
    return math.copysign(creep, shift), 0.0, 0


def _pursue(pose, path, cfg: PurePursuitConfig, state: ControllerState, lookahead: float, clearance: float = math.inf
            ) -> tuple[float, float, ControllerState, float]:
    """(v, ω, state, α): the plain controller's command (with ``cfg.regulate`` its speed constraints), α the
    heading error to the look-ahead point."""
    x, y, _ = pose
    target, at_end = lookahead_point(path, (x, y), lookahead, corner_capture)
    dist = math.hypot(target[0] - x, target[1] - y)
    if dist < 1e-6:
        return 0.0, 0.0, ControllerState(False, state.reverse), 0.0
    alpha, reverse = heading_error(pose, target, cfg, state.reverse)
    turning = abs(alpha) >= (cfg.turn_done_angle if state.turning else cfg.turn_in_place_angle)
    if turning:
        omega = float(np.clip(cfg.turn_gain * alpha, -cfg.max_yaw_rate, cfg.max_yaw_rate))
        return 0.0, omega, ControllerState(True, reverse), alpha
    v = cfg.speed
    if abs(alpha) > cfg.slow_angle:  # linearly down to 30 % at the turn-in-place angle
        v *= 1.0 - 0.7 * (abs(alpha) - cfg.slow_angle) / (cfg.turn_in_place_angle - cfg.slow_angle)
    if at_end:
        v = min(v, cfg.speed * max(0.25, dist / cfg.arrive_slow_radius))
    ld = max(dist, 1e-3)
    kappa = 2.0 * math.sin(alpha) / ld
    if cfg.regulate:
        ahead, _ = lookahead_point(path, (x, y), cfg.curvature_lookahead)  # rounds every bend: the curvature to come
        bend = heading_error(pose, ahead, cfg, reverse)[0] if math.dist(ahead, (x, y)) > 1e-6 else 0.0
        kappa_ahead = 2.0 * math.sin(bend) / max(math.dist(ahead, (x, y)), 1e-3)
        v = min(v, regulated_speed(cfg.speed, kappa_ahead, clearance, cfg),
                stopping_speed(distance_to_stop(path, (x, y)), cfg.max_acceleration))
    omega = kappa * v  # the yaw rate that bends the driving direction toward the target, either way round
    if abs(omega) > cfg.max_yaw_rate:  # keep the curvature, lower the speed
        v *= cfg.max_yaw_rate / abs(omega)
        omega = math.copysign(cfg.max_yaw_rate, omega)
    return (-v if reverse else v), omega, ControllerState(False, reverse), alpha
