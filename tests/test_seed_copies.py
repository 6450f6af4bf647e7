"""Seeds that drive the same trajectory are copies, not trials: the trajectory fingerprint, results.csv's
trajectory_id and summary.md's "distinct runs", on hand-made run results (no physics)."""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
from pathlib import Path

import pytest

from rna_bullet.bench import InlineExecutor, make_jobs, run_bench
from rna_bullet.result import RunResult, planning_stats, trajectory_id


def _trajectory(shift: float = 0.0, n: int = 40) -> tuple[tuple[float, float, float, float], ...]:
    return tuple((0.05 * k, 0.75 + 0.02 * k + (shift if k == n // 2 else 0.0), 1.25, 0.0) for k in range(n))


def _result(world: str, seed: int, trajectory, planner: str = "rna") -> RunResult:
    return RunResult(world=world, world_file=f"{world}.toml", planner=planner, seed=seed, status="arrived",
                     sim_time=trajectory[-1][0], wall_time=0.1, decisions=3, path_length=0.78, min_clearance=0.3,
                     robot_radius=0.17, collisions=(), planning_ms=planning_stats([1.0]), predicted_collisions=0,
                     trajectory=tuple(trajectory))


def test_the_fingerprint_is_equal_for_equal_trajectories_and_differs_for_one_changed_sample():
    a = _result("w", 0, _trajectory())
    assert trajectory_id(a) == trajectory_id(_result("w", 3, _trajectory()))  # another seed, the same samples
    assert trajectory_id(a) == trajectory_id(RunResult.from_dict(a.to_dict()))  # through JSON and back
    as_ints = tuple((t, x, int(y) if y == int(y) else y, int(yaw)) for t, x, y, yaw in a.trajectory)
    assert trajectory_id(a) == trajectory_id(dataclasses.replace(a, trajectory=as_ints))  # equal values, other types
    assert trajectory_id(a) != trajectory_id(_result("w", 0, _trajectory(shift=1e-9)))  # one sample, 1 nm off
    assert trajectory_id(a) != trajectory_id(_result("w", 0, _trajectory(n=41)[:40] + ((2.0, 0.75, 1.25, 0.0),)))
    assert trajectory_id(a) != trajectory_id(_result("w", 0, _trajectory(n=41)))  # one sample more


def _world(path: Path, name: str, tag: str, sensor: str) -> Path:
    path.write_text(f'name = "{name}"\ntags = ["{tag}"]\nsize = [5.0, 4.0]\nstart = [0.75, 1.25]\ngoal = [4.25, 2.75]\n'
                    f'[[box]]\ncenter = [2.5, 1.75]\nsize = [0.5, 1.5]\n[sensor]\n{sensor}\n')
    return path


# Two noisy worlds of one category, three seeds each (some seeds drove the same trajectory), and a noise-free
# world of another category, which the bench runs once: by planner, world and seed, the trajectory driven.
DRIVEN = {
    ("rna", "a", 0): _trajectory(), ("rna", "a", 1): _trajectory(), ("rna", "a", 2): _trajectory(0.01),
    ("rna", "b", 0): _trajectory(0.02), ("rna", "b", 1): _trajectory(0.02), ("rna", "b", 2): _trajectory(0.02),
    ("rna", "exact", 0): _trajectory(0.03),
    ("dstar-lite", "a", 0): _trajectory(0.04), ("dstar-lite", "a", 1): _trajectory(0.05), ("dstar-lite", "a", 2): _trajectory(0.06),
    ("dstar-lite", "b", 0): _trajectory(0.07), ("dstar-lite", "b", 1): _trajectory(0.08), ("dstar-lite", "b", 2): _trajectory(0.07),
    ("dstar-lite", "exact", 0): _trajectory(0.03),
}


@pytest.fixture(scope="module")
def hand_made_bench(tmp_path_factory):
    """The bench of DRIVEN, its jobs answered by hand-made results: (results.csv's rows, summary.md, stderr)."""
    tmp_path = tmp_path_factory.mktemp("copies")
    paths = [_world(tmp_path / "a.toml", "a", "noisy", "range_sigma = 0.02\ndropout = 0.05"),
             _world(tmp_path / "b.toml", "b", "noisy", "range_sigma = 0.02"),
             _world(tmp_path / "exact.toml", "exact", "fixed", "range_sigma = 0.0")]
    jobs, worlds = make_jobs(paths, ["rna", "dstar-lite"], 3, "physics")
    assert sorted((j.planner, j.world, j.seed) for j in jobs) == sorted(DRIVEN)  # the noise-free world: seed 0 only

    def job_fn(job):
        return _result(job.world, job.seed, DRIVEN[(job.planner, job.world, job.seed)], job.planner).to_dict()

    out, err = tmp_path / "out", io.StringIO()
    with contextlib.redirect_stderr(err):
        run_bench(jobs, worlds, out, InlineExecutor(), job_fn=job_fn)
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return rows, (out / "summary.md").read_text(), err.getvalue()


def _distinct(planner: str, worlds) -> str:
    """Independently of the fingerprint: distinct trajectories (as tuples) per world, summed, over the runs."""
    per_world = [{traj for (p, w, _), traj in DRIVEN.items() if (p, w) == (planner, world)} for world in worlds]
    runs = sum(1 for (p, w, _) in DRIVEN if p == planner and w in worlds)
    return f"{sum(len(s) for s in per_world)}/{runs}"


def test_the_summary_counts_the_distinct_runs_per_planner_and_category_a_world_that_ran_once_as_one(hand_made_bench):
    _, md, _ = hand_made_bench
    header = next(ln for ln in md.splitlines() if ln.startswith("| planner | category |"))
    cols = [c.strip() for c in header.strip("|").split("|")]
    table = {}
    for ln in md.splitlines():
        cells = [c.strip() for c in ln.strip("|").split("|")]
        if len(cells) == len(cols) and cells[0] in ("rna", "dstar-lite"):
            table[(cells[0], cells[1])] = dict(zip(cols, cells))
    for planner in ("rna", "dstar-lite"):
        assert table[(planner, "noisy")]["distinct runs"] == _distinct(planner, ("a", "b"))
        assert table[(planner, "fixed")]["distinct runs"] == _distinct(planner, ("exact",)) == "1/1"
    assert table[("rna", "noisy")]["distinct runs"] != "6/6"  # the hand-made bench has copies to find
    assert "copies, not trials" in md.split(header)[1]  # the sentence under the table


def test_results_csv_has_one_trajectory_id_per_trajectory(hand_made_bench):
    rows, _, _ = hand_made_bench
    assert len(rows) == len(DRIVEN)
    by_run = {(r["planner"], r["world"], int(r["seed"])): r["trajectory_id"] for r in rows}
    for run, other in [(x, y) for x in DRIVEN for y in DRIVEN]:
        assert (by_run[run] == by_run[other]) == (DRIVEN[run] == DRIVEN[other]), (run, other)


def test_the_bench_says_at_the_end_how_many_seeded_runs_were_copies(hand_made_bench):
    _, _, err = hand_made_bench
    seeded = [run for run in DRIVEN if run[1] != "exact"]  # the noise-free world ran once: not a seeded run
    distinct = sum(len({DRIVEN[r] for r in seeded if r[:2] == key}) for key in {r[:2] for r in seeded})
    notes = [ln for ln in err.splitlines() if ln.startswith("note:") and "copies" in ln]
    assert notes == [(f"note: {len(seeded) - distinct} of {len(seeded)} seeded runs drove the same trajectory as another "
                      "seed of their world (copies, not trials); see summary.md 'distinct runs'")]


def test_when_every_seed_drove_its_own_trajectory_there_is_no_note_and_every_run_is_distinct(tmp_path, capsys):
    path = _world(tmp_path / "a.toml", "a", "noisy", "range_sigma = 0.02")
    jobs, worlds = make_jobs([path], ["rna"], 3, "physics")
    report = run_bench(jobs, worlds, tmp_path / "out", InlineExecutor(),
                       job_fn=lambda job: _result(job.world, job.seed, _trajectory(0.01 * job.seed)).to_dict())
    assert len(report.results) == 3 and "copies" not in capsys.readouterr().err
    assert "| 3/3 |" in report.summary_md.read_text()
