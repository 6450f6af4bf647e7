"""The run's progress line: shown while the run simulates, at most every half second, gone at the end."""

from __future__ import annotations

import io
from types import SimpleNamespace

from rna_bullet.record.progress import ProgressLine


def test_the_progress_line_shows_simulated_against_limit_and_is_cleared_at_the_end():
    out = io.StringIO()
    line = ProgressLine(out, 60.0, "default", every=0.0)
    for t in (0.0, 1.5, 3.0):
        line.on_tick(SimpleNamespace(t=t))
    text = out.getvalue()
    assert text.count("\r") == 3 and "3.0 of 60 s simulated" in text and "s wall" in text
    line.on_end(SimpleNamespace(t=3.0), None)
    assert out.getvalue().endswith("\r") and out.getvalue().rsplit("\r", 2)[-2].strip() == ""  # blanked


def test_the_progress_line_is_not_rewritten_more_often_than_asked():
    out = io.StringIO()
    line = ProgressLine(out, 60.0, "w", every=3600.0)
    for t in range(100):
        line.on_tick(SimpleNamespace(t=float(t)))
    assert out.getvalue().count("\r") == 1
    ProgressLine(io.StringIO(), 60.0, "w").on_end(SimpleNamespace(t=0.0), None)  # nothing shown: nothing to clear
