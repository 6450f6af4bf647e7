"""`dwa` in physics, world by world: arrival, clearance, recoveries, decision time, and the time ratio against rna.

    python scripts/dwa_physics.py [--seed 0] [--noise SIGMA[,DROPOUT]] [--compare] [WORLD ...]

Each world is run through the episode loop (``rna_bullet.episode.run``) with
``dwa``; physics judges contacts (the run ends at the first). ``--compare``
also runs ``rna`` on the same world and seed, in the same process, and prints
the ratio of the simulated times to goal (dwa / rna) when both arrived.
"""

from __future__ import annotations

import argparse
import math
import os

from rna_bullet.bench import run_config
from rna_bullet.cli import UsageError, parse_noise
from rna_bullet.episode import run
from rna_bullet.world import load_world, resolve_world_path

DEFAULT_WORLDS = ("open_field", "clutter", "crossing")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("worlds", nargs="*", help=f"worlds (default: {', '.join(DEFAULT_WORLDS)})")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--noise", default=None, help="SIGMA[,DROPOUT] or off, as rna-bullet run --noise (default: each world's [sensor])")
    ap.add_argument("--compare", action="store_true", help="also run rna and print the time ratio dwa / rna")
    args = ap.parse_args(argv)
    try:
        config = run_config(parse_noise(args.noise))
    except UsageError as exc:
        ap.error(str(exc))
    print(f"seed {args.seed}; noise {args.noise or 'the worlds'}; {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}")
    print(f"{'world':<22}{'status':<11}{'sim s':>7}{'clear m':>9}{'recov':>6}{'plans':>6}{'ms/dec':>8}"
          + (f"{'rna':>10}{'rna s':>7}{'dwa/rna':>8}" if args.compare else ""))
    failed = 0
    for name in args.worlds or DEFAULT_WORLDS:
        world = load_world(resolve_world_path(name))
        r = run(world, "dwa", seed=args.seed, config=config)
        failed += r.status != "arrived"
        line = (f"{world.name:<22}{r.status:<11}{r.sim_time:>7.1f}{r.min_clearance:>9.3f}{r.extras['recoveries']:>6}"
                f"{r.extras['global_plans']:>6}{r.planning_ms.get('mean', math.nan):>8.2f}")
        if args.compare:
            base = run(world, "rna", seed=args.seed, config=config)
            ratio = r.sim_time / base.sim_time if base.status == "arrived" and r.status == "arrived" else math.nan
            line += f"{base.status:>10}{base.sim_time:>7.1f}{ratio:>8.2f}"
        print(line + (f"  {r.message}" if r.message else ""), flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
