"""The BARN challenge's protocol: its metric on hand-made runs, the reference length from path_N.npy, and the
importer's --robot / --path / [barn] reference_length."""

from __future__ import annotations

import itertools
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from rna_bullet import barn
from rna_bullet.cli import main
from rna_bullet.importers import import_map
from rna_bullet.robot_model import MODELS, load_model
from rna_bullet.world import WorldError, dump_world, load_world, static_occupancy, world_from_dict

BENCH = Path(__file__).resolve().parents[2] / "shared" / "benchmarks"
needs_bench = pytest.mark.needs_data(BENCH / "barn")


def challenge_length(cells, start=(-2.25, 3.0), goal=(-2.25, 13.0)) -> float:
    """The challenge's run.py, written out: path cell (x, y) → (0.15·x − 0.075 − 4.5, 0.15·y + 0.075 + 5), the
    start inserted before and the goal after, the sum of the segment lengths."""
    pts = [start] + [(0.15 * x - 0.075 - 4.5, 0.15 * y + 0.075 + 5) for x, y in cells] + [goal]
    return sum(math.dist(a, b) for a, b in itertools.pairwise(pts))


# --------------------------------------------------------------------------- the metric


def test_a_run_faster_than_twice_the_optimal_time_scores_one_half():
    length = 12.0  # OT = 6 s
    assert barn.score(True, 7.5, length) == 0.5  # clipped up to 2·OT = 12 s
    assert barn.score(True, 12.0, length) == 0.5


def test_a_run_slower_than_eight_times_the_optimal_time_scores_one_eighth():
    length = 12.0
    assert barn.score(True, 60.0, length) == 0.125  # clipped down to 8·OT = 48 s
    assert barn.score(True, 99.0, length) == 0.125


def test_a_run_between_the_clips_scores_the_optimal_time_over_its_own():
    assert barn.score(True, 20.0, 12.0) == pytest.approx(6.0 / 20.0)


def test_a_failed_run_scores_zero():
    assert barn.score(False, 7.5, 12.0) == 0.0


def straight_run(speed: float, wait: float = 0.0, dt: float = 0.05, until: float = 200.0, start=(-2.25, 3.0), goal=(-2.25, 13.0)):
    """Trajectory samples (t, x, y, yaw) of a robot that stands ``wait`` seconds, then drives straight to the goal."""
    out, t = [], 0.0
    total = math.dist(start, goal)
    while t <= until:
        s = min(max(t - wait, 0.0) * speed, total)
        out.append((round(t, 6), start[0], start[1] + s, 90.0))
        if s >= total:
            break
        t += dt
    return out


@pytest.mark.parametrize("speed,status,expected_t", [
    (2.0, "succeeded", (10.0 - 0.1 - 1.0) / 2.0),  # clock from 0.1 m out of the start to 1 m from the goal
    (0.5, "succeeded", 8.9 / 0.5),
    (0.1, "succeeded", 8.9 / 0.1),
    (0.05, "timeout", 100.0),
])
def test_judging_a_trajectory_times_it_from_leaving_the_start_to_the_goal_radius(speed, status, expected_t):
    length = 10.0  # OT = 5 s: 2·OT = 10 s, 8·OT = 40 s
    outcome = barn.judge(straight_run(speed, wait=3.0), barn.GOAL, length)
    assert outcome.status == status
    assert outcome.time == pytest.approx(expected_t, abs=1e-6)
    ot = length / 2.0
    expected_score = ot / min(max(expected_t, 2 * ot), 8 * ot) if status == "succeeded" else 0.0
    assert outcome.score == pytest.approx(expected_score)
    assert outcome.success == (status == "succeeded")


def test_judging_fails_a_run_that_touched_anything_or_ended_short_of_the_goal():
    run = straight_run(2.0)
    assert barn.judge(run, barn.GOAL, 10.0, collided=True).status == "collided"
    assert barn.judge(run, barn.GOAL, 10.0, collided=True).score == 0.0
    short = [s for s in run if s[2] < 11.0]  # stopped 2 m before the goal
    assert barn.judge(short, barn.GOAL, 10.0).status == "failed"
    assert barn.judge(straight_run(2.0, wait=500.0, until=120.0), barn.GOAL, 10.0).status == "timeout"  # never moved


