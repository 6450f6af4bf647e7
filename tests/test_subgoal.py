"""Sub-goal mapping (paper Section 3.1) and the incrementally repaired distance field h."""

from __future__ import annotations

import numpy as np
import pytest
from oracles import distances_from

from rna_bullet.planning.base import FREE, OCCUPIED, PlannerConfig
from rna_bullet.planning.rna import RNAPlanner
from rna_bullet.planning.subgoal import DistanceField, local_view, memory_subgoal, paper_subgoal, window

R = 3


def view_of(blocked: np.ndarray, robot, r=R, vd_shape="square"):
    lo, hi = window(blocked.shape, robot, r)
    return local_view(blocked[lo[0]:hi[0], lo[1]:hi[1]].copy(), lo, blocked.shape, robot, r, vd_shape)


def paper(blocked, robot, goal, r=R, vd_shape="square"):
    v = view_of(blocked, robot, r, vd_shape)
    return paper_subgoal(v, goal, r, vd_shape, v.blocked, 8)


def reference_h(blocked: np.ndarray, goal, neighbourhood=8) -> np.ndarray:
    """h from scratch by the independent oracle (tests/oracles.py: its own move table, scipy's Dijkstra)."""
    return distances_from(blocked, goal, neighbourhood)


def test_paper_rule_goal_inside_vd_is_the_target():
    blocked = np.zeros((20, 20), dtype=bool)
    s = paper(blocked, (10, 10), (12, 8))
    assert s.cell == (12, 8) and s.rule == "goal"


def test_paper_rule_goal_outside_maps_to_first_ring_cell_on_the_line():
    blocked = np.zeros((30, 30), dtype=bool)
    assert paper(blocked, (10, 10), (25, 10)).cell == (14, 10)  # Chebyshev r + 1 straight east
    assert paper(blocked, (10, 10), (20, 20)).cell == (14, 14)  # on the diagonal
    s = paper(blocked, (10, 10), (25, 15)).cell  # slope 1/3: row 10 + round(4/3) = 11
    assert s == (14, 11)


def test_paper_rule_circle_vd_subgoal_is_just_outside_the_circle():
    blocked = np.zeros((30, 30), dtype=bool)
    s = paper(blocked, (10, 10), (25, 10), r=3, vd_shape="circle").cell
    assert s == (14, 10)
    s = paper(blocked, (10, 10), (25, 25), r=3, vd_shape="circle").cell
    assert (s[0] - 10) ** 2 + (s[1] - 10) ** 2 > 9 and s[0] == s[1]


def test_paper_rule_occupied_subgoal_moves_to_the_nearest_ring_cell_in_angle():
    blocked = np.zeros((30, 30), dtype=bool)
    blocked[14, 10] = True
    s = paper(blocked, (10, 10), (25, 10))
    assert s.rule == "angle" and s.cell in {(14, 9), (14, 11)}
    blocked[14, 9] = blocked[14, 11] = True
    assert paper(blocked, (10, 10), (25, 10)).cell in {(14, 8), (14, 12)}


def test_paper_rule_subgoal_off_the_field_moves_to_the_nearest_in_field_ring_cell():
    blocked = np.zeros((12, 30), dtype=bool)
    # robot 2 cells from the field's lower x edge; the line toward the goal leaves the field at (-2, 10)
    s = paper(blocked, (2, 10), (-40, 12))
    assert s.raw == (-2, 10) and s.rule == "field-edge"
    # the in-field ring cells nearest to (-2, 10) are the two ring corners' neighbours on the edge
    assert s.cell in {(0, 6), (0, 14)}


def test_paper_rule_border_unreachable_in_goal_direction_takes_another_ring_cell():
    blocked = np.zeros((30, 30), dtype=bool)
    blocked[12, 5:16] = True  # a wall inside VD, across the goal's direction, longer than VD
    s = paper(blocked, (10, 10), (25, 10))
    assert s.rule == "angle"
    v = view_of(blocked, (10, 10))
    # the chosen ring cell is reachable inside VD: MSAC confirms
    from rna_bullet.planning.msac import msac

    dom = v.vd.copy()
    dom[v.local(s.cell)] = True
    assert msac(v.blocked, v.local((10, 10)), v.local(s.cell), 8, domain=dom).path
    assert s.cell[0] <= 11  # the cells beyond the wall cannot be reached inside VD


def test_paper_rule_no_working_ring_cell_gives_none():
    blocked = np.zeros((30, 30), dtype=bool)
    blocked[8:13, 8] = blocked[8:13, 12] = blocked[8, 8:13] = blocked[12, 8:13] = True  # the robot is boxed in
    assert paper(blocked, (10, 10), (25, 10)).cell is None


def _explore(planner: RNAPlanner, true_occ: np.ndarray, start, goal, r: int, steps: int):
    memory = np.zeros(true_occ.shape, dtype=np.uint8)
    robot = start
    visited = [robot]
    for s in range(steps):
        lo = (max(robot[0] - r, 0), max(robot[1] - r, 0))
        win = true_occ[lo[0]:robot[0] + r + 1, lo[1]:robot[1] + r + 1]
        memory[lo[0]:robot[0] + r + 1, lo[1]:robot[1] + r + 1] = np.where(win, OCCUPIED, FREE)
        d = planner.decide(memory, robot, goal, [], float(s))
        if d.status != "move":
            return d.status, visited
        assert not true_occ[d.next_cell]
        robot = d.next_cell
        visited.append(robot)
    return "timeout", visited


