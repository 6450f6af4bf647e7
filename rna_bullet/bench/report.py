"""Benchmark reports: results.csv, summary.md, summary.png and summary.html (:mod:`.page`) from the runs' JSON files.

Every number of a run is read from its result (docs/results.md); the length ratio is
against the A* optimum of :func:`.jobs.oracle_length`, the score BARN's
(:func:`.jobs.barn_score`); summary.md has a table over seeds per planner and category, with how many of
the seeded runs were distinct (:func:`distinct_runs`: same trajectory, same run).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..io import atomic_write_text, markdown_text
from ..record.summary import write_summary_png
from ..result import STATUSES, RunResult, trajectory_id
from ..text import counted
from ..world import World
from .executors import _hms
from .jobs import Job, barn_score, oracle_length, run_config
from .page import Table, write_summary_html

CSV_COLUMNS = (
    "world", "category", "planner", "seed", "mode", "range_sigma", "dropout", "status", "sim_time", "path_length", "optimal_length", "length_ratio",
    "time_ratio", "min_clearance", "planning_ms_p50", "planning_ms_p95", "predicted_collisions", "wall_time", "score", "message",
    "trajectory_id", "barn_status", "barn_time", "barn_ot", "barn_score", "min_mover_distance", "discomfort",
    "evasion_side_changes", "revisits", "clean_length_ratio",
)
#: results.csv's columns taken from a result's ``extras`` (empty where the run has none: no movers, an error).
MOVER_COLUMNS = ("min_mover_distance", "discomfort", "evasion_side_changes")


@dataclass
class BenchReport:
    """What a bench did: how many runs it executed and skipped, and where it wrote."""

    out: Path
    executed: int = 0
    skipped: int = 0
    errors: int = 0
    wall_time: float = 0.0
    interrupted: bool = False
    results: list[RunResult] = field(default_factory=list)
    rows: list[dict] = field(default_factory=list)  # results.csv's rows (rows_for), unformatted

    @property
    def csv(self) -> Path:
        return self.out / "results.csv"

    @property
    def summary_md(self) -> Path:
        return self.out / "summary.md"

    @property
    def summary_png(self) -> Path:
        return self.out / "summary.png"

    @property
    def summary_html(self) -> Path:
        return self.out / "summary.html"


def result_path(out: Path, job: Job) -> Path:
    return Path(out) / "runs" / f"{job.key}.json"


def _existing(path: Path) -> RunResult | None:
    try:
        return RunResult.load(path)
    except (OSError, ValueError, TypeError, KeyError):
        return None  # absent or unreadable: run it (again)


def _fmt(x, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    return f"{x:.{digits}f}" if isinstance(x, float) else str(x)


def csv_cells(row: dict) -> dict[str, str]:
    """A row of :func:`rows_for` as results.csv writes it: floats with 4 digits, empty for None and non-finite."""
    return {k: _fmt(v, 4) if isinstance(v, float) else ("" if v is None else str(v)) for k, v in row.items()}


def _category(world: World | None) -> str:
    if world is None or not world.tags:
        return "other"
    return world.tags[0]


def barn_verdict(result: RunResult, world: World | None):
    """The BARN challenge's verdict on a run (barn.judge on its trajectory, in the world's goal point), or None
    for an error or a world without a [barn] table."""
    from .. import barn

    if result.status == "error" or world is None or world.barn is None:
        return None
    collided = result.status == "collision" or bool(result.collisions)
    return barn.judge(result.trajectory, world.goal, world.barn.reference_length, collided)


def rows_for(results: Sequence[RunResult], worlds: dict[str, World], noise: tuple[float, float] | None = None,
             protocol: str = "standard", clean: dict[tuple[str, str], RunResult] | None = None) -> list[dict]:
    """One CSV row (a dict over CSV_COLUMNS) per result; ``noise``: the bench's --noise (the sensor columns);
    ``protocol`` "barn": the challenge's verdict in the barn_* columns (empty otherwise); ``clean``: the
    noise-free run of a (world, planner), where the bench folder has one (:func:`clean_twins`)."""
    clean = clean or {}
    optimum = {name: oracle_length(w) for name, w in worlds.items()}
    rows = []
    for r in results:
        world = worlds.get(r.world)
        opt = optimum.get(r.world, math.nan)
        ratio = r.path_length / opt if r.status == "arrived" and math.isfinite(opt) and opt > 0 else None
        speed = world.robot.speed if world is not None else math.nan
        score = barn_score(r.status, r.sim_time, opt, speed) if world is not None else 0.0
        time_ratio = r.sim_time / (opt / speed) if ratio is not None and world is not None else None
        sensor = run_config(noise).sensor_for(world) if world is not None and r.mode == "physics" else None
        rows.append({
            "world": r.world, "category": _category(world), "planner": r.planner, "seed": r.seed, "mode": r.mode,
            "range_sigma": None if sensor is None else sensor.range_sigma, "dropout": None if sensor is None else sensor.dropout,
            "status": r.status,
            "sim_time": r.sim_time, "path_length": r.path_length, "optimal_length": opt, "length_ratio": ratio,
            "time_ratio": time_ratio, "min_clearance": None if r.status == "error" else r.min_clearance, "planning_ms_p50": r.planning_ms.get("p50", 0.0),
            "planning_ms_p95": r.planning_ms.get("p95", 0.0), "predicted_collisions": r.predicted_collisions,
            "wall_time": r.wall_time, "score": score, "message": r.message, "trajectory_id": trajectory_id(r),
            "barn_status": None, "barn_time": None, "barn_ot": None, "barn_score": None,
            **{k: (None if r.status == "error" else r.extras.get(k)) for k in MOVER_COLUMNS},
            "revisits": None if r.status == "error" else r.extras.get("revisits"),
            "clean_length_ratio": _clean_ratio(r, clean.get((r.world, r.planner))),
        })
        if protocol == "barn":
            from ..barn import optimal_time

            verdict = barn_verdict(r, world)
            rows[-1].update({"barn_status": "error", "barn_score": 0.0} if verdict is None else
                            {"barn_status": verdict.status, "barn_time": verdict.time, "barn_score": verdict.score,
                             "barn_ot": optimal_time(world.barn.reference_length)})
    return rows


def _clean_ratio(result: RunResult, clean: RunResult | None) -> float | None:
    """The noisy run's driven length over its world's clean run's, when both arrived."""
    if clean is None or clean is result or result.status != "arrived" or clean.status != "arrived" or clean.path_length <= 0:
        return None
    return result.path_length / clean.path_length


