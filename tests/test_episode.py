"""The one episode loop: the planner registry, both backends behind it, observers, imports."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rna_bullet
from rna_bullet.episode import Episode, RunConfig, run
from rna_bullet.planning import make_planner, planner_names, planner_spec, register_planner
from rna_bullet.planning.base import Decision
from rna_bullet.world import static_occupancy, world_from_dict


def small(**extra):
    d = {"size": [4.0, 3.0], "start": [0.75, 1.25], "goal": [3.25, 1.25], "time_limit": 20.0,
         "box": [{"center": [2.0, 0.5], "size": [0.5, 0.5]}]}
    d.update(extra)
    return world_from_dict(d)


class Eastward:
    """Steps east while it can (a registered planner of one's own); records what it was given."""

    name = "eastward"

    def __init__(self, config, true_static):
        self.config, self.true_static, self.calls = config, true_static, 0

    def decide(self, memory, robot_cell, goal_cell, movers, t, heading=None, position=None):
        self.calls += 1
        nxt = (robot_cell[0] + 1, robot_cell[1])
        return Decision("move", nxt, path=(robot_cell, nxt))


@pytest.fixture()
def registered():
    made = []

    def factory(config, true_static):
        made.append(Eastward(config, true_static))
        return made[-1]

    register_planner("eastward", factory, replace=True)
    register_planner("eastward-oracle", factory, needs_true_map=True, replace=True)
    yield made


@pytest.mark.parametrize("mode", ["physics", "grid"])
def test_a_registered_planner_runs_by_name_in_both_modes(registered, mode):
    world = small()
    result = run(world, "eastward", mode=mode)
    assert result.status == "arrived" and result.planner == "eastward"
    assert registered[-1].calls == result.decisions >= 5  # five cells east
    assert registered[-1].true_static is None  # no privilege unless registered with it
    assert "eastward" in planner_names()


def test_only_a_planner_registered_as_needing_it_is_handed_the_true_map(registered):
    world = small()
    run(world, "eastward-oracle", mode="grid")
    assert np.array_equal(registered[-1].true_static, static_occupancy(world))
    assert planner_spec("astar-oracle").needs_true_map and not planner_spec("rna").needs_true_map


def test_names_are_checked_when_registered_and_when_used():
    with pytest.raises(ValueError, match="registered already"):
        register_planner("rna", lambda c, t: None)
    with pytest.raises(TypeError, match="callable"):
        register_planner("x-not-callable", 3)
    for mode in ("physics", "grid"):  # the same error in both modes, before anything runs
        with pytest.raises(ValueError, match="unknown planner 'nope'; known planners: rna, rna-paper"):
            run(small(), "nope", mode=mode)
    with pytest.raises(ValueError, match="unknown planner"):
        make_planner("nope", None)


class Recorder:
    def __init__(self):
        self.views, self.ended = [], None

    def on_tick(self, view):
        self.views.append(view)

    def on_end(self, view, result):
        self.ended = (view, result)


@pytest.mark.parametrize("mode", ["physics", "grid"])
def test_observers_see_a_read_only_view_in_both_modes_and_do_not_change_the_run(mode):
    world = small()
    obs = Recorder()
    watched = run(world, "rna", mode=mode, observers=[obs])
    assert watched.trajectory == run(world, "rna", mode=mode).trajectory
    assert obs.views and obs.ended[1] is watched and obs.ended[0].status == "arrived"
    view = obs.views[-1]
    assert view.mode == mode and view.world is world and not hasattr(view, "sim")
    assert (view.scene is None) == (mode == "grid")  # physics: the backend's camera
    assert view.memory.shape == world.grid.shape and view.robot_radius == watched.robot_radius


def test_tick_by_tick_is_run_and_the_result_waits_for_the_end():
    ep = Episode(small(), "rna", backend="grid")
    ep.reset(0)
    with pytest.raises(RuntimeError, match="not ended"):
        ep.result()
    ticks = 0
    while ep.tick() is None:
        ticks += 1
    assert ep.result().trajectory == run(small(), "rna", mode="grid").trajectory
    assert ticks + 1 == ep.result().decisions  # the grid world: one decision per tick


def test_the_grid_world_ends_unreachable_after_the_same_patience_as_physics():
    walls = [{"center": [3.25, 2.25], "size": [1.5, 0.5]}, {"center": [3.25, 0.25], "size": [1.5, 0.5]},
             {"center": [2.75, 1.25], "size": [0.5, 1.5]}]  # the goal cell (3, 2) boxed in, the field's wall behind it
    world = small(box=walls, goal=[3.25, 1.25], size=[3.5, 2.5])
    at_once = run(world, "dstar-lite", mode="grid", config=RunConfig(unreachable_patience=0.0))
    patient = run(world, "dstar-lite", mode="grid", config=RunConfig(unreachable_patience=3.0))
    assert at_once.status == patient.status == "unreachable"
    # the robot held its cell for 3 s (three holds of one straight step, 1 s each) where it would have stopped
    assert patient.sim_time == pytest.approx(at_once.sim_time + 3.0)
    held = [s for s in patient.trajectory if s[0] >= at_once.sim_time]
    assert len(held) > 60 and {tuple(s[1:3]) for s in held} == {tuple(at_once.trajectory[-1][1:3])}


def test_grid_clearance_is_to_the_true_shapes_as_in_physics():
    # a cylinder of radius 0.1 in the middle of cell (3, 3): the robot passes two cells below it
    world = world_from_dict({"size": [4.0, 4.0], "start": [0.25, 0.75], "goal": [3.75, 0.75], "walls": False,
                             "cylinder": [{"center": [1.75, 1.75], "radius": 0.1}]})
    result = run(world, "astar-oracle", mode="grid")
    assert result.status == "arrived"
    assert result.min_clearance == pytest.approx(1.0 - 0.1 - result.robot_radius)  # centre line y = 0.75, cylinder at 1.75


def test_loading_and_running_a_world_in_the_grid_never_imports_pybullet():
    code = ("import sys, rna_bullet; w = rna_bullet.load_world('worlds/open_field.toml'); "
            "rna_bullet.run(w, mode='grid', config=rna_bullet.RunConfig(max_decisions=3)); print('pybullet' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_pybullet_is_imported_only_under_sim():
    """Every import statement of the package's modules (their syntax trees, nested and lazy imports included)."""
    package = Path(rna_bullet.__file__).resolve().parent
    importers = set()
    for path in package.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
            if any(n == "pybullet" or n.startswith(("pybullet.", "pybullet_")) for n in names):
                importers.add(path.relative_to(package).as_posix())
    assert importers and all(f.startswith("sim/") for f in importers), sorted(importers)


def test_the_neutral_constants_match_pybullet():
    import pybullet as p

    from rna_bullet.constants import MAX_RAYS

    assert p.MAX_RAY_INTERSECTION_BATCH_SIZE == MAX_RAYS


def test_the_package_exports_the_registry():
    assert rna_bullet.register_planner is register_planner and "rna" in rna_bullet.planner_names()


def test_dwa_drives_through_the_episode_loop_in_physics_and_is_refused_in_the_grid_world():
    world = small(goal=[3.25, 0.75])  # past the box's side
    result = run(world, "dwa")
    assert result.status == "arrived" and not result.collisions
    assert {"recoveries", "global_plans"} <= set(result.extras) and result.extras["global_plans"] >= 1
    assert result.decisions > 20  # a command every 1/20 s
    with pytest.raises(ValueError, match="runs in physics, not in the grid world"):
        run(world, "dwa", mode="grid")
    assert planner_spec("dwa").modes == ("physics",)


def test_a_controller_that_asks_to_clear_the_map_gets_an_empty_memory(registered):
    from types import SimpleNamespace

    class Clearing:
        def __init__(self, config, true_static):
            self.seen, self.n = [], 0

        def command(self, pose, velocity, memory, movers, goal_xy, t):
            self.seen.append(int((memory != 0).sum()))
            self.n += 1
            return SimpleNamespace(v=0.0, omega=0.0, status="move", clear_map=self.n == 31)  # at t = 0.5 s

    made = []
    register_planner("clearing", lambda c, t: made.append(Clearing(c, t)) or made[-1], drives=True, replace=True)
    result = run(small(), "clearing", config=RunConfig(time_limit=1.0))
    seen = made[-1].seen
    assert result.status == "timeout" and seen[30] > 0  # the map it saw when it asked (call k at t = k / 60 s)
    assert max(seen[31:36]) == 0  # cleared, until the next scan (10 Hz: at t = 0.6 s, call 36)
    assert seen[36] > 0
