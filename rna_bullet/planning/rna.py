"""The RNA decision (paper Section 3.3): sub-goal → MSAC → collision prediction → one step.

``RNAPlanner`` is the navigator behind the names ``rna`` (memory-based sub-goal,
docs/algorithm.md 3.1 [beyond]) and ``rna-paper`` (the paper's sub-goal rule). Each
call to :meth:`RNAPlanner.decide` is one pass of the global loop:

1. arrived when the robot's cell is the goal's;
2. the local target: g_end if it is in VD and reachable there, else the sub-goal (3.1);
3. MSAC plans the static path inside VD + sub-goal (Section 4);
4. collisions with moving obstacles are predicted along it; their cells become
   temporary obstacles and MSAC plans again, a few times at most (3.2);
5. the next cell of a safe path, else wait when waiting is safe, else the
   neighbouring cell that keeps the largest predicted distance.

Planning uses the memory occupancy dilated by the robot's footprint
(docs/algorithm.md Section 1). Two reliefs keep that from trapping the robot: when
the robot stands closer than ρ + margin to an obstacle, its window is inflated
only to the robot's own clearance (it may move along or away, never closer);
and the cells within the inflation radius of the goal are not inflated (the
goal may lie near a wall).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..grid import Cell, GridSpec, field_edge, inflate_except_goal, inflation_cells, inflation_offsets
from .avoidance import Commitment, avoid
from .base import OCCUPIED, Decision, MovingObstacle, PlannerConfig
from .msac import MSACResult, msac_in_vd
from .subgoal import DistanceField, LocalView, Subgoal, local_view, memory_subgoal, paper_subgoal, window


def _gap(offsets: np.ndarray, cell: float) -> np.ndarray:
    """Distance from a cell centre to the square of the cell at each offset (as in grid.inflation_offsets)."""
    a = np.maximum(np.abs(offsets) - 0.5, 0.0)
    return np.hypot(a[:, 0], a[:, 1]) * cell


def _changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Flat indices where two uint8 grids differ; compared 8 cells to a word first, as the memory
    changes only around the robot and a 1000² field must not cost a per-cell pass every step."""
    fa, fb = np.ascontiguousarray(a, dtype=np.uint8).ravel(), b.ravel()
    n8 = fa.size // 8 * 8
    words = np.flatnonzero(fa[:n8].view(np.uint64) != fb[:n8].view(np.uint64))
    cand = (words[:, None] * 8 + np.arange(8)).ravel()
    cand = np.concatenate([cand, np.arange(n8, fa.size)])
    return cand[fa[cand] != fb[cand]]