def clean_twins(jobs: Sequence[Job], worlds: dict[str, World], out: Path) -> dict[tuple[str, str], RunResult]:
    """For each noisy job's (world, planner), the same world and planner's noise-free run in the bench folder:
    run with ``--noise off`` (or without --noise, on a world whose sensor is clean) into the same OUT before."""
    twins = {}
    for job in jobs:
        world = worlds.get(job.world)
        if job.mode != "physics" or world is None or not run_config(job.noise).sensor_for(world).noisy:
            continue
        candidates = [replace(job, seed=0, noise=(0.0, 0.0))]
        if not world.sensor.noisy:
            candidates.append(replace(job, seed=0, noise=None))
        for twin in candidates:
            if (found := _existing(result_path(out, twin))) is not None:
                twins[(job.world, job.planner)] = found
                break
    return twins


def write_reports(jobs: Sequence[Job], worlds: dict[str, World], out: str | Path) -> tuple[list[RunResult], list[dict]]:
    """results.csv, summary.md, summary.png and summary.html from the JSON files present for these jobs (atomic
    writes); returns those results and their rows (:func:`rows_for`)."""
    out = Path(out)
    results = [r for job in jobs if (r := _existing(result_path(out, job))) is not None]
    protocol = jobs[0].protocol if jobs else "standard"
    rows = rows_for(results, worlds, jobs[0].noise if jobs else None, protocol, clean_twins(jobs, worlds, out))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow(csv_cells(row))
    atomic_write_text(out / "results.csv", buf.getvalue())
    planners = list(dict.fromkeys(j.planner for j in jobs))
    atomic_write_text(out / "summary.md", summary_markdown(rows, planners, expected=len(jobs), protocol=protocol))
    write_summary_png(rows, planners, out / "summary.png")
    write_summary_html(out / "summary.html", results, rows, worlds, Table(PLANNER_COLUMNS, [planner_cells(rows, p) for p in planners]),
                       Table(CSV_COLUMNS, [[csv_cells(row)[c] for c in CSV_COLUMNS] for row in rows]), out / "summary.png",
                       overview(rows, len(jobs), protocol))
    return results, rows