def test_a_goal_passed_between_two_samples_is_reached():
    # samples 5 m apart on a line passing 0.6 m beside the goal: no sample lies within 1 m of it, the segment does
    run = [(0.0, -2.85, 3.0), (1.0, -2.85, 10.5), (2.0, -2.85, 15.5)]
    assert all(math.dist(s[1:], barn.GOAL) > 1.0 for s in run)
    outcome = barn.judge(run, barn.GOAL, 10.0)
    assert outcome.status == "succeeded"
    entry = 13.0 - math.sqrt(1.0 - 0.6**2)  # where the line enters the 1 m circle
    assert outcome.time == pytest.approx(1.0 + (entry - 10.5) / 5.0 - 0.1 / 7.5)


def test_the_reference_length_adds_start_and_goal_to_the_converted_path():
    cells = [(15, 0), (15, 0), (14, 1), (14, 29)]
    assert barn.reference_length(cells) == pytest.approx(challenge_length(cells))


# --------------------------------------------------------------------------- world files


def test_the_barn_table_loads_round_trips_and_is_checked(tmp_path):
    base = {"size": [4.5, 14.1], "cell": 0.15, "start": [2.25, 3.0], "goal": [2.25, 13.0]}
    w = world_from_dict({**base, "barn": {"reference_length": 12.5}})
    assert w.barn.reference_length == 12.5
    assert world_from_dict(tomllib.loads(dump_world(w))).barn == w.barn
    assert world_from_dict(base).barn is None and "[barn]" not in dump_world(world_from_dict(base))
    for bad, message in (({"reference_length": -1.0}, "barn.reference_length: must be positive"),
                         ({}, "barn.reference_length: required field is missing"),
                         ({"reference_length": 1.0, "ot": 2}, "barn.ot: unknown field"),
                         (3, "barn: must be a table")):
        with pytest.raises(WorldError, match=message):
            world_from_dict({**base, "barn": bad}, file="w.toml")


# --------------------------------------------------------------------------- the importer


@needs_bench
def test_importing_a_barn_grid_for_the_jackal_writes_its_robot_start_goal_and_reference_length(tmp_path):
    grid = BENCH / "barn" / "grid_files" / "grid_7.npy"
    out = tmp_path / "barn_7.toml"
    assert main(["import", str(grid), "--robot", "jackal", "--speed", "2", "-o", str(out), "--quiet"]) == 0
    w = load_world(out)
    assert (w.robot.model, w.robot.speed) == ("jackal", 2.0)
    assert w.robot_model.outline.kind == "rectangle"
    assert (w.start, w.goal) == ((2.25, 3.0), (2.25, 13.0))  # BARN's (−2.25, 3) and (−2.25, 13), shifted by (4.5, 0)
    cells = np.load(BENCH / "barn" / "path_files" / "path_7.npy").tolist()
    assert w.barn.reference_length == pytest.approx(challenge_length(cells), abs=1e-6)


@needs_bench
def test_an_explicit_reference_path_is_used_and_its_errors_name_it(tmp_path):
    grid = BENCH / "barn" / "grid_files" / "grid_7.npy"
    other = BENCH / "barn" / "path_files" / "path_8.npy"
    w = import_map(grid, reference=other).world
    assert w.barn.reference_length == pytest.approx(challenge_length(np.load(other).tolist()), abs=1e-6)
    bad = tmp_path / "path_x.npy"
    np.save(bad, np.zeros((5, 3), dtype=np.int64))
    with pytest.raises(WorldError, match=rf"^{bad}: shape: a BARN reference path is \(N, 2\) cells"):
        import_map(grid, reference=bad)
    np.save(bad, np.array([[0, 0], [40, 3]]))
    with pytest.raises(WorldError, match=rf"^{bad}: values: "):
        import_map(grid, reference=bad)
    with pytest.raises(WorldError, match=r"--path: the reference path is for BARN's own start and goal"):
        import_map(grid, reference=other, start=(-2.0, 3.0))


