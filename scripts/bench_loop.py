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

``--compare DIR`` times another checkout too (DIR: its top folder, e.g. a git
worktree of an older commit), in the same invocation: every world runs in a
fresh process per tree (``rna_bullet.run`` through PYTHONPATH, so any tree with
that API works), the two trees alternating, best of ``--repeat`` runs each; it
prints both real-time factors and their ratio, and checks that this tree's is
no lower than the other's (within ``--tolerance``, the machine's run-to-run noise).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from verdict import Verdicts, add_verdict_flag

from rna_bullet import run
from rna_bullet.world import load_world, resolve_world_path, shipped_worlds

TARGET_RTF = 30.0
STAGES = ("physics", "sensing", "perception", "planning", "control")


HERE = Path(__file__).resolve().parent.parent
#: One run in a fresh process, through the public API only (so an older tree runs it too).
#: The wall time is the whole call, measured alike in both trees (world loaded before, PyBullet imported before).
CHILD = ("import json, sys, time, pybullet, rna_bullet; w = rna_bullet.load_world(sys.argv[1]); t0 = time.perf_counter(); "
         "r = rna_bullet.run(w, planner=sys.argv[2]); wall = time.perf_counter() - t0; "
         "print(json.dumps({'status': r.status, 'sim_time': r.sim_time, 'wall_time': wall, 'package': rna_bullet.__file__}))")


def timed_run(tree: Path, world: Path, planner: str) -> dict:
    """One run in a fresh process whose rna_bullet is ``tree``'s: PYTHONPATH, and the child's working folder
    (``python -c`` puts it first on sys.path) is the tree, so neither the caller's folder nor an
    installed package takes its place; the child says which package it ran."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, "-c", CHILD, str(world), planner], env=env, cwd=tree, capture_output=True, text=True, check=True)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    if not Path(r["package"]).resolve().is_relative_to(tree.resolve()):
        raise SystemExit(f"the run meant for {tree} imported rna_bullet from {r['package']}")
    return r


def compare(paths: list[Path], planner: str, other: Path, repeat: int, tolerance: float, verdicts: Verdicts) -> None:
    """This tree against ``other``, world by world, alternating, best of ``repeat``."""
    trees = {"this": HERE, "other": other.resolve()}
    print(f"comparing this tree ({trees['this']}) with {trees['other']}: best of {repeat} per world, alternating")
    print(f"{'world':<15}{'sim s':>7}{'other RTF':>11}{'this RTF':>10}{'ratio':>8}")
    totals = {k: [0.0, 0.0] for k in trees}
    for path in paths:
        best: dict[str, dict] = {}
        for k in range(repeat):
            for name in (("this", "other") if k % 2 == 0 else ("other", "this")):
                r = timed_run(trees[name], path, planner)
                if name not in best or r["wall_time"] < best[name]["wall_time"]:
                    best[name] = r
        for name, r in best.items():
            totals[name][0] += r["sim_time"]
            totals[name][1] += r["wall_time"]
        a, b = (best[n]["sim_time"] / best[n]["wall_time"] for n in ("other", "this"))
        print(f"{path.stem:<15}{best['this']['sim_time']:>7.1f}{a:>10.1f}x{b:>9.1f}x{b / a:>8.2f}")
    rtf = {n: s / w for n, (s, w) in totals.items()}
    print(f"{'all':<15}{totals['this'][0]:>7.1f}{rtf['other']:>10.1f}x{rtf['this']:>9.1f}x{rtf['this'] / rtf['other']:>8.2f}")
    verdicts.check(f"this tree's real-time factor ≥ {1 - tolerance:g} × the other tree's", rtf["this"] >= (1 - tolerance) * rtf["other"],
                   f"{rtf['this']:.1f}x vs {rtf['other']:.1f}x")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("worlds", nargs="*", help="worlds (default: every shipped world)")
    ap.add_argument("--planner", default="rna")
    ap.add_argument("--compare", type=Path, metavar="DIR", help="also time the checkout in DIR (module docstring)")
    ap.add_argument("--repeat", type=int, default=2, help="with --compare: runs per world and tree, the best counts (default 2)")
    ap.add_argument("--tolerance", type=float, default=0.05, help="with --compare: allowed shortfall (default 0.05)")
    add_verdict_flag(ap)
    args = ap.parse_args(argv)
    paths = [resolve_world_path(w) for w in args.worlds] or shipped_worlds()
    if args.compare is not None:
        print(f"planner {args.planner}; {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f} at start")
        verdicts = Verdicts(enforce=not args.no_verdict)
        compare(paths, args.planner, args.compare, args.repeat, args.tolerance, verdicts)
        print(f"load average {os.getloadavg()[0]:.2f} at end")
        return verdicts.report()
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
