"""What a new user meets in the first hour (issue 16): --version, list, shipped names in the library, close
names for a typo, options that would do nothing, the -v decision log, check's warning for a mover path through
an obstacle, the bench's progress in a log, a short RunResult repr, py.typed."""

from __future__ import annotations

import io
import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from test_cli_paths import SHORT_WORLD

import rna_bullet
from rna_bullet.bench import Progress, find_worlds
from rna_bullet.cli import main
from rna_bullet.world import (
    SHIPPED_WORLDS,
    Box,
    WorldError,
    load_world,
    mover_obstacle_crossings,
    shipped_worlds,
    world_from_dict,
)

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "rna_bullet.cli"]

SMALL = SHORT_WORLD  # 4 x 3 m, one box between start and goal


def one_line_error(proc) -> str:
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("error: ") and "Traceback" not in proc.stderr
    return proc.stderr.strip()


# --------------------------------------------------------------------------- --version, list, names


def test_version_prints_the_package_version():
    proc = subprocess.run([*CLI, "--version"], capture_output=True, text=True, check=False)
    assert proc.returncode == 0 and proc.stdout.strip() == f"rna-bullet {rna_bullet.__version__}"


def test_list_shows_every_shipped_world_with_its_tags_and_description(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for path in shipped_worlds():
        world = load_world(path)
        line = next(x for x in out.splitlines() if x.split()[:1] == [world.name])
        assert world.description.strip()[:60] in line
        assert all(tag in line for tag in world.tags)
    assert f"{len(list((SHIPPED_WORLDS / 'bench').glob('*.toml')))} worlds" in out


def test_load_world_takes_a_shipped_name_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for path in shipped_worlds():
        assert load_world(path.stem) == load_world(path) == load_world(path.stem + ".toml")
    assert load_world("default").source == str(SHIPPED_WORLDS / "default.toml")


def test_a_local_file_wins_over_a_shipped_world_of_the_same_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "maze.toml").write_text(SMALL)
    assert load_world("maze.toml").name == "short"
    assert load_world("maze").name == "maze"  # a bare name without a file of that name: the shipped one


@pytest.mark.parametrize("typo, guess", [("mazee", "maze"), ("dfault", "default"), ("u-trap", "u_trap"), ("crosing", "crossing")])
def test_an_unknown_world_name_suggests_close_names_and_lists_the_shipped_ones(typo, guess, tmp_path):
    with pytest.raises(WorldError) as exc:
        load_world(typo)
    msg = str(exc.value)
    assert f"did you mean {guess}" in msg and all(p.stem in msg for p in shipped_worlds()) and "\n" not in msg
    proc = subprocess.run([*CLI, "run", typo, "--mode", "grid"], capture_output=True, text=True, cwd=tmp_path, check=False)
    assert f"did you mean {guess}" in one_line_error(proc)


def test_a_missing_path_is_not_replaced_by_a_shipped_world(tmp_path):
    with pytest.raises(WorldError, match=r"no such file \(a shipped world has that name: give it as maze\)"):
        load_world(tmp_path / "maze.toml")
    with pytest.raises(WorldError, match=r"nope.toml: no such file$"):
        load_world(tmp_path / "nope.toml")


def test_bench_takes_the_shipped_suite_by_name_and_hints_at_close_names(tmp_path):
    assert find_worlds(["bench"]) == sorted((SHIPPED_WORLDS / "bench").glob("*.toml"))
    proc = subprocess.run([*CLI, "bench", "open_feild", "--mode", "grid", "--out", str(tmp_path / "b")],
                          capture_output=True, text=True, check=False)
    assert "open_feild: no such world file or folder, nor a shipped world of that name (did you mean open_field?" in one_line_error(proc)


# --------------------------------------------------------------------------- options that would do nothing