@needs_bench
def test_a_grid_without_path_files_beside_it_gets_no_reference_and_other_maps_refuse_one(tmp_path):
    lone = tmp_path / "grid_7.npy"
    lone.write_bytes((BENCH / "barn" / "grid_files" / "grid_7.npy").read_bytes())
    assert import_map(lone).world.barn is None
    assert import_map(BENCH / "barn" / "grid_files" / "grid_7.npy", start=(-2.0, 3.0), goal=(-2.0, 12.0)).world.barn is None
    ros = BENCH / "ros_maps" / "turtlebot3" / "map.yaml"
    with pytest.raises(WorldError, match=r"--path: only BARN grids take a reference path"):
        import_map(ros, start=(-2.0, -0.5), goal=(1.8, 0.5), reference=lone)


@needs_bench
def test_the_robot_option_is_checked_in_one_line(tmp_path):
    grid = BENCH / "barn" / "grid_files" / "grid_7.npy"
    with pytest.raises(WorldError, match=rf"^{grid}: --robot: no such URDF file"):
        import_map(grid, robot="nowhere.urdf")
    with pytest.raises(WorldError, match=rf"^{grid}: --speed: 2.5 m/s lies outside the limits"):
        import_map(grid, robot="jackal", speed=2.5)
    with pytest.raises(WorldError, match=r"--speed: 1.5 m/s exceeds the robot model's maximum of 1 m/s"):
        slow = tmp_path / "slow.urdf"
        slow.write_text(MODELS["jackal"].read_text().replace('velocity="20.408163265306122"', 'velocity="10.204081632653061"'))
        import_map(grid, robot=str(slow), speed=1.5)


@needs_bench
def test_the_importer_accepts_a_barn_world_for_the_jackal_exactly_when_its_inscribed_disc_connects_start_and_goal():
    """The importer checks start and goal on the grid inflated by the Jackal's inscribed radius + margin (the
    planners' inflation for a rectangle, footprint.py); the independent oracle (tests/oracles.py) agrees.
    A wide margin makes both answers occur."""
    from oracles import inflate_disc, shortest_length

    margin = 0.17  # 0.385 m in all: as the circumscribed radius + 0.05 m
    reach = load_model("jackal").inscribed_radius + margin
    grids = sorted((BENCH / "barn" / "grid_files").glob("grid_*.npy"), key=lambda p: int(p.stem.split("_")[1]))[::10]
    answers = []
    for g in grids:
        plain = import_map(g, margin=0.0).world  # the geometry alone
        walled = np.pad(static_occupancy(plain), 1, constant_values=True)
        blocked = inflate_disc(walled, reach, plain.cell)[1:-1, 1:-1]
        connected = math.isfinite(shortest_length(blocked, plain.start_cell, plain.goal_cell))
        try:
            import_map(g, robot="jackal", margin=margin)
            accepted = True
        except WorldError as exc:
            assert "\n" not in str(exc) and g.name in str(exc)
            accepted = False
        assert accepted == connected, g.stem
        answers.append(accepted)
    assert any(answers) and not all(answers)


# --------------------------------------------------------------------------- bench --protocol barn


def _empty_barn_world(tmp_path) -> Path:
    """An obstacle-free BARN grid with its reference path (straight up the middle column), imported for the Jackal at 2 m/s."""
    (tmp_path / "grid_files").mkdir()
    (tmp_path / "path_files").mkdir()
    np.save(tmp_path / "grid_files" / "grid_0.npy", np.zeros((30, 30), dtype=np.int64))
    np.save(tmp_path / "path_files" / "path_0.npy", np.array([[15, c] for c in range(30)], dtype=np.int64))
    out = tmp_path / "worlds" / "barn_0.toml"
    out.parent.mkdir()
    assert main(["import", str(tmp_path / "grid_files" / "grid_0.npy"), "--robot", "jackal", "--speed", "2", "-o", str(out), "--quiet"]) == 0
    return out


def _challenge_verdict(trajectory, goal, length):
    """The challenge's timing, written out independently: the trajectory resampled every millisecond (straight
    lines between its samples), the clock from the first point 0.1 m off the first sample to the first point
    within 1 m of the goal; the score success · OT / clip(T, 2·OT, 8·OT) with OT = length / 2."""
    traj = np.asarray([s[:3] for s in trajectory], dtype=float)
    t = np.arange(traj[0, 0], traj[-1, 0], 1e-3)
    x, y = np.interp(t, traj[:, 0], traj[:, 1]), np.interp(t, traj[:, 0], traj[:, 2])
    start = t[np.argmax(np.hypot(x - traj[0, 1], y - traj[0, 2]) >= 0.1)]
    inside = np.hypot(x - goal[0], y - goal[1]) <= 1.0
    end = t[np.argmax(inside)] if inside.any() else traj[-1, 0]
    ot = length / 2.0
    T = end - start
    return T, ot / min(max(T, 2 * ot), 8 * ot)


