"""The oscillation measure (rna_bullet/oscillation.py): returns to a cell after a loop of driving count, steps
across a cell's edge do not; every result carries it and the bench reports it beside the clean run's length."""

from __future__ import annotations

import itertools
import math

import numpy as np

from rna_bullet.bench.report import rows_for
from rna_bullet.episode import RunConfig, run
from rna_bullet.grid import GridSpec
from rna_bullet.oscillation import REVISIT_LOOP, revisits
from rna_bullet.world import load_world

FIELD = GridSpec.for_field((12.0, 12.0), 0.5)  # cells of 0.5 m over the test paths


def samples(points, step: float = 0.05):
    """(t, x, y, yaw) samples every ``step`` metres along the polyline ``points``."""
    out, t = [], 0.0
    for (x0, y0), (x1, y1) in itertools.pairwise(points):
        n = max(1, round(math.hypot(x1 - x0, y1 - y0) / step))
        for k in range(n):
            out.append((t, x0 + (x1 - x0) * k / n, y0 + (y1 - y0) * k / n, 0.0))
            t += 0.05
    out.append((t, *points[-1], 0.0))
    return out


def test_a_straight_run_and_jitter_across_a_cells_edge_are_no_oscillation():
    assert revisits(samples([(0.25, 0.25), (10.25, 0.25)]), FIELD) == 0
    edge = [(0.49, 0.25), (0.51, 0.25)] * 200  # 400 crossings of one edge, 0.02 m each
    assert revisits(samples(edge, 0.01), FIELD) == 0


def test_every_round_of_a_loop_driven_again_counts_each_of_its_cells():
    square = [(0.25, 0.25), (2.25, 0.25), (2.25, 2.25), (0.25, 2.25), (0.25, 0.25)]  # 8 m round 16 cells of 0.5 m
    for rounds in (1, 2, 4):
        path = square + square[1:] * (rounds - 1)
        # the first round's return to its start cell, then each later round's 16 cells
        assert revisits(samples(path), FIELD) == 1 + 16 * (rounds - 1)


def test_out_and_back_counts_the_cells_left_more_than_the_loop_before():
    # out to x = 5.25 and back over cells of 0.5 m: cell k's edge x = 0.5 (k + 1) is passed on the way out and again
    # on the way back, 2 (5.25 − 0.5 (k + 1)) metres of driving later
    back = revisits(samples([(0.25, 0.25), (5.25, 0.25), (0.25, 0.25)]), FIELD)
    assert back == sum(1 for k in range(10) if 2 * (5.25 - 0.5 * (k + 1)) > REVISIT_LOOP) == 7


def test_every_result_carries_it_and_the_bench_sets_a_noisy_run_beside_its_clean_one():
    world = load_world("open_field")
    clean = run(world, "rna", seed=0, mode="grid")
    assert clean.status == "arrived" and clean.extras["revisits"] == 0
    trapped = run(load_world("u_trap"), "rna", seed=0, mode="grid")
    assert trapped.status == "arrived" and trapped.extras["revisits"] >= 1  # into the U and out again
    assert trapped.extras["revisits"] == revisits(trapped.trajectory, load_world("u_trap").grid)
    physics = run(world, "rna", seed=0, config=RunConfig(time_limit=5.0))
    assert "revisits" in physics.extras
    longer = type(clean)(**{**clean.__dict__, "path_length": clean.path_length * 1.25})
    rows = rows_for([longer], {world.name: world}, clean={(world.name, "rna"): clean})
    assert np.isclose(rows[0]["clean_length_ratio"], 1.25) and rows[0]["revisits"] == 0
