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

