"""A regression found on a public benchmark map: RNA's sub-goal must not oscillate between two cells.

On MovingAI's warehouse-10-20-10-2-1 the robot reached the aisle beside the
goal's shelf and then stepped back and forth between two cells until its time
ran out: from one the goal was inside VD and reachable only the long way round,
from the next it was outside and the way past the shelf's far end looked best.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from rna_bullet.episode import run
from rna_bullet.importers import import_map

MAPF = Path(__file__).resolve().parents[2] / "shared" / "benchmarks" / "movingai" / "mapf"
NAME = "warehouse-10-20-10-2-1"


@pytest.mark.needs_data(MAPF / f"{NAME}.map")  # skipped without the data, failed when CI=true (tests/conftest.py)
@pytest.mark.parametrize("problem", [2, 555])
def test_rna_crosses_the_warehouse_without_walking_back_and_forth(problem):
    world = import_map(MAPF / f"{NAME}.map", scen=MAPF / f"{NAME}-random-1.scen", problem=problem).world
    rna = run(world, planner="rna", mode="grid")
    dstar = run(world, planner="dstar-lite", mode="grid")
    assert dstar.status == "arrived"
    assert rna.status == "arrived", rna.message
    assert rna.path_length <= 1.5 * dstar.path_length
