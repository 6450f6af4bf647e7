"""Safe-interval search: a timed path through the window among predicted movers (3.2 [beyond]).

The paper answers a predicted collision by blocking its cells for one decision and planning
again in space only. Among movers as fast as the robot that fails both ways: the detour is
cut by another mover, or every detour is and the robot stands where it will be hit. This
search plans in space *and time*: SIPP, safe-interval path planning (Phillips and Likhachev,
ICRA 2011), on the window's cells. A cell's *safe intervals* are the stretches of the
horizon during which the robot may stand on its centre with no collision predicted (the one
prediction of :mod:`.prediction`). A state is a cell and the safe interval it was reached
in, at the earliest time (the direction it drove in is kept for the next turn). From a
state the robot may stand (inside the interval: waiting, turning as the turn model says,
accelerating from rest) and drive to a neighbour; a drive is taken only when its whole
traversal is predicted clear. Drives start on a lattice of ``step`` seconds, and the
prediction is widened by half a step, so the lattice misses nothing between its points.

The cost is the estimated arrival at the goal: when the plan reaches its last state plus
the planner's distance to the goal from there at V_R (a lower bound: A*). A plan ends at the
horizon, at the goal, or on the window's ring once standing there stays safe for
``settle`` seconds: only in a state the robot can stop in. A state from which every
continuation is predicted to collide within the horizon is therefore never part of a plan
(the inevitable collision states of Fraichard and Asama, 2004, as far as the prediction
sees). When no plan is clear to the end, the search has seen every state the robot can
reach, and it returns the one that keeps the robot clear longest (``TimedPlan.clear_until``).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..grid import GridSpec, moves
from .base import Cell, MovingObstacle, PlannerConfig
from .prediction import NORMAL, Caution, driving_unsafe, standing_unsafe, start_delay, stopping

#: Knight's moves: two cells along one axis and one along the other.
KNIGHT_MOVES = ((2, 1), (1, 2), (-1, 2), (-2, 1), (-2, -1), (-1, -2), (1, -2), (2, -1))


@dataclass(frozen=True)
class TimedPlan:
    """A timed path. The robot stands at points[k] until ``leaves[k]`` (turning, waiting, accelerating),
    then drives at V_R to points[k + 1]; ``leaves[-1]`` is when the plan ends, standing at its last point."""

    cells: tuple[Cell, ...]  # field cells of the points: the robot's first
    points: np.ndarray  # (n, 2) metres: where the robot stands, then cell centres
    leaves: np.ndarray  # (n,) absolute times
    cost: float  # estimated arrival at the goal, absolute time
    t0: float  # when the plan starts (the decision's time)
    clear_until: float  # absolute time up to which it is predicted clear (the horizon's end when it is clear throughout)
    horizon_end: float  # the horizon's end
    caution: Caution = NORMAL  # the allowances it was planned with

    @property
    def clear(self) -> bool:
        """Predicted clear to the end of the horizon, with all the prediction's allowances (not only the least bad,
        nor an emergency's plan with some allowances cut)."""
        full = self.caution.scale >= NORMAL.scale and self.caution.deviation >= NORMAL.deviation
        return full and self.clear_until >= self.horizon_end - 1e-9


@dataclass
class _Node:
    cell: Cell  # window coordinates
    direction: float | None  # the direction it drove in to get here (radians; None: the start, its own heading)
    t: float  # arrival time
    moving: bool  # arrived driving: a straight continuation needs no start from rest
    parent: _Node | None
    leave: float  # when the robot started driving from the parent at V_R (the start: nan)
    first: Cell | None  # the cell of the plan's first drive (None: none yet)
    end: float = math.nan  # a plan ending here stands until this time (nan: not an end)
    at: np.ndarray | None = None  # a start's own position (not its cell's centre)
    hazard: float = math.inf  # the time from which the plan is predicted to collide (inf: never within the horizon)


