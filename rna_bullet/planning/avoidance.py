"""The avoidance loop of one decision (paper Section 3.2), shared by every planner.

1. **[paper]** Collisions are predicted along the planner's static path as the robot will
   drive it; the cells around each predicted collision become temporary obstacles and the
   planner plans again (the re-plan is the planner's own, handed in), a few times at most.
   **[beyond]** A path is taken only when it is predicted clear for the whole plan horizon,
   standing at its end after arriving included (the goal excepted): a path that ends where
   movers will meet leads into a trap.
2. **[beyond] A timed plan** (:mod:`.safe_interval`) when no such path remains: waiting,
   turning and driving through the window among the predicted movers, the estimated
   arrival at the goal least, ending only where the robot can stop safely.
3. **[beyond] Commitment.** The timed plan is kept from one decision to the next while
   the new prediction says it is still clear, and only then: a plan does not flip to
   another side because that became slightly better. When its remaining horizon runs
   short, a new one is searched, the old one's next step preferred by ``HYSTERESIS``
   seconds.
4. With no clear plan at all: wait where it stands when that is predicted safe for
   WAIT_HORIZON seconds, else escape (:func:`.prediction.escape`, the largest margin).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..grid import Cell, GridSpec, move_graph
from .base import Decision, MovingObstacle, PlannerConfig, PredictedCollision
from .prediction import (
    BARE,
    CAUTIONS,
    WAIT_HORIZON,
    escape,
    motion_along,
    predict,
    start_delay,
    temporary_obstacles,
    waiting_is_safe,
)
from .safe_interval import SafeIntervalSearch, TimedPlan

#: Seconds a path or a timed plan must be predicted clear (with standing at its end): the robot's own
#: look-ahead for movers; it covers the visual domain's reach at V_R on the default grid.
PLAN_HORIZON = 4.0
#: Seconds between the times a timed plan may start a drive at; the prediction is widened by half of it.
LATTICE = 0.1
#: Seconds a timed plan must be able to stand where it ends on the window's ring.
SETTLE = 1.0
#: A committed plan is searched anew when less than this many seconds of it remain.
RENEW = 2.0
#: Seconds of estimated arrival a new plan must gain to change the committed plan's next step.
HYSTERESIS = 1.0
#: Cells: the robot is at a plan's point when this near it (the loop decides 0.1 m before a cell's centre), and
#: on a leg while this near its line.
ARRIVED = 0.3
ON_LEG = 0.35


@dataclass
class Commitment:
    """What a planner committed to at its last decision (its own record, one per planner): the timed plan it
    follows, and the cell it stepped to (its own: it waited)."""

    plan: TimedPlan | None = None
    leg: int = 0  # the plan's leg the robot is on: from point leg to the next
    step: Cell | None = None


@dataclass(frozen=True)
class Avoidance:
    """What the avoidance loop (3.2) decided: the step, and what it predicted and blocked on the way."""

    status: str  # "move" | "wait"
    next_cell: Cell | None  # None unless status == "move"
    path: tuple[Cell, ...]  # the final safe path, or (robot,) when waiting, or (robot, cell) when evading
    temporary_obstacles: tuple[Cell, ...]  # sorted
    predicted_collisions: tuple[PredictedCollision, ...]  # every prediction, over all (re-)plans
    replans: int  # how many times the path was planned again after a prediction
    evaded: bool  # True when no safe path remained and the robot stepped aside (or stayed) by predicted distance
    timed: bool = False  # the step of a timed plan (its path: the plan's cells to its first wait)
    plan: TimedPlan | None = field(default=None, compare=False)

    def decision(self, subgoal: Cell | None, **extra) -> Decision:
        """The planner's :class:`Decision` for this outcome (``extra``: e.g. MSAC's ``marked`` cells)."""
        return Decision(status=self.status, next_cell=self.next_cell, path=self.path, subgoal=subgoal,
                        temporary_obstacles=self.temporary_obstacles, predicted_collisions=self.predicted_collisions,
                        replans=self.replans, evaded=self.evaded, timed=self.timed, **extra)


def window_distances(static: np.ndarray, target: Cell, neighbourhood: int) -> np.ndarray:
    """Metres-free grid distances (in cells) from every window cell to ``target`` (window coordinates) on ``static``."""
    from scipy.sparse.csgraph import dijkstra

    nx, ny = static.shape
    blocked = static.copy()
    blocked[target] = False
    graph = move_graph(blocked, neighbourhood)
    return dijkstra(graph.T, indices=target[0] * ny + target[1]).reshape(nx, ny)


def _direction(a: np.ndarray, b: np.ndarray) -> float:
    return math.atan2(b[1] - a[1], b[0] - a[0])


def _rest_of(plan: TimedPlan, leg: int, here: np.ndarray, cell: float
             ) -> tuple[tuple[np.ndarray, np.ndarray, tuple[Cell, ...]], int] | None:
    """The rest of a committed plan from where the robot stands (points, not-before times, cells) and the leg it
    is on (it drives from point ``leg`` to the next), or None when it is not on the plan any more (pushed off,
    or past its end). The loop decides again as the robot nears the next point: then the next leg is on."""
    if leg + 1 < len(plan.points) and math.dist(here, plan.points[leg + 1]) <= ARRIVED * cell:
        leg += 1
    if leg + 1 >= len(plan.points):
        return None
    a, b = plan.points[leg], plan.points[leg + 1]
    d = b - a
    u = float(np.clip(np.dot(here - a, d) / max(float(np.dot(d, d)), 1e-12), 0.0, 1.0))
    if math.dist(here, a + u * d) > ON_LEG * cell:
        return None
    points = np.vstack([here[None, :], plan.points[leg + 1:]])
    return (points, plan.leaves[leg:-1], (plan.cells[leg], *plan.cells[leg + 1:])), leg


def _step_of(plan_points: np.ndarray, not_before: np.ndarray, cells: tuple[Cell, ...], t: float, config: PlannerConfig,
             heading: float | None, robot: Cell, speed: float = 0.0) -> tuple[str, tuple[Cell, ...]]:
    """What the loop does now on a timed plan: wait where it stands, or drive along its cells to the first wait or
    the first turn back (a route that doubles back on itself would confuse its follower, which steers by the leg
    nearest to the robot; the loop decides again at the next cell anyway)."""
    start = start_delay(config, heading, _direction(plan_points[0], plan_points[1]), speed)[0]
    if not_before[0] > t + start + LATTICE / 2:
        return "wait", (robot, cells[1])  # it waits where it stands, turned toward the cell it drives to next
    keep = [robot, cells[1]]
    drive = _direction(plan_points[0], plan_points[1])
    clock = t + start + float(np.hypot(*(plan_points[1] - plan_points[0]))) / config.speed
    for k in range(1, len(plan_points) - 1):
        a, b = plan_points[k], plan_points[k + 1]
        natural = start_delay(config, drive, _direction(a, b), config.speed)[0]
        if not_before[k] > clock + natural + LATTICE / 2:
            break  # it waits there: the route ends there
        if abs(math.remainder(_direction(a, b) - drive, 2 * math.pi)) > math.pi / 2:
            break  # it turns back there
        keep.append(cells[k + 1])
        clock = max(clock + natural, not_before[k]) + float(np.hypot(*(b - a))) / config.speed
        drive = _direction(a, b)
    return "move", tuple(keep)


def avoid(config: PlannerConfig, grid: GridSpec, static: np.ndarray, origin: Cell, robot: Cell, path: Sequence[Cell],
          movers: Sequence[MovingObstacle], t: float, replan: Callable[[np.ndarray], Sequence[Cell]],
          heading: float | None = None, position: tuple[float, float] | None = None, *,
          cost_to_go: Callable[[], np.ndarray] | None = None, vd: np.ndarray | None = None, goal: Cell | None = None,
          commitment: Commitment | None = None, speed: float = 0.0) -> Avoidance:
    """The collision-avoidance loop of one decision (module docstring), shared by every planner.

    ``static`` is the static blocked grid of a window of the field whose cell (0, 0)
    is the field cell ``origin`` (the window must hold the robot's neighbours);
    ``path`` is the planner's static path in field cells, robot first (() when it
    has none). Collisions with the movers are predicted along the path as the
    robot will drive it (:func:`.prediction.motion_along`: from ``position``, by default its
    cell's centre, turning from its driving ``heading`` first and at every bend);
    the cells around each predicted collision become temporary obstacles, and
    ``replan(blocked)`` — ``blocked`` being ``static`` plus every temporary
    obstacle so far, in window coordinates — returns the next path in field
    cells (() when there is none), ``config.max_replans`` times at most.

    The timed plan's cost to go is ``cost_to_go()`` (the window's distances to the goal in cells;
    by default the window's own to the path's last cell), its ring the window cells outside
    ``vd`` (by default the window's border), ``goal`` the goal's field cell; ``commitment``
    the planner's own record of the plan it follows (None: no timed plans, the paper's loop
    with waiting and escapes only). ``speed``: how fast the robot drives along its heading now.
    """
    c = config
    current = tuple(path)
    if not movers and current:
        if commitment is not None:
            commitment.plan, commitment.step = None, current[1]
        return Avoidance("move", current[1], current, (), (), 0, False)
    here = np.asarray(grid.center(robot) if position is None else position, dtype=float)
    timed = commitment is not None

    # A committed timed plan is kept while it is predicted clear, with the allowances it was planned with, and has
    # time left. One planned with some allowances cut (an emergency's) is kept only until a search finds one
    # clear with more of them.
    kept = None
    if timed and commitment.plan is not None:
        plan = commitment.plan
        on = _rest_of(plan, commitment.leg, here, c.cell)
        if on is not None and plan.clear_until >= plan.horizon_end - 1e-9 \
                and (plan.leaves[-1] - t >= RENEW or plan.cells[-1] == goal) \
                and _plan_is_clear(on[0], plan, static, origin, t, grid, c, heading, movers, speed):
            if plan.clear:
                status, step = _step_of(*on[0], t, c, heading, robot, speed)
                return _timed_outcome(status, step, robot, (), (), 0, plan, commitment, on[1])
            kept = (plan, on)
        commitment.plan = None

    temporary: set[Cell] = set()
    collisions: list[PredictedCollision] = []
    replans = 0
    while current:
        points = np.vstack([here[None, :], grid.centers(np.asarray(current[1:]).reshape(-1, 2))])
        stand_until = None if (not timed or current[-1] == goal) else t + PLAN_HORIZON
        found = predict(motion_along(points, t, grid, c, heading, until=stand_until, speed=speed), movers,
                        c.robot_radius, c.safety_margin)
        if not found:
            if timed:
                commitment.step = current[1]
            return Avoidance("move", current[1], current, tuple(sorted(temporary)), tuple(collisions), replans, False)
        collisions.extend(found)
        if replans >= c.max_replans:
            break
        for col in found:  # the predicted collision cells become static obstacles for this decision
            temporary |= temporary_obstacles(col, movers[col.mover], grid, c.robot_radius, c.safety_margin, robot)
        blocked = static.copy()
        for i, j in temporary:
            i, j = i - origin[0], j - origin[1]
            if 0 <= i < blocked.shape[0] and 0 <= j < blocked.shape[1]:
                blocked[i, j] = True
        replans += 1
        current = tuple(replan(blocked))
    seen = (tuple(sorted(temporary)), tuple(collisions), replans)

    if timed:
        levels = CAUTIONS if kept is None else CAUTIONS[:CAUTIONS.index(kept[0].caution)]
        plan = _timed_plan(c, grid, static, origin, robot, here, heading, movers, t, path, cost_to_go, vd, goal,
                           commitment.step, speed, levels)
        if kept is not None and (plan is None or plan.clear_until < plan.horizon_end - 1e-9):
            plan, on = kept  # nothing clear with more allowances: the emergency's plan goes on
            status, step = _step_of(*on[0], t, c, heading, robot, speed)
            return _timed_outcome(status, step, robot, *seen, plan, commitment, on[1])
        if plan is not None:
            if len(plan.points) < 2:  # it stands where it is to the end of the plan
                return _timed_outcome("wait", (robot,), robot, *seen, plan, commitment, 0)
            rest = (plan.points, plan.leaves[:-1], plan.cells)
            status, step = _step_of(*rest, t, c, heading, robot, speed)
            return _timed_outcome(status, step, robot, *seen, plan, commitment, 0)

    # No collision-free plan: wait where it stands if that is safe, else escape.
    if waiting_is_safe(robot, t, WAIT_HORIZON, movers, grid, c.robot_radius, c.safety_margin, tuple(here)):
        return Avoidance("wait", None, (robot,), *seen, False)
    best, _ = escape(c, grid, static, origin, robot, movers, t, heading, tuple(here))
    if best == robot:
        return Avoidance("wait", None, (robot,), *seen, True)
    return Avoidance("move", best, (robot, best), *seen, True)


def _timed_outcome(status: str, step: tuple[Cell, ...], robot: Cell, temporary, collisions, replans: int,
                   plan: TimedPlan, commitment: Commitment, leg: int) -> Avoidance:
    commitment.plan, commitment.leg = plan, leg
    commitment.step = step[1] if status == "move" else robot
    if status == "wait":
        return Avoidance("wait", None, step, tuple(temporary), tuple(collisions), replans, False, True, plan)
    return Avoidance("move", step[1], step, tuple(temporary), tuple(collisions), replans, False, True, plan)


def _plan_is_clear(rest, plan: TimedPlan, static: np.ndarray, origin: Cell, t: float, grid: GridSpec,
                   config: PlannerConfig, heading: float | None, movers: Sequence[MovingObstacle], speed: float) -> bool:
    """Is the rest of a committed plan still on free cells of the window and predicted clear to its end?"""
    points, not_before, cells = rest
    for cell in cells[1:]:
        i, j = cell[0] - origin[0], cell[1] - origin[1]
        if not (0 <= i < static.shape[0] and 0 <= j < static.shape[1]) or static[i, j]:
            return False
    motion = motion_along(points, t, grid, config, heading, not_before=not_before, until=plan.leaves[-1], speed=speed)
    return not predict(motion, movers, config.robot_radius, config.safety_margin, plan.caution)


def _timed_plan(config: PlannerConfig, grid: GridSpec, static: np.ndarray, origin: Cell, robot: Cell, here: np.ndarray,
                heading: float | None, movers: Sequence[MovingObstacle], t: float, path: Sequence[Cell],
                cost_to_go: Callable[[], np.ndarray] | None, vd: np.ndarray | None, goal: Cell | None,
                prefer: Cell | None, speed: float, levels=CAUTIONS) -> TimedPlan | None:
    """The safe-interval search's plan from where the robot stands, or None."""
    if cost_to_go is not None:
        distances = cost_to_go()
    else:
        if not path:
            return None
        target = (path[-1][0] - origin[0], path[-1][1] - origin[1])
        if not (0 <= target[0] < static.shape[0] and 0 <= target[1] < static.shape[1]):
            return None
        distances = window_distances(static, target, config.neighbourhood)
    if vd is None:
        ring = np.zeros(static.shape, dtype=bool)
        ring[[0, -1], :] = ring[:, [0, -1]] = True
    else:
        ring = ~vd
    goal_in = None
    if goal is not None and 0 <= goal[0] - origin[0] < static.shape[0] and 0 <= goal[1] - origin[1] < static.shape[1]:
        goal_in = goal
    fallback = None
    for caution in levels:  # a comfortable distance if it can; none clear: an emergency, allowances cut
        search = SafeIntervalSearch(config, grid, static, origin, movers, t, PLAN_HORIZON, LATTICE, caution)
        plan = search.plan(robot, here, heading, distances * config.cell, ring, goal_in, SETTLE, prefer, HYSTERESIS, speed)
        if plan is not None and (plan.clear_until >= plan.horizon_end - 1e-9 or caution is BARE):
            return plan  # (clear with this caution; TimedPlan.clear says whether that was with all the allowances)
        fallback = fallback or plan
    return fallback
