"""Real-time factor of the physics loop on every shipped world, and where the wall time goes.

    python scripts/bench_loop.py [--planner rna] [WORLD ...]

For each world (all in this process, so imports are paid once): simulated
seconds per wall second of one run without recording, and the share of the
run's wall time in each part (:func:`stage_parts`): PyBullet's stepping and
ray cast; the simulation's bookkeeping (movers, contacts, clearance) and the
scan's assembly (noise, points); the navigator's tracking, mapping, planning
and control, and the loop (what no stage took); the run's setup. Then, over all
worlds, each part in ms of wall time per simulated second, and the runs' CPU
time. Shares are ratios within one run, so they hold on a shared, noisy
machine; the real-time factor is what this machine gave while the benchmark
ran (its load is printed). The dynamic suite: pass its files
(``rna_bullet/worlds/bench/dynamic/*.toml``).

Targets (printed "met" / "NOT met"; exit 1 when one is missed, unless --no-verdict):
the navigator (tracking + mapping + planning + control + loop) at most 0.5× PyBullet's
work (stepping + cast), at least 40x real time over all the worlds together, and
every run arrives.

``--compare DIR`` times another checkout too (DIR: its top folder, e.g. a git
worktree of an older commit), in the same invocation: every world runs in a
fresh process per tree (``rna_bullet.run`` through PYTHONPATH, so any tree with
that API works), the two trees alternating, best of ``--repeat`` runs each; it
prints both real-time factors and their ratio, the stages' ms per simulated
second of both trees (and the parts, where a tree's timing has them), and checks that this tree's is
no lower than the other's (within ``--tolerance``, the machine's run-to-run noise).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from verdict import Verdicts, add_verdict_flag

from rna_bullet import run
from rna_bullet.world import load_world, resolve_world_path, shipped_worlds

TARGET_RTF = 40.0
TARGET_NAVIGATOR = 0.5  # the navigator's wall time / PyBullet's (stepping + cast)
#: The parts of a run's wall time (RunResult.timing, docs/results.md), PyBullet's own first.
PARTS = ("stepping", "booking", "cast", "scan", "tracking", "mapping", "planning", "control", "loop", "setup")
NAVIGATOR = ("tracking", "mapping", "planning", "control", "loop")
PYBULLET = ("stepping", "cast")


def stage_parts(timing: dict, wall: float) -> dict[str, float]:
    """Wall seconds per part: PyBullet's stepping and ray cast, the simulation's bookkeeping beside stepping
    (movers, contacts, clearance), the scan's assembly beside the cast (noise, points), the navigator's
    tracking, mapping, planning and control, the loop (what no stage took) and the run's setup."""
    parts = {
        "stepping": timing.get("physics_stepping", 0.0),
        "booking": timing.get("physics", 0.0) - timing.get("physics_stepping", 0.0),
        "cast": timing.get("sensing_cast", 0.0),
        "scan": timing.get("sensing", 0.0) - timing.get("sensing_cast", 0.0),
        "tracking": timing.get("perception_tracking", 0.0),
        "mapping": timing.get("perception_mapping", 0.0),
        "planning": timing.get("planning", 0.0),
        "control": timing.get("control", 0.0),
        "setup": timing.get("setup", 0.0),
    }
    parts["loop"] = wall - sum(parts.values()) - timing.get("observers", 0.0)
    return parts


def navigator_ratio(parts: dict[str, float]) -> float:
    """The navigator's wall time over PyBullet's."""
    return sum(parts[k] for k in NAVIGATOR) / max(sum(parts[k] for k in PYBULLET), 1e-12)


HERE = Path(__file__).resolve().parent.parent
#: One run in a fresh process, through the public API only (so an older tree runs it too).
#: The wall time is the whole call, measured alike in both trees (world loaded before, PyBullet imported before).
CHILD = ("import json, sys, time, pybullet, rna_bullet; w = rna_bullet.load_world(sys.argv[1]); t0 = time.perf_counter(); "
         "r = rna_bullet.run(w, planner=sys.argv[2]); wall = time.perf_counter() - t0; "
         "print(json.dumps({'status': r.status, 'sim_time': r.sim_time, 'wall_time': wall, 'timing': r.timing, "
         "'package': rna_bullet.__file__}))")
