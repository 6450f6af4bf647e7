"""Benchmark: MSAC against scipy's Dijkstra on VD grids, and the per-decision time of every planner.

    .venv/bin/python scripts/bench_planner.py [--quick] [--no-verdict]

Part 1 times one MSAC call per random VD grid of (2r+1)² cells (robot in the
centre, target on the border) beside scipy.sparse.csgraph.dijkstra on the same
graph, the graph's construction included; medians and their ratio.
Part 2 walks a robot a few steps through random clutter on fields of 50², 200²
and 1000² cells, sensing a square of radius r around it into the memory grid
before each decision, and reports the median (and first) decision time of
each planner and how its walk ended (a planner that stops early is timed on
fewer decisions; the table says so).

Targets (printed "met" / "NOT met"; exit 1 when one is missed, unless
--no-verdict): MSAC's length equals scipy's on every grid; MSAC is faster than
scipy (ratio of medians < 1) for every r ≤ 10 and density; within 2x of it at
r = 25; rna-paper's decision time is flat in the world's size (the median at
1000² at most 2x the one at 50², for a field 400 times larger); rna at 1000²
is no slower than dstar-lite; every planner moved on every timed decision.

Part 3 is what avoiding moving obstacles costs: decisions in
random cluttered scenes with 0 (the baseline), 1, 4 and 10 movers heading at
the robot, with the physics robot's turn model, p50 / p95 per decision and
their ratio to the baseline, and how often the outcome was a move, a wait or
an escape; in CPU seconds of the deciding thread (time.thread_time), so that
other processes on a shared machine do not move the numbers.
Part 3 reports and has no target. Deterministic: every random draw comes from a seeded Generator.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np
from scipy.sparse.csgraph import dijkstra
from verdict import Verdicts, add_verdict_flag

from rna_bullet.grid import move_graph
from rna_bullet.planning import PLANNERS, make_planner
from rna_bullet.planning.base import FREE, OCCUPIED, PlannerConfig
from rna_bullet.planning.msac import msac


def scipy_length(blocked: np.ndarray, start, goal, neighbourhood: int = 8) -> float:
    """The baseline: build the grid's graph and run scipy's Dijkstra on it (construction included)."""
    ny = blocked.shape[1]
    graph = move_graph(blocked, neighbourhood)
    return float(dijkstra(graph, indices=start[0] * ny + start[1])[goal[0] * ny + goal[1]])


def bench_msac(trials: int) -> dict[tuple[int, float], tuple[float, int]]:
    """Per (r, density): the MSAC/scipy ratio of medians and how many of the trials agreed."""
    rng = np.random.default_rng(2024)
    print("MSAC vs scipy.sparse.csgraph.dijkstra (graph construction included), median µs per call")
    print(f"{'r':>3} {'blocked':>7} {'cells':>6} {'msac':>8} {'scipy':>8} {'msac/scipy':>10} {'agree':>6}")
    out = {}
    for r in (4, 6, 10, 15, 25):
        for p in (0.0, 0.2, 0.4):
            n = 2 * r + 1
            tm, ts, agree = [], [], 0
            for _ in range(trials):
                blocked = rng.random((n, n)) < p
                start = (r, r)
                side = int(rng.integers(4))
                k = int(rng.integers(n))
                goal = [(n - 1, k), (0, k), (k, n - 1), (k, 0)][side]
                blocked[start] = blocked[goal] = False
                t0 = time.perf_counter()
                a = msac(blocked, start, goal).length
                t1 = time.perf_counter()
                b = scipy_length(blocked, start, goal)
                t2 = time.perf_counter()
                tm.append(t1 - t0)
                ts.append(t2 - t1)
                agree += (a == b) or abs(a - b) < 1e-9
            m, s = statistics.median(tm) * 1e6, statistics.median(ts) * 1e6
            print(f"{r:>3} {p:>7.0%} {n * n:>6} {m:>8.0f} {s:>8.0f} {m / s:>10.2f} {agree:>3}/{trials}")
            out[(r, p)] = (m / s, agree)
    return out


def clutter(n: int, rng: np.random.Generator) -> np.ndarray:
    occ = np.zeros((n, n), dtype=bool)
    for _ in range(n * n // 60):  # small boxes, ~10% of the field
        i, j = int(rng.integers(n)), int(rng.integers(n))
        occ[i:i + int(rng.integers(1, 4)), j:j + int(rng.integers(1, 4))] = True
    return occ


def bench_planners(steps: int) -> dict[str, dict[int, tuple[float, str]]]:
    """Per planner and field size: the median decision time (ms) after the first, and how the walk ended."""
    r = 6
    print(f"\nPer-decision time (ms), r = {r}, robot walking {steps} decisions through ~10% clutter; "
          "median (first decision in brackets), and how the walk ended")
    print(f"{'planner':>13} " + " ".join(f"{f'{n}²':>30}" for n in (50, 200, 1000)))
    worlds = {}
    for n in (50, 200, 1000):
        rng = np.random.default_rng(n)
        occ = clutter(n, rng)
        start, goal = (3, 3), (n - 4, n - 4)
        occ[0:7, 0:7] = False
        occ[n - 7:, n - 7:] = False
        worlds[n] = (occ, start, goal)
    table: dict[str, dict[int, tuple[float, str]]] = {}
    for name in PLANNERS:
        cells = []
        table[name] = {}
        for n, (occ, start, goal) in worlds.items():
            cfg = PlannerConfig(cell=0.5, shape=(n, n), visual_range=r)
            try:
                planner = make_planner(name, cfg, true_static=occ)
            except ImportError as exc:
                cells.append(f"skipped ({exc.name})")
                continue
            memory = np.zeros((n, n), dtype=np.uint8)
            robot = start
            times = []
            ended = f"moved {steps}/{steps}"
            for s in range(steps):
                lo = (max(robot[0] - r, 0), max(robot[1] - r, 0))
                win = occ[lo[0]:robot[0] + r + 1, lo[1]:robot[1] + r + 1]
                memory[lo[0]:robot[0] + r + 1, lo[1]:robot[1] + r + 1] = np.where(win, OCCUPIED, FREE)
                t0 = time.perf_counter()
                d = planner.decide(memory, robot, goal, [], float(s))
                times.append(time.perf_counter() - t0)
                if d.status != "move":
                    ended = f"{d.status} at {s + 1}/{steps}"
                    break
                robot = d.next_cell
            later = times[1:] or times
            median = statistics.median(later) * 1e3
            table[name][n] = (median, ended)
            cells.append(f"{median:7.2f} ({times[0] * 1e3:7.1f}) {ended}")
        print(f"{name:>13} " + " ".join(f"{c:>30}" for c in cells))
    return table


def verdicts_of(msac_table, planner_table, trials: int, enforce: bool = True) -> Verdicts:
    """The targets of the docstring, judged on the two tables."""
    v = Verdicts(enforce)
    agree, total = sum(a for _, a in msac_table.values()), trials * len(msac_table)
    v.check("MSAC's length equals scipy's on every grid", agree == total, f"{agree}/{total}")
    small = {k: ratio for k, (ratio, _) in msac_table.items() if k[0] <= 10}
    worst = max(small, key=small.get)
    v.check("MSAC faster than scipy for r ≤ 10 (every density)", small[worst] < 1.0,
            f"worst msac/scipy {small[worst]:.2f} at r = {worst[0]}, {worst[1]:.0%} blocked")
    big = max(ratio for (r, _), (ratio, _) in msac_table.items() if r == 25)
    v.check("MSAC within 2x of scipy at r = 25", big <= 2.0, f"worst msac/scipy {big:.2f}")
    paper = planner_table.get("rna-paper", {})
    if 50 in paper and 1000 in paper:
        flat = paper[1000][0] / paper[50][0]
        v.check("rna-paper's decision time flat in world size (1000² ≤ 2x 50²)", flat <= 2.0, f"{flat:.2f}x")
    rna, dstar = planner_table.get("rna", {}).get(1000), planner_table.get("dstar-lite", {}).get(1000)
    if rna and dstar:
        v.check("rna at 1000² no slower than dstar-lite", rna[0] <= dstar[0], f"{rna[0]:.2f} ms vs {dstar[0]:.2f} ms")
    stopped = [f"{name} {n}²: {ended}" for name, row in planner_table.items() for n, (_, ended) in row.items()
               if not ended.startswith("moved")]
    v.check("every planner moved on every timed decision", not stopped, "; ".join(stopped) or "all moved")
    return v


def _physics_config(n: int) -> PlannerConfig:
    """The planner configuration the physics loop uses (its controller's turn model, the robot's acceleration)."""
    try:
        from rna_bullet.planning.base import TurnModel
    except ImportError:  # older trees: a turn rate only
        return PlannerConfig(cell=0.5, shape=(n, n), visual_range=6, turn_rate=2.0)
    return PlannerConfig(cell=0.5, shape=(n, n), visual_range=6, turn=TurnModel(max_rate=2.0), acceleration=5.0)


def bench_movers(trials: int) -> None:
    from rna_bullet.planning.base import MovingObstacle

    n = 40
    print(f"\nDecision CPU time with moving obstacles (ms), {trials} random scenes of {n}² cells with ~10% clutter, "
          "movers within 3 m heading at the robot")
    print(f"{'planner':>11} {'movers':>6} {'p50':>7} {'p95':>7} {'p50/base':>8} {'p95/base':>8} {'move':>5} {'wait':>5} {'escape':>6}")
    for name in ("rna", "dstar-lite", "rna-paper"):
        base = None
        for k in (0, 1, 4, 10):
            rng = np.random.default_rng(77)
            times, counts = [], {"move": 0, "wait": 0, "escape": 0}
            for _ in range(trials):
                occ = clutter(n, rng)
                robot = (int(rng.integers(8, n - 8)), int(rng.integers(8, n - 8)))
                goal = (int(rng.integers(n)), int(rng.integers(n)))
                occ[robot[0] - 1:robot[0] + 2, robot[1] - 1:robot[1] + 2] = False
                occ[goal] = False
                memory = np.where(occ, OCCUPIED, FREE).astype(np.uint8)
                here = ((robot[0] + 0.5) * 0.5, (robot[1] + 0.5) * 0.5)
                movers = []
                for _m in range(k):
                    a, dist, speed = rng.uniform(0, 2 * np.pi), rng.uniform(0.8, 3.0), rng.uniform(0.15, 0.4)
                    p = (here[0] + dist * np.cos(a), here[1] + dist * np.sin(a))
                    aim = np.arctan2(here[1] - p[1], here[0] - p[0]) + rng.uniform(-0.4, 0.4)
                    movers.append(MovingObstacle(position=p, velocity=(speed * np.cos(aim), speed * np.sin(aim)),
                                                 radius=float(rng.uniform(0.2, 0.45)), t=0.0))
                heading = float(rng.uniform(-np.pi, np.pi))
                planner = make_planner(name, _physics_config(n))
                try:
                    t0 = time.thread_time()
                    d = planner.decide(memory, robot, goal, movers, 0.0, heading=heading, position=here)
                except TypeError:  # older trees: no position
                    t0 = time.thread_time()
                    d = planner.decide(memory, robot, goal, movers, 0.0, heading=heading)
                times.append(time.thread_time() - t0)
                counts["escape" if d.evaded else d.status if d.status in counts else "wait"] += 1
            p50, p95 = np.percentile(times, 50) * 1e3, np.percentile(times, 95) * 1e3
            base = base or (p50, p95)
            print(f"{name:>11} {k:>6} {p50:>7.2f} {p95:>7.2f} {p50 / base[0]:>8.2f} {p95 / base[1]:>8.2f} "
                  f"{counts['move']:>5} {counts['wait']:>5} {counts['escape']:>6}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer trials and steps")
    ap.add_argument("--movers-only", action="store_true", help="part 3 only (no verdict)")
    add_verdict_flag(ap)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    trials = 40 if args.quick else 150
    if args.movers_only:
        bench_movers(60 if args.quick else 200)
        print(f"\ntotal {time.perf_counter() - t0:.0f} s")
        return 0
    msac_table = bench_msac(trials)
    planner_table = bench_planners(8 if args.quick else 25)
    bench_movers(60 if args.quick else 200)
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")
    return verdicts_of(msac_table, planner_table, trials, enforce=not args.no_verdict).report()


if __name__ == "__main__":
    sys.exit(main())