def planner_stats(rows: Sequence[dict], planner: str) -> dict:
    mine = [r for r in rows if r["planner"] == planner]
    counts = {s: sum(r["status"] == s for r in mine) for s in STATUSES}
    ratios = [r["length_ratio"] for r in mine if r["length_ratio"] is not None]
    times = [r["time_ratio"] for r in mine if r["time_ratio"] is not None]
    p50 = [r["planning_ms_p50"] for r in mine if r["status"] != "error"]
    p95 = [r["planning_ms_p95"] for r in mine if r["status"] != "error"]
    revisits = [r["revisits"] for r in mine if r.get("revisits") is not None]
    clean = [r["clean_length_ratio"] for r in mine if r.get("clean_length_ratio") is not None]
    return {
        "revisits_mean": float(np.mean(revisits)) if revisits else None,
        "clean_mean": float(np.mean(clean)) if clean else None, "clean_worst": float(np.max(clean)) if clean else None,
        "runs": len(mine), **counts,
        "time_ratio_mean": float(np.mean(times)) if times else None,
        "ratio_mean": float(np.mean(ratios)) if ratios else None, "ratio_worst": float(np.max(ratios)) if ratios else None,
        "p50_median": float(np.median(p50)) if p50 else None, "p95_median": float(np.median(p95)) if p95 else None,
        "score": float(np.mean([r["score"] for r in mine])) if mine else None,
        "wall": float(sum(r["wall_time"] for r in mine)),
        "ratios": ratios, "p50s": p50,
    }


BARN_STATUSES = ("succeeded", "collided", "timeout", "failed", "error")


