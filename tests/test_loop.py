"""Closing the loop in physics: collision-free arrival on every shipped world, judged by PyBullet."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from oracles import shortest_length

from rna_bullet.episode import run
from rna_bullet.result import RunResult, validate_result_dict
from rna_bullet.world import load_world, shipped_worlds, static_occupancy

WORLDS = {p.stem: p for p in shipped_worlds()}


def optimal_grid_length(world) -> float:
    """Shortest start→goal length in metres on the true static grid (8-connected, √2 diagonals, no
    corner cutting): the independent oracle of tests/oracles.py, solved by scipy."""
    return shortest_length(static_occupancy(world), world.start_cell, world.goal_cell, world.robot.neighbourhood) * world.cell


_cache: dict = {}


def run_cached(name: str, planner: str, seed: int = 0) -> RunResult:
    key = (name, planner, seed)
    if key not in _cache:
        _cache[key] = run(load_world(WORLDS[name]), planner=planner, seed=seed)
    return _cache[key]


@pytest.mark.parametrize("planner", ["rna", "dstar-lite"])
@pytest.mark.parametrize("name", sorted(WORLDS))
def test_planner_arrives_without_contact_on_every_shipped_world(name, planner):
    res = run_cached(name, planner)
    assert res.status == "arrived", res.summary_line()
    assert res.collisions == ()
    assert res.min_clearance > 0
    optimum = optimal_grid_length(load_world(WORLDS[name]))
    assert res.path_length <= 1.3 * optimum, f"{res.path_length:.2f} m driven, grid optimum {optimum:.2f} m"


@pytest.mark.parametrize("name", sorted(n for n in WORLDS if "trap" not in load_world(WORLDS[n]).tags))
def test_rna_paper_arrives_on_every_world_without_a_trap(name):
    res = run_cached(name, "rna-paper")
    assert res.status == "arrived", res.summary_line()
    assert res.collisions == ()


@pytest.mark.parametrize("name", sorted(n for n in WORLDS if load_world(WORLDS[n]).movers))
def test_dynamic_worlds_make_collision_prediction_fire_and_still_arrive_untouched(name):
    res = run_cached(name, "rna")
    assert res.predicted_collisions >= 1, "no mover ever cut the robot's way: the world does not test avoidance"
    assert res.status == "arrived" and res.collisions == ()


def test_two_runs_with_one_seed_give_identical_trajectories():
    world = load_world(WORLDS["crossing"])
    a = run(world, planner="rna", seed=3)
    b = run(world, planner="rna", seed=3)
    assert a.trajectory == b.trajectory
    assert a.status == b.status and a.decisions == b.decisions


def test_run_result_json_has_every_field_of_the_format_with_the_right_types():
    res = run_cached("crossing", "rna")
    d = json.loads(res.to_json())
    assert validate_result_dict(d) == []
    spacing = np.diff([s[0] for s in d["trajectory"]])
    assert spacing.max() <= 0.05 + 1e-9
    assert d["trajectory"][0][0] == 0.0 and d["trajectory"][-1][0] == pytest.approx(d["sim_time"])
    driven = np.sum(np.hypot(*np.diff(np.array(d["trajectory"])[:, 1:3], axis=0).T))
    assert d["path_length"] == pytest.approx(driven)


def test_cli_run_prints_a_summary_writes_json_and_exits_0_on_arrival(tmp_path):
    out = tmp_path / "sub" / "r.json"
    res = subprocess.run(
        [sys.executable, "-m", "rna_bullet.cli", "run", str(WORLDS["open_field"]), "--out", str(out)],
        capture_output=True, text=True, check=False, timeout=300,
    )
    assert res.returncode == 0, res.stderr
    assert "arrived" in res.stdout and len(res.stdout.strip().splitlines()) == 1
    d = json.loads(out.read_text())
    assert validate_result_dict(d) == [] and d["status"] == "arrived"
    assert [p.name for p in out.parent.iterdir()] == ["r.json"]  # no temporary file left behind


def test_cli_run_refuses_an_unknown_planner_and_a_bad_world_with_exit_2(tmp_path):
    exe = [sys.executable, "-m", "rna_bullet.cli", "run"]
    res = subprocess.run(exe + [str(WORLDS["open_field"]), "--planner", "bug2"], capture_output=True, text=True, check=False)
    assert res.returncode == 2 and "rna, rna-paper, dstar-lite, astar-oracle" in res.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("size = [5.0, 5.0]\nstart = [1.0, 1.0]\n")
    res = subprocess.run(exe + [str(bad), "--out", str(tmp_path / "x.json")], capture_output=True, text=True, check=False)
    assert res.returncode == 2 and "goal: required" in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "x.json").exists()


def test_python_api_run_returns_the_result_object():
    import rna_bullet

    res = rna_bullet.run(load_world(WORLDS["open_field"]), planner="rna", seed=0, mode="physics")
    assert isinstance(res, RunResult) and res.status == "arrived"
    assert json.loads(res.to_json())["planner"] == "rna"
