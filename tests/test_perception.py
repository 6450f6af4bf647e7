"""Perception in the physics worlds: the memory map against the ground truth, and moving-obstacle tracking.

The ground truth (the world's shapes, static_occupancy, the movers' scripted
positions) is read here to judge perception; perception itself never sees it.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from rna_bullet.grid import GridSpec, shifted
from rna_bullet.perception.mapping import MemoryGrid
from rna_bullet.perception.tracking import Tracker, TrackerConfig, cluster_scan, occluders
from rna_bullet.planning.base import OCCUPIED
from rna_bullet.sim.lidar import Lidar, LidarConfig
from rna_bullet.sim.physics import Simulation
from rna_bullet.types import FREE
from rna_bullet.world import SHIPPED_WORLDS, load_world, static_occupancy, world_from_dict

CLEAN = {"range_sigma": 0.0, "dropout": 0.0}
NOISY = {"range_sigma": 0.02, "dropout": 0.05}
SENSORS = [pytest.param(CLEAN, id="clean"), pytest.param(NOISY, id="noise2cm-dropout5pct")]


def _make(world, sensor, seed=0):
    sim = Simulation(world)
    cfg = LidarConfig.for_world(world, sim.robot.geometry.footprint_radius, **sensor)
    lidar = Lidar(sim.client, sim.robot.body_id, cfg, np.random.default_rng(seed))
    memory = MemoryGrid.for_noise(world.grid, cfg.range_sigma)
    return sim, lidar, memory


def _place_robot(sim, xy, yaw):
    p.resetBasePositionAndOrientation(
        sim.robot.body_id, (xy[0], xy[1], sim.robot.geometry.axle_height), p.getQuaternionFromEuler((0, 0, yaw)), physicsClientId=sim.client
    )
    p.performCollisionDetection(physicsClientId=sim.client)


# ----------------------------------------------------------------------------- an independent line-of-sight oracle


def _segment_blocked(world, a, b) -> bool:
    """Does the open segment a→b cross the interior of any box or static cylinder (2-D)?"""
    d = b - a
    for box in world.boxes:
        c, s = math.cos(math.radians(box.yaw)), math.sin(math.radians(box.yaw))
        rot = np.array([[c, s], [-s, c]])  # world → box frame
        la, ld = rot @ (a - box.center), rot @ d
        t0, t1 = 0.0, 1.0
        for k in range(2):
            h = box.size[k] / 2 - 1e-6
            if abs(ld[k]) < 1e-12:
                if abs(la[k]) >= h:
                    t0, t1 = 1.0, 0.0
                continue
            u, v = (-h - la[k]) / ld[k], (h - la[k]) / ld[k]
            t0, t1 = max(t0, min(u, v)), min(t1, max(u, v))
        if t1 - t0 > 1e-9:
            return True
    for cyl in world.cylinders:
        f = a - cyl.center
        qa, qb, qc = d @ d, 2 * f @ d, f @ f - (cyl.radius - 1e-6) ** 2
        disc = qb * qb - 4 * qa * qc
        if disc > 0:
            r = math.sqrt(disc)
            t0, t1 = max((-qb - r) / (2 * qa), 0.0), min((-qb + r) / (2 * qa), 1.0)
            if t1 - t0 > 1e-9:
                return True
    return False


def _surface_samples(world, spacing=0.01):
    """Points on the boundary of every box and static cylinder, about ``spacing`` apart, with inward normals."""
    pts, inward = [], []
    for box in world.boxes:
        cs = box.corners()
        for k in range(4):
            a, b = cs[k], cs[(k + 1) % 4]
            n = max(2, int(np.linalg.norm(b - a) / spacing))
            u = (np.arange(n) + 0.5) / n
            pts.append(a + u[:, None] * (b - a))
            t = (b - a) / np.linalg.norm(b - a)
            inward.append(np.tile([-t[1], t[0]], (n, 1)))  # corners run counter-clockwise: inside is to the left
    for cyl in world.cylinders:
        n = max(8, int(2 * math.pi * cyl.radius / spacing))
        th = 2 * math.pi * (np.arange(n) + 0.5) / n
        ring = np.column_stack([np.cos(th), np.sin(th)])
        pts.append(np.asarray(cyl.center) + cyl.radius * ring)
        inward.append(-ring)
    return np.vstack(pts), np.vstack(inward)


def _cells_that_must_be_seen(world, sensor_xy, max_range, min_angle, depth):
    """Obstacle cells within the VD whose exposed surface, seen from the sensor, spans ≥ ``min_angle``.

    A surface sample is visible when the segment from the sensor to it crosses
    no obstacle; it belongs to the cell just inside the obstacle's boundary,
    provided the sight line stays in that cell for ``depth`` metres beyond it
    (a sensor with range noise σ cannot place a hit on a sliver of obstacle
    thinner than a few σ). A cell must be seen when the visible samples that
    belong to it subtend at least ``min_angle`` (a few ray spacings, so rays
    surely land on it).
    """
    grid = world.grid
    rc = grid.cell_of(sensor_xy)
    r = world.robot.visual_range
    pts, inward = _surface_samples(world)
    cells = np.floor((pts + 1e-4 * inward) / grid.cell).astype(int)
    in_grid = np.all((cells >= 0) & (cells < grid.shape), axis=1)
    cheb = np.max(np.abs(cells - rc), axis=1)
    dist = np.hypot(*(pts - sensor_xy).T)
    a = np.asarray(sensor_xy, dtype=float)
    deeper = np.floor((pts + depth * inward) / grid.cell).astype(int)
    keep = in_grid & (cheb <= r) & (dist < max_range - 0.05) & np.all(deeper == cells, axis=1)
    visible = np.zeros(len(pts), dtype=bool)
    for k in np.flatnonzero(keep):
        q = pts[k]
        visible[k] = not _segment_blocked(world, a, q + (a - q) * (1e-4 / np.linalg.norm(a - q)))
    out = set()
    vis_cells = cells[visible]
    vis_ang = np.arctan2(*(pts[visible] - a)[:, ::-1].T)
    for c in {tuple(int(v) for v in x) for x in vis_cells}:
        ang = vis_ang[np.all(vis_cells == c, axis=1)]
        rel = np.angle(np.exp(1j * (ang - ang[0])))
        if rel.max() - rel.min() >= min_angle:
            out.add(c)
    return out


POSES = [((1.25, 1.25), 0.3), ((8.25, 5.75), 2.0), ((3.25, 12.25), -1.0), ((12.25, 12.25), 4.0), ((8.75, 1.25), 1.0)]


def _scan_poses_and_check(sensor, seed=0):
    """Scans from POSES in the clutter world; asserts no visible obstacle cell is missed; returns the false cells."""
    world = load_world(SHIPPED_WORLDS / "clutter.toml")
    truth = static_occupancy(world)
    sim, lidar, memory = _make(world, sensor, seed)
    dtheta = 2 * math.pi / lidar.config.n_rays
    min_angle = (2.0 if sensor["dropout"] == 0 else 4.0) * dtheta
    checked, wrong, occupied = 0, [], 0
    try:
        for xy, yaw in POSES:
            assert not truth[world.grid.cell_of(xy)]
            _place_robot(sim, xy, yaw)
            memory.update(lidar.scan(sim.robot.pose(), sim.t))
            must = _cells_that_must_be_seen(world, np.asarray(xy), lidar.config.max_range, min_angle, 2 * memory.hit_nudge)
            missed = sorted(c for c in must if memory.state[c] != OCCUPIED)
            assert not missed, f"visible obstacle cells not marked from {xy}: {missed}"
            checked += len(must)
            wrong += [(xy, tuple(int(v) for v in c)) for c in np.argwhere(memory.occupied & ~truth)]
            occupied += int(memory.occupied.sum())
    finally:
        sim.close()
    assert checked > 30  # the poses really saw a good part of the clutter
    return world, truth, wrong, occupied


def test_static_map_marks_exactly_the_visible_obstacle_cells():
    """Noise-free: after each scan every visible obstacle cell in the VD is occupied, and no occupied cell is free space.

    "Visible" asks the obstacle to reach 2·hit_nudge = 1 cm into the cell below
    its surface (see _cells_that_must_be_seen).
    """
    _, _, wrong, _ = _scan_poses_and_check(CLEAN)
    assert not wrong, f"occupied cells that hold no obstacle: {wrong}"


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noisy_static_map_marks_every_visible_obstacle_cell_and_few_false_cells_next_to_obstacles(seed):
    """σ = 2 cm, 5 % dropout: no visible obstacle cell is missed (obstacle reaching 8σ into the cell);
    false occupied cells are allowed only beside a real obstacle cell and below 3 % of the occupied ones.

    This is weaker than the noise-free test on purpose: near obstacle corners
    a 2 cm range error can put a hit into the free cell next to the corner
    (measured ~2-3 % of occupied cells per single scan over the shipped worlds).
    """
    _, truth, wrong, occupied = _scan_poses_and_check(NOISY, seed)
    near = np.zeros_like(truth)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            near |= shifted(truth, di, dj, False)
    far = [w for w in wrong if not near[w[1]]]
    assert not far, f"false occupied cells away from every obstacle: {far}"
    assert len(wrong) <= 0.03 * occupied, f"{len(wrong)} false of {occupied} occupied cell-scans: {wrong}"


# ----------------------------------------------------------------------------- movers: the map's trail and tracking

SCAN_STEPS = 24  # 240 Hz physics / 10 Hz scans


def _track_scan(sim, lidar, tracker, memory):
    """One scan period: step the physics, scan, track, then map the scan without the movers' hits."""
    sim.step(SCAN_STEPS)
    scan = lidar.scan(sim.robot.pose(), sim.t)
    found = tracker.update(scan, memory)
    memory.update(scan, exclude=tracker.moving_indices)
    return scan, found