def test_memory_rule_goes_around_a_wall_larger_than_vd_where_the_paper_rule_is_trapped():
    occ = np.zeros((40, 40), dtype=bool)
    occ[20, 5:30] = True  # a U whose opening faces away from the goal
    occ[10:21, 29] = occ[10:21, 5] = True
    cfg = PlannerConfig(cell=0.5, shape=occ.shape, visual_range=4)
    status, _ = _explore(RNAPlanner(cfg, memory=True), occ, (5, 17), (35, 17), 4, 400)
    assert status == "arrived"
    status, visited = _explore(RNAPlanner(cfg, memory=False), occ, (5, 17), (35, 17), 4, 400)
    assert status == "timeout" and len(set(visited)) < 60  # the paper's rule cycles in the trap


def test_memory_rule_scores_ring_cells_with_h_not_only_the_goal_direction():
    blocked = np.zeros((30, 30), dtype=bool)
    blocked[15, 0:25] = True  # a long wall between robot and goal, its gap at the top (j >= 25)
    robot, goal = (10, 10), (20, 10)
    h = DistanceField(blocked, goal)
    v = view_of(blocked, robot)
    s = memory_subgoal(v, goal, h, v.blocked, 8)
    assert s.rule == "memory" and s.cell[1] == 14  # the top ring row, toward the gap
    assert paper(blocked, robot, goal).cell[1] < 14  # the paper's rule heads straight for the wall


def test_memory_rule_prefers_the_way_round_outside_vd_to_a_longer_way_to_a_goal_inside_vd():
    # A shelf between robot and goal; its near end lies inside VD, its far end just outside.
    blocked = np.zeros((30, 20), dtype=bool)
    blocked[10:18, 8] = True  # the shelf, along i, between the robot's row 10 and the goal's row 6
    robot, goal = (13, 10), (17, 6)
    h = DistanceField(blocked, goal)
    v = view_of(blocked, robot, r=4)
    s = memory_subgoal(v, goal, h, v.blocked, 8)
    # Inside VD (i from 9 to 17) the goal is reached only round the shelf's end at i = 9; out of
    # VD past its other end at i = 18 it is much closer: the rule must take that ring cell.
    assert s.rule == "memory" and s.cell[0] == 13 + 4 + 1
    _, _, length_inside = msac_length(v, goal)
    _, _, length_to_ring = msac_length(v, s.cell)
    assert length_to_ring + h.values(np.array([s.cell]))[0] < length_inside


def msac_length(view, target):
    from rna_bullet.planning.msac import msac_in_vd

    res = msac_in_vd(view.blocked, view.origin, view.vd, view.robot, target, 8)
    return res.path, res.meeting, res.length


def test_memory_rule_enclosed_goal_is_reported_unreachable():
    occ = np.zeros((30, 30), dtype=bool)
    occ[20:25, 20] = occ[20:25, 24] = occ[20, 20:25] = occ[24, 20:25] = True
    cfg = PlannerConfig(cell=0.5, shape=occ.shape, visual_range=3)
    status, _ = _explore(RNAPlanner(cfg, memory=True), occ, (3, 3), (22, 22), 3, 300)
    assert status == "unreachable"


@pytest.mark.parametrize("neighbourhood", [8, 4])
def test_distance_field_after_random_changes_equals_a_from_scratch_dijkstra(neighbourhood):
    rng = np.random.default_rng(99 + neighbourhood)
    for _ in range(60):
        nx, ny = (int(v) for v in rng.integers(3, 28, size=2))
        goal = (int(rng.integers(nx)), int(rng.integers(ny)))
        blocked = rng.random((nx, ny)) < rng.uniform(0.0, 0.3)
        h = DistanceField(blocked, goal, neighbourhood)
        for _ in range(12):
            np.testing.assert_allclose(h.as_array(), reference_h(blocked, goal, neighbourhood), atol=1e-9, rtol=0)
            blocked = blocked.copy()
            flip = rng.random((nx, ny)) < rng.uniform(0.0, 0.05)
            blocked[flip] = ~blocked[flip]
            if rng.random() < 0.3:  # a wall segment appears or vanishes
                i, j = int(rng.integers(nx)), int(rng.integers(ny))
                blocked[i:i + 1, j:j + 6] = rng.random() < 0.7
            if rng.random() < 0.5:  # tell it where to look, sometimes
                ci, cj = np.nonzero(np.ones((nx, ny), dtype=bool))
                h.update(blocked, np.stack([ci, cj], axis=1))
            else:
                h.update(blocked)
        np.testing.assert_allclose(h.as_array(), reference_h(blocked, goal, neighbourhood), atol=1e-9, rtol=0)


def test_distance_field_big_batches_are_rebuilt_and_still_exact():
    rng = np.random.default_rng(5)
    blocked = np.zeros((40, 40), dtype=bool)
    h = DistanceField(blocked, (3, 4))
    blocked = rng.random((40, 40)) < 0.3  # far more than REBUILD_FRACTION of the cells change at once
    blocked[3, 4] = False
    h.update(blocked)
    np.testing.assert_allclose(h.as_array(), reference_h(blocked, (3, 4)), atol=1e-9, rtol=0)


def test_distance_field_repair_touches_few_cells_for_a_local_change():
    blocked = np.zeros((300, 300), dtype=bool)
    h = DistanceField(blocked, (250, 250))
    before = h.as_array()
    blocked = blocked.copy()
    blocked[40:45, 60] = True  # far from the goal: only its shadow changes
    h.update(blocked)
    after = h.as_array()
    changed = np.count_nonzero(np.abs(after - before) > 1e-12)
    assert 0 < changed < 2000
    np.testing.assert_allclose(after, reference_h(blocked, (250, 250)), atol=1e-9, rtol=0)
