"""What inflating by the circumscribed radius costs a rectangular robot on BARN: connected worlds per radius.

    .venv/bin/python scripts/barn_footprint.py [--bench ../shared/benchmarks] [--robot jackal]

For every BARN world (grid_N.npy): is BARN's start connected to its goal on the
grid inflated by the robot's inscribed radius, and by its circumscribed radius,
each plus a safety margin of 0 and of the default 0.05 m? Answered twice, by the
importer's endpoint check (importers/boxes.check_endpoints) and by the test
oracle (tests/oracles.py: disc-against-square inflation, scipy's Dijkstra), with
the field's edge a wall; the two must agree. A world disconnected at a radius
cannot be planned at that radius at all. Prints the counts and the worlds that
only the inscribed radius connects.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from oracles import inflate_disc, shortest_length

from rna_bullet.importers import import_map
from rna_bullet.importers.boxes import check_endpoints
from rna_bullet.robot_model import load_model
from rna_bullet.world import WorldError, static_occupancy

MARGINS = (0.0, 0.05)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bench", default=str(ROOT.parent / "shared" / "benchmarks"), help="the benchmarks folder")
    parser.add_argument("--robot", default="jackal", help="robot model (default jackal)")
    args = parser.parse_args(argv)
    grids = sorted((Path(args.bench) / "barn" / "grid_files").glob("grid_*.npy"), key=lambda p: int(p.stem.split("_")[1]))
    if not grids:
        print(f"no BARN grids under {args.bench}/barn/grid_files", file=sys.stderr)
        return 2
    model = load_model(args.robot)
    radii = {"inscribed": model.inscribed_radius, "circumscribed": model.footprint_radius}
    connected = {(kind, m): [] for kind in radii for m in MARGINS}
    disagree = []
    for g in grids:
        world = import_map(g, margin=0.0).world  # the disc at no margin: always accepted; only its geometry is used
        occ = static_occupancy(world)
        walled = np.pad(occ, 1, constant_values=True)
        for kind, radius in radii.items():
            for m in MARGINS:
                oracle = math.isfinite(shortest_length(inflate_disc(walled, radius + m, world.cell)[1:-1, 1:-1],
                                                       world.start_cell, world.goal_cell))
                try:
                    check_endpoints(occ, world.cell, world.start_cell, world.goal_cell, radius, m, str(g))
                    importer = True
                except WorldError:
                    importer = False
                if importer != oracle:
                    disagree.append((g.stem, kind, m))
                if oracle:
                    connected[(kind, m)].append(g.stem)
    n = len(grids)
    print(f"{n} BARN worlds, robot {args.robot!r}: inscribed radius {radii['inscribed']:.3f} m, circumscribed {radii['circumscribed']:.3f} m, "
          f"cell {world.cell:g} m")
    print(f"{'inflation':>14} {'margin':>7} {'connected':>10} {'disconnected':>13}")
    for (kind, m), names in connected.items():
        print(f"{kind:>14} {m:>7.2f} {len(names):>10} {n - len(names):>13}")
    for m in MARGINS:
        only = sorted(set(connected[("inscribed", m)]) - set(connected[("circumscribed", m)]), key=lambda s: int(s.split("_")[1]))
        print(f"margin {m:.2f}: {len(only)} worlds connected at the inscribed radius only: {', '.join(only[:12])}{' ...' if len(only) > 12 else ''}")
    print(f"importer vs oracle: {len(disagree)} disagreements" + (f": {disagree[:5]}" if disagree else ""))
    return 1 if disagree else 0


if __name__ == "__main__":
    sys.exit(main())
