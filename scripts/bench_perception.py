"""Per-scan cost of perception beside the cost of casting the scan itself.

Runs a shipped world (default: "default", with two movers) with the robot
weaving through it, scanning at the lidar rate, and times per scan:
  cast    the rayTestBatch call(s) of the scan (Lidar.last_cast_seconds),
  map     MemoryGrid.update,
  track   Tracker.update,
then prints medians, 95th percentiles and the ratios to the cast time.

Target (printed "met" / "NOT met"; exit 1 when missed, unless --no-verdict):
a scan updates the map in less time than PyBullet takes to cast its rays
(median map update / median cast < 1).

    .venv/bin/python scripts/bench_perception.py [--world default] [--scans 400] [--rays 360] [--noise 0.0] [--no-verdict]
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np
from verdict import Verdicts, add_verdict_flag

from rna_bullet.perception.mapping import MemoryGrid
from rna_bullet.perception.tracking import Tracker, TrackerConfig
from rna_bullet.sim.lidar import Lidar, LidarConfig
from rna_bullet.sim.physics import PHYSICS_HZ, Simulation
from rna_bullet.world import load_world, resolve_world_path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="default")
    ap.add_argument("--scans", type=int, default=400)
    ap.add_argument("--rays", type=int, default=360)
    ap.add_argument("--noise", type=float, default=0.0, help="range sigma, metres (dropout 5%% when > 0)")
    add_verdict_flag(ap)
    args = ap.parse_args(argv)

    world = load_world(resolve_world_path(args.world))
    sim = Simulation(world)
    cfg = LidarConfig.for_world(
        world, sim.robot.geometry.footprint_radius, n_rays=args.rays, range_sigma=args.noise, dropout=0.05 if args.noise > 0 else 0.0
    )
    lidar = Lidar(sim.client, sim.robot.body_id, cfg, np.random.default_rng(0))
    memory = MemoryGrid.for_noise(world.grid, cfg.range_sigma)
    tracker = Tracker(TrackerConfig.for_noise(cfg.range_sigma))
    steps = round(PHYSICS_HZ / cfg.rate_hz)
    cast, mapping, tracking, reports = [], [], [], 0
    for k in range(args.scans):
        sim.robot.drive(0.3, 0.7 * math.sin(k / 15.0))
        sim.step(steps)
        scan = lidar.scan(sim.robot.pose(), sim.t)
        cast.append(lidar.last_cast_seconds)
        t0 = time.perf_counter()
        movers = tracker.update(scan, memory)
        t1 = time.perf_counter()
        memory.update(scan, exclude=tracker.moving_indices)
        t2 = time.perf_counter()
        tracking.append(t1 - t0)
        mapping.append(t2 - t1)
        reports += len(movers)
    sim.close()

    c = np.median(cast)
    print(f"world {world.name}: {args.scans} scans of {cfg.n_rays} rays, range {cfg.max_range:.2f} m, "
          f"grid {world.grid.shape}, noise {cfg.range_sigma} m; moving-obstacle reports: {reports}")
    print(f"{'':14s}{'median ms':>10s}{'p95 ms':>10s}{'median / cast':>15s}")
    for name, xs in (("rayTestBatch", cast), ("map update", mapping), ("tracking", tracking),
                     ("map+tracking", np.add(mapping, tracking))):
        print(f"{name:14s}{np.median(xs) * 1e3:10.3f}{np.percentile(xs, 95) * 1e3:10.3f}{np.median(xs) / c:15.2f}")
    verdicts = Verdicts(enforce=not args.no_verdict)
    ratio = float(np.median(mapping) / c)
    verdicts.check("map update faster than the ray cast (median update / median cast < 1)", ratio < 1.0, f"{ratio:.2f}")
    return verdicts.report()


if __name__ == "__main__":
    sys.exit(main())
