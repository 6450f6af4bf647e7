"""summary.html (rna_bullet/bench/page.py): written for every bench, one entry per run, names escaped, no network,
same runs same bytes; and in a headless Chromium its script runs without an error and replays a run."""

from __future__ import annotations

import base64
import csv
import dataclasses
import html
import json
import re
import subprocess
import time
from html.parser import HTMLParser
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from rna_bullet import bench
from rna_bullet.bench import page
from rna_bullet.record.plot import MOVER_C, ROBOT_C
from rna_bullet.world import SHIPPED_WORLDS

HOSTILE = '</script><script>alert(1);document.documentElement.dataset.pwned=1</script><img src=x onerror="alert(2)">&amp;'
HOSTILE_TAG = '<b title="x">tag</b>&'
SHIPPED = [SHIPPED_WORLDS / "bench" / f"{n}.toml" for n in ("maze_0", "dynamic_open_2")]


@pytest.fixture(scope="module")
def tiny_bench(tmp_path_factory):
    """Two shipped worlds (boxes; movers) and a small one with a hostile name and tag (a box, a cylinder, no walls),
    rna and dstar-lite in grid mode, in this process: a few seconds."""
    root = tmp_path_factory.mktemp("page")
    hostile = root / "hostile.toml"
    hostile.write_text(f"name = {json.dumps(HOSTILE)}\ntags = [{json.dumps(HOSTILE_TAG)}]\nsize = [5.0, 4.0]\nwalls = false\n"
                       "start = [0.75, 1.25]\ngoal = [4.25, 2.75]\ntime_limit = 30.0\n"
                       "[[box]]\ncenter = [2.5, 1.75]\nsize = [0.5, 1.5]\n[[cylinder]]\ncenter = [3.5, 1.0]\nradius = 0.3\n")
    paths = [*map(str, SHIPPED), str(hostile)]
    report = bench.bench_command(paths, planners="rna,dstar-lite", mode="grid", out=str(root / "out"), workers=0, progress=False)
    return report, paths


def _page(report) -> str:
    return report.summary_html.read_text(encoding="utf-8")


def _data(text: str) -> dict:
    block = re.search(r'<script type="application/json" id="bench-data">(.*?)</script>', text, re.DOTALL)
    assert block is not None
    return json.loads(block.group(1))


