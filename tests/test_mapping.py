"""The exact grid traversal and the memory grid (ALGORITHM.md Section 2)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from rna_bullet.grid import GridSpec, traverse_rays
from rna_bullet.perception.mapping import MemoryGrid
from rna_bullet.planning.base import FREE, OCCUPIED, UNKNOWN


def _segment_meets_open_square(p, q, lo, hi) -> bool:
    """Liang–Barsky: does the segment p→q meet the open square (lo, hi)?"""
    t0, t1 = 0.0, 1.0
    d = q - p
    for a in range(2):
        if d[a] == 0.0:
            if not (lo[a] < p[a] < hi[a]):
                return False
            continue
        ta, tb = (lo[a] - p[a]) / d[a], (hi[a] - p[a]) / d[a]
        t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
    return t1 - t0 > 1e-12


def test_traversal_visits_exactly_the_cells_each_segment_crosses_in_order():
    rng = np.random.default_rng(1)
    grid = GridSpec(cell=0.5, shape=(20, 14))
    origin = rng.uniform([0.2, 0.2], [9.8, 6.8])
    ends = rng.uniform([0.01, 0.01], [9.99, 6.99], size=(300, 2))
    cells = traverse_rays(grid, origin, ends)
    for k in range(len(ends)):
        sel = cells.ray == k
        got = list(zip(cells.i[sel].tolist(), cells.j[sel].tolist()))
        want = {
            (i, j)
            for i in range(grid.shape[0])
            for j in range(grid.shape[1])
            if _segment_meets_open_square(origin, ends[k], np.array([i, j]) * 0.5, (np.array([i, j]) + 1) * 0.5)
        }
        assert set(got) == want, k
        assert len(got) == len(want)  # no cell twice
        assert got[0] == grid.cell_of(origin) and got[-1] == grid.cell_of(ends[k])
        steps = np.abs(np.diff(np.array(got), axis=0)).sum(axis=1)
        assert np.all(steps == 1)  # a 4-connected walk: the visiting order
        assert cells.last[sel].tolist() == [False] * (len(got) - 1) + [True]


def test_traversal_of_axis_parallel_rays_and_rays_leaving_the_grid():
    grid = GridSpec(cell=1.0, shape=(5, 5))
    origin = np.array([2.5, 2.5])
    ends = np.array([[2.5, 2.5], [4.9, 2.5], [2.5, 0.1], [7.5, 2.5], [-3.0, -3.0]])
    cells = traverse_rays(grid, origin, ends)
    by_ray = [list(zip(cells.i[cells.ray == k].tolist(), cells.j[cells.ray == k].tolist())) for k in range(5)]
    assert by_ray[0] == [(2, 2)]
    assert by_ray[1] == [(2, 2), (3, 2), (4, 2)]
    assert by_ray[2] == [(2, 2), (2, 1), (2, 0)]
    assert by_ray[3] == [(2, 2), (3, 2), (4, 2)]  # clipped at the grid's edge
    assert not cells.last[cells.ray == 3].any()  # its end lies outside
    # through the corners (2,2)→(1,1)→(0,0): x steps first at each corner
    assert by_ray[4] == [(2, 2), (1, 2), (1, 1), (0, 1), (0, 0)]


@pytest.mark.parametrize("per_ray_origins", [False, True])
def test_box_walk_is_the_ordered_walk_in_one_box_with_nothing_left_out(per_ray_origins):
    """traverse_rays(in_box=True), which the map update reads, gives the cells of the ordered walk, ray by ray in
    visiting order (also off the grid, where the ordered walk drops them), on random segments, segments through
    exact cell corners (x steps first), axis-parallel ones and zero-length ones; its box is the least one holding them."""
    rng = np.random.default_rng(7)
    grid = GridSpec(cell=0.5, shape=(12, 9))
    big = GridSpec(cell=0.5, shape=(200, 200))  # the same cells, shifted so that none falls off: the ordered reference
    shift = np.array([50, 50])
    n = 240
    origin = rng.uniform([-1.0, -1.0], [7.0, 5.5], size=(n, 2)) if per_ray_origins else np.array([2.25, 1.75])
    ends = rng.uniform([-3.0, -3.0], [9.0, 7.5], size=(n, 2))
    o = np.broadcast_to(origin, (n, 2))
    ends[:40] = o[:40] + rng.integers(-6, 7, size=(40, 1)) * 0.5  # diagonals: through exact corners from corners or centres
    ends[40:60, 1] = o[40:60, 1]  # along x
    ends[60:80, 0] = o[60:80, 0]  # along y
    ends[80:85] = o[80:85]  # no length
    ends[85:90] = np.floor(ends[85:90] / 0.5) * 0.5  # ending on a corner
    walk = traverse_rays(grid, origin, ends, in_box=True)
    ref = traverse_rays(big, origin + shift * 0.5, ends + shift * 0.5)
    ri, rj = ref.i - shift[0], ref.j - shift[1]
    h, w = walk.shape
    assert (walk.origin[0], walk.origin[1]) == (int(ri.min()), int(rj.min()))
    assert (h, w) == (int(ri.max()) - walk.origin[0] + 1, int(rj.max()) - walk.origin[1] + 1)
    want = (ri - walk.origin[0]) * w + (rj - walk.origin[1])
    assert walk.flat.tolist() == want.tolist()  # ray by ray, in visiting order
    assert walk.end.tolist() == want[ref.last].tolist()
    assert ref.last.sum() == n


def _scan(origin, angles, ranges, hit):
    angles, ranges = np.asarray(angles, float), np.asarray(ranges, float)
    pts = np.asarray(origin) + ranges[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
    return SimpleNamespace(t=0.0, origin=tuple(origin), angles=angles, ranges=ranges, hit=np.asarray(hit), points=pts)


def test_hit_on_a_face_lying_on_a_cell_boundary_marks_the_cell_behind_it():
    grid = GridSpec(cell=0.5, shape=(10, 10))
    m = MemoryGrid(grid)
    # robot at (1.25, 1.25); a face at x = 3.0 (a cell boundary); one ray along +x, one along −x to x = 0.5
    m.update(_scan((1.25, 1.25), [0.0, np.pi], [1.75, 0.75], [True, True]))
    assert m.state[6, 2] == OCCUPIED and m.state[5, 2] == FREE  # x = 3.0 belongs to the box's cell 6
    assert m.state[0, 2] == OCCUPIED and m.state[1, 2] == FREE  # x = 0.5 seen from the right: cell 0
    assert m.state[2, 2] == FREE and m.state[7, 2] == UNKNOWN


def test_occupied_on_first_sight_and_cleared_once_rays_pass_through():
    grid = GridSpec(cell=0.5, shape=(10, 10))
    m = MemoryGrid(grid)
    ray = ([0.0], [2.0], [True])  # hit at x = 3.25: cell (6, 2)
    m.update(_scan((1.25, 1.25), *ray))
    assert m.state[6, 2] == OCCUPIED
    for _ in range(20):  # the obstacle stays long enough to saturate the evidence
        m.update(_scan((1.25, 1.25), *ray))
    n = m.scans_to_clear()
    for k in range(n):
        assert m.state[6, 2] == OCCUPIED, k
        m.update(_scan((1.25, 1.25), [0.0], [3.5], [False]))  # it has left: the ray passes through
    assert m.state[6, 2] == FREE
    assert n <= 5  # ≤ 0.5 s of scans at 10 Hz


def test_excluded_points_are_not_marked_but_their_rays_still_clear():
    grid = GridSpec(cell=0.5, shape=(10, 10))
    m = MemoryGrid(grid)
    m.update(_scan((1.25, 1.25), [0.0, np.pi / 2], [2.0, 2.0], [True, True]), exclude=np.array([0]))
    assert m.state[6, 2] == UNKNOWN and m.state[5, 2] == FREE
    assert m.state[2, 6] == OCCUPIED


def test_dropped_rays_carry_no_information():
    grid = GridSpec(cell=0.5, shape=(10, 10))
    m = MemoryGrid(grid)
    m.update(_scan((1.25, 1.25), [0.0], [2.0], [True]))
    m.update(_scan((1.25, 1.25), [0.0], [np.nan], [False]))
    assert m.state[6, 2] == OCCUPIED and m.evidence[6, 2] == pytest.approx(m.l_hit)


def _timed(scan, t):
    scan.t = t
    return scan


def test_planning_state_holds_a_cleared_cell_for_the_hold_per_occupied_scan_and_then_frees_it():
    grid = GridSpec(cell=0.5, shape=(10, 10))
    m = MemoryGrid(grid, hold=0.5, hold_max=20.0)
    hit, miss = ([0.0], [2.0], [True]), ([0.0], [3.5], [False])  # the hit cell is (6, 2)
    occupied_in, last, t = 0, None, 0.0
    for k in range(60):  # hit in 4 scans, then only passed through
        m.update(_timed(_scan((1.25, 1.25), *(hit if k < 4 else miss)), t))
        if m.state[6, 2] == OCCUPIED:
            occupied_in, last = occupied_in + 1, t
        elif last is not None:
            held = t < last + 0.5 * occupied_in - 1e-9  # 0.5 s for every scan it was occupied in
            assert m.planning_state[6, 2] == (OCCUPIED if held else FREE), (t, occupied_in)
        t += 0.1
    assert 4 <= occupied_in < 20 and m.planning_state[6, 2] == FREE  # it was held, then freed
    assert m.planning_state[5, 2] == FREE and m.planning_state[0, 0] == UNKNOWN  # elsewhere it follows the map


def test_a_released_cell_frees_at_once_for_the_planner():
    grid = GridSpec(cell=0.5, shape=(10, 10))
    m = MemoryGrid(grid, hold=0.5)
    hit, miss = ([0.0], [2.0], [True]), ([0.0], [3.5], [False])
    for k in range(10):
        m.update(_timed(_scan((1.25, 1.25), *hit), 0.1 * k))
    for k in range(10, 16):
        m.update(_timed(_scan((1.25, 1.25), *miss), 0.1 * k))
    assert m.state[6, 2] == FREE and m.planning_state[6, 2] == OCCUPIED
    m.release(np.array([[6, 2]]))  # a tracked mover stands there
    assert m.planning_state[6, 2] == FREE


def test_a_flickering_cell_stays_blocked_for_the_planner_while_it_keeps_being_hit():
    grid = GridSpec(cell=0.5, shape=(10, 10))
    m = MemoryGrid(grid, hold=0.5)
    hit, miss = ([0.0], [2.0], [True]), ([0.0], [3.5], [False])
    flickered = False
    for k in range(60):  # hit in 3 scans of every 8 (from one pose), grazed (passed) from the others
        scan = hit if k % 8 < 3 else miss
        m.update(_timed(_scan((1.25, 1.25), *scan), 0.1 * k))
        if k >= 3:
            assert m.planning_state[6, 2] == OCCUPIED, k
        flickered = flickered or (k >= 3 and m.state[6, 2] == FREE)
    assert flickered  # the map itself did flicker


def test_without_a_hold_the_planning_state_is_the_state():
    m = MemoryGrid(GridSpec(cell=0.5, shape=(4, 4)))
    assert m.planning_state is m.state