#: The loop's stages, as every tree's RunResult.timing has them (the parts above are newer).
STAGES = ("physics", "sensing", "perception", "planning", "control")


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
    stages = {k: dict.fromkeys((*STAGES, "rest"), 0.0) for k in trees}
    parts = {k: dict.fromkeys(PARTS, 0.0) for k in trees}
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
            for st in STAGES:
                stages[name][st] += r["timing"].get(st, 0.0)
            stages[name]["rest"] += r["wall_time"] - sum(r["timing"].get(st, 0.0) for st in STAGES)
            if "physics_stepping" in r["timing"]:
                for k, v in stage_parts(r["timing"], r["wall_time"]).items():
                    parts[name][k] += v
            else:
                parts[name] = None
        a, b = (best[n]["sim_time"] / best[n]["wall_time"] for n in ("other", "this"))
        print(f"{path.stem:<15}{best['this']['sim_time']:>7.1f}{a:>10.1f}x{b:>9.1f}x{b / a:>8.2f}")
    rtf = {n: s / w for n, (s, w) in totals.items()}
    print(f"{'all':<15}{totals['this'][0]:>7.1f}{rtf['other']:>10.1f}x{rtf['this']:>9.1f}x{rtf['this'] / rtf['other']:>8.2f}")
    print("\nms of wall time per simulated second, by stage (rest: the loop, setup and imports of a fresh process)")
    print(f"{'tree':<8}" + "".join(f"{st:>11}" for st in (*STAGES, "rest")) + f"{'nav/sim':>9}")
    for name in ("other", "this"):
        st = stages[name]
        nav = (st["perception"] + st["planning"] + st["control"] + st["rest"]) / max(st["physics"] + st["sensing"], 1e-12)
        print(f"{name:<8}" + "".join(f"{1e3 * st[k] / totals[name][0]:>11.2f}" for k in (*STAGES, "rest")) + f"{nav:>9.2f}")
    print("(nav/sim: perception + planning + control + rest over physics + sensing, bookkeeping and scan assembly included)")
    print("\nms of wall time per simulated second, by part (where the tree's timing has them)")
    print(f"{'tree':<8}" + "".join(f"{k:>10}" for k in PARTS) + f"{'nav/PyB':>9}")
    for name in ("other", "this"):
        if parts[name] is None:
            print(f"{name:<8}  (its timing has no parts)")
            continue
        print(f"{name:<8}" + "".join(f"{1e3 * parts[name][k] / totals[name][0]:>10.2f}" for k in PARTS)
              + f"{navigator_ratio(parts[name]):>9.2f}")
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
    header = f"{'world':<26}{'status':<9}{'sim s':>6}{'wall s':>7}{'RTF':>7}" + "".join(f"{s:>9}" for s in PARTS) + f"{'nav/PyB':>8}"
    print("shares of each run's wall time, %")
    print(header)
    print("-" * len(header))
    sums = dict.fromkeys(PARTS, 0.0)
    total_sim = total_wall = total_cpu = 0.0
    statuses = {}
    for path in paths:
        c0 = time.process_time()
        res = run(load_world(path), planner=args.planner)
        cpu = time.process_time() - c0
        parts = stage_parts(res.timing, res.wall_time)
        for k, v in parts.items():
            sums[k] += v
        total_sim += res.sim_time
        total_wall += res.wall_time
        total_cpu += cpu
        statuses[path.stem] = res.status
        print(f"{path.stem[:25]:<26}{res.status:<9}{res.sim_time:>6.1f}{res.wall_time:>7.2f}{res.sim_time / res.wall_time:>6.1f}x"
              + "".join(f"{100 * parts[k] / res.wall_time:>9.1f}" for k in PARTS) + f"{navigator_ratio(parts):>8.2f}")
    print("-" * len(header))
    rtf = total_sim / total_wall
    print(f"{'all':<26}{'':<9}{total_sim:>6.1f}{total_wall:>7.2f}{rtf:>6.1f}x"
          + "".join(f"{100 * sums[k] / total_wall:>9.1f}" for k in PARTS) + f"{navigator_ratio(sums):>8.2f}")
    print(f"{'ms per simulated second':<55}" + "".join(f"{1e3 * sums[k] / total_sim:>9.2f}" for k in PARTS))
    print(f"CPU time of the runs (this process): {total_cpu:.2f} s, {1e3 * total_cpu / total_sim:.1f} ms per simulated second, "
          f"{total_cpu / total_wall:.2f} of their wall time")
    print(f"load average {os.getloadavg()[0]:.2f} at end")
    verdicts = Verdicts(enforce=not args.no_verdict)
    ratio = navigator_ratio(sums)
    verdicts.check(f"the navigator (tracking, mapping, planning, control, loop) ≤ {TARGET_NAVIGATOR:g}× PyBullet's work "
                   "(stepping + cast)", ratio <= TARGET_NAVIGATOR, f"{ratio:.2f}x")
    verdicts.check(f"real-time factor over all worlds ≥ {TARGET_RTF:g}x", rtf >= TARGET_RTF, f"{rtf:.1f}x")
    missed = {w: s for w, s in statuses.items() if s != "arrived"}
    verdicts.check("every run arrives", not missed, f"{len(statuses) - len(missed)}/{len(statuses)} arrived"
                   + (f"; {', '.join(f'{w} {s}' for w, s in missed.items())}" if missed else ""))
    return verdicts.report()


if __name__ == "__main__":
    sys.exit(main())
