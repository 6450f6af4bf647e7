"""The `dstar-lite` baseline: D* Lite with the free-space assumption.

S. Koenig and M. Likhachev, "D* Lite", AAAI 2002 — the optimized version
(their Figure 4). The search runs backwards, from the goal to the robot, so
that g(s) is the distance from s to the goal and the robot can move without
invalidating it; when the map changes only the changed cells' edges are
updated and the key modifier k_m absorbs the robot's motion.

The graph is the δ-grid of :mod:`rna_bullet.grid`: unknown cells count as
free (the free-space assumption), known-occupied cells are dilated by the
robot's footprint (:func:`rna_bullet.grid.inflation_offsets`), moves are 4- or
8-connected with unit / √2 costs and no corner cutting. The robot's own cell is
never blocked: it stands there, so the map that says otherwise is wrong about
that cell (a mover's trace, or the inflation of a wall it is close to).

Implementation notes: cells are flat indices into a grid padded by one
permanently blocked border, so a neighbour is ``u + offset`` with no bounds
check; g and rhs are Python lists (scalar access is several times faster than
numpy item access) exposed as numpy arrays by :meth:`DStarLite.g_grid`; the
priority queue is a ``heapq`` with lazy deletion.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Sequence

import numpy as np

from ..grid import SQRT2, Cell, GridSpec, field_edge, inflate_except_goal, inflation_offsets, moves
from .avoidance import Commitment, avoid
from .base import OCCUPIED, Decision, MovingObstacle, PlannerConfig
from .msac import msac_in_vd
from .subgoal import in_vd, vd_mask, window

INF = math.inf

#: Lengths inside the searches are exact integers (held in floats, exact below 2**53): a straight
#: move costs UNIT and a diagonal one DIAG = round(√2·UNIT). D* Lite's termination test compares
#: keys that are equal in exact arithmetic (k1 ties broken by k2); with float √2 sums, two equal
#: lengths summed in different orders differ in the last bit and the search stops one vertex
#: early. With integers equal lengths are equal, and for paths of up to ~10⁴ moves the rounding
#: of DIAG (≤ 0.5 per diagonal) stays far below the smallest gap between two distinct lengths
#: a + b√2, so the optimum is the same path as with the true √2.
UNIT = float(2**32)
DIAG = float(round(SQRT2 * 2**32))
DIAG_MINUS_UNIT = DIAG - UNIT


class FlatGrid:
    """A bool grid flattened with a one-cell blocked border: cell (i, j) ↔ (i + 1)·W + (j + 1)."""

    def __init__(self, shape: tuple[int, int], neighbourhood: int):
        self.shape = (int(shape[0]), int(shape[1]))
        self.neighbourhood = neighbourhood
        nx, ny = self.shape
        self.W = ny + 2
        self.size = (nx + 2) * self.W
        self.blocked = bytearray(b"\x01") * self.size
        W = self.W
        # (offset, cost, corner offset a, corner offset b); a = b = 0 for a straight move.
        self.nbrs: list[tuple[int, float, int, int]] = []
        for di, dj in moves(neighbourhood):
            if di and dj:
                self.nbrs.append((di * W + dj, DIAG, di * W, dj))
            else:
                self.nbrs.append((di * W + dj, UNIT, 0, 0))

    def index(self, cell: Cell) -> int:
        return (cell[0] + 1) * self.W + (cell[1] + 1)

    def cell(self, idx: int) -> Cell:
        i, j = divmod(idx, self.W)
        return (i - 1, j - 1)

    def interior_indices(self, cells: np.ndarray) -> np.ndarray:
        """Flat indices of an (N, 2) array of cells."""
        return (cells[:, 0] + 1) * self.W + (cells[:, 1] + 1)

    def set_blocked(self, blocked: np.ndarray) -> None:
        nx, ny = self.shape
        pad = np.ones((nx + 2, ny + 2), dtype=np.uint8)
        pad[1:-1, 1:-1] = blocked
        self.blocked = bytearray(pad.tobytes())

    def heuristic(self, a: int, b: int) -> float:
        """Octile (8-connected) or Manhattan (4-connected) distance between two flat cells, in UNITs."""
        ai, aj = divmod(a, self.W)
        bi, bj = divmod(b, self.W)
        dx = abs(ai - bi)
        dy = abs(aj - bj)
        if self.neighbourhood == 4:
            return (dx + dy) * UNIT
        if dx < dy:
            dx, dy = dy, dx
        return dx * UNIT + dy * (DIAG - UNIT)


class DStarLite:
    """The incremental search core on a bool blocked grid (True = blocked).

    ``update(blocked, start)`` brings the search up to date with a new grid
    and robot cell and returns g(start); ``path(start)`` follows the shortest
    path. ``expanded`` counts vertex expansions since construction,
    ``last_expanded`` those of the last update.
    """

    def __init__(self, blocked: np.ndarray, start: Cell, goal: Cell, neighbourhood: int = 8):
        self.grid = FlatGrid(blocked.shape, neighbourhood)
        self.grid.set_blocked(blocked)
        self._blocked_np = np.array(blocked, dtype=bool, copy=True)
        n = self.grid.size
        self.g = [INF] * n
        self.rhs = [INF] * n
        self.queue: list[tuple[float, float, int]] = []
        self.in_queue: dict[int, tuple[float, float]] = {}
        self.km = 0.0
        self.goal_cell = tuple(goal)
        self.goal = self.grid.index(goal)
        self.start = self.grid.index(start)
        self.last = self.start
        self.expanded = 0
        self.last_expanded = 0
        self.rhs[self.goal] = 0.0
        self._push(self.goal)
        self.last_expanded = self._compute()
        self.last_changed = int(blocked.size)

    # ------------------------------------------------------------------ queue

    def _key(self, s: int) -> tuple[float, float]:
        m = self.g[s]
        r = self.rhs[s]
        m = min(m, r)
        return (m + self.grid.heuristic(self.start, s) + self.km, m)

    def _push(self, s: int) -> None:
        k = self._key(s)
        self.in_queue[s] = k
        heapq.heappush(self.queue, (k[0], k[1], s))

    def _update_vertex(self, s: int) -> None:
        if self.g[s] != self.rhs[s]:
            self._push(s)
        elif s in self.in_queue:
            del self.in_queue[s]

    def _top(self):
        """The top entry that is still current (lazy deletion), or None."""
        q = self.queue
        inq = self.in_queue
        while q:
            k1, k2, s = q[0]
            cur = inq.get(s)
            if cur is not None and cur[0] == k1 and cur[1] == k2:
                return q[0]
            heapq.heappop(q)
        return None

    # ------------------------------------------------------------------ search

    def _rhs_of(self, u: int) -> float:
        """min over successors s' of c(u, s') + g(s')."""
        blk = self.grid.blocked
        if blk[u]:
            return INF
        g = self.g
        best = INF
        for d, c, a, b in self.grid.nbrs:
            s = u + d
            if blk[s] or (a and (blk[u + a] or blk[u + b])):
                continue
            v = c + g[s]
            best = min(best, v)
        return best

    def _compute(self) -> int:
        """ComputeShortestPath of the optimized D* Lite; returns the number of expansions."""
        g, rhs, blk, nbrs = self.g, self.rhs, self.grid.blocked, self.grid.nbrs
        inq, q = self.in_queue, self.queue
        goal, start = self.goal, self.start
        heur = self.grid.heuristic
        push = heapq.heappush
        km = self.km
        W = self.grid.W
        si, sj = divmod(start, W)
        four = self.grid.neighbourhood == 4
        expansions = 0
        while True:
            top = self._top()
            if top is None:
                break
            k1, k2, u = top
            sm = min(rhs[start], g[start])
            ks = (sm + km, sm)
            if not ((k1, k2) < ks or rhs[start] > g[start]):
                break
            gu, ru = g[u], rhs[u]
            mu = min(ru, gu)
            knew = (mu + heur(start, u) + km, mu)
            if (k1, k2) < knew:
                inq[u] = knew
                heapq.heapreplace(q, (knew[0], knew[1], u))
                continue
            expansions += 1
            heapq.heappop(q)
            del inq[u]
            if gu > ru:
                # Overconsistent: settle u and relax its predecessors (the graph is symmetric).
                g[u] = ru
                if blk[u]:
                    continue
                for d, c, a, b in nbrs:
                    s = u + d
                    if blk[s] or (a and (blk[u + a] or blk[u + b])):
                        continue
                    v = c + ru
                    if v < rhs[s] and s != goal:
                        rhs[s] = v
                    if g[s] != rhs[s]:
                        gs, rs = g[s], rhs[s]
                        ms = min(rs, gs)
                        # heur(start, s), inlined: this is the innermost loop of the search.
                        dx, dy = divmod(s, W)
                        dx = dx - si if dx > si else si - dx
                        dy = dy - sj if dy > sj else sj - dy
                        if four:
                            h = (dx + dy) * UNIT
                        elif dx > dy:
                            h = dx * UNIT + dy * DIAG_MINUS_UNIT
                        else:
                            h = dy * UNIT + dx * DIAG_MINUS_UNIT
                        key = (ms + h + km, ms)
                        inq[s] = key
                        push(q, (key[0], key[1], s))
                    elif s in inq:
                        del inq[s]
            else:
                # Underconsistent: raise u and repair the predecessors that relied on it.
                g_old = gu
                g[u] = INF
                if not blk[u]:
                    for d, c, a, b in nbrs:
                        s = u + d
                        if blk[s] or (a and (blk[u + a] or blk[u + b])):
                            continue
                        if s != goal and rhs[s] == c + g_old:
                            rhs[s] = self._rhs_of(s)
                        self._update_vertex(s)
                self._update_vertex(u)
        self.expanded += expansions
        return expansions

    def update(self, blocked: np.ndarray, start: Cell) -> float:
        """Move the robot to ``start``, apply the cells whose blocked state changed, re-plan; g(start)."""
        grid = self.grid
        new_start = grid.index(start)
        if new_start != self.start:
            self.km += grid.heuristic(self.last, new_start)
            self.last = new_start
            self.start = new_start
        changed = np.argwhere(blocked != self._blocked_np)
        self.last_changed = len(changed)
        if len(changed):
            self._blocked_np = np.array(blocked, dtype=bool, copy=True)
            flat = grid.interior_indices(changed)
            blk = grid.blocked
            for f, (i, j) in zip(flat.tolist(), changed.tolist()):
                blk[f] = 1 if blocked[i, j] else 0
            # Every edge touching a changed cell joins two cells of its 3×3 block
            # (including the diagonal edges whose corner it is).
            W = grid.W
            ring = np.array([di * W + dj for di in (-1, 0, 1) for dj in (-1, 0, 1)])
            affected = np.unique((flat[:, None] + ring[None, :]).ravel())
            nx, ny = grid.shape
            ai, aj = np.divmod(affected, W)
            affected = affected[(ai >= 1) & (ai <= nx) & (aj >= 1) & (aj <= ny)]
            goal = self.goal
            for u in affected.tolist():
                if u != goal:
                    self.rhs[u] = self._rhs_of(u)
                self._update_vertex(u)
        self.last_expanded = self._compute()
        return self.distance

    # ------------------------------------------------------------------ results

    @property
    def distance(self) -> float:
        """The length of the shortest path from the robot to the goal, in cells (inf: none).

        At termination the optimized ComputeShortestPath leaves the start
        consistent or overconsistent, so rhs(start) is its distance.
        """
        return self.rhs[self.start] / UNIT

    def path(self, start: Cell | None = None, keep=None) -> list[Cell]:
        """The shortest path from the robot (greedy descent of c + g), robot cell first.

        ``keep(cell) -> bool``, when given, stops the walk after the first cell
        for which it is False (that cell included). Returns ``[start]`` alone
        when the goal cannot be reached.
        """
        grid = self.grid
        u = self.start if start is None else grid.index(start)
        g, blk, nbrs = self.g, grid.blocked, grid.nbrs
        out = [grid.cell(u)]
        if self.distance == INF:
            return out
        for _ in range(grid.size):
            if u == self.goal:
                break
            best, arg = INF, -1
            for d, c, a, b in nbrs:
                s = u + d
                if blk[s] or blk[u] or (a and (blk[u + a] or blk[u + b])):
                    continue
                v = c + g[s]
                if v < best:
                    best, arg = v, s
            if arg < 0:
                break
            u = arg
            cell = grid.cell(u)
            out.append(cell)
            if keep is not None and not keep(cell):
                break
        return out

    def g_grid(self) -> np.ndarray:
        """g as an (nx, ny) float array in cells (inf where not computed or unreachable)."""
        nx, ny = self.grid.shape
        return np.asarray(self.g, dtype=float).reshape(nx + 2, ny + 2)[1:-1, 1:-1] / UNIT


def path_length(path: Sequence[Cell]) -> float:
    """Length of a cell path in cells (1 per straight move, √2 per diagonal one)."""
    total = 0.0
    for a, b in itertools.pairwise(path):
        total += SQRT2 if (a[0] != b[0] and a[1] != b[1]) else 1.0
    return total


def planning_grid(occupied: np.ndarray, robot_cell: Cell, goal_cell: Cell, offsets: np.ndarray, edge: int = 0) -> np.ndarray:
    """Blocked cells for planning: :func:`~rna_bullet.grid.inflate_except_goal` (the field's ``edge`` outermost
    cells included), and the robot's own cell never blocked."""
    blocked = inflate_except_goal(occupied, offsets, goal_cell, field=occupied.shape, edge=edge)
    blocked[robot_cell] = False
    return blocked


class DStarLitePlanner:
    """`dstar-lite`: D* Lite on the memory grid (unknown = free), then the shared mover handling."""

    name = "dstar-lite"

    def __init__(self, config: PlannerConfig):
        self.config = config
        self.offsets = inflation_offsets(config.robot_radius, config.safety_margin, config.cell)
        self.edge = field_edge(config.robot_radius, config.cell)
        self.search: DStarLite | None = None
        self.expansions: list[int] = []  # per decision
        self.commitment = Commitment()  # the timed plan it follows among movers (planning/avoidance.py)

    def _static_plan(self, memory: np.ndarray, robot_cell: Cell, goal_cell: Cell) -> tuple[float, np.ndarray]:
        blocked = planning_grid(memory == OCCUPIED, robot_cell, goal_cell, self.offsets, self.edge)
        s = self.search
        if s is None or s.goal_cell != tuple(goal_cell) or s.grid.shape != blocked.shape:
            self.search = DStarLite(blocked, robot_cell, goal_cell, self.config.neighbourhood)
            dist = self.search.distance
        else:
            dist = s.update(blocked, robot_cell)
        self.expansions.append(self.search.last_expanded)
        return dist, blocked

    def decide(
        self,
        memory: np.ndarray,
        robot_cell: Cell,
        goal_cell: Cell,
        movers: Sequence[MovingObstacle],
        t: float,
        heading: float | None = None,
        position: tuple[float, float] | None = None,
        speed: float = 0.0,
    ) -> Decision:
        robot_cell, goal_cell = tuple(robot_cell), tuple(goal_cell)
        if robot_cell == goal_cell:
            return Decision(status="arrived", next_cell=None, path=(robot_cell,), subgoal=goal_cell)
        dist, blocked = self._static_plan(memory, robot_cell, goal_cell)
        if dist == INF:
            return Decision(status="unreachable", next_cell=None, path=(robot_cell,), subgoal=goal_cell)
        cfg = self.config
        path = self.search.path(robot_cell, keep=lambda c: in_vd(c, robot_cell, cfg.visual_range, cfg.vd_shape))
        return avoid_movers(cfg, blocked, tuple(path), movers, t, heading, position, self.commitment, goal_cell, speed)


def avoid_movers(
    config: PlannerConfig,
    blocked: np.ndarray,
    path: tuple[Cell, ...],
    movers: Sequence[MovingObstacle],
    t: float,
    heading: float | None = None,
    position: tuple[float, float] | None = None,
    commitment: Commitment | None = None,
    goal: Cell | None = None,
    speed: float = 0.0,
) -> Decision:
    """The baselines' mover handling: :func:`~rna_bullet.planning.prediction.avoid` on a local static path.

    ``path`` runs from the robot to the local target (the first cell of the
    global path outside VD, or the goal); ``blocked`` is the static planning
    grid of the field. Re-plans around the temporary obstacles are RNA's: MSAC
    inside VD + target (the target kept).
    """
    robot, target = path[0], path[-1]
    c = config
    lo, hi = window(blocked.shape, robot, c.visual_range)
    static = blocked[lo[0] : hi[0], lo[1] : hi[1]]
    vd = vd_mask(lo, static.shape, robot, c.visual_range, c.vd_shape)

    def replan(b: np.ndarray) -> tuple[Cell, ...]:
        return msac_in_vd(b, lo, vd, robot, target, c.neighbourhood).path

    grid = GridSpec(cell=c.cell, shape=tuple(blocked.shape))
    return avoid(c, grid, static, lo, robot, path, movers, t, replan, heading, position, vd=vd, goal=goal,
                 commitment=commitment, speed=speed).decision(target)
