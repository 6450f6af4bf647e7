"""NavEnv: the gymnasium environment over the episode loop (rna_bullet/env.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env  # gymnasium: the [gym] extra, in [dev] too

from rna_bullet.env import NavEnv
from rna_bullet.episode import RunConfig, run
from rna_bullet.world import world_from_dict


def small(**extra):
    d = {"size": [4.0, 3.0], "start": [0.75, 1.25], "goal": [3.25, 1.25], "time_limit": 20.0,
         "box": [{"center": [2.0, 2.5], "size": [0.5, 0.5]}]}
    d.update(extra)
    return world_from_dict(d)


def test_check_env_passes_for_wheel_velocity_and_planner_control():
    for control in ("velocity", "wheels", "planner"):
        env = NavEnv(small(), control=control, memory=True, render_mode="rgb_array", frame_size=(64, 48))
        check_env(env, skip_render_check=False)
        env.close()
    env = NavEnv(small(), mode="grid", control="planner", memory=True)
    check_env(env)
    env.close()


@pytest.mark.parametrize("mode", ["physics", "grid"])
def test_a_planner_driven_episode_is_the_run_itself_step_for_step(mode):
    world = small()
    env = NavEnv(world, mode=mode, control="planner")
    obs, info = env.reset(seed=3)
    assert info["status"] == "running" and obs["goal"] == pytest.approx(world.grid.center(world.goal_cell))
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(0)
        steps += 1
    result = info["result"]
    direct = run(world, "rna", seed=3, mode=mode)
    assert info["status"] == direct.status == "arrived" and terminated and not truncated
    assert result.trajectory == direct.trajectory  # the same loop, to the digit
    assert info["min_clearance"] == result.min_clearance > 0
    assert obs["pose"][:2] == pytest.approx(direct.trajectory[-1][1:3])
    assert math.dist(obs["pose"][:2], obs["goal"]) <= world.cell / 2
    env.close()


def test_driving_straight_into_a_wall_terminates_in_a_collision_with_a_penalty():
    env = NavEnv(small(start_yaw=90.0), control="velocity")  # facing the wall at y = 3, 1.75 m away
    obs, _ = env.reset(seed=0)
    assert obs["ranges"].shape == (360,) and np.all(obs["ranges"] > 0)
    assert obs["ranges"].min() < 1.8  # the wall ahead is seen at reset, before the first step
    rewards, terminated = [], False
    for _ in range(600):
        obs, reward, terminated, truncated, info = env.step(np.array([0.5, 0.0], dtype=np.float32))
        rewards.append(reward)
        if terminated or truncated:
            break
    assert terminated and info["status"] == "collision" and info["result"].collisions[0]["body"] == "wall"
    assert rewards[-1] < -9 and info["min_clearance"] < 0.01  # (the contact comes within PyBullet's contact margin)
    assert obs["velocity"].tolist() == [0.0, 0.0]  # after the end
    env.close()


def test_standing_still_is_truncated_at_the_time_limit():
    env = NavEnv(small(), control="wheels", config=RunConfig(time_limit=0.5))
    env.reset(seed=0)
    n = 0
    while True:
        _, reward, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
        n += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and info["status"] == "timeout"
    assert n == 30  # 0.5 s of 60 Hz control periods
    assert abs(reward) < 1e-3  # no progress, no penalty
    env.close()


@pytest.mark.parametrize("mode", ["physics", "grid"])
def test_render_returns_a_frame_of_both_panels(mode):
    env = NavEnv(small(), mode=mode, control="planner", render_mode="rgb_array", frame_size=(96, 72))
    env.reset(seed=0)
    env.step(0)
    frame = env.render()
    assert frame.shape == (72, 192, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5  # a picture, not a blank
    env.close()


def test_the_grid_world_refuses_wheel_commands_and_a_world_option_must_keep_the_spaces():
    with pytest.raises(ValueError, match="control='planner' only"):
        NavEnv(small(), mode="grid", control="velocity")
    env = NavEnv(small(), control="planner", memory=True)
    env.reset(seed=0, options={"world": small(goal=[3.25, 0.75])})  # same grid: accepted
    assert env.world.goal == (3.25, 0.75)
    with pytest.raises(ValueError, match="observation space differs"):
        env.reset(seed=0, options={"world": small(size=[5.0, 3.0])})
    env.close()


def test_the_spaces_are_bounded_so_check_env_has_nothing_to_warn_about():
    import warnings

    import gymnasium

    from rna_bullet.env import ENV_ID

    for world in (small(), small(walls=False)):
        env = gymnasium.make(ENV_ID, world=world, control="velocity", memory=True)  # with a spec, as check_env prefers
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env.unwrapped)
        said = [str(w.message) for w in caught]
        # the one recommendation left: actions in physical units (m/s, rad/s), not rescaled to [-1, 1] (RescaleAction does that)
        assert [m for m in said if "symmetric and normalized space" not in m] == [], said
        for name, space in env.observation_space.spaces.items():
            assert np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high)), name
        env.close()
    walled, open_field = NavEnv(small()), NavEnv(small(walls=False))
    assert walled.observation_space["pose"].high[:2].tolist() == [4.0, 3.0]  # the field inside its walls
    assert open_field.observation_space["pose"].high[0] > 4.0 + 10.0  # without walls: as far as it drives in 20 s
    walled.close(), open_field.close()


def test_driving_at_the_limits_keeps_every_observation_inside_its_space():
    env = NavEnv(small(walls=False, box=[], goal=[0.75, 2.75], start_yaw=0.0), control="wheels", config=RunConfig(time_limit=9.0))
    obs, _ = env.reset(seed=0)
    top = env.action_space.high
    done, k = False, 0
    while not done:  # full speed ahead, then the hardest turn on the spot: the base's fastest v and ω
        action = top if k < 420 else np.array([-top[0], top[1]], dtype=np.float32)
        obs, _, terminated, truncated, info = env.step(action)
        assert env.observation_space.contains(obs), (info["t"], obs["pose"], obs["velocity"])
        done, k = terminated or truncated, k + 1
    assert info["status"] == "timeout" and obs["pose"][0] > 4.0  # it drove off the wall-less field, and was still inside the space
    env.close()


def test_gymnasium_make_knows_the_environment_by_its_id():
    import gymnasium

    from rna_bullet.env import ENV_ID

    env = gymnasium.make(ENV_ID, world=small(), control="planner")
    _, info = env.reset(seed=1)
    assert info["status"] == "running" and env.unwrapped.control == "planner"
    _, _, terminated, truncated, _ = env.step(0)
    assert not (terminated or truncated)
    env.close()
