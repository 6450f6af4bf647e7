"""Collision prediction (paper Section 3.2) against an independent closed form, and every planner's
decisions judged by it on each branch: move, wait and evade.

The oracle (tests/oracles.py) re-derives the robot's motion from the documented drive — standing while
it turns by the controller's law (rate-limited, then exponential to ``done``), driving backwards when
that turns less by the hysteresis, the lag of speeding up from standing, turns at every bend, V_R on
the legs — and solves the closest approach of two constant-velocity discs in closed form per piece;
the oracle itself is first checked against dense sampling and numerical integration. Nothing of
planning/prediction.py is used to judge but its documented constants (slack, drift, horizons, reach).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest
from oracles import (
    MOVE_RULES,
    Drive,
    cell_centre,
    closest_approach,
    escape_choices,
    judged_pieces,
    least_margin,
    path_points,
    piece_margins,
    robot_motion,
    start_lag,
    turn_angle,
    turn_seconds,
    wall_gap,
    window,
    windowed_approach,
)
from scipy.integrate import solve_ivp

from rna_bullet.grid import GridSpec
from rna_bullet.planning import make_planner
from rna_bullet.planning.avoidance import PLAN_HORIZON
from rna_bullet.planning.base import FREE, OCCUPIED, MovingObstacle, PlannerConfig, TurnModel
from rna_bullet.planning.prediction import (
    ESCAPE_HORIZON,
    ESCAPE_REACH,
    WAIT_HORIZON,
    clearance_of,
    escape_options,
    motion_along,
    predict,
    waiting_is_safe,
)

CELL, SPEED, RHO, MARGIN = 0.5, 0.5, 0.17, 0.05  # one straight step takes 1 s; ρ + margin < δ/2: no inflation
GRID = GridSpec(cell=CELL, shape=(1000, 1000))


def random_drive(rng) -> Drive:
    """A drive with a random turn law, reversing rule and acceleration; one in five turns and speeds up
    at once (the grid world). Rate limits low enough that max_rate/gain < done are included."""
    if rng.random() < 0.2:
        return Drive(SPEED)
    return Drive(SPEED, max_rate=float(rng.uniform(0.3, 3.0)), gain=float(rng.uniform(2.0, 8.0)),
                 done=math.radians(float(rng.uniform(2.0, 10.0))), reverse=bool(rng.random() < 0.7),
                 hysteresis=math.radians(float(rng.uniform(5.0, 60.0))),
                 acceleration=float(rng.uniform(0.5, 10.0)) if rng.random() < 0.85 else math.inf)


def turn_model(drive: Drive) -> TurnModel:
    return TurnModel(max_rate=drive.max_rate, gain=drive.gain, done=drive.done, reverse=drive.reverse,
                     hysteresis=drive.hysteresis)


def planner_config(drive: Drive, **kw) -> PlannerConfig:
    """The package's configuration for the same drive (the numbers only: nothing of it feeds the oracle)."""
    return PlannerConfig(cell=CELL, speed=drive.speed, robot_radius=RHO, safety_margin=MARGIN, turn=turn_model(drive),
                         acceleration=drive.acceleration, **kw)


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


def standing_point(rng, cell):
    """Where the robot stands in its cell: the centre half the time, else anywhere well inside it."""
    c = cell_centre(cell, CELL)
    if rng.random() < 0.5:
        return c
    return (c[0] + float(rng.uniform(-0.45, 0.45)) * CELL, c[1] + float(rng.uniform(-0.45, 0.45)) * CELL)


# --------------------------------------------------------------------------- the oracle itself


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