def _crossing_world(speed=0.5):
    # the robot at (2.25, 4.25); a mover of radius 0.3 walks up x = 5.5, 3.25 m away, from y = 1.5
    return world_from_dict({
        "size": [10.0, 8.0], "start": [2.25, 4.25], "goal": [9.25, 4.25], "start_yaw": 0.0,
        "mover": [{"radius": 0.3, "path": [[5.5, 1.5], [5.5, 7.0]], "speed": speed}],
    })


def _swept_cells(world, mover, t0, t1):
    """Cells overlapped by the mover's disc at some time in [t0, t1] (fine time sampling)."""
    from rna_bullet.world import disc_cell_overlap

    out = np.zeros(world.grid.shape, dtype=bool)
    for t in np.arange(t0, t1 + 1e-9, 0.01):
        out |= disc_cell_overlap(mover.position(t), mover.radius + 1e-3, world.grid)
    return out


@pytest.mark.parametrize("sensor", SENSORS)
def test_a_crossing_mover_leaves_no_occupied_trail_in_the_map(sensor):
    """Pure mapping, no tracker: the mover's cells are marked while it stands on them, and cleared after."""
    world = _crossing_world()
    sim, lidar, memory = _make(world, sensor)
    mover = world.movers[0]
    ever = np.zeros(world.grid.shape, dtype=bool)
    try:
        for _ in range(100):  # 10 s: the mover walks 5 m, from y = 1.5 to 6.5
            sim.step(SCAN_STEPS)
            memory.update(lidar.scan(sim.robot.pose(), sim.t))
            ever |= memory.occupied
            recent = _swept_cells(world, mover, max(0.0, sim.t - 1.0), sim.t)
            trail = [tuple(c) for c in np.argwhere(memory.occupied & ~recent)]
            assert not trail, f"t = {sim.t:.1f}: occupied cells the mover left more than 1 s ago: {trail}"
    finally:
        sim.close()
    assert ever.sum() >= 8  # the mover was mapped along its way: the clearing had work to do


def _heading_error_deg(v, w):
    return abs(math.degrees(math.atan2(v[0] * w[1] - v[1] * w[0], v[0] * w[0] + v[1] * w[1])))


@pytest.mark.parametrize("sensor", SENSORS)
def test_a_mover_seen_for_one_second_is_tracked_within_10pct_speed_and_10deg_heading(sensor):
    world = _crossing_world(speed=0.4)
    sim, lidar, memory = _make(world, sensor)
    tracker = Tracker(TrackerConfig.for_noise(sensor["range_sigma"]))
    mover = world.movers[0]
    first_seen = None
    checked = 0
    try:
        for _ in range(60):
            scan, found = _track_scan(sim, lidar, tracker, memory)
            true_p, true_v = np.asarray(mover.position(sim.t)), np.asarray(mover.velocity(sim.t))
            on_mover = np.abs(np.hypot(*(scan.hit_points - true_p).T) - mover.radius) < 0.1
            if first_seen is None and on_mover.sum() >= 3:
                first_seen = sim.t
            if first_seen is None or sim.t < first_seen + 1.0 - 1e-9:
                continue
            assert len(found) == 1, f"t = {sim.t:.1f}: {len(found)} moving obstacles reported, one mover in view"
            est = found[0]
            speed = math.hypot(*est.velocity)
            assert abs(speed - 0.4) <= 0.04, f"t = {sim.t:.1f}: speed {speed:.3f} m/s, true 0.4"
            assert _heading_error_deg(est.velocity, true_v) <= 10.0
            assert math.dist(est.position, true_p) <= 0.1
            assert 0.2 <= est.radius <= 0.4
            checked += 1
    finally:
        sim.close()
    assert first_seen is not None and checked >= 20  # judged on every scan from 1 s after first sight


def _static_world():
    return world_from_dict({
        "size": [14.0, 10.0], "start": [3.25, 5.25], "goal": [12.25, 5.25], "start_yaw": 0.0,
        "box": [
            {"center": [7.0, 8.75], "size": [8.0, 0.5]},  # a long wall
            {"center": [5.25, 2.25], "size": [0.5, 0.5]},  # a small box
            {"center": [9.5, 2.0], "size": [1.0, 1.0]},
            {"center": [11.5, 5.0], "size": [0.6, 0.4], "yaw": 30.0},  # a small rotated box
        ],
        "cylinder": [{"center": [7.25, 4.0], "radius": 0.3}, {"center": [4.0, 7.0], "radius": 0.2}, {"center": [10.0, 7.0], "radius": 0.4}],
    })


def _lane_poses(x: float, turn_below: float, turn_above: float, y_amp: float, scans: int = 400) -> list[tuple[float, float, float]]:
    """Scripted motion along the lane y = 5.25, one (x, y, yaw) per 0.1 s scan: along x at 0.5 m/s while weaving
    (heading ±0.4 rad, y ± ``y_amp``), turning on the spot (1.5 rad/s) where x passes ``turn_above`` or ``turn_below``."""
    poses, y, yaw, direction = [], 5.25, 0.0, 1.0
    for k in range(scans):
        t = 0.1 * (k + 1)
        if (direction > 0 and x > turn_above) or (direction < 0 and x < turn_below):
            yaw += 0.15
            if abs(math.remainder(yaw - (0.0 if direction < 0 else math.pi), 2 * math.pi)) < 0.1:
                direction = -direction
        else:
            yaw = (0.0 if direction > 0 else math.pi) + 0.4 * math.sin(0.8 * t)
            x += 0.05 * direction
            y = 5.25 + y_amp * math.sin(0.3 * t)
        poses.append((x, y, yaw))
    return poses


def _false_motion(world, sensor, poses, seed=0):
    """Scans from each (x, y, yaw) in turn; returns every moving obstacle reported (a static world: all are false)
    and the number of tracks held over the scans (candidates the motion filter judged)."""
    sim, lidar, memory = _make(world, sensor, seed)
    tracker = Tracker(TrackerConfig.for_noise(sensor["range_sigma"]))
    reports, candidates = [], 0
    try:
        for x, y, yaw in poses:
            _place_robot(sim, (x, y), yaw)
            sim.step(SCAN_STEPS)
            scan = lidar.scan((x, y, yaw), sim.t)
            reports += [(round(sim.t, 1), (x, y), m.position, m.velocity) for m in tracker.update(scan, memory)]
            memory.update(scan, exclude=tracker.moving_indices)
            candidates += len(tracker.tracks)
    finally:
        sim.close()
    return reports, candidates


@pytest.mark.parametrize("sensor", SENSORS)
def test_static_boxes_walls_and_cylinders_are_never_reported_moving_while_the_robot_drives_and_turns(sensor):
    # 40 s through the free middle band, turning at both ends
    reports, candidates = _false_motion(_static_world(), sensor, _lane_poses(3.25, 3.0, 10.0, y_amp=0.5))
    assert not reports, f"static structure reported moving: {reports[:5]}"
    assert candidates > 100  # the cylinders did enter tracks (the filter was exercised, not skipped)


