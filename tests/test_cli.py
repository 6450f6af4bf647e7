"""The command line's contract for bad input, outputs and signals (docs/cli.md): one line and exit 2 before
anything runs; outputs checked first and written whole; SIGTERM handled as Ctrl-C (exit 143, no temporaries,
no processes left); bench workers die with their parent; temporaries of killed processes cleaned next time."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from rna_bullet import cli
from rna_bullet.io import TEMP_PREFIX, atomic_write_text, remove_temporaries, temporary_sibling

WORLD = """
size = [6.0, 5.0]
start = [0.75, 0.75]
goal = [5.25, 4.25]
walls = false
"""
EXE = [sys.executable, "-m", "rna_bullet.cli"]


def write(tmp_path, text=WORLD, name="w.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


def temporaries(folder: Path) -> list[Path]:
    return sorted(folder.rglob(f"{TEMP_PREFIX}*")) if folder.exists() else []


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("mode", ["grid", "physics"])
def test_negative_seed_is_refused_in_every_mode_in_one_line(tmp_path, capsys, mode):
    out = tmp_path / "r.json"
    assert cli.main(["run", str(write(tmp_path)), "--mode", mode, "--seed", "-1", "--out", str(out)]) == 2
    assert "--seed: must be >= 0, got -1" in one_line_error(capsys)
    assert not out.exists()


def test_argparse_errors_are_one_line(capsys):
    assert cli.main(["run", "default", "--no-such-option"]) == 2
    assert "unrecognized arguments: --no-such-option" in one_line_error(capsys)


def test_a_file_name_with_a_newline_gives_one_line_naming_it_escaped(tmp_path, capsys):
    bad = write(tmp_path, WORLD.replace("size = [6.0, 5.0]", "size = [6.0, -5.0]"), "new\nline.toml")
    assert cli.main(["check", str(bad)]) == 2
    line = one_line_error(capsys)
    assert "new\\nline.toml: size[1]: must be positive" in line


def test_an_accepted_odd_file_name_is_escaped_in_the_summary_line(tmp_path, capsys):
    good = write(tmp_path, name="tab\there.toml")
    assert cli.main(["check", str(good)]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1 and "tab\\there.toml: tab\\there: 6 x 5 m" in out


def test_a_100000_character_key_gives_a_short_line(tmp_path, capsys):
    path = write(tmp_path, WORLD + "k" * 100_000 + " = 1\n")
    assert cli.main(["check", str(path)]) == 2
    line = one_line_error(capsys)
    assert len(line) < 500 and "...kkk" in line and "unknown field" in line


def test_a_name_too_long_for_the_system_is_one_line_in_every_command(tmp_path, capsys):
    long = str(tmp_path / ("y" * 300))
    (tmp_path / "m.yaml").write_text(f"image: {'y' * 300}.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n")
    for argv, expected in (
        (["check", long + ".toml"], "cannot be read (File name too long)"),
        (["run", str(write(tmp_path)), "--mode", "grid", "--out", long + ".json"], "(File name too long)"),
        (["import", str(tmp_path / "m.yaml"), "--start", "0,0", "--goal", "1,1", "-o", str(tmp_path / "w.toml")], "no such image file"),
        (["bench", long + ".toml", "--mode", "grid"], "no such world file or folder"),
    ):
        assert cli.main(argv) == 2
        line = one_line_error(capsys)
        assert expected in line and len(line) <= 510, line


# --------------------------------------------------------------------------- outputs checked before the run


@pytest.mark.parametrize("argv", [
    ["run", "{world}", "--mode", "grid", "--out", "{blocker}/r.json"],
    ["run", "{world}", "--record", "{blocker}/r.mp4"],
    ["run", "{world}", "--plot", "{blocker}/sub/r.png"],
    ["run", "{world}", "--rerun", "{blocker}/r.rrd"],
    ["import", "{map}", "--start", "0,0", "--goal", "2,0", "-o", "{blocker}/w.toml"],
    ["bench", "{world}", "--mode", "grid", "--planners", "rna", "--workers", "0", "--out", "{blocker}/bench"],
], ids=["run --out", "run --record", "run --plot", "run --rerun", "import -o", "bench --out"])
def test_an_unwritable_output_is_refused_in_one_line_before_anything_runs(tmp_path, capsys, monkeypatch, argv):
    import rna_bullet.bench
    import rna_bullet.episode

    def must_not_run(*a, **k):
        raise AssertionError("the run started before its outputs were checked")

    monkeypatch.setattr(rna_bullet.episode, "run", must_not_run)
    monkeypatch.setattr(rna_bullet.bench, "run_bench", must_not_run)
    blocker = tmp_path / "a_file"
    blocker.write_text("in the way")
    (tmp_path / "m.map").write_text("type octile\nheight 1\nwidth 3\nmap\n...\n")
    fill = {"world": str(write(tmp_path)), "blocker": str(blocker), "map": str(tmp_path / "m.map")}
    assert cli.main([a.format(**fill) for a in argv]) == 2
    assert "a file is in the way" in one_line_error(capsys)


def test_outputs_are_written_whole_and_leave_no_temporaries(tmp_path, capsys):
    out = tmp_path / "deep" / "er" / "r.json"  # folders are created
    assert cli.main(["run", str(write(tmp_path)), "--mode", "grid", "--out", str(out), "--quiet"]) == 0
    assert json.loads(out.read_text())["status"] == "arrived"
    assert temporaries(tmp_path) == []


def test_the_next_run_removes_temporaries_of_dead_processes_only(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True, check=True)
    stale = tmp_path / f"{TEMP_PREFIX}{int(dead.stdout)}-abc-r.json.part"
    alive = tmp_path / f"{TEMP_PREFIX}{os.getppid()}-abc-r.json.part"  # a running process's (this test's parent)
    other = tmp_path / ".r.json.swp"
    for p in (stale, alive, other):
        p.write_text("x")
    assert cli.main(["run", str(write(tmp_path)), "--mode", "grid", "--out", str(tmp_path / "r.json"), "--quiet"]) == 0
    assert not stale.exists() and alive.exists() and other.exists()


def test_own_temporaries_are_named_with_the_pid_and_removed_on_request(tmp_path):
    tmp = temporary_sibling(tmp_path / "x.json")
    assert tmp.name.startswith(f"{TEMP_PREFIX}{os.getpid()}-") and tmp.name.endswith("-x.json.part")
    atomic_write_text(tmp_path / "y.json", "{}")
    assert remove_temporaries(tmp_path, os.getpid()) == [tmp]
    assert [p.name for p in tmp_path.iterdir()] == ["y.json"]


# --------------------------------------------------------------------------- signals


def _children(pid: int) -> list[int]:
    """Processes whose parent is pid (from /proc)."""
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_for(predicate, timeout: float = 60.0, every: float = 0.1) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if predicate():
            return True
        time.sleep(every)
    return False


def _signal_when_started(proc: subprocess.Popen, started, sig: int, what: str) -> list[int]:
    """Wait until ``started()``, note the process's children, send ``sig`` and wait for it to end; returns those children."""
    try:
        assert _wait_for(started), f"{what} never started"
        kids = _children(proc.pid)
        proc.send_signal(sig)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    return kids


