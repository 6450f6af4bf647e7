"""MSAC (paper Section 4) against an independent shortest-path oracle: scipy's Dijkstra."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from rna_bullet.planning.msac import msac


def oracle_distance(blocked: np.ndarray, start, goal, neighbourhood: int, domain=None) -> float:
    """Shortest start→goal length on the grid graph, built here with plain padded slicing.

    Nodes: free cells (inside ``domain`` when given). Edges: the 4 straight moves
    (cost 1) and, for 8-connectivity, the diagonal ones (cost √2) whose two side
    cells are both free (no corner cutting; the side cells need not be in the domain).
    """
    nx, ny = blocked.shape
    stand = ~blocked if domain is None else (~blocked & domain)
    free_p = np.zeros((nx + 2, ny + 2), dtype=bool)
    free_p[1:-1, 1:-1] = ~blocked
    stand_p = np.zeros((nx + 2, ny + 2), dtype=bool)
    stand_p[1:-1, 1:-1] = stand
    index = np.arange(nx * ny).reshape(nx, ny)
    offsets = [(1, 0), (-1, 0), (0, 1), (0, -1)]
    if neighbourhood == 8:
        offsets += [(1, 1), (1, -1), (-1, 1), (-1, -1)]
    rows, cols, weights = [], [], []
    for di, dj in offsets:
        ok = stand & stand_p[1 + di:1 + di + nx, 1 + dj:1 + dj + ny]
        if di and dj:
            ok &= free_p[1 + di:1 + di + nx, 1:1 + ny] & free_p[1:1 + nx, 1 + dj:1 + dj + ny]
        src = index[ok]
        rows.append(src)
        cols.append(src + di * ny + dj)
        weights.append(np.full(src.size, math.sqrt(2.0) if di and dj else 1.0))
    graph = csr_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(nx * ny, nx * ny))
    if blocked[start] or blocked[goal] or not (stand[start] and stand[goal]):
        return math.inf
    return float(dijkstra(graph, indices=start[0] * ny + start[1])[goal[0] * ny + goal[1]])


def assert_valid_path(result, blocked, start, goal, neighbourhood, domain=None):
    path = result.path
    assert path[0] == start and path[-1] == goal
    total = 0.0
    for (i, j) in path:
        assert not blocked[i, j]
        if domain is not None:
            assert domain[i, j]
    for (i0, j0), (i1, j1) in itertools.pairwise(path):
        di, dj = i1 - i0, j1 - j0
        assert max(abs(di), abs(dj)) == 1, "path not connected"
        if di and dj:
            assert neighbourhood == 8, "diagonal step in a 4-neighbourhood"
            assert not blocked[i0 + di, j0] and not blocked[i0, j0 + dj], "diagonal step cuts a corner"
            total += math.sqrt(2.0)
        else:
            total += 1.0
    assert total == pytest.approx(result.length, abs=1e-9)
    assert result.meeting in path


def random_case(rng: np.random.Generator):
    nx, ny = (int(v) for v in rng.integers(5, 42, size=2))
    blocked = rng.random((nx, ny)) < rng.uniform(0.0, 0.45)
    start = (int(rng.integers(nx)), int(rng.integers(ny)))
    goal = (int(rng.integers(nx)), int(rng.integers(ny)))
    blocked[start] = blocked[goal] = False
    wall = rng.random()
    if wall < 0.1 or 0.2 <= wall < 0.25:  # wall the start (or, second branch, the goal) in
        ci, cj = start if wall < 0.1 else goal
        blocked[max(ci - 1, 0):ci + 2, max(cj - 1, 0):cj + 2] = True
        blocked[ci, cj] = False
    neighbourhood = 8 if rng.random() < 0.6 else 4
    return blocked, start, goal, neighbourhood


def test_msac_length_equals_scipy_dijkstra_on_1200_random_grids():
    rng = np.random.default_rng(20240601)
    found = missing = 0
    for _ in range(1200):
        blocked, start, goal, neighbourhood = random_case(rng)
        expected = oracle_distance(blocked, start, goal, neighbourhood)
        result = msac(blocked, start, goal, neighbourhood)
        if math.isinf(expected):
            missing += 1
            assert result.path == () and math.isinf(result.length) and result.meeting is None
        else:
            found += 1
            assert result.length == pytest.approx(expected, abs=1e-9)
            assert_valid_path(result, blocked, start, goal, neighbourhood)
            assert result.cells_marked == len(result.marked) >= len(path_cells := set(result.path))
            assert path_cells <= {tuple(c) for c in result.marked.tolist()}
    # The generator must exercise both outcomes substantially.
    assert found > 600 and missing > 100


def test_msac_respects_the_search_domain_but_judges_corners_on_obstacles_only():
    rng = np.random.default_rng(7)
    for _ in range(300):
        blocked, start, goal, neighbourhood = random_case(rng)
        domain = rng.random(blocked.shape) < 0.85
        domain[start] = domain[goal] = True
        expected = oracle_distance(blocked, start, goal, neighbourhood, domain)
        result = msac(blocked, start, goal, neighbourhood, domain=domain)
        if math.isinf(expected):
            assert result.path == ()
        else:
            assert result.length == pytest.approx(expected, abs=1e-9)
            assert_valid_path(result, blocked, start, goal, neighbourhood, domain)


def test_msac_corner_of_the_domain_is_reached_diagonally_when_no_obstacle_is_cut():
    # Domain: the 3x3 square; the goal is the diagonal cell just outside it (like a ring-corner sub-goal).
    blocked = np.zeros((5, 5), dtype=bool)
    domain = np.zeros((5, 5), dtype=bool)
    domain[0:3, 0:3] = True
    domain[3, 3] = True
    result = msac(blocked, (1, 1), (3, 3), 8, domain=domain)
    assert result.path == ((1, 1), (2, 2), (3, 3))
    blocked[3, 2] = True  # now the last diagonal step would clip an obstacle
    assert msac(blocked, (1, 1), (3, 3), 8, domain=domain).path == ()


def test_msac_start_equal_goal_is_a_one_cell_path_of_length_zero():
    result = msac(np.zeros((4, 4), dtype=bool), (2, 1), (2, 1))
    assert result.path == ((2, 1),) and result.length == 0.0 and result.meeting == (2, 1)


def test_msac_blocked_start_or_goal_has_no_path():
    blocked = np.zeros((6, 6), dtype=bool)
    blocked[0, 0] = blocked[5, 5] = True
    for s, g in (((0, 0), (3, 3)), ((3, 3), (5, 5)), ((0, 0), (0, 0))):
        result = msac(blocked, s, g)
        assert result.path == () and math.isinf(result.length)


def test_msac_goes_around_a_wall_with_the_optimal_length():
    blocked = np.zeros((9, 9), dtype=bool)
    blocked[4, 0:8] = True  # a wall with its gap at the top row
    result = msac(blocked, (0, 0), (8, 0))
    assert result.length == pytest.approx(oracle_distance(blocked, (0, 0), (8, 0), 8), abs=1e-12)
    assert (4, 8) in result.path


def test_msac_cells_outside_the_grid_raise():
    with pytest.raises(ValueError):
        msac(np.zeros((3, 3), dtype=bool), (0, 0), (3, 0))