@pytest.mark.parametrize("options, needle", [
    (["--fps", "5"], "--fps: no effect without --record (it shapes the recording)"),
    (["--width", "320", "--view", "world"], "--width, --view: no effect without --record (they shape the recording)"),
    (["--text-size", "12", "--plot", "x.png"], "--text-size: no effect without --record"),
    (["--plot-width", "300"], "--plot-width: no effect without --plot (it shapes the picture)"),
    (["--plot-width", "300", "--record", "x.mp4"], "--plot-width: no effect without --plot"),
    (["--mode", "grid", "--noise", "0.02"], "--noise needs --mode physics"),
])
def test_options_that_would_do_nothing_are_refused_before_the_run(tmp_path, options, needle):
    proc = subprocess.run([*CLI, "run", "open_field", *options], capture_output=True, text=True, cwd=tmp_path, check=False)
    assert needle in one_line_error(proc)
    assert not list(tmp_path.iterdir())  # nothing ran, nothing was written


# --------------------------------------------------------------------------- -v


@pytest.mark.parametrize("mode", ["physics", "grid"])
def test_verbose_logs_one_line_per_decision_without_changing_the_run(tmp_path, mode):
    world = tmp_path / "small.toml"
    world.write_text(SMALL)
    plain = subprocess.run([*CLI, "run", str(world), "--mode", mode, "--out", str(tmp_path / "plain.json")],
                           capture_output=True, text=True, check=False)
    logged = subprocess.run([*CLI, "run", str(world), "--mode", mode, "-v", "--out", str(tmp_path / "v.json")],
                            capture_output=True, text=True, check=False)
    assert plain.returncode == logged.returncode == 0, logged.stderr
    a, b = (json.loads((tmp_path / f).read_text()) for f in ("plain.json", "v.json"))
    assert a["trajectory"] == b["trajectory"] and a["decisions"] == b["decisions"]  # the log only observes
    lines = logged.stderr.splitlines()
    assert len(lines) == b["decisions"] and plain.stderr == ""
    assert [int(line.split()[0][1:]) for line in lines] == list(range(1, len(lines) + 1))
    times = [float(line.split()[2]) for line in lines]
    assert times[0] == 0.0 and times == sorted(times) and times[-1] <= b["sim_time"]
    assert "cell (1, 1)" in lines[0] and all("sub-goal" in line and "predicted" in line for line in lines)
    assert sum(line.count("move ->") for line in lines) >= 4  # the start cell (1, 1) to the goal cell (6, 4) takes moves
    subgoal_cells = [tuple(s[1:]) for s in b["subgoals"]]
    assert {tuple(int(v) for v in line.split("sub-goal (")[1].split(")")[0].split(",")) for line in lines} == set(subgoal_cells)


# --------------------------------------------------------------------------- check: movers through obstacles


def _mover_world(path, extra: str = "") -> str:
    return SMALL.replace('name = "short"', 'name = "m"') + f'[[mover]]\nradius = 0.2\npath = {path}\nspeed = 0.3\n{extra}'


def test_check_warns_about_a_mover_path_through_a_box_and_still_accepts_the_world(tmp_path):
    w = tmp_path / "m.toml"
    w.write_text(_mover_world("[[1.0, 1.0], [3.0, 1.0]]"))  # straight through the box at x 1.75..2.25, y 0.5..1.5
    proc = subprocess.run([*CLI, "check", str(w)], capture_output=True, text=True, check=False)
    assert proc.returncode == 0 and proc.stdout.startswith(f"{w}: m: ")
    assert proc.stderr == (f"warning: {w}: mover[0].path: the way from path[0] to path[1] runs through box[0] "
                           "(a scripted mover passes through static obstacles; the world is used as it is)\n")
    w.write_text(_mover_world("[[1.0, 2.5], [3.0, 2.5]]"))  # above it, 1 m clear
    proc = subprocess.run([*CLI, "check", str(w)], capture_output=True, text=True, check=False)
    assert proc.returncode == 0 and proc.stderr == ""


def test_a_loops_closing_segment_is_checked_too():
    text = _mover_world("[[1.0, 0.3], [3.0, 0.3], [3.0, 2.5], [1.0, 2.5]]", 'mode = "loop"\n')  # closing: x 1, y 2.5 → 0.3
    world = world_from_dict(tomllib.loads(text))
    assert mover_obstacle_crossings(world) == []  # x = 1.0 stays 0.55 m left of the box
    moved = world_from_dict(tomllib.loads(text.replace("[1.0, 2.5]]", "[2.0, 2.5]]")))  # closing: (2, 2.5) → (1, 0.3) cuts it
    assert mover_obstacle_crossings(moved) == [(0, 3, ["box[0]"])]


