"""Paths users take that nothing else exercised: the command line's exit codes, recording and plotting
through it, shipped world names, the README's msac call, a physics bench, determinism across processes,
and a closed-loop run with sensor noise."""

from __future__ import annotations

import itertools
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import imageio.v2 as iio
import numpy as np
from oracles import move_is_legal, shortest_length, walk_length

from rna_bullet.cli import main
from rna_bullet.result import validate_result_dict
from rna_bullet.world import SHIPPED_WORLDS, shipped_worlds

README = Path(__file__).resolve().parents[1] / "README.md"
CLI = [sys.executable, "-m", "rna_bullet.cli"]

SHORT_WORLD = """name = "short"
size = [4.0, 3.0]
cell = 0.5
start = [0.75, 0.75]
goal = [3.25, 2.25]
[[box]]
center = [2.0, 1.0]
size = [0.5, 1.0]
"""


# --------------------------------------------------------------------------- exit codes


def test_run_exits_1_when_the_robot_does_not_arrive():
    # rna-paper is trapped by the shipped U-trap (test_gridworld shows it times out): exit 1, the status said
    proc = subprocess.run(CLI + ["run", "u_trap", "--planner", "rna-paper", "--mode", "grid"], capture_output=True,
                          text=True, check=False, timeout=300)
    assert proc.returncode == 1, proc.stderr
    assert "timeout" in proc.stdout and len(proc.stdout.strip().splitlines()) == 1
    assert proc.stderr == ""


def test_bench_exits_1_when_a_job_ends_in_error_and_0_when_none_does(tmp_path, monkeypatch, capsys):
    import rna_bullet.episode

    worlds = [str(SHIPPED_WORLDS / "bench" / f"{n}.toml") for n in ("maze_0", "clutter_d05_0")]
    args = ["bench", *worlds, "--planners", "dstar-lite", "--mode", "grid", "--workers", "0", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "ok")]) == 0
    real = rna_bullet.episode.run

    def failing_on_maze(world, *a, **kw):
        if world.name == "maze_0":
            raise RuntimeError("injected planner failure")
        return real(world, *a, **kw)

    monkeypatch.setattr(rna_bullet.episode, "run", failing_on_maze)
    assert main([*args, "--out", str(tmp_path / "bad")]) == 1
    runs = {p.stem.split("__")[0]: json.loads(p.read_text()) for p in (tmp_path / "bad" / "runs").glob("*.json")}
    assert runs["maze_0"]["status"] == "error" and "injected planner failure" in runs["maze_0"]["message"]
    assert runs["clutter_d05_0"]["status"] == "arrived"


# --------------------------------------------------------------------------- names, recording, plotting


