"""The `dwa` controller (control/dwa.py): its dynamic window, its rollouts, and closed-loop runs on plain grids.

The closed loop is kinematic, no PyBullet: a unicycle integrated at 60 Hz with the
commanded (v, ω), its acceleration limited, against ground-truth occupancy grids. The
robot senses the truth within a radius (the free-space assumption holds beyond it) and
the tracked movers are handed over as perception would (position, velocity, radius).
It is judged with the geometry written here and tests/oracles.py, not the module's own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest
from oracles import inflate_disc, planning_blocked, shortest_length, walk_length

from rna_bullet.control.dwa import DWAConfig, DWAController, dynamic_window, rollout, sample_window
from rna_bullet.planning.base import FREE, OCCUPIED, UNKNOWN, MovingObstacle, PlannerConfig

CELL = 0.5
RADIUS = 0.17  # the URDF's footprint
MARGIN = 0.05
CFG = DWAConfig()
HZ = 60.0  # the loop's control ticks; the controller decides every CFG.control_period


def planner_config(shape, cell: float = CELL) -> PlannerConfig:
    return PlannerConfig(cell=cell, shape=shape, robot_radius=RADIUS, safety_margin=MARGIN)


# --------------------------------------------------------------------------- ground truth


def square_distance(p, occupied: np.ndarray) -> float:
    """Distance from p to the nearest occupied cell square, or to the field's border."""
    nx, ny = occupied.shape
    border = min(p[0], p[1], nx * CELL - p[0], ny * CELL - p[1])
    ij = np.argwhere(occupied)
    if len(ij) == 0:
        return border
    lo = ij * CELL
    qx = np.clip(p[0], lo[:, 0], lo[:, 0] + CELL)  # the squares' closest points
    qy = np.clip(p[1], lo[:, 1], lo[:, 1] + CELL)
    return min(border, float(np.min(np.hypot(qx - p[0], qy - p[1]))))


@dataclass
class Run:
    status: str
    t: float
    poses: list = field(default_factory=list)  # (t, x, y, yaw)
    commands: list = field(default_factory=list)  # (t, velocity given, DWACommand)
    controller: DWAController | None = None
    clears: int = 0  # clear_map requests honoured


def drive(truth: np.ndarray, start, yaw: float, goal, movers=lambda t: (), sense: float | None = 3.0,
          t_max: float = 60.0, config: DWAConfig = CFG, cell: float = CELL) -> Run:
    """The closed loop: sense, command at HZ, honour clear_map, integrate the acceleration-limited unicycle."""
    ctrl = DWAController(config, planner_config(truth.shape, cell))
    memory = np.full(truth.shape, UNKNOWN, dtype=np.uint8)
    ii, jj = np.meshgrid(np.arange(truth.shape[0]), np.arange(truth.shape[1]), indexing="ij")
    cx, cy = (ii + 0.5) * cell, (jj + 0.5) * cell
    x, y, th = float(start[0]), float(start[1]), float(yaw)
    v = w = 0.0
    dt = 1.0 / HZ
    run = Run("timeout", 0.0, controller=ctrl)
    for k in range(int(t_max * HZ)):
        t = k * dt
        seen = np.ones(truth.shape, dtype=bool) if sense is None else np.hypot(cx - x, cy - y) <= sense
        memory[seen] = np.where(truth[seen], OCCUPIED, FREE)
        cmd = ctrl.command((x, y, th), (v, w), memory, movers(t), goal, t)
        run.commands.append((t, (v, w), cmd))
        if cmd.clear_map:
            memory[:] = UNKNOWN
            run.clears += 1
        # The wheels: the command, but no faster a change than the acceleration limits allow.
        v = float(np.clip(cmd.v, v - config.decel_lim_x * dt, v + config.acc_lim_x * dt))
        w = float(np.clip(cmd.omega, w - config.acc_lim_theta * dt, w + config.acc_lim_theta * dt))
        for _ in range(10):  # Euler in small steps: independent of the module's closed form
            x += v * math.cos(th) * dt / 10
            y += v * math.sin(th) * dt / 10
            th += w * dt / 10
        run.poses.append((t + dt, x, y, th))
        if math.hypot(x - goal[0], y - goal[1]) <= cell / 2:  # the loop's arrival rule
            run.status, run.t = "arrived", t + dt
            return run
    run.t = t_max
    return run


