"""Import times and box counts for the benchmark maps (ROS map_server, MovingAI, BARN).

    .venv/bin/python scripts/bench_import.py [--bench ../shared/benchmarks] [--repeat 3]

For each map: the best of --repeat wall times of ``import_map`` (read, threshold,
resample, boxes, endpoint check), of ``save_world`` (the TOML text, atomic) and
of ``load_world`` of the written file (its validation), the grid, the occupied
fraction and the number of boxes / cylinders.

Targets (printed "met" / "NOT met"; exit 1 when one is missed, unless
--no-verdict): every map imports in at most 3 s ("a 384×384 map in under a few
seconds") into at most 3000 boxes ("a few thousand").
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from verdict import Verdicts, add_verdict_flag

from rna_bullet.importers import import_map
from rna_bullet.world import load_world, save_world

ROOT = Path(__file__).resolve().parents[1]
MAX_IMPORT_S = 3.0
MAX_BOXES = 3000

ROS = [
    # yaml, start, goal (map frame, metres), cell
    ("ros_maps/nav2_bringup/tb3_sandbox.yaml", (-2.0, -0.5), (1.8, 0.5), None),
    ("ros_maps/nav2_bringup/tb3_sandbox.yaml", (-1.6, -0.9), (-1.6, 0.4), 0.25),
    ("ros_maps/turtlebot3/map.yaml", (-2.0, -0.5), (1.8, 0.5), None),
    ("ros_maps/turtlebot3/map.yaml", (-1.6, -0.9), (-1.6, 0.4), 0.25),
    ("ros_maps/nav2_bringup/depot.yaml", (2.0, 2.0), (28.0, 13.0), None),
    ("ros_maps/nav2_bringup/depot.yaml", (2.0, 2.0), (28.0, 13.0), 0.25),
    ("ros_maps/nav2_bringup/warehouse.yaml", (0.0, 0.0), (5.0, 5.0), None),
    ("ros_maps/nav2_bringup/warehouse.yaml", (0.0, 0.0), (5.0, 5.0), 0.25),
]
MOVINGAI = ["movingai/mapf/den520d.map", "movingai/mapf/Paris_1_256.map", "movingai/street/Boston_2_256.map", "movingai/mapf/maze-128-128-2.map"]
BARN = ["barn/grid_files/grid_1.npy", "barn/grid_files/grid_100.npy"]


def best(fn, repeat: int):
    out, times = None, []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return out, min(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench", type=Path, default=ROOT.parent / "shared" / "benchmarks")
    ap.add_argument("--repeat", type=int, default=3)
    add_verdict_flag(ap)
    args = ap.parse_args(argv)
    jobs = [(rel, {"start": s, "goal": g, "cell": c}) for rel, s, g, c in ROS]
    for rel in MOVINGAI:
        p = args.bench / rel
        scen = p.with_name(p.stem + "-random-1.scen")
        scen = scen if scen.exists() else p.with_name(p.name + ".scen")
        jobs.append((rel, {"scen": scen, "problem": 0}))
    jobs += [(rel, {}) for rel in BARN]
    import_map(args.bench / BARN[0])  # warm-up: imports scipy and reads the URDF once
    slowest, most = (0.0, ""), (0, "")
    print(f"{'map':44s} {'cell':>5s} {'grid':>11s} {'occ':>6s} {'boxes':>6s} {'cyl':>4s} {'import s':>9s} {'save s':>7s} {'load s':>7s}")
    with tempfile.TemporaryDirectory() as tmp:
        for rel, kw in jobs:
            imp, t_imp = best(lambda: import_map(args.bench / rel, **kw), args.repeat)  # noqa: B023
            out = Path(tmp) / "w.toml"
            _, t_save = best(lambda: save_world(imp.world, out), args.repeat)  # noqa: B023
            _, t_load = best(lambda: load_world(out), 1)  # noqa: B023
            w = imp.world
            slowest, most = max(slowest, (t_imp, f"{rel} at {w.cell:g} m")), max(most, (len(w.boxes), f"{rel} at {w.cell:g} m"))
            nx, ny = w.grid.shape
            print(
                f"{rel:44s} {w.cell:5g} {f'{nx}x{ny}':>11s} {imp.occupancy.mean():6.1%} {len(w.boxes):6d} {len(w.cylinders):4d} "
                f"{t_imp:9.3f} {t_save:7.3f} {t_load:7.3f}",
                flush=True,
            )
    verdicts = Verdicts(enforce=not args.no_verdict)
    verdicts.check(f"every map imports in ≤ {MAX_IMPORT_S:g} s", slowest[0] <= MAX_IMPORT_S, f"slowest {slowest[0]:.3f} s, {slowest[1]}")
    verdicts.check(f"every map becomes ≤ {MAX_BOXES} boxes", most[0] <= MAX_BOXES, f"most {most[0]}, {most[1]}")
    return verdicts.report()


if __name__ == "__main__":
    sys.exit(main())
