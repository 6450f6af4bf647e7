"""The oscillation measure: how often the robot comes back to a cell it left a loop of driving before.

A robot that explores one wrong branch and turns back revisits a few cells once; one whose map flips under noise
drives the same loop again and again, and every round counts. A return counts when the robot enters a cell it
had left earlier after driving more than ``loop`` metres since (:data:`REVISIT_LOOP`): stepping back and forth
across a cell's edge is not a loop.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .grid import GridSpec

#: metres of driving between leaving a cell and entering it again for the return to count ("a few metres").
REVISIT_LOOP = 3.0


def revisits(trajectory: Sequence[Sequence[float]], grid: GridSpec, loop: float = REVISIT_LOOP) -> int:
    """Returns to a cell of ``grid`` left more than ``loop`` metres of driving before, over samples (t, x, y, ...)."""
    if len(trajectory) == 0:
        return 0
    xy = np.asarray([s[1:3] for s in trajectory], dtype=float)
    driven = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    cells = grid.cells_of(xy)
    change = np.flatnonzero(np.any(cells[1:] != cells[:-1], axis=1)) + 1  # the samples where a new cell is entered
    left_at: dict[tuple[int, int], float] = {}  # cell -> the driven length when the robot last left it
    count = 0
    for k in change.tolist():
        left_at[(int(cells[k - 1, 0]), int(cells[k - 1, 1]))] = driven[k]
        c = (int(cells[k, 0]), int(cells[k, 1]))
        if c in left_at and driven[k] - left_at[c] > loop:
            count += 1
    return count