def assert_kept_clear(run: Run, truth: np.ndarray) -> None:
    """No pose touched an obstacle (nor the border), and none entered a cell the planners' inflation blocks."""
    blocked = inflate_disc(truth, RADIUS + MARGIN, CELL)
    least = min(square_distance((x, y), truth) for _, x, y, _ in run.poses)
    assert least > RADIUS, f"touched an obstacle: clearance {least:.3f} m"
    entered = {(int(x // CELL), int(y // CELL)) for _, x, y, _ in run.poses} & {tuple(c) for c in np.argwhere(blocked)}
    assert not entered, f"entered inflated cells {sorted(entered)}"


def clutter(seed: int, shape=(20, 20), density=0.15) -> np.ndarray:
    rng = np.random.default_rng(seed)
    truth = rng.random(shape) < density
    truth[:4, :4] = False  # start and goal corners free
    truth[-4:, -4:] = False
    return truth


# --------------------------------------------------------------------------- the dynamic window


def reachable(w0: float, up: float, down: float, dt: float, sign: float) -> float:
    """The speed (or yaw rate) reached after dt pushing toward sign·∞: its magnitude grows at `up` and shrinks
    at `down` (integrated in fine steps)."""
    w, h = w0, dt / 10_000
    for _ in range(10_000):
        rate = up if (w == 0 or np.sign(w) == sign) else down
        w_new = w + sign * rate * h
        w = 0.0 if w != 0 and np.sign(w_new) != np.sign(w) and np.sign(w) != sign else w_new
    return w


@pytest.mark.parametrize("config", [CFG, DWAConfig(acc_lim_theta=3.0, decel_lim_theta=8.0, acc_lim_x=1.0, decel_lim_x=3.0)])
@pytest.mark.parametrize("velocity", [(0.0, 0.0), (0.3, 1.0), (0.5, -2.0), (0.45, 0.1), (0.1, -0.05), (0.02, 0.2),
                                      (-0.3, 0.0), (-0.05, 1.9)])
def test_every_sampled_velocity_is_reachable_within_one_control_period(config, velocity):
    v0, w0 = velocity
    dt = config.control_period
    v, w = sample_window(dynamic_window(velocity, config), config)
    assert len(v) >= config.vx_samples * config.vtheta_samples or len(set(v)) == 1
    v_hi = min(reachable(v0, config.acc_lim_x, config.decel_lim_x, dt, +1.0), config.max_vel_x)
    v_lo = max(reachable(v0, config.acc_lim_x, config.decel_lim_x, dt, -1.0), config.min_vel_x)
    assert np.all(v <= v_hi + 1e-3) and np.all(v >= v_lo - 1e-3)
    assert v.max() == pytest.approx(v_hi, abs=1e-3) and v.min() == pytest.approx(v_lo, abs=1e-3)
    w_hi = min(reachable(w0, config.acc_lim_theta, config.decel_lim_theta, dt, +1.0), config.max_vel_theta)
    w_lo = max(reachable(w0, config.acc_lim_theta, config.decel_lim_theta, dt, -1.0), -config.max_vel_theta)
    assert np.all(w <= w_hi + 1e-3) and np.all(w >= w_lo - 1e-3)
    assert w.max() == pytest.approx(w_hi, abs=1e-3) and w.min() == pytest.approx(w_lo, abs=1e-3)  # the whole window


def test_from_beyond_the_speed_limit_it_slows_down_as_fast_as_allowed():
    v, _ = sample_window(dynamic_window((0.9, 0.0), CFG), CFG)  # faster than max_vel_x (odometry noise)
    assert np.all(v == pytest.approx(0.9 - CFG.decel_lim_x * CFG.control_period))


def test_rollouts_are_the_unicycle_arcs_in_closed_form():
    pose = (1.0, -2.0, 0.7)
    times = np.linspace(0.1, 1.7, 17)
    v = np.array([0.5, 0.5, 0.3, 0.0, 0.2, 0.4])
    w = np.array([0.0, 1e-9, -1.2, 2.0, 2.0, 0.3])
    traj = rollout(pose, v, w, times)
    assert traj.shape == (6, 17, 3)
    for n in range(len(v)):  # against a fine midpoint integration of ẋ = v cos θ, ẏ = v sin θ, θ̇ = ω
        x, y, th = pose
        h = 0.1 / 500
        for k in range(len(times)):
            for _ in range(500):
                mid = th + w[n] * h / 2
                x, y, th = x + v[n] * math.cos(mid) * h, y + v[n] * math.sin(mid) * h, th + w[n] * h
            assert traj[n, k] == pytest.approx((x, y, th), abs=1e-7)
    for n in np.flatnonzero(np.abs(w) > 1e-3):  # each arc lies on the circle of radius v/ω about its centre
        r = v[n] / w[n]
        centre = (pose[0] - r * math.sin(pose[2]), pose[1] + r * math.cos(pose[2]))
        assert np.hypot(traj[n, :, 0] - centre[0], traj[n, :, 1] - centre[1]) == pytest.approx(np.full(17, abs(r)), abs=1e-12)


def test_config_rejects_bad_values_with_a_one_line_message():
    for kwargs, word in [({"sim_time": 0.0}, "sim_time"), ({"vx_samples": 0}, "vx_samples"),
                         ({"min_vel_x": 0.6}, "min_vel_x"), ({"acc_lim_x": float("nan")}, "acc_lim_x"),
                         ({"sim_time": 0.1}, "sim_time"), ({"obstacle_scale": -1.0}, "obstacle_scale")]:
        with pytest.raises(ValueError, match=word) as err:
            DWAConfig(**kwargs)
        assert "\n" not in str(err.value)


def test_config_for_a_robot_scales_nav2s_limits_and_keeps_its_time_constants():
    cfg = DWAConfig.for_robot(speed=1.0, max_yaw_rate=3.0)
    assert (cfg.max_vel_x, cfg.max_vel_theta) == (1.0, 3.0)
    assert cfg.max_vel_x / cfg.acc_lim_x == pytest.approx(0.26 / 2.5)  # Nav2's TurtleBot3: 0.26 m/s, 2.5 m/s²
    assert cfg.max_vel_theta / cfg.acc_lim_theta == pytest.approx(1.0 / 3.2)
    assert DWAConfig.for_robot(0.5, 2.0) == DWAConfig()
    assert DWAConfig.for_robot(0.5, 2.0, reverse=False).min_vel_x == 0.0  # Nav2's DWB example: forward only


def test_dwa_of_a_fast_robot_keeps_to_the_robot_models_acceleration():
    """The Jackal at 2 m/s: Nav2's scaled 19 m/s² would be beyond its motors; the planner config's acceleration
    (the model's limit, from the physics backend) caps the linear limits, a slow disc keeps Nav2's."""
    from rna_bullet.planning import make_planner
    from rna_bullet.planning.base import TurnModel
    from rna_bullet.robot_model import load_model

    jackal = load_model("jackal")
    fast = make_planner("dwa", PlannerConfig(speed=2.0, turn=TurnModel(max_rate=jackal.max_yaw_rate), acceleration=jackal.max_acceleration))
    assert fast.config.acc_lim_x == fast.config.decel_lim_x == pytest.approx(jackal.max_acceleration)
    assert fast.config.acc_lim_x < 2.5 * 2.0 / 0.26
    slow = make_planner("dwa", PlannerConfig(speed=0.5, turn=TurnModel(max_rate=2.0), acceleration=5.0))
    assert slow.config == DWAConfig()


# --------------------------------------------------------------------------- the global path


def test_the_global_path_is_a_shortest_path_on_the_inflated_memory_with_unknown_free():
    truth = clutter(3, shape=(24, 24), density=0.25)
    memory = np.where(truth, OCCUPIED, FREE).astype(np.uint8)
    memory[12:, :] = UNKNOWN  # half the field never seen: planned through as free
    ctrl = DWAController(CFG, planner_config(truth.shape))
    cmd = ctrl.command((1.25, 1.25, 0.0), (0.0, 0.0), memory, (), (10.75, 10.75), 0.0)
    known = (memory == OCCUPIED)
    blocked = planning_blocked(known, (2, 2), (21, 21), RADIUS + MARGIN, CELL)
    assert cmd.global_path[0] == (2, 2) and cmd.global_path[-1] == (21, 21)
    assert walk_length(cmd.global_path) == pytest.approx(shortest_length(blocked, (2, 2), (21, 21)))
    assert walk_length(cmd.global_path) > shortest_length(np.zeros_like(blocked), (2, 2), (21, 21))  # not a straight line
    assert not any(blocked[c] for c in cmd.global_path)


def test_a_goal_enclosed_in_the_known_map_is_unreachable_and_the_robot_brakes():
    truth = np.zeros((12, 12), dtype=bool)
    truth[7:10, 7] = truth[7:10, 9] = truth[7, 7:10] = truth[9, 7:10] = True  # a closed box round cell (8, 8)
    memory = np.where(truth, OCCUPIED, FREE).astype(np.uint8)
    ctrl = DWAController(CFG, planner_config(truth.shape))
    cmd = ctrl.command((1.25, 1.25, 0.0), (0.4, 0.5), memory, (), (4.25, 4.25), 0.0)
    assert cmd.status == "unreachable"
    assert cmd.v == pytest.approx(0.4 - CFG.decel_lim_x * CFG.control_period)  # braking as hard as allowed
    assert abs(cmd.omega) < 0.5
    assert ctrl.global_plan(memory, (1.25, 1.25), (4.25, 4.25)) == ()
    memory[8, 7] = FREE  # a door in the box: the plan asked about another map finds the way in
    path = ctrl.global_plan(memory, (1.25, 1.25), (4.25, 4.25))
    assert path[0] == (2, 2) and path[-1] == (8, 8) and (8, 7) in path
    assert ctrl.command((1.25, 1.25, 0.0), (0.4, 0.5), memory, (), (4.25, 4.25), 0.01).status == "unreachable"  # held


# --------------------------------------------------------------------------- closed loop on plain grids


@pytest.mark.parametrize("cell", [0.15, 0.25])
def test_on_a_fine_grid_it_drives_onto_the_goal_though_the_tolerance_is_below_the_forward_point_distance(cell):
    """δ/2 (0.075 m at BARN's 0.15 m) is less than forward_point_distance (0.1 m): the alignment critics, whose
    forward point passes the goal, must not hold the robot short of it (before: it stopped 0.1 m off, for good)."""
    truth = np.zeros((round(6.0 / cell), round(4.0 / cell)), dtype=bool)
    goal = ((round(5.0 / cell) + 0.5) * cell, (round(2.0 / cell) + 0.5) * cell)
    run = drive(truth, (1.0, goal[1]), 0.0, goal, t_max=20.0, cell=cell)
    assert run.status == "arrived"
    assert run.t < (goal[0] - 1.0) / CFG.max_vel_x + 3.0  # no stall on the way in
    assert run.controller.recoveries == 0


def test_arrives_on_an_open_field_at_cruise_speed_without_touching_the_border():
    truth = np.zeros((24, 24), dtype=bool)
    run = drive(truth, (1.25, 1.25), 0.0, (10.75, 10.75))
    assert run.status == "arrived"
    straight = math.dist((1.25, 1.25), (10.75, 10.75)) - CELL / 2
    assert run.t < straight / CFG.max_vel_x * 1.15  # within 15 % of driving the straight line at full speed
    assert_kept_clear(run, truth)
    assert run.controller.recoveries == 0


def test_commands_stay_in_the_dynamic_window_of_the_velocity_given():
    run = drive(clutter(1), (1.25, 1.25), math.pi / 2, (8.75, 8.75), t_max=15.0)
    dt = CFG.control_period
    fresh = [(vel, cmd) for k, (_, vel, cmd) in enumerate(run.commands) if k == 0 or cmd is not run.commands[k - 1][2]]
    assert len(fresh) > 15.0 / dt * 0.9  # decided every control period, held in between
    for (v0, w0), cmd in fresh:
        assert v0 - CFG.decel_lim_x * dt - 1e-9 <= cmd.v <= v0 + CFG.acc_lim_x * dt + 1e-9
        assert abs(cmd.omega - w0) <= max(CFG.acc_lim_theta, CFG.decel_lim_theta) * dt + 1e-9
        assert CFG.min_vel_x <= cmd.v <= CFG.max_vel_x and abs(cmd.omega) <= CFG.max_vel_theta


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_arrives_through_a_cluttered_field_discovered_on_the_way(seed):
    truth = clutter(seed)
    assert math.isfinite(shortest_length(inflate_disc(truth, RADIUS + MARGIN, CELL), (2, 2), (17, 17)))
    run = drive(truth, (1.25, 1.25), 0.0, (8.75, 8.75), t_max=80.0)
    assert run.status == "arrived"
    assert_kept_clear(run, truth)
    assert run.controller.recoveries == 0  # progress all the way: no recovery


@pytest.mark.parametrize("gap_cells", [1, 2])
def test_finds_the_gap_in_a_wall_seen_late_and_passes_it(gap_cells):
    truth = np.zeros((20, 16), dtype=bool)
    truth[10, :] = True  # a wall across the field at x = 5 … 5.5 m
    truth[10, 2 : 2 + gap_cells] = False  # the gap, far off the straight line
    run = drive(truth, (1.25, 4.25), 0.0, (8.75, 4.25), sense=2.5, t_max=60.0)
    assert run.status == "arrived"
    assert_kept_clear(run, truth)
    assert run.controller.searches > 1  # the straight path was found blocked and planned again
    crossing = [y for _, x, y, _ in run.poses if 5.0 <= x <= 5.5]
    assert crossing and all(1.0 <= y <= 1.0 + gap_cells * CELL for y in crossing)


# --------------------------------------------------------------------------- movers


def crossing_mover(t: float, crossing_t: float = 8.0) -> MovingObstacle:
    """A mover of radius 0.3 m walking north at 0.4 m/s through (5.0, 3.25) at crossing_t."""
    return MovingObstacle(position=(5.0, 3.25 + 0.4 * (t - crossing_t)), velocity=(0.0, 0.4), radius=0.3, t=t)


def test_a_mover_crossing_ahead_makes_it_slow_down_or_swerve_and_it_still_arrives():
    truth = np.zeros((20, 13), dtype=bool)
    start, goal = (1.25, 3.25), (8.75, 3.25)
    alone = drive(truth, start, 0.0, goal)
    # Driven as it drives alone, the robot would run into the mover (centres closer than the radii).
    undisturbed = min(math.dist((x, y), crossing_mover(t).position) for t, x, y, _ in alone.poses)
    assert undisturbed < RADIUS + 0.3
    run = drive(truth, start, 0.0, goal, movers=lambda t: (crossing_mover(t),))
    assert run.status == "arrived"
    least = min(math.dist((x, y), crossing_mover(t).position) for t, x, y, _ in run.poses)
    assert least > RADIUS + 0.3 + MARGIN / 2  # no contact, and most of the safety margin kept
    near = [(cmd.v, y) for (t, _, cmd), (_, _, y, _) in zip(run.commands, run.poses, strict=True)
            if math.dist((5.0, 3.25), crossing_mover(t).position) < 1.5]
    slowed = min(v for v, _ in near) < 0.6 * CFG.max_vel_x
    swerved = max(abs(y - 3.25) for _, y in near) > 0.3
    assert slowed or swerved
    assert run.t > alone.t  # the avoidance cost time: it was not a coincidence of timing


def test_a_mover_coming_head_on_is_avoided():
    truth = np.zeros((20, 13), dtype=bool)

    def oncoming(t):
        return (MovingObstacle(position=(9.0 - 0.4 * t, 3.25), velocity=(-0.4, 0.0), radius=0.3, t=t),)

    run = drive(truth, (1.25, 3.25), 0.0, (8.75, 3.25), movers=oncoming, t_max=40.0)
    assert run.status == "arrived"
    least = min(math.dist((x, y), oncoming(t)[0].position) for t, x, y, _ in run.poses)
    assert least > RADIUS + 0.3


# --------------------------------------------------------------------------- recovery


def test_a_corridor_blocked_by_a_standing_obstacle_triggers_rotate_then_clear_recoveries_counted():
    """A dead end while it stands: the map (which holds no movers) shows the corridor open, so the global
    path keeps going through it; the robot makes no progress, rotates, then asks for the map to be cleared,
    and arrives once the obstacle has walked off."""
    truth = np.zeros((20, 8), dtype=bool)
    truth[4:16, 2] = truth[4:16, 5] = True  # a corridor two cells wide, y = 1.5 … 2.5 m, x = 2 … 8 m
    truth[4:16, :2] = truth[4:16, 6:] = True
    config = DWAConfig(movement_time_allowance=4.0)  # Nav2's 10 s, shortened to keep the test fast
    leaves = 25.0

    def blocker(t):
        if t < leaves:
            return (MovingObstacle(position=(6.0, 2.0), velocity=(0.0, 0.0), radius=0.3, t=t),)
        return ()

    run = drive(truth, (1.25, 2.25), 0.0, (9.25, 2.25), movers=blocker, t_max=50.0, config=config)
    ctrl = run.controller
    assert ctrl.recovery_counts["rotate"] >= 1 and ctrl.recovery_counts["clear"] >= 1
    assert ctrl.recoveries == ctrl.recovery_counts["rotate"] + ctrl.recovery_counts["clear"]
    assert run.clears == ctrl.recovery_counts["clear"]  # one clear_map request per clear, never repeated while held
    assert ctrl.extras()["recoveries"] == ctrl.recoveries
    first = next(t for t, _, cmd in run.commands if cmd.recovery is not None)
    # Not before the progress checker's allowance ran out: over that time the robot had stayed within the
    # required movement radius of a checkpoint, so within twice that of where it was when the allowance began.
    before = [(x, y) for t, x, y, _ in run.poses if first - config.movement_time_allowance <= t <= first]
    assert first >= config.movement_time_allowance
    assert max(math.dist(p, before[0]) for p in before) < 2 * config.required_movement_radius
    assert run.status == "arrived" and run.t > leaves
    assert_kept_clear(run, truth)
    least = min(math.dist((x, y), (6.0, 2.0)) for t, x, y, _ in run.poses if t < leaves)
    assert least > RADIUS + 0.3
    # The first rotate recovery turned the robot a full circle on the spot.
    spin = [k for k, (_, _, cmd) in enumerate(run.commands) if cmd.recovery == "rotate"]
    first_spin = [k for k in spin if k - spin[0] == spin.index(k)]  # the first unbroken stretch
    yaws = [run.poses[k][3] for k in first_spin]
    assert yaws[-1] - run.poses[first_spin[0] - 1][3] >= config.spin_angle - 0.1
    assert max(math.dist(run.poses[k][1:3], run.poses[first_spin[0]][1:3]) for k in first_spin) < 0.02


# --------------------------------------------------------------------------- found standing near (or in) an obstacle


def signed_square_distance_to(p, cell) -> float:
    """Signed distance from p to the square of a cell: outside the distance, inside minus the depth."""
    lo = np.asarray(cell, dtype=float) * CELL
    hi = lo + CELL
    if np.all(p >= lo) and np.all(p <= hi):
        return -float(min(p[0] - lo[0], hi[0] - p[0], p[1] - lo[1], hi[1] - p[1]))
    q = np.clip(p, lo, hi)
    return float(np.hypot(*(np.asarray(p) - q)))


LETHAL = RADIUS + CFG.footprint_padding + CFG.linear_granularity / 2  # the module's lethal distance, as documented


def test_standing_in_a_cell_found_occupied_it_never_drives_deeper_into_it():
    """The cell the robot stands in is found occupied (a sliver of an obstacle its rays hit only from close by):
    at full speed toward the cell's far side, it may not go deeper, so it brakes."""
    memory = np.full((12, 12), FREE, dtype=np.uint8)
    memory[4, 4] = OCCUPIED  # x, y 2.0 … 2.5 m
    ctrl = DWAController(CFG, planner_config(memory.shape))
    pose, v0 = (2.25, 2.05, math.pi / 2), 0.5  # 5 cm inside the cell's south edge, heading north
    cmd = ctrl.command(pose, (v0, 0.0), memory, (), (2.25, 5.25), 0.0)
    now = signed_square_distance_to(np.array(pose[:2]), (4, 4))
    assert all(signed_square_distance_to(p[:2], (4, 4)) >= now - 1e-9 for p in cmd.trajectory)
    assert cmd.v == pytest.approx(v0 - CFG.decel_lim_x * CFG.control_period)  # every way ahead is deeper: it brakes
    back = ctrl.command(pose, (0.0, 0.0), memory, (), (2.25, 0.25), 1.0)  # standing, goal to the south: it backs out
    assert back.v < 0 and all(signed_square_distance_to(p[:2], (4, 4)) >= now - 1e-9 for p in back.trajectory)


@pytest.mark.parametrize("yaw", [0.0, math.pi / 4])
def test_standing_in_a_cell_found_occupied_it_keeps_the_lethal_distance_from_the_other_obstacles(yaw):
    """Being inside (or near) one obstacle's square licenses no approach to another: each counts on its own."""
    memory = np.full((12, 12), FREE, dtype=np.uint8)
    memory[4, 4] = OCCUPIED  # the one it stands in
    memory[5, 5] = OCCUPIED  # another, diagonally ahead: its corner (2.5, 2.5) 0.26 m off
    ctrl = DWAController(CFG, planner_config(memory.shape))
    pose = (2.45, 2.25, yaw)
    for goal in [(2.75, 5.25), (5.25, 5.25), (5.25, 2.75)]:
        ctrl.reset()
        cmd = ctrl.command(pose, (0.5, 0.0), memory, (), goal, 0.0)
        if cmd.status == "blocked" and not len(cmd.trajectory):  # no way that keeps clear: it brakes
            assert cmd.v == pytest.approx(0.5 - CFG.decel_lim_x * CFG.control_period)
            continue
        least = min(signed_square_distance_to(p[:2], (5, 5)) for p in cmd.trajectory)
        assert least >= LETHAL - 1e-9, f"goal {goal}: came within {least:.3f} m of the other square"


def test_standing_in_a_cell_found_occupied_it_leaves_across_the_nearest_edge_and_arrives():
    """The robot starts in a cell its map holds occupied, facing across it toward the goal: the global path
    (which never blocks the robot's own cell) runs through the cell, which it may not go deeper into; the way
    out is its nearest edge, behind it. It backs out, goes round, arrives, without a recovery."""
    truth = np.zeros((20, 10), dtype=bool)
    truth[4, 4] = True  # x, y 2.0 … 2.5 m
    run = drive(truth, (2.1, 2.25), 0.0, (8.75, 2.25), t_max=40.0)
    assert run.status == "arrived"
    depth0 = signed_square_distance_to(np.array((2.1, 2.25)), (4, 4))  # -0.1: 10 cm inside the west edge
    assert min(signed_square_distance_to(np.array((x, y)), (4, 4)) for _, x, y, _ in run.poses) >= depth0 - 1e-6
    assert run.controller.recoveries == 0
