"""The δ-grid of the paper (Section 2): cell indices, metres, neighbourhoods, inflation.

Conventions used everywhere in rna_bullet:

* A grid array is indexed ``a[i, j]`` with ``i`` the column (x) and ``j`` the
  row (y), shape ``(nx, ny)``; cell ``(0, 0)`` is the lower-left one, at the
  world's origin (docs/algorithm.md Section 1).
* The centre of cell ``(i, j)`` is ``((i + 0.5)·δ, (j + 0.5)·δ)``.
* A straight move costs 1 and a diagonal move √2, in units of δ; a diagonal
  move is admissible only when both cells it passes between are free
  (no corner cutting).

numpy (and scipy.sparse for :func:`move_graph`): the planner core and the perception maps build on this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .types import Cell

SQRT2 = math.sqrt(2.0)

#: The straight moves (E = 1 in the paper's Definition 3).
MOVES_4: tuple[tuple[int, int], ...] = ((1, 0), (-1, 0), (0, 1), (0, -1))
#: The straight and diagonal moves (E = √2).
MOVES_8: tuple[tuple[int, int], ...] = MOVES_4 + ((1, 1), (1, -1), (-1, 1), (-1, -1))



def moves(neighbourhood: int) -> tuple[tuple[int, int], ...]:
    """The offsets of BR(g) for a neighbourhood of 4 or 8 cells."""
    if neighbourhood == 8:
        return MOVES_8
    if neighbourhood == 4:
        return MOVES_4
    raise ValueError(f"neighbourhood must be 4 or 8, got {neighbourhood!r}")


def move_cost(di: int, dj: int) -> float:
    """The length of one move in cells: 1 straight, √2 diagonal."""
    return SQRT2 if di != 0 and dj != 0 else 1.0


def move_allowed(blocked: np.ndarray, cell: Cell, di: int, dj: int) -> bool:
    """True when the move from ``cell`` by (di, dj) stays on free cells and cuts no corner."""
    nx, ny = blocked.shape
    i, j = cell[0] + di, cell[1] + dj
    if not (0 <= i < nx and 0 <= j < ny) or blocked[i, j]:
        return False
    if di != 0 and dj != 0:
        return not (blocked[cell[0] + di, cell[1]] or blocked[cell[0], cell[1] + dj])
    return True


def shifted(a: np.ndarray, di: int, dj: int, fill: bool) -> np.ndarray:
    """``out[i, j] = a[i + di, j + dj]``, with ``fill`` where that falls off the array."""
    out = np.full_like(a, fill)
    nx, ny = a.shape
    src_i = slice(max(di, 0), nx + min(di, 0))
    dst_i = slice(max(-di, 0), nx + min(-di, 0))
    src_j = slice(max(dj, 0), ny + min(dj, 0))
    dst_j = slice(max(-dj, 0), ny + min(-dj, 0))
    out[dst_i, dst_j] = a[src_i, src_j]
    return out


def allowed_moves(blocked: np.ndarray, neighbourhood: int) -> list[tuple[int, int, float, np.ndarray]]:
    """For every move (di, dj): its cost and a mask of the cells from which it is allowed.

    The vectorised form of :func:`move_allowed`, shared by every graph search
    on the grid (MSAC, D* Lite, A*, the test oracles). One padded copy of the
    free mask serves every move as a view, so no shifted copies are made.
    """
    nx, ny = blocked.shape
    free = np.zeros((nx + 2, ny + 2), dtype=bool)
    free[1:-1, 1:-1] = ~blocked
    inner = free[1:-1, 1:-1]

    def at(di: int, dj: int) -> np.ndarray:  # free[i + di, j + dj] for every cell (i, j)
        return free[1 + di : 1 + di + nx, 1 + dj : 1 + dj + ny]

    out = []
    for di, dj in moves(neighbourhood):
        ok = inner & at(di, dj)
        if di != 0 and dj != 0:
            ok &= at(di, 0) & at(0, dj)
        out.append((di, dj, move_cost(di, dj), ok))
    return out


def move_graph(blocked: np.ndarray, neighbourhood: int, source: np.ndarray | None = None,
               target: np.ndarray | None = None):
    """The grid as a sparse graph for ``scipy.sparse.csgraph``: node i·ny + j per cell, an edge per
    allowed move (cost 1 or √2), kept only from ``source`` cells into ``target`` cells when given."""
    from scipy.sparse import csr_matrix

    nx, ny = blocked.shape
    index = np.arange(nx * ny).reshape(nx, ny)
    rows, cols, costs = [], [], []
    for di, dj, cost, ok in allowed_moves(blocked, neighbourhood):
        if source is not None:
            ok = ok & source
        if target is not None:
            ok = ok & shifted(target, di, dj, False)
        src = index[ok]
        rows.append(src)
        cols.append(src + di * ny + dj)
        costs.append(np.full(src.size, cost))
    return csr_matrix((np.concatenate(costs), (np.concatenate(rows), np.concatenate(cols))), shape=(nx * ny,) * 2)


def inflation_cells(footprint_radius: float, safety_margin: float, cell: float) -> int:
    """k of docs/algorithm.md Section 1: ceil((ρ + margin)/δ − 1/2), and 0 when the robot fits a cell."""
    reach = footprint_radius + safety_margin
    if reach <= cell / 2.0:
        return 0
    return math.ceil(reach / cell - 0.5 - 1e-12)


def field_edge(footprint_radius: float, cell: float) -> int:
    """The outermost cells on every side that are blocked because the field's boundary is a wall: those from whose
    centre the footprint reaches it (:func:`inflation_cells` of the footprint alone, no margin), for
    :func:`inflate_except_goal`'s ``edge``."""
    return inflation_cells(footprint_radius, 0.0, cell)