def test_windowed_closest_approach_equals_dense_sampling_of_both_times():
    """The robot against a mover met anywhere within ± half a window of times about the schedule: the oracle's
    quadratic-over-a-box least against sampling the time along the piece and the offset in the window densely."""
    rng = np.random.default_rng(17)
    for _ in range(400):
        p, v, q, u = (rng.uniform(-3, 3, 2) for _ in range(4))
        if rng.random() < 0.2:
            v = np.zeros(2)  # standing
        duration, half = float(rng.uniform(0.0, 3.0)), float(rng.uniform(0.0, 1.0))
        tau, dist = windowed_approach(p, v, q, u, duration, half)
        taus, offsets = np.meshgrid(np.linspace(0.0, duration, 401), np.linspace(-half, half, 401), indexing="ij")
        gaps = np.hypot(p[0] + v[0] * taus - q[0] - u[0] * (taus + offsets), p[1] + v[1] * taus - q[1] - u[1] * (taus + offsets))
        grid_step = (np.hypot(*(v - u)) * duration + np.hypot(*u) * 2 * half) / 400
        assert 0.0 <= tau <= duration
        assert gaps.min() >= dist - 1e-9  # nothing closer anywhere
        assert gaps.min() <= dist + grid_step + 1e-9  # and the sampling finds it


def test_oracle_turn_law_and_start_lag_equal_integrating_the_controller_and_the_acceleration():
    """The closed-form turn time against integrating dα/dt = −min(gain·α, max_rate) until α ≤ done, and the
    start lag against integrating the speed min(a·t, V_R) until a whole leg is covered; the turn angle on
    hand-worked headings (reversing only when that is better by the hysteresis)."""
    rng = np.random.default_rng(5)
    for _ in range(60):
        drive = random_drive(rng)
        if not math.isfinite(drive.max_rate):
            continue
        angle = float(rng.uniform(0.0, math.pi))

        def law(_t, a, drive=drive):
            return [-min(drive.gain * a[0], drive.max_rate)]

        def settled(_t, a, drive=drive):
            return a[0] - drive.done

        settled.terminal = True
        sol = solve_ivp(law, (0.0, 60.0), [angle], events=settled, rtol=1e-10, atol=1e-12, max_step=0.1)
        expected = float(sol.t_events[0][0]) if angle > drive.done else 0.0
        assert turn_seconds(drive, angle) == pytest.approx(expected, abs=1e-6)
    for acceleration in (0.5, 2.0, 5.0, 10.0):
        drive = Drive(SPEED, acceleration=acceleration)
        leg = 1.5  # longer than the speeding up (at most 0.25 m)
        t = np.linspace(0.0, 10.0, 200001)
        covered = np.concatenate([[0.0], np.cumsum(np.diff(t) * (np.minimum(acceleration * t[:-1], SPEED)
                                                                  + np.minimum(acceleration * t[1:], SPEED)) / 2)])
        arrival = float(np.interp(leg, covered, t))
        assert start_lag(drive) == pytest.approx(arrival - leg / SPEED, abs=1e-4)
    assert start_lag(Drive(SPEED)) == 0.0
    d = Drive(SPEED, max_rate=2.0)  # hysteresis 30°
    assert turn_angle(d, 0.0, math.radians(20)) == pytest.approx(math.radians(20))
    assert turn_angle(d, 0.0, math.radians(170)) == pytest.approx(math.radians(10))  # tail first
    assert turn_angle(d, 0.0, math.radians(-100)) == pytest.approx(math.radians(100))  # 80° is not 30° better
    assert turn_angle(d, math.radians(350), math.radians(10)) == pytest.approx(math.radians(20))
    assert turn_angle(Drive(SPEED, max_rate=2.0, reverse=False), 0.0, math.pi) == pytest.approx(math.pi)
    assert turn_seconds(Drive(SPEED), math.pi) == 0.0  # the grid world turns at once


# --------------------------------------------------------------------------- the package against the oracle


def test_the_package_turn_model_equals_the_turn_law():
    rng = np.random.default_rng(9)
    for _ in range(2000):
        drive = random_drive(rng)
        heading, direction = (float(v) for v in rng.uniform(-2 * math.pi, 2 * math.pi, 2))
        model = turn_model(drive)
        assert model.angle(heading, direction) == pytest.approx(turn_angle(drive, heading, direction), abs=1e-9)
        angle = float(rng.uniform(0.0, math.pi))
        assert model.seconds(angle) == pytest.approx(turn_seconds(drive, angle), abs=1e-9), drive