def test_the_barn_protocol_ends_a_run_within_1_m_of_the_goal_and_scores_it_as_the_challenge_does(tmp_path):
    import csv

    from rna_bullet.bench import bench_command

    world_file = _empty_barn_world(tmp_path)
    world = load_world(world_file)
    report = bench_command([str(world_file)], planners="rna", protocol="barn", workers=0, out=str(tmp_path / "out"), progress=False)
    (run_file,) = (tmp_path / "out" / "runs").glob("*.json")
    assert run_file.name.endswith("__barn.json")
    result = report.results[0]
    assert result.status == "arrived" and not result.collisions
    last = result.trajectory[-1]
    assert 0.9 < math.dist(last[1:3], world.goal) <= 1.0  # it stopped at the goal radius, not at the goal cell
    (row,) = list(csv.DictReader((tmp_path / "out" / "results.csv").open()))
    T, score = _challenge_verdict(result.trajectory, world.goal, world.barn.reference_length)
    assert row["barn_status"] == "succeeded"
    assert float(row["barn_time"]) == pytest.approx(T, abs=2e-3)
    assert float(row["barn_ot"]) == pytest.approx(world.barn.reference_length / 2, abs=1e-4)
    assert float(row["barn_score"]) == pytest.approx(score, abs=1e-4)
    assert 0.4 < score <= 0.5  # an empty field at 2 m/s: close to the best score
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "## BARN challenge" in summary and "under the BARN challenge protocol" in summary
    assert f"| rna | 1 | 1 | 0 | 0 | 0 | 0 | 100.0 | {float(row['barn_score']):.3f} |" in summary


def test_a_barn_verdict_counts_a_contact_and_a_run_out_of_time(tmp_path):
    from rna_bullet.bench.report import barn_verdict
    from rna_bullet.result import RunResult

    world = load_world(_empty_barn_world(tmp_path))
    base = {"world": world.name, "world_file": str(world.source), "planner": "rna", "seed": 0, "wall_time": 1.0, "decisions": 3,
            "path_length": 1.0, "min_clearance": 0.1, "robot_radius": 0.333, "planning_ms": {}, "predicted_collisions": 0, "mode": "physics"}
    gx, gy = world.goal
    arrived = [(0.0, gx, gy - 10.0, 90.0), (20.0, gx, gy - 0.5, 90.0)]
    contact = ({"t": 10.0, "body": "cylinder[3]", "position": [gx, gy - 5.0]},)
    touched = RunResult(status="collision", sim_time=10.0, collisions=contact, trajectory=tuple(arrived[:1]) + ((10.0, gx, gy - 5.0, 90.0),), **base)
    assert barn_verdict(touched, world).status == "collided" and barn_verdict(touched, world).score == 0.0
    slow = [(0.0, gx, gy - 10.0, 90.0), (0.5, gx, gy - 9.8, 90.0), (110.0, gx, gy - 2.0, 90.0)]
    late = RunResult(status="timeout", sim_time=110.0, collisions=(), trajectory=tuple(slow), **base)
    assert barn_verdict(late, world).status == "timeout"
    ok = RunResult(status="arrived", sim_time=20.0, collisions=(), trajectory=tuple(arrived), **base)
    assert barn_verdict(ok, world).status == "succeeded"