def _record(rec: Path) -> subprocess.Popen:
    return subprocess.Popen(EXE + ["run", "default", "--record", str(rec), "--width", "64", "--height", "48"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def test_sigterm_to_run_record_exits_143_and_leaves_no_file_and_no_ffmpeg(tmp_path):
    rec = tmp_path / "rec" / "demo.mp4"
    proc = _record(rec)
    kids = _signal_when_started(proc, lambda: temporaries(rec.parent) and _children(proc.pid), signal.SIGTERM, "the recording")  # + ffmpeg
    assert proc.returncode == 143 and proc.stderr.read().strip().splitlines()[-1] == "terminated"
    assert list(rec.parent.iterdir()) == []  # neither the recording nor its temporary
    assert _wait_for(lambda: not any(_alive(k) for k in kids), timeout=10)


def test_sigkill_to_run_record_leaves_a_temporary_the_next_run_removes(tmp_path):
    rec = tmp_path / "demo.mp4"
    proc = _record(rec)
    kids = _signal_when_started(proc, lambda: temporaries(tmp_path) and _children(proc.pid), signal.SIGKILL, "the recording")
    assert temporaries(tmp_path) and not rec.exists()
    assert _wait_for(lambda: not any(_alive(k) for k in kids), timeout=10)  # ffmpeg ends at the end of its input
    assert cli.main(["run", str(write(tmp_path)), "--mode", "grid", "--out", str(tmp_path / "r.json"), "--quiet"]) == 0
    assert temporaries(tmp_path) == []


def test_an_interrupt_right_after_ffmpeg_forks_leaves_no_ffmpeg_and_no_file(tmp_path, monkeypatch):
    """The window the signal tests hit by chance under load: SIGTERM delivered inside Popen, once ffmpeg is
    forked but before the frame writer owns it. Without deferral the interrupt left ffmpeg orphaned, and it
    wrote its temporary after the cleanup."""
    import imageio_ffmpeg._io as ffio

    from rna_bullet.record.video import Mp4Stream

    forked: list[subprocess.Popen] = []
    real_popen = ffio.subprocess.Popen

    def popen_then_sigterm(cmd, *args, **kwargs):
        proc = real_popen(cmd, *args, **kwargs)
        if "rawvideo" in cmd:  # the writer (not the version probe)
            forked.append(proc)
            signal.raise_signal(signal.SIGTERM)
        return proc

    def terminated(signum, frame):
        raise cli.Terminated()

    monkeypatch.setattr(ffio.subprocess, "Popen", popen_then_sigterm)
    previous = signal.signal(signal.SIGTERM, terminated)
    try:
        with pytest.raises(cli.Terminated):
            Mp4Stream(tmp_path / "demo.mp4", (64, 48), fps=10.0)
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert len(forked) == 1
    assert _wait_for(lambda: forked[0].poll() is not None, timeout=10)
    time.sleep(0.2)  # an orphaned ffmpeg would create its output about now
    assert list(tmp_path.iterdir()) == []


def _bench(tmp_path) -> subprocess.Popen:
    return subprocess.Popen(EXE + ["bench", "default", "maze", "--planners", "rna", "--workers", "2", "--out", str(tmp_path / "b"), "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)


def _workers(pid: int) -> list[int]:
    return [k for k in _children(pid) if "spawn_main" in Path(f"/proc/{k}/cmdline").read_text(errors="replace")]


def test_sigterm_to_bench_stops_its_workers_writes_the_summary_and_exits_143(tmp_path):
    proc = _bench(tmp_path)
    workers: list[int] = []

    def started() -> bool:
        workers[:] = _workers(proc.pid)
        return len(workers) == 2

    kids = _signal_when_started(proc, started, signal.SIGTERM, "the workers")  # the workers + the resource tracker
    assert proc.returncode == 143 and "terminated" in proc.stderr.read()
    assert not any(_alive(k) for k in workers)  # joined before the bench exits
    # multiprocessing's resource tracker ends by itself once the bench's end of its pipe is closed: a moment later
    assert _wait_for(lambda: not any(_alive(k) for k in kids), timeout=10), [k for k in kids if _alive(k)]
    assert (tmp_path / "b" / "summary.md").exists() and temporaries(tmp_path) == []


def test_bench_workers_die_with_a_sigkilled_parent(tmp_path):
    proc = _bench(tmp_path)
    kids = _signal_when_started(proc, lambda: len(_workers(proc.pid)) == 2, signal.SIGKILL, "the workers")
    assert _wait_for(lambda: not any(_alive(k) for k in kids), timeout=15), [k for k in kids if _alive(k)]


# --------------------------------------------------------------------------- edge cases of the run result


@pytest.mark.parametrize("mode", ["grid", "physics"])
def test_a_world_with_nothing_in_it_reports_min_clearance_as_the_distance_to_the_field_edge(tmp_path, mode):
    out = tmp_path / "r.json"
    assert cli.main(["run", str(write(tmp_path)), "--mode", mode, "--out", str(out), "--quiet"]) == 0
    d = json.loads(out.read_text())
    xy = [(s[1], s[2]) for s in d["trajectory"]]
    edge = min(min(x, y, 6.0 - x, 5.0 - y) for x, y in xy)
    assert isinstance(d["min_clearance"], float) and d["min_clearance"] == pytest.approx(edge - d["robot_radius"], abs=1e-9)


@pytest.mark.parametrize("mode", ["grid", "physics"])
def test_start_equals_goal_gives_a_trajectory_of_two_samples(tmp_path, mode):
    from rna_bullet.result import validate_result_dict

    out = tmp_path / "r.json"
    world = write(tmp_path, WORLD.replace("goal = [5.25, 4.25]", "goal = [0.75, 0.75]"))
    assert cli.main(["run", str(world), "--mode", mode, "--out", str(out), "--quiet"]) == 0
    d = json.loads(out.read_text())
    assert d["status"] == "arrived" and len(d["trajectory"]) == 2 and d["trajectory"][0] == d["trajectory"][1]
    assert validate_result_dict(d) == []


def test_a_physics_episode_that_fails_while_being_built_is_an_error_result_and_leaks_no_client(tmp_path, monkeypatch):
    import pybullet as p

    from rna_bullet.episode import run
    from rna_bullet.result import validate_result_dict
    from rna_bullet.sim import backend
    from rna_bullet.world import load_world

    clients = []
    real = backend.Simulation

    def recording_simulation(*a, **k):
        sim = real(*a, **k)
        clients.append(sim.client)
        return sim

    def broken_lidar(*a, **k):
        raise RuntimeError("no lidar today")

    monkeypatch.setattr(backend, "Simulation", recording_simulation)
    monkeypatch.setattr(backend, "Lidar", broken_lidar)
    result = run(load_world(write(tmp_path)), mode="physics")  # (no gc.collect: closed when the exception is dropped)
    assert result.status == "error" and result.message == "RuntimeError: no lidar today"
    assert validate_result_dict(result.to_dict()) == []
    assert clients and not p.getConnectionInfo(clients[0])["isConnected"]


def test_the_run_api_refuses_a_negative_seed_in_every_mode(tmp_path):
    from rna_bullet.episode import run
    from rna_bullet.world import load_world

    world = load_world(write(tmp_path))
    for mode in ("grid", "physics"):
        with pytest.raises(ValueError, match="seed must be a whole number >= 0"):
            run(world, seed=-1, mode=mode)
