"""Real-time factor of the physics loop on every shipped world, and where the wall time goes.

    python scripts/bench_loop.py [--planner rna] [WORLD ...]

For each world: simulated seconds per wall second of one run without
recording, and the share of the run's wall time spent in physics (240 Hz
stepping, contacts, clearance), sensing (the rayTestBatch scan), perception
(memory grid and tracking), planning (the planner's decisions), control (pure
pursuit) and the rest (the loop itself). Shares are ratios within one run, so
they hold on a shared, noisy machine; the real-time factor is what this
machine gave while the benchmark ran (its load is printed).

Targets (printed "met" / "NOT met"; exit 1 when one is missed, unless --no-verdict):
at least 30x real time over all the worlds together, and every run arrives.
"""

from __future__ import annotations

import argparse
import os
import sys

from verdict import Verdicts, add_verdict_flag

from rna_bullet.runner import run
from rna_bullet.world import load_world, resolve_world_path, shipped_worlds

TARGET_RTF = 30.0
STAGES = ("physics", "sensing", "perception", "planning", "control")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("worlds", nargs="*", help="worlds (default: every shipped world)")
    ap.add_argument("--planner", default="rna")
    add_verdict_flag(ap)
    args = ap.parse_args(argv)
    paths = [resolve_world_path(w) for w in args.worlds] or shipped_worlds()
    print(f"planner {args.planner}; {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f} at start")
    header = f"{'world':<15}{'status':<10}{'sim s':>7}{'wall s':>8}{'RTF':>7}" + "".join(f"{s:>12}" for s in STAGES) + f"{'other':>8}"
    print(header)
    print("-" * len(header))
    total_sim = total_wall = 0.0
    statuses = {}
    for path in paths:
        res = run(load_world(path), planner=args.planner)
        shares = {s: res.timing.get(s, 0.0) / res.wall_time for s in STAGES}
        other = 1.0 - sum(shares.values())
        total_sim += res.sim_time
        total_wall += res.wall_time
        statuses[res.world] = res.status
        print(
            f"{res.world:<15}{res.status:<10}{res.sim_time:>7.1f}{res.wall_time:>8.2f}{res.sim_time / res.wall_time:>6.1f}x"
            + "".join(f"{100 * shares[s]:>11.1f}%" for s in STAGES)
            + f"{100 * other:>7.1f}%"
        )
    print("-" * len(header))
    rtf = total_sim / total_wall
    print(f"{'all':<15}{'':<10}{total_sim:>7.1f}{total_wall:>8.2f}{rtf:>6.1f}x")
    print(f"load average {os.getloadavg()[0]:.2f} at end")
    verdicts = Verdicts(enforce=not args.no_verdict)
    verdicts.check(f"real-time factor over all worlds ≥ {TARGET_RTF:g}x", rtf >= TARGET_RTF, f"{rtf:.1f}x")
    missed = {w: s for w, s in statuses.items() if s != "arrived"}
    verdicts.check("every run arrives", not missed, f"{len(statuses) - len(missed)}/{len(statuses)} arrived"
                   + (f"; {', '.join(f'{w} {s}' for w, s in missed.items())}" if missed else ""))
    return verdicts.report()


if __name__ == "__main__":
    sys.exit(main())
