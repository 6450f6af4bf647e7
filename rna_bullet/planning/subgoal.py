"""The local sub-goal (paper Section 3.1): the visual domain, its ring, and the two mapping rules.

* ``rna-paper`` [paper/spec]: walk the line from the robot toward g_end; the
  sub-goal is the first cell outside VD. Off the field it moves to the nearest
  in-field ring cell; occupied or unreachable inside VD, it moves to the ring
  cell nearest in angle that works, alternating sides.
* ``rna`` [beyond]: every ring cell c is scored d_VD(P_R, c) + h(c), with h the
  shortest distance from c to g_end on the memory grid (unknown taken as free)
  and d_VD the length of the shortest path to c inside VD; the best-scored
  reachable ring cell wins. :class:`DistanceField` keeps h and repairs it
  incrementally where the map changed. The project's spec scores octile(P_R, c) +
  h(c); octile is only a lower bound of d_VD when obstacles stand in VD, and
  with it the choice can flip between two cells from one step to the next (a
  warehouse aisle with the way out behind the robot did exactly that). With
  d_VD the score is the length of a real path to the goal, so the robot
  follows the shortest path of its memory map, as D* Lite does. For the same
  reason a goal inside VD is the target only when no way out of VD and round
  is shorter than the way to it inside VD.

The ring is the set of cells just outside VD (Chebyshev r + 1 for the square
VD; for the circle, the cells outside VD that touch it). Every path leaving VD
enters the ring, so a ring cell is reachable inside VD exactly when it is
adjacent, by an admissible move, to a VD cell of the robot's component; without
corner cutting, 8-connected components equal 4-connected ones, so the robot's
4-connected component (:func:`~rna_bullet.grid.component`) answers it for all ring
cells at once.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import dijkstra

from ..grid import BLOCK_3X3, SQRT2, Cell, component, inflate, move_graph, moves

INF = math.inf


# ----------------------------------------------------------------------------- the visual domain


@dataclass(frozen=True)
class LocalView:
    """The window of the field around the robot that one decision looks at (VD plus its ring)."""

    origin: Cell  # the field cell of window index (0, 0)
    vd: np.ndarray  # bool, the VD cells of the window
    blocked: np.ndarray  # bool, the static obstacles of the window (after inflation)
    robot: Cell  # field coordinates
    ring: np.ndarray  # (M, 2) in-field ring cells, field coordinates, sorted by angle around the robot

    def local(self, cell: Cell) -> Cell:
        return (cell[0] - self.origin[0], cell[1] - self.origin[1])

    def field(self, cell: Cell) -> Cell:
        return (cell[0] + self.origin[0], cell[1] + self.origin[1])

    def in_window(self, cell: Cell) -> bool:
        i, j = self.local(cell)
        return 0 <= i < self.vd.shape[0] and 0 <= j < self.vd.shape[1]

    def in_vd(self, cell: Cell) -> bool:
        return self.in_window(cell) and bool(self.vd[self.local(cell)])


def in_vd(cell: Cell, robot: Cell, r: int, vd_shape: str) -> bool:
    """Definition 4: the cell lies within range r of the robot (square: Chebyshev, circle: Euclidean)."""
    di, dj = cell[0] - robot[0], cell[1] - robot[1]
    if vd_shape == "square":
        return max(abs(di), abs(dj)) <= r
    return di * di + dj * dj <= r * r


def window(shape: tuple[int, int], robot: Cell, r: int) -> tuple[Cell, Cell]:
    """The in-field box of cells within Chebyshev r + 1 of the robot: (lower corner, upper corner exclusive)."""
    lo = (max(robot[0] - r - 1, 0), max(robot[1] - r - 1, 0))
    hi = (min(robot[0] + r + 2, shape[0]), min(robot[1] + r + 2, shape[1]))
    return lo, hi


def vd_mask(origin: Cell, size: tuple[int, int], robot: Cell, r: int, vd_shape: str) -> np.ndarray:
    """The VD cells of a window (bool array of ``size``)."""
    di = np.arange(size[0])[:, None] + origin[0] - robot[0]
    dj = np.arange(size[1])[None, :] + origin[1] - robot[1]
    if vd_shape == "square":
        return (np.abs(di) <= r) & (np.abs(dj) <= r)
    if vd_shape == "circle":
        return di * di + dj * dj <= r * r
    raise ValueError(f"vd_shape must be 'square' or 'circle', got {vd_shape!r}")


def ring_offsets(r: int, vd_shape: str) -> np.ndarray:
    """Offsets of the ring (cells outside VD touching it), sorted by angle from the +x axis."""
    rng = np.arange(-r - 1, r + 2)
    di, dj = np.meshgrid(rng, rng, indexing="ij")
    inside = vd_mask((-r - 1, -r - 1), di.shape, (0, 0), r, vd_shape)
    grown = inflate(inside, BLOCK_3X3)
    keep = grown & ~inside
    out = np.stack([di[keep], dj[keep]], axis=1)
    return out[np.argsort(np.arctan2(out[:, 1], out[:, 0]), kind="stable")]


def local_view(blocked_window: np.ndarray, origin: Cell, shape: tuple[int, int], robot: Cell, r: int,
               vd_shape: str) -> LocalView:
    """Assemble the :class:`LocalView` from the window's blocked cells (see :func:`window`)."""
    vd = vd_mask(origin, blocked_window.shape, robot, r, vd_shape)
    ring = ring_offsets(r, vd_shape) + np.asarray(robot)
    inside = (ring[:, 0] >= 0) & (ring[:, 0] < shape[0]) & (ring[:, 1] >= 0) & (ring[:, 1] < shape[1])
    return LocalView(origin=origin, vd=vd, blocked=blocked_window, robot=robot, ring=ring[inside])