def barn_table(rows: Sequence[dict], planners: Sequence[str]) -> list[str]:
    """summary.md's table of the BARN protocol: per planner the challenge's verdicts and its score."""
    out = ["## BARN challenge", "",
           ("The challenge's rules and metric (rna_bullet/barn.py): a run succeeds within 1 m of the goal, fails at any "
            "contact and at 100 s on the clock that starts once the robot has moved 0.1 m; its score is "
            "success · OT / clip(T, 2·OT, 8·OT), OT = the reference path's length / 2 m/s (at most 0.5). "
            "The challenge score is the mean over the runs."), "",
           "| planner | runs | success | collision | timeout | other failure | error | success % | challenge score | T / OT mean (successes) |",
           "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for p in planners:
        mine = [r for r in rows if r["planner"] == p]
        n = {s: sum(r["barn_status"] == s for r in mine) for s in BARN_STATUSES}
        ratios = [r["barn_time"] / r["barn_ot"] for r in mine if r["barn_status"] == "succeeded"]
        out.append(f"| {p} | {len(mine)} | {n['succeeded']} | {n['collided']} | {n['timeout']} | {n['failed']} | {n['error']} "
                   f"| {_fmt(100.0 * n['succeeded'] / len(mine) if mine else None, 1)} "
                   f"| {_fmt(float(np.mean([r['barn_score'] for r in mine])) if mine else None)} "
                   f"| {_fmt(float(np.mean(ratios)) if ratios else None, 2)} |")
    failed = [r for r in rows if r["planner"] in planners and r["barn_status"] != "succeeded"]
    if failed:  # a run may arrive in the standard sense and still fail the challenge (after its 100 s)
        out += ["", "Runs the challenge fails (its verdict; the run's status and message):", ""]
        for r in sorted(failed, key=lambda r: (r["planner"], r["world"], r["seed"])):
            msg = (r["message"] or "").replace("|", "/")
            out.append(f"- {r['planner']} on {r['world']} (seed {r['seed']}): {r['barn_status']} (run: {r['status']}"
                       + (f" - {msg}" if msg else "") + ")")
    return out + [""]


#: The columns of the table per planner (summary.md's first table, summary.html's "Planners").
PLANNER_COLUMNS = ("planner", "runs", "arrived", "collision", "timeout", "unreachable", "error", "length ratio mean", "worst",
                   "time ratio mean", "revisits mean", "length / clean run (mean, worst)", "planning ms p50 (median)", "p95 (median)",
                   "BARN-style score", "wall s")


def planner_cells(rows: Sequence[dict], planner: str) -> list[str]:
    """A planner's row of the table per planner (:data:`PLANNER_COLUMNS`), formatted."""
    s = planner_stats(rows, planner)
    return [planner, *(str(s[k]) for k in ("runs", "arrived", "collision", "timeout", "unreachable", "error")),
            _fmt(s["ratio_mean"]), _fmt(s["ratio_worst"]), _fmt(s["time_ratio_mean"]), _fmt(s["revisits_mean"], 2),
            "-" if s["clean_mean"] is None else f"{_fmt(s['clean_mean'])}, {_fmt(s['clean_worst'])}", _fmt(s["p50_median"], 2),
            _fmt(s["p95_median"], 2), _fmt(s["score"]), _fmt(s["wall"], 0)]


def overview(rows: Sequence[dict], expected: int | None = None, protocol: str = "standard") -> str:
    """The summary's first sentence: how many runs (of how many jobs) on how many worlds, in which mode."""
    modes = sorted({r["mode"] for r in rows})
    worlds = {r["world"] for r in rows}
    return (f"{counted(len(rows), 'run')}{f' of {expected}' if expected is not None and expected != len(rows) else ''} "
            f"on {counted(len(worlds), 'world')}, mode {', '.join(modes) or '-'}"
            f"{', under the BARN challenge protocol' if protocol == 'barn' else ''}.")


def summary_markdown(rows: Sequence[dict], planners: Sequence[str], expected: int | None = None, protocol: str = "standard") -> str:
    lines = ["# Benchmark summary", "", overview(rows, expected, protocol), ""]
    if protocol == "barn":
        lines += barn_table(rows, planners)
    lines.append("| " + " | ".join(PLANNER_COLUMNS) + " |")
    lines.append("|---|" + "---:|" * (len(PLANNER_COLUMNS) - 1))
    for p in planners:
        lines.append("| " + " | ".join(planner_cells(rows, p)) + " |")
    cats = sorted({r["category"] for r in rows})
    if len(cats) > 1:
        lines += ["", "Arrivals by world category (arrived / runs):", ""]
        lines.append("| planner | " + " | ".join(markdown_text(c) for c in cats) + " |")
        lines.append("|---|" + "---:|" * len(cats))
        for p in planners:
            cells = []
            for c in cats:
                mine = [r for r in rows if r["planner"] == p and r["category"] == c]
                cells.append(f"{sum(r['status'] == 'arrived' for r in mine)}/{len(mine)}")
            lines.append(f"| {p} | " + " | ".join(cells) + " |")
    lines += mover_table(rows, planners)
    lines += ["", *seed_table(rows, planners)]
    bad = [r for r in rows if r["status"] != "arrived"]
    if bad:
        lines += ["", "Runs that did not arrive:", ""]
        for r in sorted(bad, key=lambda r: (r["planner"], r["world"], r["seed"])):
            msg = markdown_text(r["message"] or "")
            lines.append(f"- {r['planner']} on {markdown_text(r['world'])} (seed {r['seed']}): {r['status']}" + (f" - {msg}" if msg else ""))
    lines += [
        "",
        ("Length ratio: metres driven / the A* optimum on the true static grid (arrived runs only); time ratio: "
         "simulated time / T_opt (arrived runs only). "
         "BARN-style score: mean over runs of 1[arrived]·T_opt / clip(T, 2·T_opt, 8·T_opt), T_opt = optimum / V_R, "
         "T the run's simulated time (at most 0.5; our own optimum and speed, not the challenge's: `--protocol barn` gives "
         "the challenge's score). Planning times: the median over runs of each run's p50 / p95 per decision."),
    ]
    return "\n".join(lines) + "\n"


def mover_table(rows: Sequence[dict], planners: Sequence[str]) -> list[str]:
    """summary.md's table of the runs with movers: how close the robot came to them, how long it was uncomfortably
    close (CrowdNav's discomfort), and how often its evasion changed side (dithering); empty without movers."""
    with_movers = [r for r in rows if r["min_mover_distance"] is not None]
    if not with_movers:
        return []
    out = ["", "Among movers (the runs of worlds with movers; the judge's true shapes):", "",
           ("| planner | runs | least separation, m: min | p5 | median | discomfort: mean % | runs above 5 % "
            "| evasion side changes: mean | max |"),
           "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for p in planners:
        mine = [r for r in with_movers if r["planner"] == p]
        if not mine:
            continue
        sep = np.array([r["min_mover_distance"] if r["min_mover_distance"] is not None else np.nan for r in mine], dtype=float)
        sep = sep[np.isfinite(sep)]
        disc = np.array([r["discomfort"] or 0.0 for r in mine])
        sides = np.array([r["evasion_side_changes"] or 0 for r in mine])
        out.append(f"| {p} | {len(mine)} | {_fmt(float(sep.min()) if sep.size else None)} "
                   f"| {_fmt(float(np.percentile(sep, 5)) if sep.size else None)} | {_fmt(float(np.median(sep)) if sep.size else None)} "
                   f"| {_fmt(100.0 * float(disc.mean()), 2)} | {int(np.sum(disc > 0.05))} "
                   f"| {_fmt(float(sides.mean()), 2)} | {int(sides.max())} |")
    out += ["", ("Least separation: the least gap between the robot's footprint and a mover's disc over the run (below 0: "
                 "they touched). Discomfort: the share of the run's time the gap was below 0.2 m, CrowdNav's discomfort "
                 "distance. Evasion side changes: how often an evasion from movers went to the other side of the straight way "
                 "to the goal than the one before.")]
    return out


def _seed_independent(row: dict) -> bool:
    """A run the seed does not change (grid world, noise-free sensor): it stands for every seed."""
    return row["mode"] != "physics" or not (row["range_sigma"] or row["dropout"])


def _count(items, noun: str) -> str:
    return counted(len(items), noun)


def per_seed(rows: Sequence[dict]) -> dict[int, list[dict]]:
    """The rows of each seed; a world's seed-independent run (it ran once) counts for every seed."""
    seeds = sorted({r["seed"] for r in rows if not _seed_independent(r)}) or sorted({r["seed"] for r in rows})
    out = {s: [r for r in rows if r["seed"] == s and not _seed_independent(r)] for s in seeds}
    for r in rows:
        if _seed_independent(r):
            for s in seeds:
                out[s].append(r)
    return out


SEED_METRICS = (  # (column, per-seed value from that seed's rows, digits)
    ("arrived %", lambda rs: 100.0 * sum(r["status"] == "arrived" for r in rs) / len(rs), 1),
    ("collision %", lambda rs: 100.0 * sum(r["status"] == "collision" for r in rs) / len(rs), 1),
    ("length ratio", lambda rs: _mean_of(rs, "length_ratio"), 3),
    ("time ratio", lambda rs: _mean_of(rs, "time_ratio"), 3),
    ("BARN-style score", lambda rs: _mean_of(rs, "score"), 3),
)


def _mean_of(rows: Sequence[dict], key: str) -> float | None:
    values = [r[key] for r in rows if r[key] is not None]
    return float(np.mean(values)) if values else None


def seed_spread(rows: Sequence[dict], metric) -> tuple[float, float, float, int] | None:
    """(mean, min, max, seeds) over seeds of a metric computed from each seed's rows; None without a value."""
    values = [v for rs in per_seed(rows).values() if rs and (v := metric(rs)) is not None]
    if not values:
        return None
    return float(np.mean(values)), float(np.min(values)), float(np.max(values)), len(values)


def seed_table(rows: Sequence[dict], planners: Sequence[str]) -> list[str]:
    """summary.md's table over seeds: per planner and category, each metric's mean [min–max] over the seeds, and the
    distinct runs (:func:`distinct_runs`) over the runs."""
    noisy = sorted({r["world"] for r in rows if not _seed_independent(r)})
    fixed = sorted({r["world"] for r in rows if _seed_independent(r)})
    seeds = sorted({r["seed"] for r in rows if not _seed_independent(r)})
    span = "-" if not seeds else (f"{seeds[0]}" if len(seeds) == 1 else f"{seeds[0]}–{seeds[-1]}" if seeds == list(range(seeds[0], seeds[-1] + 1)) else ", ".join(map(str, seeds)))
    said = [f"seeds {span} on {_count(noisy, 'world')} with a noisy sensor"] if noisy else []
    if fixed:
        said.append(f"{_count(fixed, 'world')} whose runs do not depend on the seed (noise-free sensor or grid world) "
                    "ran once, standing for every seed")
    sentence = "; ".join(said)
    text = [("Over seeds: each metric per seed (over the category's worlds), then its mean [min–max] over the seeds."
             + (f" {sentence[0].upper()}{sentence[1:]}." if sentence else ""))]
    cols = [m[0] for m in SEED_METRICS] + ["distinct runs"]
    text += ["", "| planner | category | worlds | seeds | " + " | ".join(cols) + " |", "|---|---|---:|---:|" + "---:|" * len(cols)]
    for p in planners:
        for c in sorted({r["category"] for r in rows if r["planner"] == p}):
            mine = [r for r in rows if r["planner"] == p and r["category"] == c]
            counts = distinct_runs(mine).values()
            distinct, runs = sum(d for d, _ in counts), sum(n for _, n in counts)
            cells, n_seeds = [], 0
            for _, metric, digits in SEED_METRICS:
                st = seed_spread(mine, metric)
                if st is None:
                    cells.append("")
                    continue
                mean, lo, hi, n_seeds = st
                cells.append(_fmt(mean, digits) + (f" [{_fmt(lo, digits)}–{_fmt(hi, digits)}]" if n_seeds > 1 else ""))
            cells.append(f"{distinct}/{runs}")
            text.append(f"| {p} | {markdown_text(c)} | {len({r['world'] for r in mine})} | {n_seeds} | " + " | ".join(cells) + " |")
    text += ["", ("Distinct runs: the number of different trajectories among each world's runs (two runs are the same when "
                  "their trajectories are equal sample for sample: results.csv's trajectory_id), summed over the category's "
                  "worlds, over the number of runs; a world that ran once counts as one run. Runs of one world with the same "
                  "trajectory are copies, not trials: the spread over seeds is then narrower than it looks.")]
    return text


def distinct_runs(rows: Sequence[dict]) -> dict[tuple[str, str, str], tuple[int, int]]:
    """Per (planner, world, mode): (distinct trajectories, runs) among its rows. A noisy sensor makes the seeds
    different draws of the noise, not necessarily different runs (the noise changes a run only where it changes a
    decision); a world that ran once because the seed could not matter is one run, (1, 1)."""
    ids: dict[tuple[str, str, str], list[str]] = {}
    for r in rows:
        ids.setdefault((r["planner"], r["world"], r["mode"]), []).append(r["trajectory_id"])
    return {key: (len(set(v)), len(v)) for key, v in ids.items()}


def copies_note(rows: Sequence[dict]) -> str | None:
    """One line for the user when some seeded runs drove the same trajectory as another seed of their world, else None."""
    counts = distinct_runs([r for r in rows if not _seed_independent(r)]).values()
    seeded = sum(n for _, n in counts)
    copies = seeded - sum(d for d, _ in counts)
    if not copies:
        return None
    return (f"note: {copies} of {counted(seeded, 'seeded run')} drove the same trajectory as another seed of their world "
            "(copies, not trials); see summary.md 'distinct runs'")


def report_line(report: BenchReport) -> str:
    counts = {s: sum(r.status == s for r in report.results) for s in STATUSES}
    told = ", ".join(f"{n} {s}" for s, n in counts.items() if n)
    return (f"{report.out}: {counted(len(report.results), 'run')} ({report.executed} run now, {report.skipped} already done): {told or 'none'}; "
            f"wall {_hms(report.wall_time)}; {report.summary_md}, {report.summary_html.name}")
