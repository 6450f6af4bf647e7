"""Every sample output in docs/ is what the program prints now (scripts/doc_samples.py rewrites them)."""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent.parent
spec = importlib.util.spec_from_file_location("doc_samples", HERE / "scripts" / "doc_samples.py")
doc_samples = importlib.util.module_from_spec(spec)
sys.modules["doc_samples"] = doc_samples  # its dataclasses look their module up
spec.loader.exec_module(doc_samples)


@pytest.fixture(scope="module")
def runner(tmp_path_factory):
    return doc_samples.Runner(tmp_path_factory.mktemp("samples"))  # one run of each command for all samples


@pytest.mark.parametrize("sample", doc_samples.SAMPLES, ids=lambda s: s.name)
def test_the_sample_in_the_docs_is_what_the_program_prints(sample, runner):
    now = doc_samples.made(sample, runner)
    assert now, f"sample {sample.name}: its commands printed nothing it shows"
    assert doc_samples.stable(doc_samples.shown(sample)) == doc_samples.stable(now), (
        f"docs/{sample.doc}, sample {sample.name} is stale: run python scripts/doc_samples.py")


def test_every_printed_line_in_the_docs_is_a_checked_sample():
    """A line of the program's output (error, warning, note, a run's summary line) outside a sample would go stale."""
    names = {s.name for s in doc_samples.SAMPLES}
    printed = re.compile(r"^    (error|warning|note): |^    \S+ \[[\w-]+, (physics|grid), seed \d+\]: ")
    for path in sorted((HERE / "docs").glob("*.md")):
        text = path.read_text(encoding="utf-8")
        blocks = doc_samples.blocks(text)
        assert set(blocks) <= names, f"{path.name}: markers of unknown samples {sorted(set(blocks) - names)}"
        inside = {i for start, end, _ in blocks.values() for i in range(start, end)}
        for i, line in enumerate(text.splitlines()):
            if printed.match(line):
                assert i in inside, f"docs/{path.name}:{i + 1}: a printed line outside a sample: {line.strip()[:80]}"


def test_a_changed_sample_is_caught_with_its_wall_clock_numbers_free():
    line = "crossing [rna, physics, seed 0]: arrived in 30.98 s sim, planning 2.55/6.67 ms p50/p95, 32 decisions, wall 1.8 s"
    assert doc_samples.stable([line]) == doc_samples.stable([line.replace("2.55/6.67", "9.10/19.00").replace("1.8 s", "12.3 s")])
    assert doc_samples.stable([line]) != doc_samples.stable([line.replace("30.98", "31.48")])
