"""Grid-world mode: the paper's own simulation setting, the same planners, no physics.

The robot stands on cell centres and moves one cell per decision at V_R (a
straight step takes δ/V_R, a diagonal one δ√2/V_R; a wait lasts one straight
step). Before each decision it senses its visual domain exactly: the cells of
VD get their true static state (FREE / OCCUPIED) in the memory grid, and every
mover whose centre lies in VD is handed to the planner with its true position
and velocity at that time. Movers follow :meth:`rna_bullet.world.Mover.position`.

A run ends

* ``arrived``     the robot stands on the goal cell;
* ``collision``   the robot's disc (``robot_radius`` about its moving centre,
  sampled finely in time along every step and wait) overlaps a mover's disc,
  or the robot enters a cell overlapped by a static obstacle;
* ``timeout``     ``world.effective_time_limit`` passed (or ``max_steps`` decisions);
* ``unreachable`` the planner proved the goal enclosed;
* ``error``       the planner raised or asked for an impossible move (the message is kept).

No pybullet import: this module needs numpy only.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .grid import GridSpec
from .planning import make_planner
from .planning.base import FREE, OCCUPIED, UNKNOWN, MovingObstacle, Planner, PlannerConfig
from .planning.subgoal import in_vd, vd_mask, window
from .result import RunResult, planning_stats
from .robot_model import RobotGeometry
from .world import World, field_edge_distance, static_labels

#: Collision sampling: the robot and a mover move at most this far relative to each other between samples.
SAMPLE_RELATIVE_STEP = 0.01  # metres
#: Trajectory sampling, as in FORMATS.md (at least every 0.05 s of simulated time).
TRAJECTORY_DT = 0.05


def _contact(t: float, body: str, position: tuple[float, float]) -> dict:
    """A collisions entry of the run result (FORMATS.md): {"t", "body", "position": [x, y]}."""
    return {"t": t, "body": body, "position": [position[0], position[1]]}


def _obstacle_labels(world: World) -> tuple[np.ndarray, list[str]]:
    """Per cell: −1 when free, else the index into the names of the static obstacle covering it."""
    return static_labels(world)  # one grid, each shape filled in its own window (no grid per obstacle)


def _static_clearance(points: np.ndarray, occupied: np.ndarray, grid: GridSpec, walls: bool, size) -> float:
    """Smallest distance from the points to an occupied cell's square (and the field's walls)."""
    best = math.inf
    if walls:
        best = float(np.min(np.minimum.reduce([points[:, 0], points[:, 1], size[0] - points[:, 0], size[1] - points[:, 1]])))
    lo = np.floor(points.min(axis=0) / grid.cell).astype(int) - 2
    hi = np.floor(points.max(axis=0) / grid.cell).astype(int) + 3
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, grid.shape)
    ii, jj = np.nonzero(occupied[lo[0] : hi[0], lo[1] : hi[1]])
    if len(ii):
        cx = (ii + lo[0] + 0.5) * grid.cell
        cy = (jj + lo[1] + 0.5) * grid.cell
        h = grid.cell / 2
        dx = np.maximum(np.abs(points[:, 0:1] - cx[None, :]) - h, 0.0)
        dy = np.maximum(np.abs(points[:, 1:2] - cy[None, :]) - h, 0.0)
        best = min(best, float(np.hypot(dx, dy).min()))
    return best


def run_gridworld(
    world: World,
    planner: str | Planner = "rna",
    seed: int = 0,
    max_steps: int | None = None,
    robot_radius: float | None = None,
) -> RunResult:
    """Run one navigation episode in the grid world (paper Section 3.3's loop, no physics).

    ``planner`` is a registry name (``rna``, ``rna-paper``, ``dstar-lite``,
    ``astar-oracle``) or a ready :class:`~rna_bullet.planning.base.Planner`.
    ``seed`` is recorded for the result; the grid world itself is deterministic
    (exact sensing, scripted movers). ``robot_radius`` defaults to the URDF's
    footprint radius. The result is the package's :class:`RunResult` with
    mode "grid" and the grid-world extras ``steps``, ``cells`` and ``min_mover_distance``.
    """
    wall0 = time.perf_counter()
    if robot_radius is None:
        robot_radius = RobotGeometry.from_urdf().footprint_radius
    grid = world.grid
    cfg = PlannerConfig.for_world(world, robot_radius)
    labels, names = _obstacle_labels(world)
    occupied = labels >= 0
    memory = np.full(grid.shape, UNKNOWN, dtype=np.uint8)
    goal = world.goal_cell
    cell = world.start_cell
    movers = world.movers
    limit = world.effective_time_limit
    vmax = max((m.speed for m in movers), default=0.0)
    sample_dt = min(TRAJECTORY_DT, SAMPLE_RELATIVE_STEP / (cfg.speed + vmax))

    t = 0.0
    x, y = grid.center(cell)
    yaw = world.spawn_yaw
    trajectory = [(0.0, x, y, yaw)]
    cells = [cell]
    planning_times: list[float] = []
    predicted = 0
    steps = decisions = 0
    path_length = 0.0
    min_mover = math.inf
    min_clear = _static_clearance(np.array([[x, y]]), occupied, grid, world.walls, world.size) - robot_radius
    collisions: list[dict] = []
    status, message = None, ""

    def mover_gap(ts: np.ndarray, pts: np.ndarray):
        """Per mover: the gaps between discs at the sample times; returns (min gap, first overlap (t, k, p))."""
        best, first = math.inf, None
        for k, m in enumerate(movers):
            mp = np.array([m.position(float(s)) for s in ts])
            gaps = np.hypot(*(pts - mp).T) - robot_radius - m.radius
            best = min(best, float(gaps.min()))
            hit = np.flatnonzero(gaps < 0.0)
            if len(hit) and (first is None or ts[hit[0]] < first[0]):
                first = (float(ts[hit[0]]), k, (float(pts[hit[0], 0]), float(pts[hit[0], 1])))
        return best, first

    # The start itself (validated free of movers at t = 0, but the disc may still touch one).
    if movers:
        g0, hit0 = mover_gap(np.array([0.0]), np.array([[x, y]]))
        min_mover = g0
        if hit0 is not None:
            status = "collision"
            collisions.append(_contact(0.0, f"mover[{hit0[1]}]", hit0[2]))

    planner_name = planner if isinstance(planner, str) else getattr(planner, "name", type(planner).__name__)
    try:
        planner_obj = make_planner(planner, cfg, true_static=occupied.copy()) if isinstance(planner, str) else planner
    except Exception as exc:  # noqa: BLE001 - an unknown planner or a broken one ends the run as "error"
        planner_obj, status, message = None, "error", f"{type(exc).__name__}: {exc}"

    while status is None:
        # 1. Sense: the VD's cells and the movers whose centre is in VD.
        lo, hi = window(grid.shape, cell, cfg.visual_range)
        box = (slice(lo[0], hi[0]), slice(lo[1], hi[1]))
        vd = vd_mask(lo, (hi[0] - lo[0], hi[1] - lo[1]), cell, cfg.visual_range, cfg.vd_shape)
        memory[box][vd] = np.where(occupied[box][vd], OCCUPIED, FREE)
        seen = []
        for m in movers:
            p = m.position(t)
            if in_vd(grid.cell_of(p), cell, cfg.visual_range, cfg.vd_shape):
                seen.append(MovingObstacle(position=p, velocity=m.velocity(t), radius=m.radius, t=t))
        # 2. Arrived?
        if cell == goal:
            status = "arrived"
            break
        if t >= limit - 1e-9 or (max_steps is not None and decisions >= max_steps):
            status = "timeout"
            break
        # 3-5. Plan.
        t0 = time.perf_counter()
        try:
            decision = planner_obj.decide(memory, cell, goal, seen, t)
        except Exception as exc:  # noqa: BLE001 - reported in the result, not raised
            status, message = "error", f"{type(exc).__name__}: {exc}"
            break
        planning_times.append(time.perf_counter() - t0)
        decisions += 1
        predicted += len(decision.predicted_collisions)
        if decision.status in ("arrived", "unreachable"):
            status = decision.status
            break
        # 6. Act: one step to the next cell, or one straight step's time in place.
        if decision.status == "move":
            nxt = tuple(decision.next_cell)
            di, dj = nxt[0] - cell[0], nxt[1] - cell[1]
            if max(abs(di), abs(dj)) != 1 or not grid.contains(nxt) or (cfg.neighbourhood == 4 and di and dj):
                status, message = "error", f"planner asked for a move from {cell} to {nxt}"
                break
            dist = world.cell * (math.sqrt(2.0) if di and dj else 1.0)
            yaw = math.degrees(math.atan2(dj, di))
        elif decision.status == "wait":
            nxt, dist = cell, 0.0
        else:
            status, message = "error", f"unknown decision status {decision.status!r}"
            break
        duration = (dist if dist else world.cell) / cfg.speed
        n = max(1, math.ceil(duration / sample_dt - 1e-9))
        u = np.linspace(0.0, 1.0, n + 1)[1:]
        ts = t + u * duration
        a, b = np.array(grid.center(cell)), np.array(grid.center(nxt))
        pts = a[None, :] + u[:, None] * (b - a)[None, :]
        end_t = t + duration
        clear = _static_clearance(pts, occupied, grid, world.walls, world.size) - robot_radius
        if movers:
            gap, hit = mover_gap(ts, pts)
            min_mover = min(min_mover, gap)
            clear = min(clear, gap)
        else:
            hit = None
        min_clear = min(min_clear, clear)
        if hit is not None:
            end_t = hit[0]
        # Trajectory samples every TRAJECTORY_DT up to the step's end (or the collision).
        k_traj = max(1, math.ceil((end_t - t) / TRAJECTORY_DT - 1e-9))
        for q in range(1, k_traj + 1):
            tq = min(t + q * TRAJECTORY_DT, end_t)
            f = (tq - t) / duration
            trajectory.append((tq, float(a[0] + f * (b[0] - a[0])), float(a[1] + f * (b[1] - a[1])), yaw))
        if hit is not None:
            path_length += dist * (hit[0] - t) / duration
            t = hit[0]
            collisions.append(_contact(hit[0], f"mover[{hit[1]}]", hit[2]))
            status = "collision"
            break
        t = end_t
        path_length += dist
        if nxt != cell:
            steps += 1
            cell = nxt
            cells.append(cell)
            if occupied[cell]:
                collisions.append(_contact(t, names[labels[cell]], grid.center(cell)))
                status = "collision"
                break

    if not math.isfinite(min_clear):  # nothing to measure against (no walls, obstacles or movers): the field's edge
        min_clear = field_edge_distance(world, [s[1:3] for s in trajectory]) - robot_radius
    return RunResult(
        world=world.name,
        world_file=world.source,
        planner=planner_name,
        seed=seed,
        status=status,
        sim_time=t,
        wall_time=time.perf_counter() - wall0,
        decisions=decisions,
        path_length=path_length,
        min_clearance=min_clear,
        robot_radius=robot_radius,
        collisions=tuple(collisions),
        planning_ms=planning_stats([s * 1000.0 for s in planning_times]),
        predicted_collisions=predicted,
        trajectory=tuple(trajectory),
        mode="grid",
        message=message,
        steps=steps,
        cells=tuple(cells),
        min_mover_distance=min_mover,
    )
