"""Collision prediction (paper Section 3.2) against an independent closed form, and every planner's
decisions judged by it on each branch: move, wait and evade.

The oracle (tests/oracles.py) builds the robot's motion from the path itself (standing while it turns,
then δ or δ√2 per step at V_R) and solves the closest approach of two constant-velocity discs in
closed form per piece; it is first checked against dense sampling. Nothing of planning/prediction.py is
used to judge it but the collision distance's documented timing slack.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from oracles import (
    MOVE_RULES,
    approaches,
    closest_approach,
    collision_threshold,
    least_margin,
    robot_segments,
    turn_delay,
)

from rna_bullet.grid import GridSpec
from rna_bullet.planning import make_planner
from rna_bullet.planning.base import FREE, OCCUPIED, MovingObstacle, PlannerConfig
from rna_bullet.planning.prediction import WAIT_HORIZON_STEPS, clearance_of, path_motion, predict, waiting_is_safe

CELL, SPEED, RHO, MARGIN = 0.5, 0.5, 0.17, 0.05  # one straight step takes 1 s; ρ + margin < δ/2: no inflation
TURN_RATE = 1.5  # rad/s: a right-angle turn costs about a second of standing
GRID = GridSpec(cell=CELL, shape=(1000, 1000))


def random_walk(rng, start, n):
    """A path of n cells, each step one of the eight moves: it turns wherever the draw turns."""
    moves = list(MOVE_RULES[8])
    path = [start]
    for _ in range(n - 1):
        di, dj = moves[int(rng.integers(len(moves)))]
        path.append((path[-1][0] + di, path[-1][1] + dj))
    return path


def random_mover(rng, near, t):
    """A mover around the point ``near`` (metres), estimated at a time up to 1 s before t."""
    p = (near[0] + rng.uniform(-2.5, 2.5), near[1] + rng.uniform(-2.5, 2.5))
    v = tuple(rng.uniform(-0.9, 0.9, size=2)) if rng.random() < 0.9 else (0.0, 0.0)
    return MovingObstacle(position=p, velocity=(float(v[0]), float(v[1])), radius=float(rng.uniform(0.05, 0.4)),
                          t=float(t - rng.uniform(0.0, 1.0)))


def test_closed_form_closest_approach_equals_dense_sampling():
    rng = np.random.default_rng(7)
    for _ in range(1000):
        p, v, q, u = (rng.uniform(-3, 3, 2) for _ in range(4))
        duration = float(rng.uniform(0.0, 5.0))
        tau, dist = closest_approach(p, v, q, u, duration)
        s = np.linspace(0.0, duration, 4001)
        sampled = np.hypot(*((p - q)[:, None] + (v - u)[:, None] * s))
        assert 0.0 <= tau <= duration
        assert dist == pytest.approx(math.hypot(*(p - q + (v - u) * tau)), abs=1e-12)  # dist is at tau
        assert sampled.min() >= dist - 1e-9  # nothing closer anywhere
        assert sampled.min() <= dist + np.hypot(*(v - u)) * duration / 4000  # and the sampling finds it


def test_predict_equals_the_closed_form_on_thousands_of_random_motions_with_turns():
    """Which movers collide, when (the closest approach on the first piece within collision distance),
    how close, where the mover is then and which path cell the robot holds, on 4000 random paths that
    turn, half of them starting with a turn on the spot."""
    rng = np.random.default_rng(2025)
    hits = misses = turning = 0
    for _ in range(4000):
        start = (int(rng.integers(5, 20)), int(rng.integers(5, 20)))
        path = random_walk(rng, start, int(rng.integers(2, 9)))
        t0 = float(rng.uniform(0.0, 10.0))
        heading = float(rng.uniform(-math.pi, math.pi)) if rng.random() < 0.5 else None
        delay = turn_delay(heading, path[0], path[1], TURN_RATE)
        turning += delay > 0
        centre = ((start[0] + 0.5) * CELL, (start[1] + 0.5) * CELL)
        movers = [random_mover(rng, centre, t0) for _ in range(int(rng.integers(1, 4)))]
        segments = robot_segments(path, t0, CELL, SPEED, delay)

        expected = {}
        borderline = False
        for k, m in enumerate(movers):
            thr = collision_threshold(m, RHO, MARGIN)
            per_piece = approaches(segments, m)
            borderline |= any(abs(d - thr) < 1e-7 for _, d in per_piece)
            first = next(((s, t, d) for s, (t, d) in enumerate(per_piece) if d < thr), None)
            if first is not None:
                expected[k] = first
        if borderline:
            continue
        got = predict(path_motion(path, t0, GRID, SPEED, delay), movers, RHO, MARGIN)
        assert {c.mover for c in got} == set(expected), (path, movers)
        assert [c.t for c in got] == sorted(c.t for c in got)
        hits += len(expected)
        misses += len(movers) - len(expected)
        for c in got:
            s, t, d = expected[c.mover]
            assert c.t == pytest.approx(t, abs=1e-9) and c.distance == pytest.approx(d, abs=1e-9)
            m = movers[c.mover]
            assert c.position == pytest.approx((m.position[0] + m.velocity[0] * (t - m.t), m.position[1] + m.velocity[1] * (t - m.t)),
                                               abs=1e-9)
            # the robot is then on piece s, nearer (in time) to one of its two cells: that one is reported
            _p, _v, ts, duration = segments[s]
            first, second = ((path[0], path[0]) if delay and s == 0 else
                             (path[s - (delay > 0)], path[s - (delay > 0) + 1]))
            assert c.cell in {first, second}
            if abs((t - ts) - (ts + duration - t)) > 1e-9:
                assert c.cell == (first if t - ts < ts + duration - t else second)
    assert hits > 1000 and misses > 1000 and turning > 1500, (hits, misses, turning)


def test_clearance_and_waiting_safety_equal_the_closed_form():
    rng = np.random.default_rng(11)
    for _ in range(2000):
        a = (int(rng.integers(5, 20)), int(rng.integers(5, 20)))
        di, dj = list(MOVE_RULES[8])[int(rng.integers(8))] if rng.random() < 0.8 else (0, 0)
        b = (a[0] + di, a[1] + dj)
        t0, dwell = float(rng.uniform(0, 10)), float(rng.uniform(0, 3))
        delay = float(rng.uniform(0, 2)) if rng.random() < 0.5 and b != a else 0.0
        centre = ((a[0] + 0.5) * CELL, (a[1] + 0.5) * CELL)
        movers = [random_mover(rng, centre, t0) for _ in range(int(rng.integers(1, 4)))]
        duration = math.hypot(di, dj) * CELL / SPEED
        expected = least_margin(robot_segments([a, b] if b != a else [a], t0, CELL, SPEED, delay, dwell) or
                                robot_segments([a], t0, CELL, SPEED, 0.0, max(dwell, 1e-12)), movers, RHO, MARGIN)
        got = clearance_of(GRID.center(a), GRID.center(b), t0, duration, dwell, movers, RHO, MARGIN, delay)
        assert got == pytest.approx(expected, abs=1e-9)
        horizon = WAIT_HORIZON_STEPS * CELL / SPEED
        stay = least_margin(robot_segments([a], t0, CELL, SPEED, dwell=horizon), movers, RHO, MARGIN)
        if abs(stay) > 1e-9:
            assert waiting_is_safe(a, t0, horizon, movers, GRID, RHO, MARGIN) == (stay > 0)


# --------------------------------------------------------------------------- the planners' decisions


def scene(rng):
    """A random cluttered memory, a robot and goal, and 1-4 movers, one of them usually aimed at the robot."""
    shape = (int(rng.integers(12, 30)), int(rng.integers(12, 30)))
    occ = rng.random(shape) < 0.12
    robot = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
    goal = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
    occ[robot] = occ[goal] = False
    t = float(rng.uniform(0, 2))
    centre = ((robot[0] + 0.5) * CELL, (robot[1] + 0.5) * CELL)
    movers = [random_mover(rng, centre, t) for _ in range(int(rng.integers(1, 4)))]
    u = rng.random()
    if u < 0.7:  # one coming at the robot (evade) or crossing just beside it (wait), to reach those branches
        bearing, dist, speed = rng.uniform(-math.pi, math.pi), rng.uniform(0.6, 2.0), rng.uniform(0.3, 0.9)
        aim = centre
        if u < 0.4:  # aimed at a point 1-2.5 cells to the side of the robot
            side, off = bearing + math.pi / 2, rng.uniform(1.0, 2.5) * CELL
            aim = (centre[0] + off * math.cos(side), centre[1] + off * math.sin(side))
        p = (aim[0] + dist * math.cos(bearing), aim[1] + dist * math.sin(bearing))
        movers.append(MovingObstacle(position=p, velocity=(-speed * math.cos(bearing), -speed * math.sin(bearing)),
                                     radius=float(rng.uniform(0.1, 0.35)), t=t))
    heading = float(rng.uniform(-math.pi, math.pi))
    if rng.random() < 0.25:  # a corridor along i with a mover crossing it 2-3 cells ahead: no way round, so wait
        occ[:] = False
        occ[:, robot[1] - 1 if robot[1] else 1] = True
        occ[:, robot[1] + 1 if robot[1] + 1 < shape[1] else robot[1] - 2] = True
        goal = (shape[0] - 1 if robot[0] < shape[0] // 2 else 0, robot[1])
        ahead = 1 if goal[0] > robot[0] else -1
        cross = ((robot[0] + ahead * int(rng.integers(2, 4)) + 0.5) * CELL, centre[1])
        speed = rng.uniform(0.3, 0.6)
        movers = [MovingObstacle(position=(cross[0], cross[1] - speed * rng.uniform(1.0, 3.0)), velocity=(0.0, speed),
                                 radius=float(rng.uniform(0.1, 0.25)), t=t)]
    return occ, robot, goal, movers, t, heading


def neighbours(occ, cell):
    """The robot's own cell and every neighbour a legal move reaches (the move table, no corner cutting)."""
    nx, ny = occ.shape
    out = [cell]
    for di, dj in MOVE_RULES[8]:
        i, j = cell[0] + di, cell[1] + dj
        if 0 <= i < nx and 0 <= j < ny and not occ[i, j] and (not (di and dj) or not (occ[i, cell[1]] or occ[cell[0], j])):
            out.append((i, j))
    return out


