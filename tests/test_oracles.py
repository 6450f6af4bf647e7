"""The tests' independent oracles (tests/oracles.py) on hand-worked cases, and the package's grid moves,
footprint inflation and inflated oracle lengths against them, on fine grids where the inflation is not empty."""

from __future__ import annotations

import math

import numpy as np
import pytest
from oracles import SQRT2, distances_from, inflate_disc, planning_blocked, shortest_length
from scipy.sparse.csgraph import dijkstra

from rna_bullet import bench
from rna_bullet.episode import run
from rna_bullet.grid import inflate, inflation_cells, inflation_offsets, move_graph
from rna_bullet.robot_model import RobotGeometry
from rna_bullet.world import static_occupancy, world_from_dict


def test_the_move_table_oracle_on_hand_worked_grids():
    open3 = np.zeros((3, 3), dtype=bool)
    assert shortest_length(open3, (0, 0), (2, 2)) == pytest.approx(2 * SQRT2)
    assert shortest_length(open3, (0, 0), (2, 2), 4) == 4.0
    centre = open3.copy()
    centre[1, 1] = True  # no corner cutting: every diagonal touches the centre, so round it in 4 straight steps
    assert shortest_length(centre, (0, 0), (2, 2)) == 4.0
    assert shortest_length(centre, (0, 0), (2, 0)) == 2.0
    wall = np.zeros((3, 3), dtype=bool)
    wall[1, :] = True
    assert math.isinf(shortest_length(wall, (0, 0), (2, 2)))
    assert math.isinf(shortest_length(centre, (0, 0), (1, 1)))  # a blocked goal
    assert np.isinf(distances_from(centre, (1, 1))).all()  # a blocked source reaches nothing


def test_the_disc_against_square_oracle_on_hand_worked_cells():
    one = np.zeros((11, 11), dtype=bool)
    one[5, 5] = True
    # 0.15 m cells, ρ + margin = 0.22 m: the 8 neighbours (their centres 0.075 m and 0.106 m from the
    # square) are reached; two cells away (0.225 m) is not.
    got = inflate_disc(one, 0.22, 0.15)
    assert got.sum() == 9 and got[4:7, 4:7].all()
    # 0.05 m cells: along an axis the gap is (|d| − ½)·δ, so |d| ≤ 4; at (4, 3) it is 0.215 m, at (4, 4) 0.247 m.
    big = np.zeros((21, 21), dtype=bool)
    big[10, 10] = True
    got = inflate_disc(big, 0.22, 0.05)
    assert got[14, 10] and not got[15, 10] and got[14, 13] and not got[14, 14] and got[13, 13]
    # a robot that fits its cell inflates nothing
    assert inflate_disc(one, 0.22, 0.5).sum() == 1


@pytest.mark.parametrize("radius, margin, cell", [(0.17, 0.05, 0.15), (0.17, 0.05, 0.05), (0.25, 0.05, 0.1),
                                                  (0.17, 0.2, 0.15), (0.3, 0.0, 0.2), (0.17, 0.05, 0.5)])
def test_package_inflation_equals_disc_against_square_geometry(radius, margin, cell):
    rng = np.random.default_rng(int(1000 * (radius + margin + cell)))
    reach = radius + margin
    for _ in range(5):
        occ = rng.random((int(rng.integers(20, 50)), int(rng.integers(20, 50)))) < rng.uniform(0.0, 0.05)
        expected = inflate_disc(occ, reach, cell)
        np.testing.assert_array_equal(inflate(occ, inflation_offsets(radius, margin, cell)), expected)
    # k, the relief radius round the goal, is the footprint's reach in cells
    one = np.zeros((41, 41), dtype=bool)
    one[20, 20] = True
    extent = int(np.abs(np.argwhere(inflate_disc(one, reach, cell)) - 20).max())
    assert inflation_cells(radius, margin, cell) == extent


