"""The robot's memory grid (docs/algorithm.md Section 2): evidence from ray scans, with clearing.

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
UNKNOWN.

The planner reads :attr:`MemoryGrid.planning_state`: the state, except that a
cell cleared by passing rays still reads OCCUPIED for a while — ``hold`` seconds
for every scan in which it was occupied, up to ``hold_max``. A cell that a
static obstacle covers only in part is hit from some poses and only grazed
from others, so its state flickers as the robot moves; a planner fed that
flicker walks back and forth between two routes for ever (seen in physics on
cluttered worlds). A cell seen occupied in many scans is held long; a stray
hit at a corner (one or two scans) is held briefly; the cells under a tracked
mover are released at once (:meth:`release`), and moving tracks' hits are kept
out of the map altogether.

numpy only; scans are duck-typed (``origin``, ``angles``, ``ranges``, ``hit``,
``points``, as :class:`rna_bullet.types.Scan`).
"""

from __future__ import annotations

import math

import numpy as np

from ..grid import GridSpec, traverse_rays
from ..types import FREE, OCCUPIED, UNKNOWN, Scan


class MemoryGrid:
    """Unknown / free / occupied memory over the whole field, from accumulated scan evidence.

    Parameters are log-odds increments: ``l_hit`` for a scan in which the cell
    holds a hit, ``l_miss`` for a scan in which rays only pass through it,
    clamped to ``[l_min, l_max]`` (``l_hit_single``, default ``l_hit``, when only one
    ray of the scan hit the cell: a noisy sensor's stray hit then needs
    confirmation); a seen cell is OCCUPIED when its evidence
    is at least ``occ_threshold``. ``hit_nudge`` (metres) moves each hit point
    that far into the obstacle (along the surface normal estimated from the
    neighbouring hits, see :meth:`_ends`) before its cell is taken, so a hit
    on an obstacle face lying on a cell boundary marks the obstacle's cell and
    not the free cell in front of it; with range noise σ use a few σ (see
    :meth:`for_noise`). ``surface_nudge`` and ``neighbour_gap``: see :meth:`_ends`.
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
        normal_arc: float = 0.5,
        surface_normals: bool = False,
        l_hit_single: float | None = None,
        hold: float = 0.0,
        hold_max: float = 20.0,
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
        self.normal_arc = float(normal_arc)
        self.surface_normals = bool(surface_normals)
        self.evidence = np.zeros(grid.shape, dtype=np.float32)
        #: uint8 (nx, ny): UNKNOWN / FREE / OCCUPIED, what the planner reads.
        self.state = np.full(grid.shape, UNKNOWN, dtype=np.uint8)
        #: scans with a hit in each cell since it last became occupied (0 while free): how
        #: established an occupied cell is (tracking's "long-standing static" test).
        self.hit_scans = np.zeros(grid.shape, dtype=np.uint16)
        #: the state, with cleared cells still OCCUPIED for ``hold`` s per scan they were occupied in.
        self.hold, self.hold_max = float(hold), float(hold_max)
        self.planning_state = self.state.copy() if self.hold > 0 else self.state
        self.occupied_scans = np.zeros(grid.shape, dtype=np.uint16)  # scans each cell was occupied in
        self.hold_until = np.full(grid.shape, -np.inf)  # when each cell's hold ends
        self._held = np.zeros(0, dtype=np.int64)  # flat cells held now
        self.scans = 0
        self._ny = grid.shape[1]
        self._scratch = np.zeros(grid.shape[0] * grid.shape[1], dtype=bool)
        self._ring: np.ndarray | None = None  # (2, 2, n): each ray's neighbours, per side
        self._ring_closed = True
        # the evidence step (float32) per cell code 2·(rays hitting it, at most 2) + passed (see update)
        self._twice_hits = np.array([0, 2, 4])
        self._steps = np.array([0.0, -self.l_miss, self.l_hit_single, self.l_hit_single, self.l_hit, self.l_hit], dtype=np.float32)

    @classmethod
    def for_noise(cls, grid: GridSpec, range_sigma: float, **kwargs) -> MemoryGrid:
        """A memory for a range noise of σ: hit nudge 4σ (at least 5 mm); with noise a cell hit
        by a single ray of a scan gains only 0.3 (a stray hit is not occupied at once; a cell
        hit by two or more rays is), and hits move along the surface normal estimated from
        their neighbours. Without noise (and by default) they move along their ray: exact
        hits need no more, and it is cheaper."""
        kwargs.setdefault("hit_nudge", max(5e-3, 4.0 * range_sigma))
        kwargs.setdefault("surface_nudge", max(5e-3, 2.0 * range_sigma))
        kwargs.setdefault("normal_arc", min(0.5, grid.cell))
        if range_sigma > 0:
            kwargs.setdefault("l_hit_single", 0.3)
            kwargs.setdefault("surface_normals", True)
        return cls(grid, **kwargs)

    @property
    def occupied(self) -> np.ndarray:
        return self.state == OCCUPIED

    def update(self, scan: Scan, exclude=None) -> None:
        """Fold one scan into the memory.

        ``exclude``: indices (or a bool mask over the rays) of hit points not
        to mark occupied, e.g. those on moving tracks; their rays still clear
        the cells they pass through before the hit. Dropped rays (NaN range)
        carry no information and are skipped.

        The evidence update works on the box of cells the scan spans (see
        :class:`rna_bullet.grid.BoxCells`): per cell of the box, how many of
        the scan's cells it is, as a hit cell or not (``np.bincount``), then one
        dense update of the part inside the grid.
        """
        ranges = np.asarray(scan.ranges, dtype=float)
        valid = np.isfinite(ranges)
        hit = np.asarray(scan.hit, dtype=bool)
        n_valid = np.count_nonzero(valid)
        all_valid = n_valid == len(valid)
        if not all_valid:
            if n_valid == 0:
                self.scans += 1
                return
            hit = hit & valid
        mark = hit
        if exclude is not None:
            ex = np.asarray(exclude)
            if ex.dtype == bool:
                mark = hit & ~ex
            elif ex.size:
                mark = hit.copy()
                mark[ex.astype(np.int64)] = False
        origin = scan.origin
        dirs = getattr(scan, "directions", None)
        if dirs is None:
            angles = np.asarray(scan.angles, dtype=float)
            dirs = np.empty((len(angles), 2))
            np.cos(angles, out=dirs[:, 0])
            np.sin(angles, out=dirs[:, 1])
        points = np.ascontiguousarray(scan.points, dtype=float)  # origin + range·direction: where each ray ends
        if not all_valid:  # a dropped ray ends where it starts: it passes through no cell and hits none
            points = points.copy()  # (a new array: the ends may be written into it)
            np.copyto(points.view(np.complex128).ravel(), complex(origin[0], origin[1]), where=~valid)
        rows = hit.nonzero()[0]  # the hit rays
        ends = self._ends(points, hit, ranges, np.ascontiguousarray(dirs), getattr(scan, "closed", True), rows, not all_valid)
        cells = traverse_rays(self.grid, origin, ends, in_box=True)
        # the cells as flat indices into the bounding box of the scan's cells; the hit cells: the
        # end cells of hit rays (an excluded hit cell is neither passed nor marked)
        size = cells.shape[0] * cells.shape[1]
        at_end = cells.end
        ends_hit = np.bincount(at_end.take(rows), minlength=size)
        passed = np.bincount(cells.flat, minlength=size) > ends_hit  # passed through by some ray
        hits = ends_hit if mark is hit else np.bincount(at_end[mark], minlength=size)
        # the part of the box inside the grid (a ray ending outside the grid marks no cell)
        (bi, bj), (nx, ny) = cells.origin, self.grid.shape
        i0, j0 = max(bi, 0), max(bj, 0)
        h, w = min(bi + cells.shape[0], nx) - i0, min(bj + cells.shape[1], ny) - j0
        if h <= 0 or w <= 0:
            self.scans += 1
            return
        inner = (slice(i0 - bi, i0 - bi + h), slice(j0 - bj, j0 - bj + w))
        # per cell a code 2·(rays hitting it, at most 2) + passed: 0 untouched, 1 only passed (hits win
        # within a scan, so 3 and 5 read as 2 and 4), 2 hit by one ray, 4 by more
        code = self._twice_hits.take(hits.reshape(cells.shape)[inner], mode="clip")  # 2·min(hits, 2)
        code += passed.reshape(cells.shape)[inner]
        touched, is_hit = code > 0, code > 1

        box = (slice(i0, i0 + h), slice(j0, j0 + w))
        e = self.evidence[box]
        # per cell: + l_hit when hit (l_hit_single by one ray only), − l_miss when only passed, 0 when untouched
        # (x + 0.0 is x; in float32, in place); the clamp leaves an untouched cell as it is
        np.add(e, self._steps.take(code), out=e)
        np.maximum(e, self.l_min, out=e)
        np.minimum(e, self.l_max, out=e)
        occ = e >= self.occ_threshold
        np.copyto(self.state[box], occ.view(np.uint8) + FREE, where=touched)  # FREE + 1 is OCCUPIED
        hs = self.hit_scans[box]
        if self.scans < 65535:  # one more scan with a hit (a count is at most the scans so far: none saturates yet) ...
            hs += is_hit
        else:  # (saturating)
            np.add(hs, is_hit, out=hs, where=hs < 65535)
        np.copyto(hs, 0, where=touched > occ)  # ... and none while observed free
        if self.hold > 0:
            self._update_planning_state(box, touched, occ, float(getattr(scan, "t", 0.0)))
        self.scans += 1

    def _update_planning_state(self, box, touched: np.ndarray, occ: np.ndarray, t: float) -> None:
        """Follow the state in the cells this scan touched, holding those just cleared; end the holds that ran out."""
        ps, count, until = self.planning_state[box], self.occupied_scans[box], self.hold_until[box]
        now_occ = touched & occ
        np.copyto(count, np.minimum(count, 65534) + 1, where=now_occ)
        np.copyto(until, t + np.minimum(self.hold * count, self.hold_max), where=now_occ)
        hold = touched & ~occ & (ps == OCCUPIED) & (until > t)
        np.copyto(ps, self.state[box], where=touched & ~hold)
        if hold.any():
            ii, jj = np.nonzero(hold)
            self._held = np.union1d(self._held, (ii + box[0].start) * self._ny + (jj + box[1].start))
        if len(self._held):
            flat_until = self.hold_until.reshape(-1)
            done = self._held[flat_until[self._held] <= t + 1e-9]
            if len(done):
                self._free_holds(done)

    def _free_holds(self, flat: np.ndarray) -> None:
        flat_ps, flat_state = self.planning_state.reshape(-1), self.state.reshape(-1)
        flat_ps[flat] = flat_state[flat]
        self._held = np.setdiff1d(self._held, flat)

    def release(self, cells: np.ndarray) -> None:
        """End the hold of these cells ((N, 2) indices) and forget how often they were occupied:
        a tracked mover stands on them, so their hits were the mover's, not a static obstacle's."""
        if self.hold <= 0 or len(cells) == 0:
            return
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        flat = cells[:, 0] * self._ny + cells[:, 1]
        self.occupied_scans.reshape(-1)[flat] = 0
        self.hold_until.reshape(-1)[flat] = -np.inf
        if len(self._held):
            held = flat[np.isin(flat, self._held, assume_unique=False)]
            if len(held):
                self._free_holds(held)

    def _ends(self, points: np.ndarray, hit: np.ndarray, ranges: np.ndarray, dirs: np.ndarray, closed: bool = True,
              rows: np.ndarray | None = None, own: bool = False) -> np.ndarray:
        """Where each ray ends for the traversal: its point, a hit point moved just inside the obstacle it hit.

        Without ``surface_normals`` (exact hits) a hit moves ``hit_nudge``
        along its ray; at a silhouette edge (one neighbour close, the other
        passing behind, see :meth:`_silhouettes`) it also moves
        ``surface_nudge`` toward the close neighbour: a ray that touches a
        convex corner marks the obstacle's cell, not the free cell beyond.
        With ``surface_normals`` (noisy hits) see :meth:`_surface_ends`. ``closed``: the rays sweep
        the full circle (else the first and the last ray have a neighbour on one side only). ``rows``: the
        hit rays' indices (``hit.nonzero()[0]``, when the caller has them); ``own``: the ends may be written
        into ``points``.
        """
        if self.surface_normals and len(points) >= 5:
            return self._surface_ends(points, hit, dirs, closed, rows, own)
        out = self.hit_nudge * dirs
        if len(points) >= 5:
            pts = np.where(hit[:, None], points, np.nan)
            out = self._silhouettes(out, hit, ranges, pts, self.neighbour_gap * self.neighbour_gap, closed)
        return points + np.where(hit[:, None], out, 0.0)  # only hit points move (x + 0.0 is x)

    def _surface_ends(self, points: np.ndarray, hit: np.ndarray, dirs: np.ndarray, closed: bool = True,
                      rows: np.ndarray | None = None, own: bool = False) -> np.ndarray:
        """Noisy hits move ``hit_nudge`` along their surface's normal, away from the sensor, and the hits
        at either end of a stretch of surface also ``surface_nudge`` along it, inward.

        Along the normal, the move crosses a cell boundary the face lies on
        (into the obstacle's cell) and stays inside the obstacle near its
        corners, where a move along a grazing ray would leave it; at the end
        of a stretch (a silhouette edge, or where the surface turns out of
        view) the move inward keeps a corner's hit off the free cell beyond.
        A hit without a normal moves along its ray.

        The normal of a hit is the direction of least spread (total least
        squares) of the hits on the same stretch of surface within
        ``normal_arc`` of it along the sweep: consecutive hits (dropped and
        missing rays skipped, a full sweep closed) less than ``normal_radius``
        apart make one stretch, and a hit's window is the part of its stretch
        whose arc length from it is at most ``normal_arc``. With the points as
        complex numbers z, a window's moments are two prefix-sum differences
        (of z and z²), so the cost does not grow with the window:
        Σ(z − z̄)² = S(z²) − S(z)²/N has twice the angle of the direction of
        largest spread, and its modulus is the difference of the two principal
        spreads (times N). A hit gets a normal when that difference exceeds
        N·``hit_nudge``² (a direction well defined at the scale of the move);
        inward is toward its window's centroid.

        All of it works on the k hit rays only (complex views of the (n, 2)
        arrays), in a fixed number of numpy calls: the update's cost is mostly
        their count, not their length.
        """
        if rows is None:
            rows = hit.nonzero()[0]
        k = len(rows)
        ends = points if own else points.copy()
        z = points.view(np.complex128).ravel().take(rows)
        towards = dirs.view(np.complex128).ravel().take(rows)  # each hit ray's direction
        moved = self.hit_nudge * towards  # along the ray, unless a normal is found below
        if k >= 3:
            pad = min(64, (k - 1) // 2)  # a closed sweep's windows wrap (at most 2·pad + 1 distinct hits)
            size = k + 2 * pad
            # column 0: the padded sweep zp, column 1: zp²; their prefix sums below (one cumulative sum for both)
            sweep = np.empty((size, 2), dtype=np.complex128)
            zp = sweep[:, 0]
            np.concatenate((z[k - pad :], z, z[:pad]), out=zp)
            np.multiply(zp, zp, out=sweep[:, 1])
            step = abs(zp[1:] - zp[:-1])
            gap = step > self.normal_radius
            step[gap] = 1e6  # between stretches: no window reaches across
            if not closed:  # a partial sweep's ends do not meet: no window wraps, and they end no stretch
                step[[pad - 1, pad + k - 1]] = 1e6
                gap[[pad - 1, pad + k - 1]] = False
            arc = np.zeros(size)
            np.add.accumulate(step, out=arc[1:])
            # each window [lo, hi): the first hit at most normal_arc before, the first one more than normal_arc after
            at = arc[pad : pad + k]
            lo, hi = arc.searchsorted(at - self.normal_arc), arc.searchsorted(at + self.normal_arc, side="right")
            sums = np.zeros((size + 1, 2), dtype=np.complex128)
            np.add.accumulate(sweep, axis=0, out=sums[1:])
            s1, s2 = (sums.take(hi, axis=0) - sums.take(lo, axis=0)).T  # (take: far cheaper than fancy indexing here)
            cnt = hi - lo
            spread2 = s2 - s1 * s1 / cnt  # Σ(z − z̄)²
            have = abs(spread2) > cnt * self.hit_nudge**2
            # a hit at an end of its stretch (a gap before or after it) moves inward too, toward its window's centroid
            end = (gap[pad - 1 : pad + k - 1] | gap[pad : pad + k]) & (cnt >= 2)
            # (the divisions only where they are taken: a hit alone in its window has no direction, 0/0)
            root = np.sqrt(spread2)  # along the surface
            normal = 1j * root
            np.divide(normal, abs(root), out=normal, where=have)
            along = s1 / cnt - z  # inward
            length = abs(along)
            end &= length > 0
            along *= self.surface_nudge
            np.divide(along, length, out=along, where=end)
            away = (normal * towards.conjugate()).real
            np.copyto(moved, np.copysign(self.hit_nudge, away) * normal, where=have)
            np.copyto(moved, moved + along, where=end)  # (a masked copy is cheaper than a masked add)
        ends.view(np.complex128).ravel()[rows] = z + moved
        return ends

    def _silhouettes(self, out, hit, ranges, pts, close2, closed: bool = True) -> np.ndarray:
        """Silhouette edges: one neighbour close on the surface, the other passing behind it.

        (A neighbour that met something nearer is not taken as an edge: at a
        concave corner seen at a grazing angle the close neighbour lies on the
        other face, and a move toward it would leave the surface.) ``close2``:
        the squared distance below which a neighbour's hit is close. The ends of
        a partial sweep (not ``closed``) have no neighbour beyond them: a
        sentinel ray that saw nothing (so no edge is taken across them).
        """
        n = len(pts)
        if self._ring is None or self._ring.shape != (2, 2, n) or self._ring_closed != closed:
            k = np.arange(n)
            nxt, prv = (k + 1) % n, (k - 1) % n
            if not closed:
                nxt[-1], prv[0] = n, n
            self._ring = np.array([[nxt, prv], [prv, nxt]])  # per side: the close neighbour, the other one
            self._ring_closed = closed
        pe, he, re = (pts, hit, ranges) if closed else (np.vstack([pts, [np.nan, np.nan]]), np.append(hit, False), np.append(ranges, np.nan))
        side, opposite = self._ring
        px, py = pts[:, 0], pts[:, 1]
        qx, qy = pe[side, 0] - px, pe[side, 1] - py  # (2, n): toward the next ray's hit, the previous one's
        d2 = qx * qx + qy * qy
        other, other_range = he[opposite], re[opposite]
        with np.errstate(invalid="ignore"):
            close = hit & he[side] & (d2 < close2)  # (NaN, a dropped ray, compares False)
            behind = (~other & np.isfinite(other_range)) | (other & (other_range > ranges + self.neighbour_gap))
        edge = close & behind
        if edge.any():
            r = np.sqrt(d2)
            sx = np.divide(self.surface_nudge * qx, r, out=np.zeros_like(qx), where=edge)  # x + 0.0 is x
            sy = np.divide(self.surface_nudge * qy, r, out=np.zeros_like(qy), where=edge)
            out[:, 0] += sx[0]  # the next ray's side first, then the previous one's
            out[:, 0] += sx[1]
            out[:, 1] += sy[0]
            out[:, 1] += sy[1]
        return out

    def scans_to_clear(self) -> int:
        """Scans of pass-through rays that clear a cell held at full evidence."""
        return math.floor((self.l_max - self.occ_threshold) / self.l_miss + 1e-9) + 1
