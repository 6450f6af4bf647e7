"""A bench folder's outcomes per planner and world category: counts by status, mean time to goal, recoveries.

    .venv/bin/python scripts/bench_table.py OUT [OUT ...]

Reads what ``rna-bullet bench`` wrote (``OUT/results.csv`` and the run files
``OUT/runs/*.json``, docs/results.md) and prints one markdown table per folder:
per planner and category the runs, arrivals, collisions, timeouts, the other
endings (unreachable, error), the mean simulated time to goal over the runs that
arrived, the same mean over the (world, seed) pairs where every planner arrived
(a comparison on equal terms), and the recoveries of planners that count them
(``extras.recoveries``, the ``dwa`` controller's).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

from rna_bullet.result import RunResult


def _mean(values) -> str:
    return f"{np.mean(values):.1f}" if values else "-"


def table(out: Path) -> str:
    with open(out / "results.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    recoveries: dict[tuple[str, str, str], int] = {}
    for path in sorted((out / "runs").glob("*.json")):
        r = RunResult.load(path)
        if "recoveries" in r.extras:
            recoveries[(r.world, r.planner, str(r.seed))] = int(r.extras["recoveries"])
    planners = list(dict.fromkeys(r["planner"] for r in rows))
    arrived_by = {}
    for r in rows:
        arrived_by.setdefault((r["world"], r["seed"]), set()).update([r["planner"]] if r["status"] == "arrived" else [])
    everyone = {k for k, who in arrived_by.items() if who >= set(planners)}
    seeds = ", ".join(sorted({r["seed"] for r in rows}, key=int))
    lines = [f"{out}: {len(rows)} runs, {len({r['world'] for r in rows})} worlds, seeds {seeds}; "
             + f"{len(everyone)} (world, seed) pairs where every planner arrived",
             "",
             "| planner | category | runs | arrived | collision | timeout | other | mean time to goal s (arrived) "
             + "| mean time s (all arrived) | recoveries (runs with one) |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for p in planners:
        cats = sorted({r["category"] for r in rows if r["planner"] == p})
        for c in [*cats, "all"] if len(cats) > 1 else cats:
            mine = [r for r in rows if r["planner"] == p and (c == "all" or r["category"] == c)]
            n = {s: sum(r["status"] == s for r in mine) for s in ("arrived", "collision", "timeout")}
            times = [float(r["sim_time"]) for r in mine if r["status"] == "arrived"]
            paired = [float(r["sim_time"]) for r in mine if (r["world"], r["seed"]) in everyone]
            recs = [recoveries[k] for r in mine if (k := (r["world"], p, r["seed"])) in recoveries]
            rec = f"{sum(recs)} ({sum(x > 0 for x in recs)})" if recs else "-"
            name = f"**{c}**" if c == "all" else c
            lines.append(f"| {p} | {name} | {len(mine)} | {n['arrived']} | {n['collision']} | {n['timeout']} "
                         f"| {len(mine) - sum(n.values())} | {_mean(times)} | {_mean(paired)} | {rec} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", type=Path, help="bench output folders (--out of rna-bullet bench)")
    args = ap.parse_args(argv)
    for k, out in enumerate(args.folders):
        if not (out / "results.csv").is_file():
            print(f"error: {out}: no results.csv (not a bench output folder)", file=sys.stderr)
            return 2
        print(("\n" if k else "") + table(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
