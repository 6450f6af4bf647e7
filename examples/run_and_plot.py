"""Run one world in physics and picture the run.

RNA drives the shipped world "crossing" (two movers pacing across the way) in a
headless PyBullet simulation (DIRECT mode: no window); the run result is saved
as JSON and the whole run drawn in one picture (axes in metres, the trajectory
coloured by time, the movers' swept paths, sub-goals and predicted collisions).

    python examples/run_and_plot.py [OUT_DIR]      # default out/examples
"""

from __future__ import annotations

import sys
from pathlib import Path

import rna_bullet
from rna_bullet.record import plot_run


def main(out: str = "out/examples") -> int:
    world = rna_bullet.load_world("crossing")  # a shipped name, or the path of any world file
    result = rna_bullet.run(world, planner="rna", seed=0, mode="physics")
    print(result)
    xy = result.trajectory_array()[:, 1:3]  # columns t, x, y, yaw: here x and y
    print(f"{len(xy)} samples from ({xy[0, 0]:.2f}, {xy[0, 1]:.2f}) to ({xy[-1, 0]:.2f}, {xy[-1, 1]:.2f}) m; "
          f"{result.predicted_collisions} collisions predicted (each re-planned around), "
          f"closest approach to anything {result.min_clearance:.3f} m")
    picture = plot_run(world, result, Path(out) / "crossing.png")
    saved = result.save(Path(out) / "crossing.json")
    print(f"wrote {saved} and {picture}")
    return 0 if result.status == "arrived" else 1


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
