"""Reaction time to movers: from a mover coming into the lidar's view to the tracker reporting it moving.

For every mover of every world given, in physics with the world's own sensor: the first scan in
which at least ``--hits`` rays hit the mover (ground truth: hit points within 3 cm of its true
disc) starts its visit; the first scan after that with a reported moving obstacle within
``--gate`` of its true centre ends the wait. The script prints, per speed band, how long that
took and how far the mover went meanwhile (the metres it covered before the robot could answer),
and the share of visits that ended with no report at all (the mover left the view first).

    .venv/bin/python scripts/reaction_time.py rna_bullet/worlds/bench/crossing [--planner rna] [--limit 100]

The ground truth judges here only; the navigator sees the scans.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from rna_bullet.bench import find_worlds
from rna_bullet.episode import Episode
from rna_bullet.world import load_world


def visits(world, planner: str, hits: int, gate: float) -> list[tuple[float, float | None]]:
    """Per visit of a mover to the view: (its speed, seconds to its first moving report or None)."""
    ep = Episode(world, planner)
    ep.reset(0)
    seen_at: dict[int, float] = {}
    out = []
    last = None
    try:
        while ep.tick() is None:
            scan = getattr(ep.perception, "last_scan", None)
            if scan is None or scan is last:
                continue
            last = scan
            pts = scan.points[scan.hit]
            for k, m in enumerate(world.movers):
                cx, cy = m.position(scan.t)
                n = int(np.count_nonzero(np.abs(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - m.radius) < 0.03)) if len(pts) else 0
                reported = any(math.dist(tr.position, (cx, cy)) <= gate for tr in ep.tracks)
                if k in seen_at:
                    if reported:
                        out.append((m.speed, scan.t - seen_at.pop(k)))
                    elif n < hits:
                        seen_at.pop(k)
                        out.append((m.speed, None))
                elif n >= hits and not reported:
                    seen_at[k] = scan.t
    finally:
        ep.close()
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("worlds", nargs="+", help="world files or folders")
    ap.add_argument("--planner", default="rna")
    ap.add_argument("--limit", type=int, default=0, help="at most this many worlds (0: all)")
    ap.add_argument("--hits", type=int, default=4, help="rays on a mover that make it seen (the tracker's min_points)")
    ap.add_argument("--gate", type=float, default=0.3, help="metres between a report and the mover's true centre")
    args = ap.parse_args(argv)
    paths = find_worlds(args.worlds)
    if args.limit:
        paths = paths[: args.limit]
    rows = []
    for p in paths:
        world = load_world(p)
        if world.movers:
            rows += visits(world, args.planner, args.hits, args.gate)
    if not rows:
        print("no mover came into view", file=sys.stderr)
        return 1
    print(f"{len(paths)} worlds, {len(rows)} visits of a mover to the view (planner {args.planner})")
    print("| mover speed | visits | reported | seconds to the report p50 / p90 / max | metres it went p50 / p90 |")
    print("|---|---:|---:|---|---|")
    bands = ((0.0, 0.75), (0.75, 1.25), (1.25, 10.0))
    for lo, hi in bands:
        sel = [(v, d) for v, d in rows if lo <= v < hi]
        done = [(v, d) for v, d in sel if d is not None]
        if not sel:
            continue
        secs = np.array([d for _, d in done]) if done else np.array([np.nan])
        way = np.array([v * d for v, d in done]) if done else np.array([np.nan])
        print(f"| {lo:g}-{hi:g} m/s | {len(sel)} | {len(done)} | {np.percentile(secs, 50):.2f} / {np.percentile(secs, 90):.2f} / "
              f"{np.max(secs):.2f} | {np.percentile(way, 50):.2f} / {np.percentile(way, 90):.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