def _pass_by_world(obstacle):
    # the robot at (2.25, 4.25); a mover of radius 0.3 walks straight at it along y = 4.25 at 0.4 m/s and
    # passes 0.15 m from a static box or cylinder beside its lane at x = 4.9: seen side by side at about
    # the same range, their hits join into one cluster (the rays between them reach nothing in range)
    d = {"size": [10.0, 8.0], "start": [2.25, 4.25], "goal": [9.25, 4.25], "start_yaw": 0.0,
         "mover": [{"radius": 0.3, "path": [[8.0, 4.25], [3.5, 4.25]], "speed": 0.4}]}
    if obstacle == "box":
        d["box"] = [{"center": [4.9, 4.95], "size": [1.5, 0.5]}]  # lower face at y = 4.7, x = 4.15 .. 5.65
    else:
        d["cylinder"] = [{"center": [4.9, 4.9], "radius": 0.2}]
    return world_from_dict(d)


def _gap_to_static(world, pts, radius=0.0):
    """Per point (N, 2): distance from a disc of ``radius`` there to the nearest box or cylinder."""
    pts = np.atleast_2d(np.asarray(pts, dtype=float))
    gaps = [np.hypot(*(pts - c.center).T) - c.radius for c in world.cylinders]
    for box in world.boxes:  # axis-aligned here
        half = np.asarray(box.size) / 2
        gaps.append(np.hypot(*np.maximum(np.abs(pts - box.center) - half, 0.0).T))
    return np.min(gaps, axis=0) - radius


@pytest.mark.parametrize("obstacle", ["box", "cylinder"])
@pytest.mark.parametrize("sensor", SENSORS)
def test_a_moving_track_is_kept_while_the_mover_passes_close_by_a_static_box_or_cylinder(sensor, obstacle):
    """The mover's hits merge with the static object's into one cluster, rejected as a whole (too wide, not
    round); the confirmed track is followed into it (hits on its circle), reported on every scan of the pass
    within 0.15 m, and the static object is never reported moving."""
    world = _pass_by_world(obstacle)
    sim, lidar, memory = _make(world, sensor)
    tracker = Tracker(TrackerConfig.for_noise(sensor["range_sigma"]))
    mover = world.movers[0]
    passing, merged = 0, 0
    try:
        for _ in range(100):  # 10 s: from x = 8 to 4
            scan, found = _track_scan(sim, lidar, tracker, memory)
            true_p = np.asarray(mover.position(sim.t))
            for m in found:
                assert math.dist(m.position, true_p) < 0.5, f"t = {sim.t:.1f}: a moving obstacle reported at {m.position}"
            gap = float(_gap_to_static(world, true_p, mover.radius)[0])
            if gap > 0.3:
                continue
            passing += 1
            assert len(found) == 1, f"t = {sim.t:.1f}: the mover {gap:.2f} m from the {obstacle} is not reported"
            err = math.dist(found[0].position, true_p)
            assert err < 0.15, f"t = {sim.t:.1f}: reported {err:.3f} m from the mover"
            for c in cluster_scan(scan, tracker.config.cluster_gap):
                pts = scan.points[c]
                if (np.abs(np.hypot(*(pts - true_p).T) - mover.radius) < 0.03).any() and (_gap_to_static(world, pts) < 0.03).any():
                    merged += 1
    finally:
        sim.close()
    assert passing >= 10  # the pass was long enough to lose the track without following it
    assert merged >= 5  # and the hits really did merge into one cluster


def _heading_after_a_corner(config: TrackerConfig) -> list[float]:
    """Heading errors (degrees) of the track in the 0.6 s after a mover turns a 90° corner."""
    world = world_from_dict({
        "size": [10.0, 8.0], "start": [2.25, 4.25], "goal": [9.25, 4.25], "start_yaw": 0.0,
        # up x = 5.5 until (5.5, 4.0), then right along y = 4.0 (3.25 m from the robot, well in view)
        "mover": [{"radius": 0.3, "path": [[5.5, 1.0], [5.5, 4.0], [8.0, 4.0]], "speed": 0.4}],
    })
    sim, lidar, memory = _make(world, CLEAN)
    tracker = Tracker(config)
    mover = world.movers[0]
    corner_t = 3.0 / 0.4
    errors = []
    try:
        while sim.t < corner_t + 0.6:
            _, found = _track_scan(sim, lidar, tracker, memory)
            if sim.t > corner_t + 0.25 and found:
                errors.append(_heading_error_deg(found[0].velocity, mover.velocity(sim.t)))
    finally:
        sim.close()
    return errors


def test_a_mover_turning_a_corner_is_followed_to_its_new_heading_within_half_a_second():
    errors = _heading_after_a_corner(TrackerConfig())
    assert len(errors) >= 3
    assert max(errors[-2:]) <= 20.0, errors
    # the whole-window fit alone is still far off then: the refit on the newest half is what helps
    lagging = _heading_after_a_corner(TrackerConfig(turn_residual=math.inf))
    assert max(lagging[-2:]) > 25.0, lagging


# ----------------------------------------------------------------------------- tracking under noise: up to σ 3 cm, 10 % dropout

NOISE_LEVELS = [
    pytest.param({"range_sigma": 0.01, "dropout": 0.02}, id="1cm-2pct"),
    pytest.param({"range_sigma": 0.02, "dropout": 0.05}, id="2cm-5pct"),
    pytest.param({"range_sigma": 0.03, "dropout": 0.10}, id="3cm-10pct"),
]


def _occluders_world():
    """Static objects beside a lane (y = 5.25): cylinders partly hidden behind boxes from parts of the lane, so they
    come into view bit by bit as the robot moves; small and rotated boxes; a long wall."""
    return world_from_dict({
        "size": [16.0, 10.5], "start": [1.75, 5.25], "goal": [14.25, 5.25], "start_yaw": 0.0,
        "box": [
            {"center": [4.0, 6.6], "size": [1.2, 0.4]},  # hides the cylinder at (4.6, 7.6) from the lane's start
            {"center": [8.0, 3.9], "size": [1.0, 0.4], "yaw": 20.0},  # hides the cylinder at (8.7, 2.9)
            {"center": [11.0, 6.5], "size": [0.5, 0.5]},
            {"center": [12.5, 3.75], "size": [0.6, 0.3], "yaw": 45.0},
            {"center": [8.0, 9.4], "size": [10.0, 0.4]},  # a long wall
        ],
        "cylinder": [{"center": [4.6, 7.6], "radius": 0.4}, {"center": [8.7, 2.9], "radius": 0.3},
                     {"center": [6.0, 4.0], "radius": 0.2}, {"center": [11.8, 7.3], "radius": 0.35}, {"center": [13.5, 6.5], "radius": 0.25}],
    })


@pytest.mark.parametrize("sensor", NOISE_LEVELS)
def test_no_static_object_is_reported_moving_while_the_robot_drives_past_occluders_under_noise(sensor):
    """Down the lane and back at 0.5 m/s, weaving, turning on the spot at both ends: 40 s, 400 scans."""
    poses = _lane_poses(1.75, 2.0, 14.0, y_amp=0.4)
    for seed in (0, 1):
        reports, _ = _false_motion(_occluders_world(), sensor, poses, seed)
        assert not reports, f"seed {seed}: static structure reported moving: {reports[:3]}"


@pytest.mark.parametrize("sensor", NOISE_LEVELS)
def test_no_static_object_is_reported_moving_while_the_robot_stands_from_its_first_scan_on(sensor):
    """Fresh memory and tracker at each of six stands of 6 s along the lane: the first 1.5 s, before any cell is
    long-standing in the map, are judged too."""
    for k, x in enumerate((1.75, 3.75, 5.75, 8.25, 10.75, 13.25)):
        poses = [(x, 5.25, 0.5 * k)] * 60
        reports, _ = _false_motion(_occluders_world(), sensor, poses, seed=k)
        assert not reports, f"standing at x = {x}: static structure reported moving: {reports[:3]}"


