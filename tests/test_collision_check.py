"""The regulated controller's footprint checks on the robot's known map (control/collision_check.py) and the
controller that uses them: stopping before known obstacles, braking before a turn, turning the free way."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rna_bullet.control.collision_check import (
    CREEP,
    TURN_SLACK,
    KnownMap,
    clearance,
    free_length,
    safe_speed,
    stopping_length,
    turn_direction,
    turn_shift,
)
from rna_bullet.control.pure_pursuit import ControllerState, PurePursuitConfig, pure_pursuit
from rna_bullet.footprint import placed, swept_cells
from rna_bullet.grid import GridSpec
from rna_bullet.robot_model import load_model
from rna_bullet.types import FREE, OCCUPIED

JACKAL = load_model("jackal")
CELL = 0.05


def _map(shape=(80, 80), occupied=()) -> KnownMap:
    state = np.full(shape, FREE, dtype=np.uint8)
    for i, j in occupied:
        state[i, j] = OCCUPIED
    return KnownMap(state, GridSpec(cell=CELL, shape=shape), JACKAL.outline)


def _wall_at_x(x: float, shape=(80, 80)) -> KnownMap:
    """Occupied cells in the column whose left edge is at ``x`` (a multiple of the cell)."""
    i = round(x / CELL)
    return _map(shape, [(i, j) for j in range(shape[1])])


def _brute_clearance(known: KnownMap, pose, samples: int = 400) -> float:
    """Distance from the footprint polygon to the nearest occupied cell square, by dense sampling of both boundaries."""
    poly = placed(known.footprint, pose)
    edges = [(poly[k], poly[(k + 1) % len(poly)]) for k in range(len(poly))]
    pts = np.vstack([a + np.linspace(0, 1, samples)[:, None] * (b - a) for a, b in edges])
    best = math.inf
    h = CELL / 2
    for i, j in np.argwhere(known.state == OCCUPIED):
        c = (np.array([i, j]) + 0.5) * CELL
        d = np.hypot(np.maximum(np.abs(pts[:, 0] - c[0]) - h, 0), np.maximum(np.abs(pts[:, 1] - c[1]) - h, 0)).min()
        best = min(best, float(d))
    return best


@pytest.mark.parametrize("yaw", [0.0, 0.4, -1.1])
def test_clearance_is_the_distance_from_the_footprint_polygon_to_the_nearest_known_occupied_cell(yaw):
    known = _map(occupied=[(40, 40), (41, 40), (30, 52), (52, 30)])
    pose = (1.6, 1.6, yaw)  # the cells lie 0.4 to 0.6 m from the base
    expected = _brute_clearance(known, pose)
    assert clearance(known, pose, reach=1.0) == pytest.approx(expected, abs=2e-3)
    assert clearance(known, pose, reach=expected - 0.01) == math.inf  # beyond the reach asked for: none


def test_the_free_length_ahead_ends_where_the_footprints_front_meets_the_wall():
    known = _wall_at_x(3.0)
    front = JACKAL.outline.length / 2 + JACKAL.outline.offset[0]
    for x0 in (1.0, 1.7, 2.3):
        free = free_length(known, (x0, 2.0, 0.0), 0.0, 3.0)
        assert free == pytest.approx(3.0 - front - x0, abs=0.02)  # to within the fine step (2 cm)
        assert free <= 3.0 - front - x0 + 1e-9  # never beyond it


@pytest.mark.parametrize("gap", [0.1, 0.3, 0.6, 1.5])
def test_the_safe_speed_stops_the_robot_before_the_wall_at_its_acceleration_limit(gap):
    known = _wall_at_x(3.0)
    front = JACKAL.outline.length / 2
    pose = (3.0 - front - gap, 2.0, 0.0)
    a, period = JACKAL.max_acceleration, 1.0 / 60
    v = safe_speed(known, pose, 2.0, 0.0, a, period)
    assert 0.0 <= v <= 2.0
    assert stopping_length(v, a, period) <= gap + 1e-9  # it stops before the wall ...
    if v < 2.0:
        assert stopping_length(v + 0.1, a, period) > gap - 0.05  # ... and is not much slower than that needs


def test_backwards_the_safe_speed_looks_behind():
    known = _wall_at_x(1.0)
    pose = (1.0 + CELL + JACKAL.outline.length / 2 + 0.2, 2.0, 0.0)  # the wall 0.2 m behind its rear
    assert safe_speed(known, pose, 2.0, 0.0, JACKAL.max_acceleration, 1 / 60) == pytest.approx(2.0)
    back = safe_speed(known, pose, -2.0, 0.0, JACKAL.max_acceleration, 1 / 60)
    assert stopping_length(back, JACKAL.max_acceleration, 1 / 60) <= 0.2 + 1e-9 < stopping_length(2.0, JACKAL.max_acceleration, 1 / 60)


def _swept_by_turn(known, pose, turn, margin=TURN_SLACK) -> bool:
    """Brute force: does the footprint, turned on the spot in steps of 0.25°, come within ``margin`` of an
    occupied cell's square? Its outline sampled every 2 mm, each point's exact distance to each square."""
    x, y, yaw = pose
    poly = JACKAL.outline.polygon()
    outline = np.vstack([a + np.linspace(0, 1, 260, endpoint=False)[:, None] * (b - a) for a, b in zip(poly, np.roll(poly, -1, axis=0))])
    h = CELL / 2
    centres = (np.argwhere(known.state == OCCUPIED) + 0.5) * CELL
    for a in np.linspace(0.0, turn, int(abs(math.degrees(turn)) * 4) + 2):
        c, s = math.cos(yaw + a), math.sin(yaw + a)
        pts = outline @ np.array([[c, s], [-s, c]]) + (x, y)
        for q in centres:
            if np.hypot(np.maximum(np.abs(pts[:, 0] - q[0]) - h, 0), np.maximum(np.abs(pts[:, 1] - q[1]) - h, 0)).min() <= margin:
                return True
    return False


def test_a_turn_on_the_spot_goes_the_shorter_way_when_it_sweeps_no_known_occupied_cell():
    pose = (2.0, 2.0, 0.0)
    left = math.radians(60)
    # cells near the robot that turning 60° left sweeps and turning 60° right does not, by brute force (with 2.5 cm
    # to spare on the right: the check's sweep, hulls of poses 15° apart widened by the margin along each side, so by
    # up to √2 times it at their corners, then taken in cells, is larger; never smaller, so whatever the brute force
    # finds swept the check finds blocked)
    under = swept_cells(GridSpec(cell=CELL, shape=(80, 80)), JACKAL.outline, [pose])  # cells it stands on do not count
    ring = [(i, j) for i in range(32, 49) for j in range(32, 49) if not under[i, j]]
    one_way = [c for c in ring if _swept_by_turn(_map(occupied=[c]), pose, left)
               and not _swept_by_turn(_map(occupied=[c]), pose, -left, TURN_SLACK + 0.025)]
    assert len(one_way) >= 2
    for c in one_way:
        known = _map(occupied=[c])
        assert turn_direction(known, pose, -left) == -1  # the shorter way is free
        # the other way round is blocked, and so is its longer way (300° to the right: a rectangle turned
        # half a circle has taken every orientation), so there is no free way
        assert turn_direction(known, pose, left) == 0
    free = _map()
    assert turn_direction(free, pose, left) == 1 and turn_direction(free, pose, left, prefer=-1) == -1  # a turn under way keeps its way


def test_where_no_turn_is_free_a_short_straight_move_makes_one_free():
    # a corridor 0.5 m wide along x, up to x = 2.2, opening into a hall: the Jackal cannot turn with its rear in it
    occupied = [(i, j) for i in range(44) for j in (29, 40)]  # walls at y = 1.45..1.5 and 2.0..2.05
    known = _map(occupied=occupied)
    pose = (2.3, 1.75, 0.0)  # its rear 0.15 m inside the corridor
    assert turn_direction(known, pose, math.radians(90)) == 0
    shift = turn_shift(known, pose, math.radians(90))
    assert shift is not None and shift > 0  # forward, into the hall
    assert turn_direction(known, (pose[0] + shift, pose[1], pose[2]), math.radians(90)) != 0
    assert not _swept_by_turn(known, (pose[0] + shift, pose[1], pose[2]), math.radians(90)) or \
        not _swept_by_turn(known, (pose[0] + shift, pose[1], pose[2]), math.radians(-270))


def test_cells_under_the_footprint_where_it_stands_do_not_block_it():
    pose = (2.0, 2.0, 0.0)
    known = _map(occupied=[(40, 40)])  # under the robot's centre (a stale or noisy cell)
    assert free_length(known, pose, 0.0, 1.0) == pytest.approx(1.0)
    assert turn_direction(known, pose, math.radians(90)) == 1


def test_at_two_metres_per_second_the_controller_brakes_straight_then_turns_without_sweeping_a_known_obstacle():
    """The kind of failure seen on BARN at 2 m/s: a new plan bends by 90° within the braking distance, and a robot
    that turns while it still rolls sweeps its corner over what lies beyond the bend. The obstacle is a cell that
    turning while braking sweeps (as the controller did before it braked straight first) and braking first does not."""
    cfg = PurePursuitConfig.for_robot(JACKAL, 2.0)
    path = np.array([[1.0, 1.0], [2.4, 1.0], [2.4, 3.5]])  # along x, then a left turn at (2.4, 1.0)
    known = _map(occupied=[(54, 23)])  # x 2.7..2.75, y 1.15..1.2: beyond the bend, 0.27 m off the path
    state = ControllerState(v=1.9)  # already at 1.9 m/s, 0.45 m before the bend: too late to stop there
    x, y, yaw = 2.4 - 0.45, 1.0, 0.0
    worst, dt = math.inf, cfg.control_period
    for _ in range(400):
        v, w, state = pure_pursuit((x, y, yaw), path, cfg, state, known=known)
        x, y, yaw = x + v * math.cos(yaw) * dt, y + v * math.sin(yaw) * dt, yaw + w * dt
        worst = min(worst, clearance(known, (x, y, yaw), reach=1.0))
        if state.turning and abs(w) > 0.05:
            assert abs(v) <= CREEP + 1e-9  # on the spot only once it has braked to a crawl
    assert worst > 0.0  # its footprint never reached the obstacle
    assert math.dist((x, y), (2.4, 3.5)) < 0.1  # and it went on to the end


def test_with_nothing_known_nearby_the_checks_change_no_command():
    cfg = PurePursuitConfig.for_robot(JACKAL, 2.0)
    path = np.array([[2.0, 5.0], [9.0, 5.0]])
    free = _map(shape=(200, 200))  # 10 x 10 m, nothing occupied
    # driving (small heading errors), and a turn on the spot from a stand (a turn asked for at speed brakes first)
    for pose, v in (((2.0, 5.1, 0.2), 1.0), ((4.0, 4.95, -0.1), 2.0), ((3.0, 5.0, 1.2), 0.0)):
        state = ControllerState(v=v)
        assert pure_pursuit(pose, path, cfg, state, known=free)[:2] == pytest.approx(pure_pursuit(pose, path, cfg, state)[:2])


@pytest.mark.parametrize("degrees", [45, 90, 180])
def test_the_jackal_turning_on_the_spot_in_physics_stays_within_the_turn_checks_margin(degrees):
    """What TURN_SLACK stands for: the physics robot does not turn exactly about its base. Turned on the spot from a
    stand as the regulated controller turns it (ω = turn_gain · the angle left, at most its yaw rate, raised at
    its yaw acceleration), its base stays within TURN_SLACK less what it may still roll from CREEP (v²/(2·a_max))."""
    from rna_bullet.sim.physics import PHYSICS_HZ, Simulation
    from rna_bullet.world import world_from_dict

    cfg = PurePursuitConfig.for_robot(JACKAL, 2.0)
    w = world_from_dict({"size": [10.0, 10.0], "start": [5.0, 5.0], "goal": [9.0, 9.0], "walls": False,
                         "robot": {"model": "jackal", "speed": 2.0}}, file="test")
    roll = CREEP * CREEP / (2 * JACKAL.max_acceleration)
    with Simulation(w) as sim:
        sim.step(PHYSICS_HZ // 5)  # settle on the ground
        x0, y0, last = sim.robot.pose()
        command = turned = drift = 0.0
        while turned < math.radians(degrees) - cfg.turn_done_angle:
            want = min(cfg.turn_gain * (math.radians(degrees) - turned), cfg.max_yaw_rate)
            command = min(want, command + cfg.max_yaw_acceleration * cfg.control_period)
            sim.robot.drive(0.0, command)
            for _ in range(PHYSICS_HZ // 60):
                sim.step()
                x, y, yaw = sim.robot.pose()
                turned += abs(math.remainder(yaw - last, 2 * math.pi))
                last = yaw
                drift = max(drift, math.hypot(x - x0, y - y0))
    assert drift < TURN_SLACK - roll
