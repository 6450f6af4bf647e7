"""Moving-obstacle tracking from scan points alone (docs/algorithm.md Section 2, paper 3.2).

Per scan: the hit points are cut into clusters where consecutive rays' hits
lie more than ``cluster_gap`` apart; each cluster that could be a mover (a
small, round cluster, not lying on long-established static cells of the
memory map) gets a centre from a circle fit (algebraic Kåsa fit, bounded
radius, then refined with the track's radius); centres are associated with
tracks by gated nearest neighbour on the predicted positions; a track's
velocity is the least-squares slope of its time-stamped centres over the last
``window`` seconds. A track is moving once its speed exceeds
``speed_threshold`` with a good linear fit for ``confirm`` consecutive scans;
a young track whose hits stand where an earlier scan saw free space (something
moved in, which nothing static does) once it does on its ``early_obs``-th
centre. A new track is not confirmed from views that something nearer, not
static structure, cut off (a box face behind a passing mover slides with it).

What keeps static structure from being reported as moving, with the robot
moving and turning:

* size: a cluster wider than ``max_extent`` (walls, big boxes) is static;
* shape: a mover is a cylinder; a cluster that no bounded circle fits
  (flat faces, box corners) is not a candidate, so the sliding centroid of a
  partly seen wall never enters a track;
* the map: a cluster whose points mostly fall on cells that have been
  occupied for ``established_scans`` hit-scans in a row is static structure,
  except on cells seen free before they became occupied: something moved in,
  and a slow mover covers a coarse cell for seconds, so those count only
  after ``moved_in_seconds`` occupied (a mover at 0.16 m/s on 0.5 m cells
  was taken for structure and tracked only 0.5 m away);
* range: a cluster reaching the edge of the sensor's range is cut by it and
  its fitted centre slides as the robot approaches; it is not a candidate;
* occlusion: likewise a cluster that static structure (long-established
  static cells) cuts off at either end (a cylinder emerging from behind a box
  as the robot drives by), unless the view is steady: over the fit's
  ``window`` the sensor's sideways motion moved the cut along the object by at
  most ``still_motion`` (parallax). Then only the object's own motion moves its
  visible arc (a mover crossing a doorway, seen by a robot waiting or dodging
  in the room: it was mapped as a wall, and the door closed). A cut by
  anything else (a mover passing in front, something just seen) leaves the
  cluster a candidate: a mover half hidden by another mover must stay tracked,
  or it is mapped as static while hidden and the map test above then keeps it
  out for good, a slow mover until it is within a few decimetres;
* noise: with a noisy sensor a speed counts only when it stands out of its
  own standard error (the fit's residuals) by ``min_significance``, so the
  jitter of a static object's fitted centre is not motion;
* a static cylinder's fitted centre does not move, so its speed stays ≈ 0.

Movers among movers: a track with a motion to predict (moving, or seen twice)
that no candidate continues is followed into the clusters rejected as static
(:meth:`Tracker._follow`: two movers side by side make one cluster too wide for
either), and what the followed tracks leave of such a cluster is cut into runs
that are candidates again (explaining away: a mover emerging beside another).
What is still left is a blob when it stands where an earlier scan saw free space
(:meth:`Tracker._blob`: movers overlapping each other), tracked by its centroid.

numpy only (and the world module's point-segment distance); never reads body ids, poses of obstacles or the world file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..types import FREE, OCCUPIED, MovingObstacle
from ..world import point_segment_distance


@dataclass(frozen=True)
class TrackerConfig:
    cluster_gap: float = 0.25  # metres between consecutive hits of one object
    min_points: int = 4  # fewer hits: too little to fit a circle
    max_extent: float = 1.0  # metres; a wider cluster is static structure
    r_min: float = 0.08  # bounds of a mover's radius, metres
    r_max: float = 0.6
    max_circle_rms: float = 0.025  # metres: circle-fit residual of a round object (add ~σ with noise)
    window: float = 1.0  # seconds of centres in the velocity fit
    min_span: float = 0.5  # seconds the window must cover before a speed is trusted
    min_obs: int = 5
    speed_threshold: float = 0.12  # m/s
    max_fit_rms: float = 0.06  # metres: residual of the constant-velocity fit
    confirm: int = 3  # consecutive scans above the threshold to declare a track moving
    # ... sooner for a track whose hits stand where an earlier scan saw free space (something moved in):
    early_obs: int = 4  # centres, from the first scan on, before its speed is trusted
    early_confirm: int = 1  # consecutive scans above the threshold (nothing static to rule out)
    # ... and at once for a young track that moves fast, clearly: a mover as fast as the robot covers 0.5 m in
    # the 0.5 s the others wait (nothing static slides that fast, that straight, uncut and round)
    fast_obs: int = 4  # centres, from the first scan on
    fast_speed: float = 0.5  # m/s
    fast_significance: float = 6.0  # speed / its standard error, when the sensor is noisy
    min_significance: float = 0.0  # speed / its standard error needed as well (0: not asked; for_noise sets 3)
    gate: float = 0.6  # metres between a track's predicted centre and a cluster's
    max_coast: float = 0.6  # seconds a track survives unseen
    moving_coast: float = 1.5  # ... a moving one, still reported (extrapolated): a mover lost in a merge is still there
    established_scans: int = 15  # hit-scans of an occupied cell that make it long-standing static
    established_fraction: float = 0.5
    moved_in_seconds: float = 8.0  # ... of a cell seen free before it became occupied (about (0.5 m + 2·0.3 m) / 0.15 m/s)
    range_margin: float = 0.3  # metres: clusters reaching this close to the max range are not fitted
    still_motion: float = 0.05  # metres the cut of an occluded cluster may move along it over ``window`` (a steady view)
    # following a moving track through merges (its hits joined to other objects' in one rejected cluster)
    follow_gate: float = 0.3  # metres the followed centre may lie from the track's prediction
    follow_tol: float = 0.04  # metres: radial residual of a hit on the track's circle (add ~2σ with noise)
    follow_coverage: float = 0.5  # fraction of the circle's visible bearing span its hits must cover
    turn_residual: float = 0.04  # metres: the newest centre this far off the fit means the mover turned
    # blobs: what is left of a rejected cluster, lying where the map saw free space a moment ago
    blob_fraction: float = 0.3  # of its hits where an earlier scan saw free space
    free_margin: float = 0.08  # metres beyond a hit the earlier rays must have run (add ~3σ with noise)
    blob_max_extent: float = 2.0  # metres (movers overlapping each other; a mover is at most 2·r_max wide)

    @classmethod
    def for_noise(cls, range_sigma: float, **kwargs) -> TrackerConfig:
        kwargs.setdefault("max_circle_rms", 0.025 + 1.5 * range_sigma)
        kwargs.setdefault("max_fit_rms", 0.06 + range_sigma)
        kwargs.setdefault("follow_tol", 0.04 + 2.0 * range_sigma)
        kwargs.setdefault("turn_residual", 0.04 + 2.0 * range_sigma)
        kwargs.setdefault("free_margin", 0.08 + 3.0 * range_sigma)
        if range_sigma > 0:
            kwargs.setdefault("speed_threshold", 0.15)
            kwargs.setdefault("min_significance", 3.0)
        return cls(**kwargs)


@dataclass
class Track:
    id: int
    t: list[float] = field(default_factory=list)
    xy: list[tuple[float, float]] = field(default_factory=list)
    radii: list[float] = field(default_factory=list)
    #: per centre in ``xy``: the unit line of sight to it and the radius it was fitted with (see _fit)
    sight: list[tuple[float, float, float]] = field(default_factory=list)
    moving: bool = False
    blob: bool = False  # its centres are (also) blobs' centroids (Tracker._blob)
    moved_in: bool = False  # while young, its hits stood where an earlier scan saw free space (Tracker._add)
    cut_off: list[bool] = field(default_factory=list)  # per centre in ``xy``: its cluster was cut off by a mover in front
    above: int = 0
    below: int = 0
    velocity: tuple[float, float] = (0.0, 0.0)
    position: tuple[float, float] = (0.0, 0.0)  # the fitted centre at the last update
    fit_rms: float = math.inf
    indices: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # scan rays of the last match

    @property
    def radius(self) -> float:
        """The median of its fitted radii (0.3 m before the first)."""
        if not self.radii:
            return 0.3
        s = sorted(self.radii)
        m = len(s) // 2
        return float(s[m]) if len(s) % 2 else float((s[m - 1] + s[m]) / 2)

    def predict(self, t: float) -> np.ndarray:
        return np.asarray(self.position) + np.asarray(self.velocity) * (t - self.t[-1])


def cluster_scan(scan, gap: float) -> list[np.ndarray]:
    """Ray indices of each cluster: consecutive hits (dropped rays skipped; a full sweep closed, a partial
    one cut between its ends) within ``gap``."""
    idx = np.flatnonzero(scan.hit)
    if idx.size == 0:
        return []
    pts = scan.points[idx]
    diff = np.empty_like(pts)
    np.subtract(pts[1:], pts[:-1], out=diff[:-1])
    np.subtract(pts[0], pts[-1], out=diff[-1])
    step = np.hypot(diff[:, 0], diff[:, 1])  # from each hit to the next, cyclic
    if not getattr(scan, "closed", True):
        step[-1] = np.inf  # the ends of a partial sweep do not meet
    cuts = np.flatnonzero(step > gap)
    if cuts.size == 0:
        return [idx]
    # clusters run from just after one cut to the next; the sweep's wrap joins the last and first
    starts = ((cuts + 1) % idx.size).tolist()
    ends = cuts.tolist()
    ends = ends[1:] + ends[:1]
    out = []
    for a, b in zip(starts, ends):
        out.append(idx[a : b + 1] if a <= b else np.concatenate([idx[a:], idx[: b + 1]]))
    return out


def _beyond(scan, end: int, step: int) -> int | None:
    """The next ray from ``end`` in direction ``step`` with a finite range (dropped rays skipped; a full
    sweep wraps, ``end`` itself when no other has one), or None when a partial sweep ends first."""
    ranges = scan.ranges
    n = len(ranges)
    k = end + step
    while 0 <= k < n and not np.isfinite(ranges[k]):
        k += step
    if 0 <= k < n:
        return k
    if not getattr(scan, "closed", True):
        return None
    k %= n
    while not np.isfinite(ranges[k]) and k != end:
        k = (k + step) % n
    return k


def occluders(scan, ray_idx: np.ndarray) -> list[tuple[int, int]]:
    """(end ray, cutting ray) for each end of the cluster's sweep that something nearer cuts off: the next ray
    with a range beyond the end (dropped rays skipped) hit something nearer than the end (the object goes on
    behind it, so the visible arc is not its silhouette). Empty when the cluster is seen whole."""
    out = []
    for end, step in ((ray_idx[0], -1), (ray_idx[-1], 1)):
        k = _beyond(scan, int(end), step)
        if k is not None and k != end and scan.hit[k] and scan.ranges[k] < scan.ranges[end]:
            out.append((int(end), int(k)))
    return out


def cut_by_view(scan, ray_idx: np.ndarray) -> bool:
    """Does a partial sweep's field of view cut the cluster off (no ray with a range beyond one of its ends)?
    Its visible arc is then not its silhouette, and the cut turns with the robot."""
    return any(_beyond(scan, int(end), step) is None for end, step in ((ray_idx[0], -1), (ray_idx[-1], 1)))


def occluded(scan, ray_idx: np.ndarray) -> bool:
    """Is the cluster cut off at either end of its sweep: by something nearer (:func:`occluders`) or, in a
    partial sweep, by the field of view (:func:`cut_by_view`)?"""
    return bool(occluders(scan, ray_idx)) or cut_by_view(scan, ray_idx)


def fit_circle(pts: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Kåsa's algebraic circle fit: centre, radius and RMS radial residual (inf when degenerate)."""
    m = pts.sum(axis=0) / len(pts)
    q = pts - m
    a = np.column_stack([q, np.ones(len(q))])
    b = -(q**2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    c = -0.5 * sol[:2]
    r2 = c @ c - sol[2]
    if not np.isfinite(r2) or r2 <= 0:
        return m, math.inf, math.inf
    r = math.sqrt(r2)
    rms = float(np.sqrt(np.mean((np.hypot(*(q - c).T) - r) ** 2)))
    return c + m, r, rms


def refine_centre(pts: np.ndarray, centre: np.ndarray, radius: float, iterations: int = 8) -> np.ndarray:
    """Centre of the circle of known radius through the points (fixed-point least squares)."""
    c = centre.copy()
    for _ in range(iterations):
        d = c - pts
        n = np.hypot(d[:, 0], d[:, 1])
        n[n == 0] = 1e-12
        c = (pts + radius * d / n[:, None]).sum(axis=0) / len(pts)  # the mean (numpy's own sum, then / n)
    return c


class Tracker:
    """Tracks from successive scans; :meth:`update` returns the moving obstacles of this scan."""

    def __init__(self, config: TrackerConfig | None = None):
        self.config = config or TrackerConfig()
        self.tracks: list[Track] = []
        self._next_id = 0
        self._origins: list[tuple[float, float, float]] = []  # (t, x, y) of the sensor over the last window
        #: ray indices of this scan's hits on moving tracks (for MemoryGrid.update(exclude=...)).
        self.moving_indices = np.zeros(0, dtype=np.int64)
        self._free_at: np.ndarray | None = None  # per cell of the memory map: when it was last seen free
        self._scans: list = []  # the scans of the last window (for _in_free_space)

    # ------------------------------------------------------------------ per cluster

    def _candidate(self, scan, ray_idx: np.ndarray, memory) -> tuple[np.ndarray, float, bool] | None:
        """(centre, radius, cut_off) of a cluster that may be a mover, or None for static structure. ``cut_off``:
        something nearer that is not long-established structure (a mover in front) cuts it off at an end."""
        cfg = self.config
        pts = scan.points[ray_idx]
        if len(pts) < cfg.min_points:
            return None
        # the tests are pure: the cheap ones first (most clusters are walls, too wide)
        if _ends_apart(pts) > cfg.max_extent + 1e-9:
            return None
        mean = pts.sum(axis=0) / len(pts)
        rel = pts - mean
        if 2.0 * np.max(np.hypot(rel[:, 0], rel[:, 1])) > cfg.max_extent:
            return None
        if self._cut_by_sensor(scan, ray_idx):
            return None
        cutting = occluders(scan, ray_idx)
        cut = [(end, k) for end, k in cutting if self._established(scan.points[[k]], memory, near=1).all()]
        if cut and not self._steady_view(scan, cut, memory):
            return None  # cut by static structure: the same, as the object emerges or the robot moves
        if memory is not None and self._established(pts, memory, moved_in=scan.t).mean() >= cfg.established_fraction:
            return None
        centre, r, rms = fit_circle(pts)
        origin = np.asarray(scan.origin, dtype=float)
        if not (cfg.r_min <= r <= cfg.r_max) or rms > cfg.max_circle_rms:
            return None
        if np.hypot(*(centre - origin)) <= np.hypot(*(mean - origin)):
            return None  # a concave arc: the inside of a corner, not a cylinder
        return centre, r, len(cutting) > len(cut)

    def _cut_by_sensor(self, scan, ray_idx: np.ndarray) -> bool:
        """Is the cluster cut off by the sensor itself: by its range (within ``range_margin`` of it) or by
        the edge of its field of view? Its visible arc, hence a fitted centre, then slides as the robot
        moves or turns."""
        return bool(np.max(scan.ranges[ray_idx]) > scan.max_range - self.config.range_margin) or cut_by_view(scan, ray_idx)

    def _blob(self, scan, ray_idx: np.ndarray, memory) -> tuple[np.ndarray, float] | None:
        """(centre, radius) of a cluster no circle fits that stands where an earlier scan saw free space, or
        None: something moved in that is not one cylinder, such as movers overlapping each other (scripted
        movers pass through one another). ``blob_fraction`` of its hits must lie where the rays of the scan
        ``window`` seconds ago passed by, on no long-established static cell (:meth:`_moved_in`).

        Its centre is the centroid of the hits pushed away from the sensor by (2/π)·R, R half the
        cluster's extent: where a disc's centre lies behind the centroid of its visible half arc.
        """
        cfg = self.config
        if len(ray_idx) < 2 * cfg.min_points:
            return None
        pts = scan.points[ray_idx]
        if _ends_apart(pts) > cfg.blob_max_extent + 1e-9:
            return None
        mean = pts.sum(axis=0) / len(pts)
        radius = float(np.max(np.hypot(*(pts - mean).T)))
        if 2.0 * radius > cfg.blob_max_extent or radius < cfg.r_min:
            return None  # (first: it turns the walls away)
        if self._cut_by_sensor(scan, ray_idx):
            return None
        if not self._moved_in(pts, scan.t, memory):
            return None
        sight = mean - np.asarray(scan.origin, dtype=float)
        sight /= max(float(np.hypot(*sight)), 1e-9)
        return mean + (2.0 / math.pi) * radius * sight, radius

    def _moved_in(self, pts: np.ndarray, t: float, memory) -> bool:
        """Did something move in where these hits stand? ``blob_fraction`` of them (and ``min_points`` at
        least) lie where the scan a window earlier saw free space (:meth:`_in_free_space`), on no
        long-established static cell."""
        cfg = self.config
        moved_in = self._in_free_space(pts, t)
        if memory is not None and moved_in.any():
            moved_in &= ~self._established(pts, memory)
        return bool(np.count_nonzero(moved_in) >= cfg.min_points and moved_in.mean() >= cfg.blob_fraction)

    def _in_free_space(self, pts: np.ndarray, t: float) -> np.ndarray:
        """Per point: did the rays of the scan ``window`` seconds ago pass beyond it? Both rays whose bearings
        from that scan's origin bracket the point ran on (hit nothing, or hit something farther) by more than
        ``free_margin``: the point stands in space seen free then (a continuous static surface lies between
        its neighbours' ranges, so it never does)."""
        cfg = self.config
        old = next((s for s in self._scans if s.t >= t - cfg.window - 1e-9), None)
        if old is None or old.t >= t - 0.5 * cfg.window or len(old.angles) < 2:
            return np.zeros(len(pts), dtype=bool)
        rel = pts - np.asarray(old.origin, dtype=float)
        dist = np.hypot(rel[:, 0], rel[:, 1])
        n = len(old.angles)
        step = float(old.angles[1] - old.angles[0])
        pos = (np.arctan2(rel[:, 1], rel[:, 0]) - float(old.angles[0])) / step
        if old.closed:
            pos %= n
        k0 = np.floor(pos).astype(np.int64)
        k1 = k0 + 1
        inside = (k0 >= 0) & (k1 < n + old.closed)
        k0, k1 = np.clip(k0, 0, n - 1), k1 % n if old.closed else np.clip(k1, 0, n - 1)
        with np.errstate(invalid="ignore"):  # a dropped ray (NaN) tells nothing: the comparison is False
            beyond = np.minimum(old.ranges[k0], old.ranges[k1]) > dist + cfg.free_margin
        return inside & beyond & (dist < old.max_range - cfg.free_margin)

    def _established(self, pts: np.ndarray, memory, near: int = 0, moved_in: float | None = None) -> np.ndarray:
        """Per point: does it lie on a long-established static cell of the memory map (occupied for
        ``established_scans`` hit-scans in a row)? With ``moved_in`` (the time now), a cell seen free before
        it became occupied must also have been occupied for ``moved_in_seconds``. All True without a map:
        then nothing is known to move."""
        if memory is None:
            return np.ones(len(pts), dtype=bool)
        cells = memory.grid.cells_of(pts)
        nx, ny = memory.state.shape
        if near:
            offsets = np.arange(-near, near + 1)
            i = np.clip(cells[:, 0, None, None] + offsets[None, :, None], 0, nx - 1)  # (point, di, dj)
            j = np.clip(cells[:, 1, None, None] + offsets[None, None, :], 0, ny - 1)
            i, j = np.broadcast_arrays(i, j)
        else:
            i, j = cells[:, 0], cells[:, 1]
        ok = (memory.state[i, j] == OCCUPIED) & (memory.hit_scans[i, j] >= self.config.established_scans)
        if moved_in is not None and self._free_at is not None:
            ok &= self._free_at[i, j] <= moved_in - self.config.moved_in_seconds
        return ok.reshape(len(pts), -1).any(axis=1)

    def _stamp_free(self, scan, memory, t: float) -> None:
        """When each cell was last seen free (``_free_at``), kept over the cells within the sensor's range
        only: the cells this scan's clusters lie on and the next map update can change are all there, so
        the stamps read are those of the whole grid, without a pass over it per scan (a 384² map)."""
        if self._free_at is None or self._free_at.shape != memory.state.shape:
            self._free_at = np.full(memory.state.shape, -np.inf)
        grid = memory.grid
        reach = float(scan.max_range) + grid.cell
        ox, oy = float(scan.origin[0]), float(scan.origin[1])
        def cell(o: float, n: int) -> int:  # as GridSpec.cells_of, for one coordinate
            return min(max(math.floor(o / grid.cell), 0), n - 1)

        i0, i1 = cell(ox - reach, grid.shape[0]), cell(ox + reach, grid.shape[0])
        j0, j1 = cell(oy - reach, grid.shape[1]), cell(oy + reach, grid.shape[1])
        box = (slice(i0, i1 + 1), slice(j0, j1 + 1))
        np.copyto(self._free_at[box], t, where=memory.state[box] == FREE)

    def _steady_view(self, scan, cut: list[tuple[int, int]], memory) -> bool:
        """Does the cut of an occluded cluster stay put on the object? Over the whole fit window the sensor's
        motion across each cutting ray moved the cut along the object by at most ``still_motion`` (parallax:
        the sideways motion times (object range − occluder range) / occluder range)."""
        cfg = self.config
        if memory is None or not self._origins or scan.t - self._origins[0][0] < cfg.window - 1e-9:
            return False
        o = np.asarray([(ox, oy) for _, ox, oy in self._origins]) - np.asarray(scan.origin, dtype=float)
        for end, k in cut:
            u = (scan.points[k] - np.asarray(scan.origin, dtype=float)) / scan.ranges[k]
            sideways = float(np.max(np.abs(o[:, 0] * u[1] - o[:, 1] * u[0])))
            if sideways * (scan.ranges[end] - scan.ranges[k]) / scan.ranges[k] > cfg.still_motion:
                return False
        return True

    # ------------------------------------------------------------------ per track

    def _follow(self, scan, tr: Track, t: float, free: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """(centre, ray indices) of a moving track's hits among the rays ``free``, or None.

        For a track whose cluster merged with other objects' hits (and so was
        rejected as a whole): the hits near the track's predicted circle, kept
        when, with the track's radius, they lie on one circle (robustly
        refined from the prediction, radial RMS within ``max_circle_rms``)
        that is convex towards the sensor, covers ``follow_coverage`` of the
        circle's visible bearing span and is clearly curved (a flat face or a
        corner matches only a short chord of a circle, nearly straight).
        """
        cfg = self.config
        radius = tr.radius
        pred = tr.predict(t)
        pts = scan.points[free]
        d = np.hypot(pts[:, 0] - pred[0], pts[:, 1] - pred[1])
        near = d <= radius + cfg.follow_gate
        if np.count_nonzero(near) < cfg.min_points:
            return None
        idx, pts = free[near], pts[near]
        res = np.abs(d[near] - radius)
        c = pred
        for tol in (max(0.5 * cfg.follow_gate, 2.0 * cfg.follow_tol), 2.0 * cfg.follow_tol, cfg.follow_tol):
            inl = res <= tol
            if np.count_nonzero(inl) < cfg.min_points:
                return None
            c = refine_centre(pts[inl], c, radius, iterations=5)
            res = np.abs(np.hypot(pts[:, 0] - c[0], pts[:, 1] - c[1]) - radius)
        inl = res <= cfg.follow_tol
        n = int(np.count_nonzero(inl))
        if n < cfg.min_points or math.hypot(*(c - pred)) > cfg.follow_gate:
            return None
        q = pts[inl]
        rms = float(np.sqrt(np.mean(res[inl] ** 2)))
        if rms > cfg.max_circle_rms:
            return None
        origin = np.asarray(scan.origin, dtype=float)
        mean = q.mean(axis=0)
        dc = math.hypot(*(c - origin))
        if dc <= radius or dc <= math.hypot(*(mean - origin)):
            return None  # the sensor inside the circle, or a concave arc
        rel = np.arctan2(q[:, 1] - origin[1], q[:, 0] - origin[0]) - math.atan2(c[1] - origin[1], c[0] - origin[0])
        rel = (rel + math.pi) % (2 * math.pi) - math.pi
        if rel.max() - rel.min() < cfg.follow_coverage * 2.0 * math.asin(radius / dc):
            return None
        line_rms = float(np.linalg.svd(q - mean, compute_uv=False)[-1]) / math.sqrt(n)
        if line_rms < 1.5 * rms:
            return None  # as well fitted by a line: a flat face
        return c, idx[inl]

    # ------------------------------------------------------------------ per scan

    def update(self, scan, memory=None) -> list[MovingObstacle]:
        cfg = self.config
        t = float(scan.t)
        self._origins.append((t, float(scan.origin[0]), float(scan.origin[1])))
        while self._origins[0][0] < t - cfg.window - 1e-9:
            self._origins.pop(0)
        if memory is not None:
            self._stamp_free(scan, memory, t)
        self._scans.append(scan)
        while self._scans[0].t < t - cfg.window - 0.15:
            self._scans.pop(0)
        cands, rejected = [], []
        for ray_idx in cluster_scan(scan, cfg.cluster_gap):
            c = self._candidate(scan, ray_idx, memory)
            if c is not None:
                cands.append((ray_idx, c[0], c[1], c[2]))
            elif len(ray_idx) >= cfg.min_points:
                rejected.append(ray_idx)
        live = [tr for tr in self.tracks if t - tr.t[-1] <= (cfg.moving_coast if tr.moving else cfg.max_coast) + 1e-9]
        used_t: set[int] = set()
        used_c: set[int] = set()
        matched = self._associate(live, cands, t, used_t, used_c)
        # tracks without a candidate (moving ones, or ones with a motion to predict): follow them into the
        # clusters rejected as static
        followed: list[tuple[Track, np.ndarray, np.ndarray]] = []
        if rejected:
            free = np.concatenate(rejected)
            for a, tr in enumerate(live):
                if a in used_t or not (tr.moving or len(tr.t) >= 2) or free.size < cfg.min_points:
                    continue
                f = self._follow(scan, tr, t, free)
                if f is not None:
                    followed.append((tr, f[0], f[1]))
                    used_t.add(a)
                    free = free[~np.isin(free, f[1])]
        if followed:
            # Explaining away: what a followed track leaves of a rejected cluster may be another mover (one
            # emerging beside a mover, merged with it into one cluster too wide for either).
            claimed = _claimed(scan, [f[2] for f in followed])
            first = len(cands)
            for ray_idx in rejected:
                rest = ~claimed[ray_idx]
                if rest.all() or np.count_nonzero(rest) < cfg.min_points:
                    continue
                for piece in _runs(ray_idx, rest):
                    if len(piece) >= cfg.min_points:
                        c = self._candidate(scan, piece, memory)
                        if c is not None:
                            cands.append((piece, c[0], c[1], c[2]))
            if len(cands) > first:
                matched += self._associate(live, cands, t, used_t, used_c, first)
        # Blobs: the runs of rejected clusters that no track claimed and no candidate took, where the map
        # saw free space a moment ago (movers overlapping each other: no circle fits, too wide for one).
        taken = _claimed(scan, [f[2] for f in followed] + [c[0] for c in cands])
        blobs = len(cands)
        for ray_idx in rejected:
            if len(ray_idx) < 2 * cfg.min_points:
                continue
            rest = ~taken[ray_idx]
            if np.count_nonzero(rest) < 2 * cfg.min_points:
                continue
            for piece in _runs(ray_idx, rest):
                b = self._blob(scan, piece, memory)
                if b is not None:
                    cands.append((piece, b[0], b[1], False))
        if len(cands) > blobs:
            # A moving track of one mover is not continued by a blob's centroid: it would take the blob's
            # motion (two movers crossing: their mean, near none) for the mover's, and lose its standing as a
            # mover; unseen, it is extrapolated (moving_coast) and the blob gets a track of its own.
            circles = {a for a, tr in enumerate(live) if tr.moving and not tr.blob}
            pairs = self._associate(live, cands, t, used_t | circles, used_c, blobs)
            for tr, _ in pairs:
                tr.blob = True
            matched += pairs
        for b in range(len(cands)):
            if b not in used_c:
                tr = Track(id=self._next_id, blob=b >= blobs)
                self._next_id += 1
                live.append(tr)
                matched.append((tr, b))
        for tr, b in matched:
            ray_idx, centre, r, cut_off = cands[b]
            blob = b >= blobs
            tr.radii.append(min(max(r, cfg.r_min), 0.5 * cfg.blob_max_extent if blob else cfg.r_max))
            tr.radii = tr.radii[-20:]
            pts = scan.points[ray_idx]
            self._add(tr, t, centre if blob else refine_centre(pts, centre, tr.radius), ray_idx, scan, memory, cut_off)
        for tr, centre, ray_idx in followed:
            self._add(tr, t, centre, ray_idx, scan, memory)
        self.tracks = live
        out, moving_idx = [], []
        for tr in live:
            if tr.moving and tr.t[-1] == t:
                out.append(MovingObstacle(position=tr.position, velocity=tr.velocity, radius=tr.radius, t=t))
                moving_idx.append(tr.indices)
            elif tr.moving:  # unseen this scan (merged with another object, dropped rays): where it should be now
                p = tr.predict(t)
                out.append(MovingObstacle(position=(float(p[0]), float(p[1])), velocity=tr.velocity, radius=tr.radius, t=t))
        self.moving_indices = np.concatenate(moving_idx) if moving_idx else np.zeros(0, dtype=np.int64)
        return out

    def _associate(self, live: list[Track], cands: list, t: float, used_t: set[int], used_c: set[int],
                   first: int = 0) -> list[tuple[Track, int]]:
        """Gated nearest neighbour, best pairs first, between the tracks not in ``used_t`` and the candidates
        from ``first`` on not in ``used_c`` (both updated): the (track, candidate index) pairs. A moving
        track is gated on the stretch of its line it could have reached either way since it was last seen
        (one scan later that is its predicted point, ± a few centimetres): a mover that reversed, or
        stopped, while hidden or merged keeps its track, and with it its standing as a mover."""
        if len(cands) <= first:
            return []
        centres = np.array([c[1] for c in cands[first:]])
        pairs = []
        for a, tr in enumerate(live):
            if a in used_t:
                continue
            ahead = tr.predict(t)
            if tr.moving:
                dist = point_segment_distance(centres, tr.predict(2.0 * tr.t[-1] - t), ahead)
            else:
                dist = np.hypot(*(centres - ahead).T)
            for b in range(first, len(cands)):
                d = float(dist[b - first])
                if d <= self.config.gate and b not in used_c:
                    pairs.append((d, a, b))
        pairs.sort()
        matched = []
        for _, a, b in pairs:
            if a in used_t or b in used_c:
                continue
            used_t.add(a)
            used_c.add(b)
            matched.append((live[a], b))
        return matched

    def _add(self, tr: Track, t: float, centre: np.ndarray, ray_idx: np.ndarray, scan, memory=None, cut_off: bool = False) -> None:
        """One more time-stamped centre (fitted with the track's radius; and this scan's rays) for the track; refit its motion.

        While the track is young (not moving, fewer centres than it takes to confirm it), its hits are
        also tested against the scan a window earlier: when ``blob_fraction`` of them stand where that
        scan's rays ran on beyond them, on no long-established static cell, something moved in there (a
        static surface never stands in space seen free), and the track may be confirmed sooner (_fit)."""
        cfg = self.config
        expected = tr.predict(t) if tr.t else None  # where its motion said it would be
        tr.t.append(t)
        tr.xy.append((float(centre[0]), float(centre[1])))
        origin = scan.origin
        dx, dy = float(centre[0]) - float(origin[0]), float(centre[1]) - float(origin[1])
        d = math.hypot(dx, dy) or 1.0
        tr.sight.append((dx / d, dy / d, tr.radius))
        tr.cut_off.append(cut_off)
        while tr.t[0] < t - cfg.window - 1e-9:
            tr.t.pop(0)
            tr.xy.pop(0)
            tr.sight.pop(0)
            tr.cut_off.pop(0)
        tr.indices = ray_idx
        if not (tr.moving or tr.moved_in or tr.blob) and len(tr.t) < cfg.min_obs + cfg.confirm:
            tr.moved_in = self._moved_in(scan.points[ray_idx], t, memory)
        self._fit(tr, expected)

    def _fit(self, tr: Track, expected: np.ndarray | None = None) -> None:
        """The track's motion from its centres, each moved along its line of sight to the track's current
        radius: the far side of a circle is not seen, so a centre lies (seen surface + radius) away, and a
        radius estimate that settles over the first scans would otherwise look like motion toward or away
        from the sensor."""
        cfg = self.config
        ts = np.asarray(tr.t)
        sight = np.asarray(tr.sight)
        xy = np.asarray(tr.xy) + (tr.radius - sight[:, 2:3]) * sight[:, :2]
        if len(ts) < 3 and tr.moving and any(tr.velocity) and expected is not None and math.dist(xy[-1], expected) <= cfg.follow_gate:
            # seen again after coasting, with one or two centres left in the window, where its motion said it
            # would be: they fix where it is, not how it moves (two centres 0.1 s apart give its speed ± 0.3 m/s
            # with 2 cm of noise); it keeps its motion until the window holds three. Seen elsewhere (it turned
            # out of sight), its old motion is wrong, and the centres say what they can (one: none; the
            # motion is then not kept on the next).
            tr.position, tr.fit_rms = (float(xy[-1, 0]), float(xy[-1, 1])), math.inf
            return
        if len(ts) < 2:
            tr.position, tr.velocity, tr.fit_rms = (float(xy[-1, 0]), float(xy[-1, 1])), (0.0, 0.0), math.inf
            return
        v, pos, resid = _constant_velocity_fit(ts, xy)
        used = ts
        k = _turn_split(ts, xy, cfg.turn_residual / 4) if len(ts) >= 6 else None
        if k is not None:
            # The mover turned (a corner of its path, a reversal): the whole window would average the
            # old heading in for a second more. The centres since the turn say where it goes now.
            v, pos, resid = _constant_velocity_fit(ts[k:], xy[k:])
            used = ts[k:]
        tr.fit_rms = float(np.sqrt(np.mean(np.sum(resid**2, axis=1))))
        tr.position = (float(pos[0]), float(pos[1]))
        tr.velocity = (float(v[0]), float(v[1]))
        speed = float(np.hypot(*v))
        # enough centres to judge the speed: min_obs over min_span, or early_obs for a young track with hits
        # where something moved in (it is not static: only its speed is in question)
        enough = len(ts) >= cfg.min_obs and ts[-1] - ts[0] >= cfg.min_span - 1e-9
        if enough and not (tr.moving or tr.moved_in) and len(ts) - sum(tr.cut_off) < cfg.min_obs:
            # seen mostly cut off by something nearer that is not structure (a mover passing in front): the
            # visible part, hence the fitted centre, slides with the cut (a box face behind a mover), and a
            # new track is not confirmed from such views; one whose hits moved in is (a mover behind a mover)
            enough = False
        early = not enough and tr.moved_in and not tr.moving and len(ts) >= cfg.early_obs
        trusted = (enough or early) and tr.fit_rms <= cfg.max_fit_rms
        # the slope's standard error from the residuals (2-D RMS, n − 2 degrees of freedom)
        dt = used - used.mean()
        se = tr.fit_rms * math.sqrt(len(used) / max(len(used) - 2, 1) / max(float(dt @ dt), 1e-12))
        if trusted and cfg.min_significance > 0:
            trusted = speed >= cfg.min_significance * se
        if (not tr.moving and len(ts) >= cfg.fast_obs and len(ts) - sum(tr.cut_off) >= cfg.fast_obs
                and speed >= cfg.fast_speed and tr.fit_rms <= cfg.max_fit_rms
                and (cfg.min_significance <= 0 or speed >= cfg.fast_significance * se)):
            tr.moving = True  # fast and clear: no need to watch it longer
            tr.above, tr.below = max(tr.above, 1), 0
            return
        if trusted and speed >= cfg.speed_threshold:
            tr.above += 1
            tr.below = 0
        else:
            tr.above = 0
            # too few centres say nothing against motion (a moving track seen again after coasting has
            # lost the older ones from its window): only a judged fit counts down
            if enough:
                tr.below += 1 if (not trusted or speed < 0.5 * cfg.speed_threshold) else 0
        if tr.above >= (cfg.early_confirm if tr.moved_in else cfg.confirm):
            tr.moving = True
        elif tr.moving and tr.below >= cfg.confirm:
            tr.moving = False


#: A turn is taken when two lines fit the centres this much better than one (an F-ratio of the
#: residuals, 2 more parameters) and the gain stands above the noise floor: by chance, over every split
#: of a static object's jittering centres, a ratio of 30 is rare (F(2, 6) exceeds 27 one time in 1000).
TURN_F = 30.0


def _turn_split(ts: np.ndarray, xy: np.ndarray, floor: float) -> int | None:
    """Where the newest straight run of centres begins when the mover turned, else None: the split (3
    centres or more on each side) whose two constant-velocity fits leave the least squared residual,
    taken when it beats one line by TURN_F in the F-ratio and by ``floor``² per centre at least (so the
    jitter of an exact fit is no turn). A reversal is seen 0.2-0.3 s after it happens, not a window later."""
    def sse(k0: int, k1: int) -> float:
        return float(np.sum(_constant_velocity_fit(ts[k0:k1], xy[k0:k1])[2] ** 2))

    n = len(ts)
    one = sse(0, n)
    if one < n * floor**2:  # no split can gain more than one line leaves (a straight run, a static object)
        return None
    k = min(range(3, n - 2), key=lambda k: sse(0, k) + sse(k, n))
    two = sse(0, k) + sse(k, n)
    gain = one - two  # 2n coordinates; one line has 4 parameters, two lines 8
    if gain < n * floor**2 or gain / 4.0 <= TURN_F * two / (2 * n - 8):
        return None
    return k


def _ends_apart(pts: np.ndarray) -> float:
    """The distance between a cluster's first and last hits: at most twice the largest distance of a hit from
    the hits' mean (the triangle inequality), so a cluster whose ends lie farther apart than an extent is
    wider than it, with no pass over its points."""
    (ax, ay), (bx, by) = pts[0].tolist(), pts[-1].tolist()
    return math.hypot(ax - bx, ay - by)


def _claimed(scan, indices: list[np.ndarray]) -> np.ndarray:
    """Per ray of the scan: is it among ``indices`` (the rays followed tracks or candidates took)?"""
    mask = np.zeros(len(scan.ranges), dtype=bool)
    for idx in indices:
        mask[idx] = True
    return mask


def _runs(ray_idx: np.ndarray, keep: np.ndarray) -> list[np.ndarray]:
    """The runs of consecutive rays of a cluster (in the sweep's order) where ``keep`` holds."""
    if keep.all():
        return [ray_idx]
    cuts = np.flatnonzero(np.diff(keep.view(np.int8))) + 1
    return [piece for piece, kept in zip(np.split(ray_idx, cuts), np.split(keep, cuts)) if kept[0]]


def _constant_velocity_fit(ts: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least squares p(t) = p0 + v·(t − t̄): the velocity, the position at the newest time, the residuals."""
    tm = ts.sum() / len(ts)  # the means, as numpy's mean computes them, without its overhead
    dt = ts - tm
    den = float(dt @ dt)
    p0 = xy.sum(axis=0) / len(xy)
    v = (dt @ (xy - p0)) / den if den > 0 else np.zeros(2)
    resid = xy - (p0 + dt[:, None] * v)
    return v, p0 + v * (ts[-1] - tm), resid