def test_summary_md_reports_the_challenge_score_next_to_success_collision_and_timeout_counts(tmp_path):
    """Hand-made runs of one planner on a BARN world: one success, one contact, one run out of the challenge's
    100 s and one that arrived only after them; summary.md counts each verdict, gives the mean of the scores an
    independent computation finds (0 for each failure) and lists the three failures with their kinds."""
    from rna_bullet.bench.report import rows_for, summary_markdown
    from rna_bullet.result import RunResult

    world = load_world(_empty_barn_world(tmp_path))
    base = {"world": world.name, "world_file": str(world.source), "planner": "rna", "wall_time": 1.0, "decisions": 3,
            "path_length": 1.0, "min_clearance": 0.1, "robot_radius": 0.333, "planning_ms": {}, "predicted_collisions": 0, "mode": "physics"}
    gx, gy = world.goal
    fast = ((0.0, gx, gy - 10.0, 90.0), (20.0, gx, gy - 0.5, 90.0))
    touched = ((0.0, gx, gy - 10.0, 90.0), (10.0, gx, gy - 5.0, 90.0))
    slow = ((0.0, gx, gy - 10.0, 90.0), (0.5, gx, gy - 9.8, 90.0), (110.0, gx, gy - 2.0, 90.0))
    late = ((0.0, gx, gy - 10.0, 90.0), (0.5, gx, gy - 9.8, 90.0), (108.0, gx, gy - 0.95, 90.0))  # within 1 m after 107 s
    contact = ({"t": 10.0, "body": "cylinder[3]", "position": [gx, gy - 5.0]},)
    results = [RunResult(status="arrived", sim_time=20.0, collisions=(), trajectory=fast, seed=0, **base),
               RunResult(status="collision", sim_time=10.0, collisions=contact, trajectory=touched, seed=1, message="hit cylinder[3]", **base),
               RunResult(status="timeout", sim_time=110.0, collisions=(), trajectory=slow, seed=2, **base),
               RunResult(status="arrived", sim_time=108.0, collisions=(), trajectory=late, seed=3, **base)]
    rows = rows_for(results, {world.name: world}, protocol="barn")
    assert [r["barn_status"] for r in rows] == ["succeeded", "collided", "timeout", "timeout"]
    _, score = _challenge_verdict(fast, world.goal, world.barn.reference_length)
    summary = summary_markdown(rows, ["rna"], protocol="barn")
    assert f"| rna | 4 | 1 | 1 | 2 | 0 | 0 | 25.0 | {score / 4:.3f} |" in summary
    assert "- rna on barn_0 (seed 1): collided (run: collision - hit cylinder[3])" in summary
    assert "- rna on barn_0 (seed 2): timeout (run: timeout)" in summary
    assert "- rna on barn_0 (seed 3): timeout (run: arrived)" in summary


def test_the_barn_protocol_refuses_worlds_without_a_barn_table_and_the_grid_world_in_one_line(tmp_path, capsys):
    world_file = _empty_barn_world(tmp_path)
    out = str(tmp_path / "out")
    assert main(["bench", "crossing", "--protocol", "barn", "--out", out, "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--protocol barn: the world has no [barn] reference_length" in err
    assert main(["bench", str(world_file), "--protocol", "barn", "--mode", "grid", "--out", out, "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--protocol barn needs --mode physics" in err
    assert not (tmp_path / "out" / "runs").exists() or not any((tmp_path / "out" / "runs").iterdir())


# --------------------------------------------------------------------------- the Jackal at a gap, in physics


def _gap_world(width: float):
    """A wall across a 3 x 4 m field (y 2.0 to 2.2) with a gap of ``width`` centred at x = 1.5; the Jackal below it,
    the goal above; 4 cm cells and no safety margin, so a gap 0.05 m wider than the Jackal is a gap for its planners."""
    left, right = 1.5 - width / 2, 1.5 + width / 2
    return world_from_dict({
        "size": [3.0, 4.0], "cell": 0.04, "start": [1.5, 0.6], "goal": [1.5, 3.4], "start_yaw": 90.0,
        "robot": {"model": "jackal", "speed": 1.0, "safety_margin": 0.0, "visual_range": 15},
        "box": [{"center": [left / 2, 2.1], "size": [left, 0.2]}, {"center": [(right + 3.0) / 2, 2.1], "size": [3.0 - right, 0.2]}],
    }, file="gap")


def test_the_jackal_drives_through_a_gap_five_centimetres_wider_than_itself_and_refuses_one_narrower():
    from rna_bullet.episode import run

    width = load_model("jackal").outline.width
    through = run(_gap_world(width + 0.05), "rna", 0)
    assert through.status == "arrived" and not through.collisions
    assert 0.0 < through.min_clearance <= 0.025 + 1e-3  # its footprint passed within 2.5 cm of both sides of the gap
    refused = run(_gap_world(width - 0.05), "rna", 0)
    assert refused.status == "unreachable" and not refused.collisions  # it found the gap too narrow and touched nothing
    assert max(s[2] for s in refused.trajectory) < 2.0 - 0.254  # its front never entered the gap
