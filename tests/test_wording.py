"""What the program prints reads as English: counts agree with their noun, a misspelt planner gets a guess,
and a bench without noisy worlds says nothing of seeds on none."""

from __future__ import annotations

import textwrap

import pytest

from rna_bullet.cli import main
from rna_bullet.text import counted, did_you_mean

ONE_OF_EACH = """
    name = "one_of_each"
    size = [6.0, 4.0]
    start = [0.75, 0.75]
    goal = [5.25, 3.25]
    [[box]]
    center = [3.0, 1.0]
    size = [0.5, 0.5]
    [[cylinder]]
    center = [2.0, 3.0]
    radius = 0.2
    [[mover]]
    radius = 0.2
    path = [[4.5, 0.5], [4.5, 3.5]]
    speed = 0.2
"""


def test_counts_take_the_singular_for_one_and_the_plural_otherwise():
    assert [counted(n, "box", "boxes") for n in (0, 1, 2)] == ["0 boxes", "1 box", "2 boxes"]
    assert counted(1, "mover") == "1 mover" and counted(3, "world") == "3 worlds"


def test_check_names_one_box_one_cylinder_one_mover(tmp_path, capsys):
    world = tmp_path / "w.toml"
    world.write_text(textwrap.dedent(ONE_OF_EACH))
    assert main(["check", str(world)]) == 0
    assert "1 box, 1 cylinder, 1 mover" in capsys.readouterr().out


@pytest.mark.parametrize("typo", ["rna_paper", "dstar_lite", "astar"])
def test_a_misspelt_planner_gets_a_guess_in_one_line(typo, tmp_path, capsys):
    world = tmp_path / "w.toml"
    world.write_text(textwrap.dedent(ONE_OF_EACH))
    assert main(["run", str(world), "--planner", typo, "--mode", "grid", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "did you mean" in err[0], err
    assert did_you_mean("rna_paper", ["rna", "rna-paper"]).startswith("did you mean rna-paper")
    assert did_you_mean("zzz", ["rna", "rna-paper"]) == ""


def test_a_bench_of_seed_independent_runs_says_nothing_of_seeds_on_no_world(tmp_path):
    world = tmp_path / "worlds" / "w.toml"
    world.parent.mkdir()
    world.write_text(textwrap.dedent(ONE_OF_EACH))
    out = tmp_path / "out"
    assert main(["bench", str(world.parent), "--planners", "rna", "--mode", "grid", "--out", str(out), "--quiet"]) == 0
    md = (out / "summary.md").read_text()
    assert "Over seeds" in md and "0 worlds" not in md and "Seeds -" not in md
    assert "1 world whose runs do not depend on the seed" in md



def test_the_robots_radius_reads_as_its_urdf_gives_it_not_with_float_noise(tmp_path):
    from rna_bullet.robot_model import MODELS, RobotModel, load_model

    disc = RobotModel.from_urdf()  # its chassis and wheels sum to 0.15 + 0.02 in floats: 0.17000000000000004
    assert repr(disc.footprint_radius) == "0.17"
    for name in MODELS:
        model = load_model(name)
        for value in (model.footprint_radius, *model.outline.offset, model.outline.length, model.outline.width):
            assert value == round(value, 9)  # nanometres, no float noise
    out = tmp_path / "r.json"
    assert main(["run", "corridor", "--mode", "grid", "--out", str(out), "--quiet"]) in (0, 1)
    assert '"robot_radius": 0.17,' in out.read_text()


def test_one_run_on_one_world_reads_in_the_singular(tmp_path):
    from rna_bullet.bench.report import BenchReport, report_line, rows_for, summary_markdown
    from rna_bullet.result import RunResult

    out = tmp_path / "r.json"
    main(["run", "corridor", "--mode", "grid", "--out", str(out), "--quiet"])
    result = RunResult.load(out)
    line = report_line(BenchReport(out=tmp_path, executed=1, results=[result]))
    assert ": 1 run (1 run now, 0 already done): 1 arrived;" in line and line.endswith("summary.md, summary.html")
    assert "\n1 run on 1 world, mode grid." in summary_markdown(rows_for([result], {}), ["rna"])
    assert ", 0 predicted collisions, " in result.summary_line()
