"""The PyBullet world: mover motion, contacts under the world's names, differential-drive kinematics."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from rna_bullet.robot_model import RobotGeometry
from rna_bullet.sim.physics import PHYSICS_HZ, Simulation
from rna_bullet.world import load_world, shipped_worlds, world_from_dict


def independent_mover_position(path, speed, mode, phase, t):
    """FORMATS.md's definition, written out separately: unfold the walk into a list of segments."""
    pts = [np.array(q, dtype=float) for q in path]
    if mode == "loop":
        walk = pts + [pts[0]]
    else:  # pingpong: A→B→…→last→…→A
        walk = pts + pts[-2::-1]
    seg = [(walk[k], walk[k + 1]) for k in range(len(walk) - 1)]
    period = sum(np.linalg.norm(b - a) for a, b in seg)
    s = (phase + speed * t) % period
    for a, b in seg:
        length = np.linalg.norm(b - a)
        if s <= length:
            return a + (b - a) * (s / length)
        s -= length
    return walk[-1]


def world(**extra):
    base = {"size": [10.0, 10.0], "start": [1.25, 5.25], "goal": [8.75, 5.25], "start_yaw": 0.0}
    base.update(extra)
    return world_from_dict(base, file="test")


@pytest.mark.parametrize("mode,phase", [("pingpong", 0.0), ("pingpong", 2.7), ("loop", 0.0), ("loop", 5.3)])
def test_mover_simulated_position_equals_the_formula_at_many_times(mode, phase):
    path = [[3.0, 2.0], [8.0, 2.0], [8.0, 8.0]]
    w = world(mover=[{"radius": 0.3, "path": path, "speed": 0.7, "mode": mode, "phase": phase}])
    with Simulation(w) as sim:
        bid = sim.mover_ids[0]
        for _ in range(40):
            sim.step(37)  # an odd stride so the samples fall at many phases of the walk
            pos, _ = p.getBasePositionAndOrientation(bid, physicsClientId=sim.client)
            expected = independent_mover_position(path, 0.7, mode, phase, sim.t)
            assert pos[0] == pytest.approx(expected[0], abs=1e-9)
            assert pos[1] == pytest.approx(expected[1], abs=1e-9)


def test_robot_driven_into_a_box_reports_a_contact_naming_that_box():
    w = world(box=[{"center": [4.0, 8.0], "size": [1.0, 1.0]}, {"center": [3.0, 5.25], "size": [0.5, 2.0]}])
    with Simulation(w) as sim:
        sim.robot.drive(0.4, 0.0)
        contacts = []
        for _ in range(5 * PHYSICS_HZ):
            contacts = sim.step()
            if contacts:
                break
        assert contacts, "the robot drove 2 m toward a box 1.5 m ahead and never touched it"
        assert {c.body for c in contacts} == {"box[1]"}
        assert contacts[0].position[0] == pytest.approx(2.75, abs=0.02)
        assert sim.clearance() <= 0.01


def test_robot_touching_the_boundary_reports_wall_and_a_mover_reports_its_name():
    w = world(start=[1.25, 0.75], start_yaw=-90.0, mover=[{"radius": 0.3, "path": [[8.0, 5.25], [2.0, 5.25]], "speed": 1.0}])
    with Simulation(w) as sim:
        sim.robot.drive(0.4, 0.0)
        names = set()
        for _ in range(4 * PHYSICS_HZ):
            names |= {c.body for c in sim.step()}
        assert "wall" in names
    w = world(mover=[{"radius": 0.3, "path": [[8.0, 5.25], [1.0, 5.25]], "speed": 1.0}])
    with Simulation(w) as sim:
        names = set()
        for _ in range(10 * PHYSICS_HZ):
            names |= {c.body for c in sim.step()}
            if names:
                break
        assert names == {"mover[0]"}