class RNAPlanner:
    """The RNA navigator (paper Sections 3-4); ``memory=True`` is ``rna``, ``False`` is ``rna-paper``."""

    def __init__(self, config: PlannerConfig, memory: bool = True) -> None:
        self.config = config
        self.memory = memory
        self.name = "rna" if memory else "rna-paper"
        self.grid = GridSpec(cell=config.cell, shape=tuple(config.shape))
        self._k = inflation_cells(config.robot_radius, config.safety_margin, config.cell)
        self._offsets = inflation_offsets(config.robot_radius, config.safety_margin, config.cell)
        self._edge = field_edge(config.robot_radius, config.cell)
        self._step_time = config.cell / config.speed
        # rna only: h and the global planning grid it is computed on
        self._h: DistanceField | None = None
        self._h_goal: Cell | None = None
        self._h_memory: np.ndarray | None = None  # the memory grid h was last brought up to date with
        self._h_occupied: np.ndarray | None = None
        self._h_blocked: np.ndarray | None = None
        self.commitment = Commitment()  # the timed plan it follows among movers (planning/avoidance.py)

    @property
    def h(self) -> DistanceField | None:
        """The distance-to-goal field of the memory rule (None for rna-paper or before the first decision)."""
        return self._h

    # ------------------------------------------------------------------ the static planning grid

    def _blocked_box(self, occ: np.ndarray, origin: Cell, lo: Cell, hi: Cell, goal: Cell,
                     offsets: np.ndarray) -> np.ndarray:
        """The inflated occupancy of the field box [lo, hi), with the goal's relief (k of the footprint).

        ``occ`` is the occupancy of a box of the field starting at ``origin`` that covers
        [lo − k, hi + k] (clipped to the field).
        """
        return inflate_except_goal(occ, offsets, goal, lo, hi, origin, self._k, field=self.grid.shape, edge=self._edge)

    def _window_blocked(self, occ: np.ndarray, origin: Cell, lo: Cell, hi: Cell, robot: Cell, goal: Cell) -> np.ndarray:
        """The window's static obstacles, with the robot's relief, and never the robot's own cell."""
        blocked = self._blocked_box(occ, origin, lo, hi, goal, self._offsets)
        local = (robot[0] - lo[0], robot[1] - lo[1])
        at = (robot[0] - origin[0], robot[1] - origin[1])
        if blocked[local] and not occ[at] and self._k:
            near = self._offsets + np.asarray(at)
            inside = (near[:, 0] >= 0) & (near[:, 0] < occ.shape[0]) & (near[:, 1] >= 0) & (near[:, 1] < occ.shape[1])
            near, offs = near[inside], self._offsets[inside]
            hit = occ[near[:, 0], near[:, 1]]
            if hit.any():  # (blocked by the field's edge alone: nothing to relieve but its own cell)
                clearance = float(_gap(offs[hit], self.config.cell).min())
                blocked = self._blocked_box(occ, origin, lo, hi, goal, inflation_offsets(clearance, 0.0, self.config.cell))
        blocked[local] = False
        return blocked

    def _update_h(self, memory: np.ndarray, goal: Cell) -> None:
        """Keep h (3.1 [beyond]) on the inflated memory; only the cells around changes are re-examined."""
        if self._h is None or self._h_goal != goal or self._h_memory.shape != memory.shape:
            nx, ny = memory.shape
            self._h_occupied = memory == OCCUPIED
            self._h_blocked = self._blocked_box(self._h_occupied, (0, 0), (0, 0), (nx, ny), goal, self._offsets)
            self._h = DistanceField(self._h_blocked, goal, self.config.neighbourhood)
            self._h_goal, self._h_memory = goal, memory.copy()
            return
        flat = _changed(memory, self._h_memory)
        if len(flat) == 0:
            return
        nx, ny = memory.shape
        ci, cj = np.divmod(flat, ny)
        self._h_memory[ci, cj] = memory[ci, cj]
        self._h_occupied[ci, cj] = memory[ci, cj] == OCCUPIED
        k = self._k
        lo = (max(int(ci.min()) - k, 0), max(int(cj.min()) - k, 0))
        hi = (min(int(ci.max()) + k + 1, nx), min(int(cj.max()) + k + 1, ny))
        self._h_blocked[lo[0]:hi[0], lo[1]:hi[1]] = self._blocked_box(self._h_occupied, (0, 0), lo, hi, goal, self._offsets)
        ii, jj = np.meshgrid(np.arange(lo[0], hi[0]), np.arange(lo[1], hi[1]), indexing="ij")
        self._h.update(self._h_blocked, np.stack([ii.ravel(), jj.ravel()], axis=1))

    # ------------------------------------------------------------------ one decision

    def _subgoal(self, view: LocalView, goal: Cell, blocked: np.ndarray) -> Subgoal:
        c = self.config
        if self.memory:
            return memory_subgoal(view, goal, self._h, blocked, c.neighbourhood)
        return paper_subgoal(view, goal, c.visual_range, c.vd_shape, blocked, c.neighbourhood)

    def _plan(self, view: LocalView, target: Cell, blocked: np.ndarray) -> MSACResult:
        """MSAC inside VD + target (Section 4) on the window, in field coordinates."""
        return msac_in_vd(blocked, view.origin, view.vd, view.robot, target, self.config.neighbourhood)

    def decide(self, memory: np.ndarray, robot_cell: Cell, goal_cell: Cell, movers: Sequence[MovingObstacle],
               t: float, heading: float | None = None, position: tuple[float, float] | None = None,
               speed: float = 0.0) -> Decision:
        c = self.config
        robot = (int(robot_cell[0]), int(robot_cell[1]))
        goal = (int(goal_cell[0]), int(goal_cell[1]))
        if robot == goal:
            return Decision(status="arrived", next_cell=None, subgoal=goal)

        memory = np.asarray(memory)
        lo, hi = window(memory.shape, robot, c.visual_range)
        if self.memory:
            self._update_h(memory, goal)
            occ, origin = self._h_occupied, (0, 0)
        else:  # rna-paper reads the memory around the robot only: its cost does not grow with the field
            k = self._k
            origin = (max(lo[0] - k, 0), max(lo[1] - k, 0))
            far = (min(hi[0] + k, memory.shape[0]), min(hi[1] + k, memory.shape[1]))
            occ = memory[origin[0]:far[0], origin[1]:far[1]] == OCCUPIED
        static = self._window_blocked(occ, origin, lo, hi, robot, goal)
        view = local_view(static, lo, memory.shape, robot, c.visual_range, c.vd_shape)

        sub = self._subgoal(view, goal, static)
        if sub.cell is None:  # no path leaves VD and the goal is not reachable inside it: enclosed
            return Decision(status="unreachable", next_cell=None, subgoal=None)

        target = sub.cell
        res = self._plan(view, target, static)
        marked = res.marked

        def replan(blocked: np.ndarray) -> tuple[Cell, ...]:
            """3.2 with the temporary obstacles: the sub-goal is chosen again, then MSAC plans again."""
            nonlocal target, marked
            sub = self._subgoal(view, goal, blocked)
            if sub.cell is None:
                marked = np.zeros((0, 2), dtype=np.int64)
                return ()
            target = sub.cell
            res = self._plan(view, target, blocked)
            marked = res.marked
            return res.path

        def cost_to_go() -> np.ndarray:
            """h on the window (rna): the timed plan's distance to the goal, the same at every decision."""
            shape = static.shape
            ii, jj = np.meshgrid(np.arange(shape[0]) + view.origin[0], np.arange(shape[1]) + view.origin[1], indexing="ij")
            return self._h.values(np.stack([ii.ravel(), jj.ravel()], axis=1)).reshape(shape)

        out = avoid(c, self.grid, static, view.origin, robot, res.path, movers, t, replan, heading, position,
                    cost_to_go=cost_to_go if self.memory else None, vd=view.vd, goal=goal, commitment=self.commitment,
                    speed=speed)
        return out.decision(target, marked=marked)
