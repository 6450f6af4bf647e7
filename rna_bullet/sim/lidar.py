"""A planar 2-D lidar: one ``rayTestBatch`` per scan from the robot's base (docs/algorithm.md Section 2).

The rays fan out over the sensor's field of view (360°, or ``fov`` degrees
centred on the robot's heading, a ray at both ends, spaced as ``rays`` per 360°)
in the horizontal plane at a fixed height above
the ground, starting just outside the robot's footprint so the robot never
sees itself (a hit on the robot's own body, the one id this module reads, is
discarded as a dropout). Ranges are measured from the robot's base. Range
noise and dropout, when asked for, come from the seeded Generator only.

Nothing else about the hit is read: no body ids, no normals. The navigator
learns obstacles from the :class:`Scan` alone.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pybullet as p

from ..constants import MAX_RAYS, ray_start_offset
from ..footprint import boundary_distance
from ..types import Scan
from ..world import SensorConfig

_SENSOR = SensorConfig()  # the defaults, from the one place that holds them


@dataclass(frozen=True)
class LidarConfig:
    """The sensor: ray count, range, height, rate, and its imperfections (a world's [sensor], see for_world)."""

    max_range: float  # metres from the robot's base; covers the visual domain (see for_world)
    n_rays: int = _SENSOR.rays
    height: float = _SENSOR.height
    rate_hz: float = _SENSOR.rate  # scans per second; the loop decides when to call scan()
    start_offset: float = 0.25  # rays start this far from the base: outside the robot's footprint
    range_sigma: float = _SENSOR.range_sigma  # Gaussian range noise, metres
    dropout: float = _SENSOR.dropout  # fraction of rays that return nothing (NaN range)
    num_threads: int = 1  # rayTestBatch threads (1: deterministic and polite on shared cores)
    fov: float = _SENSOR.fov  # degrees of the sweep, centred on the heading
    outline: tuple[tuple[float, float], ...] | None = None  # the footprint polygon (base frame): each ray starts just
    #   beyond it (ray_start_offset of its boundary in that direction); None: every ray at start_offset

    def __post_init__(self):
        if self.n_rays < 1 or self.max_range <= self.start_offset or self.rate_hz <= 0:
            raise ValueError("need n_rays >= 1, max_range > start_offset and rate_hz > 0")
        if not (0.0 <= self.dropout < 1.0) or self.range_sigma < 0:
            raise ValueError("need 0 <= dropout < 1 and range_sigma >= 0")
        if not 0.0 < self.fov <= 360.0:
            raise ValueError("need 0 < fov <= 360 degrees")

    @property
    def closed(self) -> bool:
        """A full sweep: its last ray neighbours its first."""
        return self.fov >= 360.0

    def local_angles(self) -> np.ndarray:
        """Each ray's bearing in the robot's frame (radians): 2π·k/rays over a full sweep; over a partial one,
        from −fov/2 to +fov/2 (both ends included when the spacing 2π/rays divides it) at that spacing."""
        if self.closed:
            return 2.0 * math.pi * np.arange(self.n_rays) / self.n_rays
        step = 2.0 * math.pi / self.n_rays
        n = math.floor(math.radians(self.fov) / step + 1e-9) + 1
        return step * (np.arange(n) - (n - 1) / 2.0)

    @property
    def rays_cast(self) -> int:
        """Rays per scan: ``n_rays`` over a full sweep, fewer over a partial one."""
        return len(self.local_angles())

    @staticmethod
    def reach(world) -> float:
        """The distance from the robot's base to the farthest point of its visual domain.

        Square VD: every cell within Chebyshev distance r of the robot's cell,
        whose far corners lie (r + ½)·δ·√2 from that cell's centre (the
        r·δ·√2 of docs/algorithm.md Section 2 reaches the corner cells' centres);
        circle VD: (r + ½)·δ.
        """
        r, d = world.robot.visual_range, world.cell
        return (r + 0.5) * d * (math.sqrt(2.0) if world.robot.vd_shape == "square" else 1.0)

    @classmethod
    def for_world(cls, world, footprint_radius: float = 0.2, sensor: SensorConfig | None = None, **kwargs) -> LidarConfig:
        """The lidar of ``sensor`` (default: the world's [sensor] table); its range, unless set, covers
        the whole visual domain of the world's robot (:meth:`reach`). ``kwargs`` override single fields."""
        s = world.sensor if sensor is None else sensor
        kwargs.setdefault("start_offset", ray_start_offset(footprint_radius))
        kwargs.setdefault("max_range", cls.reach(world) if s.range is None else s.range)
        for name, value in (("n_rays", s.rays), ("height", s.height), ("rate_hz", s.rate), ("range_sigma", s.range_sigma), ("dropout", s.dropout),
                            ("fov", s.fov)):
            kwargs.setdefault(name, value)
        return cls(**kwargs)

    @classmethod
    def for_robot(cls, world, model, sensor: SensorConfig | None = None, **kwargs) -> LidarConfig:
        """:meth:`for_world` for a robot model (robot_model.RobotModel): the rays start beyond its outline,
        a disc's radius or, for another outline, its polygon's boundary in each ray's direction."""
        if model.outline.kind != "disc":
            kwargs.setdefault("outline", tuple(map(tuple, model.outline.polygon().tolist())))
        return cls.for_world(world, footprint_radius=model.footprint_radius, sensor=sensor, **kwargs)

    @property
    def period(self) -> float:
        return 1.0 / self.rate_hz


class Lidar:
    """Casts a :class:`Scan` in one physics client, ignoring the robot's own body."""

    def __init__(self, client: int, robot_body: int, config: LidarConfig, rng: np.random.Generator):
        self.client = client
        self.robot_body = robot_body
        self.config = config
        self.rng = rng
        self._local_angles = config.local_angles()
        if config.outline is None:
            self._start = config.start_offset
        else:
            self._start = ray_start_offset(boundary_distance(np.asarray(config.outline), self._local_angles))
        self.last_cast_seconds = 0.0  # wall time of the rayTestBatch calls of the last scan
        #: when True, also the CPU time of this thread for them (immune to other processes; a benchmark's
        #: clock: ``time.thread_time`` costs microseconds, off the hot path otherwise)
        self.cpu_timing = False
        self.last_cast_cpu_seconds = 0.0

    def scan(self, pose, t: float) -> Scan:
        """A sweep from ``pose`` = (x, y, yaw radians) at time t.

        The caller must have stepped the simulation (or called
        performCollisionDetection) after moving any body, so the broadphase
        knows where everything is.
        """
        cfg = self.config
        x, y, yaw = float(pose[0]), float(pose[1]), float(pose[2])
        angles = self._local_angles + yaw
        c, s = np.cos(angles), np.sin(angles)
        n = len(angles)
        z = np.full(n, cfg.height)
        start = self._start
        starts = np.column_stack([x + start * c, y + start * s, z])
        ends = np.column_stack([x + cfg.max_range * c, y + cfg.max_range * s, z])
        fraction = np.ones(n)
        body = np.full(n, -1, dtype=np.int64)
        # PyBullet 3.2.x answers at most MAX_RAY_INTERSECTION_BATCH_SIZE − 1 rays per call and silently
        # drops the rest of a full batch, so batches stay one below the constant.
        batch = MAX_RAYS - 1
        t0, c0 = time.perf_counter(), (time.thread_time() if self.cpu_timing else 0.0)
        for a in range(0, n, batch):
            res = p.rayTestBatch(
                starts[a : a + batch].tolist(), ends[a : a + batch].tolist(), numThreads=cfg.num_threads, physicsClientId=self.client
            )
            if len(res) != min(batch, n - a):
                raise RuntimeError(f"rayTestBatch answered {len(res)} of {min(batch, n - a)} rays")
            body[a : a + len(res)] = [r[0] for r in res]
            fraction[a : a + len(res)] = [r[2] for r in res]
        self.last_cast_seconds = time.perf_counter() - t0
        if self.cpu_timing:
            self.last_cast_cpu_seconds = time.thread_time() - c0

        hit = body >= 0
        ranges = np.where(hit, start + fraction * (cfg.max_range - start), cfg.max_range)
        # The generator is drawn the same amount every scan, whatever was hit: runs stay reproducible.
        noise = self.rng.standard_normal(n) * cfg.range_sigma if cfg.range_sigma > 0 else np.zeros(n)
        dropped = self.rng.random(n) < cfg.dropout if cfg.dropout > 0 else np.zeros(n, dtype=bool)
        ranges = np.where(hit, np.maximum(ranges + noise, start), ranges)
        hit &= ranges < cfg.max_range
        ranges = np.minimum(ranges, cfg.max_range)
        dropped |= body == self.robot_body  # never see oneself: no information from that ray
        ranges[dropped] = np.nan
        hit &= ~dropped
        points = np.column_stack([x + ranges * c, y + ranges * s])
        return Scan(t=float(t), origin=(x, y), angles=angles, ranges=ranges, hit=hit, points=points, max_range=cfg.max_range,
                    closed=cfg.closed, directions=np.column_stack([c, s]))
