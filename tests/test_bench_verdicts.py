"""The benchmark scripts' verdicts (scripts/verdict.py): "met" / "NOT met" per target and the exit status."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))

import bench_planner
from verdict import Verdicts


@pytest.mark.parametrize("met, enforce, errors, code", [
    ((True, True), True, 0, 0),
    ((True, False), True, 0, 1),  # one missed: exit 1
    ((True, False), False, 0, 0),  # --no-verdict: printed, exit 0
    ((True, True), False, 1, 2),  # an error is no target: exit 2 whatever the flag
])
def test_each_target_is_printed_met_or_not_and_decides_the_exit_status(met, enforce, errors, code, capsys):
    v = Verdicts(enforce=enforce)
    for k, ok in enumerate(met):
        v.check(f"target {k}", ok, f"{k}.0x")
    for _ in range(errors):
        v.error("the recorded run's trajectory differs")
    assert v.report() == code
    out, err = capsys.readouterr()
    for k, ok in enumerate(met):
        assert f"  {'met' if ok else 'NOT met'}: target {k} (measured: {k}.0x)" in out.splitlines()
    assert ("error: " in err) == bool(errors)


def _tables(paper_1000=0.5, rna_1000=1.0, ended="moved 8/8", msac_r10=0.9):
    msac = {(r, p): ((msac_r10 if r == 10 else 0.5), 40) for r in (4, 6, 10, 15, 25) for p in (0.0, 0.2, 0.4)}
    planners = {"rna": {50: (0.4, ended), 1000: (rna_1000, ended)}, "rna-paper": {50: (0.4, ended), 1000: (paper_1000, ended)},
                "dstar-lite": {50: (0.3, ended), 1000: (2.0, ended)}}
    return msac, planners


@pytest.mark.parametrize("change, missed", [
    ({}, None),
    ({"paper_1000": 0.9}, "flat in world size"),
    ({"rna_1000": 2.5}, "no slower than dstar-lite"),
    ({"msac_r10": 1.1}, "faster than scipy for r ≤ 10"),
    ({"ended": "unreachable at 3/8"}, "moved on every timed decision"),
])
def test_the_planner_benchmark_misses_exactly_the_target_its_numbers_miss(change, missed):
    v = bench_planner.verdicts_of(*_tables(**change), trials=40)
    assert [t for t, ok, _ in v.targets if not ok] == ([] if missed is None else [t for t, _, _ in v.targets if missed in t])
    assert len(v.targets) == 6
