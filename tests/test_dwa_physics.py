"""`dwa` through the episode loop in PyBullet: arrival without contact, the dynamic window, a mover crossing ahead.

Physics judges the contacts; the movers' true positions (the world's formula) judge
the crossing scene. Every fresh command the controller gives is checked against the
dynamic window of the velocity the loop measured and handed to it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from oracles import shortest_length

from rna_bullet.control.dwa import DWACommand
from rna_bullet.episode import run
from rna_bullet.planning import make_planner, register_planner
from rna_bullet.world import load_world, resolve_world_path, static_occupancy, world_from_dict

SHIPPED = ("open_field", "clutter", "crossing")


class Watched:
    """The registry's `dwa`, every call's measured velocity and command recorded (a planner of its own name)."""

    def __init__(self, config, true_static):
        self.inner = make_planner("dwa", config)
        self.calls: list[tuple[tuple[float, float], DWACommand]] = []

    def command(self, pose, velocity, memory, movers, goal_xy, t):
        cmd = self.inner.command(pose, velocity, memory, movers, goal_xy, t)
        self.calls.append((tuple(velocity), cmd))
        return cmd

    def __getattr__(self, name):  # global_plan, extras, config: the controller's own
        return getattr(self.inner, name)


_made: list[Watched] = []
register_planner("dwa-watched", lambda c, t: _made.append(Watched(c, t)) or _made[-1], drives=True, replace=True)
_cache: dict = {}


def watched_run(world):
    """The result and the watched controller of one `dwa` run (cached per world name)."""
    key = world if isinstance(world, str) else None
    if key is not None and key in _cache:
        return _cache[key]
    result = run(load_world(resolve_world_path(world)) if key is not None else world, "dwa-watched")
    out = (result, _made[-1])
    if key is not None:
        _cache[key] = out
    return out


@pytest.mark.parametrize("name", SHIPPED)
def test_dwa_arrives_without_contact_on_the_shipped_world(name):
    result, ctrl = watched_run(name)
    assert result.status == "arrived", result.summary_line()
    assert result.collisions == () and result.min_clearance > 0
    world = load_world(resolve_world_path(name))
    optimum = shortest_length(static_occupancy(world), world.start_cell, world.goal_cell, world.robot.neighbourhood) * world.cell
    assert result.path_length <= 1.3 * optimum, f"{result.path_length:.2f} m driven, grid optimum {optimum:.2f} m"
    assert result.sim_time < 2.0 * optimum / world.robot.speed  # no dawdling, no long recovery
    assert result.extras["recoveries"] == ctrl.inner.recoveries


@pytest.mark.parametrize("name", SHIPPED)
def test_dwa_commands_in_physics_stay_in_the_dynamic_window_of_the_measured_velocity(name):
    result, ctrl = watched_run(name)
    cfg = ctrl.inner.config
    dt = cfg.control_period
    fresh = [(vel, cmd) for k, (vel, cmd) in enumerate(ctrl.calls) if k == 0 or cmd is not ctrl.calls[k - 1][1]]
    assert len(fresh) == result.decisions >= 0.9 * result.sim_time / dt  # a decision every control period, held between
    for (v0, w0), cmd in fresh:
        assert v0 - cfg.decel_lim_x * dt - 1e-9 <= cmd.v <= v0 + cfg.acc_lim_x * dt + 1e-9, (v0, cmd.v)
        assert abs(cmd.omega - w0) <= max(cfg.acc_lim_theta, cfg.decel_lim_theta) * dt + 1e-9, (w0, cmd.omega)
        assert cfg.min_vel_x <= cmd.v <= cfg.max_vel_x and abs(cmd.omega) <= cfg.max_vel_theta
    # The limits bound: starting off, it asked for all the window's speed-up, and it reached cruise speed.
    assert any(cmd.v == pytest.approx(v0 + cfg.acc_lim_x * dt, abs=1e-6) for (v0, _), cmd in fresh)
    assert max(cmd.v for _, cmd in fresh) == pytest.approx(cfg.max_vel_x)


def crossing_scene(with_mover: bool):
    """A 10 m x 8 m field, the goal 7.5 m due east; a mover (radius 0.3 m, 0.4 m/s) walks north across the
    straight line at x = 5 m, timed to meet the robot there as it drives alone (checked by the test)."""
    mover = {"radius": 0.3, "path": [[5.0, 0.5], [5.0, 7.5]], "speed": 0.4, "mode": "pingpong", "phase": 0.77}
    return world_from_dict({"size": [10.0, 8.0], "start": [1.25, 4.25], "goal": [8.75, 4.25], "start_yaw": 0.0,
                            "time_limit": 60.0, "mover": [mover] if with_mover else []}, file="test_dwa_physics")


def test_dwa_slows_down_or_swerves_for_a_mover_crossing_ahead_and_then_reaches_the_goal():
    alone, _ = watched_run(crossing_scene(False))
    world = crossing_scene(True)
    mover = world.movers[0]
    contact = 0.17 + mover.radius
    assert alone.status == "arrived"
    # Driven as it drives alone, the robot would have run into the mover.
    assert min(math.dist((x, y), mover.position(t)) for t, x, y, _ in alone.trajectory) < contact
    result, _ = watched_run(world)
    assert result.status == "arrived" and result.collisions == (), result.summary_line()
    least = min(math.dist((x, y), mover.position(t)) for t, x, y, _ in result.trajectory)
    assert least > contact
    traj = np.asarray(result.trajectory)
    speed = np.hypot(*np.diff(traj[:, 1:3], axis=0).T) / np.diff(traj[:, 0])
    near = np.array([math.dist((5.0, 4.25), mover.position(t)) < 1.5 for t in traj[1:, 0]])  # the mover near the line
    slowed = speed[near].min() < 0.6 * world.robot.speed
    swerved = np.abs(traj[1:, 2][near] - 4.25).max() > 0.3
    assert slowed or swerved
    assert result.sim_time > alone.sim_time  # giving way cost time: not a coincidence of timing
