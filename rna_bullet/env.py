"""A gymnasium environment over the episode loop: one ``step`` is one control period.

    env = NavEnv("crossing", control="velocity")     # pip install 'rna_bullet[gym]'
    env = gymnasium.make("rna_bullet/NavEnv-v0", world="crossing")   # the same, once rna_bullet.env is imported
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

The environment is :class:`rna_bullet.episode.Episode` ticked by the caller.
``control`` says who drives:

* ``"velocity"``: the action is (v m/s, ω rad/s), within the robot's V_R and yaw-rate limit;
* ``"wheels"``: the action is the wheels' angular velocities (left, right) in rad/s;
* ``"planner"``: the action is ignored (``Discrete(1)``: the one action "let the planner decide")
  and the episode's planner drives, exactly as ``rna_bullet.run`` does.

The grid world (``mode="grid"``) moves cell by cell, so there only ``"planner"`` works.

Observations (a ``Dict``; metres, seconds and radians, as gymnasium's control tasks, where run
results give degrees): ``pose`` (x, y in the world's frame, yaw in [−π, π]), ``velocity`` (the
base's measured v m/s, ω rad/s; zero after the end), ``goal`` (x, y of the goal cell's centre),
in physics ``ranges`` (the latest lidar scan, one range per ray in m; a dropped ray, or none
yet, reads the sensor's range), and with ``memory=True`` the memory grid (UNKNOWN 0 / FREE 1 /
OCCUPIED 2, shape (nx, ny)). Every space is bounded: the pose by the field inside its walls
(without walls, by how far the robot can drive in the time limit), the velocity by the wheels'
top speed with a margin. The robot senses once at ``reset``, before the first step.

``terminated`` on arrival, collision, a goal proven unreachable (planner control) or an error;
``truncated`` on the time limit. ``info`` carries ``status`` ("running" or the run's final
status), ``t``, ``min_clearance`` (least distance from the footprint to any true shape or mover
so far, metres; the judge's number) and ``message``; at the end also ``result`` (the
:class:`~rna_bullet.result.RunResult`). The reward is the decrease of the distance to the goal
over the step (metres), +10 on arrival and −10 on collision: a simple shaping for learning
experiments, not part of the benchmark.

``render()`` (``render_mode="rgb_array"``) returns a recording frame
(:meth:`rna_bullet.record.video.VideoRecorder.frame`): the 3-D scene (physics; after the end,
the top view) or the true world from above (grid world), beside the planner's view.

``reset(seed=s)`` runs the episode with seed s (the lidar's noise); ``reset()`` without a seed
draws one from the environment's generator. ``options={"world": path or World}`` changes the
world; its observation space (grid shape, rays) must be the same.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import ClassVar

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ModuleNotFoundError as exc:  # an extra: say which, in one line
    raise ModuleNotFoundError("rna_bullet.env needs gymnasium: pip install 'rna_bullet[gym]'", name=exc.name) from None

from .contract import RunConfig, Velocity, WheelSpeeds
from .control.pure_pursuit import PurePursuitConfig
from .episode import Episode
from .world import World, load_world, resolve_world_path

CONTROLS = ("velocity", "wheels", "planner")
ARRIVAL_REWARD = 10.0
COLLISION_REWARD = -10.0


ENV_ID = "rna_bullet/NavEnv-v0"  # gymnasium.make(ENV_ID, world=..., control=...), or "rna_bullet.env:" + ENV_ID without the import


def _load(world) -> World:
    return world if isinstance(world, World) else load_world(resolve_world_path(world))


class NavEnv(gym.Env):
    """The RNA navigation task as a gymnasium environment (module docstring)."""

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, world: World | str | Path = "default", mode: str = "physics", control: str = "velocity",
                 planner: str = "rna", config: RunConfig | None = None, memory: bool = False, render_mode: str | None = None,
                 frame_size: tuple[int, int] = (320, 240)):
        if control not in CONTROLS:
            raise ValueError(f"unknown control {control!r}; known: {', '.join(CONTROLS)}")
        if mode == "grid" and control != "planner":
            raise ValueError("the grid world moves cell by cell: it takes control='planner' only")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; known: rgb_array")
        self.mode, self.control, self.planner, self.memory = mode, control, planner, bool(memory)
        self.config = config or RunConfig()
        self.render_mode = render_mode
        self.frame_size = frame_size
        self._set_world(_load(world))
        geom = self.world.robot_model
        pp = self.config.controller or PurePursuitConfig.for_robot(geom, self.world.robot.speed)
        v, w = pp.speed, pp.max_yaw_rate
        top = (v + w * geom.track_width / 2) / geom.wheel_radius  # rad/s: a wheel's speed at V_R while turning at its limit
        # the base's measured (v, ω) stays within the wheels' top speed; half as much again for PyBullet's transients
        self._speed_bounds = (1.5 * top * geom.wheel_radius, 1.5 * 2 * top * geom.wheel_radius / geom.track_width)
        if control == "velocity":
            self.action_space = spaces.Box(np.array([-v, -w], dtype=np.float32), np.array([v, w], dtype=np.float32), dtype=np.float32)
        elif control == "wheels":
            self.action_space = spaces.Box(-top, top, shape=(2,), dtype=np.float32)
        else:
            self.action_space = spaces.Discrete(1)
        self.observation_space = self._space(self.world)
        self._episode: Episode | None = None
        self._recorder = None

    # ------------------------------------------------------------------ spaces

    def _set_world(self, world: World) -> None:
        self.world = world
        self.goal = np.asarray(world.grid.center(world.goal_cell), dtype=np.float64)

    def _rays(self, world: World) -> tuple[int, float]:
        from .sim.lidar import LidarConfig

        sensor = self.config.sensor_for(world)
        cfg = LidarConfig.for_robot(world, world.robot_model, sensor=sensor)
        return cfg.rays_cast, cfg.max_range

    def _space(self, world: World) -> spaces.Dict:
        (x0, y0), (x1, y1) = self._field(world)
        v, w = self._speed_bounds
        d = {
            "pose": spaces.Box(np.array([x0, y0, -math.pi]), np.array([x1, y1, math.pi]), dtype=np.float64),
            "velocity": spaces.Box(np.array([-v, -w]), np.array([v, w]), dtype=np.float64),
            "goal": spaces.Box(np.array([0.0, 0.0]), np.array(world.size, dtype=np.float64), dtype=np.float64),
        }
        if self.mode == "physics":
            n, reach = self._rays(world)
            self._max_range = reach
            d["ranges"] = spaces.Box(0.0, reach, shape=(n,), dtype=np.float32)
        if self.memory:
            d["memory"] = spaces.Box(0, 2, shape=world.grid.shape, dtype=np.uint8)
        return spaces.Dict(d)

    def _field(self, world: World) -> tuple[tuple[float, float], tuple[float, float]]:
        """Where the robot's centre can be: the field inside its walls; without walls, as far as it can drive in the time limit."""
        w, h = world.size
        reach = 0.0 if world.walls else self._speed_bounds[0] * self.config.time_limit_for(world)
        return (-reach, -reach), (w + reach, h + reach)

    # ------------------------------------------------------------------ gymnasium

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options and "world" in options:
            world = _load(options["world"])
            if self._space(world) != self.observation_space:
                self._space(self.world)
                raise ValueError(f"world {world.name}: its observation space differs from {self.world.name}'s (grid shape, rays or field bounds)")
            self._set_world(world)
            self._recorder = None
        if self._episode is not None:
            self._episode.close()
        run_seed = int(seed) if seed is not None else int(self.np_random.integers(2**31 - 1))
        self._episode = Episode(self.world, self.planner, self.config, backend=self.mode)
        self._episode.reset(run_seed)
        if self._episode.status is not None:
            raise RuntimeError(f"the episode could not start: {self._episode.message}")
        self._episode.sense()
        self._distance = self._to_goal()
        return self._observation(), self._info()

    def step(self, action):
        ep = self._episode
        if ep is None:
            raise RuntimeError("call reset() before step()")
        if ep.status is not None:
            raise RuntimeError("the episode has ended: call reset()")
        if self.control == "velocity":
            a = np.clip(np.asarray(action, dtype=float), self.action_space.low, self.action_space.high)
            command = Velocity(float(a[0]), float(a[1]))
        elif self.control == "wheels":
            a = np.clip(np.asarray(action, dtype=float), self.action_space.low, self.action_space.high)
            command = WheelSpeeds(float(a[0]), float(a[1]))
        else:
            command = None
        status = ep.tick(command)
        distance = self._to_goal()
        reward = self._distance - distance
        self._distance = distance
        if status == "arrived":
            reward += ARRIVAL_REWARD
        elif status == "collision":
            reward += COLLISION_REWARD
        terminated = status in ("arrived", "collision", "unreachable", "error")
        truncated = status == "timeout"
        return self._observation(), float(reward), terminated, truncated, self._info()

    def render(self):
        if self.render_mode != "rgb_array" or self._episode is None:
            return None
        if self._recorder is None:
            from .record.video import VideoConfig, VideoRecorder

            w, h = self.frame_size
            self._recorder = VideoRecorder(None, self.world, VideoConfig(width=w, height=h))
        return self._recorder.frame(self._episode.view())

    def close(self):
        if self._episode is not None:
            self._episode.close()
            self._episode = None

    # ------------------------------------------------------------------ observations

    def _to_goal(self) -> float:
        x, y, _ = self._episode.view().pose
        return math.hypot(x - self.goal[0], y - self.goal[1])

    def _observation(self) -> dict:
        ep = self._episode
        view = ep.view()
        x, y, yaw = view.pose
        running = ep.status is None
        obs = {
            "pose": np.array([x, y, (yaw + math.pi) % (2 * math.pi) - math.pi], dtype=np.float64),
            "velocity": np.asarray(ep.backend.velocity() if running else (0.0, 0.0), dtype=np.float64),
            "goal": self.goal.copy(),
        }
        if self.mode == "physics":
            scan = ep.perception.last_scan
            n = self.observation_space["ranges"].shape[0]
            ranges = np.full(n, self._max_range) if scan is None else np.where(np.isfinite(scan.ranges), scan.ranges, self._max_range)
            obs["ranges"] = np.clip(ranges, 0.0, self._max_range).astype(np.float32)
        if self.memory:
            obs["memory"] = np.array(view.memory, dtype=np.uint8)
        return obs

    def _info(self) -> dict:
        ep = self._episode
        view = ep.view()
        info = {"status": ep.status or "running", "t": float(view.t), "message": ep.message}
        if ep.status is None:
            info["min_clearance"] = float(ep.backend.judgement().min_clearance)
        else:
            result = ep.result()
            info["min_clearance"] = float(result.min_clearance)
            info["result"] = result
        return info


if ENV_ID not in gym.registry:  # importing the module twice (reload) must not register twice
    gym.register(ENV_ID, entry_point="rna_bullet.env:NavEnv")
