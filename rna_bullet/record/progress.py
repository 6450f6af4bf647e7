"""A progress line on a terminal while a run simulates: simulated time against the limit, and wall time.

An observer (the loop calls it, it never calls the loop): it rewrites one line of ``stream`` at most every
``every`` wall seconds and clears it when the run ends, so what the run prints after is unchanged.
"""

from __future__ import annotations

import time
from typing import TextIO


class ProgressLine:
    def __init__(self, stream: TextIO, limit: float, label: str, every: float = 0.5, note: str = ""):
        self.stream, self.limit, self.label, self.every, self.note = stream, float(limit), label, float(every), note
        self._start = time.perf_counter()
        self._shown = -float("inf")
        self._width = 0

    def _write(self, text: str) -> None:
        self.stream.write("\r" + text + " " * max(self._width - len(text), 0))  # over the last line, all of it
        self.stream.flush()
        self._width = len(text)

    def on_tick(self, view) -> None:
        now = time.perf_counter()
        if now - self._shown < self.every:
            return
        self._shown = now
        self._write(f"{self.label}: {view.t:6.1f} of {self.limit:g} s simulated, {now - self._start:5.1f} s wall{self.note}")

    def on_end(self, view, result) -> None:
        if self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
            self._width = 0
