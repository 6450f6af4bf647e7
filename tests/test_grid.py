"""The grid module's cell-set operations against independent oracles."""

from collections import deque

import numpy as np
import pytest

from rna_bullet.grid import BLOCK_3X3, component, inflate


def bfs_component(free: np.ndarray, seed) -> np.ndarray:
    """Oracle: the 4-connected component by breadth-first search."""
    out = np.zeros_like(free, dtype=bool)
    if not free[seed]:
        return out
    out[seed] = True
    todo = deque([seed])
    while todo:
        i, j = todo.popleft()
        for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if 0 <= a < free.shape[0] and 0 <= b < free.shape[1] and free[a, b] and not out[a, b]:
                out[a, b] = True
                todo.append((a, b))
    return out


@pytest.mark.parametrize("density", [0.3, 0.55, 0.8])
def test_component_is_the_seeds_4_connected_free_cells(density):
    rng = np.random.default_rng(7)
    for _ in range(200):
        shape = tuple(int(n) for n in rng.integers(1, 30, 2))
        free = rng.random(shape) < density
        seed = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
        assert np.array_equal(component(free, seed), bfs_component(free, seed))


def test_component_of_a_spiral_follows_every_turn():
    free = np.zeros((11, 11), dtype=bool)
    free[1, 1:10] = free[1:10, 9] = free[9, 1:10] = free[3:10, 1] = free[3, 1:8] = free[3:8, 7] = free[7, 3:8] = True
    got = component(free, (1, 1))
    assert np.array_equal(got, free)  # one winding corridor: every free cell is reached
    assert not component(~free & False, (0, 0)).any()


def test_3x3_inflation_reaches_the_eight_neighbours_only():
    occ = np.zeros((7, 7), dtype=bool)
    occ[3, 3] = True
    grown = inflate(occ, BLOCK_3X3)
    assert grown.sum() == 9 and grown[2:5, 2:5].all()