def test_no_shipped_or_benchmark_world_has_a_mover_driving_through_an_obstacle():
    worlds = shipped_worlds() + sorted((SHIPPED_WORLDS / "bench").glob("*.toml"))
    assert [(p.name, hit) for p in worlds if (hit := mover_obstacle_crossings(load_world(p)))] == []


def _box_distance(p: np.ndarray, box: Box) -> np.ndarray:
    """Distance from points (N, 2) to a rotated box: the points in the box's frame, clamped (an independent oracle)."""
    c, s = math.cos(math.radians(box.yaw)), math.sin(math.radians(box.yaw))
    d = p - np.asarray(box.center)
    local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)
    return np.hypot(*np.maximum(np.abs(local) - np.asarray(box.size) / 2, 0.0).T)


def test_mover_crossings_agree_with_dense_sampling_on_random_boxes_cylinders_and_paths():
    rng = np.random.default_rng(16)
    checked = 0
    for _ in range(300):
        box = Box(center=tuple(rng.uniform(3, 7, 2)), size=tuple(rng.uniform(0.1, 3, 2)), yaw=float(rng.uniform(-180, 180)))
        cyl_c, cyl_r = rng.uniform(3, 7, 2), float(rng.uniform(0.1, 1.0))
        a, b = rng.uniform(0.5, 9.5, 2), rng.uniform(0.5, 9.5, 2)
        radius = float(rng.uniform(0.05, 0.6))
        u = np.linspace(0, 1, 20001)[:, None]
        pts = a + u * (b - a)
        d_box = float(_box_distance(pts, box).min())
        d_cyl = float((np.hypot(*(pts - cyl_c).T) - cyl_r).min())
        if min(abs(d_box - radius), abs(d_cyl - radius)) < 2e-3:
            continue  # too close to call by sampling
        world = world_from_dict({
            "size": [10.0, 10.0], "start": [0.25, 0.25], "goal": [9.75, 9.75],
            "box": [{"center": list(box.center), "size": list(box.size), "yaw": box.yaw}],
            "cylinder": [{"center": list(cyl_c), "radius": cyl_r}],
            "mover": [{"radius": radius, "path": [list(a), list(b)], "speed": 0.5}],
        })
        expected = [n for n, d in (("box[0]", d_box), ("cylinder[0]", d_cyl)) if d < radius]
        assert mover_obstacle_crossings(world) == ([(0, 0, expected)] if expected else []), (box, a, b, radius)
        checked += 1
    assert checked > 250


# --------------------------------------------------------------------------- bench progress, RunResult, py.typed


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_bench_progress_redraws_only_on_a_terminal_and_writes_plain_lines_to_a_log():
    log, tty = io.StringIO(), _Terminal()
    for stream in (log, tty):
        bar = Progress(3, 0, stream=stream)
        bar.update()
        for k, status in enumerate(("arrived", "error", "timeout")):
            bar.update(status, f"w{k} rna s0: {status}")
        bar.finish()
    assert "\r" not in log.getvalue()
    lines = log.getvalue().splitlines()
    assert [line.split(" runs")[0] for line in lines] == ["1/3", "2/3", "3/3"] and "1 errors" in lines[2] and "w2 rna s0: timeout" in lines[2]
    assert tty.getvalue().count("\r") == 4 and tty.getvalue().endswith("\n") and "[" + "#" * 30 + "]" in tty.getvalue()


def test_run_result_repr_is_short_and_trajectory_array_is_n_by_4():
    result = rna_bullet.run("open_field", mode="grid")
    text = repr(result)
    assert len(text) < 300 and f"trajectory=<{len(result.trajectory)} samples>" in text and "status='arrived'" in text
    arr = result.trajectory_array()
    assert arr.shape == (len(result.trajectory), 4) and arr.dtype == float
    np.testing.assert_array_equal(arr, np.asarray(result.trajectory))
    assert arr[0, 0] == 0.0 and math.isclose(arr[-1, 0], result.sim_time)


def test_the_package_is_typed():
    assert (Path(rna_bullet.__file__).parent / "py.typed").is_file()
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "py.typed" in data["tool"]["setuptools"]["package-data"]["rna_bullet"]

