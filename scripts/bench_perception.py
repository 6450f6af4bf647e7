"""Per-scan cost of perception beside the cost of casting the scan itself.

Runs a shipped world (default: "default", with two movers) with the robot
weaving through it, scanning at the lidar rate, and times per scan:
  cast    the rayTestBatch call(s) of the scan (Lidar.last_cast_seconds),
  map     MemoryGrid.update,
  track   Tracker.update,
then prints medians, 95th percentiles and the ratios to the cast time, by the
wall clock and by this thread's CPU time (the second is not disturbed by other
processes on a shared machine; both are measured on the same scans).

Targets (printed "met" / "NOT met"; exit 1 when one is missed, unless --no-verdict):
a scan updates the map in less CPU time than PyBullet takes to cast its rays
(median map update / median cast < 1), and with noise in at most 0.6 of it (issue 12).

    .venv/bin/python scripts/bench_perception.py [--world default] [--scans 400] [--rays 360] [--noise SIGMA[,DROPOUT]] [--no-verdict]

``--noise 0.02`` means σ = 2 cm with 5 % dropout (the issue's setting); ``--noise 0.02,0.1`` sets both.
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
    ap.add_argument("--noise", default="0", help="range sigma in metres[,dropout] (dropout 5%% when only sigma > 0 is given)")
    add_verdict_flag(ap)
    args = ap.parse_args(argv)
    parts = [float(x) for x in args.noise.split(",")]
    sigma = parts[0]
    dropout = parts[1] if len(parts) > 1 else (0.05 if sigma > 0 else 0.0)

    world = load_world(resolve_world_path(args.world))
    sim = Simulation(world)
    cfg = LidarConfig.for_world(world, sim.robot.geometry.footprint_radius, n_rays=args.rays, range_sigma=sigma, dropout=dropout)
    lidar = Lidar(sim.client, sim.robot.body_id, cfg, np.random.default_rng(0))
    lidar.cpu_timing = True
    memory = MemoryGrid.for_noise(world.grid, cfg.range_sigma)
    tracker = Tracker(TrackerConfig.for_noise(cfg.range_sigma))
    steps = round(PHYSICS_HZ / cfg.rate_hz)
    times = {clock: {"cast": [], "map": [], "track": []} for clock in ("wall", "cpu")}
    reports = 0
    for k in range(args.scans):
        sim.robot.drive(0.3, 0.7 * math.sin(k / 15.0))
        sim.step(steps)
        scan = lidar.scan(sim.robot.pose(), sim.t)
        times["wall"]["cast"].append(lidar.last_cast_seconds)
        times["cpu"]["cast"].append(lidar.last_cast_cpu_seconds)
        t0, c0 = time.perf_counter(), time.thread_time()
        movers = tracker.update(scan, memory)
        t1, c1 = time.perf_counter(), time.thread_time()
        memory.update(scan, exclude=tracker.moving_indices)
        t2, c2 = time.perf_counter(), time.thread_time()
        for clock, (a, b, c) in (("wall", (t0, t1, t2)), ("cpu", (c0, c1, c2))):
            times[clock]["track"].append(b - a)
            times[clock]["map"].append(c - b)
        reports += len(movers)
    sim.close()

    print(f"world {world.name}: {args.scans} scans of {cfg.n_rays} rays, range {cfg.max_range:.2f} m, grid {world.grid.shape}, "
          f"noise {cfg.range_sigma} m, dropout {cfg.dropout}; moving-obstacle reports: {reports}")
    print(f"{'':14s}{'wall median ms':>15s}{'p95 ms':>9s}{'/ cast':>8s}{'CPU median ms':>15s}{'p95 ms':>9s}{'/ cast':>8s}")
    rows = (("rayTestBatch", "cast"), ("map update", "map"), ("tracking", "track"), ("map+tracking", None))
    for name, key in rows:
        line = f"{name:14s}"
        for clock, width in (("wall", 15), ("cpu", 15)):
            t = times[clock]
            xs = np.add(t["map"], t["track"]) if key is None else t[key]
            line += f"{np.median(xs) * 1e3:{width}.3f}{np.percentile(xs, 95) * 1e3:9.3f}{np.median(xs) / np.median(t['cast']):8.2f}"
        print(line)
    cpu = times["cpu"]
    ratio = float(np.median(cpu["map"]) / np.median(cpu["cast"]))
    verdicts = Verdicts(enforce=not args.no_verdict)
    verdicts.check("map update faster than the ray cast (CPU median update / median cast < 1)", ratio < 1.0, f"{ratio:.2f}")
    if sigma > 0 or dropout > 0:
        verdicts.check("noisy map update at most 0.6 of the ray cast (CPU medians)", ratio <= 0.6, f"{ratio:.2f}")
    return verdicts.report()


if __name__ == "__main__":
    sys.exit(main())