# ----------------------------------------------------------------------------- reachability inside VD


def reachable(view: LocalView, blocked: np.ndarray, neighbourhood: int) -> tuple[np.ndarray, bool]:
    """Which ring cells a path inside VD reaches from the robot (bool per ring cell), and a label map.

    Returns (ring_ok, connected) where ``connected`` is the bool window mask of the
    VD cells connected to the robot. ``blocked`` is the window's blocked mask
    (the static one, or with temporary obstacles added).
    """
    free_vd = view.vd & ~blocked
    robot = view.local(view.robot)
    if not free_vd[robot]:
        return np.zeros(len(view.ring), dtype=bool), np.zeros_like(free_vd)
    connected = component(free_vd, robot)  # 4-connectivity: equal to 8 without corner cutting
    nx, ny = blocked.shape
    ring = view.ring - np.asarray(view.origin)
    ok = np.zeros(len(ring), dtype=bool)
    ri, rj = ring[:, 0], ring[:, 1]
    free_ring = ~blocked[ri, rj]

    def at(a: np.ndarray, i: np.ndarray, j: np.ndarray, fill: bool) -> np.ndarray:
        inside = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
        out = np.full(i.shape, fill)
        out[inside] = a[i[inside], j[inside]]
        return out

    for di, dj in moves(neighbourhood):
        step = at(connected, ri + di, rj + dj, False)
        if di and dj:  # no corner cutting (field edges count as blocked, as in grid.move_allowed)
            step &= ~at(blocked, ri + di, rj, True) & ~at(blocked, ri, rj + dj, True)
        ok |= step
    return ok & free_ring, connected


# ----------------------------------------------------------------------------- the two rules


@dataclass(frozen=True)
class Subgoal:
    """The local target of one decision (3.1) and how it was found."""

    cell: Cell | None  # None: no ring cell works and the goal is not reachable inside VD
    rule: str  # "goal" | "line" | "field-edge" | "angle" | "memory" | "none"
    raw: Cell | None = None  # the paper's line cell before any correction (for recordings)


def line_cell(robot: Cell, goal: Cell, r: int, vd_shape: str) -> Cell:
    """The first cell outside VD on the straight line from the robot's centre toward the goal (3.1)."""
    dx, dy = goal[0] - robot[0], goal[1] - robot[1]
    norm = math.hypot(dx, dy)
    if norm == 0.0:
        return robot
    ux, uy = dx / norm, dy / norm
    s = 0.0
    while True:  # march along the line in quarter cells: cells are unit squares centred on integers
        s += 0.25
        c = (robot[0] + math.floor(ux * s + 0.5), robot[1] + math.floor(uy * s + 0.5))
        if not in_vd(c, robot, r, vd_shape):
            return c