def test_predict_equals_the_closed_form_on_thousands_of_random_motions_with_turns():
    """Which movers collide, when (the closest approach on the first piece within collision distance,
    the distance's slack growing with the time ahead at the piece's end), how close, where the mover is
    then and which cell the robot holds, on 4000 random paths driven from where the robot stands by a
    random drive: turns toward the first leg and at bends, reversals, start lags, initial delays."""
    rng = np.random.default_rng(2025)
    counts = {"hit": 0, "miss": 0, "first turn": 0, "bend turn": 0, "reversed": 0, "lag": 0, "off centre": 0}
    for _ in range(4000):
        drive = random_drive(rng)
        start = (int(rng.integers(5, 20)), int(rng.integers(5, 20)))
        path = random_walk(rng, start, int(rng.integers(2, 9)))
        position = standing_point(rng, start)
        points = path_points(path, CELL, position)
        t0 = float(rng.uniform(0.0, 10.0))
        heading = float(rng.uniform(-math.pi, math.pi)) if rng.random() < 0.7 else None
        delay = float(rng.uniform(0.0, 1.0)) if rng.random() < 0.2 else 0.0
        centre = cell_centre(start, CELL)
        movers = [random_mover(rng, centre, t0) for _ in range(int(rng.integers(1, 4)))]
        segments = robot_motion(points, t0, drive, heading, delay)

        # what the drive does on this path, to show the cases are reached
        facing, nose_first = heading, replace(drive, reverse=False)
        for k, (a, b) in enumerate(itertools.pairwise(points)):
            direction = math.atan2(b[1] - a[1], b[0] - a[0])
            if facing is not None and turn_seconds(drive, turn_angle(drive, facing, direction)) > 0:
                counts["first turn" if k == 0 else "bend turn"] += 1
            if facing is not None and turn_angle(drive, facing, direction) < turn_angle(nose_first, facing, direction):
                counts["reversed"] += 1
            facing = direction
        counts["lag"] += start_lag(drive) > 0
        counts["off centre"] += position != centre

        expected, borderline = {}, False
        for k, m in enumerate(movers):
            per_piece = piece_margins(segments, m, RHO, MARGIN)
            borderline |= any(abs(d - thr) < 1e-7 for _, d, thr in per_piece)
            first = next(((s, t, d) for s, (t, d, thr) in enumerate(per_piece) if d < thr), None)
            if first is not None:
                expected[k] = first
        if borderline:
            continue
        cfg = planner_config(drive, shape=GRID.shape)
        got = predict(motion_along(np.asarray(points), t0, GRID, cfg, heading, delay), movers, RHO, MARGIN)
        assert {c.mover for c in got} == set(expected), (path, position, heading, drive, movers)
        assert [c.t for c in got] == sorted(c.t for c in got)
        counts["hit"] += len(expected)
        counts["miss"] += len(movers) - len(expected)
        for c in got:
            s, _, d = expected[c.mover]
            assert c.distance == pytest.approx(d, abs=1e-9), (c, d)
            # the time reported is one at which that least distance is reached (the least may hold over a stretch
            # of time: standing, or moving along the mover's line), on the first piece that comes within it
            m = movers[c.mover]
            p, v, ts, duration = segments[s]
            assert ts - 1e-9 <= c.t <= ts + duration + 1e-9
            at = (p[0] + v[0] * (c.t - ts), p[1] + v[1] * (c.t - ts))
            half = window(ts + duration - t0)
            offsets = np.linspace(-half, half, 2001)
            centres = np.array([m.position]) + np.array([m.velocity]) * (c.t + offsets - m.t)[:, None]
            assert float(np.hypot(*(centres - at).T).min()) == pytest.approx(d, abs=2e-3 * max(half, 1e-3) + 1e-9)
            assert c.position == pytest.approx((m.position[0] + m.velocity[0] * (c.t - m.t), m.position[1] + m.velocity[1] * (c.t - m.t)),
                                               abs=1e-9)
            # the robot is then on piece s, nearer (in time) to one of its ends: the cell holding that end is reported
            ends = [p, (p[0] + v[0] * duration, p[1] + v[1] * duration)]
            cells = [(math.floor(e[0] / CELL), math.floor(e[1] / CELL)) for e in ends]
            assert c.cell in cells
            if abs((c.t - ts) - (ts + duration - c.t)) > 1e-9:
                assert c.cell == cells[0 if c.t - ts < ts + duration - c.t else 1]
    assert counts["hit"] > 1000 and counts["miss"] > 1000, counts
    assert min(counts["first turn"], counts["bend turn"], counts["reversed"], counts["lag"], counts["off centre"]) > 500, counts


