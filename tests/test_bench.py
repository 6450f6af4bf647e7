"""The benchmark (rna_bullet/bench.py, `rna-bullet bench`): outputs, resume, crashes, Dask, the suite."""

from __future__ import annotations

import csv
import itertools
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from rna_bullet import bench
from rna_bullet.cli import main
from rna_bullet.io import file_component
from rna_bullet.record import summary
from rna_bullet.result import STATUSES, validate_result_dict
from rna_bullet.world import SHIPPED_WORLDS, load_world, static_occupancy

BENCH_DIR = SHIPPED_WORLDS / "bench"
WORLDS = [BENCH_DIR / f"{n}.toml" for n in ("maze_0", "clutter_d05_0", "dynamic_open_2")]
PLANNERS = ["rna", "dstar-lite"]


def _jobs(paths=WORLDS, planners=PLANNERS, seeds=2):
    return bench.make_jobs(bench.find_worlds(paths), planners, seeds, "grid")


def _jsons(out: Path) -> dict[str, dict]:
    return {p.stem: json.loads(p.read_text()) for p in sorted((out / "runs").glob("*.json"))}


def _summary_counts(md: str) -> dict[str, dict[str, int]]:
    """planner -> status counts, read back from summary.md's main table."""
    lines = [ln for ln in md.splitlines() if ln.startswith("| ")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    out = {}
    for ln in lines[1:]:
        cells = [c.strip() for c in ln.strip("|").split("|")]
        if len(cells) != len(header) or cells[0] not in bench.PLANNERS:
            continue
        if cells[0] in out:
            break  # the category table follows
        out[cells[0]] = {s: int(cells[header.index(s)]) for s in STATUSES} | {"runs": int(cells[header.index("runs")])}
    return out


@pytest.fixture(scope="module")
def pool_bench(tmp_path_factory):
    """3 worlds x 2 planners in grid mode through the CLI and a process pool of 2; --seeds 2 asked, but the
    grid world does not depend on the seed, so each job runs once (seed 0)."""
    out = tmp_path_factory.mktemp("bench")
    args = ["bench", *map(str, WORLDS), "--planners", ",".join(PLANNERS), "--seeds", "2", "--mode", "grid", "--out", str(out), "--workers", "2", "--quiet"]
    code = main(args)
    return out, code, args


def test_bench_writes_one_json_per_run_the_csv_the_summary_and_the_picture(pool_bench):
    out, code, _ = pool_bench
    runs = _jsons(out)
    assert code == 0, {k: (d["status"], d["message"]) for k, d in runs.items() if d["status"] != "arrived"}
    expected = {f"{w.stem}__{p}__grid__s0" for w in WORLDS for p in PLANNERS}
    assert set(runs) == expected
    for d in runs.values():
        assert validate_result_dict(d) == []
        assert d["mode"] == "grid"
    with open(out / "results.csv", newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
        assert tuple(reader.fieldnames) == bench.CSV_COLUMNS
    assert len(rows) == len(expected)
    assert {(r["world"], r["planner"], r["seed"]) for r in rows} == {(w.stem, p, "0") for w in WORLDS for p in PLANNERS}
    for r in rows:
        d = runs[f"{r['world']}__{r['planner']}__grid__s{r['seed']}"]
        assert r["status"] == d["status"]
        assert float(r["path_length"]) == pytest.approx(d["path_length"], abs=1e-4)
        assert float(r["sim_time"]) == pytest.approx(d["sim_time"], abs=1e-4)
        opt = float(r["optimal_length"])
        assert opt > 0
        if d["status"] == "arrived":
            assert float(r["length_ratio"]) == pytest.approx(d["path_length"] / opt, rel=1e-3)
            assert float(r["length_ratio"]) >= 1.0 - 1e-6  # nothing drives shorter than the grid optimum
        for col in ("min_clearance", "planning_ms_p50", "planning_ms_p95", "predicted_collisions", "wall_time", "score"):
            assert r[col] != "" or d["status"] == "error"
    counts = _summary_counts((out / "summary.md").read_text())
    assert set(counts) == set(PLANNERS)
    for p in PLANNERS:
        mine = [d for d in runs.values() if d["planner"] == p]
        assert counts[p]["runs"] == len(mine)
        for s in STATUSES:
            assert counts[p][s] == sum(d["status"] == s for d in mine), (p, s)
    img = iio.imread(out / "summary.png")
    assert img.shape == (summary.SIZE[1], summary.SIZE[0], 3)
    assert len({tuple(px) for px in img.reshape(-1, 3)[::97]}) > 3  # something is drawn
    assert not [p for p in out.rglob("*") if p.name.startswith(".")]  # no temporary file left


def test_a_second_invocation_skips_the_runs_already_done(pool_bench):
    out = pool_bench[0]
    before = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}
    jobs, worlds = _jobs()
    report = bench.run_bench(jobs, worlds, out, bench.InlineExecutor(), progress=False)
    assert (report.executed, report.skipped) == (0, len(jobs))
    assert {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")} == before
    # a lost (or half-written, unreadable) result is run again, and only it
    victim = min(before)
    victim.write_text("{not json")
    calls = []

    def counting(job):
        calls.append(job.key)
        return bench.run_job(job)

    report = bench.run_bench(jobs, worlds, out, bench.InlineExecutor(), job_fn=counting, progress=False)
    assert calls == [victim.stem] and report.executed == 1
    assert validate_result_dict(json.loads(victim.read_text())) == []


def _raise_on_maze(job):
    if job.world == "maze_0":
        raise RuntimeError("injected planner failure")
    return bench.run_job(job)


def test_a_job_that_raises_is_an_error_and_the_others_survive(tmp_path):
    jobs, worlds = _jobs(planners=["dstar-lite"], seeds=1)
    report = bench.run_bench(jobs, worlds, tmp_path, bench.InlineExecutor(), job_fn=_raise_on_maze, progress=False)
    runs = _jsons(tmp_path)
    assert len(runs) == len(jobs) == 3 and report.errors == 1
    bad = runs["maze_0__dstar-lite__grid__s0"]
    assert bad["status"] == "error" and "injected planner failure" in bad["message"]
    assert validate_result_dict(bad) == []
    assert all(d["status"] == "arrived" for k, d in runs.items() if not k.startswith("maze_0"))
    assert _summary_counts((tmp_path / "summary.md").read_text())["dstar-lite"]["error"] == 1


def _hard_crash_on_maze(job):
    """Kill the worker process outright (no exception, no cleanup): the pool breaks."""
    if job.world == "maze_0":
        os._exit(3)
    return bench.run_job(job)


def test_a_worker_process_that_dies_is_an_error_and_the_others_survive(tmp_path):
    jobs, worlds = _jobs(planners=["rna", "dstar-lite"], seeds=1)
    executor = bench.PoolExecutor(2)
    try:
        report = bench.run_bench(jobs, worlds, tmp_path, executor, job_fn=_hard_crash_on_maze, progress=False)
    finally:
        executor.close()
    runs = _jsons(tmp_path)
    assert len(runs) == 6 and report.executed == 6
    for key, d in runs.items():
        if key.startswith("maze_0"):
            assert d["status"] == "error" and "worker process died" in d["message"], d["message"]
        else:
            assert d["status"] == "arrived", (key, d["message"])


def test_ctrl_c_leaves_finished_results_whole_and_a_summary_of_them(tmp_path):
    jobs, worlds = _jobs(planners=["dstar-lite"], seeds=1)
    done = []

    def interrupt_third(job):
        if len(done) == 2:
            raise KeyboardInterrupt
        done.append(job.key)
        return bench.run_job(job)

    with pytest.raises(KeyboardInterrupt):
        bench.run_bench(jobs, worlds, tmp_path, bench.InlineExecutor(), job_fn=interrupt_third, progress=False)
    assert set(_jsons(tmp_path)) == set(done)
    assert not [p for p in tmp_path.rglob("*") if p.name.startswith(".")]
    assert _summary_counts((tmp_path / "summary.md").read_text())["dstar-lite"]["runs"] == 2
    assert len((tmp_path / "results.csv").read_text().splitlines()) == 3


def test_the_dask_cluster_gives_the_same_results_as_the_process_pool(pool_bench, tmp_path):
    distributed = pytest.importorskip("distributed", reason="the 'distributed' package is not installed (pip install -e '.[dev]')")
    out_pool = pool_bench[0]
    worlds = WORLDS[:2]
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cluster:
        code = main(["bench", *map(str, worlds), "--planners", ",".join(PLANNERS), "--seeds", "2", "--mode", "grid",
                     "--out", str(tmp_path), "--scheduler", cluster.scheduler_address, "--quiet"])
    dask_runs, pool_runs = _jsons(tmp_path), _jsons(out_pool)
    assert code == 0, {k: (d["status"], d["message"]) for k, d in dask_runs.items() if d["status"] != "arrived"}
    assert len(dask_runs) == 4 and set(dask_runs) <= set(pool_runs)
    for key, d in dask_runs.items():
        p = pool_runs[key]
        assert (d["status"], d["sim_time"], d["path_length"], d["decisions"]) == (p["status"], p["sim_time"], p["path_length"], p["decisions"]), key
        assert d["trajectory"] == p["trajectory"], key


@pytest.mark.parametrize(
    "args, needle",
    [
        (["/no/such/world.toml"], "no such world file"),
        ([str(BENCH_DIR / "maze_0.toml"), "--planners", "rna,bogus"], "unknown planner"),
        ([str(BENCH_DIR / "maze_0.toml"), "--seeds", "0"], "--seeds"),
        ([str(BENCH_DIR / "maze_0.toml"), "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "exclude"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_nothing_runs(args, needle, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["bench", *args, "--out", str(out), "--mode", "grid"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and needle in err and err.count("\n") == 1
    assert not out.exists()


def test_a_bad_world_file_or_an_empty_folder_is_refused_before_any_run(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('size = [10.0, 10.0]\nstart = [1.0, 1.0]\n')  # no goal
    good = BENCH_DIR / "maze_0.toml"
    out = tmp_path / "out"
    assert main(["bench", str(good), str(bad), "--out", str(out), "--mode", "grid"]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and "goal" in err and err.count("\n") == 1
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["bench", str(empty), "--out", str(out), "--mode", "grid"]) == 2
    assert "no world files" in capsys.readouterr().err
    assert not out.exists()


def test_scheduler_without_distributed_is_a_clear_error(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    assert main(["bench", str(BENCH_DIR / "maze_0.toml"), "--mode", "grid", "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "distributed" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_scheduler_that_cannot_be_reached_is_an_error_that_leaves_no_folder(tmp_path, capsys):
    pytest.importorskip("distributed")
    out = tmp_path / "o"
    assert main(["bench", str(BENCH_DIR / "maze_0.toml"), "--mode", "grid", "--out", str(out), "--scheduler", "tcp://127.0.0.1:1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot connect" in err[0], err
    assert not out.exists()


def test_barn_score():
    assert bench.barn_score("arrived", 20.0, 5.0, 0.5) == pytest.approx(10.0 / 20.0)  # T = 2 T_opt: the best
    assert bench.barn_score("arrived", 10.0, 5.0, 0.5) == pytest.approx(0.5)  # faster than 2 T_opt is clipped
    assert bench.barn_score("arrived", 40.0, 5.0, 0.5) == pytest.approx(0.25)
    assert bench.barn_score("arrived", 500.0, 5.0, 0.5) == pytest.approx(1 / 8)
    assert bench.barn_score("timeout", 20.0, 5.0, 0.5) == 0.0


# --------------------------------------------------------------------------- the suite

SUITE = sorted(BENCH_DIR.glob("*.toml"))
DYNAMIC_SUITE = sorted((BENCH_DIR / "dynamic").glob("*.toml"))
CROSSING_SUITE = sorted((BENCH_DIR / "crossing").glob("*.toml"))


def _lane(m, step: float = 0.05):
    """Positions of a mover over one period of its walk, at most ``step`` metres apart."""
    period = (2 if m.mode == "pingpong" else 1) * m.length / m.speed
    return np.array([m.position(float(t)) for t in np.arange(0.0, period, step / m.speed)])


def _segments_cross(p, q, a, b) -> bool:
    def side(u, v, w):
        return (v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0])
    return side(p, q, a) * side(p, q, b) < 0 and side(a, b, p) * side(a, b, q) < 0


def _legs(m):
    pts = list(m.path) + ([m.path[0]] if m.mode == "loop" else [])
    return list(itertools.pairwise(pts))


def test_the_dynamic_suite_has_60_worlds_of_4_to_10_crossing_movers_that_leave_room_to_wait():
    from rna_bullet.world import StaticGeometry

    assert len(DYNAMIC_SUITE) >= 60
    worlds = [load_world(p) for p in DYNAMIC_SUITE]
    cats = {w.tags[0] for w in worlds}
    assert cats == {"movers", "dynabarn"}
    movers = [w for w in worlds if w.tags[0] == "movers"]
    assert {len(w.movers) for w in movers} == set(range(4, 11))
    kinds = set()
    for w in movers:
        geometry = StaticGeometry(w)
        s, g = w.spawn_point, w.goal
        crossing_pairs = 0
        for k, m in enumerate(w.movers):
            assert 0.15 <= m.speed <= 0.4 and 0.2 <= m.radius <= 0.45, (w.name, k)
            kinds.add((m.mode, len(m.path)))
            lane = _lane(m)
            gaps = [geometry.distance(tuple(q)) - m.radius for q in lane]
            assert min(gaps) >= 0.6 - 0.01, (w.name, k, min(gaps))  # walls and static obstacles (exact shapes)
            for e in (s, g):
                assert np.min(np.hypot(*(lane - np.asarray(e)).T)) - m.radius >= 1.6 - 0.01, (w.name, k)
            assert any(_segments_cross(a, b, s, g) for a, b in _legs(m)), f"{w.name}: mover {k} misses the corridor"
            crossing_pairs += sum(any(_segments_cross(a, b, c, d) for a, b in _legs(m) for c, d in _legs(n))
                                  for n in w.movers[k + 1:])
        assert crossing_pairs >= 1, f"{w.name}: no two lanes cross"
    assert {("pingpong", 2), ("loop", 3), ("loop", 4)} <= kinds  # segments, triangles, rectangles
    barn = [w for w in worlds if w.tags[0] == "dynabarn"]
    assert len(barn) >= 10
    for w in barn:
        assert 2 <= len(w.movers) <= 4 and w.cylinders, w.name
        geometry = StaticGeometry(w)
        for m in w.movers:
            assert 0.15 <= m.speed <= 0.4
            assert min(geometry.distance(tuple(q)) - m.radius for q in _lane(m)) >= 0.4 - 0.01, w.name  # a free lane
    for w in worlds:
        assert math.isfinite(bench.oracle_length(w)), f"{w.name}: goal not reachable"


def test_the_crossing_suite_is_500_crowdnav_crossings_by_its_recipe():
    """CrowdNav's circle and square crossings (crowd_sim.py) in turn, 3-8 movers at 0.5-1.5x the robot's 1 m/s with
    radii 0.2-0.4 m walking straight there and back; starts and goals keep CrowdNav's discomfort distance from
    every other agent's; a lane keeps LANE_GAP from the robot's disc at its start and goal, and is at least
    MIN_LANE long; 25 s, 1 cm of range noise, open field."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    import make_bench_worlds as mbw

    worlds = [load_world(p) for p in CROSSING_SUITE]
    assert len(worlds) == 500 and {w.tags[0] for w in worlds} == {"crossing"}
    kinds = {"circle": 0, "square": 0}
    counts = set()
    for w in worlds:
        kind = "circle" if "_circle_" in w.name else "square"
        kinds[kind] += 1
        counts.add(len(w.movers))
        assert w.robot.speed == 1.0 and w.time_limit == 25.0 and w.sensor.range_sigma == 0.01 and not w.walls
        c = np.asarray(mbw.CROSSING_CENTRE)
        start, goal = np.asarray(w.spawn_point), np.asarray(w.goal)
        assert np.allclose(start, c + (0, -4)) and np.allclose(goal, c + (0, 4)), w.name
        agents = [(start, goal, w.robot_model.footprint_radius)]
        for m in w.movers:
            assert m.mode == "pingpong" and len(m.path) == 2 and m.phase == 0.0, w.name
            assert 0.5 - 1e-9 <= m.speed <= 1.5 + 1e-9 and 0.2 <= m.radius <= 0.4, w.name
            p, q = (np.asarray(e) for e in m.path)
            assert np.linalg.norm(q - p) >= mbw.MIN_LANE - 1e-9, w.name
            if kind == "circle":  # start on the 4 m circle, give or take v_pref / 2 per axis; goal opposite
                assert np.allclose(p + q, 2 * c, atol=0.011), w.name
                assert abs(np.linalg.norm(p - c) - 4.0) <= m.speed * 0.71 + 0.01, w.name
            else:  # start in one half of the 10 m square, goal in the other
                assert (p[0] - c[0]) * (q[0] - c[0]) <= 1e-9 and np.all(np.abs(np.vstack([p, q]) - c) <= 5.0 + 1e-9), w.name
            for e in (start, goal):
                t = np.clip(np.dot(e - p, q - p) / np.dot(q - p, q - p), 0.0, 1.0)
                lane = np.linalg.norm(e - (p + t * (q - p))) - m.radius - w.robot_model.footprint_radius
                assert lane >= mbw.LANE_GAP - 0.011, (w.name, lane)
            for s0, g0, r in agents:
                for e in (p, q):
                    for f in (s0, g0):
                        assert np.linalg.norm(e - f) >= m.radius + r + mbw.DISCOMFORT - 0.011, w.name
            agents.append((p, q, m.radius))
    assert kinds == {"circle": 250, "square": 250} and counts == set(range(3, 9))


def test_bench_reports_the_dynamic_suite_as_its_own_categories(tmp_path):
    picked = [str(DYNAMIC_SUITE[0]), str(DYNAMIC_SUITE[-1]), str(BENCH_DIR / "maze_0.toml")]
    report = bench.bench_command(picked, planners="rna", mode="grid", out=str(tmp_path / "o"), workers=0, progress=False)
    text = report.summary_md.read_text()
    header = next(line for line in text.splitlines() if line.startswith("| planner | ") and "maze" in line)
    assert [c.strip() for c in header.strip("|").split("|")][1:] == ["dynabarn", "maze", "movers"]
    with report.csv.open() as f:
        assert {r["category"] for r in csv.DictReader(f)} == {"dynabarn", "maze", "movers"}


def test_the_suite_has_at_least_40_worlds_of_every_category_all_reachable():
    assert len(SUITE) >= 40
    worlds = [load_world(p) for p in SUITE]
    cats = {w.tags[0] for w in worlds}
    assert {"clutter", "u_trap", "rooms", "maze", "dynamic"} <= cats
    for w in worlds:
        assert w.size[0] <= 24.0 and w.size[1] <= 24.0, w.name
        assert math.isfinite(bench.oracle_length(w)), f"{w.name}: goal not reachable"
    dynamic = [w for w in worlds if w.tags[0] == "dynamic"]
    assert all(1 <= len(w.movers) <= 6 for w in dynamic)
    assert {len(w.movers) for w in dynamic} == set(range(1, 7))
    assert all(not w.movers for w in worlds if w.tags[0] != "dynamic")
    by_cat = {c: sum(w.tags[0] == c for w in worlds) for c in cats}
    assert min(by_cat.values()) >= 5, by_cat
    clutter_density = {w.description.split("%")[0].split()[-1] for w in worlds if w.tags[0] == "clutter"}
    assert len(clutter_density) >= 4  # several densities
    u_shapes = {tuple(sorted(b.size for b in w.boxes)) for w in worlds if w.tags[0] == "u_trap"}
    assert len(u_shapes) >= 5  # several sizes and orientations


def test_the_oracle_length_matches_an_independent_optimum():
    from oracles import shortest_length  # scipy dijkstra on a move table of the tests, independent of the planners

    for p in SUITE[::5]:
        w = load_world(p)
        optimum = shortest_length(static_occupancy(w), w.start_cell, w.goal_cell, w.robot.neighbourhood) * w.cell
        assert bench.oracle_length(w) == pytest.approx(optimum, rel=1e-9), w.name


def test_the_suite_is_what_the_seeded_script_writes(tmp_path):
    """scripts/make_bench_worlds.py regenerates the shipped suite byte for byte (nothing edited by hand). The
    *_shipped worlds copy the designs of scripts/make_worlds.py, which other work may change: not compared."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    import make_bench_worlds

    assert make_bench_worlds.main(tmp_path) == 0
    fresh = {p.name: p.read_text() for p in tmp_path.glob("*.toml")}
    shipped = {p.name: p.read_text() for p in SUITE}
    assert set(fresh) == set(shipped)
    stale = [n for n in shipped if "_shipped" not in n and fresh[n] != shipped[n]]
    assert not stale, f"{stale}: differ from what the script writes; run python scripts/make_bench_worlds.py"
    fresh = {p.name: p.read_text() for p in (tmp_path / "dynamic").glob("*.toml")}
    shipped = {p.name: p.read_text() for p in DYNAMIC_SUITE}
    if not make_bench_worlds.BARN_GRIDS.is_dir():  # the DynaBARN worlds need the BARN grids
        shipped = {n: t for n, t in shipped.items() if not n.startswith("dynabarn_")}
    assert set(fresh) == set(shipped)
    stale = [n for n in shipped if fresh[n] != shipped[n]]
    assert not stale, f"{stale}: differ from what the script writes; run python scripts/make_bench_worlds.py"
    fresh = {p.name: p.read_text() for p in (tmp_path / "crossing").glob("*.toml")}
    shipped = {p.name: p.read_text() for p in CROSSING_SUITE}
    assert set(fresh) == set(shipped) and all(fresh[n] == shipped[n] for n in shipped), \
        "the crossing suite differs from what the script writes; run python scripts/make_bench_worlds.py"


# Python's own Ctrl-C handler: a shell's background job (CI may be one) may have inherited "ignore SIGINT".
_CLI = "import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); from rna_bullet.cli import main; sys.exit(main())"


def test_ctrl_c_on_the_command_line_stops_the_pool_and_leaves_only_whole_files(tmp_path):
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", _CLI, "bench", str(BENCH_DIR), "--mode", "grid", "--planners", "rna,dstar-lite",
           "--out", str(out), "--workers", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(list((out / "runs").glob("*.json"))) < 3:
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err[-500:]
    assert err.rstrip().endswith("interrupted")
    runs = _jsons(out)
    assert 3 <= len(runs) < 2 * len(SUITE)
    assert all(validate_result_dict(d) == [] for d in runs.values())
    assert not [p for p in out.rglob("*") if p.name.startswith(".")]  # no half-written file
    assert len((out / "results.csv").read_text().splitlines()) == len(runs) + 1
    assert sum(c["runs"] for c in _summary_counts((out / "summary.md").read_text()).values()) == len(runs)


def test_outputs_have_the_usual_permissions(pool_bench):
    out = pool_bench[0]
    mask = os.umask(0)
    os.umask(mask)
    for name in ("results.csv", "summary.md", "summary.png", "summary.html", *(f"runs/{p.name}" for p in (out / "runs").glob("*.json"))):
        assert (out / name).stat().st_mode & 0o777 == 0o666 & ~mask, name


# ----------------------------------------------------------------------------- seeds, noise and the statistics over seeds


def test_with_a_noise_free_sensor_more_seeds_run_once_and_the_bench_says_so_in_one_line(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["bench", str(BENCH_DIR / "maze_0.toml"), "--mode", "grid", "--planners", "dstar-lite", "--seeds", "3",
                 "--out", str(out), "--workers", "0"]) == 0
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("note:")]
    assert len(err) == 1 and "identical" in err[0] and "runs once" in err[0]
    assert set(_jsons(out)) == {"maze_0__dstar-lite__grid__s0"}
    assert "ran once, standing for every seed" in (out / "summary.md").read_text()


def _tiny(path: Path, name: str, sensor: str = "") -> Path:
    path.write_text(f'name = "{name}"\nsize = [5.0, 4.0]\nstart = [0.75, 1.25]\ngoal = [4.25, 2.75]\ntime_limit = 30.0\n'
                    '[[box]]\ncenter = [2.5, 1.75]\nsize = [0.5, 1.5]\n' + (f"[sensor]\n{sensor}\n" if sensor else ""))
    return path


def _seed_row(md: str, planner: str, category: str) -> dict[str, str]:
    lines = [ln for ln in md.splitlines() if ln.startswith("| planner | category |")]
    assert len(lines) == 1
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    for ln in md.splitlines():
        cells = [c.strip() for c in ln.strip("|").split("|")]
        if cells[:2] == [planner, category] and len(cells) == len(header):
            return dict(zip(header, cells))
    raise AssertionError(f"no row for {planner} / {category}")


def test_physics_bench_runs_every_seed_of_a_noisy_world_once_of_an_exact_one_and_reports_mean_and_spread(tmp_path, capsys):
    noisy = _tiny(tmp_path / "noisy.toml", "noisy", "range_sigma = 0.03\ndropout = 0.1")
    exact = _tiny(tmp_path / "exact.toml", "exact")
    out = tmp_path / "out"
    main(["bench", str(noisy), str(exact), "--planners", "rna", "--seeds", "3", "--out", str(out), "--workers", "0"])
    notes = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("note:")]
    assert len(notes) == 1 and "1 of 2 worlds (exact)" in notes[0]
    runs = _jsons(out)
    assert set(runs) == {f"noisy__rna__physics__s{s}" for s in range(3)} | {"exact__rna__physics__s0"}
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4  # one row per run
    assert {(r["world"], r["range_sigma"], r["dropout"]) for r in rows} == {("noisy", "0.0300", "0.1000"), ("exact", "0.0000", "0.0000")}
    # the table over seeds, recomputed from the JSONs: per seed the arrival rate over both worlds (the exact world's
    # one run standing for every seed), then mean [min–max] over the seeds
    per_seed = [100.0 * ((runs[f"noisy__rna__physics__s{s}"]["status"] == "arrived") + (runs["exact__rna__physics__s0"]["status"] == "arrived")) / 2
                for s in range(3)]
    row = _seed_row((out / "summary.md").read_text(), "rna", "other")
    assert (row["worlds"], row["seeds"]) == ("2", "3")
    assert row["arrived %"] == f"{np.mean(per_seed):.1f} [{min(per_seed):.1f}–{max(per_seed):.1f}]"
    lengths = [np.mean([runs[k]["path_length"] for k in (f"noisy__rna__physics__s{s}", "exact__rna__physics__s0") if runs[k]["status"] == "arrived"])
               for s in range(3)]
    opt = float(next(r["optimal_length"] for r in rows if r["world"] == "noisy"))  # the same geometry in both worlds
    assert row["length ratio"].split(" ")[0] == f"{np.mean(lengths) / opt:.3f}"
    # distinct runs: the noisy world's different trajectories (sample for sample) and the exact world's one run, of 4
    distinct = len({json.dumps(runs[f"noisy__rna__physics__s{s}"]["trajectory"]) for s in range(3)}) + 1
    assert row["distinct runs"] == f"{distinct}/4"
    ids = {(r["world"], r["seed"]): r["trajectory_id"] for r in rows}
    assert len({ids[("noisy", str(s))] for s in range(3)}) == distinct - 1


def test_noise_from_the_command_line_runs_as_jobs_of_their_own(tmp_path):
    exact = _tiny(tmp_path / "exact.toml", "exact")
    out = tmp_path / "out"
    main(["bench", str(exact), "--planners", "rna", "--out", str(out), "--workers", "0", "--quiet"])
    main(["bench", str(exact), "--planners", "rna", "--seeds", "2", "--noise", "0.02,0.05", "--out", str(out), "--workers", "0", "--quiet"])
    assert set(_jsons(out)) == {"exact__rna__physics__s0", "exact__rna__physics__s0__noise0.02-0.05", "exact__rna__physics__s1__noise0.02-0.05"}
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["seed"], r["range_sigma"], r["dropout"]) for r in rows] == [("0", "0.0200", "0.0500"), ("1", "0.0200", "0.0500")]


def test_a_world_name_never_becomes_a_path_and_shows_as_written_in_the_summary(tmp_path):
    """A bench is often someone else's folder of world files: a name like ../../../x must not make the run's JSON
    land outside OUT/runs/, and a name with Markdown's markup must read as written in summary.md."""
    src = (BENCH_DIR / "maze_0.toml").read_text()
    names = ["../../../escaped", "a|b *c* [d](e) <f>", ".hidden"]
    worlds = tmp_path / "worlds"
    worlds.mkdir()
    for k, name in enumerate(names):
        # a time limit it cannot meet: the run is listed in summary.md by its world's name
        (worlds / f"w{k}.toml").write_text(f"name = {json.dumps(name)}\ntime_limit = 2.0\ntags = [{json.dumps(name)}]\n" + "\n".join(
            ln for ln in src.splitlines() if not ln.startswith(("name", "tags"))))
    out = tmp_path / "deep" / "er" / "out"
    assert main(["bench", str(worlds), "--planners", "rna", "--mode", "grid", "--out", str(out), "--quiet"]) == 0
    written = sorted(p for p in tmp_path.rglob("*.json"))
    assert len(written) == len(names) and all(p.parent == out / "runs" for p in written)
    assert not any(p.name.startswith(".") for p in written)
    assert sorted(json.loads(p.read_text())["world"] for p in written) == sorted(names)  # the result keeps the name
    md = (out / "summary.md").read_text()
    with open(out / "results.csv", newline="") as f:
        assert sorted(r["world"] for r in csv.DictReader(f)) == sorted(names)  # csv quotes what it must
    assert md.count("a\\|b \\*c\\* \\[d\\](e) \\<f\\>") >= 2  # listed as not arrived, and as a category (its tag)
    assert "a|b" not in md and "*c*" not in md  # would break the table, or render as emphasis
    assert {file_component(n) for n in names} == {p.name.split("__")[0] for p in written}
