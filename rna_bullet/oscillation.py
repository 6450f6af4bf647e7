"""The oscillation measure: how often the robot comes back to a cell it left a loop of driving before.

A robot that explores one wrong branch and turns back revisits a few cells once; one whose map flips under noise
drives the same loop again and again, and every round counts. A return counts when the robot enters a cell it
had left earlier after driving more than ``loop`` metres since (:data:`REVISIT_LOOP`): stepping back and forth
across a cell's edge is not a loop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

#: metres of driving between leaving a cell and entering it again for the return to count ("a few metres").
REVISIT_LOOP = 3.0


def revisits(trajectory: Sequence[Sequence[float]], cell: float, loop: float = REVISIT_LOOP) -> int:
    """Returns to a cell left more than ``loop`` metres of driving before, over samples (t, x, y, ...) in metres."""
    left_at: dict[tuple[int, int], float] = {}  # cell -> the driven length when the robot last left it
    count, driven = 0, 0.0
    here = prev = None
    for sample in trajectory:
        x, y = float(sample[1]), float(sample[2])
        if prev is not None:
            driven += math.hypot(x - prev[0], y - prev[1])
        prev = (x, y)
        c = (math.floor(x / cell), math.floor(y / cell))
        if c == here:
            continue
        if here is not None:
            left_at[here] = driven
        if c in left_at and driven - left_at[c] > loop:
            count += 1
        here = c
    return count