def _mover_passing_the_robot_at(gap: float):
    """Run a 0.3 m mover past the resting robot so its surface passes ``gap`` metres from the base disc;
    return the contacts reported and the smallest distance PyBullet reported for a robot–mover point."""
    rho = RobotGeometry.from_urdf().footprint_radius
    y = 5.25 + rho + 0.3 + gap
    w = world(mover=[{"radius": 0.3, "path": [[0.5, y], [3.0, y]], "speed": 0.2}])
    contacts, nearest = [], math.inf
    with Simulation(w) as sim:
        sim.robot.drive(0.0, 0.0)
        for _ in range(12 * PHYSICS_HZ):
            contacts += sim.step()
            for cp in p.getContactPoints(bodyA=sim.robot.body_id, bodyB=sim.mover_ids[0], physicsClientId=sim.client):
                nearest = min(nearest, cp[8])
        clearance = sim.min_clearance
    return contacts, nearest, clearance


def test_a_near_miss_of_5_mm_is_no_contact_while_pybullet_reports_its_point():
    contacts, nearest, clearance = _mover_passing_the_robot_at(0.005)
    assert 0.0 < nearest < 0.01  # PyBullet's manifold did hold the near point, with a positive distance ...
    assert contacts == []  # ... and it is no contact
    assert clearance == pytest.approx(0.005, abs=2e-3)  # min_clearance from the true shapes


def test_a_real_touch_of_the_same_mover_is_a_contact():
    contacts, nearest, clearance = _mover_passing_the_robot_at(-0.005)
    assert nearest <= 0.0
    assert {c.body for c in contacts} == {"mover[0]"}
    assert clearance < 0.0


def test_robot_at_rest_in_an_empty_world_reports_no_contact_for_a_minute():
    with Simulation(world()) as sim:
        sim.robot.drive(0.0, 0.0)
        start = sim.robot.pose()
        for _ in range(60):
            assert sim.step(PHYSICS_HZ) == []
        assert sim.t == pytest.approx(60.0)
        end = sim.robot.pose()
        assert math.dist(start[:2], end[:2]) < 1e-3


def test_equal_wheel_speeds_drive_straight_at_v():
    with Simulation(world()) as sim:
        v, seconds = 0.5, 6.0
        r = sim.robot.geometry.wheel_radius
        sim.robot.set_wheel_speeds(v / r, v / r)
        sim.step(int(0.5 * PHYSICS_HZ))  # let it reach speed
        x0, y0, yaw0 = sim.robot.pose()
        sim.step(int(seconds * PHYSICS_HZ))
        x1, y1, yaw1 = sim.robot.pose()
        assert abs(math.degrees(yaw1 - yaw0)) < 1.0
        assert math.dist((x0, y0), (x1, y1)) == pytest.approx(v * seconds, rel=0.05)


def test_opposite_wheel_speeds_turn_in_place():
    with Simulation(world()) as sim:
        x0, y0, yaw0 = sim.robot.pose()
        sim.robot.set_wheel_speeds(-4.0, 4.0)
        total, last = 0.0, yaw0
        for _ in range(3 * PHYSICS_HZ):
            sim.step()
            yaw = sim.robot.pose()[2]
            total += (yaw - last + math.pi) % (2 * math.pi) - math.pi
            last = yaw
        x1, y1, _ = sim.robot.pose()
        assert total > math.radians(180)  # it turned a good deal (counter-clockwise) ...
        assert math.dist((x0, y0), (x1, y1)) < 0.03  # ... on the spot


def test_robot_geometry_is_read_from_the_urdf():
    g = RobotGeometry.from_urdf()
    assert g.footprint_radius <= 0.18
    assert g.wheel_radius == pytest.approx(0.05)
    assert g.track_width == pytest.approx(0.26)


def test_clearance_is_the_distance_from_the_footprint_to_the_nearest_obstacle():
    w = world(box=[{"center": [3.0, 5.25], "size": [0.5, 2.0]}], cylinder=[{"center": [1.25, 7.25], "radius": 0.5}])
    with Simulation(w) as sim:
        rho = sim.robot.geometry.footprint_radius
        # box face at x = 2.75 is 1.5 m away; cylinder surface 1.5 m away; wall at x = 0 is 1.25 m away
        assert sim.clearance() == pytest.approx(1.25 - rho, abs=1e-3)