@pytest.mark.parametrize("neighbourhood", [4, 8])
def test_package_move_graph_equals_the_move_table(neighbourhood):
    rng = np.random.default_rng(neighbourhood)
    for _ in range(40):
        blocked = rng.random((int(rng.integers(3, 25)), int(rng.integers(3, 25)))) < rng.uniform(0.0, 0.4)
        source = (int(rng.integers(blocked.shape[0])), int(rng.integers(blocked.shape[1])))
        blocked[source] = False
        ny = blocked.shape[1]
        got = dijkstra(move_graph(blocked, neighbourhood), indices=source[0] * ny + source[1]).reshape(blocked.shape)
        got[blocked] = np.inf
        expected = distances_from(blocked, source, neighbourhood)
        expected[blocked] = np.inf
        np.testing.assert_allclose(got, expected, atol=1e-9, rtol=0)


def fine_world(rng, cell: float, n: int = 60):
    """A field of n × n cells with random cell-aligned boxes; start and goal keep two cells of clearance."""
    occ = np.zeros((n, n), dtype=bool)
    boxes = []
    for _ in range(40):
        i, j = int(rng.integers(0, n - 3)), int(rng.integers(0, n - 3))
        w, h = int(rng.integers(1, 4)), int(rng.integers(1, 4))
        if (i < 6 and j < 6) or (i + w > n - 7 and j + h > n - 7):
            continue  # keep the corners of start and goal clear of the footprint
        occ[i:i + w, j:j + h] = True
        boxes.append({"center": [(i + w / 2) * cell, (j + h / 2) * cell], "size": [w * cell * 0.999, h * cell * 0.999]})
    size = n * cell
    world = world_from_dict({"size": [size, size], "cell": cell, "start": [2.5 * cell, 2.5 * cell],
                             "goal": [size - 2.5 * cell, size - 2.5 * cell], "box": boxes})
    return world, occ


@pytest.mark.parametrize("cell", [0.15, 0.1])
def test_inflated_oracle_length_on_a_fine_grid_equals_the_independent_one(cell):
    """bench.oracle_length and the astar-oracle's grid-mode walk on 0.15 m and 0.1 m worlds, where the
    footprint (ρ + 0.05 m margin = 0.22 m) blocks cells round every box, against the independent oracle."""
    rng = np.random.default_rng(int(cell * 100))
    rho = RobotGeometry.from_urdf().footprint_radius
    reach = rho + 0.05
    inflation_mattered = 0
    for _ in range(4):
        world, occ = fine_world(rng, cell)
        np.testing.assert_array_equal(static_occupancy(world), occ)  # the world is the grid it was built from
        blocked = planning_blocked(occ, world.start_cell, world.goal_cell, reach, cell, rho)
        expected = shortest_length(blocked, world.start_cell, world.goal_cell) * cell
        raw = shortest_length(occ, world.start_cell, world.goal_cell) * cell
        if not math.isfinite(expected):
            assert math.isinf(bench.oracle_length(world))
            continue
        inflation_mattered += expected > raw + 1e-9
        assert bench.oracle_length(world) == pytest.approx(expected, abs=1e-9)
        walk = run(world, "astar-oracle", mode="grid")
        assert walk.status == "arrived" and walk.path_length == pytest.approx(expected, abs=1e-9)
    assert inflation_mattered >= 2  # the inflation changed the optimum: the comparison bites


@pytest.mark.parametrize("cell", [0.05, 0.1, 0.15, 0.25, 0.5])
def test_the_planning_grid_blocks_exactly_the_cells_from_which_the_robot_reaches_the_field_edge(cell):
    """On an empty field, the blocked cells are those whose centre lies closer than the footprint radius
    to the field's boundary (a wall in physics), judged here from the cell centres' coordinates."""
    from rna_bullet.grid import inflate_except_goal, inflation_cells, inflation_offsets

    rho, margin, shape = 0.17, 0.1, (23, 17)
    goal = (11, 8)
    blocked = inflate_except_goal(np.zeros(shape, dtype=bool), inflation_offsets(rho, margin, cell), goal,
                                  field=shape, edge=inflation_cells(rho, 0.0, cell))
    i, j = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    x, y = (i + 0.5) * cell, (j + 0.5) * cell
    to_edge = np.minimum.reduce([x, shape[0] * cell - x, y, shape[1] * cell - y])
    assert np.array_equal(blocked, to_edge < rho)