class SafeIntervalSearch:
    """The safe intervals of one decision's window (computed once), and :meth:`plan` from the robot's state."""

    def __init__(self, config: PlannerConfig, grid: GridSpec, static: np.ndarray, origin: Cell,
                 movers: Sequence[MovingObstacle], t0: float, horizon: float, step: float, caution: Caution = NORMAL):
        self.c, self.grid, self.static, self.origin, self.caution = config, grid, static, origin, caution
        self.movers, self.t0, self.step = movers, t0, step
        self.k_max = max(1, math.ceil(horizon / step - 1e-9))
        self.end = t0 + self.k_max * step
        self.times = t0 + step * np.arange(self.k_max + 1)
        nx, ny = static.shape
        ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        self.centres = grid.centers(np.stack([ii.ravel(), jj.ravel()], axis=1) + np.asarray(origin)).reshape(nx, ny, 2)
        safe = ~standing_unsafe(self.centres.reshape(-1, 2), self.times, movers, config, t0, step, caution)
        self.safe = safe.reshape(nx, ny, -1) & ~static[:, :, None]
        rises = self.safe & ~np.concatenate([np.zeros((nx, ny, 1), dtype=bool), self.safe[:, :, :-1]], axis=2)
        self.interval = np.where(self.safe, np.cumsum(rises, axis=2) - 1, -1)
        # the last lattice time of the run of safe times each lattice time belongs to (-1: unsafe then)
        self.safe_until = np.full(self.safe.shape, -1, dtype=np.int64)
        self.safe_until[:, :, -1] = np.where(self.safe[:, :, -1], self.k_max, -1)
        for k in range(self.k_max - 1, -1, -1):
            self.safe_until[:, :, k] = np.where(self.safe[:, :, k], np.maximum(self.safe_until[:, :, k + 1], k), -1)
        # A robot that turns (physics) may also drive knight's moves, two cells by one: headings every 26.6° or
        # 18.4°, not 45° only, so fewer bends to turn at (the grid world's robot steps from cell to cell).
        knight = config.neighbourhood == 8 and math.isfinite(config.turn.max_rate)
        self.moves = moves(config.neighbourhood) + (KNIGHT_MOVES if knight else ())
        self.lag = config.speed / (2.0 * config.acceleration) if math.isfinite(config.acceleration) else 0.0
        self._drives: dict[Cell, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.expanded = 0

    def _k(self, t: float) -> int:
        """The lattice index nearest to time t."""
        return round((t - self.t0) / self.step)

    def _allowed(self, cell: Cell, di: int, dj: int) -> bool:
        """The move stays on free cells and cuts no corner. A knight's move passes the two corners half-way along
        its long axis 0.22 cells off, so the six cells round them must be free (then it keeps 0.67 cells from any
        other, more than a straight move beside a wall keeps: half a cell)."""
        nx, ny = self.static.shape
        i, j = cell[0] + di, cell[1] + dj
        if not (0 <= i < nx and 0 <= j < ny) or self.static[i, j]:
            return False
        if abs(di) == 2 or abs(dj) == 2:  # (di, dj) = (±2, ±1) or (±1, ±2): the 2 x 3 block it crosses, all free
            return not self.static[min(cell[0], i):max(cell[0], i) + 1, min(cell[1], j):max(cell[1], j) + 1].any()
        return not (di and dj) or not (self.static[cell[0] + di, cell[1]] or self.static[cell[0], cell[1] + dj])

    def _drive_rows(self, cell: Cell, start: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For each move from ``cell``: the drive's start point, its seconds at V_R, and (moves, K + 1) True where
        driving it from lattice time k on is predicted clear. ``start``: the robot's own position (not cached)."""
        if start is None and cell in self._drives:
            return self._drives[cell]
        a = self.centres[cell] if start is None else np.asarray(start, dtype=float)
        nx, ny = self.static.shape
        ends = np.array([self.centres[min(max(cell[0] + di, 0), nx - 1), min(max(cell[1] + dj, 0), ny - 1)]
                         for di, dj in self.moves])
        seconds = np.hypot(*(ends - a).T) / self.c.speed
        clear = ~driving_unsafe(np.broadcast_to(a, ends.shape), ends, seconds, self.times, self.movers, self.c, self.t0,
                                self.step, self.caution)
        out = (a, seconds, clear)
        if start is None:
            self._drives[cell] = out
        return out

    def plan(self, robot: Cell, position, heading: float | None, cost_to_go: np.ndarray, ring: np.ndarray,
             goal: Cell | None, settle: float, prefer: Cell | None = None, hysteresis: float = 0.0,
             rolling: float = 0.0) -> TimedPlan | None:
        """The timed plan of least estimated arrival from where the robot stands (``position`` in field cell
        ``robot``, driving heading ``heading`` at ``rolling`` m/s); when none is clear to the horizon's end, the
        one clear longest; None when the robot cannot even get away. A rolling robot drives on straight, or
        first brakes to a stop (prediction.stopping) and plans from there.

        ``cost_to_go``: the window's metres to the goal (inf: no way); ``ring``: the window cells a plan may
        end on after ``settle`` seconds of safe standing; ``goal``: the goal's field cell (a plan ends there);
        ``prefer``: the field cell of the step the robot is committed to (its own cell: standing), which
        every other first step pays ``hysteresis`` seconds to replace.
        """
        speed = self.c.speed
        here = np.asarray(position, dtype=float)
        stop, braking = stopping(here, heading, rolling, self.c)
        start = self._window(self.grid.cell_of(stop) if braking > 0 else robot)
        if not (0 <= start[0] < self.static.shape[0] and 0 <= start[1] < self.static.shape[1]):
            start, stop, braking = self._window(robot), here, 0.0
        goal_w = None if goal is None else self._window(goal)
        prefer_w = None if prefer is None else self._window(prefer)
        stop_safe = ~standing_unsafe(stop[None, :], self.times, self.movers, self.c, self.t0, self.step, self.caution)[0]

        def penalty(first: Cell | None) -> float:
            return 0.0 if prefer_w is None or (first if first is not None else start) == prefer_w else hysteresis

        heap: list = []
        tie = 0

        def push(node: _Node, f: float) -> None:
            nonlocal tie
            tie += 1
            heapq.heappush(heap, (f + penalty(node.first), -node.t, tie, node))

        root = _Node(start, None, self.t0 + braking, False, None, math.nan, None, at=stop)
        push(root, 0.0)
        if braking > 0:  # rolling: driving on toward a neighbour ahead, or rounding the bend to one beside
            on = _Node(self._window(robot), None, self.t0, True, None, math.nan, None, at=here)
            a, seconds, clear = self._drive_rows(on.cell, here)
            for m, (di, dj) in enumerate(self.moves):
                nb = (on.cell[0] + di, on.cell[1] + dj)
                if not self._allowed(on.cell, di, dj) or not math.isfinite(float(cost_to_go[nb])):
                    continue
                b = self.centres[nb]
                angle = math.atan2(b[1] - a[1], b[0] - a[0])
                delay, brake = start_delay(self.c, heading, angle, rolling)
                k = self._k(self.t0 + delay)
                if brake or k > self.k_max or not clear[m, k]:
                    continue  # (braking first: the stopped start's)
                arrive = self.t0 + delay + seconds[m]
                push(_Node(nb, angle, arrive, True, on, self.t0 + delay, self._field(nb)), arrive + float(cost_to_go[nb]) / speed)
        closed: set = set()
        longest: tuple[float, float, _Node] | None = None  # (clear until, -f, the end of a plan clear until then)
        while heap:
            f, _, _, node = heapq.heappop(heap)
            if not math.isnan(node.end):
                if math.isinf(node.hazard):
                    return self._unwind(node, f, self.end)
                if longest is None or (node.hazard - penalty(node.first), -f) > longest[:2]:
                    longest = (node.hazard - penalty(node.first), -f, node)
                continue
            cell, is_root = node.cell, node is root
            k0 = self._k(node.t)
            if k0 > self.k_max:
                continue
            row = stop_safe if is_root else self.safe[cell]
            iv = -2 if is_root else int(self.interval[cell][k0])
            key = (cell, iv if iv >= 0 else (iv, k0, None if node.direction is None else round(node.direction, 3)))
            if key in closed:
                continue
            closed.add(key)
            self.expanded += 1
            h = float(cost_to_go[cell])
            if not is_root and cell == goal_w:
                push(self._end(node, node.t), node.t)
                continue
            # the last lattice time it may stand here from its arrival on (k0 - 1: it may not stop)
            until = k0 - 1
            while until < self.k_max and row[until + 1]:
                until += 1
            stands_to = self.t0 + until * self.step
            if until >= k0:
                clear_to = min(stands_to, node.hazard)
                if longest is None or (clear_to - penalty(node.first), -f) > longest[:2]:
                    longest = (clear_to - penalty(node.first), -f, self._end(node, stands_to))
            if until >= self.k_max:
                push(self._end(node, self.end), self.end + h / speed)
            elif not is_root and ring[cell] and stands_to >= node.t + settle - 1e-9:
                push(self._end(node, node.t + settle), node.t + h / speed)
            self._expand(node, push, row, until, cost_to_go, stop if is_root else None, heading if is_root else None, speed)
        if longest is None:
            return None
        end = longest[2]
        return self._unwind(end, -longest[1], min(end.end, end.hazard) if not math.isnan(end.end) else end.hazard)

    def _expand(self, node: _Node, push, row: np.ndarray, until: int, cost_to_go: np.ndarray, here, heading,
                speed: float) -> None:
        """Push every drive from the node: to each free neighbour, the earliest clear one into each safe
        interval of the neighbour (waiting first if it must), and one that passes through."""
        cell, root = node.cell, node.at is not None
        a, seconds, clear = self._drive_rows(cell, here)
        drive = heading if root else node.direction
        for m, (di, dj) in enumerate(self.moves):
            if not self._allowed(cell, di, dj):
                continue
            nb = (cell[0] + di, cell[1] + dj)
            h_nb = float(cost_to_go[nb])
            if not math.isfinite(h_nb):
                continue
            b = self.centres[nb]
            angle = math.atan2(b[1] - a[1], b[0] - a[0])
            # The earliest drive at V_R: at once straight on, else after turning (braking first for a sharp bend)
            # and the start from rest; later ones (waiting first) start from rest too, on the lattice. It must be
            # able to stand until then (the start excepted: it must get away even when standing is unsafe).
            delay = start_delay(self.c, drive, angle, speed if node.moving else 0.0)[0]
            straight = node.moving and delay == 0.0  # it drives on (rounding a bend, the model has it stand the delay)
            go = node.t + delay
            k_go = self._k(go)
            hazard = node.hazard
            if k_go > until and not straight:
                if not root:
                    continue
                hazard = min(hazard, self.t0 + max(until + 1, 0) * self.step)  # it must stand, unsafely, to turn away
            rest, _ = start_delay(self.c, drive, angle, 0.0)
            brake_time = speed / self.c.acceleration if node.moving and math.isfinite(self.c.acceleration) else 0.0
            k_wait = self._k(node.t + brake_time + rest)  # from rest after a stop
            first = node.first if node.first is not None else (nb[0] + self.origin[0], nb[1] + self.origin[1])
            seen: set = set()
            for k in [k_go, *range(max(k_go + 1, k_wait), until + 1)]:
                leave = go if k == k_go else self.t0 + k * self.step
                arrive = leave + seconds[m]
                if k > self.k_max or self._k(arrive) > self.k_max:  # it drives on beyond the horizon
                    if k > self.k_max or clear[m, k]:
                        push(_Node(nb, angle, arrive, True, node, leave, first, end=arrive, hazard=hazard), arrive + h_nb / speed)
                    break
                if not clear[m, k]:
                    continue
                iv = int(self.interval[nb][self._k(arrive)])
                if iv in seen:
                    continue
                seen.add(iv)  # the earliest arrival in each safe interval (-1: passing through, once)
                push(_Node(nb, angle, arrive, True, node, leave, first, hazard=hazard), arrive + h_nb / speed)

    @staticmethod
    def _end(node: _Node, until: float) -> _Node:
        """A plan's end: standing at the node's cell until ``until``."""
        return _Node(node.cell, node.direction, until, False, node, until, node.first, end=until, hazard=node.hazard)

    def _unwind(self, final: _Node, cost: float, clear_until: float) -> TimedPlan:
        chain = []
        node = final.parent if final.cell == final.parent.cell and final.leave == final.end and final.moving is False \
            else final
        while node is not None:
            chain.append(node)
            node = node.parent
        chain.reverse()
        cells = (self.grid.cell_of(chain[0].at), *(self._field(n.cell) for n in chain[1:]))
        points = np.asarray([chain[0].at] + [self.centres[n.cell] for n in chain[1:]], dtype=float)
        leaves = np.asarray([n.leave for n in chain[1:]] + [final.end], dtype=float)
        return TimedPlan(cells, points, leaves, cost, self.t0, clear_until, self.end, self.caution)

    def _window(self, cell: Cell) -> Cell:
        return (cell[0] - self.origin[0], cell[1] - self.origin[1])

    def _field(self, cell: Cell) -> Cell:
        return (int(cell[0] + self.origin[0]), int(cell[1] + self.origin[1]))