def _angle_order(ring: np.ndarray, robot: Cell, toward: tuple[float, float]) -> np.ndarray:
    """Ring indices by angular distance from the direction ``toward``, the two sides alternating."""
    a = np.arctan2(ring[:, 1] - robot[1], ring[:, 0] - robot[0])
    diff = (a - math.atan2(toward[1], toward[0]) + math.pi) % (2 * math.pi) - math.pi
    return np.lexsort((diff < 0, np.round(np.abs(diff), 9)))


def paper_subgoal(view: LocalView, goal: Cell, r: int, vd_shape: str, blocked: np.ndarray,
                  neighbourhood: int) -> Subgoal:
    """The paper's mapping of g_end (3.1): the goal if in VD, else the line cell, corrected when it fails."""
    ring_ok, connected = reachable(view, blocked, neighbourhood)
    if view.in_vd(goal) and connected[view.local(goal)]:
        return Subgoal(goal, "goal", goal)
    raw = line_cell(view.robot, goal, r, vd_shape)
    if len(view.ring) == 0:
        return Subgoal(None, "none", raw)
    ring = view.ring
    rule = "line"
    hit = np.flatnonzero((ring[:, 0] == raw[0]) & (ring[:, 1] == raw[1]))
    if len(hit):
        k = int(hit[0])
    else:  # off the field (or the goal lies in VD but cannot be reached inside it)
        k = int(np.argmin(np.hypot(ring[:, 0] - raw[0], ring[:, 1] - raw[1])))
        rule = "field-edge"
    if ring_ok[k]:
        return Subgoal((int(ring[k, 0]), int(ring[k, 1])), rule, raw)
    for c in _angle_order(ring, view.robot, (ring[k, 0] - view.robot[0], ring[k, 1] - view.robot[1])):
        if ring_ok[c]:
            return Subgoal((int(ring[c, 0]), int(ring[c, 1])), "angle", raw)
    return Subgoal(None, "none", raw)


def vd_distances(view: LocalView, blocked: np.ndarray, neighbourhood: int) -> np.ndarray:
    """d_VD: the length of the shortest path from the robot to every cell of the window that stays
    inside VD until its last step (so ring cells get their distance too; inf where none)."""
    nx, ny = blocked.shape
    inside = view.vd & ~blocked
    enter = inside.copy()
    ring_local = view.ring - np.asarray(view.origin)
    enter[ring_local[:, 0], ring_local[:, 1]] |= ~blocked[ring_local[:, 0], ring_local[:, 1]]
    graph = move_graph(blocked, neighbourhood, source=inside, target=enter)
    robot = view.local(view.robot)
    return dijkstra(graph, indices=robot[0] * ny + robot[1]).reshape(nx, ny)


def memory_subgoal(view: LocalView, goal: Cell, h: DistanceField, blocked: np.ndarray,
                   neighbourhood: int) -> Subgoal:
    """The memory rule (3.1 [beyond]): the reachable ring cell of least d_VD(P_R, c) + h(c)."""
    ring_ok, connected = reachable(view, blocked, neighbourhood)
    goal_seen = view.in_vd(goal) and connected[view.local(goal)]
    if not ring_ok.any():
        return Subgoal(goal, "goal", goal) if goal_seen else Subgoal(None, "none")
    ring = view.ring[ring_ok]
    d_vd = vd_distances(view, blocked, neighbourhood)
    local = ring - np.asarray(view.origin)
    score = h.values(ring) + d_vd[local[:, 0], local[:, 1]]
    # The goal in VD is the target unless a way out of VD and round is shorter (a shelf between).
    if goal_seen and not (score.min() < d_vd[view.local(goal)] - 1e-9):
        return Subgoal(goal, "goal", goal)
    if not np.isfinite(score).any():
        return Subgoal(None, "none")
    order = _angle_order(ring, view.robot, (goal[0] - view.robot[0], goal[1] - view.robot[1]))
    best = order[np.argmin(np.round(score[order], 9))]  # ties go to the cell nearest the goal's direction
    return Subgoal((int(ring[best, 0]), int(ring[best, 1])), "memory")


# ----------------------------------------------------------------------------- h, kept incrementally