def _doorway_world():
    """A wall across the field at x 5.7-6.0 with a 0.8 m door (y 4.1-4.9); behind it a mover of radius 0.4 paces
    across the doorway (x = 6.7, y 2.5-6.5) and a static cylinder stands further back, both seen from the room
    through the door only, so what is seen of them is cut off by the wall (and the static one by the mover too)."""
    return world_from_dict({
        "size": [10.0, 9.0], "start": [2.75, 4.5], "goal": [9.25, 4.5], "start_yaw": 0.0,
        "box": [{"center": [5.85, 2.05], "size": [0.3, 4.1]}, {"center": [5.85, 6.95], "size": [0.3, 4.1]}],
        "cylinder": [{"center": [8.3, 4.4], "radius": 0.3}],
        "mover": [{"radius": 0.4, "path": [[6.7, 2.5], [6.7, 6.5]], "speed": 0.3, "mode": "pingpong", "phase": 0.0}],
    })


@pytest.mark.parametrize("sensor", [pytest.param({"range_sigma": 0.0, "dropout": 0.0}, id="exact"), NOISE_LEVELS[1]])
def test_a_mover_seen_through_a_doorway_by_a_standing_robot_is_tracked_and_the_cylinder_behind_it_is_not(sensor):
    """The robot stands in the room for 30 s. Once the wall is long-standing in its map (2 s), every scan with the
    mover in the doorway (its true disc within the door's sight lines, at least 4 rays on it) must report it moving
    within 0.3 m of its true centre after at most 1 s in view; the static cylinder is never reported moving. (A
    cluster cut off by a nearer object was never tracked: the mover was mapped as a wall and the door closed.)"""
    world = _doorway_world()
    sim, lidar, memory = _make(world, sensor, seed=7)
    tracker = Tracker(TrackerConfig.for_noise(sensor["range_sigma"]))
    mover, cylinder = world.movers[0], np.asarray(world.cylinders[0].center)
    in_view, judged, missed = None, 0, []
    try:
        for _ in range(300):
            _place_robot(sim, world.spawn_point, 0.0)
            sim.step(SCAN_STEPS)
            scan = lidar.scan((*world.spawn_point, 0.0), sim.t)
            found = tracker.update(scan, memory)
            memory.update(scan, exclude=tracker.moving_indices)
            assert not [m for m in found if math.dist(m.position, cylinder) < 0.5], f"t = {sim.t:.1f}: the cylinder reported moving"
            true_p = np.asarray(mover.position(sim.t))
            on_mover = scan.hit & (np.abs(np.hypot(*(scan.points - true_p).T) - mover.radius) < 0.1)
            if sim.t < 2.0 or on_mover.sum() < 4:
                in_view = None
                continue
            in_view = sim.t if in_view is None else in_view
            if sim.t - in_view > 1.0 + 1e-9:
                judged += 1
                if not any(math.dist(m.position, true_p) < 0.3 for m in found):
                    missed.append(round(sim.t, 1))
    finally:
        sim.close()
    assert judged >= 40, f"the mover was in the doorway's view on only {judged} judged scans: the scene tests nothing"
    assert len(missed) <= 0.05 * judged, f"the mover was not reported on {len(missed)} of {judged} scans: {missed[:10]}"


def _latency_world(speed):
    # an open field; a mover of radius 0.3 walks up x = 6.5 from y = 1.5, beyond the lidar's range (4.6 m) of the
    # robot at (3.25, 5.25), into view and past it
    return world_from_dict({
        "size": [16.0, 10.0], "start": [3.25, 5.25], "goal": [14.25, 5.25], "start_yaw": 0.0,
        "mover": [{"radius": 0.3, "path": [[6.5, 0.0], [6.5, 10.0]], "speed": speed, "phase": 1.5}],
    })


@pytest.mark.parametrize("drive", [False, True], ids=["standing", "driving"])
@pytest.mark.parametrize("speed", [0.3, 0.5])
@pytest.mark.parametrize("sensor", NOISE_LEVELS)
def test_a_mover_is_confirmed_within_1s_of_coming_into_view_under_noise(sensor, speed, drive):
    """"In view": the first scan with at least 4 rays on the mover (judged by its true position), none of them
    beyond the range the tracker fits (max range − range margin). From then on, within 1 s, it is reported
    moving (within 0.3 m of its true centre), and on every scan after that while it stays in view."""
    world = _latency_world(speed)
    sim, lidar, memory = _make(world, sensor, seed=int(10 * speed) + drive)
    tracker = Tracker(TrackerConfig.for_noise(sensor["range_sigma"]))
    mover = world.movers[0]
    reach = lidar.config.max_range - tracker.config.range_margin
    in_view = confirmed = None
    judged = 0
    try:
        for k in range(120):
            xy = (3.25 + (0.02 * k if drive else 0.0), 5.25)  # driving: 0.2 m/s toward the mover's line
            _place_robot(sim, xy, 0.0)
            sim.step(SCAN_STEPS)
            scan = lidar.scan((*xy, 0.0), sim.t)
            found = tracker.update(scan, memory)
            memory.update(scan, exclude=tracker.moving_indices)
            true_p = np.asarray(mover.position(sim.t))
            on_mover = scan.hit & (np.abs(np.hypot(*(scan.points - true_p).T) - mover.radius) < 0.1)
            visible = on_mover.sum() >= 4 and scan.ranges[on_mover].max() < reach
            if in_view is None and visible:
                in_view = sim.t
            if in_view is None or not visible:
                continue
            hit = any(math.dist(m.position, true_p) < 0.3 for m in found)
            if confirmed is None and hit:
                confirmed = sim.t
            if confirmed is None:
                assert sim.t - in_view < 1.0 - 1e-9, f"not confirmed {sim.t - in_view:.1f} s after coming into view at t = {in_view:.1f}"
            else:
                assert hit, f"t = {sim.t:.1f}: the confirmed mover is no longer reported"
                judged += 1
    finally:
        sim.close()
    assert in_view is not None and confirmed is not None and judged >= 10


# ----------------------------------------------------------------------------- movers behind movers, movers reversing (issue 11)


def _reversal_latency(speed: float, sensor: dict, seed: int, along: bool) -> float:
    """Seconds from a pingpong mover's reversal (at 4 s) until a reported track's velocity points the new way
    with half the mover's speed; the robot stands 2 m from the mover's start, the mover goes straight away
    from it (``along``) or across its view."""
    x0 = 4.0
    path = [[x0, 4.0], [x0 + 4 * speed, 4.0]] if along else [[x0, 4.0 - 2 * speed], [x0, 4.0 + 2 * speed]]
    world = world_from_dict({"size": [12.0, 8.0], "start": [2.0, 4.0], "goal": [11.0, 4.0], "start_yaw": 0.0,
                             "mover": [{"radius": 0.3, "path": path, "speed": speed, "mode": "pingpong"}]})
    sim, lidar, memory = _make(world, sensor, seed)
    tracker = Tracker(TrackerConfig.for_noise(sensor["range_sigma"]))
    mover, reversal = world.movers[0], 4.0
    try:
        while sim.t < reversal + 3.0:
            _, found = _track_scan(sim, lidar, tracker, memory)
            new_way = np.asarray(mover.velocity(sim.t))
            if sim.t > reversal + 1e-6 and any(np.dot(f.velocity, new_way) >= 0.5 * speed**2 for f in found):
                return sim.t - reversal
    finally:
        sim.close()
    return math.inf


@pytest.mark.parametrize(("speed", "along", "sensor", "seeds"), [
    pytest.param(0.15, True, CLEAN, (0,), id="0.15-away-clean"),
    pytest.param(0.15, False, CLEAN, (0,), id="0.15-across-clean"),
    pytest.param(0.25, True, CLEAN, (0,), id="0.25-away-clean"),
    pytest.param(0.4, False, CLEAN, (0,), id="0.4-across-clean"),
    pytest.param(0.15, False, {"range_sigma": 0.02, "dropout": 0.05}, (0, 1), id="0.15-across-2cm"),
    pytest.param(0.25, True, {"range_sigma": 0.02, "dropout": 0.05}, (0, 1), id="0.25-away-2cm"),
    pytest.param(0.4, False, {"range_sigma": 0.02, "dropout": 0.05}, (0, 1), id="0.4-across-2cm"),
])
def test_a_reversing_mover_is_reported_going_the_new_way_within_half_a_second(speed, along, sensor, seeds):
    """A robot trailing a pingpong mover has the lag's worth of 2·v·lag less room than predicted when it turns
    back (dynabarn_127, movers_41). The whole-window fit took 1.0-1.2 s for a 0.15 m/s mover (and with σ 2 cm
    at 0.25 m/s); the two-run split sees it in 0.2-0.4 s. A slow mover going straight away under noise can
    still take longer (2.2 s measured once at 0.15 m/s), so that case is not pinned here."""
    for seed in seeds:
        lag = _reversal_latency(speed, sensor, seed, along)
        assert lag <= 0.5, f"seed {seed}: the track showed the reversal after {lag:.1f} s"


