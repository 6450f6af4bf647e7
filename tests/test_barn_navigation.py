"""BARN worlds imported from grid_N.npy and navigated by `rna` in physics: arrival with no contact.

The worlds are the first N_WORLDS of the benchmark copy in numerical order (no
picking): BARN at 0.15 m with the 0.17 m robot and the default 0.05 m safety
margin plans on the grid inflated by one cell (ALGORITHM.md Section 1).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from rna_bullet.importers import import_map

BENCH = Path(__file__).resolve().parents[2] / "shared" / "benchmarks"
GRIDS = BENCH / "barn" / "grid_files"
N_WORLDS = 25
MIN_ARRIVED = 20

pytestmark = pytest.mark.skipif(not GRIDS.is_dir(), reason=f"BARN grids not found at {GRIDS} (../shared/benchmarks from the repo)")


def _first_worlds(n: int) -> list[Path]:
    return sorted(GRIDS.glob("grid_*.npy"), key=lambda p: int(p.stem.split("_")[1]))[:n]


def test_barn_world_imports_and_rna_arrives_without_contact():
    from rna_bullet.runner import run

    outcomes = {}
    for grid in _first_worlds(N_WORLDS):
        world = import_map(grid).world
        res = run(world, planner="rna", seed=0, mode="physics")
        outcomes[grid.stem] = (res.status, len(res.collisions))
    arrived = [k for k, (status, contacts) in outcomes.items() if status == "arrived" and contacts == 0]
    assert len(outcomes) == N_WORLDS
    assert len(arrived) >= MIN_ARRIVED, f"{len(arrived)}/{N_WORLDS} arrived without contact: {outcomes}"
