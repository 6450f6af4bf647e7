"""The `astar-oracle` baseline: A* on the full, true static map.

P. E. Hart, N. J. Nilsson and B. Raphael, "A formal basis for the heuristic
determination of minimum cost paths", 1968. The oracle is handed the true
static occupancy grid at construction (it does not sense), dilated by the
robot's footprint like every other planner's map; it is the best any
navigator can do on a static world. It plans once and follows the cached path,
planning again only when the robot is no longer on it (after an evasion from
a mover) or the goal changed. Moving obstacles get the same prediction and
avoidance as RNA and D* Lite.

The search shares the flat padded grid and the exact integer lengths of
:mod:`rna_bullet.planning.dstar_lite`; ties in f are broken towards larger g
(deeper nodes), which keeps open-field searches narrow.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..grid import Cell, field_edge, inflate_except_goal, inflation_offsets
from .avoidance import Commitment
from .base import Decision, MovingObstacle, PlannerConfig
from .dstar_lite import DIAG_MINUS_UNIT, UNIT, FlatGrid, avoid_movers
from .subgoal import in_vd

INF = math.inf


@dataclass(frozen=True)
class AStarResult:
    path: tuple[Cell, ...]  # start .. goal; () when there is no path
    length: float  # in cells; inf when there is no path
    expanded: int  # vertices taken off the open list


def astar(grid: FlatGrid, start: Cell, goal: Cell) -> AStarResult:
    """A* with the octile (8-connected) or Manhattan (4-connected) heuristic on a FlatGrid."""
    blk, nbrs, W = grid.blocked, grid.nbrs, grid.W
    s, t = grid.index(start), grid.index(goal)
    if blk[s] or blk[t]:
        return AStarResult((), INF, 0)
    ti, tj = divmod(t, W)
    four = grid.neighbourhood == 4
    g = {s: 0.0}
    parent = {s: -1}
    closed = set()
    heap = [(grid.heuristic(s, t), 0.0, s)]
    expanded = 0
    while heap:
        _f, neg_g, u = heapq.heappop(heap)
        if u in closed:
            continue
        closed.add(u)
        expanded += 1
        if u == t:
            break
        gu = -neg_g
        for d, c, a, b in nbrs:
            v = u + d
            if blk[v] or (a and (blk[u + a] or blk[u + b])) or v in closed:
                continue
            gv = gu + c
            if gv < g.get(v, INF):
                g[v] = gv
                parent[v] = u
                dx, dy = divmod(v, W)
                dx = dx - ti if dx > ti else ti - dx
                dy = dy - tj if dy > tj else tj - dy
                if four:
                    h = (dx + dy) * UNIT
                elif dx > dy:
                    h = dx * UNIT + dy * DIAG_MINUS_UNIT
                else:
                    h = dy * UNIT + dx * DIAG_MINUS_UNIT
                heapq.heappush(heap, (gv + h, -gv, v))
    if t not in closed:
        return AStarResult((), INF, expanded)
    out = []
    u = t
    while u != -1:
        out.append(grid.cell(u))
        u = parent[u]
    out.reverse()
    return AStarResult(tuple(out), g[t] / UNIT, expanded)


class AStarOraclePlanner:
    """`astar-oracle`: A* on the true static grid, the path cached and followed."""

    name = "astar-oracle"

    def __init__(self, config: PlannerConfig, true_static: np.ndarray):
        self.config = config
        self.offsets = inflation_offsets(config.robot_radius, config.safety_margin, config.cell)
        self.edge = field_edge(config.robot_radius, config.cell)
        self.true_static = np.asarray(true_static, dtype=bool).copy()
        self.grid = FlatGrid(self.true_static.shape, config.neighbourhood)
        self.blocked = np.zeros(self.true_static.shape, dtype=bool)  # set per goal by _prepare
        self._path: tuple[Cell, ...] = ()
        self._goal: Cell | None = None
        self.searches = 0  # how many times A* ran
        self.expansions: list[int] = []  # per decision (0 when the cached path was used)
        self.commitment = Commitment()  # the timed plan it follows among movers (planning/avoidance.py)

    def _prepare(self, robot_cell: Cell, goal_cell: Cell) -> None:
        """The planning grid for this goal and robot cell (the same dilation and reliefs as D* Lite)."""
        if self._goal != goal_cell:
            self.blocked = inflate_except_goal(self.true_static, self.offsets, goal_cell, field=self.true_static.shape, edge=self.edge)
        self.grid.set_blocked(self.blocked)
        self.grid.blocked[self.grid.index(robot_cell)] = 0  # never strand the robot

    def global_path(self, robot_cell: Cell, goal_cell: Cell) -> tuple[Cell, ...]:
        """The shortest path from the robot to the goal on the true map, () when there is none."""
        if self._goal == goal_cell and robot_cell in self._path:
            k = self._path.index(robot_cell)
            self.expansions.append(0)
            return self._path[k:]
        self._prepare(robot_cell, goal_cell)
        res = astar(self.grid, robot_cell, goal_cell)
        self.searches += 1
        self.expansions.append(res.expanded)
        self._path, self._goal = res.path, goal_cell
        return res.path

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
        path = self.global_path(robot_cell, goal_cell)
        if not path:
            return Decision(status="unreachable", next_cell=None, path=(robot_cell,), subgoal=goal_cell)
        local = [path[0]]
        for c in path[1:]:
            local.append(c)
            if not in_vd(c, robot_cell, self.config.visual_range, self.config.vd_shape):
                break
        blocked = self.blocked.copy()
        blocked[robot_cell] = False
        return avoid_movers(self.config, blocked, tuple(local), movers, t, heading, position, self.commitment, goal_cell,
                            speed)
