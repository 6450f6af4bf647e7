"""A log of the navigator's decisions, one line each (``rna-bullet run -v``): an observer of the loop.

The loop decides at the start of a control tick and calls its observers at the end of
the tick (rna_bullet/episode.py), so a decision the observer sees for the first time was
made where the robot stood at the previous call: the log takes its time and cell from
there (the spawn pose, at t = 0, for the first). It reads the loop's view only and
never changes the run.

A line:  ``#12 t 5.60 s  cell (7, 4)  move -> (8, 5)  sub-goal (13, 10)  predicted 1 (replans 1)``
"""

from __future__ import annotations

import sys
from typing import TextIO


def decision_line(number: int, t: float, cell, decision) -> str:
    """One decision (planning/base.py ``Decision``) as one line of the log."""
    what = decision.status
    if decision.status == "move" and decision.next_cell is not None:
        what += f" -> {tuple(int(v) for v in decision.next_cell)}"
    if decision.evaded:
        what += " (evading)"
    if getattr(decision, "timed", False):
        what += f" (timed: {' '.join(str(tuple(int(v) for v in c)) for c in decision.path[1:]) or 'standing'})"
    subgoal = "-" if decision.subgoal is None else str(tuple(int(v) for v in decision.subgoal))
    predicted = len(decision.predicted_collisions)
    extra = f" (replans {decision.replans})" if decision.replans else ""
    return f"#{number} t {t:.2f} s  cell {tuple(int(v) for v in cell)}  {what}  sub-goal {subgoal}  predicted {predicted}{extra}"


class NewDecisions:
    """Spots each new decision in the views an observer is handed, with where and when it was made (module docstring).

    :meth:`observe` every view, in order; it returns ``(number, t, cell, decision)`` for a decision not seen before
    (by identity: each decision is a new object), else None.
    """

    def __init__(self, world):
        self.grid = world.grid
        self.count = 0
        self._seen = None  # the last decision returned
        self._t, self._xy = 0.0, world.spawn_point  # where the loop stood at the previous call

    def observe(self, view):
        decision, new = view.decision, None
        if decision is not None and decision is not self._seen:
            self.count += 1
            new = (self.count, self._t, self.grid.cell_of(self._xy), decision)
            self._seen = decision
        self._t, self._xy = view.t, view.pose[:2]
        return new


class DecisionLog:
    """Writes one line per decision of a run (either mode) to ``stream`` (default: stderr)."""

    def __init__(self, world, stream: TextIO | None = None):
        self.stream = stream if stream is not None else sys.stderr
        self.decisions = NewDecisions(world)

    @property
    def count(self) -> int:
        return self.decisions.count

    def _observe(self, view) -> None:
        new = self.decisions.observe(view)
        if new is not None:
            self.stream.write(decision_line(*new) + "\n")

    def on_tick(self, view) -> None:
        self._observe(view)

    def on_end(self, view, result) -> None:
        self._observe(view)
        self.stream.flush()
