"""Static-object false-motion rate: the fraction of scans in which the tracker reports a moving obstacle where no mover is.

Runs a planner (default ``rna``) in physics on every shipped world with a
noisy lidar, for a few seeds, and looks at what the tracker reports after each
scan (the loop's ``tracks``, through an observer). The ground truth judges, and
only here: a report is true when it lies within ``--gate`` metres of a mover's
true centre at the scan's time, otherwise it is a static object (or nothing)
reported as moving. The robot drives, turns and stands as the planner has it.

    .venv/bin/python scripts/false_motion.py [--noise 0.02,0.05] [--seeds 3] [--planner rna] [--gate 1.0]

It uses only what the runner has always offered (``RunConfig(range_sigma=...,
dropout=...)``, observers, ``LoopView.tracks``), so the same script measures an
older checkout: ``cd /old/checkout && .venv/bin/python /this/checkout/scripts/false_motion.py``.
"""

from __future__ import annotations

import argparse
import math
import time

from rna_bullet.episode import RunConfig, run
from rna_bullet.world import load_world, shipped_worlds

SCAN_STEPS = 24  # 240 Hz physics / 10 Hz scans: the shipped worlds' sensor rate


class FalseMotion:
    """Observer: per scan, whether any reported moving obstacle lies farther than ``gate`` from every true mover."""

    def __init__(self, world, gate: float):
        self.world, self.gate = world, gate
        self.scans: dict[int, bool] = {}  # scan index -> a false report in that scan
        self.first_false: float | None = None

    def on_tick(self, view) -> None:
        scan = (round(view.t * 240.0) - 1) // SCAN_STEPS  # the tracks shown come from the latest scan
        if scan in self.scans:
            return
        t = scan * SCAN_STEPS / 240.0
        false = False
        for m in view.tracks:
            near = [math.dist(m.position, mv.position(t)) for mv in self.world.movers]
            if not near or min(near) > self.gate:
                false = True
        self.scans[scan] = false
        if false and self.first_false is None:
            self.first_false = t

    def on_end(self, view, result) -> None:
        pass


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--noise", default="0.02,0.05", help="SIGMA,DROPOUT of the lidar (default 0.02,0.05)")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--planner", default="rna")
    ap.add_argument("--gate", type=float, default=1.0, help="metres from a true mover's centre within which a report is the mover")
    args = ap.parse_args()
    sigma, dropout = (float(x) for x in args.noise.split(","))
    config = RunConfig(range_sigma=sigma, dropout=dropout)

    t0 = time.perf_counter()
    total = false = 0
    print(f"noise sigma {sigma} m, dropout {dropout}; planner {args.planner}; seeds 0-{args.seeds - 1}; gate {args.gate} m")
    print(f"{'world':16s}{'movers':>7s}{'scans':>8s}{'false':>7s}{'rate':>9s}  first false report (s) per seed")
    for path in shipped_worlds():
        world = load_world(path)
        w_total = w_false = 0
        firsts = []
        for seed in range(args.seeds):
            obs = FalseMotion(world, args.gate)
            run(world, planner=args.planner, seed=seed, config=config, observers=[obs])
            w_total += len(obs.scans)
            w_false += sum(obs.scans.values())
            firsts.append("-" if obs.first_false is None else f"{obs.first_false:.1f}")
        total += w_total
        false += w_false
        print(f"{world.name:16s}{len(world.movers):7d}{w_total:8d}{w_false:7d}{w_false / max(w_total, 1):9.4f}  {' '.join(firsts)}")
    print(f"{'all':16s}{'':7s}{total:8d}{false:7d}{false / max(total, 1):9.4f}   ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