class DistanceField:
    """h: the shortest distance from every cell to the goal on a blocked grid, repaired where it changed.

    The field lives on the grid padded with one ring of blocked cells (no bounds
    checks in the hot loops). Each cell keeps its distance and its parent (the
    next cell toward the goal). :meth:`update` repairs after cells change:

    1. raise: cells whose parent move disappeared (parent or a corner side
       became blocked) look, in the order of their old distance, for another
       neighbour giving the same distance; only those that find none lose their
       value, and their children are examined in turn. Grid distances have many
       ties, so this stops almost at once unless distances truly grow;
    2. lower: the cells that lost their value, and the cells around freed ones,
       take the best value their neighbours offer, and a Dijkstra propagation
       from them settles every decrease.

    Work is proportional to the cells whose distance changes (plus neighbours),
    not to the size of the field. An initially empty map starts from the octile
    field; a large batch of changes is rebuilt with one C-level Dijkstra.
    """

    REBUILD_FRACTION = 0.02  # a batch changing more cells than this share of the field is rebuilt

    def __init__(self, blocked: np.ndarray, goal: Cell, neighbourhood: int = 8) -> None:
        blocked = np.asarray(blocked, dtype=bool)
        self.shape = blocked.shape
        self.goal = (int(goal[0]), int(goal[1]))
        self.neighbourhood = neighbourhood
        nx, ny = self.shape
        self._w = w = ny + 2
        # (flat offset, cost, side offsets or None) for every move of the neighbourhood
        self._moves = [(di * w + dj, SQRT2 if di and dj else 1.0, (di * w, dj) if di and dj else None)
                       for di, dj in moves(neighbourhood)]
        self._g = (self.goal[0] + 1) * w + self.goal[1] + 1
        padded = np.ones((nx + 2, ny + 2), dtype=bool)
        padded[1:-1, 1:-1] = False
        self._blk = bytearray(padded.astype(np.uint8).ravel().tobytes())
        self._dist, self._parent = self._free_field()
        self.update(blocked)

    # -- the field of an empty map: octile distances, parents one step toward the goal
    def _free_field(self) -> tuple[list[float], list[int]]:
        nx, ny = self.shape
        i = np.arange(nx)[:, None] - self.goal[0]
        j = np.arange(ny)[None, :] - self.goal[1]
        dx, dy = np.abs(i), np.abs(j)
        dist = np.full((nx + 2, ny + 2), INF)
        parent = np.full((nx + 2, ny + 2), -1, dtype=np.int64)
        if self.neighbourhood == 8:
            dist[1:-1, 1:-1] = np.maximum(dx, dy) + (SQRT2 - 1.0) * np.minimum(dx, dy)
            si, sj = -np.sign(i), -np.sign(j)
        else:
            dist[1:-1, 1:-1] = dx + dy
            si = -np.sign(i) * np.ones_like(j)
            sj = np.where(si == 0, -np.sign(j), 0) * np.ones_like(i)
        flat = (np.arange(nx)[:, None] + 1) * self._w + np.arange(ny)[None, :] + 1
        parent[1:-1, 1:-1] = flat + si * self._w + sj
        parent[self.goal[0] + 1, self.goal[1] + 1] = -1
        return dist.ravel().tolist(), parent.ravel().tolist()

    def _rebuild(self, blocked: np.ndarray) -> None:
        """From scratch, with scipy's Dijkstra from the goal (used for big batches of changes)."""
        nx, ny = self.shape
        graph = move_graph(blocked, self.neighbourhood)
        dist = np.full((nx + 2, ny + 2), INF)
        parent = np.full((nx + 2, ny + 2), -1, dtype=np.int64)
        if not blocked[self.goal]:
            d, pred = dijkstra(graph, indices=self.goal[0] * ny + self.goal[1], return_predecessors=True)
            dist[1:-1, 1:-1] = d.reshape(nx, ny)
            pi, pj = np.divmod(pred.reshape(nx, ny), ny)
            parent[1:-1, 1:-1] = np.where(pred.reshape(nx, ny) >= 0, (pi + 1) * self._w + pj + 1, -1)
        self._dist, self._parent = dist.ravel().tolist(), parent.ravel().tolist()

    def _allowed(self, u: int, k: int) -> bool:
        """The flat-index form of :func:`rna_bullet.grid.move_allowed` on the padded grid."""
        off, _, sides = self._moves[k]
        blk = self._blk
        if blk[u] or blk[u + off]:
            return False
        return sides is None or not (blk[u + sides[0]] or blk[u + sides[1]])

    def update(self, blocked: np.ndarray, cells: np.ndarray | None = None) -> int:
        """Bring h up to date with ``blocked``; ``cells`` ((N, 2)) limits where to look for changes.

        Returns the number of cells whose blocked state changed.
        """
        blocked = np.asarray(blocked, dtype=bool)
        nx, ny = self.shape
        w = self._w
        current = np.frombuffer(self._blk, dtype=np.uint8).reshape(nx + 2, ny + 2)[1:-1, 1:-1]
        if cells is None:
            ci, cj = np.nonzero(current.astype(bool) != blocked)
        else:
            cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
            diff = current[cells[:, 0], cells[:, 1]].astype(bool) != blocked[cells[:, 0], cells[:, 1]]
            ci, cj = cells[diff, 0], cells[diff, 1]
        if len(ci) == 0:
            return 0
        if len(ci) > self.REBUILD_FRACTION * nx * ny:
            current[...] = blocked
            self._rebuild(blocked)
            return len(ci)
        flat = ((ci + 1) * w + cj + 1).tolist()
        now_blocked = blocked[ci, cj].tolist()
        blk, dist, parent = self._blk, self._dist, self._parent
        for c, b in zip(flat, now_blocked):
            blk[c] = 1 if b else 0
        offsets = [m[0] for m in self._moves]
        around = [di * w + dj for di in (-1, 0, 1) for dj in (-1, 0, 1)]

        # 1. raise: cells whose parent move is gone, in the order of their old distance.
        raise_q: list[tuple[float, int]] = []
        for c in flat:
            for a in around:
                v = c + a
                p = parent[v]
                if dist[v] < INF and (blk[v] or (p >= 0 and not self._move_to(v, p))):
                    raise_q.append((dist[v], v))
        heapq.heapify(raise_q)
        lost: list[int] = []
        lost_set: set[int] = set()
        while raise_q:
            old, v = heapq.heappop(raise_q)
            if v in lost_set or dist[v] != old:
                continue
            if not blk[v]:
                alt = self._support(v, old)
                if alt >= 0:  # another neighbour gives the same distance: nothing changes further
                    parent[v] = alt
                    continue
            dist[v] = INF
            parent[v] = -1
            lost.append(v)
            lost_set.add(v)
            for off in offsets:
                u = v + off
                if parent[u] == v:
                    heapq.heappush(raise_q, (dist[u], u))

        # 2. lower: seed the lost cells and the cells around freed ones, then propagate.
        seeds = set(lost)
        for c, b in zip(flat, now_blocked):
            if not b:
                seeds.update(c + a for a in around)
        heap: list[tuple[float, int]] = []
        for v in seeds:
            if blk[v]:
                continue
            if v == self._g:
                best, via = 0.0, -1
            else:
                best, via = dist[v], parent[v]
                for k, (off, cost, _) in enumerate(self._moves):
                    u = v + off
                    if dist[u] + cost < best and self._allowed(v, k):
                        best, via = dist[u] + cost, u
            if best < dist[v]:
                dist[v], parent[v] = best, via
                heap.append((best, v))
        heapq.heapify(heap)
        moves_ = list(enumerate(self._moves))
        while heap:
            d, u = heapq.heappop(heap)
            if d > dist[u]:
                continue
            for k, (off, cost, _) in moves_:
                v = u + off
                nd = d + cost
                if nd < dist[v] and self._allowed(u, k):
                    dist[v], parent[v] = nd, u
                    heapq.heappush(heap, (nd, v))
        return len(flat)

    def _move_to(self, v: int, p: int) -> bool:
        for k, (off, _, _) in enumerate(self._moves):
            if v + off == p:
                return self._allowed(v, k)
        return False

    def _support(self, v: int, old: float) -> int:
        """A neighbour giving v its old distance through an allowed move, or -1 (for the raise phase)."""
        dist = self._dist
        for k, (off, cost, _) in enumerate(self._moves):
            u = v + off
            du = dist[u]
            if du < old and du + cost <= old + 1e-9 and self._allowed(v, k):
                return u
        return -1

    def __getitem__(self, cell: Cell) -> float:
        return self._dist[(cell[0] + 1) * self._w + cell[1] + 1]

    def values(self, cells: np.ndarray) -> np.ndarray:
        """h at an (N, 2) array of cells."""
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        dist = self._dist
        w = self._w
        return np.array([dist[(i + 1) * w + j + 1] for i, j in cells.tolist()], dtype=float)

    def as_array(self) -> np.ndarray:
        nx, ny = self.shape
        return np.array(self._dist, dtype=float).reshape(nx + 2, ny + 2)[1:-1, 1:-1].copy()