@pytest.mark.parametrize("path", shipped_worlds(), ids=lambda q: q.stem)
def test_every_shipped_world_builds_and_steps(path):
    w = load_world(path)
    with Simulation(w) as sim:
        n_bodies = p.getNumBodies(physicsClientId=sim.client)
        walls = 4 if w.walls else 0
        assert n_bodies == 1 + walls + len(w.boxes) + len(w.cylinders) + len(w.movers) + 1
        assert sim.step(PHYSICS_HZ) == []  # a second at rest at the start touches nothing
        assert sim.clearance() > 0


def test_tracked_minimum_clearance_equals_the_minimum_measured_at_every_step():
    w = world(
        box=[{"center": [4.0, 5.9], "size": [1.0, 0.6], "yaw": 20.0}],
        cylinder=[{"center": [6.5, 4.6], "radius": 0.3}],
        mover=[{"radius": 0.3, "path": [[8.0, 2.0], [8.0, 8.0]], "speed": 0.5}],
    )
    with Simulation(w) as sim:
        sim.robot.drive(0.5, 0.05)
        brute = sim.clearance()
        for _ in range(12 * PHYSICS_HZ):
            sim.step()
            brute = min(brute, sim.clearance())
        assert sim.min_clearance == pytest.approx(brute, abs=1e-12)
        assert brute < 0.5  # the drive did pass close to something


@pytest.mark.parametrize("degrees", [45, 90, 180])
def test_the_turn_model_of_the_predictions_matches_the_controller_turning_in_physics(degrees):
    """planning.base.TurnModel (shared by every prediction) against the pure pursuit controller turning
    the physics robot on the spot toward a route at that angle (forward only, so 180° is a full turn)."""
    from rna_bullet.control.pure_pursuit import ControllerState, PurePursuitConfig, pure_pursuit
    from rna_bullet.planning.base import TurnModel

    cfg = PurePursuitConfig(speed=0.5, allow_reverse=False)
    with Simulation(world(start_yaw=0.0)) as sim:
        x, y, _ = sim.robot.pose()
        a = math.radians(degrees)
        route = np.array([[x, y], [x + 2.0 * math.cos(a), y + 2.0 * math.sin(a)]])
        state, done = ControllerState(), None
        for _ in range(6 * 60):
            v, omega, state = pure_pursuit(sim.robot.pose(), route, cfg, state)
            sim.robot.drive(v, omega)
            sim.step(PHYSICS_HZ // 60)
            if not state.turning:
                done = sim.t
                break
    model = TurnModel(max_rate=cfg.max_yaw_rate, gain=cfg.turn_gain, done=cfg.turn_done_angle, reverse=False)
    assert done is not None
    assert done == pytest.approx(model.seconds(a), abs=0.12)


def test_the_robot_reaches_its_speed_within_the_acceleration_the_predictions_assume():
    from rna_bullet.sim.robot import ACCELERATION

    with Simulation(world()) as sim:
        sim.robot.drive(0.5, 0.0)
        sim.step(round(1.2 * 0.5 / ACCELERATION * PHYSICS_HZ))
        assert sim.robot.velocity()[0] >= 0.95 * 0.5


@pytest.mark.parametrize("planner", ["rna", "dstar-lite"])
def test_a_gap_between_an_obstacle_and_the_field_edge_is_no_way_when_the_robot_would_touch_the_edge_wall(planner):
    """The field's boundary is a wall in physics. A 0.42 m gap between a box and the field's edge leaves,
    after the box's inflation (ρ + margin), only the two cell rows next to the edge, where a robot on a
    cell centre (0.05 or 0.15 m from the edge) reaches into the wall (ρ = 0.17 m). Before the edge counted
    in the planning grid, both planners drove along it and touched the wall (dynabarn_253, noisy seed 2)."""
    from rna_bullet.episode import run

    world = world_from_dict({"size": [6.0, 3.0], "cell": 0.1, "start": [0.65, 1.55], "goal": [5.35, 1.55], "start_yaw": 0.0,
                             "box": [{"center": [3.0, 1.71], "size": [1.0, 2.58]}]})
    res = run(world, planner=planner)
    assert res.collisions == (), res.summary_line()
    assert res.status == "unreachable", res.summary_line()
