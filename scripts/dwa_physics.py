"""`dwa` in physics before it joins the episode loop: arrival, contacts and time on shipped worlds.

    python scripts/dwa_physics.py [--seed 0] [--noise 0.0] [--compare] [WORLD ...]

A stand-in for the loop's integration (issue 17): the same PyBullet simulation,
lidar, memory grid and tracker as ``rna_bullet.episode`` builds them, and the
DWA controller (``rna_bullet.control.dwa``) driving the wheels directly at the
loop's 60 Hz control ticks (it decides every 1/20 s and holds its command in
between). A clear-map request is honoured by starting a fresh memory grid.
Collision-free is judged by physics: the run ends at the first contact.
``--compare`` also runs ``rna`` through the real runner on the same world and
seed and prints the ratio of the times to goal (dwa / rna).
"""

from __future__ import annotations

import argparse
import math
import os
import time
from dataclasses import replace

import numpy as np

from rna_bullet.control.dwa import DWAConfig, DWAController
from rna_bullet.episode import RunConfig, run
from rna_bullet.perception.mapping import MemoryGrid
from rna_bullet.perception.tracking import Tracker, TrackerConfig
from rna_bullet.planning.base import PlannerConfig
from rna_bullet.robot_model import RobotGeometry
from rna_bullet.sim.lidar import Lidar, LidarConfig
from rna_bullet.sim.physics import PHYSICS_HZ, Simulation
from rna_bullet.world import disc_cells, load_world, resolve_world_path

DEFAULT_WORLDS = ("open_field", "clutter", "crossing")


def run_dwa(world, seed: int = 0, noise: float = 0.0) -> dict:
    """One episode with the DWA controller; returns status, times, clearance and the controller's counters."""
    rc = RunConfig(range_sigma=noise)
    rng = np.random.default_rng(seed)
    geom = RobotGeometry.from_urdf()
    pcfg = replace(PlannerConfig.for_world(world, geom.footprint_radius), turn_rate=2.0, reverse=True)
    ctrl = DWAController(DWAConfig.for_robot(world.robot.speed, 2.0, reverse=pcfg.reverse), pcfg)
    sim = Simulation(world, geom)
    try:
        lidar = Lidar(sim.client, sim.robot.body_id, LidarConfig.for_world(
            world, footprint_radius=geom.footprint_radius, n_rays=rc.lidar_rays, rate_hz=rc.lidar_rate,
            range_sigma=noise, num_threads=rc.lidar_threads), rng)
        memory = MemoryGrid.for_noise(world.grid, noise, hold=rc.map_hold)
        tracker = Tracker(TrackerConfig.for_noise(noise))
        goal_xy = world.grid.center(world.goal_cell)
        steps_scan, steps_control = round(PHYSICS_HZ / rc.lidar_rate), round(PHYSICS_HZ / rc.control_hz)
        limit = world.effective_time_limit
        tracks, status, message, decide_s, decisions, last = (), "timeout", "", 0.0, 0, None
        wall0 = time.perf_counter()
        while sim.t < limit - 1e-9:
            if sim.steps % steps_scan == 0:
                scan = lidar.scan(sim.robot.pose(), sim.t)
                tracks = tuple(tracker.update(scan, memory))
                memory.update(scan, exclude=tracker.moving_indices)
                for track in tracks:
                    memory.release(disc_cells(track.position, track.radius + world.cell / 2, world.grid))
            pose = sim.robot.pose()
            if math.dist(pose[:2], goal_xy) <= world.cell / 2:
                status = "arrived"
                break
            t0 = time.perf_counter()
            cmd = ctrl.command(pose, sim.robot.velocity(), memory.planning_state, tracks, goal_xy, sim.t)
            decide_s += time.perf_counter() - t0
            if cmd is not last:
                decisions, last = decisions + 1, cmd
            if cmd.clear_map:  # the memory grid is perception's: a fresh one is the cleared map
                memory = MemoryGrid.for_noise(world.grid, noise, hold=rc.map_hold)
            sim.robot.drive(cmd.v, cmd.omega)
            contacts = []
            for _ in range(steps_control):
                contacts = sim.step()
                if contacts:
                    break
            if contacts:
                status, message = "collision", f"touched {contacts[0].body} at t = {contacts[0].t:.2f} s"
                break
        return {"status": status, "message": message, "sim_time": sim.t, "wall": time.perf_counter() - wall0,
                "min_clearance": sim.min_clearance, "decision_ms": 1e3 * decide_s / max(decisions, 1), **ctrl.extras()}
    finally:
        sim.close()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("worlds", nargs="*", help=f"worlds (default: {', '.join(DEFAULT_WORLDS)})")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--noise", type=float, default=0.0, help="lidar range noise sigma, metres")
    ap.add_argument("--compare", action="store_true", help="also run rna through the runner and print the time ratio")
    args = ap.parse_args(argv)
    print(f"seed {args.seed}; range noise {args.noise} m; {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}")
    print(f"{'world':<22}{'status':<11}{'sim s':>7}{'clear m':>9}{'recov':>6}{'plans':>6}{'ms/dec':>8}"
          + (f"{'rna':>10}{'rna s':>7}{'dwa/rna':>8}" if args.compare else ""))
    failed = 0
    for name in args.worlds or DEFAULT_WORLDS:
        world = load_world(resolve_world_path(name))
        r = run_dwa(world, args.seed, args.noise)
        failed += r["status"] != "arrived"
        line = (f"{world.name:<22}{r['status']:<11}{r['sim_time']:>7.1f}{r['min_clearance']:>9.3f}{r['recoveries']:>6}"
                f"{r['global_plans']:>6}{r['decision_ms']:>8.2f}")
        if args.compare:
            base = run(world, "rna", seed=args.seed, config=RunConfig(range_sigma=args.noise))
            ratio = r["sim_time"] / base.sim_time if base.status == "arrived" and r["status"] == "arrived" else math.nan
            line += f"{base.status:>10}{base.sim_time:>7.1f}{ratio:>8.2f}"
        print(line + (f"  {r['message']}" if r["message"] else ""), flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
