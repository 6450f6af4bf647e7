"""MSAC, Multi-Scout Ants Cooperation: the local static planner of RNA (paper Section 4).

Two groups of scout ants search the grid, group A from the start (the robot's
cell) and group B from the goal (the local sub-goal). Every cell keeps, per
group, the shortest length an ant of that group has brought to it (its *mark*)
and the cell that ant came from. An ant arriving with a length no shorter than
the mark dies; the others mark the cell and walk on to every admissible
neighbour. A cell holding marks of both groups is a meeting: a complete path of
length mark_A + mark_B. The search ends when no meeting can be shorter than the
best one, or when a group has no ants left (docs/algorithm.md Section 4).

Rounds. The ants of a group walk in rounds: round k holds the ants whose
walked length lies in [k, k+1). Every move costs at least 1, so an ant of round
k can only improve marks of later rounds, and the marks of round k are final
once the earlier rounds have walked: the scheme is an exact label-setting
search (Dijkstra with unit-wide buckets, no priority queue). Each time, the
group whose front (smallest unfinished mark) is shorter walks one round.

Stopping. A path not yet found must still take a step (length ≥ 1) between a
cell with an unfinished mark of A and one with an unfinished mark of B, so no
meeting can be shorter than front_A + front_B + 1. The search stops when that
is not below the best meeting; this is the spec's test (front_A + front_B not
below the best) tightened by the one step that is certain, which saves about a
round per group without changing the result (checked against scipy's Dijkstra
in tests/test_msac.py).

The move rules (costs 1 and √2, no corner cutting) come from
:func:`rna_bullet.grid.allowed_moves`, packed into one bit mask per cell, so that
the walk itself is a tight loop over flat cell indices.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..grid import Cell, allowed_moves, shifted

INF = math.inf


@dataclass(frozen=True)
class MSACResult:
    """What the two groups of ants found (paper Section 4): the path and counters for plots."""

    path: tuple[Cell, ...]  # start ... goal inclusive; () when no path exists
    length: float  # in cells (straight 1, diagonal √2); inf when no path exists
    meeting: Cell | None  # the cell of the best meeting of the two groups
    ants_sent: int  # ants that stepped to a neighbouring cell (every admissible move of a walking ant)
    cells_marked: int  # cells carrying the mark of either group
    marked: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))  # those cells, (N, 2)

    @property
    def found(self) -> bool:
        return bool(self.path)


class _Group:
    """One group of scout ants: the marks it left, where each came from, and its ants by round."""

    __slots__ = ("came", "k", "mark", "rounds")

    def __init__(self, n: int, origin: int) -> None:
        self.mark = [INF] * n  # the shortest length this group brought to each cell
        self.came = [-1] * n  # the cell that ant came from
        self.mark[origin] = 0.0
        self.rounds: dict[int, list[tuple[float, int]]] = {0: [(0.0, origin)]}  # k -> ants of round k
        self.k = 0  # the earliest round that may still hold walking ants

    def front(self) -> float:
        """The smallest length among the ants still walking (inf when none is left)."""
        rounds, mark = self.rounds, self.mark
        while rounds:
            ants = rounds.get(self.k)
            if ants is not None:
                live = [length for length, u in ants if length == mark[u]]  # a shorter mark killed the others
                if live:
                    return min(live)
                del rounds[self.k]
            self.k += 1
        return INF


def _move_masks(blocked: np.ndarray, neighbourhood: int, domain: np.ndarray | None):
    """Per cell a bit mask of its admissible moves, and per move its flat offset and cost.

    Bit k of the mask of (i, j) is set when move k of ``allowed_moves`` is allowed
    from (i, j) and, with a ``domain``, lands on a domain cell. Corner cutting is
    judged on ``blocked`` alone: it is about obstacles, not about the domain.
    """
    ny = blocked.shape[1]
    mask = np.zeros(blocked.shape, dtype=np.int64)
    offsets, costs = [], []
    for k, (di, dj, cost, ok) in enumerate(allowed_moves(blocked, neighbourhood)):
        if domain is not None:
            ok = ok & shifted(domain, di, dj, False)
        mask |= ok.astype(np.int64) << k
        offsets.append(di * ny + dj)
        costs.append(cost)
    return mask.ravel().tolist(), list(zip(offsets, costs))


def _cells(seen: bytearray, ny: int) -> np.ndarray:
    """The (N, 2) cells whose flag is set in ``seen`` (one byte per flat cell index)."""
    idx = np.flatnonzero(np.frombuffer(seen, dtype=np.uint8))
    return np.stack(np.divmod(idx, ny), axis=1)


def _no_path(marked: np.ndarray | None = None, ants_sent: int = 0) -> MSACResult:
    marked = np.zeros((0, 2), dtype=np.int64) if marked is None else marked
    return MSACResult(path=(), length=INF, meeting=None, ants_sent=ants_sent, cells_marked=len(marked), marked=marked)


def msac(
    blocked: np.ndarray,
    start: Cell,
    goal: Cell,
    neighbourhood: int = 8,
    domain: np.ndarray | None = None,
) -> MSACResult:
    """The shortest path from ``start`` to ``goal`` found by two cooperating groups of scout ants.

    ``blocked`` is a bool (nx, ny) array: the static obstacles plus the temporary
    obstacles of paper Section 3.2. ``domain``, when given, is the bool mask of the
    cells the ants may stand on (the VD plus the sub-goal). A blocked or
    out-of-domain start or goal has no path.
    """
    blocked = np.asarray(blocked, dtype=bool)
    nx, ny = blocked.shape
    start = (int(start[0]), int(start[1]))
    goal = (int(goal[0]), int(goal[1]))
    for c in (start, goal):
        if not (0 <= c[0] < nx and 0 <= c[1] < ny):
            raise ValueError(f"cell {c} is outside the grid of shape {blocked.shape}")
    if blocked[start] or blocked[goal] or (domain is not None and not (domain[start] and domain[goal])):
        return _no_path()
    if start == goal:
        return MSACResult(path=(start,), length=0.0, meeting=start, ants_sent=0, cells_marked=1,
                          marked=np.array([start], dtype=np.int64))

    masks, moves = _move_masks(blocked, neighbourhood, domain)
    min_step = min(cost for _, cost in moves)
    steps_of: dict[int, list[tuple[int, float]]] = {}  # bit mask -> its (flat offset, cost) moves
    s, g = start[0] * ny + start[1], goal[0] * ny + goal[1]
    group_a, group_b = _Group(nx * ny, s), _Group(nx * ny, g)
    seen = bytearray(nx * ny)  # 1 where either group left a mark
    seen[s] = seen[g] = 1
    best, meet = INF, -1  # the best meeting so far: its length and its cell
    ants_sent = 0

    front_a, front_b = 0.0, 0.0
    while front_a < INF and front_b < INF and front_a + front_b + min_step < best:
        a_walks = front_a <= front_b
        walking, other = (group_a, group_b) if a_walks else (group_b, group_a)
        # One round: every live ant of the group steps to every admissible neighbour.
        mark, came, rounds, other_mark = walking.mark, walking.came, walking.rounds, other.mark
        for length, u in rounds.pop(walking.k):
            if length != mark[u]:  # a shorter mark has since reached u: this ant is dead
                continue
            m = masks[u]
            steps = steps_of.get(m)
            if steps is None:
                steps = steps_of[m] = [move for k, move in enumerate(moves) if m >> k & 1]
            ants_sent += len(steps)
            for off, cost in steps:
                v = u + off
                walked = length + cost
                if walked < mark[v]:  # otherwise the ant dies
                    mark[v] = walked
                    came[v] = u
                    seen[v] = 1
                    later = rounds.get(int(walked))
                    if later is None:
                        rounds[int(walked)] = [(walked, v)]
                    else:
                        later.append((walked, v))
                    total = walked + other_mark[v]
                    if total < best:  # the two groups meet at v
                        best, meet = total, v
        if a_walks:
            front_a = walking.front()
        else:
            front_b = walking.front()

    marked = _cells(seen, ny)
    if meet < 0:
        return _no_path(marked, ants_sent)
    # Walk back from the meeting cell along both groups' predecessors.
    half_a = [meet]
    while half_a[-1] != s:
        half_a.append(group_a.came[half_a[-1]])
    half_b = [meet]
    while half_b[-1] != g:
        half_b.append(group_b.came[half_b[-1]])
    path = tuple(divmod(c, ny) for c in reversed(half_a)) + tuple(divmod(c, ny) for c in half_b[1:])
    return MSACResult(path=path, length=best, meeting=divmod(meet, ny), ants_sent=ants_sent,
                      cells_marked=len(marked), marked=marked)


def msac_in_vd(blocked: np.ndarray, origin: Cell, vd: np.ndarray, start: Cell, target: Cell,
               neighbourhood: int = 8) -> MSACResult:
    """MSAC inside VD + target (Section 4) on a window of the field, in field coordinates.

    ``blocked`` and ``vd`` are masks of the window whose cell (0, 0) is the field
    cell ``origin``; ``start`` (the robot) and ``target`` (the local target) are
    field cells inside it. The result's path, meeting and marked cells are field cells.
    """
    o0, o1 = origin
    domain = vd.copy()
    lt = (target[0] - o0, target[1] - o1)
    domain[lt] = True
    res = msac(blocked, (start[0] - o0, start[1] - o1), lt, neighbourhood, domain=domain)
    return MSACResult(path=tuple((i + o0, j + o1) for i, j in res.path), length=res.length,
                      meeting=None if res.meeting is None else (res.meeting[0] + o0, res.meeting[1] + o1),
                      ants_sent=res.ants_sent, cells_marked=res.cells_marked,
                      marked=res.marked + np.asarray(origin, dtype=np.int64))
