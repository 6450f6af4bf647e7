"""``run --rerun FILE.rrd``: a real run written to a Rerun recording, read back and checked against the loop it observed;
an interrupted run leaves no file; without rerun-sdk the option is one line naming the extra (record/rerun.py)."""

from __future__ import annotations

import io
import sys
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from rerun.chunk import RrdReader  # rerun-sdk: the [viz] extra, in [dev] too

import rna_bullet
from rna_bullet import cli
from rna_bullet.episode import RunConfig
from rna_bullet.io import TEMP_PREFIX
from rna_bullet.record.decisions import DecisionLog
from rna_bullet.record.rerun import TIMELINE, RerunRecorder, nanoseconds

# A box, a cylinder and a mover that paces across the robot's way, close enough for the lidar to track it.
WORLD = """
name = "rerun_check"
size = [6.0, 4.0]
start = [0.75, 2.25]
goal = [5.25, 2.25]

[[box]]
center = [3.0, 3.5]
size = [1.0, 0.5]

[[cylinder]]
center = [4.5, 0.75]
radius = 0.3

[[mover]]
radius = 0.25
path = [[2.25, 0.5], [2.25, 3.0]]
speed = 0.4
"""


@pytest.fixture
def world(tmp_path):
    path = tmp_path / "w.toml"
    path.write_text(textwrap.dedent(WORLD))
    return rna_bullet.load_world(path)


@dataclass
class Entity:
    static: bool = False
    times: list[int] = field(default_factory=list)  # sim_time of each row, nanoseconds
    rows: list[dict] = field(default_factory=list)


def read_back(path: Path) -> dict[str, Entity]:
    """Every entity of a recording, with its sim_time rows (or static)."""
    entities: dict[str, Entity] = {}
    for chunk in RrdReader(path).stream():
        batch = chunk.to_record_batch()
        entity = entities.setdefault(chunk.entity_path, Entity())
        if chunk.is_static:
            entity.static = True
        elif TIMELINE in batch.schema.names:
            entity.times.extend(batch.column(TIMELINE).cast("int64").to_pylist())
            names = [n for n in batch.schema.names if ":" in n]
            entity.rows.extend(dict(zip(names, row)) for row in zip(*(batch.column(n).to_pylist() for n in names)))
    for entity in entities.values():  # chunks need not come in time order
        order = sorted(range(len(entity.times)), key=entity.times.__getitem__)
        entity.times = [entity.times[k] for k in order]
        entity.rows = [entity.rows[k] for k in order]
    return entities


class Watch:
    """An observer beside the recorder: the times of the views it was handed, the scans and tracks it saw."""

    def __init__(self):
        self.times: list[int] = []
        self.scans: list = []
        self.tracked = 0

    def on_tick(self, view) -> None:
        self._see(view)

    def on_end(self, view, result) -> None:
        self._see(view)

    def _see(self, view) -> None:
        self.times.append(int(nanoseconds(view.t).astype("int64")))
        if view.scan is not None and (not self.scans or view.scan is not self.scans[-1]):
            self.scans.append(view.scan)
        self.tracked += bool(view.tracks)


