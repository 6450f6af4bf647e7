"""The D* Lite and A* oracle baselines against an independent shortest-path oracle.

The oracle (tests/oracles.py) is scipy.sparse.csgraph.dijkstra on a grid graph built from a move
table written in the test (straight 1, diagonal √2, no corner cutting), on occupancy inflated by
disc-versus-square geometry: it shares no code with the planners' grid, inflation or searches.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from oracles import Drive, footprint_cells, least_margin, move_is_legal, path_points, robot_motion, shortest_length
from oracles import planning_blocked as oracle_planning_blocked

from rna_bullet.planning.astar import AStarOraclePlanner
from rna_bullet.planning.base import FREE, OCCUPIED, UNKNOWN, MovingObstacle, PlannerConfig
from rna_bullet.planning.dstar_lite import DStarLite, DStarLitePlanner, path_length
from rna_bullet.planning.prediction import WAIT_HORIZON


def dijkstra_distance(blocked: np.ndarray, start, goal, neighbourhood: int) -> float:
    """Shortest path length in cells from start to goal, inf when there is none (the independent oracle)."""
    return shortest_length(blocked, start, goal, neighbourhood)


def assert_valid_path(path, blocked, start, goal, neighbourhood):
    assert path[0] == tuple(start) and path[-1] == tuple(goal)
    for a, b in itertools.pairwise(path):
        di, dj = b[0] - a[0], b[1] - a[1]
        assert max(abs(di), abs(dj)) == 1 and (neighbourhood == 8 or abs(di) + abs(dj) == 1)
        assert move_is_legal(blocked, a, b, neighbourhood), (a, b)


def random_memory(rng, shape, density):
    """A memory grid with unknown, free and occupied cells."""
    u = rng.random(shape)
    mem = np.full(shape, UNKNOWN, dtype=np.uint8)
    mem[u < 0.5] = FREE
    mem[u < density] = OCCUPIED
    return mem


def planning_blocked(memory, robot, goal, reach, cell, edge=0.0):
    """Unknown = free; occupied inflated by ρ + margin (disc against square), and the cells within ``edge`` (ρ)
    of the field's boundary, except within k cells of the goal; the robot's own cell never blocked."""
    return oracle_planning_blocked(memory == OCCUPIED, robot, goal, reach, cell, edge)


def test_dstar_lite_core_equals_dijkstra_under_incremental_changes_and_moves():
    rng = np.random.default_rng(20240601)
    checked = reachable = 0
    for _ in range(45):
        shape = tuple(int(v) for v in rng.integers(4, 28, size=2))
        nb = int(rng.choice([4, 8]))
        blocked = rng.random(shape) < rng.uniform(0.0, 0.45)
        start = tuple(int(v) for v in rng.integers(0, shape))
        goal = tuple(int(v) for v in rng.integers(0, shape))
        blocked[start] = False
        search = DStarLite(blocked.copy(), start, goal, nb)
        for step in range(6):
            expected = dijkstra_distance(blocked, start, goal, nb)
            got = search.distance
            if np.isinf(expected):
                assert np.isinf(got)
            else:
                assert got == pytest.approx(expected, abs=1e-9)
                path = search.path()
                assert_valid_path(path, blocked, start, goal, nb)
                assert path_length(path) == pytest.approx(expected, abs=1e-9)
                reachable += 1
            checked += 1
            # The robot moves one step (along its path, or anywhere nearby as after an evasion) ...
            path = search.path()
            if len(path) > 1 and rng.random() < 0.7:
                start = path[1]
            elif rng.random() < 0.5:
                start = tuple(int(v) for v in np.clip(np.array(start) + rng.integers(-2, 3, 2), 0, np.array(shape) - 1))
            # ... and the map changes in a few cells (blocked and unblocked, the goal included sometimes).
            for _k in range(int(rng.integers(1, 8))):
                c = tuple(int(v) for v in rng.integers(0, shape))
                blocked[c] = ~blocked[c]
            if rng.random() < 0.1:
                blocked[goal] = ~blocked[goal]
            blocked[start] = False
            search.update(blocked.copy(), start)
    assert checked >= 200
    assert reachable >= 100  # the comparison is not dominated by trivial "no path" cases


@pytest.mark.parametrize("radius, cell", [(0.17, 0.5), (0.17, 0.2), (0.25, 0.1)])
def test_dstar_lite_planner_distance_equals_dijkstra_on_inflated_memory(radius, cell):
    rng = np.random.default_rng(int(radius * 1000 + cell * 100))
    footprint = footprint_cells(radius + 0.05, cell)
    checked = 0
    for _ in range(8):
        shape = tuple(int(v) for v in rng.integers(12, 30, size=2))
        cfg = PlannerConfig(cell=cell, shape=shape, visual_range=4, robot_radius=radius, safety_margin=0.05)
        planner = DStarLitePlanner(cfg)
        memory = random_memory(rng, shape, 0.1 / footprint)
        goal = tuple(int(v) for v in rng.integers(0, shape))
        robot = tuple(int(v) for v in rng.integers(0, shape))
        memory[goal] = FREE
        for _step in range(5):
            d = planner.decide(memory, robot, goal, [], 0.0)
            blocked = planning_blocked(memory, robot, goal, radius + 0.05, cell, radius)
            expected = dijkstra_distance(blocked, robot, goal, cfg.neighbourhood)
            if robot == goal:
                assert d.status == "arrived"
                break
            if np.isinf(expected):
                assert d.status == "unreachable" and d.next_cell is None
                break
            assert d.status == "move"
            assert planner.search.distance == pytest.approx(expected, abs=1e-9)
            # The decision's path is the start of a shortest path: its length plus the rest is optimal.
            assert d.path[0] == robot and d.next_cell == d.path[1]
            rest = dijkstra_distance(blocked, d.path[-1], goal, cfg.neighbourhood)
            assert path_length(d.path) + rest == pytest.approx(expected, abs=1e-9)
            checked += 1
            robot = d.next_cell
            for _k in range(3):
                c = tuple(int(v) for v in rng.integers(0, shape))
                memory[c] = rng.choice([FREE, OCCUPIED, UNKNOWN], p=[0.4, 0.2, 0.4])
    assert checked >= 10


def test_dstar_lite_repairs_incrementally_while_sensing_far_fewer_expansions_than_from_scratch():
    """Each decision after the first repairs only what the newly sensed cells changed.

    The robot walks a random 150×150 world, sensing a 9×9 window each step;
    the incremental search must agree with Dijkstra and expand a small
    fraction of what a search from scratch on the same map expands.
    """
    shape = (150, 150)
    rng = np.random.default_rng(3)
    true = rng.random(shape) < 0.15
    start, goal = (3, 5), (140, 90)
    true[start] = true[goal] = False
    known = np.zeros(shape, dtype=bool)

    def sense(c, r=4):
        known[max(0, c[0] - r) : c[0] + r + 1, max(0, c[1] - r) : c[1] + r + 1] = True
        return true & known

    search = DStarLite(sense(start), start, goal, 8)
    first = search.last_expanded
    incremental, compared, scratch = [], [], []
    for step in range(40):
        path = search.path()
        assert len(path) > 1
        start = path[1]
        blocked = sense(start)
        search.update(blocked.copy(), start)
        incremental.append(search.last_expanded)
        if step % 2 == 0:  # a search from scratch on the same map, from the same cell
            compared.append(search.last_expanded)
            scratch.append(DStarLite(blocked.copy(), start, goal, 8).last_expanded)
        if step % 10 == 0:
            assert search.distance == pytest.approx(dijkstra_distance(blocked, start, goal, 8), abs=1e-9)
    assert first > 1000
    assert max(incremental) < first / 5
    assert sum(compared) < sum(scratch) / 20


def test_dstar_lite_reports_unreachable_for_an_enclosed_goal():
    shape = (20, 20)
    memory = np.full(shape, UNKNOWN, dtype=np.uint8)
    goal = (14, 12)
    memory[12:17, 10:15] = OCCUPIED
    memory[13:16, 11:14] = FREE  # the goal sits in a closed box, known from outside
    cfg = PlannerConfig(cell=0.5, shape=shape)
    planner = DStarLitePlanner(cfg)
    d = planner.decide(memory, (2, 2), goal, [], 0.0)
    assert d.status == "unreachable" and d.next_cell is None
    # Opening one wall cell makes it reachable again, incrementally.
    memory[12, 12] = FREE
    d = planner.decide(memory, (2, 2), goal, [], 0.0)
    assert d.status == "move"
    assert planner.search.distance == pytest.approx(
        dijkstra_distance(planning_blocked(memory, (2, 2), goal, cfg.robot_radius + cfg.safety_margin, cfg.cell), (2, 2), goal, 8)
    )


def test_dstar_lite_does_not_strand_a_robot_whose_cell_the_map_marks_occupied():
    shape = (10, 10)
    memory = np.full(shape, FREE, dtype=np.uint8)
    memory[4, 4] = OCCUPIED  # e.g. the trace of a mover that stood where the robot now is
    planner = DStarLitePlanner(PlannerConfig(cell=0.5, shape=shape))
    d = planner.decide(memory, (4, 4), (8, 8), [], 0.0)
    assert d.status == "move" and d.next_cell == (5, 5)


# --------------------------------------------------------------------------- A* oracle


@pytest.mark.parametrize("radius, cell", [(0.17, 0.5), (0.17, 0.2)])
def test_astar_oracle_path_is_optimal_on_the_true_inflated_grid(radius, cell):
    rng = np.random.default_rng(int(radius * 100 + cell * 10))
    footprint = footprint_cells(radius + 0.05, cell)
    checked = 0
    for _ in range(60):
        shape = tuple(int(v) for v in rng.integers(5, 30, size=2))
        nb = int(rng.choice([4, 8]))
        true = rng.random(shape) < rng.uniform(0.0, 0.35) / footprint
        robot = tuple(int(v) for v in rng.integers(0, shape))
        goal = tuple(int(v) for v in rng.integers(0, shape))
        cfg = PlannerConfig(cell=cell, shape=shape, neighbourhood=nb, robot_radius=radius, visual_range=5)
        planner = AStarOraclePlanner(cfg, true)
        memory = np.full(shape, UNKNOWN, dtype=np.uint8)  # the oracle ignores the robot's memory
        d = planner.decide(memory, robot, goal, [], 0.0)
        blocked = planning_blocked(np.where(true, OCCUPIED, FREE), robot, goal, radius + 0.05, cell, radius)
        expected = dijkstra_distance(blocked, robot, goal, nb)
        if robot == goal:
            assert d.status == "arrived"
            continue
        if np.isinf(expected):
            assert d.status == "unreachable" and d.next_cell is None
            continue
        full = planner.global_path(robot, goal)
        assert_valid_path(full, blocked, robot, goal, nb)
        assert path_length(full) == pytest.approx(expected, abs=1e-9)
        assert d.status == "move" and d.path == full[: len(d.path)] and d.next_cell == full[1]
        checked += 1
    assert checked >= 25


def test_astar_oracle_follows_its_cached_path_without_searching_again():
    shape = (40, 30)
    rng = np.random.default_rng(11)
    true = rng.random(shape) < 0.2
    robot, goal = (1, 1), (38, 27)
    true[robot] = true[goal] = False
    planner = AStarOraclePlanner(PlannerConfig(cell=0.5, shape=shape), true)
    memory = np.zeros(shape, dtype=np.uint8)
    walked = [robot]
    for _ in range(200):
        d = planner.decide(memory, robot, goal, [], 0.0)
        if d.status != "move":
            break
        robot = d.next_cell
        walked.append(robot)
    assert d.status == "arrived"
    assert planner.searches == 1
    expected = dijkstra_distance(planning_blocked(np.where(true, OCCUPIED, FREE), (1, 1), goal, 0.22, 0.5), (1, 1), goal, 8)
    assert path_length(walked) == pytest.approx(expected)


def test_astar_oracle_reports_unreachable_for_an_enclosed_goal():
    shape = (20, 20)
    true = np.zeros(shape, dtype=bool)
    true[12:17, 10:15] = True
    true[13:16, 11:14] = False
    planner = AStarOraclePlanner(PlannerConfig(cell=0.5, shape=shape), true)
    d = planner.decide(np.zeros(shape, dtype=np.uint8), (2, 2), (14, 12), [], 0.0)
    assert d.status == "unreachable" and d.next_cell is None


# --------------------------------------------------------------------------- moving obstacles


@pytest.mark.parametrize("make", ["dstar-lite", "astar-oracle"])
def test_baselines_replan_around_a_predicted_collision_with_a_mover(make):
    """A mover crossing the straight path is predicted; the chosen path keeps it beyond collision distance
    (judged by the closed form of tests/oracles.py), or waiting does."""
    shape = (24, 11)
    cfg = PlannerConfig(cell=0.5, shape=shape, visual_range=6, speed=0.5)
    robot, goal = (2, 5), (21, 5)
    memory = np.full(shape, FREE, dtype=np.uint8)
    planner = DStarLitePlanner(cfg) if make == "dstar-lite" else AStarOraclePlanner(cfg, np.zeros(shape, dtype=bool))
    # Without movers: the straight line along j = 5.
    plain = planner.decide(memory, robot, goal, [], 0.0)
    assert all(c[1] == 5 for c in plain.path)
    # A mover comes down across that line and reaches it at (3.25, 2.75) when the robot does (t ≈ 3 s).
    mover = MovingObstacle(position=(3.25, 2.75 + 0.4 * 3.0), velocity=(0.0, -0.4), radius=0.3, t=0.0)
    def margin(cells, until=None):
        motion = robot_motion(path_points(cells, cfg.cell), 0.0, Drive(cfg.speed), until=until)
        return least_margin(motion, [mover], cfg.robot_radius, cfg.safety_margin)

    assert margin(plain.path) < 0
    d = planner.decide(memory, robot, goal, [mover], 0.0)
    assert d.predicted_collisions and d.predicted_collisions[0].mover == 0
    if d.status == "move" and not d.evaded:
        assert d.path[0] == robot and d.path != plain.path
        assert margin(d.path) > 0
    else:
        assert d.status == "wait" and not d.evaded
        assert margin([robot], until=WAIT_HORIZON) > 0
