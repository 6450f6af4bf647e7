"""Occupancy grids → few axis-aligned boxes, resampling to a coarser cell, and the endpoint check.

All grids follow :mod:`rna_bullet.grid`: ``a[i, j]`` with ``i`` the column (x),
``j`` the row (y), cell (0, 0) at the field's lower-left corner.

* :func:`resample` — a coarse cell is occupied when any fine cell overlapping
  it (with positive area) is occupied. Works for any ratio of cell sizes, not
  only integer ones (a summed-area table counts the fine cells per coarse cell).
* :func:`rectangles` — a cover of the occupied cells by disjoint rectangles:
  greedy meshing, each rectangle grown maximally along one axis and then
  maximally along the other (a *maximal* rectangle: it cannot be extended in
  either direction without leaving the unclaimed occupied cells). Both axis
  orders are tried and the smaller cover is kept. Not the minimum cover (that
  is a harder problem), but on maps a few times to tens of times fewer
  rectangles than cells.
* :func:`check_endpoints` — start and goal free on the inflated grid and
  connected (docs/algorithm.md Section 1).
"""

from __future__ import annotations

import math

import numpy as np

from ..grid import inflate, inflation_offsets
from ..world import Box, WorldError


def resample(occ: np.ndarray, fine: float, coarse: float, shape: tuple[int, int]) -> np.ndarray:
    """The occupancy on a grid of ``coarse`` cells of the given shape, from a grid of ``fine`` cells.

    Both grids start at the origin. A coarse cell is occupied when any fine
    cell that overlaps it with positive area is occupied; fine cells beyond
    ``occ`` count as free (callers pad first when they mean otherwise).
    """
    occ = np.asarray(occ, dtype=bool)
    ratio = coarse / fine
    r = round(ratio)
    if abs(ratio - r) < 1e-9 and r >= 1:
        nx, ny = shape
        padded = np.zeros((nx * r, ny * r), dtype=bool)
        mi, mj = min(occ.shape[0], nx * r), min(occ.shape[1], ny * r)
        padded[:mi, :mj] = occ[:mi, :mj]
        return padded.reshape(nx, r, ny, r).any(axis=(1, 3))
    # General ratio: coarse cell k covers fine indices [floor(k·ratio), ceil((k+1)·ratio)).
    sat = np.zeros((occ.shape[0] + 1, occ.shape[1] + 1), dtype=np.int64)
    sat[1:, 1:] = np.cumsum(np.cumsum(occ, axis=0), axis=1)

    def bounds(n: int, nfine: int):
        k = np.arange(n)
        lo = np.floor(k * ratio + 1e-9).astype(np.int64)
        hi = np.ceil((k + 1) * ratio - 1e-9).astype(np.int64)
        return np.clip(lo, 0, nfine), np.clip(hi, 0, nfine)

    i0, i1 = bounds(shape[0], occ.shape[0])
    j0, j1 = bounds(shape[1], occ.shape[1])
    count = sat[i1][:, j1] - sat[i0][:, j1] - sat[i1][:, j0] + sat[i0][:, j0]
    return count > 0


def _greedy(occ: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Rectangles (i0, i1, j0, j1), half-open, covering ``occ``: runs along i grown along j."""
    rem = occ.copy()
    _nx, ny = rem.shape
    out: list[tuple[int, int, int, int]] = []
    for j in range(ny):
        col = rem[:, j]
        if not col.any():
            continue
        edges = np.flatnonzero(np.diff(np.concatenate(([False], col, [False])).astype(np.int8)))
        for a, b in zip(edges[0::2].tolist(), edges[1::2].tolist()):
            j2 = j + 1
            # grow in chunks: test several rows at once, then find the first failing one
            while j2 < ny:
                chunk = rem[a:b, j2 : min(ny, j2 + 16)].all(axis=0)
                if chunk.all():
                    j2 += len(chunk)
                    continue
                j2 += int(np.argmin(chunk))
                break
            rem[a:b, j:j2] = False
            out.append((a, b, j, j2))
    return out


def rectangles(occ: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Disjoint rectangles (i0, i1, j0, j1), half-open cell ranges, whose union is the occupied set."""
    occ = np.asarray(occ, dtype=bool)
    along_i = _greedy(occ)
    along_j = [(a, b, c, d) for (c, d, a, b) in _greedy(occ.T)]
    return along_i if len(along_i) <= len(along_j) else along_j


def boxes_from_occupancy(occ: np.ndarray, cell: float, height: float = 1.0) -> tuple[Box, ...]:
    """Boxes whose union is exactly the occupied cells (their edges on cell boundaries)."""
    out = []
    for i0, i1, j0, j1 in rectangles(occ):
        out.append(
            Box(
                center=((i0 + i1) * cell / 2, (j0 + j1) * cell / 2),
                size=((i1 - i0) * cell, (j1 - j0) * cell),
                height=height,
            )
        )
    return tuple(out)


def inflated_blocked(occ: np.ndarray, cell: float, robot_radius: float, margin: float, border: bool = True) -> np.ndarray:
    """The planning grid: ``occ`` dilated by the robot's footprint plus margin.

    With ``border`` the field's boundary walls count as occupied too (a robot
    centred on an edge cell of a fine grid would touch the wall).
    """
    offsets = inflation_offsets(robot_radius, margin, cell)
    occ = np.asarray(occ, dtype=bool)
    if not border:
        return inflate(occ, offsets)
    padded = np.ones((occ.shape[0] + 2, occ.shape[1] + 2), dtype=bool)
    padded[1:-1, 1:-1] = occ
    return inflate(padded, offsets)[1:-1, 1:-1]


def check_endpoints(
    occ: np.ndarray,
    cell: float,
    start_cell: tuple[int, int],
    goal_cell: tuple[int, int],
    robot_radius: float,
    margin: float,
    file: str,
    start_field: str = "start",
    goal_field: str = "goal",
    describe=str,
) -> np.ndarray:
    """Refuse (:class:`WorldError`) a start or goal that is blocked on the inflated grid or not connected.

    Connectivity is 8-connected without corner cutting, which on a grid is the
    same relation as 4-connectivity: a diagonal move is allowed only when both
    cells beside it are free, and those cells join its ends by straight moves.
    Returns the inflated blocked grid.
    """
    from scipy import ndimage

    blocked = inflated_blocked(occ, cell, robot_radius, margin)
    reach = robot_radius + margin
    for fieldname, c in ((start_field, start_cell), (goal_field, goal_cell)):
        if occ[c]:
            raise WorldError(file, fieldname, f"{describe(c)} is inside an obstacle")
        if blocked[c]:
            raise WorldError(
                file,
                fieldname,
                f"{describe(c)} is closer than the robot's footprint + margin ({reach:.3f} m) to an obstacle or the field's edge",
            )
    labels, _n = ndimage.label(~blocked)
    if labels[start_cell] != labels[goal_cell]:
        raise WorldError(
            file,
            goal_field,
            f"{describe(goal_cell)} cannot be reached from the start {describe(start_cell)} "
            f"(no 8-connected path without corner cutting on the grid inflated by {reach:.3f} m)",
        )
    return blocked


def parse_point(text: str, option: str) -> tuple[float, float]:
    """'X,Y' → (x, y); raises ValueError with a one-line message."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x, y = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(f"{option} {text}: must be X,Y (two numbers separated by a comma)") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"{option} {text}: must be finite numbers")
    return (x, y)