@pytest.mark.parametrize("mode", ["physics", "grid"])
def test_a_recorded_run_reads_back_with_its_entities_one_time_step_per_tick_and_one_entry_per_decision(tmp_path, world, mode):
    config = RunConfig(time_limit=4.0)
    plain = rna_bullet.run(world, mode=mode, config=config)
    watch, log = Watch(), io.StringIO()
    recorder = RerunRecorder(tmp_path / "run.rrd", world)
    result = rna_bullet.run(world, mode=mode, config=config, observers=[watch, recorder, DecisionLog(world, log)])
    assert result.trajectory == plain.trajectory  # it only reads
    assert (tmp_path / "run.rrd").is_file() and not list(tmp_path.glob(f"{TEMP_PREFIX}*"))

    got = read_back(tmp_path / "run.rrd")
    static = {"/world/field", "/world/obstacles/walls", "/world/obstacles/boxes", "/world/obstacles/cylinders", "/world/start", "/world/goal"}
    assert all(got[e].static for e in static), sorted(got)
    per_tick = ("/robot/pose", "/robot/footprint", "/robot/speed", "/world/movers")
    per_decision = ("/log/decisions", "/plan/vd", "/plan/path", "/plan/subgoal", "/plan/temporary", "/plan/predicted")
    assert set(per_tick + per_decision + ("/map/memory", "/tracks/estimates", "/tracks/predicted", "/robot/trajectory", "/log/run")) <= set(got)

    # the spawn (t = 0) and every view the loop handed its observers: one row each, at that view's simulated time
    assert watch.times[0] > 0 and len(watch.times) == recorder.ticks + 1
    for e in per_tick:
        assert got[e].times == [0, *watch.times], e
    # one entry per decision of the result, each at a time the robot's pose was logged (where it was made)
    lines = [row["TextLog:text"][0] for row in got["/log/decisions"].rows]
    assert len(lines) == result.decisions > 1 and lines == log.getvalue().splitlines()
    for e in per_decision:
        assert got[e].times == got["/log/decisions"].times, e
    assert set(got["/log/decisions"].times) <= set(got["/robot/pose"].times) and got["/log/decisions"].times[0] == 0
    assert 1 <= len(set(got["/map/memory"].times)) <= result.decisions + 1
    assert watch.tracked and got["/tracks/estimates"].times  # the mover was tracked, and so logged
    if mode == "physics":
        assert len(got["/sensor/scan"].times) == len(watch.scans) > 1
    else:
        assert "/sensor/scan" not in got  # the grid world has no lidar
    assert got["/robot/trajectory"].times == [watch.times[-1]] and got["/log/run"].rows[0]["TextLog:text"] == [result.summary_line()]


def test_an_interrupted_run_leaves_neither_the_recording_nor_its_temporary(tmp_path, world):
    class CtrlC:
        def __init__(self):
            self.ticks = 0

        def on_tick(self, view):
            self.ticks += 1
            if self.ticks == 3:
                raise KeyboardInterrupt

        def on_end(self, view, result):
            pass

    recorder = RerunRecorder(tmp_path / "run.rrd", world)
    with pytest.raises(KeyboardInterrupt):
        rna_bullet.run(world, mode="grid", observers=[recorder, CtrlC()])
    assert list(tmp_path.iterdir()) == [tmp_path / "w.toml"]


def test_run_rerun_on_the_command_line_writes_the_recording(tmp_path, world, capsys):
    out = tmp_path / "deep" / "run.rrd"  # folders are created, as for --record
    assert cli.main(["run", world.source, "--mode", "grid", "--rerun", str(out), "--quiet"]) == 0
    assert {"/robot/pose", "/map/memory", "/plan/path", "/log/decisions"} <= set(read_back(out))
    assert capsys.readouterr().err == ""


def _refused_before_running(monkeypatch, capsys, argv) -> str:
    import rna_bullet.episode

    def must_not_run(*a, **k):
        raise AssertionError("the run started")

    monkeypatch.setattr(rna_bullet.episode, "run", must_not_run)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


def test_without_rerun_sdk_run_rerun_says_which_extra_to_install_in_one_line(tmp_path, world, monkeypatch, capsys):
    import rna_bullet.record

    monkeypatch.setitem(sys.modules, "rerun", None)  # as if rerun-sdk were not installed
    monkeypatch.delitem(sys.modules, "rna_bullet.record.rerun")
    monkeypatch.delattr(rna_bullet.record, "rerun")
    line = _refused_before_running(monkeypatch, capsys, ["run", world.source, "--rerun", str(tmp_path / "r.rrd")])
    assert "pip install 'rna_bullet[viz]'" in line and "--rerun" in line
    assert not (tmp_path / "r.rrd").exists()


def test_a_rerun_file_not_ending_in_rrd_is_refused_in_one_line(tmp_path, world, monkeypatch, capsys):
    line = _refused_before_running(monkeypatch, capsys, ["run", world.source, "--rerun", str(tmp_path / "r.mp4")])
    assert "--rerun" in line and "must end in .rrd" in line
