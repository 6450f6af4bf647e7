"""Pure pursuit: the look-ahead point, the curvature law and the turn-in-place rule, on tables of cases."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from rna_bullet.control.pure_pursuit import ControllerState, PurePursuitConfig, lookahead_point, pure_pursuit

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
