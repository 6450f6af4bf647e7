"""The footprint polygon on the grid (rna_bullet/footprint.py), judged by brute force: the rectangle placed at
finely spaced poses, its outline sampled every 2 mm, and the cells those points fall in. Plus the Jackal
at a gap, planned on the inscribed radius and checked with its polygon."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull, cKDTree

from rna_bullet.footprint import convex_hull, first_collision, path_collides, placed, poses_along, swept_cells, turn_collides
from rna_bullet.grid import GridSpec, inflate, inflation_offsets
from rna_bullet.planning.astar import astar
from rna_bullet.planning.dstar_lite import FlatGrid
from rna_bullet.robot_model import Footprint, load_model

JACKAL = load_model("jackal").outline
SPACING = 0.002  # metres between the brute force's sample points


def outline_points(fp: Footprint, spacing: float = SPACING) -> tuple[np.ndarray, np.ndarray]:
    """Points on the rectangle's outline and inside it, in the base frame, ``spacing`` apart."""
    hx, hy = fp.length / 2, fp.width / 2
    xs = np.linspace(-hx, hx, math.ceil(2 * hx / spacing) + 1)
    ys = np.linspace(-hy, hy, math.ceil(2 * hy / spacing) + 1)
    edge = np.vstack([np.column_stack([xs, np.full_like(xs, -hy)]), np.column_stack([xs, np.full_like(xs, hy)]),
                      np.column_stack([np.full_like(ys, -hx), ys]), np.column_stack([np.full_like(ys, hx), ys])])
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return edge + np.asarray(fp.offset), np.column_stack([gx.ravel(), gy.ravel()]) + np.asarray(fp.offset)


def fine_poses(poses, step: float = SPACING) -> list[np.ndarray]:
    """The motion between the poses (position and heading interpolated, the shorter turn), every ``step``
    metres of travel of the outline's farthest point."""
    out = [np.asarray(poses[0], dtype=float)]
    for a, b in itertools.pairwise(np.asarray(poses, dtype=float)):
        turn = math.remainder(b[2] - a[2], 2 * math.pi)
        n = max(1, math.ceil(max(math.dist(a[:2], b[:2]), abs(turn) * 0.34) / step))
        out += [a + (m / n) * np.array([b[0] - a[0], b[1] - a[1], turn]) for m in range(1, n + 1)]
    return out


def to_world(points: np.ndarray, pose) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return points @ np.array([[c, s], [-s, c]]) + np.asarray(pose[:2])


def brute_points(fp: Footprint, poses) -> np.ndarray:
    """Sample points of the swept region: the interior at the first pose and the outline at every fine pose
    (a point the moving rectangle covers either starts inside it or is crossed by its outline)."""
    edge, inner = outline_points(fp)
    fine = fine_poses(poses)
    return np.vstack([to_world(inner, fine[0])] + [to_world(edge, q) for q in fine])


def brute_cells(grid: GridSpec, points: np.ndarray) -> np.ndarray:
    out = np.zeros(grid.shape, dtype=bool)
    ij = np.floor(points / grid.cell).astype(int)
    on = (ij[:, 0] >= 0) & (ij[:, 0] < grid.shape[0]) & (ij[:, 1] >= 0) & (ij[:, 1] < grid.shape[1])
    out[ij[on, 0], ij[on, 1]] = True
    return out


def square_distance(grid: GridSpec, cell, points: np.ndarray) -> float:
    """Distance from the cell's square to the nearest point."""
    lo = np.asarray(cell, dtype=float) * grid.cell
    d = np.maximum(np.maximum(lo - points, points - (lo + grid.cell)), 0.0)
    return float(np.hypot(d[:, 0], d[:, 1]).min())


def assert_sweep_matches_brute_force(grid, fp, poses, slack: float):
    flagged = swept_cells(grid, fp, poses)
    points = brute_points(fp, poses)
    truth = brute_cells(grid, points)
    assert not (truth & ~flagged).any(), "a cell the rectangle covers was missed"
    extra = np.argwhere(flagged & ~truth)
    assert all(square_distance(grid, c, points) <= slack for c in extra), "a counted cell lies beyond the slack"
    return flagged, truth