def test_a_mover_emerging_half_hidden_behind_another_mover_is_tracked():
    """Two movers climb across the robot's view, the far one from straight behind the near one and slowly
    out from behind it, so its arc is cut by the near mover from the first scan it shows on (movers_18: a
    mover first seen cut by other movers was never a tracking candidate, was mapped as static, and rna hit it).
    The ground truth says which scans show the far mover's arc cut by the near one, and judges the tracks."""
    near, far = 1.5, 3.5  # metres ahead of the robot
    a0, a1, lead = math.radians(-35), math.radians(35), math.radians(15)

    def climb(k, b0, b1):
        return [[2.0 + k, 4.0 + k * math.tan(b0)], [2.0 + k, 4.0 + k * math.tan(b1)]]

    v_near = 0.15
    v_far = v_near * far * (math.tan(a1 + lead) - math.tan(a0)) / (near * (math.tan(a1) - math.tan(a0)))
    world = world_from_dict({"size": [12.0, 10.0], "start": [2.0, 4.0], "goal": [11.0, 4.0], "start_yaw": 0.0, "mover": [
        {"radius": 0.3, "path": climb(near, a0, a1), "speed": v_near, "mode": "pingpong"},
        {"radius": 0.3, "path": climb(far, a0, a1 + lead), "speed": v_far, "mode": "pingpong"}]})
    for sensor in (CLEAN, {"range_sigma": 0.02, "dropout": 0.05}):
        sim, lidar, memory = _make(world, sensor)
        tracker = Tracker(TrackerConfig.for_noise(sensor["range_sigma"]))
        front, hidden = world.movers
        cut = tracked = 0
        try:
            while sim.t < 12.0:
                scan, found = _track_scan(sim, lidar, tracker, memory)
                ph, pf = np.asarray(hidden.position(sim.t)), np.asarray(front.position(sim.t))
                is_cut = False
                for c in cluster_scan(scan, tracker.config.cluster_gap):
                    on_hidden = np.abs(np.hypot(*(scan.points[c] - ph).T) - hidden.radius) < 0.05
                    if on_hidden.mean() > 0.8:
                        is_cut |= any(abs(math.dist(scan.points[k], pf) - front.radius) < 0.05 for _, k in occluders(scan, c))
                if is_cut and sim.t > 1.5:  # after the 1.5 s a track needs to be confirmed
                    cut += 1
                    tracked += any(math.dist(f.position, ph) < 0.3 for f in found)
        finally:
            sim.close()
        assert cut >= 20, cut  # the far mover really was cut by the near one for seconds
        assert tracked >= 0.6 * cut, f"sigma {sensor['range_sigma']}: tracked in {tracked} of {cut} scans with its arc cut"


def _confirmation_after_merge(sensor: dict) -> tuple[list[float | None], int]:
    """Two movers pass side by side (centres 0.75 m apart across the robot's line of sight, so their hits
    form one cluster too wide and too flat for a mover) from 0.4 s after they come into view for about
    0.6 s. Per mover: seconds from coming into view until it is reported moving (None: never); and the
    scans the ground truth shows them merged in one cluster."""
    v, gap, meet = 0.3, 0.75, 0.8
    world = world_from_dict({"size": [12.0, 9.0], "start": [2.25, 4.25], "goal": [11.25, 4.25], "start_yaw": 0.0, "mover": [
        {"radius": 0.3, "path": [[4.5, 4.25 - gap / 2], [11.5, 4.25 - gap / 2]], "speed": v},
        {"radius": 0.3, "path": [[4.5 + 2 * v * meet, 4.25 + gap / 2], [3.5, 4.25 + gap / 2]], "speed": v}]})
    sim, lidar, memory = _make(world, sensor)
    tracker = Tracker(TrackerConfig.for_noise(sensor["range_sigma"]))
    reach = lidar.config.max_range - tracker.config.range_margin
    in_view, confirmed, merged = [None, None], [None, None], 0
    try:
        while sim.t < 4.0:
            scan, found = _track_scan(sim, lidar, tracker, memory)
            on = []
            for k, mover in enumerate(world.movers):
                true_p = np.asarray(mover.position(sim.t))
                on.append(scan.hit & (np.abs(np.hypot(*(scan.points - true_p).T) - mover.radius) < 0.1))
                if in_view[k] is None and on[k].sum() >= 4 and scan.ranges[on[k]].max() < reach:
                    in_view[k] = sim.t
                if in_view[k] is not None and confirmed[k] is None and any(math.dist(m.position, true_p) < 0.3 for m in found):
                    confirmed[k] = sim.t - in_view[k]
            merged += any(on[0][c].sum() >= 3 and on[1][c].sum() >= 3 for c in cluster_scan(scan, tracker.config.cluster_gap))
    finally:
        sim.close()
    return confirmed, merged


@pytest.mark.parametrize("sensor", SENSORS)
def test_movers_merged_into_one_cluster_just_after_coming_into_view_are_still_confirmed_within_1s(sensor):
    """dynabarn_227, movers_12: a mover merged with another one before its track was confirmed; the young
    track, followed only once moving, died in the merge, and a new one needed 0.7 s more after it (1.7-1.8 s
    in all). Young tracks with a motion to predict are followed through the merge now."""
    confirmed, merged = _confirmation_after_merge(sensor)
    assert merged >= 4, f"the movers were merged on {merged} scans only: the scene tests nothing"
    for k, after in enumerate(confirmed):
        assert after is not None and after <= 1.0 + 1e-9, f"mover {k} confirmed {after} s after coming into view"


def _tracked_after_a_lost_track(sensor: dict, path, lost: float = 4.5, until: float = 12.0) -> tuple[int, int]:
    """A slow small mover (radius 0.2, 0.16 m/s, back and forth on ``path``) near a standing robot on 0.5 m
    cells. For the first ``lost`` seconds its track is lost (the scans are mapped, nothing is tracked: its
    hits go into the map as a static obstacle's would); then tracking runs. Returns (scans on which it is
    reported within 0.3 m, scans judged) from 3 s after tracking starts: the cells it stood on at the first
    scan were never seen free, so it is taken for structure until it has moved off them (2.2-2.6 s)."""
    world = world_from_dict({"size": [8.0, 8.0], "cell": 0.5, "start": [2.25, 4.25], "goal": [7.25, 4.25], "start_yaw": 0.0,
                             "mover": [{"radius": 0.2, "path": path, "speed": 0.16, "mode": "pingpong"}]})
    mover = world.movers[0]
    sim, lidar, memory = _make(world, sensor)
    tracker = Tracker(TrackerConfig.for_noise(sensor["range_sigma"]))
    judged = reported = 0
    try:
        while sim.t < until:
            if sim.t < lost:
                sim.step(SCAN_STEPS)
                memory.update(lidar.scan(sim.robot.pose(), sim.t))
                continue
            _, found = _track_scan(sim, lidar, tracker, memory)
            if sim.t > lost + 3.0:
                judged += 1
                reported += any(math.dist(m.position, mover.position(sim.t)) < 0.3 for m in found)
    finally:
        sim.close()
    return reported, judged


@pytest.mark.parametrize("sensor", SENSORS)
@pytest.mark.parametrize("path", [[[3.45, 3.0], [3.45, 5.5]], [[3.2, 4.25], [5.5, 4.25]]], ids=["across", "along"])
def test_a_slow_small_mover_mapped_while_its_track_was_lost_is_tracked_again(sensor, path):
    """movers_40: a mover of radius 0.2 at 0.16 m/s covers a 0.5 m cell for seconds. While its track was
    lost its hits were mapped, its cells reached the 15 hit-scans that make a cell established static
    structure, and from then on it was taken for structure and tracked only 0.5 m away. A cell seen free
    before it became occupied counts as established only after moved_in_seconds: the mover must be
    reported on 90% of the scans from 3 s after tracking starts."""
    reported, judged = _tracked_after_a_lost_track(sensor, path)
    assert reported >= 0.9 * judged, f"reported on {reported} of {judged} scans"



