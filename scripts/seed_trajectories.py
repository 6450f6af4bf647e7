"""Do the seeds of a bench give different runs? Per world and per category: arrivals, contacts, times, distinct trajectories.

Reads the run results of a finished bench folder (``DIR/runs/*.json``, see
docs/results.md) and counts, per world, how many of its seeds drove a
trajectory of their own (two runs are the same when their trajectories are
equal sample for sample). With a noisy sensor the seeds are different draws of
the noise; this shows whether they were different trials. (``rna-bullet bench``'s own summary.md counts
the distinct runs too, per planner and category; this goes per world.)

    rna-bullet bench worlds/bench --planners rna --seeds 5 --noise 0.02,0.05 --out out/seeds
    .venv/bin/python scripts/seed_trajectories.py out/seeds [--shipped]

``--shipped`` puts shipped worlds (rna_bullet/worlds/*.toml) in categories of their own.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

from rna_bullet.result import RunResult, trajectory_id
from rna_bullet.world import load_world, shipped_worlds


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bench", help="a bench's output folder")
    ap.add_argument("--shipped", action="store_true", help="shipped worlds as categories of their own")
    args = ap.parse_args(argv)
    shipped = {p.stem for p in shipped_worlds()} if args.shipped else set()
    by_world: dict[tuple[str, str], list[RunResult]] = defaultdict(list)
    for path in sorted(Path(args.bench, "runs").glob("*.json")):
        r = RunResult.load(path)
        tags = load_world(r.world_file).tags
        category = ("shipped " + r.world) if r.world in shipped else (tags[0] if tags else "other")
        by_world[(category, r.world)].append(r)
    if not by_world:
        raise SystemExit(f"{args.bench}: no run results in runs/")

    print(f"{'world':26s}{'category':>18s}{'runs':>5s}{'arrived':>8s}{'contacts':>9s}  {'sim time s, mean [min-max]':28s}{'distinct':>9s}")
    cats: dict[str, list[list[RunResult]]] = defaultdict(list)
    for (category, world), runs in sorted(by_world.items(), key=lambda kv: kv[0][1]):
        cats[category].append(runs)
        times = [r.sim_time for r in runs]
        arrived = sum(r.status == "arrived" for r in runs)
        print(f"{world:26s}{category:>18s}{len(runs):5d}{arrived:8d}{sum(len(r.collisions) for r in runs):9d}  "
              f"{f'{sum(times) / len(times):.1f} [{min(times):.1f}-{max(times):.1f}]':28s}{len({trajectory_id(r) for r in runs}):9d}")
    print()
    print("| category | worlds | seeds | arrived/runs | contacts | sim time s, mean [min–max] | worlds whose seeds all differ | distinct trajectories / runs |")
    print("|---|---:|---|---:|---:|---|---:|---:|")
    for category, worlds in sorted(cats.items()):
        runs = [r for w in worlds for r in w]
        times = [r.sim_time for r in runs]
        seeds = sorted({r.seed for r in runs})
        distinct = [len({trajectory_id(r) for r in w}) for w in worlds]
        print(f"| {category} | {len(worlds)} | {seeds[0]}–{seeds[-1]} | {sum(r.status == 'arrived' for r in runs)}/{len(runs)} | "
              f"{sum(len(r.collisions) for r in runs)} | {sum(times) / len(times):.1f} [{min(times):.1f}–{max(times):.1f}] | "
              f"{sum(d == len(w) for d, w in zip(distinct, worlds))}/{len(worlds)} | {sum(distinct)}/{len(runs)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
