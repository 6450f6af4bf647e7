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
    clamped to ``[l_min, l_max]`` (``l_hit_single``, default ``l_hit``, when only one
    ray of the scan hit the cell: a noisy sensor's stray hit then needs
    confirmation); a seen cell is OCCUPIED when its evidence
    is at least ``occ_threshold``. ``hit_nudge`` (metres) moves each hit point
    that far into the obstacle (along the surface normal estimated from the
    neighbouring hits, see :meth:`_nudges`) before its cell is taken, so a hit
    on an obstacle face lying on a cell boundary marks the obstacle's cell and
    not the free cell in front of it; with range noise σ use a few σ (see
    :meth:`for_noise`). ``surface_nudge`` and ``neighbour_gap``: see :meth:`_nudges`.
    """

    def __init__(
        self,
        grid: GridSpec,
        l_hit: float = 1.0,
        l_miss: float = 0.4,
        l_min: float = -2.0,
        l_max: float = 2.0,
        occ_threshold: float = 0.5,
        hit_nudge: float = 5e-3,
        surface_nudge: float = 5e-3,
        neighbour_gap: float = 0.25,
        normal_radius: float = 0.25,
        normal_window: int = 15,
        surface_normals: bool = False,
        l_hit_single: float | None = None,
    ):
        if not (l_hit >= occ_threshold > 0 and l_miss > 0 and l_min < 0 < l_max):
            raise ValueError("need l_hit >= occ_threshold > 0, l_miss > 0 and l_min < 0 < l_max")
        self.grid = grid
        self.l_hit, self.l_miss = float(l_hit), float(l_miss)
        self.l_hit_single = self.l_hit if l_hit_single is None else float(l_hit_single)
        self.l_min, self.l_max = float(l_min), float(l_max)
        self.occ_threshold = float(occ_threshold)
        self.hit_nudge = float(hit_nudge)
        self.surface_nudge = float(surface_nudge)
        self.neighbour_gap = float(neighbour_gap)
        self.normal_radius = float(normal_radius)
        self.normal_window = int(normal_window)
        self.surface_normals = bool(surface_normals)
        self.evidence = np.zeros(grid.shape, dtype=np.float32)
        #: uint8 (nx, ny): UNKNOWN / FREE / OCCUPIED, what the planner reads.
        self.state = np.full(grid.shape, UNKNOWN, dtype=np.uint8)
        #: scans with a hit in each cell since it last became occupied (0 while free): how
        #: established an occupied cell is (tracking's "long-standing static" test).
        self.hit_scans = np.zeros(grid.shape, dtype=np.uint16)
        self.scans = 0
        self._ny = grid.shape[1]
        self._scratch = np.zeros(grid.shape[0] * grid.shape[1], dtype=bool)
        self._nbr: np.ndarray | None = None

    @classmethod
    def for_noise(cls, grid: GridSpec, range_sigma: float, **kwargs) -> MemoryGrid:
        """A memory for a range noise of σ: hit nudge 4σ (at least 5 mm); with noise a cell hit
        by a single ray of a scan gains only 0.3 (a stray hit is not occupied at once; a cell
        hit by two or more rays is), and hits move along the surface normal estimated from
        their neighbours. Without noise (and by default) they move along their ray: exact
        hits need no more, and it is cheaper."""
        kwargs.setdefault("hit_nudge", max(5e-3, 4.0 * range_sigma))
        kwargs.setdefault("surface_nudge", max(5e-3, 2.0 * range_sigma))
        if range_sigma > 0:
            kwargs.setdefault("l_hit_single", 0.3)
            kwargs.setdefault("surface_normals", True)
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
        origin = np.asarray(scan.origin, dtype=float)
        all_dirs = np.column_stack([np.cos(scan.angles), np.sin(scan.angles)])
        ends = origin + ranges[idx, None] * all_dirs[idx]
        nudge = self._nudges(np.asarray(scan.points, dtype=float), hit, ranges, all_dirs)[idx]
        ends[hit[idx]] += nudge[hit[idx]]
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
        if self.l_hit_single == self.l_hit:
            ev[hits] += self.l_hit
        else:
            uniq, count = np.unique(hits, return_counts=True)
            ev[uniq] += np.where(count >= 2, self.l_hit, self.l_hit_single)
        scratch[hits] = False
        hs_all = self.hit_scans.reshape(-1)
        hs_all[hits] = np.minimum(hs_all[hits], 65534) + 1
        touched = np.concatenate([hits, passes])
        e = np.clip(ev[touched], self.l_min, self.l_max)
        ev[touched] = e
        occ = e >= self.occ_threshold
        st[touched] = np.where(occ, OCCUPIED, FREE)
        hs = self.hit_scans.reshape(-1)
        hs[touched[~occ]] = 0
        self.scans += 1

    def _nudges(self, points: np.ndarray, hit: np.ndarray, ranges: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """Per ray, the displacement that moves its hit point just inside the obstacle it hit.

        The surface's normal is estimated from the neighbouring hits on the
        same surface (a total-least-squares line through the hits within
        ``normal_radius``, up to ``normal_window`` rays either side), oriented
        away from the sensor; the hit moves ``hit_nudge`` along it. Along the normal, the
        move crosses a cell boundary the face lies on (into the obstacle's
        cell) and stays inside the obstacle near its corners, where a move
        along a grazing ray would leave it. A hit without close neighbours
        moves along its ray. At a silhouette edge (one neighbour close, the
        other passing behind, see :meth:`_silhouettes`) the hit also moves
        ``surface_nudge`` toward the close neighbour: a ray that touches a
        convex corner marks the obstacle's cell, not the free cell beyond.
        """
        n = len(points)
        out = self.hit_nudge * dirs
        if n < 5:
            return out
        pts = np.where(hit[:, None], points, np.nan)
        w = min(self.normal_window if self.surface_normals else 1, (n - 1) // 2)
        if self._nbr is None or self._nbr.shape != (n, 2 * w + 1):
            offsets = np.arange(-w, w + 1)
            self._nbr = (np.arange(n)[:, None] + offsets[None, :]) % n  # (n, 2w+1) neighbour ray indices
        nbr = self._nbr
        qx = pts[nbr, 0] - pts[:, 0, None]  # (n, 2w+1), NaN where either ray has no hit
        qy = pts[nbr, 1] - pts[:, 1, None]
        with np.errstate(invalid="ignore"):
            d2 = qx * qx + qy * qy
            ok = d2 < self.normal_radius**2
        if not self.surface_normals:
            return self._silhouettes(out, hit, ranges, nbr, w, qx, qy, d2)
        # Total least squares over the neighbouring hits within ``normal_radius``: the normal is
        # the direction of least spread, noise-robust where rays are dense and noisy.
        qx[~ok] = 0.0
        qy[~ok] = 0.0
        cnt = ok.sum(axis=1)
        c = np.maximum(cnt, 1)
        mx, my = qx.sum(axis=1) / c, qy.sum(axis=1) / c
        cxx = np.einsum("ij,ij->i", qx, qx) / c - mx * mx
        cxy = np.einsum("ij,ij->i", qx, qy) / c - mx * my
        cyy = np.einsum("ij,ij->i", qy, qy) / c - my * my
        half = 0.5 * (cxx - cyy)
        root = np.hypot(half, cxy)
        lam_small = 0.5 * (cxx + cyy) - root
        nx_, ny_ = cxy, lam_small - cxx  # eigenvector of the smaller eigenvalue
        diag = np.abs(nx_) + np.abs(ny_) < 1e-15
        nx_ = np.where(diag, np.where(cxx <= cyy, 1.0, 0.0), nx_)
        ny_ = np.where(diag, np.where(cxx <= cyy, 0.0, 1.0), ny_)
        norm = np.hypot(nx_, ny_)
        normal = np.column_stack([nx_, ny_]) / np.where(norm > 0, norm, 1.0)[:, None]
        spread = 0.5 * (cxx + cyy) + root  # variance along the surface
        have = hit & (cnt >= 3) & (spread > (2.0 * self.hit_nudge) ** 2 / 4)
        normal *= np.where(np.sum(normal * dirs, axis=1) < 0, -1.0, 1.0)[:, None]  # away from the sensor
        out[have] = self.hit_nudge * normal[have]
        return self._silhouettes(out, hit, ranges, nbr, w, qx, qy, d2)

    def _silhouettes(self, out, hit, ranges, nbr, w, qx, qy, d2) -> np.ndarray:
        """Silhouette edges: one neighbour close on the surface, the other passing behind it.

        (A neighbour that met something nearer is not taken as an edge: at a
        concave corner seen at a grazing angle the close neighbour lies on the
        other face, and a move toward it would leave the surface.)
        """
        gap = self.neighbour_gap
        for s in (1, -1):
            k = w + s
            with np.errstate(invalid="ignore"):
                close = hit & hit[nbr[:, k]] & (d2[:, k] < gap * gap)
                other = hit[nbr[:, w - s]]
                other_range = ranges[nbr[:, w - s]]
                behind = (~other & np.isfinite(other_range)) | (other & (other_range > ranges + gap))
            edge = close & behind
            v = np.column_stack([qx[edge, k], qy[edge, k]])
            out[edge] += self.surface_nudge * v / np.sqrt(d2[edge, k])[:, None]
        return out

    def scans_to_clear(self) -> int:
        """Scans of pass-through rays that clear a cell held at full evidence."""
        return math.floor((self.l_max - self.occ_threshold) / self.l_miss + 1e-9) + 1