def test_the_tracker_keeps_when_cells_were_seen_free_within_the_sensor_range_as_over_the_whole_grid():
    """``Tracker._stamp_free`` stamps only the cells within the sensor's range (a pass over a 384² map per
    scan cost 0.56 ms). Against a tracker stamping the whole grid, fed the same scans and map while the robot
    drives through the default world (boxes, two movers) and out of range of where it started: on every scan
    the stamps of the occupied cells under the hits (the ones the tracker reads) are the same, and so is what
    it reports."""

    class WholeGrid(Tracker):
        def _stamp_free(self, scan, memory, t):
            if self._free_at is None:
                self._free_at = np.full(memory.state.shape, -np.inf)
            self._free_at[memory.state == FREE] = t

    world = load_world(SHIPPED_WORLDS / "default.toml")
    for sensor in (CLEAN, NOISY):
        sim, lidar, memory = _make(world, sensor)
        ranged, whole = (cls(TrackerConfig.for_noise(sensor["range_sigma"])) for cls in (Tracker, WholeGrid))
        read = 0
        try:
            for k in range(170):
                _place_robot(sim, (1.0 + 0.11 * k, 1.0 + 0.07 * k), 0.5)
                sim.step(SCAN_STEPS)
                scan = lidar.scan(sim.robot.pose(), sim.t)
                a, b = ranged.update(scan, memory), whole.update(scan, memory)
                assert a == b and np.array_equal(ranged.moving_indices, whole.moving_indices), f"t = {sim.t:.1f}"
                cells = memory.grid.cells_of(scan.points[scan.hit])
                occupied = memory.state[cells[:, 0], cells[:, 1]] == OCCUPIED
                i, j = cells[occupied].T
                assert np.array_equal(ranged._free_at[i, j], whole._free_at[i, j]), f"t = {sim.t:.1f}"
                read += int(np.isfinite(whole._free_at[i, j]).sum())
                memory.update(scan, exclude=ranged.moving_indices)
        finally:
            sim.close()
        assert read >= 100  # cells seen free, then occupied, were read


def _circle_scan(t, origin, circles, n_rays=360, max_range=4.6, segments=()):
    """A noise-free 360° scan from ``origin`` of discs ((centre, radius) pairs) and wall segments ((a, b) pairs),
    by exact ray-circle and ray-segment intersection."""
    from rna_bullet.types import Scan

    o = np.asarray(origin, dtype=float)
    angles = np.arange(n_rays) * (2 * math.pi / n_rays)
    u = np.column_stack([np.cos(angles), np.sin(angles)])
    ranges = np.full(n_rays, max_range)
    for c, r in circles:
        rel = np.asarray(c, dtype=float) - o
        b = u @ rel
        disc = b * b - (float(rel @ rel) - r * r)
        near = np.where(disc >= 0, b - np.sqrt(np.maximum(disc, 0.0)), np.inf)
        ranges = np.minimum(ranges, np.where(near > 0, near, np.inf))
    for a, b in segments:
        a, e = np.asarray(a, dtype=float), np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
        w = a - o
        den = u[:, 0] * e[1] - u[:, 1] * e[0]
        safe = np.where(np.abs(den) > 1e-12, den, np.nan)
        along, on = (w[0] * e[1] - w[1] * e[0]) / safe, (w[0] * u[:, 1] - w[1] * u[:, 0]) / safe
        with np.errstate(invalid="ignore"):
            ranges = np.minimum(ranges, np.where((along > 0) & (on >= 0) & (on <= 1), along, np.inf))
    hit = ranges < max_range
    return Scan(t=t, origin=(float(o[0]), float(o[1])), angles=angles, ranges=ranges, hit=hit, points=o + u * ranges[:, None],
                max_range=max_range, directions=u)


def test_a_mover_that_first_shows_merged_with_a_followed_mover_is_tracked_by_explaining_away():
    """movers_23: a mover stepped out beside a confirmed mover, and their hits made one cluster too wide for
    either. The followed mover's hits are taken out of it and the rest is a candidate again, so the newcomer
    gets a track of its own. Synthetic scans and the memory map (no physics): mover A crosses the view 2 m ahead at
    0.3 m/s alone for 2 s; then B is beside it (centres 0.7 m apart across the line of sight) with the same
    velocity, merged into A's cluster on every scan; B must be reported within 1 s."""
    v = np.array([0.0, 0.3])
    origin = np.array([5.0, 5.0])
    a0, b_offset, appear = origin + (2.0, -1.2), np.array([0.0, 0.7]), 2.0
    tracker = Tracker(TrackerConfig())
    memory = MemoryGrid(GridSpec(cell=0.25, shape=(40, 40)))
    merged = reported_b = 0
    first_b = None
    for k in range(1, 41):
        t = 0.1 * k
        a = a0 + v * t
        circles = [(a, 0.3)] + ([(a + b_offset, 0.3)] if t >= appear - 1e-9 else [])
        scan = _circle_scan(t, origin, circles)
        found = tracker.update(scan, memory)
        memory.update(scan, exclude=tracker.moving_indices)
        if t < appear - 1e-9:
            continue
        b = a + b_offset
        on_a = scan.hit & (np.abs(np.hypot(*(scan.points - a).T) - 0.3) < 1e-6)
        on_b = scan.hit & (np.abs(np.hypot(*(scan.points - b).T) - 0.3) < 1e-6)
        merged += any(on_a[c].any() and on_b[c].any() for c in cluster_scan(scan, tracker.config.cluster_gap))
        assert any(math.dist(m.position, a) < 0.3 for m in found), f"t = {t:.1f}: mover A is not reported"
        if any(math.dist(m.position, b) < 0.3 for m in found):
            reported_b += 1
            first_b = t if first_b is None else first_b
    assert merged >= 18, f"the two were in one cluster on {merged} scans only: the scene tests nothing"
    assert first_b is not None and first_b - appear <= 1.0 + 1e-9, f"B first reported at {first_b}"


def _noisy(scan, rng, sigma, dropout):
    """The scan with Gaussian range noise and dropped rays (NaN), as the lidar makes them."""
    from rna_bullet.types import Scan

    ranges = scan.ranges + np.where(scan.hit, rng.normal(0.0, sigma, len(scan.ranges)), 0.0)
    ranges[rng.random(len(ranges)) < dropout] = np.nan
    o = np.asarray(scan.origin)
    return Scan(t=scan.t, origin=scan.origin, angles=scan.angles, ranges=ranges, hit=scan.hit & np.isfinite(ranges),
                points=o + scan.directions * ranges[:, None], max_range=scan.max_range, directions=scan.directions)


@pytest.mark.parametrize("sigma", [0.0, 0.02], ids=["clean", "noise2cm-dropout5pct"])
@pytest.mark.parametrize("heading", ["across", "towards"])
def test_movers_overlapping_each_other_are_reported_as_one_moving_obstacle_covering_both(sigma, heading):
    """heldout2_movers_40, heldout2_dynabarn_259: scripted movers pass through one another, and two that overlap
    make one cluster no circle fits; neither had a track, and the blob was mapped as static until it reached
    the robot. Synthetic scans and the memory map: discs of radius 0.4 and 0.35 m, centres 0.3 m apart, move
    together at 0.3 m/s across the view or towards the standing robot from 3.2 m. From 1.5 s after they come
    into view on, one reported moving obstacle must cover what the robot sees of both: every hit on either
    within 0.1 m of its disc, at the movers' speed within 0.1 m/s."""
    rng = np.random.default_rng(3)
    origin = np.array([5.0, 5.0])
    if heading == "across":
        a0, v = origin + (3.0, -1.2), np.array([0.0, 0.3])
    else:
        a0, v = origin + (3.2, 0.2), np.array([-0.3, 0.0])
    offset = np.array([0.15, 0.26])  # B's centre from A's: 0.3 m, less than 0.4 + 0.35
    tracker = Tracker(TrackerConfig.for_noise(sigma))
    memory = MemoryGrid.for_noise(GridSpec(cell=0.25, shape=(40, 40)), sigma)
    merged = covered = late = 0
    for k in range(1, 51):  # 5 s
        t = 0.1 * k
        a = a0 + v * t
        b = a + offset
        scan = _circle_scan(t, origin, [(a, 0.4), (b, 0.35)])
        if sigma > 0:
            scan = _noisy(scan, rng, sigma, 0.05)
        found = tracker.update(scan, memory)
        memory.update(scan, exclude=tracker.moving_indices)
        on_a = scan.hit & (np.abs(np.hypot(*(scan.points - a).T) - 0.4) < 3 * sigma + 1e-6)
        on_b = scan.hit & (np.abs(np.hypot(*(scan.points - b).T) - 0.35) < 3 * sigma + 1e-6)
        merged += any(on_a[c].sum() >= 3 and on_b[c].sum() >= 3 for c in cluster_scan(scan, tracker.config.cluster_gap))
        if t < 1.5 - 1e-9:
            continue
        late += 1
        seen = scan.points[on_a | on_b]
        covered += any(
            np.all(np.hypot(*(seen - m.position).T) <= m.radius + 0.1) and abs(math.hypot(*m.velocity) - 0.3) <= 0.1
            for m in found
        )
    assert merged >= 45, f"the two were in one cluster on {merged} of 50 scans only: the scene tests nothing"
    assert covered >= 0.9 * late, f"both movers covered by a reported obstacle on {covered} of {late} scans from 1.5 s on"