@pytest.mark.parametrize("name", ["rna", "rna-paper", "dstar-lite", "astar-oracle"])
def test_every_decision_is_safe_by_the_closed_form_on_every_branch(name):
    """move: the whole planned path, its first turn included, keeps every mover beyond collision distance;
    wait: standing for the wait horizon does; evade (no safe path, waiting unsafe): the cell taken keeps
    the largest closed-form margin of the robot's own cell and every legal neighbour (turn, step, one step's dwell)."""
    rng = np.random.default_rng({"rna": 1, "rna-paper": 2, "dstar-lite": 3, "astar-oracle": 4}[name])
    step = CELL / SPEED
    branches = {"move": 0, "wait": 0, "evade": 0}
    for _ in range(150):
        occ, robot, goal, movers, t, heading = scene(rng)
        cfg = PlannerConfig(cell=CELL, shape=occ.shape, visual_range=5, speed=SPEED, robot_radius=RHO,
                            safety_margin=MARGIN, turn_rate=TURN_RATE)
        planner = make_planner(name, cfg, true_static=occ)
        d = planner.decide(np.where(occ, OCCUPIED, FREE).astype(np.uint8), robot, goal, movers, t, heading)
        if d.status in ("arrived", "unreachable"):
            continue
        if not d.evaded and d.status == "move":
            branches["move"] += 1
            assert d.path[0] == robot and d.path[1] == d.next_cell
            delay = turn_delay(heading, d.path[0], d.path[1], TURN_RATE)
            assert least_margin(robot_segments(d.path, t, CELL, SPEED, delay), movers, RHO, MARGIN) > 0, d
        elif not d.evaded:
            branches["wait"] += 1
            stay = robot_segments([robot], t, CELL, SPEED, dwell=WAIT_HORIZON_STEPS * step)
            assert least_margin(stay, movers, RHO, MARGIN) > 0, d
        else:
            branches["evade"] += 1

            def margin(c, robot=robot, t=t, movers=movers, heading=heading):
                if c == robot:
                    return least_margin(robot_segments([robot], t, CELL, SPEED, dwell=step), movers, RHO, MARGIN)
                delay = turn_delay(heading, robot, c, TURN_RATE)
                return least_margin(robot_segments([robot, c], t, CELL, SPEED, delay, dwell=step), movers, RHO, MARGIN)

            chosen = d.next_cell if d.status == "move" else robot
            assert chosen in neighbours(occ, robot)
            assert margin(chosen) >= max(margin(c) for c in neighbours(occ, robot)) - 1e-9, d
    assert branches["move"] >= 40 and branches["wait"] >= 15 and branches["evade"] >= 20, branches