class _Tables(HTMLParser):
    """The text of every cell of every table, by the table's id: {id: [[cell, ...], ...]} (header row first)."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tables: dict[str, list[list[str]]] = {}
        self._table = None
        self._cell = None

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self._table = dict(attrs)["id"]
            self.tables[self._table] = []
        elif tag == "tr" and self._table:
            self.tables[self._table].append([])
        elif tag in ("td", "th") and self._table:
            self._cell = ""

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.tables[self._table][-1].append(self._cell)
            self._cell = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data


def test_every_bench_writes_summary_html_with_results_csv_as_its_table_and_one_replay_per_run(tiny_bench):
    report, _ = tiny_bench
    assert report.summary_html == report.out / "summary.html" and report.summary_html.is_file()
    text = _page(report)
    n = len(report.results)
    assert n == 6
    assert re.findall(r'<tr data-run="(\d+)">', text) == [str(k) for k in range(n)]
    parser = _Tables()
    parser.feed(text)
    with open(report.csv, newline="", encoding="utf-8") as f:
        assert parser.tables["runs-table"] == list(csv.reader(f))  # header and rows, cell for cell, names read as written
    assert [row[0] for row in parser.tables["planners-table"]] == ["planner", "rna", "dstar-lite"]
    data = _data(text)
    assert [r["world"] for r in data["runs"]] == [r.world for r in report.results]
    for run, result in zip(data["runs"], report.results):
        traj = result.trajectory_array()
        assert len(run["t"]) == len(traj)
        assert (run["x"][-1], run["y"][-1]) == (round(traj[-1, 1], 3), round(traj[-1, 2], 3))
    worlds = bench.make_jobs(bench.find_worlds(tiny_bench[1]), ["rna"], 1, "grid")[1]
    assert set(data["worlds"]) == set(worlds)
    for name, w in worlds.items():
        shown = data["worlds"][name]
        assert (len(shown["boxes"]), len(shown["cylinders"]), len(shown["movers"])) == (len(w.boxes), len(w.cylinders), len(w.movers))
        assert shown["wall"] == (0.2 if w.walls else 0.0)
        end = max(r.sim_time for r in report.results if r.world == name)
        for m, mover in zip(shown["movers"], w.movers):  # sampled every MOVER_DT until the last run's end
            assert len(m["xy"]) // 2 * page.MOVER_DT >= end
            np.testing.assert_allclose(m["xy"][2 * 37: 2 * 37 + 2], mover.position(37 * page.MOVER_DT), atol=5e-4)
    assert base64.b64encode(report.summary_png.read_bytes()).decode() in text  # the figure, embedded


def test_a_hostile_world_name_and_tag_are_escaped_and_never_raw(tiny_bench):
    text = _page(tiny_bench[0])
    for raw in (HOSTILE, HOSTILE_TAG, "<script>alert", "<img src=x", "<b title"):
        assert raw not in text
    assert html.escape(HOSTILE) in text and html.escape(HOSTILE_TAG) in text  # in the tables and the run's select box
    assert text.count("<script") == text.count("</script>") == 3  # the page's own three: errors, data, replay
    data = _data(text)
    assert HOSTILE in {r["world"] for r in data["runs"]} and HOSTILE in data["worlds"]  # and the JSON gives it back whole


def test_the_page_needs_no_network(tiny_bench):
    text = _page(tiny_bench[0])
    assert not re.search(r"\b(src|href)\s*=\s*[\"']?\s*(https?:)?//", text, re.IGNORECASE)
    assert re.findall(r"\bsrc\s*=\s*\"([^\"]{0,21})", text) == ["data:image/png;base64"]  # the figure alone
    assert not re.search(r"<link\b|@import|url\(", text, re.IGNORECASE)


def test_the_same_runs_give_the_same_page_byte_for_byte(tiny_bench):
    report, paths = tiny_bench
    before = report.summary_html.read_bytes()
    jobs, worlds = bench.make_jobs(bench.find_worlds(paths), ["rna", "dstar-lite"], 1, "grid")
    bench.write_reports(jobs, worlds, report.out)
    assert report.summary_html.read_bytes() == before
    assert not [p.name for p in report.out.iterdir() if p.name.startswith(".")]  # written to a temporary, renamed


def test_a_long_trajectory_is_thinned_for_the_page_keeping_its_first_and_last_pose(tiny_bench):
    result = tiny_bench[0].results[0]
    n = 3 * page.MAX_FRAMES + 7
    long = dataclasses.replace(result, trajectory=tuple((0.01 * k, 0.001 * k, 1.0, 0.0) for k in range(n)))
    run = page.run_data(long)
    assert len(run["t"]) == page.MAX_FRAMES
    assert (run["t"][0], run["t"][-1], run["x"][-1]) == (0.0, round(0.01 * (n - 1), 3), round(0.001 * (n - 1), 3))
    assert run["t"] == sorted(set(run["t"]))


# ----------------------------------------------------------------------------- in a browser

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--window-size=1200,900"]


def _chromium(chromium: str, profile: Path, *args: str) -> subprocess.CompletedProcess:
    """Chromium, headless, with a fresh profile; never more than a minute."""
    return subprocess.run([chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args], capture_output=True, text=True,
                          timeout=60, check=False)


def _rgb(colour: str) -> np.ndarray:
    return np.array([int(colour[k:k + 2], 16) for k in (1, 3, 5)])


def _near(image: np.ndarray, rgb: np.ndarray, tolerance: int = 12) -> int:
    """How many pixels are within ``tolerance`` of ``rgb`` in every channel."""
    return int(np.all(np.abs(image[..., :3].astype(int) - rgb) <= tolerance, axis=-1).sum())


@pytest.mark.needs_browser
def test_in_chromium_the_page_runs_without_an_error_and_replays_a_run_among_movers(tiny_bench, chromium, tmp_path):
    report, _ = tiny_bench
    k = next(i for i, r in enumerate(report.results) if r.world == "dynamic_open_2")
    url = f"{report.summary_html.resolve().as_uri()}#run={k}&t=end"
    t0 = time.monotonic()
    dom = _chromium(chromium, tmp_path / "profile-dom", "--enable-logging=stderr", "--v=0", "--dump-dom", url)
    assert dom.returncode == 0, dom.stderr[-2000:]
    body = re.search(r"<body([^>]*)>", dom.stdout)
    assert body is not None, dom.stdout[:500]
    marks = dict(re.findall(r'data-([a-z]+)="([^"]*)"', body.group(1)))
    assert marks.get("ready") == "1", marks  # the script ran to its end
    assert marks["run"] == str(k) and int(marks["frames"]) >= 1  # the address chose the run, and a frame was drawn
    assert float(marks["t"]) == pytest.approx(report.results[k].sim_time, abs=1e-3)  # at its end
    assert "data-errors" not in dom.stdout and "data-pwned" not in dom.stdout
    assert re.search(r'<pre id="errors" hidden=""></pre>', dom.stdout)
    console = [ln for ln in dom.stderr.splitlines() if "CONSOLE" in ln or "Uncaught" in ln]
    assert not console, console

    shot = tmp_path / "replay.png"
    run = _chromium(chromium, tmp_path / "profile-shot", f"--screenshot={shot}", url)
    elapsed = time.monotonic() - t0
    assert run.returncode == 0 and shot.is_file(), run.stderr[-2000:]
    image = iio.imread(shot)
    assert image.shape[:2] == (900, 1200)
    assert _near(image, _rgb(ROBOT_C)) > 400  # the way driven, 3 px wide, and the robot
    assert _near(image, 0.75 * _rgb(MOVER_C) + 0.25 * 255, 6) > 300  # two movers' discs (their red, 0.75 over white)
    assert len(np.unique(image[..., :3].reshape(-1, 3), axis=0)) > 50
    assert elapsed < 60