def _crossing_out_of_sight(sigma: float, seed: int, hidden: tuple[float, float], turn: float = math.inf, until: float = 2.0):
    """A mover crossing the view of a standing sensor 2.5 m ahead at 0.33 m/s, tracked, is out of sight over
    ``hidden`` (every ray towards it returns nothing, as behind an occluder that is not mapped), reverses at
    ``turn`` and is in view again for ``until`` seconds. Yields, per scan from its coming back on, (time since
    it came back, its true centre, its true x velocity, the tracker's moving obstacles)."""
    rng = np.random.default_rng(seed)
    origin = np.array([5.0, 5.0])
    tracker = Tracker(TrackerConfig.for_noise(sigma))
    memory = MemoryGrid.for_noise(GridSpec(cell=0.25, shape=(40, 40)), sigma)
    for k in range(1, round(10 * (hidden[1] + until)) + 1):
        t = 0.1 * k
        x = 4.0 + 0.33 * t if t <= turn else 4.0 + 0.33 * turn - 0.33 * (t - turn)
        mover = np.array([x, 7.5])
        scan = _circle_scan(t, origin, [(mover, 0.25)])
        if sigma > 0:
            scan = _noisy(scan, rng, sigma, 0.05)
        if hidden[0] - 1e-9 <= t < hidden[1] - 1e-9:
            scan.ranges[scan.hit] = np.nan
            scan.points[scan.hit] = np.nan
            scan.hit[:] = False
        found = tracker.update(scan, memory)
        memory.update(scan, exclude=tracker.moving_indices)
        if t >= hidden[1] - 1e-9:
            yield t - hidden[1], mover, (0.33 if t <= turn else -0.33), found


def _reported_after_reversal_out_of_sight(sigma: float, seed: int, hidden: tuple[float, float] = (2.0, 3.2),
                                         turn: float = 2.2) -> float | None:
    """The time from the mover's coming back (see _crossing_out_of_sight) to its first report going the new
    way within 0.3 m (None: not within 2 s)."""
    for since, mover, _, found in _crossing_out_of_sight(sigma, seed, hidden, turn):
        if any(math.dist(m.position, mover) < 0.3 and m.velocity[0] < -0.1 for m in found):
            return since
    return None


@pytest.mark.parametrize("sigma", [0.0, 0.02], ids=["clean", "noise2cm-dropout5pct"])
def test_a_mover_that_reverses_out_of_sight_is_reported_going_the_new_way_as_it_comes_back(sigma):
    """heldout2_dynabarn_208, heldout_dynabarn_13: a mover reversed while hidden behind, or merged with, another
    mover; its track's prediction went on the old way, out of the gate, and the mover came back as a new track,
    which needs 0.7 s or more to be confirmed: it was in reach of the robot before that. A moving track is gated
    on the stretch of its line it could have reached either way since it was last seen, so it keeps the mover.
    Here out of sight for 1.2 s, reversing 0.2 s after it vanished (0.66 m from where its track predicts it when
    it comes back): reported going the new way within 0.3 s of coming back."""
    for seed in range(3):
        delay = _reported_after_reversal_out_of_sight(sigma, seed)
        assert delay is not None and delay <= 0.3 + 1e-9, f"seed {seed}: reported going the new way {delay} s after it came back"


@pytest.mark.parametrize("sigma", [0.0, 0.02], ids=["clean", "noise2cm-dropout5pct"])
def test_a_moving_track_seen_again_after_coasting_is_reported_moving_on_every_scan(sigma):
    """heldout2_movers_20: a confirmed mover, merged into other movers' hits for 0.7 s, was seen again with
    only a few centres left in its track's window, and too few centres were taken as a reason to stop
    calling it moving: it went unreported for half a second. Here a mover crossing the view is out of sight
    for 0.8 s (its track coasts, reported where it should be) and then in view again: it must be reported
    within 0.3 m of its centre, going its way, on every scan of the 1.5 s after it comes back."""
    for seed in range(3):
        missed = [round(since, 1) for since, mover, vx, found in _crossing_out_of_sight(sigma, seed, (2.0, 2.8), until=1.5)
                  if not any(math.dist(m.position, mover) < 0.3 and m.velocity[0] * vx > 0 for m in found)]
        assert not missed, f"seed {seed}: not reported on the scans {missed} s after it came back"


def _straight_at_the_sensor_latency(sigma: float, seed: int, speed: float, angle: float) -> tuple[float, float | None]:
    """A mover (radius 0.3 m) drives at ``speed`` straight toward a standing sensor from 6 m away, beyond its
    4.6 m range, on a bearing ``angle``. Returns (when it came into view: 4 rays or more on it, all within the
    range the tracker fits; when it was first reported within 0.3 m of its centre and 0.15 m/s of its
    velocity, None if not before it is 1.2 m away)."""
    rng = np.random.default_rng(seed)
    origin = np.array([8.0, 8.0])
    tracker = Tracker(TrackerConfig.for_noise(sigma))
    memory = MemoryGrid.for_noise(GridSpec(cell=0.25, shape=(64, 64)), sigma)
    u = np.array([math.cos(angle), math.sin(angle)])
    v = -speed * u
    reach = 4.6 - tracker.config.range_margin
    in_view = None
    for k in range(1, 200):
        t = 0.1 * k
        mover = origin + 6.0 * u + v * t
        if math.dist(mover, origin) < 1.2:
            break
        scan = _circle_scan(t, origin, [(mover, 0.3)])
        if sigma > 0:
            scan = _noisy(scan, rng, sigma, 0.05)
        found = tracker.update(scan, memory)
        memory.update(scan, exclude=tracker.moving_indices)
        on = scan.hit & (np.abs(np.hypot(*(scan.points - mover).T) - 0.3) < 0.1)
        if in_view is None and on.sum() >= 4 and scan.ranges[on].max() < reach:
            in_view = t
        if in_view is not None and any(math.dist(m.position, mover) < 0.3 and math.dist(m.velocity, v) < 0.15 for m in found):
            return in_view, t
    return in_view, None


@pytest.mark.parametrize("sigma", [0.0, 0.02], ids=["clean", "noise2cm-dropout5pct"])
@pytest.mark.parametrize("speed", [0.2, 0.4])
def test_a_mover_driving_at_a_standing_sensor_is_reported_within_half_a_second_of_coming_into_view(sigma, speed):
    """heldout2_movers_20: a mover that came out from behind another one was reported 0.7 s after it showed
    alone, 0.1 s before it hit the robot. Its hits stood where the scan a second before had seen free space:
    something moved in there, which no static object does, so only its speed was in question, and four
    centres tell it. Reported within 0.5 s of coming into view (0.7 s at least before), three seeds, three
    bearings (a noise-free sensor too)."""
    for seed, angle in enumerate((0.3, 2.0, 4.0)):
        in_view, reported = _straight_at_the_sensor_latency(sigma, seed, speed, angle)
        assert in_view is not None, "the mover never came into view: the scene tests nothing"
        assert reported is not None and reported - in_view <= 0.5 + 1e-9, f"seed {seed}: reported {reported} s, in view {in_view} s"


