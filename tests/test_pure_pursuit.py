"""Pure pursuit: the look-ahead point, the curvature law and the turn-in-place rule, on tables of cases."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from rna_bullet.control.pure_pursuit import (
    ControllerState,
    PurePursuitConfig,
    curvature_speed,
    distance_to_stop,
    limit_acceleration,
    lookahead_distance,
    lookahead_point,
    proximity_speed,
    pure_pursuit,
    regulated_speed,
    stopping_speed,
)
from rna_bullet.robot_model import load_model

CFG = PurePursuitConfig(speed=0.5, lookahead=0.3)
FORWARD_ONLY = PurePursuitConfig(speed=0.5, lookahead=0.3, allow_reverse=False)


def test_lookahead_point_lies_on_the_path_at_distance_ld():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    for pos in [(0.1, 0.05), (0.5, -0.02), (0.95, 0.1), (1.02, 0.4)]:
        pt, at_end = lookahead_point(path, pos, 0.3)
        assert not at_end
        assert math.dist(pt, pos) == pytest.approx(0.3, abs=1e-9)
        on_first = abs(pt[1]) < 1e-9 and 0 <= pt[0] <= 1
        on_second = abs(pt[0] - 1) < 1e-9 and 0 <= pt[1] <= 1
        assert on_first or on_second


def test_lookahead_point_is_ahead_of_the_closest_point_not_behind():
    path = np.array([[0.0, 0.0], [2.0, 0.0]])
    pt, _ = lookahead_point(path, (1.0, 0.1), 0.3)
    assert pt[0] > 1.0


def test_lookahead_is_the_path_end_when_the_end_is_within_ld():
    path = np.array([[0.0, 0.0], [0.2, 0.0]])
    pt, at_end = lookahead_point(path, (0.1, 0.0), 0.3)
    assert at_end and tuple(pt) == (0.2, 0.0)


@pytest.mark.parametrize("alpha_deg", [-9.0, -5.0, 0.0, 5.0, 9.5])
def test_curvature_is_two_sin_alpha_over_ld(alpha_deg):
    # A target straight ahead at distance L_d rotated by alpha: ω/v must equal 2·sin(α)/L_d.
    alpha = math.radians(alpha_deg)
    path = np.array([[0.0, 0.0], [2.0 * math.cos(alpha), 2.0 * math.sin(alpha)]])
    v, omega, _ = pure_pursuit((0.0, 0.0, 0.0), path, CFG)
    assert v == pytest.approx(0.5)
    assert omega / v == pytest.approx(2 * math.sin(alpha) / 0.3, rel=1e-6, abs=1e-9)


def test_large_heading_error_turns_in_place_toward_the_path():
    path = np.array([[0.0, 0.0], [0.0, 2.0]])  # the path goes up (+y), the robot faces −x
    v, omega, state = pure_pursuit((0.0, 0.0, math.pi * 0.9), path, FORWARD_ONLY)
    assert v == 0.0 and omega < 0 and state.turning  # turning clockwise from 0.9π toward π/2
    v, omega, state = pure_pursuit((0.0, 0.0, 0.0), path, CFG)
    assert v == 0.0 and omega > 0 and state.turning


def test_turning_in_place_continues_below_the_start_angle_until_nearly_aligned():
    a = math.radians(20)  # between the done angle (6°) and the start angle (30°)
    path = np.array([[0.0, 0.0], [2 * math.cos(a), 2 * math.sin(a)]])
    v, _, state = pure_pursuit((0.0, 0.0, 0.0), path, CFG, ControllerState(turning=True))
    assert v == 0.0 and state.turning
    v, _, state = pure_pursuit((0.0, 0.0, 0.0), path, CFG, ControllerState(turning=False))
    assert v > 0 and not state.turning


def test_a_path_behind_is_driven_in_reverse_and_its_curvature_law_holds_backwards():
    a = math.radians(8)  # the path leaves behind the robot, 8° off its tail
    path = np.array([[0.0, 0.0], [-2 * math.cos(a), 2 * math.sin(a)]])
    v, omega, state = pure_pursuit((0.0, 0.0, 0.0), path, CFG)
    assert state.reverse and v == pytest.approx(-0.5)
    # seen from the tail the target lies 8° to the right (clockwise): the tail must swing that way
    assert omega / abs(v) == pytest.approx(2 * math.sin(-a) / 0.3, rel=1e-6)
    v, _, state = pure_pursuit((0.0, 0.0, 0.0), path, FORWARD_ONLY)
    assert v == 0.0 and state.turning and not state.reverse


def test_driving_direction_changes_only_past_the_hysteresis():
    sideways = np.array([[0.0, 0.0], [0.0, 2.0]])  # 90° either way
    _, _, state = pure_pursuit((0.0, 0.0, 0.0), sideways, CFG, ControllerState(reverse=True))
    assert state.reverse
    _, _, state = pure_pursuit((0.0, 0.0, 0.0), sideways, CFG, ControllerState(reverse=False))
    assert not state.reverse


def test_speed_falls_as_heading_error_grows():
    speeds = []
    for deg in (0, 10, 15, 20, 25, 29):
        a = math.radians(deg)
        path = np.array([[0.0, 0.0], [2 * math.cos(a), 2 * math.sin(a)]])
        speeds.append(pure_pursuit((0.0, 0.0, 0.0), path, CFG)[0])
    assert speeds[0] == pytest.approx(0.5)
    assert all(a > b for a, b in itertools.pairwise(speeds[1:])) and speeds[-1] < 0.2


def segment_distance(p, a, b) -> float:
    p, a, b = np.asarray(p), np.asarray(a), np.asarray(b)
    u = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + u * (b - a))))


def test_simulated_unicycle_follows_an_l_shaped_path_closely():
    path = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]])
    x, y, yaw = 0.0, 0.0, 0.0
    worst = 0.0
    dt = 1 / 60
    state = ControllerState()
    for _ in range(60 * 20):
        v, w, state = pure_pursuit((x, y, yaw), path, CFG, state)
        x += v * math.cos(yaw) * dt
        y += v * math.sin(yaw) * dt
        yaw += w * dt
        worst = max(worst, min(segment_distance((x, y), a, b) for a, b in itertools.pairwise(path)))
    assert math.dist((x, y), (3, 3)) < 0.1
    assert worst < 0.1  # corner cut of a 90° turn with L_d = 0.3 m stays under 10 cm


# --------------------------------------------------------------------------- regulated pure pursuit (Nav2 RPP)

REG = PurePursuitConfig(speed=2.0, regulate=True)


@pytest.mark.parametrize("speed,expected", [(0.0, 0.3), (0.1, 0.3), (0.3, 0.45), (0.5, 0.75), (0.6, 0.9), (2.0, 0.9), (-0.4, 0.6)])
def test_lookahead_grows_with_speed_between_its_clamps(speed, expected):
    assert lookahead_distance(speed, REG) == pytest.approx(expected)
    assert lookahead_distance(speed, CFG) == 0.3  # unregulated: fixed


@pytest.mark.parametrize("curvature,expected", [(0.0, 1.0), (0.5, 1.0), (1 / 0.9, 1.0), (1 / 0.45, 0.5), (-1 / 0.3, 1 / 3), (10.0, 0.1 / 0.9)])
def test_curvature_constraint_scales_speed_by_radius_over_min_radius(curvature, expected):
    assert curvature_speed(1.0, curvature, 0.9) == pytest.approx(expected)


@pytest.mark.parametrize("clearance,expected", [(math.inf, 2.0), (1.0, 2.0), (0.6, 2.0), (0.3, 1.0), (0.06, 0.2), (0.0, 0.0), (-0.1, 0.0)])
def test_proximity_constraint_scales_speed_by_clearance_over_slow_distance(clearance, expected):
    assert proximity_speed(2.0, clearance, 0.6, 1.0) == pytest.approx(expected)


@pytest.mark.parametrize("v,curvature,clearance,expected", [
    (2.0, 0.0, math.inf, 2.0),
    (2.0, 1 / 0.45, math.inf, 1.0),
    (2.0, 0.0, 0.3, 1.0),
    (2.0, 1 / 0.3, 0.1, 1 / 3),  # the lower of the two
    (2.0, 0.0, 0.01, 0.25),  # never below the floor ...
    (0.2, 0.0, 0.01, 0.2),  # ... nor above the speed asked for
])
def test_regulated_speed_is_the_lower_constraint_above_the_floor(v, curvature, clearance, expected):
    assert regulated_speed(v, curvature, clearance, REG) == pytest.approx(expected)


@pytest.mark.parametrize("distance,end,expected", [(0.0, 0.0, 0.0), (0.5, 0.0, 2.0), (0.125, 0.0, 1.0), (-1.0, 0.0, 0.0), (0.375, 1.0, 2.0)])
def test_stopping_speed_is_the_speed_that_brakes_to_the_end_speed_within_the_distance(distance, end, expected):
    assert stopping_speed(distance, 4.0, end) == pytest.approx(expected)


@pytest.mark.parametrize("cmd,prev,expected", [
    ((0.1, 0.5), (0.0, 0.0), (0.1, 0.5)),  # within reach: unchanged
    ((2.0, 1.0), (0.0, 0.0), (0.2, 0.1)),  # v limited, ω scaled with it: the curvature ω/v is kept
    ((0.1, 4.0), (0.0, 0.0), (0.025, 1.0)),  # ω limited, v scaled with it
    ((0.0, 0.0), (2.0, 0.0), (1.8, 0.0)),  # braking at the limit
    ((-1.0, 0.0), (0.5, 0.0), (0.3, 0.0)),  # a reversal passes through the limit, not the curvature
    ((0.0, 2.0), (1.0, 0.0), (0.8, 1.0)),  # stopping to turn: both at their limits
])
def test_acceleration_limits_move_the_command_at_most_a_dt_per_call(cmd, prev, expected):
    got = limit_acceleration(*cmd, *prev, 4.0, 20.0, 0.05)
    assert got == pytest.approx(expected)


@pytest.mark.parametrize("path,position,expected", [
    ([(0, 0), (1, 0), (2, 0)], (0.5, 0.1), 1.5),  # straight: the end
    ([(0, 0), (1, 0), (1, 1)], (0.5, 0.0), 0.5),  # a right angle: the vertex
    ([(0, 0), (1, 0), (2, 0.5)], (0.5, 0.0), 0.5 + math.hypot(1, 0.5)),  # a gentle bend is driven round
    ([(0, 0), (0, 0), (1, 0), (1, 1)], (0.0, 0.0), 1.0),  # a repeated point is no bend
])
def test_distance_to_stop_is_the_first_sharp_vertex_or_the_end(path, position, expected):
    assert distance_to_stop(np.asarray(path, dtype=float), position) == pytest.approx(expected)


def test_the_disc_controller_for_its_model_is_todays_default():
    assert PurePursuitConfig.for_robot(load_model("disc"), 0.5) == PurePursuitConfig(speed=0.5)
    jackal = load_model("jackal")
    reg = PurePursuitConfig.for_robot(jackal, 2.0, regulate=True)
    assert (reg.max_acceleration, reg.max_yaw_acceleration) == (jackal.max_acceleration, jackal.max_yaw_acceleration)
    assert reg.max_yaw_rate == pytest.approx(2 * 2.0 / jackal.track_width)
    with pytest.raises(ValueError, match="exceeds the robot model's maximum"):
        PurePursuitConfig.for_robot(jackal, 2.5)


def test_regulated_commands_start_from_rest_within_the_acceleration_limit():
    cfg = PurePursuitConfig.for_robot(load_model("jackal"), 2.0, regulate=True)
    path = np.array([[0.0, 0.0], [10.0, 0.0]])
    state = ControllerState()
    speeds = []
    for _ in range(40):
        v, _, state = pure_pursuit((0.0, 0.0, 0.0), path, cfg, state)
        speeds.append(v)
    steps = np.diff([0.0, *speeds])
    assert steps.max() == pytest.approx(cfg.max_acceleration * cfg.control_period)
    assert speeds[-1] == pytest.approx(2.0)


def test_regulated_speed_falls_near_a_known_obstacle():
    cfg = PurePursuitConfig(speed=2.0, regulate=True)  # no acceleration limits: the constraint alone
    path = np.array([[0.0, 0.0], [10.0, 0.0]])
    free = pure_pursuit((0.0, 0.0, 0.0), path, cfg, clearance=math.inf)[0]
    near = pure_pursuit((0.0, 0.0, 0.0), path, cfg, clearance=0.15)[0]
    assert free == pytest.approx(2.0) and near == pytest.approx(2.0 * 0.15 / 0.6)


def _follow(cfg, path, model, seconds=30.0):
    """A unicycle whose own speed and yaw rate follow the commands within the model's acceleration limits."""
    dt = cfg.control_period
    x, y, yaw, v, w = path[0][0], path[0][1], 0.0, 0.0, 0.0
    state, worst, t = ControllerState(), 0.0, 0.0
    while t < seconds and not (math.dist((x, y), path[-1]) < 0.05 and abs(v) < 0.05):
        vc, wc, state = pure_pursuit((x, y, yaw), path, cfg, state)
        v += float(np.clip(vc - v, -model.max_acceleration * dt, model.max_acceleration * dt))
        w += float(np.clip(wc - w, -model.max_yaw_acceleration * dt, model.max_yaw_acceleration * dt))
        x, y, yaw = x + v * math.cos(yaw) * dt, y + v * math.sin(yaw) * dt, yaw + w * dt
        worst = max(worst, min(segment_distance((x, y), a, b) for a, b in itertools.pairwise(path)))
        t += dt
    return t, worst, math.dist((x, y), path[-1])


@pytest.mark.parametrize("path", [
    np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]]),  # a right angle
    np.array([[0, 0], [1, 0], [1.15, 0.15], [1.3, 0.3], [1.45, 0.3], [2.5, 0.3], [2.65, 0.45], [2.65, 2.0]], dtype=float),  # cell steps
])
def test_at_two_metres_per_second_the_regulated_controller_stays_on_the_path_and_the_plain_one_does_not(path):
    jackal = load_model("jackal")
    t_reg, worst_reg, end_reg = _follow(PurePursuitConfig.for_robot(jackal, 2.0, regulate=True), path, jackal)
    t_plain, worst_plain, _ = _follow(PurePursuitConfig.for_robot(jackal, 2.0, regulate=False), path, jackal)
    assert end_reg < 0.05 and worst_reg < 0.06  # within 6 cm of the path at the robot's top speed
    assert worst_plain > 2.5 * worst_reg and worst_plain > 0.15  # the fixed 0.3 m look-ahead overshoots at 2 m/s
    assert t_reg < t_plain  # and regulation is no slower for it
