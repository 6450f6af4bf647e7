"""Grid-world mode: the run loop's mechanics, and the planners' outcomes on shipped and hand-made worlds."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from oracles import shortest_length

from rna_bullet.episode import RunConfig, run
from rna_bullet.planning.base import OCCUPIED, UNKNOWN, Decision
from rna_bullet.result import RunResult, validate_result_dict
from rna_bullet.robot_model import RobotGeometry
from rna_bullet.world import SHIPPED_WORLDS, load_world, resolve_world_path, shipped_worlds, static_occupancy, world_from_dict

SHIPPED = {p.stem: load_world(p) for p in shipped_worlds()}
STATIC_WORLDS = sorted(n for n, w in SHIPPED.items() if not w.movers)
DYNAMIC_WORLDS = sorted(n for n, w in SHIPPED.items() if w.movers)
UNTRAPPED_STATIC_WORLDS = sorted(n for n in STATIC_WORLDS if "trap" not in SHIPPED[n].tags)


def grid_run(world, planner="rna", max_steps=None):
    """One grid-world run (max_steps: the decisions it may make)."""
    return run(world, planner, mode="grid", config=RunConfig(max_decisions=max_steps))


def shipped(name):
    return load_world(resolve_world_path(name))


def true_optimum_m(world) -> float:
    """Shortest path start → goal on the true static grid, in metres (the independent oracle of tests/oracles.py)."""
    return shortest_length(static_occupancy(world), world.start_cell, world.goal_cell, world.robot.neighbourhood) * world.cell


# Upper bounds on the length walked in grid mode, as a ratio to the true static optimum. No constant bound
# exists for a navigator in an unknown world (D* Lite's free-space assumption, or RNA's VD, can lead it into
# any dead end it has not seen), and a mover may force a detour; but grid mode is deterministic, so each
# world's walk is pinned: the ratio measured when this table was written (below) plus LENGTH_SLACK, room for
# a legitimate change in how exploration breaks ties and none for a planner that starts to wander. A shorter
# walk is welcome; a longer one fails and must be explained (and the table updated) in its commit.
MEASURED_RATIO = {
    "clutter": {"dstar-lite": 1.000, "rna": 1.000, "rna-paper": 1.000},
    "corridor": {"dstar-lite": 1.000, "rna": 1.000},
    "maze": {"dstar-lite": 1.000, "rna": 1.000},
    "open_field": {"dstar-lite": 1.000, "rna": 1.000, "rna-paper": 1.000},
    "rooms": {"dstar-lite": 1.038, "rna": 1.038, "rna-paper": 1.038},
    "u_trap": {"dstar-lite": 1.303, "rna": 1.342},
    "crossing": {"astar-oracle": 1.114, "dstar-lite": 1.114, "rna": 1.114, "rna-paper": 1.114},
    "default": {"astar-oracle": 1.013, "dstar-lite": 1.101, "rna": 1.101, "rna-paper": 1.101},
    "dynamic_dense": {"astar-oracle": 1.049, "dstar-lite": 1.033, "rna": 1.066, "rna-paper": 1.033},
}
# Re-measured when issue 11's prediction was merged: its collision distance grows by TIMING_DRIFT of the time
# ahead, so RNA keeps further from the movers of crossing (1.061 before) and dynamic_dense (rna 1.049,
# astar-oracle 1.033 before); with TIMING_DRIFT = 0 the walks are the earlier ones. Re-measured for issue 26's
# timed plans among movers: on crossing D* Lite and the A* oracle step round the second mover where they waited
# for it (1.000 before), and arrive sooner for it (30.07 s, 31.0 s before), as RNA did.
LENGTH_SLACK = 0.05
#: For a world or planner added after the table: the physics tests' bound (tests/test_loop.py). Pin it here.
UNPINNED_RATIO = 1.3


def assert_length_bounded(world, run, planner):
    """The walk is no longer than its pinned bound (see MEASURED_RATIO) times the true static optimum."""
    optimum = true_optimum_m(world)
    pinned = MEASURED_RATIO.get(world.name, {}).get(planner)
    bound = UNPINNED_RATIO if pinned is None else pinned + LENGTH_SLACK
    assert run.path_length <= bound * optimum + 1e-9, (
        f"{planner} on {world.name}: {run.path_length:.2f} m walked = {run.path_length / optimum:.3f} x the optimum "
        f"{optimum:.2f} m, bound {bound:.3f} x"
    )


def assert_walk_is_legal(world, result):
    """The cells walked are neighbours, never static obstacles, and path_length is their length."""
    occ = static_occupancy(world)
    assert result.extras["cells"][0] == world.start_cell
    total = 0.0
    for a, b in itertools.pairwise(result.extras["cells"]):
        di, dj = b[0] - a[0], b[1] - a[1]
        assert max(abs(di), abs(dj)) == 1
        assert not occ[b]
        if di and dj:  # no corner cutting
            assert not occ[a[0] + di, a[1]] and not occ[a[0], a[1] + dj]
        total += world.cell * (math.sqrt(2) if di and dj else 1.0)
    assert result.path_length == pytest.approx(total)


# --------------------------------------------------------------------------- mechanics, with scripted planners


class Scripted:
    """A planner that drives a fixed list of moves and ignores everything it is told (for the mechanics)."""

    name = "scripted"

    def __init__(self, moves):
        self.moves = list(moves)
        self.seen = []  # (memory copy, movers) per decision

    def decide(self, memory, robot_cell, goal_cell, movers, t, heading=None, position=None):
        self.seen.append((memory.copy(), list(movers), t))
        if robot_cell == goal_cell:
            return Decision(status="arrived", next_cell=None)
        if not self.moves:
            return Decision(status="wait", next_cell=None)
        di, dj = self.moves.pop(0)
        nxt = (robot_cell[0] + di, robot_cell[1] + dj)
        return Decision(status="move", next_cell=nxt, path=(robot_cell, nxt))


def corridor_world(**extra):
    data = {"size": [10.0, 3.0], "cell": 0.5, "start": [0.25, 1.25], "goal": [9.75, 1.25]}
    data.update(extra)
    return world_from_dict(data)


def test_step_times_follow_the_speed_and_straight_and_diagonal_step_lengths():
    world = world_from_dict({"size": [5.0, 5.0], "cell": 0.5, "start": [0.25, 0.25], "goal": [2.25, 1.25], "robot": {"speed": 0.25}})
    run = grid_run(world, Scripted([(1, 1), (1, 1), (1, 0), (1, 0)]))
    assert run.status == "arrived"
    assert run.extras["steps"] == 4 and run.decisions == 4
    assert run.sim_time == pytest.approx((2 * 0.5 * math.sqrt(2) + 2 * 0.5) / 0.25)
    assert run.path_length == pytest.approx(2 * 0.5 * math.sqrt(2) + 1.0)
    assert run.extras["cells"] == ((0, 0), (1, 1), (2, 2), (3, 2), (4, 2))
    # The trajectory runs from the start to the goal's centre, at most 0.05 s apart.
    ts = np.array([p[0] for p in run.trajectory])
    assert ts[0] == 0.0 and ts[-1] == pytest.approx(run.sim_time)
    assert np.all(np.diff(ts) <= 0.05 + 1e-9)
    assert run.trajectory[-1][1:3] == pytest.approx((2.25, 1.25))


def test_the_robot_senses_only_its_visual_domain_and_the_movers_whose_centre_is_in_it():
    world = corridor_world(
        robot={"visual_range": 2},
        box=[
            {"center": [0.75, 0.25], "size": [0.5, 0.5]},  # cell (1, 0), in VD
            {"center": [1.75, 2.75], "size": [0.5, 0.5]},  # cell (3, 5), just outside
            {"center": [6.25, 1.25], "size": [0.5, 0.5]},  # cell (12, 2), far
        ],
        mover=[
            {"radius": 0.2, "path": [[1.25, 0.25], [2.25, 0.25]], "speed": 0.1},  # in VD at t = 0
            {"radius": 0.2, "path": [[8.25, 0.25], [9.25, 0.25]], "speed": 0.1},  # far away
        ],
    )
    planner = Scripted([])
    grid_run(world, planner, max_steps=1)
    memory, movers, _t = planner.seen[0]
    # VD: Chebyshev distance ≤ 2 from cell (0, 2): i in 0..2, j in 0..4 (clipped to the grid).
    inside = np.zeros(memory.shape, dtype=bool)
    inside[0:3, 0:5] = True
    assert np.all(memory[~inside] == UNKNOWN)
    assert np.all(memory[inside] != UNKNOWN)
    assert memory[1, 0] == OCCUPIED  # the box in VD is seen ...
    assert np.sum(memory == OCCUPIED) == 1
    assert memory[3, 5] == UNKNOWN and memory[12, 2] == UNKNOWN  # ... the boxes beyond it are not
    assert len(movers) == 1
    assert movers[0].position == pytest.approx(world.movers[0].position(0.0))
    assert movers[0].velocity == pytest.approx(world.movers[0].velocity(0.0))


def test_a_blind_robot_that_drives_through_a_mover_ends_in_collision_with_that_mover():
    # The mover paces across the corridor and is at the robot's line when the robot gets there.
    mover = {"radius": 0.3, "path": [[5.25, 0.2], [5.25, 2.8]], "speed": 0.3, "phase": 3.25}
    world = corridor_world(mover=[mover])
    run = grid_run(world, Scripted([(1, 0)] * 19))
    assert run.status == "collision"
    assert run.collisions and run.collisions[0]["body"] == "mover[0]"
    c = run.collisions[0]
    gap = math.dist(c["position"], world.movers[0].position(c["t"])) - run.robot_radius - 0.3
    assert -0.05 < gap < 0.0  # caught within the sampling step, not after driving through
    assert run.extras["min_mover_distance"] < 0 and run.sim_time == pytest.approx(c["t"])


def test_driving_into_a_static_obstacle_cell_is_a_collision_with_that_body():
    world = corridor_world(box=[{"center": [2.25, 1.25], "size": [0.5, 0.5]}])
    run = grid_run(world, Scripted([(1, 0)] * 19))
    assert run.status == "collision"
    assert run.collisions[0]["body"] == "box[0]" and run.extras["cells"][-1] == (4, 2)


def test_a_planner_asking_for_a_jump_ends_the_run_with_error_not_an_exception():
    run = grid_run(corridor_world(), Scripted([(2, 1)]))  # a knight's jump: no straight line of cells
    assert run.status == "error" and "move" in run.message


def test_a_robot_that_never_gets_there_times_out_at_the_worlds_time_limit():
    world = corridor_world(time_limit=20.0)
    run = grid_run(world, Scripted([]))
    assert run.status == "timeout"
    assert 20.0 <= run.sim_time < 21.5


def test_result_dict_conforms_to_the_run_result_format():
    run = grid_run(corridor_world(), "dstar-lite")
    assert run.status == "arrived"
    d = run.to_dict()
    assert validate_result_dict(d) == []
    assert d["mode"] == "grid" and d["extras"]["steps"] == run.extras["steps"]
    assert set(d["planning_ms"]) == {"mean", "p50", "p95", "max"}
    assert isinstance(run, RunResult) and RunResult.from_dict(d) == run
    assert run.robot_radius == RobotGeometry.from_urdf().footprint_radius  # the default footprint is the URDF's


# --------------------------------------------------------------------------- planners on static worlds


@pytest.mark.parametrize("name", STATIC_WORLDS)
def test_astar_oracle_arrives_along_the_true_shortest_path(name):
    world = shipped(name)
    run = grid_run(world, "astar-oracle")
    assert run.status == "arrived", run.message
    assert_walk_is_legal(world, run)
    assert run.path_length == pytest.approx(true_optimum_m(world))


@pytest.mark.parametrize("name", STATIC_WORLDS)
def test_dstar_lite_arrives_on_static_worlds_within_the_pinned_length_bound(name):
    world = shipped(name)
    run = grid_run(world, "dstar-lite")
    assert run.status == "arrived", run.message
    assert_walk_is_legal(world, run)
    assert_length_bounded(world, run, "dstar-lite")
    assert run.min_clearance > 0


@pytest.mark.parametrize("name", STATIC_WORLDS)
def test_rna_arrives_on_static_worlds_within_the_pinned_length_bound(name):
    world = shipped(name)
    run = grid_run(world, "rna")
    assert run.status == "arrived", run.message
    assert_walk_is_legal(world, run)
    assert_length_bounded(world, run, "rna")


@pytest.mark.parametrize("name", UNTRAPPED_STATIC_WORLDS)
def test_rna_paper_arrives_where_there_is_no_trap(name):
    world = shipped(name)
    run = grid_run(world, "rna-paper")
    assert run.status == "arrived", run.message
    assert_walk_is_legal(world, run)
    assert_length_bounded(world, run, "rna-paper")


def test_rna_paper_is_caught_by_a_u_trap_larger_than_its_visual_domain_and_times_out():
    world = shipped("u_trap")
    run = grid_run(world, "rna-paper")
    assert run.status == "timeout", run.message
    assert run.sim_time >= world.effective_time_limit
    assert_walk_is_legal(world, run)


# --------------------------------------------------------------------------- enclosed goal


def enclosed_goal_world():
    # The goal (14.25, 7.25) sits in a closed 2 m × 2 m box of walls; the field is open around it.
    walls = [
        {"center": [14.25, 8.5], "size": [2.5, 0.5]},
        {"center": [14.25, 6.0], "size": [2.5, 0.5]},
        {"center": [13.25, 7.25], "size": [0.5, 2.0]},
        {"center": [15.25, 7.25], "size": [0.5, 2.0]},
    ]
    return world_from_dict({"size": [18.0, 12.0], "cell": 0.5, "start": [1.25, 1.25], "goal": [14.25, 7.25], "box": walls})


@pytest.mark.parametrize("planner", ["dstar-lite", "astar-oracle", "rna"])
def test_an_enclosed_goal_ends_unreachable(planner):
    world = enclosed_goal_world()
    assert math.isinf(true_optimum_m(world))
    run = grid_run(world, planner)
    assert run.status == "unreachable", (run.status, run.message)
    assert_walk_is_legal(world, run)


# --------------------------------------------------------------------------- dynamic worlds


DYNAMIC_PLANNERS = ["dstar-lite", "astar-oracle", "rna", "rna-paper"]


@pytest.mark.parametrize("planner", DYNAMIC_PLANNERS)
@pytest.mark.parametrize("name", DYNAMIC_WORLDS)
def test_every_planner_arrives_on_dynamic_worlds_never_overlapping_a_mover(name, planner):
    world = shipped(name)
    run = grid_run(world, planner)
    assert run.status != "collision", run.collisions
    assert run.status == "arrived", (run.status, run.message)
    assert run.extras["min_mover_distance"] >= 0.0
    assert_walk_is_legal(world, run)
    assert_length_bounded(world, run, planner)


BENCH_DYNAMIC = sorted(p.stem for p in (SHIPPED_WORLDS / "bench").glob("dynamic_*.toml"))


@pytest.mark.parametrize("planner", ["rna", "dstar-lite"])
@pytest.mark.parametrize("name", BENCH_DYNAMIC)
def test_escapes_of_several_cells_are_walked_cell_by_cell_and_the_bench_dynamic_worlds_arrive(name, planner):
    # An escape from a mover drives 0.5 m or 1 m straight (planning.prediction.escape): on a 0.5 m grid
    # that is a target two cells away, which the grid world refused as a jump (status error) on
    # dynamic_open_4 and dynamic_clutter_5 until it walked such lines one cell per step.
    world = load_world(SHIPPED_WORLDS / "bench" / f"{name}.toml")
    run = grid_run(world, planner)
    assert run.status == "arrived", (run.status, run.message)
    assert run.extras["min_mover_distance"] >= 0.0
    assert_walk_is_legal(world, run)
