"""A parameter sweep on a Dask cluster: how the visual range changes RNA's walk.

The shipped U-trap world is written once per visual range r (in cells) into a
folder, and the bench runs rna and rna-paper on every variant, its jobs
scheduled on a Dask LocalCluster of two worker processes (a real cluster takes
its scheduler's address instead: rna-bullet bench ... --scheduler tcp://host:8786).
Needs the 'distributed' package (pip install 'rna_bullet[cluster]').

    python examples/dask_sweep.py [OUT_DIR]      # default out/examples
"""

from __future__ import annotations

import csv
import sys
from dataclasses import replace
from pathlib import Path

try:
    from distributed import LocalCluster
except ModuleNotFoundError:
    sys.exit("error: this example needs Dask's distributed: pip install 'rna_bullet[cluster]'")

import rna_bullet
from rna_bullet.bench import bench_command
from rna_bullet.world import save_world

RANGES = (3, 6, 10, 14)  # visual_range, cells of 0.5 m


def main(out: str = "out/examples") -> int:
    base = rna_bullet.load_world("u_trap")
    folder = Path(out) / "sweep_worlds"
    for r in RANGES:
        save_world(replace(base, name=f"u_trap_vr{r:02d}", robot=replace(base.robot, visual_range=r)), folder / f"u_trap_vr{r:02d}.toml")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        report = bench_command([str(folder)], planners="rna,rna-paper", mode="grid", out=str(Path(out) / "sweep"),
                               scheduler=cluster.scheduler_address, progress=False)
    rows = {(r["world"], r["planner"]): r for r in csv.DictReader(report.csv.open())}
    print(f"{'visual range':>12}  {'rna':>22}  {'rna-paper':>22}")
    for r in RANGES:
        cells = []
        for planner in ("rna", "rna-paper"):
            row = rows[(f"u_trap_vr{r:02d}", planner)]
            cells.append(f"{row['status']} {float(row['path_length']):6.1f} m")
        print(f"{r:>7} cells  {cells[0]:>22}  {cells[1]:>22}")
    print(f"wrote {report.csv} and {report.summary_md}")
    return 0 if not report.errors else 1


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