def _box_face_behind_a_passing_mover(seed: int) -> int:
    """A standing sensor sees, for the first time, the corner and part of the near face of a 1 m box 3.4 m away,
    while a mover (radius 0.25 m) passes in front of the face at 0.3 m/s and cuts it off at one end
    (dynamic_dense s1 in scripts/false_motion.py). σ 2 cm, 5% dropout, 6 s. Returns the scans on which a
    moving obstacle was reported farther than 0.8 m from the mover (the box: all false)."""
    rng = np.random.default_rng(seed)
    tracker = Tracker(TrackerConfig.for_noise(0.02))
    memory = MemoryGrid.for_noise(GridSpec(cell=0.5, shape=(32, 26)), 0.02)
    (x0, y0), (x1, y1) = (6.0, 6.0), (7.0, 7.0)
    box = [((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))]
    false = 0
    for k in range(1, 61):
        t = 0.1 * k
        mover = np.array([8.0, 5.6 + 0.3 * t])
        scan = _noisy(_circle_scan(t, (10.2, 7.3), [(mover, 0.25)], segments=box), rng, 0.02, 0.05)
        found = tracker.update(scan, memory)
        memory.update(scan, exclude=tracker.moving_indices)
        false += any(math.dist(m.position, mover) > 0.8 for m in found)
    return false


def test_a_box_face_cut_off_by_a_mover_passing_in_front_is_not_reported_moving():
    """The visible part of a static face that a mover in front cuts off slides with the mover, and so does the
    centre of a circle fitted to it (a corner and a piece of face fit one within the noise): a new track is not
    confirmed from views cut off by something nearer that is not structure, unless its hits moved in. 30 noise
    seeds, none with a false report (before: 5 of 30, on 16-32 scans each)."""
    false = {seed: n for seed in range(30) if (n := _box_face_behind_a_passing_mover(seed))}
    assert not false, f"the box reported moving (seed: scans): {false}"


def _tracked_through_an_overlap(sigma: float, seed: int) -> tuple[int, int]:
    """Mover A (radius 0.3 m) crosses the view of a standing sensor 2.2 m ahead at 0.3 m/s, tracked alone for
    2 s; then mover B (0.35 m), standing, is there beside it across the line of sight, overlapping it (scripted
    movers pass through one another): one cluster no circle fits, in space seen free, a blob. Returns (scans
    over the next second, of those the scans on which a reported mover lay within 0.3 m of A's centre with A's
    velocity within 0.15 m/s)."""
    rng = np.random.default_rng(seed)
    origin = np.array([5.0, 5.0])
    tracker = Tracker(TrackerConfig.for_noise(sigma))
    memory = MemoryGrid.for_noise(GridSpec(cell=0.25, shape=(40, 40)), sigma)
    va = np.array([0.0, 0.3])
    b = np.array([7.2, 4.82])  # 0.42 m beside where A is at 2 s, across the line of sight
    scans = kept = 0
    for k in range(1, 31):
        t = 0.1 * k
        a = np.array([7.2, 3.8]) + va * t
        scan = _circle_scan(t, origin, [(a, 0.3)] + ([(b, 0.35)] if t >= 2.0 - 1e-9 else []))
        if sigma > 0:
            scan = _noisy(scan, rng, sigma, 0.05)
        found = tracker.update(scan, memory)
        memory.update(scan, exclude=tracker.moving_indices)
        if t >= 2.0 - 1e-9:
            scans += 1
            kept += any(math.dist(m.position, a) < 0.3 and math.dist(m.velocity, va) < 0.15 for m in found)
    return scans, kept


@pytest.mark.parametrize("sigma", [0.0, 0.02], ids=["clean", "noise2cm-dropout5pct"])
def test_a_moving_track_keeps_its_own_motion_when_its_mover_is_merged_into_a_blob(sigma):
    """movers_18 (dstar-lite), heldout2_dynabarn_259: two movers overlapping make a blob, and the blob's
    centroid was taken to continue the moving track of one of them: the track took the blob's motion for the
    mover's, lost its standing as a mover, and the mover was reported again only 0.3 s before it hit the
    robot. A moving track is not continued by a blob: unseen, it is extrapolated with its own motion. The
    merged mover must be reported with its own velocity on 80% of the scans of the next second (before: on 1-4
    of 11 with σ 2 cm)."""
    for seed in range(3):
        scans, kept = _tracked_through_an_overlap(sigma, seed)
        assert kept >= 0.8 * scans, f"seed {seed}: the merged mover was reported with its own motion on {kept} of {scans} scans"


def _fast_mover_latency(sigma: float, seed: int, speed: float) -> float | None:
    """A sensor that has just started (its first scan at 0.1 s: no earlier scan to tell that something moved in)
    sees a mover (radius 0.3 m) crossing its view 2 m ahead at ``speed``. Returns the time of its first report
    within 0.3 m, moving its way (None: not within 1.5 s)."""
    rng = np.random.default_rng(seed)
    origin = np.array([5.0, 5.0])
    tracker = Tracker(TrackerConfig.for_noise(sigma))
    memory = MemoryGrid.for_noise(GridSpec(cell=0.25, shape=(40, 40)), sigma)
    for k in range(1, 16):
        t = 0.1 * k
        mover = np.array([4.0 + speed * (t - 0.1), 7.0])
        scan = _circle_scan(t, origin, [(mover, 0.3)])
        if sigma > 0:
            scan = _noisy(scan, rng, sigma, 0.0)
        found = tracker.update(scan, memory)
        memory.update(scan, exclude=tracker.moving_indices)
        if any(math.dist(m.position, mover) < 0.3 and m.velocity[0] > 0.5 * speed for m in found):
            return t
    return None


@pytest.mark.parametrize("sigma", [0.0, 0.01], ids=["clean", "noise1cm"])
@pytest.mark.parametrize("speed", [0.9, 1.5])
def test_a_fast_mover_in_view_from_the_first_scan_is_reported_on_the_fourth(sigma, speed):
    """Late answers among fast movers (crossing_square_051 of the crossing suite's development set: hit 0.96 s
    after the start): a new track was confirmed moving after 5 centres over 0.5 s and 3 scans above the
    threshold, 0.7 s, in which a mover at 1.5 m/s covers a metre; at the start no earlier scan tells that
    something moved in, so the early confirmation cannot help. A young track that moves fast and clearly (0.5 m/s
    or more, six standard errors with noise, on four uncut views) is confirmed on its fourth centre: reported
    0.4 s after the first scan (0.7 s before), three seeds."""
    for seed in range(3):
        reported = _fast_mover_latency(sigma, seed, speed)
        assert reported is not None and reported <= 0.4 + 1e-9, f"seed {seed}: first reported at {reported} s"


def _coasting_errors(sigma: float, seed: int, speed: float = 1.0) -> list[float]:
    """A mover crossing the view of a standing sensor 2.5 m ahead at ``speed``, tracked for 2 s, then hidden for
    0.8 s (every ray towards it returns nothing): per hidden scan, the distance from the reported obstacle nearest
    to the mover's true centre (inf: none reported)."""
    rng = np.random.default_rng(seed)
    origin = np.array([5.0, 5.0])
    tracker = Tracker(TrackerConfig.for_noise(sigma))
    memory = MemoryGrid.for_noise(GridSpec(cell=0.25, shape=(40, 40)), sigma)
    errors = []
    for k in range(1, 29):
        t = 0.1 * k
        mover = np.array([3.5 + speed * t, 7.5])
        scan = _circle_scan(t, origin, [(mover, 0.25)], max_range=6.0)
        if sigma > 0:
            scan = _noisy(scan, rng, sigma, 0.0)
        hidden = t >= 2.0 - 1e-9
        if hidden:
            scan.ranges[scan.hit] = np.nan
            scan.points[scan.hit] = np.nan
            scan.hit[:] = False
        found = tracker.update(scan, memory)
        memory.update(scan, exclude=tracker.moving_indices)
        if hidden:
            errors.append(min((math.dist(m.position, mover) for m in found), default=math.inf))
    return errors


@pytest.mark.parametrize("sigma", [0.0, 0.01], ids=["clean", "noise1cm"])
def test_a_hidden_moving_track_is_reported_where_its_motion_takes_it(sigma):
    """A moving track unseen for a while is extrapolated with its velocity (moving_coast), so the planners
    avoid the mover where it is, not where it was last seen: a mover at 1 m/s hidden for 0.8 s is reported within
    0.15 m of its true centre on every hidden scan (a tracker that kept the last seen position would be 0.8 m off)."""
    for seed in range(3):
        errors = _coasting_errors(sigma, seed)
        assert max(errors) <= 0.15, f"seed {seed}: reported {np.round(errors, 2).tolist()} m from the hidden mover"
