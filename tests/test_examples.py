"""Every script in examples/ runs as a user runs it (a fresh process, a folder of its own) and does what it says."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from rna_bullet.result import validate_result_dict
from rna_bullet.world import load_world

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_example(name: str, folder: Path) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, str(EXAMPLES / name), str(folder / "out")], cwd=folder, capture_output=True, text=True,
                          timeout=600, check=False)
    assert proc.returncode == 0, f"examples/{name}:\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
    return proc


def test_every_example_is_tested_here():
    tested = {"run_and_plot.py", "compare_planners.py", "import_ros_map.py", "dask_sweep.py",
              "own_planner.py", "navenv_episode.py"}
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


def test_run_and_plot_arrives_and_writes_the_result_and_the_picture(tmp_path):
    run_example("run_and_plot.py", tmp_path)
    result = json.loads((tmp_path / "out" / "crossing.json").read_text())
    assert validate_result_dict(result) == [] and result["status"] == "arrived" and result["mode"] == "physics"
    assert result["predicted_collisions"] > 0 and not result["collisions"]
    assert (tmp_path / "out" / "crossing.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_compare_planners_benches_a_folder_and_rna_paper_alone_is_trapped_by_the_u(tmp_path):
    run_example("compare_planners.py", tmp_path)
    rows = list(csv.DictReader((tmp_path / "out" / "compare" / "results.csv").open()))
    assert len(rows) == 4 * 4 and {r["mode"] for r in rows} == {"grid"}
    status = {(r["world"], r["planner"]): r["status"] for r in rows}
    assert status.pop(("u_trap", "rna-paper")) == "timeout"  # the paper's sub-goal rule cycles in the U (docs/algorithm.md 3.1)
    assert set(status.values()) == {"arrived"}
    assert all(float(r["length_ratio"]) >= 1.0 - 1e-9 for r in rows if r["length_ratio"])  # none shorter than the A* optimum
    assert (tmp_path / "out" / "compare" / "summary.png").is_file()


def test_import_ros_map_writes_a_world_that_loads_and_drives_it(tmp_path):
    proc = run_example("import_ros_map.py", tmp_path)
    world = load_world(tmp_path / "out" / "ros_map.toml")
    assert world.size == (4.0, 4.0) and world.cell == 0.25 and len(world.boxes) == 1
    assert world.boxes[0].size == (3.0, 0.5)  # the wall, y 1.9 to 2.1 m, on the 0.25 m grid: the two rows of cells it touches
    assert world.start_cell == (2, 2) and world.goal_cell == (2, 14)  # (-1.5, -1.5) and (-1.5, 1.5) shifted by (2, 2)
    assert "status='arrived'" in proc.stdout


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_dask_sweep_runs_every_visual_range_on_a_local_cluster(tmp_path):
    proc = run_example("dask_sweep.py", tmp_path)
    rows = list(csv.DictReader((tmp_path / "out" / "sweep" / "results.csv").open()))
    assert sorted((r["world"], r["planner"]) for r in rows) == sorted(
        (f"u_trap_vr{r:02d}", p) for r in (3, 6, 10, 14) for p in ("rna", "rna-paper"))
    rna = {r["world"]: r for r in rows if r["planner"] == "rna"}
    assert all(r["status"] == "arrived" for r in rna.values())
    for vr in (3, 6, 10, 14):
        assert load_world(tmp_path / "out" / "sweep_worlds" / f"u_trap_vr{vr:02d}.toml").robot.visual_range == vr
    assert "14 cells" in proc.stdout


def _run_script(name: str, *args: str) -> str:
    proc = subprocess.run([sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, f"examples/{name}:\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


def test_own_planner_is_registered_by_name_and_arrives_on_the_open_field_in_both_modes():
    lines = _run_script("own_planner.py", "open_field").strip().splitlines()
    assert len(lines) == 2 and all("greedy" in line and "arrived" in line for line in lines), lines


def test_navenv_episode_driven_by_the_planner_ends_in_arrival():
    out = _run_script("navenv_episode.py", "--planner", "--world", "open_field")
    assert ": arrived," in out, out


@pytest.mark.parametrize(("example", "missing", "extra"), [("navenv_episode.py", "gymnasium", "[gym]"), ("dask_sweep.py", "distributed", "[cluster]")])
def test_an_example_whose_extra_is_missing_says_which_in_one_line(example, missing, extra):
    """Run as a newcomer without the extra would: the package import fails, the example says how to install it."""
    block = f"import sys, runpy; sys.modules[{missing!r}] = None; sys.argv = [{example!r}]; runpy.run_path({str(EXAMPLES / example)!r}, run_name='__main__')"
    proc = subprocess.run([sys.executable, "-c", block], check=False, capture_output=True, text=True, timeout=120)
    err = proc.stderr.strip().splitlines()
    assert proc.returncode != 0 and len(err) == 1, proc.stderr
    assert "Traceback" not in proc.stderr and f"pip install 'rna_bullet{extra}'" in err[0]
