"""The robot's memory grid (ALGORITHM.md Section 2): evidence from ray scans, with clearing.

Every ray of a scan is rasterised into the δ-grid by the project's one exact
traversal (:func:`rna_bullet.grid.traverse_rays`): the cells it passes through
are observed free, the cell of its hit point observed occupied. Evidence is a
clamped log-odds value per cell, updated once per scan and cell:

* a cell that is the hit cell of at least one ray of the scan gains ``l_hit``
  (hits win within a scan: a cell partly covered by an obstacle is also grazed
  by rays that pass its free part);
* a cell only passed through by rays of the scan loses ``l_miss``.

With the defaults a static obstacle is occupied on first sight (``l_hit`` ≥
``occ_threshold``), and a cell left by a moving obstacle is cleared after at
most ``floor((l_max − occ_threshold) / l_miss) + 1`` scans whose rays pass through
it (4 with the defaults: 0.4 s at 10 Hz). Cells no ray has reached stay
UNKNOWN; the planner reads :attr:`MemoryGrid.state`.

numpy only; scans are duck-typed (``origin``, ``angles``, ``ranges``, ``hit``,
``points``, as :class:`rna_bullet.sim.lidar.Scan`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..grid import GridSpec, traverse_rays
from ..planning.base import FREE, OCCUPIED, UNKNOWN

if TYPE_CHECKING:  # pragma: no cover
    from ..sim.lidar import Scan


class MemoryGrid:
    """Unknown / free / occupied memory over the whole field, from accumulated scan evidence.

    Parameters are log-odds increments: ``l_hit`` for a scan in which the cell
    holds a hit, ``l_miss`` for a scan in which rays only pass through it,
    clamped to ``[l_min, l_max]``; a seen cell is OCCUPIED when its evidence
    is at least ``occ_threshold``. ``hit_nudge`` (metres) moves each hit point
    that far along its ray before its cell is taken, so a hit on an obstacle
    face lying on a cell boundary marks the obstacle's cell and not the free
    cell in front of it; with range noise σ use a few σ (see :meth:`for_noise`).
    ``surface_nudge`` (metres) also moves it toward the neighbouring ray's hit
    when that lies within ``neighbour_gap``, so a ray that touches an
    obstacle's corner marks the obstacle's cell and not the free cell beyond.
    """

    def __init__(
        self,
        grid: GridSpec,
        l_hit: float = 1.0,
        l_miss: float = 0.4,
        l_min: float = -2.0,
        l_max: float = 2.0,
        occ_threshold: float = 0.5,
        hit_nudge: float = 1e-3,
        surface_nudge: float = 1e-3,
        neighbour_gap: float = 0.2,
    ):
        if not (l_hit >= occ_threshold > 0 and l_miss > 0 and l_min < 0 < l_max):
            raise ValueError("need l_hit >= occ_threshold > 0, l_miss > 0 and l_min < 0 < l_max")
        self.grid = grid
        self.l_hit, self.l_miss = float(l_hit), float(l_miss)
        self.l_min, self.l_max = float(l_min), float(l_max)
        self.occ_threshold = float(occ_threshold)
        self.hit_nudge = float(hit_nudge)
        self.surface_nudge = float(surface_nudge)
        self.neighbour_gap = float(neighbour_gap)
        self.evidence = np.zeros(grid.shape, dtype=np.float32)
        #: uint8 (nx, ny): UNKNOWN / FREE / OCCUPIED, what the planner reads.
        self.state = np.full(grid.shape, UNKNOWN, dtype=np.uint8)
        #: how many scans had a hit in each cell (for tracking's "established static" test).
        self.hit_scans = np.zeros(grid.shape, dtype=np.uint16)
        self.scans = 0
        self._ny = grid.shape[1]
        self._scratch = np.zeros(grid.shape[0] * grid.shape[1], dtype=bool)

    @classmethod
    def for_noise(cls, grid: GridSpec, range_sigma: float, **kwargs) -> MemoryGrid:
        """A memory whose hit nudge covers a range noise of σ (4σ, at least 1 mm)."""
        kwargs.setdefault("hit_nudge", max(1e-3, 4.0 * range_sigma))
        return cls(grid, **kwargs)

    @property
    def occupied(self) -> np.ndarray:
        return self.state == OCCUPIED

    @property
    def free(self) -> np.ndarray:
        return self.state == FREE

    @property
    def known(self) -> np.ndarray:
        return self.state != UNKNOWN

    def update(self, scan: Scan, exclude=None) -> None:
        """Fold one scan into the memory.

        ``exclude``: indices (or a bool mask over the rays) of hit points not
        to mark occupied, e.g. those on moving tracks; their rays still clear
        the cells they pass through before the hit. Dropped rays (NaN range)
        carry no information and are skipped.
        """
        ranges = np.asarray(scan.ranges, dtype=float)
        valid = np.isfinite(ranges)
        hit = np.asarray(scan.hit, dtype=bool) & valid
        mark = hit.copy()
        if exclude is not None:
            ex = np.asarray(exclude)
            if ex.dtype == bool:
                mark &= ~ex
            elif ex.size:
                mark[ex.astype(np.int64)] = False
        idx = np.flatnonzero(valid)
        if idx.size == 0:
            self.scans += 1
            return
        angles = np.asarray(scan.angles, dtype=float)[idx]
        reach = ranges[idx] + np.where(hit[idx], self.hit_nudge, 0.0)
        origin = np.asarray(scan.origin, dtype=float)
        ends = origin + reach[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
        if self.surface_nudge > 0:
            ends += self._toward_surface(np.asarray(scan.points, dtype=float), hit)[idx]
        cells = traverse_rays(self.grid, origin, ends)
        flat = cells.i * self._ny + cells.j
        hit_cell = cells.last & hit[idx][cells.ray]
        is_mark = hit_cell & mark[idx][cells.ray]
        hits = flat[is_mark]
        passes = flat[~hit_cell]  # an excluded hit cell is neither passed nor marked

        ev = self.evidence.reshape(-1)
        st = self.state.reshape(-1)
        scratch = self._scratch
        scratch[hits] = True
        passes = passes[~scratch[passes]]
        ev[passes] -= self.l_miss  # buffered fancy indexing: once per cell and scan
        ev[hits] += self.l_hit
        scratch[hits] = False
        self.hit_scans.reshape(-1)[hits] += 1
        touched = np.concatenate([hits, passes])
        e = np.clip(ev[touched], self.l_min, self.l_max)
        ev[touched] = e
        st[touched] = np.where(e >= self.occ_threshold, OCCUPIED, FREE)
        self.scans += 1

    def _toward_surface(self, points: np.ndarray, hit: np.ndarray) -> np.ndarray:
        """Per ray, ``surface_nudge`` metres toward the nearer neighbouring hit on the same surface.

        A ray that grazes an obstacle's corner touches it at one point; moved
        along the ray only, that point leaves the obstacle. The neighbouring
        ray's hit (within ``neighbour_gap``) shows on which side the surface
        lies, so the hit is also moved a little that way (zero when the hit
        has no close neighbour).
        """
        n = len(points)
        out = np.zeros((n, 2))
        if n < 3:
            return out
        best = np.full(n, np.inf)
        for shift in (1, -1):
            nb = np.roll(points, -shift, axis=0) - points
            ok = hit & np.roll(hit, -shift)
            dist = np.where(ok, np.hypot(nb[:, 0], nb[:, 1]), np.inf)
            take = (dist < best) & (dist < self.neighbour_gap) & (dist > 0)
            best = np.where(take, dist, best)
            out[take] = nb[take] / dist[take, None]
        return out * self.surface_nudge

    def scans_to_clear(self) -> int:
        """Scans of pass-through rays that clear a cell held at full evidence."""
        return math.floor((self.l_max - self.occ_threshold) / self.l_miss + 1e-9) + 1