def test_clearance_and_waiting_safety_equal_the_closed_form():
    rng = np.random.default_rng(11)
    for _ in range(2000):
        a = (int(rng.integers(5, 20)), int(rng.integers(5, 20)))
        di, dj = list(MOVE_RULES[8])[int(rng.integers(8))] if rng.random() < 0.8 else (0, 0)
        b = (a[0] + di, a[1] + dj)
        t0, dwell = float(rng.uniform(0, 10)), float(rng.uniform(0, 3))
        delay = float(rng.uniform(0, 2)) if rng.random() < 0.5 and b != a else 0.0
        start, end = standing_point(rng, a), cell_centre(b, CELL)
        movers = [random_mover(rng, start, t0) for _ in range(int(rng.integers(1, 4)))]
        duration = math.dist(start, end) / SPEED
        pieces = [(start, (0.0, 0.0), t0, delay),
                  (start, ((end[0] - start[0]) / max(duration, 1e-12), (end[1] - start[1]) / max(duration, 1e-12)),
                   t0 + delay, duration),
                  (end, (0.0, 0.0), t0 + delay + duration, dwell)]
        expected = least_margin(judged_pieces([p for p in pieces if p[3] > 0] or pieces[:1], t0), movers, RHO, MARGIN, t0)
        got = clearance_of(start, end, t0, duration, dwell, movers, RHO, MARGIN, delay)
        assert got == pytest.approx(expected, abs=1e-9)
        stay = least_margin(robot_motion([start], t0, Drive(SPEED), until=t0 + WAIT_HORIZON), movers, RHO, MARGIN)
        if abs(stay) > 1e-9:
            assert waiting_is_safe(a, t0, WAIT_HORIZON, movers, GRID, RHO, MARGIN, start) == (stay > 0)


def test_escape_options_are_the_ones_the_rule_allows():
    """The package's escape cells against the oracle's enumeration (reach along each legal move, along the
    heading both ways, the straight line over free cells only) on random cluttered grids and poses."""
    rng = np.random.default_rng(13)
    for cell in (0.5, 0.15):
        for _ in range(250):
            occ = rng.random((16, 16)) < rng.uniform(0.05, 0.4)
            robot = (int(rng.integers(16)), int(rng.integers(16)))
            occ[robot] = False
            c = cell_centre(robot, cell)
            position = (c[0] + float(rng.uniform(-0.45, 0.45)) * cell, c[1] + float(rng.uniform(-0.45, 0.45)) * cell)
            heading = float(rng.uniform(-math.pi, math.pi)) if rng.random() < 0.8 else None
            cfg = PlannerConfig(cell=cell, shape=occ.shape)
            got = escape_options(cfg, occ, (0, 0), robot, np.asarray(position), heading)
            assert sorted(got) == escape_choices(occ, robot, position, heading, cell, ESCAPE_REACH), (robot, position, heading)


# --------------------------------------------------------------------------- the planners' decisions


def scene(rng):
    """A random cluttered memory, a robot and goal, and 1-4 movers, one of them usually aimed at the robot."""
    shape = (int(rng.integers(12, 30)), int(rng.integers(12, 30)))
    occ = rng.random(shape) < 0.12
    robot = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
    goal = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
    occ[robot] = occ[goal] = False
    t = float(rng.uniform(0, 2))
    centre = cell_centre(robot, CELL)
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


def plan_is_clear(plan, position, t, drive, heading, movers) -> bool:
    """A timed plan driven by the documented drive from where the robot stands, waiting where it says until it
    says, then standing at its end until it ends: clear of every mover by the closed form?"""
    points = [position, *[tuple(q) for q in plan.points[1:]]]
    motion = robot_motion(points, t, drive, heading, not_before=list(plan.leaves[:-1]), until=float(plan.leaves[-1]))
    return least_margin(motion, movers, RHO, MARGIN) > 0


