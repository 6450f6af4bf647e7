"""The `dwa` baseline: the Dynamic Window Approach with a global A* path, as move_base / Nav2 run it.

D. Fox, W. Burgard and S. Thrun, "The dynamic window approach to collision
avoidance", IEEE Robotics & Automation Magazine 4(1), 1997; the trajectory
scoring follows the critics of Nav2's DWB controller (``dwb_critics``) and the
recovery move_base's (rotate in place, then clear the map). Pure numpy.

Each control period the controller

1. keeps a **global path**: A* (:func:`rna_bullet.planning.astar.astar`) on the
   memory grid with the free-space assumption (unknown = free), the known
   obstacles inflated by the footprint radius + safety margin as the other
   planners inflate them (:func:`rna_bullet.planning.dstar_lite.planning_grid`),
   but without the field's edge cells they block (:func:`rna_bullet.grid.field_edge`).
   It is planned again when a cell of it is found blocked, when the robot
   strays more than a cell from it, after a map clearing, and every
   ``replan_period`` seconds (Nav2's default navigator re-plans at 1 Hz).
   Standing in a cell found occupied, it leads out across the cell's nearest
   edge first, and on with that cell blocked;
2. samples (v, ω) in the **dynamic window**: the velocities reachable from the
   current (v, ω) within one control period under the acceleration limits,
   intersected with the speed limits (Fox et al. Section 3; DWB's
   ``LimitedAccelGenerator``);
3. **rolls each sample forward** for ``sim_time`` seconds at constant (v, ω):
   circular arcs of the unicycle, in closed form;
4. rejects the samples whose rollout comes closer to a known obstacle than the
   footprint radius + Nav2's footprint padding + half the poses' spacing (the
   exact distance to the occupied cells' squares of the memory grid and to the
   field's border, so the footprint never touches them between two poses),
   enters a cell the planning grid blocks (the inflation by footprint + safety
   margin), or brings the centres closer than the radii + safety margin to a
   tracked mover propagated at its velocity (the closest approach between two
   poses counts). A robot already closer than that to some obstacles (a cell
   found occupied late, perhaps the one it stands in) may still move, but not
   closer to any of them (nor deeper into a square), and not within that
   distance of the others: each obstacle counts on its own. The horizon is longer than any stop from an admissible speed, so Fox
   et al.'s admissibility (the robot can still stop before the obstacle) holds
   for every sample kept;
5. **scores** the rest with DWB's critics — PathDist, GoalDist (progress along
   the global path to its local goal), PathAlign and GoalAlign (heading, through
   a point ahead of the rollout's end), BaseObstacle (the inflation layer's cost
   summed along the rollout; the movers count as obstacles at their predicted
   places) — and Fox et al.'s velocity term, and commands the cheapest.

When movers alone bar every sample it takes the one that meets them latest and
stays farthest from them (status "blocked"); when no sample is free of static
obstacles it brakes ("blocked"). **Recovery**, as move_base: when the robot has
had no statically admissible sample for ``failure_tolerance`` seconds or has not
moved ``required_movement_radius`` in ``movement_time_allowance`` seconds
(Nav2's progress checker), it rotates on the spot by ``spin_angle``
(counter-clockwise; given up when a mover would reach the standing robot);
stuck again without progress in between, it asks the caller to clear the map
(``clear_map``) and plans afresh; then rotate, clear, ... as long as it stays
stuck. Every recovery is counted (:meth:`DWAController.extras`).

The loop's side of the contract (``docs/dwa.md`` has it in full)::

    ctrl = DWAController(DWAConfig.for_robot(speed, max_yaw_rate, reverse), planner_config)
    every control tick (any rate of at least 1/control_period):
        cmd = ctrl.command(pose, velocity, memory.planning_state, tracks, goal_xy, t)
        drive the wheels with (cmd.v, cmd.omega)
        if cmd.clear_map: reset the memory grid to UNKNOWN (perception owns it)
    cmd.status "unreachable": no path in the known map (the loop's unreachable rule)
    arrival, contacts and the time limit are the loop's to judge
    at the end: result extras |= ctrl.extras()

``command`` decides every ``control_period`` seconds of ``t`` and returns the
held command in between (``clear_map`` False then).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace

import numpy as np

from ..grid import Cell, GridSpec, inflation_offsets, shifted
from ..planning.astar import astar
from ..planning.base import OCCUPIED, MovingObstacle, PlannerConfig
from ..planning.dstar_lite import FlatGrid, planning_grid
from ..planning.prediction import closest_approach
from .pure_pursuit import wrap_angle

#: Nav2's DWB example configuration (nav2_bringup/params/nav2_params.yaml) is tuned for a TurtleBot3:
#: max_vel_x 0.26 m/s and max_vel_theta 1.0 rad/s. DWAConfig.for_robot scales its limits to another robot.
NAV2_MAX_VEL_X = 0.26
NAV2_MAX_VEL_THETA = 1.0

STATUSES = ("move", "blocked", "recovery", "arrived", "unreachable")
RECOVERIES = ("rotate", "clear")

#: DWB's costmap costs: 254 lethal, 253 inscribed, 252 at the inscribed radius falling off exponentially.
INSCRIBED_COST = 252.0


@dataclass(frozen=True)
class DWAConfig:
    """The DWA's parameters; names and defaults after Nav2's DWB (``docs/dwa.md`` gives each one's source).

    Speeds in m/s and rad/s, accelerations in m/s² and rad/s² (decelerations as
    positive magnitudes), times in seconds, distances in metres. The critics'
    distances are counted in ``costmap_resolution`` units (Nav2's local costmap
    cells), so DWB's scales apply unchanged.
    """

    # Kinematic limits (DWB KinematicParameters), scaled from the TurtleBot3 to 0.5 m/s and 2 rad/s.
    max_vel_x: float = 0.5
    min_vel_x: float = -0.5  # our robot reverses (TurtleBot3's move_base DWA: -max_vel_x; Nav2's DWB example: 0)
    max_vel_theta: float = 2.0
    acc_lim_x: float = 2.5 * 0.5 / NAV2_MAX_VEL_X
    decel_lim_x: float = 2.5 * 0.5 / NAV2_MAX_VEL_X
    acc_lim_theta: float = 3.2 * 2.0 / NAV2_MAX_VEL_THETA
    decel_lim_theta: float = 3.2 * 2.0 / NAV2_MAX_VEL_THETA
    # Sampling and rollout (XYThetaIterator, LimitedAccelGenerator, controller_server).
    vx_samples: int = 20
    vtheta_samples: int = 20
    sim_time: float = 1.7
    linear_granularity: float = 0.05  # the rollout's pose spacing at max_vel_x
    control_period: float = 1.0 / 20.0  # controller_frequency 20 Hz
    # Critics (dwb_critics), with the nav2_params.yaml scales.
    path_dist_scale: float = 32.0
    goal_dist_scale: float = 24.0
    path_align_scale: float = 32.0
    goal_align_scale: float = 24.0
    forward_point_distance: float = 0.1  # nav2_params.yaml (DWB's own default 0.325 exceeds the goal tolerance)
    obstacle_scale: float = 0.02  # BaseObstacle
    speed_scale: float = 24.0  # Fox et al.'s velocity term: cost speed_scale·(1 − v/max_vel_x)
    costmap_resolution: float = 0.05
    footprint_padding: float = 0.01  # costmap footprint_padding: a pose is lethal this close to an obstacle
    inflation_radius: float = 0.55  # the inflation layer: cost 0 beyond this clearance
    cost_scaling_factor: float = 3.0
    local_plan_length: float = 1.5  # the local goal: this far along the global path (half Nav2's 3 m local costmap)
    # Global path.
    replan_period: float = 1.0  # seconds; math.inf: only when blocked or strayed (move_base planner_frequency 0)
    # Goal and recovery (SimpleGoalChecker, SimpleProgressChecker, failure_tolerance, move_base's recoveries).
    xy_goal_tolerance: float | None = None  # None: half a cell, the loop's arrival rule
    required_movement_radius: float = 0.5
    movement_time_allowance: float = 10.0
    failure_tolerance: float = 0.3
    spin_angle: float = 2.0 * math.pi  # move_base's rotate_recovery turns a full circle

    def __post_init__(self):
        positive = ("max_vel_x", "max_vel_theta", "acc_lim_x", "decel_lim_x", "acc_lim_theta", "decel_lim_theta",
                    "sim_time", "linear_granularity", "control_period", "forward_point_distance", "costmap_resolution",
                    "inflation_radius", "local_plan_length", "replan_period", "required_movement_radius",
                    "movement_time_allowance", "spin_angle")
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "xy_goal_tolerance" and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, int | float) or math.isnan(value):
                raise ValueError(f"DWAConfig.{f.name} must be a number, got {value!r}")
            if f.name in positive and not value > 0:
                raise ValueError(f"DWAConfig.{f.name} must be > 0, got {value!r}")
            if f.name not in positive and value < 0 and f.name != "min_vel_x":
                raise ValueError(f"DWAConfig.{f.name} must be >= 0, got {value!r}")
        if self.vx_samples < 1 or self.vtheta_samples < 1:
            raise ValueError(f"DWAConfig.vx_samples and vtheta_samples must be >= 1, got {self.vx_samples}, {self.vtheta_samples}")
        if not self.min_vel_x < self.max_vel_x:
            raise ValueError(f"DWAConfig.min_vel_x must be below max_vel_x, got {self.min_vel_x} >= {self.max_vel_x}")
        stop = self.control_period + max(self.max_vel_x, -self.min_vel_x) / self.decel_lim_x
        if self.sim_time < stop:
            raise ValueError(f"DWAConfig.sim_time must cover one control period and a stop from full speed ({stop:.3f} s), "
                             f"got {self.sim_time}")

    @classmethod
    def for_robot(cls, speed: float, max_yaw_rate: float, reverse: bool = True, acceleration: float = math.inf,
                  **overrides) -> DWAConfig:
        """Nav2's DWB defaults scaled to a robot of top speed ``speed`` and yaw rate ``max_yaw_rate`` that may
        drive backwards (at up to ``speed``) or not (``reverse``, as PlannerConfig.reverse).

        The accelerations scale with the limits, so the robot reaches full speed
        (0.10 s) and full yaw rate (0.31 s) as fast as the TurtleBot3 does with
        Nav2's defaults, the linear ones at most the robot's ``acceleration``
        (PlannerConfig.acceleration: the robot model's limit); the other
        parameters are kept.
        """
        sv, sw = speed / NAV2_MAX_VEL_X, max_yaw_rate / NAV2_MAX_VEL_THETA
        acc = min(2.5 * sv, acceleration)
        scaled = {"max_vel_x": speed, "min_vel_x": -speed if reverse else 0.0, "max_vel_theta": max_yaw_rate,
                  "acc_lim_x": acc, "decel_lim_x": acc, "acc_lim_theta": 3.2 * sw, "decel_lim_theta": 3.2 * sw}
        scaled.update(overrides)
        return cls(**scaled)

    @property
    def steps(self) -> int:
        """Poses per rollout: the spacing at max_vel_x is at most ``linear_granularity``."""
        return max(1, math.ceil(self.sim_time * max(self.max_vel_x, -self.min_vel_x) / self.linear_granularity - 1e-9))


@dataclass(frozen=True)
class DWACommand:
    """One control period's decision: the wheel command and what the loop, recordings and tests read."""

    v: float  # m/s, forward
    omega: float  # rad/s, counter-clockwise
    status: str  # one of STATUSES
    recovery: str | None = None  # "rotate" or "clear" while a recovery runs
    clear_map: bool = False  # the caller must reset its memory grid to UNKNOWN now
    global_path: tuple[Cell, ...] = ()  # the A* path, the robot's cell at planning time first
    trajectory: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # the chosen rollout (x, y, yaw), from the pose
    local_goal: tuple[float, float] | None = None
    samples: int = 0  # (v, ω) samples scored
    admissible: int = 0  # of which admissible


# --------------------------------------------------------------------------- the dynamic window and rollouts


def dynamic_window(velocity: tuple[float, float], config: DWAConfig) -> tuple[float, float, float, float]:
    """(v_lo, v_hi, ω_lo, ω_hi): the velocities reachable from ``velocity`` within one control period
    under the acceleration limits, within the speed limits (Fox et al. V_d ∩ V_s).

    Each speeds up (away from 0, either way) at its acc limit and slows down (toward 0) at its decel limit.
    From a velocity beyond the limits (odometry noise) the window is the reachable value nearest to them.
    """
    c, dt = config, config.control_period
    v_lo, v_hi = _clamp_interval(*_reachable(float(velocity[0]), c.acc_lim_x * dt, c.decel_lim_x * dt),
                                 c.min_vel_x, c.max_vel_x)
    w_lo, w_hi = _clamp_interval(*_reachable(float(velocity[1]), c.acc_lim_theta * dt, c.decel_lim_theta * dt),
                                 -c.max_vel_theta, c.max_vel_theta)
    return v_lo, v_hi, w_lo, w_hi


def _reachable(x0: float, up: float, down: float) -> tuple[float, float]:
    """The interval reachable from x0 in one period that allows a change of ``up`` away from 0 or ``down``
    toward it; crossing 0 takes the time to stop, and the rest of the period speeds up the other way."""
    lo = x0 - (down if x0 > 0 else up)
    hi = x0 + (down if x0 < 0 else up)
    if x0 > 0 and lo < 0:
        lo = -max(0.0, 1.0 - x0 / down) * up
    if x0 < 0 and hi > 0:
        hi = max(0.0, 1.0 + x0 / down) * up
    return lo, hi


def _clamp_interval(lo: float, hi: float, lim_lo: float, lim_hi: float) -> tuple[float, float]:
    """[lo, hi] ∩ [lim_lo, lim_hi]; when they do not meet, the reachable value nearest to the limits."""
    if lo > lim_hi:
        return lo, lo
    if hi < lim_lo:
        return hi, hi
    return max(lo, lim_lo), min(hi, lim_hi)


def sample_window(window: tuple[float, float, float, float], config: DWAConfig) -> tuple[np.ndarray, np.ndarray]:
    """The (v, ω) samples of a window: a vx_samples × vtheta_samples lattice, plus v = 0 and ω = 0
    when the window holds them (stopping and driving straight stay choices). Flat arrays."""
    v_lo, v_hi, w_lo, w_hi = window
    vs = np.linspace(v_lo, v_hi, config.vx_samples) if v_hi > v_lo else np.array([v_lo])
    ws = np.linspace(w_lo, w_hi, config.vtheta_samples) if w_hi > w_lo else np.array([w_lo])
    if v_lo < 0.0 < v_hi:
        vs = np.union1d(vs, [0.0])
    if w_lo < 0.0 < w_hi:
        ws = np.union1d(ws, [0.0])
    v, w = np.meshgrid(vs, ws, indexing="ij")
    return v.ravel(), w.ravel()


def rollout(pose, v: np.ndarray, omega: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Poses (x, y, yaw) at ``times`` after ``pose`` for constant (v, ω): the unicycle's circular arcs in closed
    form, (N, K, 3) for N samples and K times. The chord of an arc of angle ωτ is v·τ·sinc(ωτ/2), at
    heading θ + ωτ/2; this is exact and smooth through ω = 0 (a straight line)."""
    x0, y0, th0 = (float(a) for a in pose)
    v = np.asarray(v, dtype=float)[:, None]
    w = np.asarray(omega, dtype=float)[:, None]
    tau = np.asarray(times, dtype=float)[None, :]
    turn = w * tau
    chord = v * tau * np.sinc(turn / (2.0 * np.pi))  # numpy's sinc is sin(πx)/(πx)
    mid = th0 + turn / 2.0
    return np.stack([x0 + chord * np.cos(mid), y0 + chord * np.sin(mid), th0 + turn], axis=-1)


class ClearanceMap:
    """The distance from points to the occupied cells' squares of a grid and to the field's border, in metres.

    Exact up to ``reach`` (and at least ``reach`` where it says more). Each cell keeps
    the few squares that can be nearest to a point inside it: the occupied squares
    within ceil(reach/δ) cells, less those another occupied square shadows — one at an
    offset (a, b) from the cell is nearer than one at (c, d) to every point of the cell
    when a lies between 0 and c and b between 0 and d (the gaps along each axis are
    then no larger). A query gathers those candidates per point instead of testing
    every square; built once per map, queried for every rollout pose.
    """

    def __init__(self, occupied: np.ndarray, cell: float, reach: float):
        occupied = np.asarray(occupied, dtype=bool)
        self.cell = float(cell)
        self.shape = occupied.shape
        self.size = (occupied.shape[0] * cell, occupied.shape[1] * cell)
        r = max(1, math.ceil(reach / cell - 1e-12))
        self.reach = r * cell
        span = np.arange(-r, r + 1)
        # near[i, j, a, b]: the square at offset (span[a], span[b]) from cell (i, j) is occupied.
        near = np.stack([np.stack([shifted(occupied, int(di), int(dj), False) for dj in span], axis=-1)
                         for di in span], axis=-2)
        shadowed = np.zeros_like(near)
        for sx in (1, -1):  # each quadrant, axes included, accumulated outward from the cell
            for sy in (1, -1):
                q = near[:, :, r::sx, :][:, :, :, r::sy]
                reached = np.logical_or.accumulate(np.logical_or.accumulate(q, axis=2), axis=3)
                behind = np.zeros_like(q)  # the rectangle between the cell and (a, b), (a, b) itself left out
                behind[:, :, 1:, :] |= reached[:, :, :-1, :]
                behind[:, :, :, 1:] |= reached[:, :, :, :-1]
                view = shadowed[:, :, r::sx, :][:, :, :, r::sy]
                view |= behind
        keep = (near & ~shadowed).reshape(*self.shape, -1)
        self.counts = keep.sum(axis=-1).ravel()
        m = int(self.counts.max())
        order = np.argsort(~keep, axis=-1, kind="stable")[..., :m]  # the candidates first
        offsets = np.stack(np.meshgrid(span, span, indexing="ij"), axis=-1).reshape(-1, 2).astype(float)
        ij = np.stack(np.meshgrid(np.arange(self.shape[0]), np.arange(self.shape[1]), indexing="ij"), axis=-1)
        centres = (ij[:, :, None, :] + offsets[order] + 0.5) * cell  # (nx, ny, m, 2)
        valid = np.arange(m)[None, None, :] < self.counts.reshape(self.shape)[..., None]
        centres = np.where(valid[..., None], centres, np.inf).reshape(self.shape[0] * self.shape[1], m, 2)
        # Candidate c of every cell as one contiguous row per axis: a query gathers m rows.
        self.cx = np.ascontiguousarray(centres[:, :, 0].T)  # (m, nx·ny)
        self.cy = np.ascontiguousarray(centres[:, :, 1].T)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        px, py = points[:, 0], points[:, 1]
        nx, ny = self.shape
        border = np.minimum(np.minimum(px, py), np.minimum(self.size[0] - px, self.size[1] - py))
        np.maximum(border, 0.0, out=border)  # 0 outside the field
        if not len(self.cx):
            return border
        i = np.clip((px / self.cell).astype(np.int64), 0, nx - 1)  # points outside have border 0 anyway
        flat = np.clip((py / self.cell).astype(np.int64), 0, ny - 1)
        flat += i * ny
        m = int(self.counts[flat].max()) if len(points) else 0
        best = np.full(len(points), np.inf)
        half = self.cell / 2.0
        for c in range(m):
            gx = self.cx[c][flat]
            gx -= px
            np.abs(gx, out=gx)
            gx -= half
            np.maximum(gx, 0.0, out=gx)
            gy = self.cy[c][flat]
            gy -= py
            np.abs(gy, out=gy)
            gy -= half
            np.maximum(gy, 0.0, out=gy)
            gx *= gx
            gy *= gy
            gx += gy
            np.minimum(best, gx, out=best)
        return np.minimum(np.sqrt(best), border)


def signed_square_distance(points: np.ndarray, cells: np.ndarray, cell: float) -> np.ndarray:
    """(P, M) signed distances from points to the squares of grid cells (i, j): outside the Euclidean distance,
    inside minus the distance to the square's nearest edge."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    centres = (np.asarray(cells, dtype=float).reshape(-1, 2) + 0.5) * cell
    q = np.abs(points[:, None, :] - centres[None]) - cell / 2.0  # (P, M, 2)
    outside = np.hypot(np.maximum(q[..., 0], 0.0), np.maximum(q[..., 1], 0.0))
    return outside + np.minimum(np.maximum(q[..., 0], q[..., 1]), 0.0)


def signed_border_distance(points: np.ndarray, size: tuple[float, float]) -> np.ndarray:
    """Distance from points to the field's border, negative outside the field."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.minimum(np.minimum(p[:, 0], p[:, 1]), np.minimum(size[0] - p[:, 0], size[1] - p[:, 1]))


def nearest_square_distance(points: np.ndarray, occupied: np.ndarray, cell: float, r: int) -> np.ndarray:
    """Distance from each point to the nearest occupied square within r cells of the point's cell (inf: none)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    nx, ny = occupied.shape
    ij = np.floor(points / cell).astype(np.int64)
    best = np.full(len(points), np.inf)
    for di in range(-r, r + 1):
        for dj in range(-r, r + 1):
            ci, cj = ij[:, 0] + di, ij[:, 1] + dj
            hit = (ci >= 0) & (ci < nx) & (cj >= 0) & (cj < ny)
            hit[hit] = occupied[ci[hit], cj[hit]]
            if not hit.any():
                continue
            gx = np.maximum(np.abs(points[hit, 0] - (ci[hit] + 0.5) * cell) - cell / 2.0, 0.0)
            gy = np.maximum(np.abs(points[hit, 1] - (cj[hit] + 0.5) * cell) - cell / 2.0, 0.0)
            best[hit] = np.minimum(best[hit], np.hypot(gx, gy))
    return best


# --------------------------------------------------------------------------- the global path's geometry


@dataclass(frozen=True)
class _Polyline:
    points: np.ndarray  # (n, 2)
    s: np.ndarray  # (n,) arc length at each vertex

    @classmethod
    def of(cls, points: np.ndarray) -> _Polyline:
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        legs = np.hypot(*np.diff(points, axis=0).T) if len(points) > 1 else np.zeros(0)
        return cls(points, np.concatenate([[0.0], np.cumsum(legs)]))

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def project(self, q: np.ndarray, lo: float = -math.inf, hi: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
        """For points q (N, 2): the distance to the polyline and the arc length of the nearest point,
        only segments overlapping [lo, hi] of arc length considered."""
        q = np.asarray(q, dtype=float).reshape(-1, 2)
        if len(self.points) == 1:
            return np.hypot(*(q - self.points[0]).T), np.zeros(len(q))
        keep = np.flatnonzero((self.s[1:] >= lo) & (self.s[:-1] <= hi))
        if len(keep) == 0:
            keep = np.array([len(self.s) - 2])
        a = self.points[keep]
        d = self.points[keep + 1] - a
        dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-18)
        u = np.clip(np.einsum("nij,ij->ni", q[:, None, :] - a[None], d) / dd, 0.0, 1.0)
        near = a[None] + u[..., None] * d[None]
        dist = np.hypot(*(q[:, None, :] - near).transpose(2, 0, 1))
        k = np.argmin(dist, axis=1)
        rows = np.arange(len(q))
        s = self.s[keep][k] + u[rows, k] * np.sqrt(dd[k])
        return dist[rows, k], s

    def point_at(self, s: float) -> np.ndarray:
        s = min(max(s, 0.0), self.length)
        k = min(int(np.searchsorted(self.s, s, side="right")) - 1, len(self.s) - 2)
        if k < 0:
            return self.points[0].copy()
        seg = self.s[k + 1] - self.s[k]
        u = 0.0 if seg <= 0 else (s - self.s[k]) / seg
        return self.points[k] + u * (self.points[k + 1] - self.points[k])

    def sub(self, s0: float, s1: float) -> _Polyline:
        """The part between arc lengths s0 and s1, arc length counted from s0."""
        inner = self.points[(self.s > s0) & (self.s < s1)]
        return _Polyline.of(np.vstack([self.point_at(s0)[None], inner, self.point_at(s1)[None]]))


def _carried_on(local: _Polyline, length: float, at_goal: bool) -> _Polyline:
    """The path the alignment critics measure forward points against: ``local``, carried on by ``length`` along
    its last leg when it ends at the goal. A rollout ending at the goal has its forward point past it; against
    the path as it is, that point would be off the path and short of its end, and the critics would hold the
    robot back from a goal nearer than ``length`` (the goal tolerance may be smaller: δ/2 on a fine grid)."""
    if not at_goal:
        return local
    last = local.points[-1]
    for prev in local.points[-2::-1]:
        leg = last - prev
        n = float(np.hypot(*leg))
        if n > 1e-9:
            return _Polyline.of(np.vstack([local.points, last + leg / n * length]))
    return local


# --------------------------------------------------------------------------- the controller


class DWAController:
    """`dwa`: a global A* path on the memory grid, the dynamic window to follow it, move_base's recovery.

    ``config`` holds the DWA's own parameters and the robot's limits; ``planner``
    the robot's footprint, safety margin, cell size and neighbourhood, as every
    planner gets them (:class:`~rna_bullet.planning.base.PlannerConfig`).
    """

    name = "dwa"

    def __init__(self, config: DWAConfig, planner: PlannerConfig):
        self.config = config
        self.planner = planner
        self.offsets = inflation_offsets(planner.robot_radius, planner.safety_margin, planner.cell)
        # A pose is lethal closer than this to an obstacle: the footprint, Nav2's padding, and half the poses' spacing
        # (the clearance changes by at most that between two poses, so the footprint itself is never touched).
        self.lethal = planner.robot_radius + config.footprint_padding + config.linear_granularity / 2.0
        self.times = config.sim_time * np.arange(1, config.steps + 1) / config.steps
        self.recoveries = 0  # how many recoveries were started
        self.recovery_counts = dict.fromkeys(RECOVERIES, 0)
        self.searches = 0  # global A* searches
        self.reset()

    def reset(self) -> None:
        """Forget the episode (path, velocity, timers); the counters are kept."""
        self._last: DWACommand | None = None
        self._t_next = -math.inf
        self._path: tuple[Cell, ...] = ()
        self._line: _Polyline | None = None
        self._s_robot = 0.0
        self._t_plan = -math.inf
        self._goal_cell: Cell | None = None
        self._memory: np.ndarray | None = None
        self._blocked: np.ndarray | None = None
        self._clearance: ClearanceMap | None = None
        self._grid_key: tuple | None = None
        self._flat: FlatGrid | None = None
        self._force_replan = False
        self._escape: Cell | None = None  # the occupied cell the current path leads out of
        self._blocked_since: float | None = None
        self._checkpoint: tuple[float, float, float] | None = None  # (x, y, t) of the progress checker
        self._level = 0  # recoveries since the robot last made progress
        self._recovery: str | None = None
        self._spun = 0.0
        self._yaw_prev = 0.0
        self._local_goal: tuple[float, float] | None = None
        self._pose = (0.0, 0.0, 0.0)

    def extras(self) -> dict[str, int]:
        """The counters a run result records (``extras``): recoveries in all and by kind, A* searches."""
        return {"recoveries": self.recoveries, **{f"recoveries_{k}": n for k, n in self.recovery_counts.items()},
                "global_plans": self.searches}

    # ------------------------------------------------------------------ the loop's call

    def command(
        self,
        pose: tuple[float, float, float],
        velocity: tuple[float, float] | None,
        memory: np.ndarray,
        movers: Sequence[MovingObstacle],
        goal_xy: tuple[float, float],
        t: float,
    ) -> DWACommand:
        """The wheel command for the control period starting at ``t``.

        ``pose`` (x, y, yaw) and ``velocity`` (v, ω) are the robot's own estimates
        (odometry; None: the last command, assuming the wheels follow it);
        ``memory`` the uint8 memory grid (UNKNOWN / FREE / OCCUPIED); ``movers``
        the tracked moving obstacles; ``goal_xy`` the goal in metres.
        """
        if self._last is not None and t < self._t_next - 1e-9:
            return replace(self._last, clear_map=False) if self._last.clear_map else self._last
        if velocity is None:
            velocity = (self._last.v, self._last.omega) if self._last is not None else (0.0, 0.0)
        cmd = self._decide(tuple(float(a) for a in pose), (float(velocity[0]), float(velocity[1])), memory, movers,
                           (float(goal_xy[0]), float(goal_xy[1])), t)
        self._last = cmd
        self._t_next = t + self.config.control_period
        return cmd

    def _decide(self, pose, velocity, memory, movers, goal_xy, t) -> DWACommand:
        cfg = self.config
        x, y, _ = pose
        grid = GridSpec(cell=self.planner.cell, shape=tuple(memory.shape))
        if self._checkpoint is None:
            self._checkpoint = (x, y, t)
        tol = cfg.xy_goal_tolerance if cfg.xy_goal_tolerance is not None else self.planner.cell / 2.0
        if math.hypot(goal_xy[0] - x, goal_xy[1] - y) <= tol:
            self._recovery = None
            return self._brake(velocity, "arrived")
        self._update_map(memory, grid, grid.cell_of((x, y)), grid.cell_of(goal_xy))
        if self._recovery is not None:
            cmd = self._recover(pose, velocity, movers, t)
            if cmd is not None:
                return cmd
        self._update_path(pose, grid, goal_xy, t)
        if self._line is None:
            self._blocked_since = None
            return self._brake(velocity, "unreachable")
        # Progress checker (Nav2's SimpleProgressChecker).
        cx, cy, ct = self._checkpoint
        if math.hypot(x - cx, y - cy) >= cfg.required_movement_radius:
            self._checkpoint = (x, y, t)
            self._level = 0
        elif t - ct > cfg.movement_time_allowance:
            return self._start_recovery(pose, velocity, movers, t)
        cmd, static_ok = self._local_plan(pose, velocity, movers, grid, t)
        if static_ok:
            self._blocked_since = None
        else:
            if self._blocked_since is None:
                self._blocked_since = t
            if t - self._blocked_since >= cfg.failure_tolerance:
                return self._start_recovery(pose, velocity, movers, t)
        return cmd

    # ------------------------------------------------------------------ map and global path

    def _update_map(self, memory: np.ndarray, grid: GridSpec, robot_cell: Cell, goal_cell: Cell) -> None:
        """The clearance map when the memory changed; the planning grid (inflated, the robot's cell free, the
        goal's relief) when the memory, the robot's cell or the goal's changed."""
        changed = self._memory is None or self._memory.shape != memory.shape or not np.array_equal(memory, self._memory)
        if changed:
            self._memory = np.array(memory, copy=True)
            self._clearance = ClearanceMap(self._memory == OCCUPIED, grid.cell, self.config.inflation_radius)
        if changed or self._grid_key != (robot_cell, goal_cell):
            self._grid_key = (robot_cell, goal_cell)
            self._blocked = planning_grid(self._memory == OCCUPIED, robot_cell, goal_cell, self.offsets)

    def _update_path(self, pose, grid: GridSpec, goal_xy, t: float) -> None:
        cfg = self.config
        robot_cell, goal_cell = grid.cell_of(pose[:2]), grid.cell_of(goal_xy)
        need = (self._force_replan or self._goal_cell != goal_cell or self._line is None
                or t - self._t_plan >= cfg.replan_period)
        if not need:
            lateral, s = self._line.project(np.asarray(pose[:2]), self._s_robot - 0.5, self._s_robot + 2.0)
            self._s_robot = max(self._s_robot, float(s[0]))
            ahead = self._path[self._path_index(self._s_robot):]
            blocked = any(self._blocked[c] for c in ahead if c != robot_cell)
            need = blocked or float(lateral[0]) > grid.cell
        inside = robot_cell != goal_cell and grid.contains(robot_cell) and self._memory[robot_cell] == OCCUPIED
        if not need and not (inside and self._escape != robot_cell):
            return
        self._force_replan = False
        self._goal_cell, self._t_plan = goal_cell, t
        self._escape, self._path = None, ()
        exit_cell = self._exit_cell(pose, grid, robot_cell) if inside else None
        if exit_cell is not None:  # standing in a cell found occupied: out across its nearest edge, never back in
            blocked = self._blocked.copy()
            blocked[robot_cell] = True
            rest = self._astar(blocked, exit_cell, goal_cell)
            if rest:
                self._escape, self._path = robot_cell, (robot_cell, *rest)
        if not self._path:
            self._path = self._astar(self._blocked, robot_cell, goal_cell)
        if not self._path:
            self._line = None
            return
        points = grid.centers(np.asarray(self._path))
        points[-1] = goal_xy
        self._line = _Polyline.of(points)
        self._s_robot = float(self._line.project(np.asarray(pose[:2]), 0.0, 2.0)[1][0])

    def _exit_cell(self, pose, grid: GridSpec, cell: Cell) -> Cell | None:
        """The free side neighbour of ``cell`` whose shared edge is nearest to the robot (the way out of the
        square it stands in that goes least deeper into it), None when every side is blocked."""
        lo = np.asarray(cell, dtype=float) * grid.cell
        x, y = pose[0] - lo[0], pose[1] - lo[1]
        sides = sorted([(x, (-1, 0)), (grid.cell - x, (1, 0)), (y, (0, -1)), (grid.cell - y, (0, 1))])
        for _, (di, dj) in sides:
            c = (cell[0] + di, cell[1] + dj)
            if grid.contains(c) and not self._blocked[c]:
                return c
        return None

    def _astar(self, blocked: np.ndarray, start: Cell, goal: Cell) -> tuple[Cell, ...]:
        if self._flat is None or self._flat.shape != tuple(blocked.shape):
            self._flat = FlatGrid(blocked.shape, self.planner.neighbourhood)
        self._flat.set_blocked(blocked)
        self.searches += 1
        return astar(self._flat, start, goal).path

    def global_plan(self, memory: np.ndarray, start_xy, goal_xy) -> tuple[Cell, ...]:
        """The A* path the controller would follow on ``memory`` from ``start_xy`` (unknown = free, the known
        obstacles inflated as every planner inflates them), () when there is none. It leaves the controller's
        own path alone, so the loop's unreachable rule may ask it about the raw evidence behind the held cells."""
        grid = GridSpec(cell=self.planner.cell, shape=tuple(memory.shape))
        start, goal = grid.cell_of(start_xy), grid.cell_of(goal_xy)
        return self._astar(planning_grid(np.asarray(memory) == OCCUPIED, start, goal, self.offsets), start, goal)

    def _path_index(self, s: float) -> int:
        """The index of the path cell that starts the segment at arc length s."""
        return max(0, min(int(np.searchsorted(self._line.s, s, side="right")) - 1, len(self._path) - 1))

    # ------------------------------------------------------------------ the dynamic window

    def _local_plan(self, pose, velocity, movers, grid: GridSpec, t: float) -> tuple[DWACommand, bool]:
        """Sample, roll out, check and score; returns the command and whether any sample was free of static obstacles."""
        cfg = self.config
        self._pose = pose
        v, w = sample_window(dynamic_window(velocity, cfg), cfg)
        traj = rollout(pose, v, w, self.times)  # (N, K, 3)
        n, k = traj.shape[:2]
        pts = traj[..., :2].reshape(-1, 2)
        static_c = self._clearance(pts).reshape(n, k)
        here = np.asarray(pose[:2])[None]
        lethal = static_c < self.lethal
        if float(self._clearance(here)[0]) < self.lethal:  # already that close to something: not closer to it
            lethal = self._lethal_when_near(here[0], pts, lethal.ravel()).reshape(n, k)
        if len(self.offsets) > 1:  # the inflation blocks more than the occupied cells (in those, the clearance is 0)
            cells = grid.cells_of(pts)
            robot_cell = grid.cell_of(pose[:2])
            in_blocked = self._blocked[cells[:, 0], cells[:, 1]]
            in_blocked &= (cells[:, 0] != robot_cell[0]) | (cells[:, 1] != robot_cell[1])
            lethal |= in_blocked.reshape(n, k)
        static_ok = ~lethal.any(axis=1)
        mover_c, mover_free = self._mover_clearance(pose, traj, movers, t)
        mover_ok = mover_free == k
        obstacle_c = np.minimum(static_c, mover_c)
        cost = sum(self.critics(traj, v, obstacle_c).values())
        ok = static_ok & mover_ok
        status = "move"
        if ok.any():
            best = int(np.argmin(np.where(ok, cost, np.inf)))
        elif static_ok.any():  # only movers bar every sample: the one that meets them latest, then keeps farthest
            status = "blocked"
            cand = np.flatnonzero(static_ok)
            order = np.lexsort((cost[cand], -np.min(mover_c[cand], axis=1), -mover_free[cand]))
            best = int(cand[order[0]])
        else:
            return self._brake(velocity, "blocked"), False
        start = np.asarray(pose, dtype=float)[None]
        return DWACommand(
            v=float(v[best]), omega=float(w[best]), status=status, global_path=self._path,
            trajectory=np.vstack([start, traj[best]]), local_goal=self._local_goal, samples=n, admissible=int(ok.sum()),
        ), bool(static_ok.any())

    def _lethal_when_near(self, here: np.ndarray, pts: np.ndarray, close: np.ndarray) -> np.ndarray:
        """Which poses are lethal when the robot stands within the lethal distance of some known obstacles (the
        near ones: occupied squares, the field's border): a pose may not come closer to any near one than the
        robot is now (nor deeper into a square it stands in: signed distances), and not within the lethal
        distance of any other. Each obstacle counts on its own, so being near one never licenses approaching
        another. Only the ``close`` poses (within the lethal distance of something) can be lethal."""
        cell = self.planner.cell
        occupied = self._memory == OCCUPIED
        r = math.ceil(self.lethal / cell - 1e-12)  # squares farther than r cells are at least the lethal distance off
        i0, j0 = (int(a) for a in np.floor(here / cell))
        lo_i, lo_j = max(i0 - r, 0), max(j0 - r, 0)
        window = np.argwhere(occupied[lo_i : max(i0 + r + 1, 0), lo_j : max(j0 + r + 1, 0)]) + (lo_i, lo_j)
        d_here = signed_square_distance(here[None], window, cell)[0]
        near = window[d_here < self.lethal]
        d_near = d_here[d_here < self.lethal]
        b_here = float(signed_border_distance(here[None], self._clearance.size)[0])
        border_near = b_here < self.lethal
        rest = occupied.copy()
        rest[near[:, 0], near[:, 1]] = False
        idx = np.flatnonzero(close)
        q = pts[idx]
        d_rest = nearest_square_distance(q, rest, cell, r)
        border = signed_border_distance(q, self._clearance.size)
        bad = d_rest < self.lethal
        if border_near:
            bad |= border < b_here - 1e-9
        else:
            bad |= border < self.lethal
        if len(near):
            bad |= (signed_square_distance(q, near, cell) < d_near[None] - 1e-9).any(axis=1)
        lethal = np.zeros(len(pts), dtype=bool)
        lethal[idx] = bad
        return lethal

    def _mover_clearance(self, pose, traj: np.ndarray, movers: Sequence[MovingObstacle], t: float
                         ) -> tuple[np.ndarray, np.ndarray]:
        """Per rollout pose the clearance to the nearest mover surface (N, K), and per sample how many of its K
        segments keep the robot's centre at least radii + safety margin from every mover (K: the whole rollout;
        the closest approach between two poses counts, the mover propagated at its velocity)."""
        n, k = traj.shape[:2]
        clear = np.full((n, k), np.inf)
        free = np.full(n, k)
        here = np.asarray(pose[:2], dtype=float)
        # A mover matters when it can come within the inflation radius of some rollout pose within the horizon.
        travel = self.config.sim_time * max(self.config.max_vel_x, -self.config.min_vel_x)
        near = [m for m in movers if math.dist(here, m.position_at(t)) - m.radius
                - travel - self.config.sim_time * math.hypot(*m.velocity) < self.config.inflation_radius]
        if not near:
            return clear, free
        pts = np.concatenate([np.broadcast_to(here, (n, 1, 2)), traj[..., :2]], axis=1)
        times = t + np.concatenate([[0.0], self.times])
        a, b = pts[:, :-1].reshape(-1, 2), pts[:, 1:].reshape(-1, 2)
        ta, tb = np.tile(times[:-1], n), np.tile(times[1:], n)
        for m in near:
            q = np.asarray(m.position, dtype=float) + np.asarray(m.velocity, dtype=float) * (times[1:] - m.t)[:, None]
            clear = np.minimum(clear, np.hypot(*(traj[..., :2] - q[None]).transpose(2, 0, 1)) - m.radius)
            need = self.planner.robot_radius + m.radius + self.planner.safety_margin
            now = math.dist(here, m.position_at(t))
            dist, _ = closest_approach(a, b, ta, tb, m)
            hit = dist.reshape(n, k) < min(need, now) - 1e-9
            free = np.minimum(free, np.where(hit.any(axis=1), hit.argmax(axis=1), k))
        return clear, free

    def critics(self, traj: np.ndarray, v: np.ndarray, obstacle_c: np.ndarray) -> dict[str, np.ndarray]:
        """Each critic's weighted cost for every rollout (N,): DWB's and Fox et al.'s velocity term; lower is better.

        ``traj`` (N, K, 3) rollouts, ``v`` their speeds, ``obstacle_c`` (N, K) the clearance of every pose
        to the nearest obstacle surface (static or mover)."""
        cfg, res = self.config, self.config.costmap_resolution
        line = self._line
        s0 = self._s_robot
        local = line.sub(s0, min(line.length, s0 + cfg.local_plan_length))
        self._local_goal = tuple(float(a) for a in local.points[-1])
        end = traj[:, -1]
        fwd = end[:, :2] + cfg.forward_point_distance * np.stack([np.cos(end[:, 2]), np.sin(end[:, 2])], axis=1)
        lat_end, s_end = local.project(end[:, :2])
        lat_fwd, s_fwd = _carried_on(local, cfg.forward_point_distance, s0 + cfg.local_plan_length >= line.length).project(fwd)
        # DWB drops the alignment critics within forward_point_distance of the goal (the path's end).
        align = 1.0 if math.dist(self._pose[:2], line.points[-1]) > cfg.forward_point_distance else 0.0
        inflation = np.where(obstacle_c < cfg.inflation_radius,
                             INSCRIBED_COST * np.exp(-cfg.cost_scaling_factor * np.maximum(obstacle_c - self.planner.robot_radius, 0.0)), 0.0)
        return {
            "PathDist": cfg.path_dist_scale * lat_end / res,
            "GoalDist": cfg.goal_dist_scale * ((local.length - s_end) + lat_end) / res,
            "PathAlign": align * cfg.path_align_scale * lat_fwd / res,
            "GoalAlign": align * cfg.goal_align_scale * (np.maximum(local.length - s_fwd, 0.0) + lat_fwd) / res,
            "BaseObstacle": cfg.obstacle_scale * inflation.sum(axis=1),
            "Speed": cfg.speed_scale * (1.0 - v / cfg.max_vel_x),
        }

    # ------------------------------------------------------------------ braking and recovery

    def _brake(self, velocity, status: str, recovery: str | None = None) -> DWACommand:
        """The strongest slow-down toward (0, 0) the dynamic window allows."""
        v_lo, v_hi, w_lo, w_hi = dynamic_window(velocity, self.config)
        v = min(max(0.0, v_lo), v_hi)
        w = min(max(0.0, w_lo), w_hi)
        return DWACommand(v=v, omega=w, status=status, recovery=recovery, global_path=self._path)

    def _start_recovery(self, pose, velocity, movers, t: float) -> DWACommand:
        self._level += 1
        kind = RECOVERIES[(self._level - 1) % len(RECOVERIES)]
        self.recoveries += 1
        self.recovery_counts[kind] += 1
        self._blocked_since = None
        if kind == "clear":  # the map is the caller's: ask for it to be cleared, then plan afresh
            self._force_replan = True
            self._checkpoint = (pose[0], pose[1], t)
            return replace(self._brake(velocity, "recovery", "clear"), clear_map=True)
        self._recovery, self._spun, self._yaw_prev = "rotate", 0.0, pose[2]
        return self._recover(pose, velocity, movers, t) or self._brake(velocity, "recovery", "rotate")

    def _recover(self, pose, velocity, movers, t: float) -> DWACommand | None:
        """One period of the rotate recovery (counter-clockwise, as move_base's); None when it is over.

        Like move_base's it gives up when turning on the spot would collide: here when a mover
        would reach the standing robot within the horizon."""
        cfg = self.config
        self._spun += abs(wrap_angle(pose[2] - self._yaw_prev))
        self._yaw_prev = pose[2]
        still = rollout(pose, np.zeros(1), np.zeros(1), self.times)
        _, free = self._mover_clearance(pose, still, movers, t)
        if self._spun >= cfg.spin_angle or free[0] < len(self.times):
            self._recovery = None
            self._checkpoint = (pose[0], pose[1], t)
            return None
        left = cfg.spin_angle - self._spun
        v_lo, v_hi, w_lo, w_hi = dynamic_window(velocity, cfg)
        w = min(w_hi, max(w_lo, math.sqrt(2.0 * cfg.decel_lim_theta * left)))  # slow down to stop at the end of the turn
        return DWACommand(v=min(max(0.0, v_lo), v_hi), omega=w, status="recovery", recovery="rotate",
                          global_path=self._path)