def inflation_offsets(footprint_radius: float, safety_margin: float, cell: float) -> np.ndarray:
    """Offsets (di, dj) of the cells whose centre lies closer than ρ + margin to an occupied cell.

    A cell is blocked for planning when a robot standing on its centre would
    reach into an occupied cell's square; the distance from a cell centre at
    offset (di, dj) to that square is √(max(|di|−½, 0)² + max(|dj|−½, 0)²)·δ.
    """
    reach = footprint_radius + safety_margin
    k = inflation_cells(footprint_radius, safety_margin, cell)
    rng = np.arange(-k, k + 1)
    di, dj = np.meshgrid(rng, rng, indexing="ij")
    gap = np.hypot(np.maximum(np.abs(di) - 0.5, 0.0), np.maximum(np.abs(dj) - 0.5, 0.0)) * cell
    keep = gap < reach - 1e-12
    return np.stack([di[keep], dj[keep]], axis=1)


def inflate(occupied: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """The occupancy grid dilated by the footprint offsets of :func:`inflation_offsets`."""
    if len(offsets) <= 1:
        return occupied.copy()
    out = occupied.copy()
    for di, dj in offsets:
        if di or dj:
            out |= shifted(occupied, int(di), int(dj), False)
    return out



#: The 3 × 3 block round a cell (a dilation by one cell in the 8 directions).
BLOCK_3X3 = np.array([(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1)])


def component(free: np.ndarray, seed: Cell) -> np.ndarray:
    """The 4-connected component of ``free`` that holds ``seed`` (bool mask; empty when the seed is not free).

    Grown from the seed one cell a round within ``free`` until it stops (as many rounds as the component's
    farthest cell is moves away): cheaper than a labelling library's import for the planner's small windows."""
    comp = np.zeros_like(free, dtype=bool)
    if not free[seed]:
        return comp
    comp[seed] = True
    size = 1
    while True:
        grown = comp.copy()
        grown[1:] |= comp[:-1]
        grown[:-1] |= comp[1:]
        grown[:, 1:] |= comp[:, :-1]
        grown[:, :-1] |= comp[:, 1:]
        grown &= free
        n = int(np.count_nonzero(grown))
        if n == size:
            return grown
        comp, size = grown, n


def inflate_except_goal(occupied: np.ndarray, offsets: np.ndarray, goal: Cell, lo: Cell = (0, 0),
                        hi: Cell | None = None, origin: Cell = (0, 0), k: int | None = None,
                        field: tuple[int, int] | None = None, edge: int = 0) -> np.ndarray:
    """The planning grid of every planner: :func:`inflate`, except within k cells of the goal (its relief).

    The field's boundary is a wall (physics has one there): with ``field`` (the field's shape) the
    ``edge`` outermost cells on every side are blocked too (:func:`field_edge`).

    A goal may lie near a wall, so the cells within k of it keep their raw
    occupancy. Returns the field box [lo, hi) (default: all of ``occupied``);
    ``occupied`` is the field box starting at the field cell ``origin`` and must
    cover [lo − k, hi + k] as far as the field reaches. ``k`` defaults to the
    offsets' reach (:func:`inflation_cells`).
    """
    occupied = np.asarray(occupied, dtype=bool)
    if k is None:
        k = int(np.abs(offsets).max()) if len(offsets) else 0
    if hi is None:
        hi = (origin[0] + occupied.shape[0], origin[1] + occupied.shape[1])
    elo = (max(lo[0] - k, origin[0]), max(lo[1] - k, origin[1]))
    ehi = (min(hi[0] + k, origin[0] + occupied.shape[0]), min(hi[1] + k, origin[1] + occupied.shape[1]))
    ext = occupied[elo[0] - origin[0]:ehi[0] - origin[0], elo[1] - origin[1]:ehi[1] - origin[1]]
    crop = (slice(lo[0] - elo[0], hi[0] - elo[0]), slice(lo[1] - elo[1], hi[1] - elo[1]))
    out = inflate(ext, offsets)[crop]
    if field is not None and edge > 0:  # the box's rows and columns among the edge cells (none inside the field)
        out[: max(0, edge - lo[0])] = True
        out[max(0, field[0] - edge - lo[0]) :] = True
        out[:, : max(0, edge - lo[1])] = True
        out[:, max(0, field[1] - edge - lo[1]) :] = True
    if k:
        raw = ext[crop]
        gi0, gi1 = max(goal[0] - k, lo[0]), min(goal[0] + k + 1, hi[0])
        gj0, gj1 = max(goal[1] - k, lo[1]), min(goal[1] + k + 1, hi[1])
        if gi0 < gi1 and gj0 < gj1:
            sl = (slice(gi0 - lo[0], gi1 - lo[0]), slice(gj0 - lo[1], gj1 - lo[1]))
            out[sl] = raw[sl]
    return out

@dataclass(frozen=True)
class GridSpec:
    """The δ-grid over a field of ``size`` metres: shape and index ↔ metre conversions."""

    cell: float
    shape: tuple[int, int]

    @classmethod
    def for_field(cls, size: tuple[float, float], cell: float) -> GridSpec:
        nx = max(1, math.ceil(size[0] / cell - 1e-9))
        ny = max(1, math.ceil(size[1] / cell - 1e-9))
        return cls(cell=cell, shape=(nx, ny))

    def cell_of(self, xy) -> Cell:
        """The cell containing the point (x, y), clamped to the grid (Definition 1)."""
        i = min(max(math.floor(xy[0] / self.cell), 0), self.shape[0] - 1)
        j = min(max(math.floor(xy[1] / self.cell), 0), self.shape[1] - 1)
        return (i, j)

    def cells_of(self, xy: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`cell_of` for an (N, 2) array of points; returns (N, 2) ints."""
        ij = np.floor(np.asarray(xy, dtype=float) / self.cell).astype(np.int64)
        np.maximum(ij, 0, out=ij)  # clipped to the grid (np.clip's overhead is most of the cost on a few points)
        np.minimum(ij, np.array(self.shape) - 1, out=ij)
        return ij

    def center(self, ij) -> tuple[float, float]:
        """The centre of cell (i, j) in metres."""
        return ((ij[0] + 0.5) * self.cell, (ij[1] + 0.5) * self.cell)

    def centers(self, ij: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`center` for an (N, 2) array of cells."""
        return (np.asarray(ij, dtype=float) + 0.5) * self.cell

    def contains(self, ij) -> bool:
        return 0 <= ij[0] < self.shape[0] and 0 <= ij[1] < self.shape[1]


@dataclass(frozen=True)
class RayCells:
    """The cells crossed by a batch of segments (:func:`traverse_rays`), ray by ray, in order.

    ``i[k], j[k]`` is a cell crossed by ray ``ray[k]``; within one ray the cells
    come in the order the segment visits them, from its origin's cell to its
    end's cell. ``last[k]`` is True for the cell that contains the segment's
    end point. Cells outside the grid are left out (so a ray ending outside
    the field has no ``last`` cell).
    """

    i: np.ndarray
    j: np.ndarray
    ray: np.ndarray
    last: np.ndarray


_RAMP = np.arange(0)
_FLOAT_RAMP = np.arange(0.0)
_KEY_BASES: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _ramp(n: int, floating: bool = False) -> np.ndarray:
    """``np.arange(n)`` (as float64 when ``floating``), as a view of one cached array."""
    global _RAMP, _FLOAT_RAMP
    if len(_RAMP) < n:
        _RAMP = np.arange(max(n, 2 * len(_RAMP)))
        _FLOAT_RAMP = _RAMP.astype(float)  # (the crossing keys' factor: no int → float cast per scan)
    return (_FLOAT_RAMP if floating else _RAMP)[:n]


def _key_bases(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The sort keys' per-ray offsets for n rays: 4r (origin cells), 4r + 1 (x, then y crossings)."""
    if n not in _KEY_BASES:
        if len(_KEY_BASES) > 16:
            _KEY_BASES.clear()
        base = np.arange(n) * 4.0
        _KEY_BASES[n] = (base, np.concatenate([base + 1.0, base + 1.0]))
    return _KEY_BASES[n]


@dataclass(frozen=True)
class BoxCells:
    """The walk of :func:`traverse_rays` (``in_box=True``) as flat indices into a box of cells.

    The box is the bounding box of all the segments' cells, cells ``(i, j)``
    with ``origin ≤ (i, j) < origin + shape``, and may reach beyond the grid;
    ``flat[k] = (i − origin[0])·shape[1] + (j − origin[1])``. The cells come in
    the same order as :class:`RayCells` (ray by ray, in visiting order), with
    none left out; ``end[r]`` is the flat index of the cell of ray ``r``'s end
    point, the last of its cells.
    """

    flat: np.ndarray
    end: np.ndarray
    origin: tuple[int, int]
    shape: tuple[int, int]


def traverse_rays(grid: GridSpec, origin, ends, *, in_box: bool = False) -> RayCells | BoxCells:
    """Every cell each segment origin → ends[k] passes through: the exact traversal of Amanatides & Woo.

    A. Amanatides, A. Woo, "A fast voxel traversal algorithm for ray tracing",
    Eurographics 1987. Vectorised: the parameters t ∈ (0, 1] at which each
    segment crosses a vertical (x = kδ) or horizontal (y = kδ) cell boundary
    are generated for all rays at once and merged per ray by one sort; each
    crossing steps the cell index by ±1 in its axis. A segment through a cell
    corner steps in x first (the order is then arbitrary; both are exact).

    ``origin`` is one point (2,) shared by all rays, or one per ray (N, 2);
    ``ends`` is (N, 2). A point on a boundary belongs to the cell above/right
    of it (``floor``), as in :meth:`GridSpec.cell_of` without clamping; callers
    that need the cell *behind* a hit point nudge the point along the ray.

    The work is a fixed number of numpy calls on arrays of the crossings (a
    lidar scan's few thousand), laid out axis-major: every ray's x crossings,
    then every ray's y crossings, then each ray's origin cell.

    ``in_box=True`` returns the same walk as :class:`BoxCells` instead: flat
    indices into the bounding box of all the segments' cells, nothing left out
    (one cumulative sum; no per-cell grid test).
    """
    ends = np.asarray(ends, dtype=float).reshape(-1, 2)
    n = len(ends)
    d = grid.cell
    origin = np.asarray(origin, dtype=float).reshape(-1, 2)
    # in cells: the ends, then the origin(s), as rows x and y (contiguous); their cells the same way
    u = np.empty((2, n + len(origin)))
    np.divide(ends.T, d, out=u[:, :n])
    np.divide(origin.T, d, out=u[:, n:])
    eu, ou = u[:, :n], u[:, n:]
    c = np.floor(u).astype(np.int64)
    c1, c0 = c[:, :n], c[:, n:]
    diff = c1 - c0
    step = np.sign(diff)  # the direction the index moves in, per axis
    cnt = np.abs(diff).ravel()  # boundary crossings: per ray its x crossings, then per ray its y crossings
    start = np.add.accumulate(cnt)
    m = int(start[-1]) if n else 0
    nx_ = int(start[n - 1]) if n else 0  # the x crossings come first
    start -= cnt
    # Crossing times are linear in the crossing's index p over all rays (p = start … start + cnt − 1 for
    # a ray-axis): t = (lead + p − start)·slope, with slope = 1/|end − origin| in cells (the time from one
    # boundary to the next) and lead the distance in cells from the origin to the first boundary ahead:
    # 1 − f stepping up, f stepping down (f = origin − c0, its place in its cell), i.e. ½ + step·(½ − f).
    # The sort key adds the ray's offset 4r + 1, so a key is one row's first + slope·p: two repeats. At a
    # corner an x and a y key are equal: the stable sort keeps the x crossing (laid out first) first.
    # (Rounding moves a crossing by about p·1e-16 cells along its ray; only ray-axes with crossings use
    # slope, and a zero span's slope is merely huge.)
    slope = eu - ou
    np.abs(slope, out=slope)
    np.maximum(slope, 1e-300, out=slope)
    np.divide(1.0, slope, out=slope)
    lead = step * (0.5 - (ou - c0))
    lead += 0.5 - start.reshape(2, n)
    base, crossing_base = _key_bases(n)
    first = crossing_base.reshape(2, n) + slope * lead
    keys = np.empty(m + n)
    np.multiply(slope.ravel().repeat(cnt), _ramp(m, floating=True), out=keys[:m])
    keys[:m] += first.ravel().repeat(cnt)
    keys[m:] = base
    # per ray: its origin, then its crossings. The keys are positive, so their IEEE bit patterns as int64 sort
    # them the same way (ties too, kept in place by the stable sort), and comparing integers is cheaper.
    order = keys.view(np.int64).argsort(kind="stable")
    # Each ray's first element is its origin's cell; its step is a jump from the previous ray's
    # last cell (c1 of the previous ray), so one cumulative sum yields absolute indices.
    if in_box:  # one flat index (i − i0)·w + (j − j0): an x step moves it by ±w, a y step by ±1
        if n == 0:
            return BoxCells(flat=np.zeros(0, dtype=np.int64), end=np.zeros(0, dtype=np.int64), origin=(0, 0), shape=(0, 0))
        (i0, j0), (i1, j1) = c.min(axis=1).tolist(), c.max(axis=1).tolist()  # the box of the ends' and origins' cells
        h, w = i1 - i0 + 1, j1 - j0 + 1
        flat_c = c[0] * w
        flat_c += c[1] - (i0 * w + j0)
        end, start_cell = flat_c[:n], flat_c[n:]  # flat, per end and per origin
        step[0] *= w
        steps = np.empty(m + n, dtype=np.int64)
        steps[:m] = step.ravel().repeat(cnt)
        steps[m] = start_cell[0]
        np.subtract(start_cell if len(start_cell) == 1 else start_cell[1:], end[:-1], out=steps[m + 1 :])
        flat = np.add.accumulate(steps.take(order))
        return BoxCells(flat=flat, end=end, origin=(i0, j0), shape=(h, w))
    srep = step.ravel().repeat(cnt)
    jump = np.empty((2, n), dtype=np.int64)
    if n:
        jump[:, 0] = c0[:, 0]
        jump[:, 1:] = (c0 if c0.shape[1] == 1 else c0[:, 1:]) - c1[:, :-1]
    per_ray = 1 + cnt[:n] + cnt[n:]
    zeros = np.zeros(m, dtype=np.int64)
    i = np.concatenate([srep[:nx_], zeros[nx_:], jump[0]])[order].cumsum()
    j = np.concatenate([zeros[:nx_], srep[nx_:], jump[1]])[order].cumsum()
    ray = _ramp(n).repeat(per_ray)
    last = np.zeros(len(i), dtype=bool)
    last[per_ray.cumsum() - 1] = True
    inside = (i.view(np.uint64) < grid.shape[0]) & (j.view(np.uint64) < grid.shape[1])  # negatives wrap
    return RayCells(i=i[inside], j=j[inside], ray=ray[inside], last=last[inside])
