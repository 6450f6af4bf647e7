"""Collision prediction and avoidance with moving obstacles (paper Section 3.2), and planning inflation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from oracles import Drive, cell_centre, escape_choices, least_margin, path_points, robot_motion, start_lag, turn_seconds

from rna_bullet.grid import GridSpec
from rna_bullet.planning.avoidance import PLAN_HORIZON
from rna_bullet.planning.base import FREE, OCCUPIED, MovingObstacle, PlannerConfig, TurnModel
from rna_bullet.planning.prediction import ESCAPE_HORIZON, ESCAPE_REACH, WAIT_HORIZON, motion_along, predict
from rna_bullet.planning.rna import RNAPlanner

CELL, SPEED, RHO, MARGIN = 0.5, 0.5, 0.17, 0.05  # one step of δ takes 1 s
GRID_DRIVE = Drive(SPEED)  # the grid world's drive (the planners' default): turns and speeds up at once


def config(shape, r=6, **kw):
    return PlannerConfig(cell=CELL, shape=shape, visual_range=r, speed=SPEED, robot_radius=RHO, safety_margin=MARGIN, **kw)


def free_memory(shape):
    return np.full(shape, FREE, dtype=np.uint8)


def centre(cell):
    return cell_centre(cell, CELL)


def path_is_safe(path, t, movers, drive=GRID_DRIVE, heading=None):
    """No mover within collision distance along the path driven from its first cell's centre, by the
    closed form and the drive of tests/oracles.py."""
    return least_margin(robot_motion(path_points(path, CELL), t, drive, heading), movers, RHO, MARGIN) > 0


def test_mover_crossing_the_path_ahead_changes_the_plan_or_makes_the_robot_wait():
    shape = (40, 21)
    robot, goal = (5, 10), (30, 10)
    planner = RNAPlanner(config(shape))
    calm = planner.decide(free_memory(shape), robot, goal, [], 0.0)
    assert calm.next_cell == (6, 10) and calm.path[:4] == ((5, 10), (6, 10), (7, 10), (8, 10))
    # The robot reaches cell (7, 10) at t = 2 s; the mover crosses there then, going north.
    cx, cy = centre((7, 10))
    mover = MovingObstacle(position=(cx, cy - 2 * 0.5), velocity=(0.0, 0.5), radius=0.25, t=0.0)
    assert not path_is_safe(calm.path, 0.0, [mover])
    d = RNAPlanner(config(shape)).decide(free_memory(shape), robot, goal, [mover], 0.0)
    assert d.predicted_collisions and d.predicted_collisions[0].mover == 0
    assert d.status == "wait" or d.path != calm.path
    if d.status == "move" and not d.evaded:
        assert path_is_safe(d.path, 0.0, [mover])
        assert d.replans >= 1 and d.temporary_obstacles


def test_mover_moving_away_does_not_change_the_plan():
    shape = (40, 21)
    robot, goal = (5, 10), (30, 10)
    x, y = centre((9, 10))
    away = MovingObstacle(position=(x, y), velocity=(1.0, 0.0), radius=0.25, t=0.0)  # ahead, twice as fast
    calm = RNAPlanner(config(shape)).decide(free_memory(shape), robot, goal, [], 0.0)
    d = RNAPlanner(config(shape)).decide(free_memory(shape), robot, goal, [away], 0.0)
    assert d.status == "move" and d.path == calm.path and d.replans == 0 and d.predicted_collisions == ()


def test_head_on_mover_in_open_space_is_side_stepped():
    shape = (40, 21)
    robot, goal = (5, 10), (30, 10)
    x, y = centre((13, 10))
    head_on = MovingObstacle(position=(x, y), velocity=(-0.5, 0.0), radius=0.25, t=0.0)
    d = RNAPlanner(config(shape)).decide(free_memory(shape), robot, goal, [head_on], 0.0)
    assert d.status == "move" and not d.evaded
    assert any(j != 10 for _, j in d.path)  # it leaves the mover's row
    assert path_is_safe(d.path, 0.0, [head_on])
    # Walking the whole encounter: the robot never comes within collision distance.
    planner = RNAPlanner(config(shape))
    memory = free_memory(shape)
    t = 0.0
    worst = math.inf
    for _ in range(20):
        d = planner.decide(memory, robot, goal, [head_on], t)
        if d.status == "move":
            step = math.hypot(d.next_cell[0] - robot[0], d.next_cell[1] - robot[1]) * CELL / SPEED
            step_motion = robot_motion([centre(robot), centre(d.next_cell)], t, GRID_DRIVE)
            worst = min(worst, least_margin(step_motion, [head_on], RHO, MARGIN))
            robot, t = d.next_cell, t + step
        else:
            worst = min(worst, least_margin(robot_motion([centre(robot)], t, GRID_DRIVE, until=t + 1.0), [head_on], RHO, MARGIN))
            t += 1.0
    assert worst > 0.0


def test_next_cell_is_never_one_the_prediction_says_will_be_hit_random_scenes():
    rng = np.random.default_rng(314)
    checked = {"move": 0, "timed": 0, "wait": 0, "evaded": 0}
    for _ in range(120):
        shape = (int(rng.integers(12, 30)), int(rng.integers(12, 30)))
        occ = rng.random(shape) < 0.12
        robot = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
        goal = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
        occ[robot] = occ[goal] = False
        memory = np.where(occ, OCCUPIED, FREE).astype(np.uint8)
        movers = []
        for _ in range(int(rng.integers(1, 5))):
            p = (robot[0] + rng.uniform(-4, 4)) * CELL, (robot[1] + rng.uniform(-4, 4)) * CELL
            v = tuple(rng.uniform(-0.8, 0.8, size=2))
            movers.append(MovingObstacle(position=p, velocity=v, radius=float(rng.uniform(0.1, 0.4)), t=0.0))
        t = float(rng.uniform(0, 2))
        name_memory = bool(rng.random() < 0.5)
        planner = RNAPlanner(config(shape, r=5), memory=name_memory)
        d = planner.decide(memory, robot, goal, movers, t)
        if d.timed:  # a timed plan (planning/safe_interval.py) that says it is clear is, waits and all
            plan = planner.commitment.plan
            checked["timed"] += 1
            motion = robot_motion([centre(robot), *plan.points[1:]], t, GRID_DRIVE, not_before=list(plan.leaves[:-1]),
                                  until=float(plan.leaves[-1]))
            assert not plan.clear or least_margin(motion, movers, RHO, MARGIN) > 0, (d, plan)
            assert d.status == "wait" or d.next_cell == plan.cells[1]
        elif d.status == "move" and not d.evaded:
            checked["move"] += 1
            assert d.path[0] == robot and d.path[1] == d.next_cell
            until = None if d.path[-1] == goal else t + PLAN_HORIZON
            assert least_margin(robot_motion(path_points(d.path, CELL), t, GRID_DRIVE, until=until), movers, RHO, MARGIN) > 0
        elif d.status == "wait" and not d.evaded:
            checked["wait"] += 1
            assert least_margin(robot_motion([centre(robot)], t, GRID_DRIVE, until=t + WAIT_HORIZON), movers, RHO, MARGIN) > 0
        elif d.evaded:
            checked["evaded"] += 1
            # the choice keeps the largest closed-form margin over ESCAPE_HORIZON of standing and every escape
            # the rule allows (ESCAPE_REACH along each legal move: 1 and 2 cells at δ = 0.5 m; no heading here)
            options = [robot, *escape_choices(occ, robot, centre(robot), None, CELL, ESCAPE_REACH)]

            def margin(c, robot=robot, t=t, movers=movers):
                points = [centre(robot)] if c == robot else [centre(robot), centre(c)]
                return least_margin(robot_motion(points, t, GRID_DRIVE, until=t + ESCAPE_HORIZON), movers, RHO, MARGIN)

            chosen = d.next_cell if d.status == "move" else robot
            assert margin(chosen) >= max(margin(c) for c in options) - 1e-9
    assert checked["move"] > 30 and checked["timed"] > 5, checked


def test_inflation_on_a_fine_grid_keeps_the_robot_radius_plus_margin_from_every_obstacle():
    cell = 0.15
    reach = RHO + MARGIN  # 0.22 m: k = 1 on a 0.15 m grid
    rng = np.random.default_rng(8)
    shape = (60, 60)
    occ = np.zeros(shape, dtype=bool)
    for _ in range(25):  # boxes of clutter
        i, j = int(rng.integers(5, 55)), int(rng.integers(5, 55))
        occ[i:i + int(rng.integers(1, 4)), j:j + int(rng.integers(1, 4))] = True
    robot, goal = (2, 2), (57, 57)
    occ[0:5, 0:5] = False
    occ[55:60, 55:60] = False
    cfg = PlannerConfig(cell=cell, shape=shape, visual_range=10, speed=0.3, robot_radius=RHO, safety_margin=MARGIN)
    planner = RNAPlanner(cfg)
    memory = np.where(occ, OCCUPIED, FREE).astype(np.uint8)
    oi, oj = np.nonzero(occ)
    steps = 0
    while robot != goal and steps < 200:
        d = planner.decide(memory, robot, goal, [], float(steps))
        assert d.status == "move"
        for c in d.path:
            cx, cy = (c[0] + 0.5) * cell, (c[1] + 0.5) * cell
            gx = np.maximum(np.abs(cx - (oi + 0.5) * cell) - cell / 2, 0.0)
            gy = np.maximum(np.abs(cy - (oj + 0.5) * cell) - cell / 2, 0.0)
            assert np.hypot(gx, gy).min() >= reach - 1e-9, f"path cell {c} is closer than ρ + margin to an obstacle"
        robot = d.next_cell
        steps += 1
    assert robot == goal


def test_a_crossing_that_clears_at_once_is_refused_when_the_robot_must_first_turn():
    """3.2 at the real speed: the robot faces north and must turn 90° before it drives east; a mover
    crossing the row ahead that it would just clear when starting at once hits it after the turn. The
    scene is checked with the oracle's drive, the package's prediction against it, the decision by it."""
    grid = GridSpec(cell=CELL, shape=(40, 21))
    path = [(5, 10), (6, 10), (7, 10), (8, 10), (9, 10)]
    cx, cy = centre((8, 10))
    # at once the robot is at (8, 10) at t = 3 s; the mover reaches the row there at t = 6 s
    mover = MovingObstacle(position=(cx, cy - 0.4 * 6.0), velocity=(0.0, 0.4), radius=0.25, t=0.0)
    at_once = PlannerConfig(cell=CELL, shape=(40, 21), speed=SPEED, robot_radius=RHO, safety_margin=MARGIN)
    turning = PlannerConfig(cell=CELL, shape=(40, 21), speed=SPEED, robot_radius=RHO, safety_margin=MARGIN,
                            turn=TurnModel(max_rate=2.0), acceleration=5.0)
    drive = Drive(SPEED, max_rate=2.0, acceleration=5.0)  # the same drive as ``turning``, for the oracle
    assert path_is_safe(path, 0.0, [mover], GRID_DRIVE, math.pi / 2)
    assert not path_is_safe(path, 0.0, [mover], drive, math.pi / 2)
    points = grid.centers(np.asarray(path))
    assert predict(motion_along(points, 0.0, grid, at_once, math.pi / 2), [mover], RHO, MARGIN) == ()
    late = motion_along(points, 0.0, grid, turning, math.pi / 2)
    moved = int(np.argmax(np.hypot(*(late.points - points[0]).T) > 1e-9))  # its first point off the start
    assert late.times[moved - 1] == pytest.approx(turn_seconds(drive, math.pi / 2) + start_lag(drive))
    assert predict(late, [mover], RHO, MARGIN)
    d = RNAPlanner(turning).decide(free_memory((40, 21)), (5, 10), (30, 10), [mover], 0.0, heading=math.pi / 2)
    if d.status == "move" and not d.evaded:
        assert path_is_safe(d.path, 0.0, [mover], drive, math.pi / 2)
    assert d.status == "wait" or d.path != tuple(path)


def test_the_turn_model_reverses_when_that_turns_less_and_never_turns_more_than_needed():
    turn = TurnModel(max_rate=2.0)
    assert turn.angle(0.0, math.radians(20)) == pytest.approx(math.radians(20))
    assert turn.angle(0.0, math.radians(170)) == pytest.approx(math.radians(10))  # backwards
    assert turn.angle(0.0, math.radians(100)) == pytest.approx(math.radians(100))  # 80° back is not 30° better
    assert TurnModel(max_rate=2.0, reverse=False).angle(0.0, math.pi) == pytest.approx(math.pi)
    assert turn.seconds(math.radians(5)) == 0.0
    assert turn.seconds(math.pi) > turn.seconds(math.pi / 2) > turn.seconds(math.radians(20)) > 0
    assert TurnModel().seconds(math.pi) == 0.0  # the grid world turns at once
