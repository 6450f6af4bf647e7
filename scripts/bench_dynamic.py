"""Benchmark: the dynamic suite with a noisy lidar, against the same worlds without their movers.

    .venv/bin/python scripts/bench_dynamic.py [--planners rna,dstar-lite,rna-paper] [--seeds 3]
        [--sigma 0.02] [--dropout 0.05] [--out out/bench_dynamic] [--worlds DIR_OR_FILES ...] [--static-seeds N]

Runs `rna-bullet bench`'s jobs (rna_bullet.bench: the same result files, results.csv,
summary.md and summary.png) in physics with ``RunConfig(range_sigma=σ, dropout=p)``
(the command line has no noise option yet), first on the worlds as they are
(``OUT/movers``), then on copies without their movers (``OUT/static``), and prints
per planner (and per world family): runs, arrivals, runs with a contact,
timeouts, other endings, and the mean time to goal with movers against the same
world without them (its mean over the static seeds that arrived). One worker process at a time by default (the machine is shared).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

from rna_bullet.bench import PoolExecutor, find_worlds, make_jobs, parse_planners, run_bench
from rna_bullet.world import SHIPPED_WORLDS, load_world, save_world

DYNAMIC_SUITE = SHIPPED_WORLDS / "bench" / "dynamic"


def noisy_job(job, sigma: float = 0.02, dropout: float = 0.05) -> dict:
    """rna_bullet.bench.run_job with a noisy lidar (the worker's RunConfig)."""
    import time

    from rna_bullet.bench import error_result
    from rna_bullet.episode import RunConfig, run

    t0 = time.perf_counter()
    world = None
    try:
        world = job.load()
        result = run(world, planner=job.planner, seed=job.seed, mode=job.mode, config=RunConfig(range_sigma=sigma, dropout=dropout))
        if result.world_file != job.world_file:
            result = dataclasses.replace(result, world_file=job.world_file)
    except Exception as exc:  # noqa: BLE001 - a failed job is a result
        result = error_result(job, f"{type(exc).__name__}: {exc}", world, time.perf_counter() - t0)
    return result.to_dict()


@dataclasses.dataclass(frozen=True)
class NoisyJob:
    """A picklable job function with its noise (spawned workers import this module)."""

    sigma: float
    dropout: float

    def __call__(self, job) -> dict:
        return noisy_job(job, self.sigma, self.dropout)


def static_copies(paths: list[Path], folder: Path) -> list[Path]:
    """The worlds without their movers, written to folder (same names)."""
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for p in paths:
        w = load_world(p)
        out.append(save_world(dataclasses.replace(w, movers=()), folder / p.name))
    return out


def table(moving: list, static: list, planners: list[str], category=None) -> str:
    """Per planner: the counts, and the mean time to goal with movers against the same world without them
    (its mean over the static seeds that arrived), over the runs that arrived in both."""
    static_time: dict = {}
    for r in static:
        if r.status == "arrived":
            static_time.setdefault((r.world, r.planner), []).append(r.sim_time)
    lines = [("| planner | runs | arrived | arrival % | runs with contact | timeout | other | mean time to goal, movers (s) "
             "| same worlds without movers (s) | ratio | pairs |"),
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for p in planners:
        mine = [r for r in moving if r.planner == p and (category is None or category(r.world))]
        n = len(mine)
        arrived = sum(r.status == "arrived" for r in mine)
        contact = sum(bool(r.collisions) or r.status == "collision" for r in mine)
        timeout = sum(r.status == "timeout" for r in mine)
        other = n - arrived - contact - timeout
        pairs = [(r.sim_time, float(np.mean(static_time[(r.world, p)]))) for r in mine
                 if r.status == "arrived" and (r.world, p) in static_time]
        tm = float(np.mean([a for a, _ in pairs])) if pairs else math.nan
        ts = float(np.mean([b for _, b in pairs])) if pairs else math.nan
        pct = 100.0 * arrived / n if n else math.nan
        lines.append(f"| {p} | {n} | {arrived} | {pct:.1f} | {contact} | {timeout} | {other} | {tm:.1f} | {ts:.1f} "
                     f"| {tm / ts if pairs else math.nan:.2f} | {len(pairs)} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", nargs="+", default=[str(DYNAMIC_SUITE)])
    ap.add_argument("--planners", default="rna,dstar-lite,rna-paper")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--sigma", type=float, default=0.02)
    ap.add_argument("--dropout", type=float, default=0.05)
    ap.add_argument("--out", default="out/bench_dynamic")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--static-seeds", type=int, default=None, help="seeds of the runs without movers (default: --seeds; 0: none)")
    args = ap.parse_args(argv)
    planners = parse_planners(args.planners)
    out = Path(args.out)
    paths = find_worlds(args.worlds)
    job_fn = NoisyJob(args.sigma, args.dropout)
    results = {}
    static_seeds = args.seeds if args.static_seeds is None else args.static_seeds
    for part, part_paths, seeds in (("movers", paths, args.seeds), ("static", None, static_seeds)):
        if part == "static":
            if not seeds:
                results[part] = []
                break
            part_paths = static_copies(paths, out / "static_worlds")
        jobs, worlds = make_jobs(part_paths, planners, seeds, "physics")
        executor = PoolExecutor(args.workers)
        try:
            report = run_bench(jobs, worlds, out / part, executor, job_fn=job_fn)
        finally:
            executor.close()
        results[part] = report.results
        print(f"{out / part}: {len(report.results)} runs; {report.summary_md}", file=sys.stderr)
    print(f"Dynamic suite, physics, lidar σ = {args.sigma:g} m, dropout {args.dropout:.0%}, seeds 0..{args.seeds - 1}, "
          f"{len(paths)} worlds")
    print(table(results["movers"], results["static"], planners))
    cats = sorted({r.world.split("_")[0] for r in results["movers"]})
    if len(cats) > 1:
        for cat in cats:
            print(f"\nWorlds {cat}_*:")
            print(table(results["movers"], results["static"], planners, category=lambda w, cat=cat: w.split("_")[0] == cat))
    return 0


if __name__ == "__main__":
    sys.exit(main())
