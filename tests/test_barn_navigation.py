"""BARN worlds imported from grid_N.npy and navigated by `rna` in physics: arrival with no contact.

The worlds are the first N_WORLDS of the benchmark copy in numerical order (no
picking): BARN at 0.15 m with the 0.17 m robot and the default 0.05 m safety
margin plans on the grid inflated by one cell (ALGORITHM.md Section 1).

The worlds expected to arrive are pinned by name: every one of the 25 arrived
without contact when the pin was set (seed 0). A world that stops arriving
fails the test, and so does one that starts arriving after being dropped from
the pin: any change to EXPECTED_ARRIVALS must be explained in its commit.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from rna_bullet.importers import import_map

BENCH = Path(__file__).resolve().parents[2] / "shared" / "benchmarks"
GRIDS = BENCH / "barn" / "grid_files"
N_WORLDS = 25
#: The first 25 BARN worlds of the copy (grid_6, 12, 18 and 24 are not in it); all arrived without contact.
EXPECTED_ARRIVALS = frozenset(
    f"grid_{n}" for n in (1, 2, 3, 4, 5, 7, 8, 9, 10, 11, 13, 14, 15, 16, 17, 19, 20, 21, 22, 23, 25, 26, 27, 28, 29)
)

pytestmark = pytest.mark.needs_data(GRIDS)  # skipped without the data, failed when CI=true (tests/conftest.py)


def _first_worlds(n: int) -> list[Path]:
    return sorted(GRIDS.glob("grid_*.npy"), key=lambda p: int(p.stem.split("_")[1]))[:n]


def test_barn_world_imports_and_rna_arrives_without_contact_on_the_pinned_worlds():
    from rna_bullet.episode import run

    outcomes = {}
    for grid in _first_worlds(N_WORLDS):
        world = import_map(grid).world
        res = run(world, planner="rna", seed=0, mode="physics")
        outcomes[grid.stem] = (res.status, len(res.collisions))
    assert set(outcomes) >= EXPECTED_ARRIVALS and len(outcomes) == N_WORLDS
    arrived = {k for k, (status, contacts) in outcomes.items() if status == "arrived" and contacts == 0}
    lost, gained = sorted(EXPECTED_ARRIVALS - arrived), sorted(arrived - EXPECTED_ARRIVALS)
    assert not lost and not gained, (
        f"no longer arriving without contact: {[(k, outcomes[k]) for k in lost]}; newly arriving: {gained} "
        "(update EXPECTED_ARRIVALS and explain the change in the commit)"
    )