@pytest.mark.parametrize("name", ["rna", "rna-paper", "dstar-lite", "astar-oracle"])
def test_every_decision_is_safe_by_the_closed_form_on_every_branch(name):
    """With a random drive and the robot standing anywhere in its cell: move along the planner's path: the
    whole path, driven from where it stands (its turns and start lags included), then standing at its end to
    PLAN_HORIZON (unless it ends at the goal), keeps every mover beyond collision distance; a timed plan
    (planning/safe_interval.py) keeps half a cell from every occupied cell, and when it says it is clear its
    whole motion, waits included, does, and the step taken is its first; wait: standing there for WAIT_HORIZON does; evade (no plan at all, and waiting is
    unsafe by the oracle too): the escape taken keeps the largest closed-form margin over ESCAPE_HORIZON of
    standing and every escape the rule allows (ESCAPE_REACH along each legal move and along the heading both
    ways, over free cells), each driven as the drive says."""
    rng = np.random.default_rng({"rna": 1, "rna-paper": 2, "dstar-lite": 3, "astar-oracle": 4}[name])
    branches = {"move": 0, "timed": 0, "timed, none clear": 0, "wait": 0, "evade": 0, "evade by driving": 0}
    for _ in range(150):
        occ, robot, goal, movers, t, heading = scene(rng)
        drive = random_drive(rng)
        position = standing_point(rng, robot)
        planner = make_planner(name, planner_config(drive, shape=occ.shape, visual_range=5), true_static=occ)
        d = planner.decide(np.where(occ, OCCUPIED, FREE).astype(np.uint8), robot, goal, movers, t, heading, position)
        if d.status in ("arrived", "unreachable"):
            continue
        if d.timed:
            plan = planner.commitment.plan
            assert plan is not None and plan.cells[0] == robot, d
            if d.status == "move":
                assert d.next_cell == plan.cells[1] and d.path[0] == robot, (d, plan)
            # its moves keep the robot off every occupied cell at least as far as a straight move along a wall
            # does (half a cell), knight's moves included
            assert wall_gap([cell_centre(c, CELL) for c in plan.cells], occ, CELL) >= CELL / 2 - 1e-9, (d, plan)
            if plan.clear:
                branches["timed"] += 1
                assert plan_is_clear(plan, position, t, drive, heading, movers), (d, plan)
            else:
                branches["timed, none clear"] += 1
        elif not d.evaded and d.status == "move":
            branches["move"] += 1
            assert d.path[0] == robot and d.path[1] == d.next_cell
            until = None if d.path[-1] == goal else t + PLAN_HORIZON
            motion = robot_motion(path_points(d.path, CELL, position), t, drive, heading, until=until)
            assert least_margin(motion, movers, RHO, MARGIN) > 0, d
        elif not d.evaded:
            branches["wait"] += 1
            stay = robot_motion([position], t, drive, until=t + WAIT_HORIZON)
            assert least_margin(stay, movers, RHO, MARGIN) > 0, d
        else:
            branches["evade"] += 1
            assert least_margin(robot_motion([position], t, drive, until=t + WAIT_HORIZON), movers, RHO, MARGIN) <= 0

            def margin(c, robot=robot, t=t, movers=movers, heading=heading, drive=drive, position=position):
                points = [position] if c == robot else [position, cell_centre(c, CELL)]
                return least_margin(robot_motion(points, t, drive, heading, until=t + ESCAPE_HORIZON), movers, RHO, MARGIN)

            options = [robot, *escape_choices(occ, robot, position, heading, CELL, ESCAPE_REACH)]
            chosen = d.next_cell if d.status == "move" else robot
            branches["evade by driving"] += chosen != robot
            assert chosen in options, d
            assert margin(chosen) >= max(margin(c) for c in options) - 1e-9, d
    assert branches["move"] >= 30 and branches["timed"] >= 15, branches