GRID = GridSpec(cell=0.05, shape=(60, 60))


def test_a_straight_drive_counts_exactly_the_cells_the_moving_rectangle_covers():
    poses = [(1.2345, 0.9876, math.radians(17)), (2.1111, 1.2345, math.radians(17))]
    flagged, truth = assert_sweep_matches_brute_force(GRID, JACKAL, poses, slack=2 * SPACING)
    assert flagged.sum() <= truth.sum() + 6  # only slivers thinner than the sampling differ


def test_a_turn_on_the_spot_counts_the_cells_of_the_turning_rectangle_and_few_more():
    poses = [(1.5123, 1.4987, 0.1), (1.5123, 1.4987, 0.1 + math.radians(100))]
    sagitta = JACKAL.circumscribed_radius * (1 - math.cos(math.radians(5) / 2))
    flagged, truth = assert_sweep_matches_brute_force(GRID, JACKAL, poses, slack=math.sqrt(2) * sagitta + 2 * SPACING)
    assert flagged.sum() <= 1.05 * truth.sum()


def test_a_path_of_legs_and_turns_counts_what_the_rectangle_sweeps():
    path = [(0.8123, 0.7987), (1.9123, 0.7987), (1.9123, 2.1987), (0.9123, 2.6987)]
    poses = poses_along(path, start_yaw=math.radians(-30))
    assert poses[0][2] == pytest.approx(math.radians(-30)) and len(poses) == 7  # start, then (turn, leg) three times
    sagitta = JACKAL.circumscribed_radius * (1 - math.cos(math.radians(5) / 2))
    assert_sweep_matches_brute_force(GRID, JACKAL, poses, slack=math.sqrt(2) * sagitta + 2 * SPACING)


def test_a_margin_counts_every_cell_within_it_of_the_swept_rectangle():
    poses = [(1.2345, 0.9876, 0.3), (1.9, 1.7, 1.2)]
    margin = 0.07
    flagged = swept_cells(GRID, JACKAL, poses, margin=margin)
    points = brute_points(JACKAL, poses)
    tree = cKDTree(points)
    for c in np.argwhere(~flagged):
        near = tree.query_ball_point(GRID.center(c), margin + GRID.cell / math.sqrt(2))
        if near:
            assert square_distance(GRID, c, points[near]) > margin - SPACING
    assert flagged.sum() > swept_cells(GRID, JACKAL, poses).sum()  # the margin did widen it


def test_first_collision_names_the_first_step_that_touches_an_occupied_cell():
    path = [(0.8123, 0.7987), (1.9123, 0.7987), (1.9123, 2.1987)]
    poses = poses_along(path)
    blocked = np.zeros(GRID.shape, dtype=bool)
    blocked[44, 15] = True  # ahead of the first leg's end: reached only by a corner as the rectangle turns there
    truth = [brute_cells(GRID, brute_points(JACKAL, poses[k:k + 2]))[44, 15] for k in range(len(poses) - 1)]
    assert truth == [False, True, False]  # (leg, turn, leg)
    assert first_collision(blocked, GRID, JACKAL, poses) == 1
    assert first_collision(np.zeros(GRID.shape, dtype=bool), GRID, JACKAL, poses) is None


def test_leaving_the_grid_counts_as_a_collision_unless_told_otherwise():
    free = np.zeros(GRID.shape, dtype=bool)
    pose = [(0.2, 1.5, 0.0)]  # the rectangle's rear reaches x < 0
    assert path_collides(free, GRID, JACKAL, pose)
    assert not path_collides(free, GRID, JACKAL, pose, outside_blocked=False)


def test_turning_on_the_spot_needs_the_circumscribed_disc():
    fp = JACKAL
    d = 0.01
    grid = GridSpec(cell=d, shape=(200, 200))
    corridor = np.ones(grid.shape, dtype=bool)
    corridor[:, 77:123] = False  # a corridor 0.46 m wide along x: wider than the robot (0.43), narrower than its length
    middle = (1.0, 1.0)
    assert not path_collides(corridor, grid, fp, [(*middle, 0.0)])  # it stands there
    assert turn_collides(corridor, grid, fp, middle, 0.0, math.pi / 2)  # but cannot turn across it
    room = np.ones(grid.shape, dtype=bool)
    half = math.ceil(fp.circumscribed_radius / d) + 1  # a square room that holds the circumscribed disc
    room[100 - half:100 + half, 100 - half:100 + half] = False
    assert not turn_collides(room, grid, fp, middle, 0.0, math.pi)