def test_every_shipped_world_is_found_by_its_name_and_an_unknown_name_is_one_line_exit_2(capsys):
    names = [p.stem for p in shipped_worlds()]
    assert len(names) >= 9
    assert main(["check", *names]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split(": ")[0] for line in lines] == [str(SHIPPED_WORLDS / f"{n}.toml") for n in names]
    assert main(["run", "open_field", "--mode", "grid"]) == 0
    assert "arrived" in capsys.readouterr().out
    assert main(["check", "no_such_world"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: no_such_world") and err.count("\n") == 1


def test_a_world_below_the_shipped_folder_is_found_by_its_relative_name(capsys):
    dynamic = sorted((SHIPPED_WORLDS / "bench" / "dynamic").glob("*.toml"))
    assert len(dynamic) >= 60
    assert main(["check", f"bench/dynamic/{dynamic[0].stem}"]) == 0
    assert capsys.readouterr().out.startswith(str(dynamic[0]))
    assert main(["check", "bench/dynamic/no_such_world"]) == 2
    assert capsys.readouterr().err.startswith("error: bench/dynamic/no_such_world")


def test_run_records_an_mp4_and_plots_a_png_through_the_command_line(tmp_path, capsys):
    world = tmp_path / "short.toml"
    world.write_text(SHORT_WORLD)
    mp4, png, out = tmp_path / "r.mp4", tmp_path / "r.png", tmp_path / "r.json"
    code = main(["run", str(world), "--record", str(mp4), "--plot", str(png), "--out", str(out),
                 "--fps", "5", "--width", "96", "--height", "64", "--plot-width", "200"])
    assert code == 0, capsys.readouterr()
    result = json.loads(out.read_text())
    assert result["status"] == "arrived" and validate_result_dict(result) == []
    reader = iio.get_reader(mp4)
    try:
        frames = [np.asarray(f) for f in reader.iter_data()]
    finally:
        reader.close()
    assert len(frames) == math.floor(result["sim_time"] * 5 + 1e-9) + 1  # a frame every 1/fps s from t = 0
    assert all(f.shape[0] == 64 and f.shape[2] == 3 for f in frames)
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 1.0  # the robot moved in the picture
    picture = iio.imread(png)
    assert picture.shape[1] == 200 and picture.ndim == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json", "r.mp4", "r.png", "short.toml"]  # no temporaries


# --------------------------------------------------------------------------- the README's Python


def test_the_readmes_msac_call_runs_as_shown_and_finds_a_shortest_path():
    block = re.search(r"```python\n(.*?)```", README.read_text(), re.DOTALL).group(1).splitlines()
    assert block[0] == "import rna_bullet"
    start = block.index("import numpy as np")  # the msac example: the lines from there on
    code = "\n".join([block[0], *block[start:]])
    assert "rna_bullet.msac(" in code
    scope: dict = {}
    exec(compile(code, str(README), "exec"), scope)  # noqa: S102 - the README's own lines, nothing else
    path, blocked = scope["path"], scope["blocked"]
    assert path[0] == (0, 0) and path[-1] == (9, 9)
    assert all(move_is_legal(blocked, a, b) for a, b in itertools.pairwise(path))
    assert walk_length(path) == shortest_length(blocked, (0, 0), (9, 9))


# --------------------------------------------------------------------------- physics: bench, processes, noise


def test_a_physics_bench_of_a_shipped_world_arrives_and_reports_it(tmp_path):
    out = tmp_path / "bench"
    assert main(["bench", "open_field", "--planners", "rna", "--mode", "physics", "--workers", "0", "--out", str(out),
                 "--quiet"]) == 0
    (run,) = [json.loads(p.read_text()) for p in (out / "runs").glob("*.json")]
    assert run["mode"] == "physics" and run["status"] == "arrived" and run["collisions"] == []
    assert validate_result_dict(run) == [] and run["min_clearance"] > 0
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == 2 and "open_field" in rows[1] and "arrived" in rows[1]


CROSSED_WORLD = """name = "crossed"
size = [8.0, 6.0]
cell = 0.5
start = [0.75, 3.25]
goal = [7.25, 3.25]
[[box]]
center = [2.25, 1.25]
size = [0.5, 1.0]
[[mover]]
radius = 0.3
path = [[4.0, 0.8], [4.0, 5.2]]
speed = 0.4
mode = "pingpong"
phase = 0.5
"""

NOISY_RUN = """
import json, sys
import rna_bullet
from rna_bullet.episode import RunConfig
r = rna_bullet.run(sys.argv[1], planner="rna", seed=int(sys.argv[2]), config=RunConfig(range_sigma=0.05, dropout=0.2))
print(json.dumps({"status": r.status, "contacts": len(r.collisions), "predicted": r.predicted_collisions,
                  "trajectory": r.trajectory, "points": r.predicted_points}))
"""


def test_noisy_closed_loop_runs_arrive_repeat_across_processes_with_one_seed_and_change_with_another(tmp_path):
    """A mover crosses the robot's line; the lidar has 5 cm range noise and drops 20 % of its rays, so the
    tracks, and with them the predictions and the drive, depend on the noise. Two processes with seed 1
    give the same physics trajectory and predictions to the last bit; seed 2, in a third, gives other
    predictions (where the mover was predicted to cut the way: its track is another draw of the noise) or
    another trajectory; all arrive without contact. (With issue 12's tracking under noise, seeds 1-5 drove
    the same trajectory here with 5 or 6 predicted collisions, seed 6 another: the noise changes the tracks
    and the predictions, and a decision only now and then.)"""
    world = tmp_path / "crossed.toml"
    world.write_text(CROSSED_WORLD)
    procs = [subprocess.Popen([sys.executable, "-c", NOISY_RUN, str(world), seed], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for seed in ("1", "1", "2")]
    runs = []
    for p in procs:
        out, err = p.communicate(timeout=600)
        assert p.returncode == 0, err
        runs.append(json.loads(out))
    assert all(r["status"] == "arrived" and r["contacts"] == 0 for r in runs), [(r["status"], r["contacts"]) for r in runs]
    assert runs[0]["predicted"] >= 1  # the mover did cut the robot's way
    assert (runs[0]["trajectory"], runs[0]["points"]) == (runs[1]["trajectory"], runs[1]["points"])
    assert (runs[0]["trajectory"], runs[0]["points"]) != (runs[2]["trajectory"], runs[2]["points"])
