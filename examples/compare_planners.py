"""Compare the planners on a folder of worlds with the bench API.

A folder gets four of the shipped worlds (any folder of world files will do);
every (world, planner) runs as a job in a local process pool, and the bench
writes one JSON per run, results.csv, summary.md, summary.png and summary.html
(open it in a browser and click a run to replay it). Grid mode (the paper's own
setting) keeps this quick; mode="physics" runs the same jobs in PyBullet.

    python examples/compare_planners.py [OUT_DIR]      # default out/examples
"""

from __future__ import annotations

import csv
import shutil
import sys
from pathlib import Path

from rna_bullet.bench import bench_command
from rna_bullet.world import SHIPPED_WORLDS

WORLDS = ("open_field", "u_trap", "rooms", "crossing")
PLANNERS = "rna,rna-paper,dstar-lite,astar-oracle"


def main(out: str = "out/examples") -> int:
    folder = Path(out) / "worlds"
    folder.mkdir(parents=True, exist_ok=True)
    for name in WORLDS:
        shutil.copy(SHIPPED_WORLDS / f"{name}.toml", folder)
    report = bench_command([str(folder)], planners=PLANNERS, mode="grid", out=str(Path(out) / "compare"), workers=2, progress=False)
    rows = list(csv.DictReader(report.csv.open()))
    print(f"{'world':<12} " + " ".join(f"{p:>14}" for p in PLANNERS.split(",")))
    for world in WORLDS:
        cells = []
        for planner in PLANNERS.split(","):
            row = next(r for r in rows if r["world"] == world and r["planner"] == planner)
            cells.append(f"{row['status']} {float(row['length_ratio']):.2f}" if row["length_ratio"] else row["status"])
        print(f"{world:<12} " + " ".join(f"{c:>14}" for c in cells))
    print("(status, and the path length over the A* optimum for arrived runs)")
    print(f"wrote {report.csv}, {report.summary_md}, {report.summary_png} and {report.summary_html}")
    return 0 if not report.errors else 1


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