def test_convex_hull_is_scipys():
    rng = np.random.default_rng(3)
    for _ in range(20):
        pts = rng.normal(size=(int(rng.integers(3, 40)), 2))
        mine = convex_hull(pts)
        theirs = pts[ConvexHull(pts).vertices]
        assert sorted(map(tuple, np.round(mine, 12))) == sorted(map(tuple, np.round(theirs, 12)))
        area = 0.5 * np.sum(mine[:, 0] * np.roll(mine[:, 1], -1) - np.roll(mine[:, 0], -1) * mine[:, 1])
        assert area > 0  # counter-clockwise


def test_the_placed_rectangle_has_the_models_corners():
    corners = placed(JACKAL, (1.0, 2.0, math.pi / 2))
    assert sorted(map(tuple, np.round(corners, 9))) == sorted([(1.215, 1.746), (1.215, 2.254), (0.785, 1.746), (0.785, 2.254)])


# --------------------------------------------------------------------------- the Jackal at a gap (planning level)

CELL = 0.02


def gap_world(width_cells: int) -> tuple[GridSpec, np.ndarray, tuple[int, int], tuple[int, int]]:
    """A 3 x 3 m field of 2 cm cells crossed by a wall 0.2 m thick with a gap centred at x = 1.5 m."""
    grid = GridSpec(cell=CELL, shape=(150, 150))
    occ = np.zeros(grid.shape, dtype=bool)
    occ[:, 70:80] = True
    lo = 75 - width_cells // 2
    occ[lo:lo + width_cells, 70:80] = False
    return grid, occ, (74, 20), (74, 130)


def plan_through(grid, occ, start, goal, radius: float):
    """A* on the grid inflated by ``radius``; the cell path's centres, or None when disconnected."""
    blocked = inflate(occ, inflation_offsets(radius, 0.0, grid.cell))
    flat = FlatGrid(grid.shape, 8)
    flat.set_blocked(blocked)
    found = astar(flat, start, goal)
    return grid.centers(np.asarray(found.path)) if found.path else None


@pytest.mark.parametrize("width,passes", [(0.43 + 0.05, True), (0.43 - 0.05, False)])
def test_the_jackal_passes_a_gap_wider_than_itself_and_is_refused_a_narrower_one(width, passes):
    cells = round(width / CELL)
    grid, occ, start, goal = gap_world(cells)
    route = plan_through(grid, occ, start, goal, JACKAL.inscribed_radius)
    if not passes:
        assert route is None  # not even its inscribed disc fits
        return
    assert route is not None
    poses = poses_along(route, start_yaw=math.pi / 2)
    assert first_collision(occ, grid, JACKAL, poses) is None  # and the rectangle, driven along it, touches nothing
    # Circumscribed inflation, the simple alternative, refuses this gap: it costs the gaps the robot fits through.
    assert plan_through(grid, occ, start, goal, JACKAL.circumscribed_radius) is None


def test_the_footprint_check_refuses_a_plan_the_inscribed_disc_allows_but_the_rectangle_cannot_drive():
    # A corridor 0.46 m wide that bends by 90°: the inscribed disc rounds the bend, the rectangle cannot turn there.
    grid = GridSpec(cell=CELL, shape=(150, 150))
    occ = np.ones(grid.shape, dtype=bool)
    occ[20:100, 40:63] = False  # along x, 0.46 m wide
    occ[77:100, 40:130] = False  # then up along y, 0.46 m wide
    route = plan_through(grid, occ, (35, 51), (88, 110), JACKAL.inscribed_radius)
    assert route is not None
    assert first_collision(occ, grid, JACKAL, poses_along(route, start_yaw=0.0)) is not None
