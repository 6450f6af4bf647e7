"""A lidar with a partial field of view ([sensor] fov): its rays, the memory grid and the tracker on partial scans."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from rna_bullet.perception.mapping import MemoryGrid
from rna_bullet.perception.tracking import Tracker, TrackerConfig, cluster_scan, occluded
from rna_bullet.sim.lidar import Lidar, LidarConfig
from rna_bullet.sim.physics import Simulation
from rna_bullet.types import OCCUPIED, UNKNOWN, Scan
from rna_bullet.world import SensorConfig, static_occupancy, world_from_dict

SCAN_STEPS = 24  # 240 Hz physics / 10 Hz scans


def _ring_world():
    # the robot at (5.25, 5.25) facing +x, a box on each side of it: ahead, left, behind, right
    return world_from_dict({
        "size": [10.5, 10.5], "start": [5.25, 5.25], "goal": [9.75, 9.75], "start_yaw": 0.0,
        "box": [{"center": [7.5, 5.25], "size": [0.5, 1.0]}, {"center": [5.25, 7.5], "size": [1.0, 0.5]},
                {"center": [3.0, 5.25], "size": [0.5, 1.0]}, {"center": [5.25, 3.0], "size": [1.0, 0.5]}],
    })


def _lidar(sim, world, fov, seed=0, **sensor):
    cfg = LidarConfig.for_world(world, sim.robot.geometry.footprint_radius, sensor=SensorConfig(fov=fov, **sensor))
    return Lidar(sim.client, sim.robot.body_id, cfg, np.random.default_rng(seed))


def _place(sim, xy, yaw):
    p.resetBasePositionAndOrientation(sim.robot.body_id, (xy[0], xy[1], sim.robot.geometry.axle_height),
                                      p.getQuaternionFromEuler((0, 0, yaw)), physicsClientId=sim.client)
    p.performCollisionDetection(physicsClientId=sim.client)


def _bearing(points, pose):
    return np.degrees(np.remainder(np.arctan2(points[:, 1] - pose[1], points[:, 0] - pose[0]) - pose[2] + math.pi, 2 * math.pi) - math.pi)


@pytest.mark.parametrize("fov,rays,expected", [(270.0, 360, 271), (90.0, 720, 181), (360.0, 360, 360), (100.5, 360, 101)])
def test_the_rays_span_the_field_of_view_centred_on_the_heading_at_the_full_sweeps_spacing(fov, rays, expected):
    cfg = LidarConfig(max_range=5.0, n_rays=rays, fov=fov)
    a = np.degrees(cfg.local_angles())
    assert cfg.rays_cast == len(a) == expected
    assert np.allclose(np.diff(a), 360.0 / rays)
    if fov < 360:
        assert a[0] == pytest.approx(-a[-1]) and a[-1] <= fov / 2 + 1e-9 and a[-1] > fov / 2 - 360.0 / rays
    else:
        assert a[0] == 0.0 and a[-1] == pytest.approx(360.0 - 360.0 / rays)


def test_a_270_degree_lidar_sees_the_boxes_ahead_and_beside_and_not_the_one_behind():
    world = _ring_world()
    sim = Simulation(world)
    try:
        sim.step()
        for yaw in (0.0, 1.0, -2.5):
            _place(sim, (5.25, 5.25), yaw)
            pose = sim.robot.pose()
            scan = _lidar(sim, world, 270.0).scan(pose, sim.t)
            assert not scan.closed and len(scan.ranges) == 271
            hits = scan.hit_points
            assert np.all(np.abs(_bearing(hits, pose)) <= 135.0 + 1e-6)  # no ray reaches into the blind 90°
            seen = {k for k, b in enumerate(world.boxes) if np.any(np.all(np.abs(hits - b.center) <= np.asarray(b.size) / 2 + 0.02, axis=1))}
            behind = [k for k, b in enumerate(world.boxes)
                      if abs(_bearing(np.asarray([b.center]), pose)[0]) > 135.0 + math.degrees(math.atan(0.5 / 2.25)) + 1.0]
            assert not seen & set(behind) and len(seen) >= 3 - len(behind) and len(seen) + len(behind) >= 3
    finally:
        sim.close()


def test_the_memory_grid_maps_what_a_partial_scan_sees_exactly_and_leaves_the_blind_sector_unknown():
    world = _ring_world()
    truth = static_occupancy(world)
    sim = Simulation(world)
    try:
        sim.step()
        pose = sim.robot.pose()  # facing +x: the box behind, at x = 3.0, lies in the blind sector
        partial, full = MemoryGrid(world.grid), MemoryGrid(world.grid)
        partial.update(_lidar(sim, world, 270.0).scan(pose, sim.t))
        full.update(_lidar(sim, world, 360.0).scan(pose, sim.t))
    finally:
        sim.close()
    assert not np.any(partial.occupied & ~truth)  # no false cell
    assert np.array_equal(partial.occupied, full.occupied & ~_blind(world, pose, 135.0, full.occupied))
    behind = world.grid.cell_of((3.25, 5.25))  # just beside the box behind, in the blind sector
    assert partial.state[behind] == UNKNOWN and full.state[behind] != UNKNOWN
    assert full.occupied[world.grid.cell_of((3.1, 5.25))] and not partial.occupied[world.grid.cell_of((3.1, 5.25))]  # its face


def _blind(world, pose, half_fov, cells):
    """The cells of ``cells`` whose centre lies beyond the field of view (a margin of one cell's bearing)."""
    idx = np.argwhere(cells)
    centres = world.grid.centers(idx)
    out = np.zeros_like(cells)
    far = np.abs(_bearing(centres, pose)) > half_fov
    out[tuple(idx[far].T)] = True
    return out


def _track(scan, tracker, memory):
    """One scan through perception as the loop runs it: the tracker first, then the map without the movers' hits."""
    found = tracker.update(scan, memory)
    memory.update(scan, exclude=tracker.moving_indices)
    return found


def _synthetic_scan(ranges, closed, fov_degrees=270.0):
    n = len(ranges)
    angles = np.radians(np.linspace(-fov_degrees / 2, fov_degrees / 2, n))
    ranges = np.asarray(ranges, dtype=float)
    hit = ranges < 5.0
    points = np.column_stack([ranges * np.cos(angles), ranges * np.sin(angles)])
    return Scan(t=0.0, origin=(0.0, 0.0), angles=angles, ranges=ranges, hit=hit, points=points, max_range=5.0, closed=closed)


def test_the_ends_of_a_partial_sweep_are_not_joined_into_one_cluster_nor_unoccluded():
    # a short wall behind the robot is seen at both ends of a 340° sweep: its two ends lie 0.17 m apart
    ranges = np.full(341, 5.0)
    ranges[:6] = ranges[-6:] = 0.5
    partial, closed = _synthetic_scan(ranges, closed=False, fov_degrees=340.0), _synthetic_scan(ranges, closed=True, fov_degrees=340.0)
    assert math.dist(partial.points[0], partial.points[-1]) < 0.25  # within the tracker's cluster gap
    assert sorted(len(c) for c in cluster_scan(partial, 0.25)) == [6, 6]
    assert [len(c) for c in cluster_scan(closed, 0.25)] == [12]
    assert occluded(partial, np.arange(6))  # the field of view cuts it: its arc is not its silhouette
    assert not occluded(closed, cluster_scan(closed, 0.25)[0])


def test_a_cluster_at_the_edge_of_the_field_of_view_is_cut_and_one_inside_is_not():
    ranges = np.full(271, 5.0)
    ranges[0:8] = 1.0  # at the right end of the sweep
    ranges[130:138] = 1.0  # straight ahead, free rays either side
    scan = _synthetic_scan(ranges, closed=False)
    edge, middle = sorted(cluster_scan(scan, 0.25), key=lambda c: c[0])
    assert occluded(scan, edge) and not occluded(scan, middle)


def test_a_static_cylinder_passing_the_edge_of_the_field_of_view_while_the_robot_turns_is_never_moving():
    world = world_from_dict({"size": [10.0, 10.0], "start": [5.25, 5.25], "goal": [9.25, 9.25], "start_yaw": 0.0,
                             "cylinder": [{"center": [6.75, 5.25], "radius": 0.3}, {"center": [5.25, 3.5], "radius": 0.2}]})
    sim = Simulation(world)
    tracker, memory = Tracker(TrackerConfig()), MemoryGrid(world.grid)
    lidar = _lidar(sim, world, 270.0)
    reports, edge_scans = [], 0
    try:
        for k in range(120):  # a full turn on the spot and a bit, 0.6 rad/s: each cylinder crosses both edges
            yaw = 0.06 * k
            _place(sim, (5.25, 5.25), yaw)
            sim.step(SCAN_STEPS)
            scan = lidar.scan(sim.robot.pose(), sim.t)
            reports += [m.position for m in _track(scan, tracker, memory)]
            edge_scans += bool(scan.hit[0] or scan.hit[-1])
    finally:
        sim.close()
    assert not reports, f"a static cylinder reported moving: {reports[:3]}"
    assert edge_scans >= 5  # the cylinders did lie across the sweep's ends


def test_a_mover_crossing_a_partial_field_of_view_is_tracked_within_10pct_speed():
    world = world_from_dict({"size": [10.0, 8.0], "start": [2.25, 4.25], "goal": [9.25, 4.25], "start_yaw": 0.0,
                             "mover": [{"radius": 0.3, "path": [[5.5, 1.5], [5.5, 7.0]], "speed": 0.4}]})
    sim = Simulation(world)
    tracker, memory = Tracker(TrackerConfig()), MemoryGrid(world.grid)
    lidar = _lidar(sim, world, 120.0)  # ±60°: the mover enters the view at its lower edge
    speeds = []
    try:
        for _ in range(60):
            sim.step(SCAN_STEPS)
            speeds += [math.hypot(*m.velocity) for m in _track(lidar.scan(sim.robot.pose(), sim.t), tracker, memory)]
    finally:
        sim.close()
    assert len(speeds) >= 20 and all(abs(s - 0.4) <= 0.04 for s in speeds[-20:])


def test_a_jackal_world_imported_gets_the_jackals_270_degree_lidar_and_the_disc_keeps_360(tmp_path):
    from rna_bullet.importers import import_map

    grid = tmp_path / "grid_0.npy"
    np.save(grid, np.zeros((30, 30), dtype=np.int64))
    assert import_map(grid, robot="jackal", speed=2.0).world.sensor.fov == 270.0
    assert import_map(grid).world.sensor.fov == 360.0


def test_no_cell_of_the_blind_sector_is_seen_even_under_noise():
    world = _ring_world()
    sim = Simulation(world)
    try:
        sim.step()
        pose = sim.robot.pose()
        memory = MemoryGrid.for_noise(world.grid, 0.02)
        lidar = _lidar(sim, world, 270.0, range_sigma=0.02, dropout=0.05)
        for _ in range(10):
            memory.update(lidar.scan(pose, sim.t))
    finally:
        sim.close()
    cells = np.argwhere(np.ones(world.grid.shape, dtype=bool))
    h = world.cell / 2
    corners = [world.grid.centers(cells) + (sx * h, sy * h) for sx in (-1, 1) for sy in (-1, 1)]
    blind = np.all([np.abs(_bearing(c, pose)) > 135.0 for c in corners], axis=0)  # every point of the cell out of view
    assert blind.sum() > 20
    assert np.all(memory.state[tuple(cells[blind].T)] == UNKNOWN) and np.any(memory.state == OCCUPIED)


BARN_GRIDS = Path(__file__).resolve().parents[2] / "shared" / "benchmarks" / "barn" / "grid_files"


@pytest.mark.needs_data(BARN_GRIDS)
def test_noisy_hits_on_barns_small_cylinders_mark_no_free_cell_of_the_0_15_m_grid():
    """BARN's cylinders (r 0.075 m) touch their 0.15 m cells' sides only at a point: a hit there falls outside the
    cell half the time with 1 cm range noise, and the nudge into the obstacle must follow the cylinder's own surface.
    Normals estimated over 0.5 m of arc (the default at 0.5 m cells) took the row of cylinders for one surface and
    nudged such hits sideways: 6 false cells in the scans below, and a false cell closes a BARN passage (3 of 25
    runs ended "unreachable"). Over one cell of arc: at most one."""
    from rna_bullet.importers import import_map
    from rna_bullet.world import StaticGeometry

    false_cells, obstacle_cells = 0, 0
    for n in (1, 2, 3, 4, 5):
        w = import_map(BARN_GRIDS / f"grid_{n}.npy").world
        truth, geo = static_occupancy(w), StaticGeometry(w)
        sim = Simulation(w)
        try:
            lidar = _lidar(sim, w, 360.0, range_sigma=0.01)
            memory = MemoryGrid.for_noise(w.grid, 0.01)
            for x in (1.2, 2.325, 3.3):
                for y in np.arange(4.5, 10.2, 0.05):
                    if geo.distance((x, y)) < 0.2:
                        continue  # poses where the robot stands clear of every obstacle
                    _place(sim, (x, y), math.pi / 2)
                    memory.update(lidar.scan(sim.robot.pose(), 0.0))
        finally:
            sim.close()
        false_cells += int((memory.occupied & ~truth).sum())
        obstacle_cells += int(truth.sum())
    assert obstacle_cells > 900 and false_cells <= 1
