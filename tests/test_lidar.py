"""The planar lidar (sim/lidar.py): geometry of the ranges, self-blindness, noise, dropout, batching."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from rna_bullet.sim.lidar import Lidar, LidarConfig
from rna_bullet.sim.physics import Simulation
from rna_bullet.world import world_from_dict


def _box_world():
    # a 10 × 8 field, the robot at (2.25, 4.25) facing +x, one box whose left face is at x = 5.0
    return world_from_dict(
        {"size": [10.0, 8.0], "start": [2.25, 4.25], "goal": [8.75, 4.25], "start_yaw": 0.0, "box": [{"center": [5.5, 4.0], "size": [1.0, 2.0]}]}
    )


def _expected_range(world, origin, angle):
    """Analytic 2-D ray cast against the world's axis-aligned boxes and the field's walls."""
    dx, dy = math.cos(angle), math.sin(angle)
    best = math.inf
    slabs = [((b.center[0] - b.size[0] / 2, b.center[0] + b.size[0] / 2), (b.center[1] - b.size[1] / 2, b.center[1] + b.size[1] / 2)) for b in world.boxes]
    sx, sy = world.size
    slabs += [((-1, 0), (-1, sy + 1)), ((sx, sx + 1), (-1, sy + 1)), ((-1, sx + 1), (-1, 0)), ((-1, sx + 1), (sy, sy + 1))]
    for (x0, x1), (y0, y1) in slabs:
        t0, t1 = 0.0, math.inf
        for o, dv, lo, hi in ((origin[0], dx, x0, x1), (origin[1], dy, y0, y1)):
            if abs(dv) < 1e-12:
                if not lo <= o <= hi:
                    t0, t1 = 1, 0
                continue
            a, b = (lo - o) / dv, (hi - o) / dv
            t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
        if t0 <= t1:
            best = min(best, t0)
    return best


@pytest.fixture
def box_sim():
    sim = Simulation(_box_world())
    sim.step()
    yield sim
    sim.close()


def test_ranges_match_the_geometry_and_misses_report_max_range(box_sim):
    cfg = LidarConfig.for_world(box_sim.world, box_sim.robot.geometry.footprint_radius)
    lidar = Lidar(box_sim.client, box_sim.robot.body_id, cfg, np.random.default_rng(0))
    pose = box_sim.robot.pose()
    scan = lidar.scan(pose, box_sim.t)
    assert scan.ranges.shape == (360,) and scan.points.shape == (360, 2)
    expected = np.array([_expected_range(box_sim.world, pose[:2], a) for a in scan.angles])
    within = expected < cfg.max_range - 0.01
    assert within.sum() > 20 and (~within).sum() > 20  # the scene has both hits and misses
    np.testing.assert_allclose(scan.ranges[within], expected[within], atol=2e-3)
    assert scan.hit[within].all() and not scan.hit[expected > cfg.max_range + 0.01].any()
    assert np.all(scan.ranges[~scan.hit] == cfg.max_range)
    np.testing.assert_allclose(scan.points[scan.hit], np.asarray(pose[:2]) + scan.ranges[scan.hit, None] * np.column_stack(
        [np.cos(scan.angles[scan.hit]), np.sin(scan.angles[scan.hit])]))


def test_the_robot_never_sees_its_own_body_even_when_turned(box_sim):
    cfg = LidarConfig.for_world(box_sim.world, box_sim.robot.geometry.footprint_radius, n_rays=720)
    lidar = Lidar(box_sim.client, box_sim.robot.body_id, cfg, np.random.default_rng(0))
    for yaw in np.linspace(0, 2 * np.pi, 7):
        p.resetBasePositionAndOrientation(
            box_sim.robot.body_id, (2.25, 4.25, box_sim.robot.geometry.axle_height), p.getQuaternionFromEuler((0, 0, yaw)),
            physicsClientId=box_sim.client)
        p.performCollisionDetection(physicsClientId=box_sim.client)
        scan = lidar.scan(box_sim.robot.pose(), 0.0)
        assert np.isfinite(scan.ranges).all()  # no ray was lost on the robot
        assert scan.ranges.min() > 1.0  # the nearest real surface is the box 2.75 m away or a wall 2.25 m away


def test_noise_and_dropout_follow_the_config_and_the_seed(box_sim):
    base = LidarConfig.for_world(box_sim.world, box_sim.robot.geometry.footprint_radius, n_rays=3600)
    noisy = LidarConfig.for_world(box_sim.world, box_sim.robot.geometry.footprint_radius, n_rays=3600, range_sigma=0.02, dropout=0.05)
    pose = box_sim.robot.pose()
    clean = Lidar(box_sim.client, box_sim.robot.body_id, base, np.random.default_rng(0)).scan(pose, 0.0)
    a = Lidar(box_sim.client, box_sim.robot.body_id, noisy, np.random.default_rng(5)).scan(pose, 0.0)
    b = Lidar(box_sim.client, box_sim.robot.body_id, noisy, np.random.default_rng(5)).scan(pose, 0.0)
    np.testing.assert_array_equal(a.ranges, b.ranges)  # same seed, same scan
    dropped = np.isnan(a.ranges)
    assert 0.04 < dropped.mean() < 0.06
    both = clean.hit & a.hit
    err = a.ranges[both] - clean.ranges[both]
    assert abs(err.mean()) < 0.003 and 0.017 < err.std() < 0.023


def test_a_scan_larger_than_one_ray_batch_loses_no_ray(box_sim):
    n = p.MAX_RAY_INTERSECTION_BATCH_SIZE + 100
    cfg = LidarConfig.for_world(box_sim.world, box_sim.robot.geometry.footprint_radius, n_rays=n)
    scan = Lidar(box_sim.client, box_sim.robot.body_id, cfg, np.random.default_rng(0)).scan(box_sim.robot.pose(), 0.0)
    pose = box_sim.robot.pose()
    expected = np.array([_expected_range(box_sim.world, pose[:2], a) for a in scan.angles[-200:]])
    within = expected < cfg.max_range - 0.01
    np.testing.assert_allclose(scan.ranges[-200:][within], expected[within], atol=2e-3)
