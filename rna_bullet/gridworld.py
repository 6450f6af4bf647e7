"""The grid-world backend: the paper's own simulation setting, no physics (numpy only, no pybullet).

The robot stands on cell centres and moves one cell per control period at V_R
(a straight step takes δ/V_R, a diagonal one δ√2/V_R; a hold lasts one straight
step). Before each period it senses its visual domain exactly
(:class:`~rna_bullet.types.VDObservation`): the true static state of the VD's
cells, and every mover whose centre lies in VD with its true position and
velocity. Movers follow :meth:`rna_bullet.world.Mover.position`.

It judges, along every step and hold, sampled finely in time (the robot and a
mover move at most :data:`SAMPLE_RELATIVE_STEP` relative to each other between
samples):

* ``collision``: the robot's disc (``robot_radius``) overlaps a mover's disc,
  or the robot enters a cell overlapped by a static obstacle (the paper's rule);
* the clearance: the least distance from the robot's disc to the true shapes
  (walls, boxes, cylinders: :class:`rna_bullet.world.StaticGeometry`) and to the
  movers' discs, as in physics.

Its ``extras`` (docs/results.md): ``steps`` (cell-to-cell moves), ``cells`` (the
cells stood on, start first) and ``min_mover_distance`` (least gap between the
robot's disc and a mover's; None without movers). The loop is
:class:`rna_bullet.episode.Episode` (``rna_bullet.run(..., mode="grid")``).
"""

from __future__ import annotations

import math
import time

import numpy as np

from .constants import DISCOMFORT_DISTANCE
from .contract import CommandError, Judgement, Route, Verdict
from .planning.base import PlannerConfig
from .planning.subgoal import in_vd, vd_mask, window
from .types import FREE, OCCUPIED, MovingObstacle, VDObservation
from .world import StaticGeometry, World, static_labels

#: Collision sampling: the robot and a mover move at most this far relative to each other between samples.
SAMPLE_RELATIVE_STEP = 0.01  # metres
#: Trajectory sampling, as in docs/results.md (at least every 0.05 s of simulated time).
TRAJECTORY_DT = 0.05


def _contact(t: float, body: str, position: tuple[float, float]) -> dict:
    """A collisions entry of the run result (docs/results.md): {"t", "body", "position": [x, y]}."""
    return {"t": t, "body": body, "position": [position[0], position[1]]}


class GridBackend:
    """:class:`~rna_bullet.contract.Backend` of the paper's grid world."""

    mode = "grid"

    def __init__(self, world: World, robot_radius: float):
        self.world, self.grid, self.robot_radius = world, world.grid, float(robot_radius)
        self.labels, self.names = static_labels(world)  # per cell: -1 free, else the covering obstacle's index
        self.occupied = self.labels >= 0
        self.geometry = StaticGeometry(world)
        self.movers = world.movers
        self.speed = world.robot.speed
        vmax = max((m.speed for m in self.movers), default=0.0)
        self.sample_dt = min(TRAJECTORY_DT, SAMPLE_RELATIVE_STEP / (self.speed + vmax))
        self.trajectory: list[tuple[float, float, float, float]] = []
        self.timing = {"physics": 0.0, "sensing": 0.0, "control": 0.0}

    def planner_config(self, base: PlannerConfig) -> PlannerConfig:
        return base  # the grid world's robot turns and reaches V_R at once (PlannerConfig's defaults)

    def spawn(self, rng: np.random.Generator) -> Verdict | None:
        """The robot on the start cell's centre (the generator is unused: the grid world is deterministic)."""
        self.cell = self.world.start_cell
        self.t = 0.0
        self.x, self.y = self.grid.center(self.cell)
        self.yaw = self.world.spawn_yaw  # degrees
        self.trajectory = [(0.0, self.x, self.y, self.yaw)]
        self.cells = [self.cell]
        self.steps = 0
        self.speed_now = 0.0
        self.target = None
        self.min_mover = math.inf
        self.discomfort_time = 0.0  # seconds closer than DISCOMFORT_DISTANCE to a mover
        self.min_clear = self._static_clearance(np.array([[self.x, self.y]]))
        if self.movers:  # validated free of movers at t = 0, but the disc may still touch one
            gap, hit, _ = self._mover_gap(np.array([0.0]), np.array([[self.x, self.y]]))
            self.min_mover = gap
            self.min_clear = min(self.min_clear, gap)
            if hit is not None:
                body = f"mover[{hit[1]}]"
                return Verdict("collision", f"touched {body}", (_contact(0.0, body, hit[2]),))
        return None

    def pose(self):
        return (self.x, self.y, math.radians(self.yaw))

    def velocity(self) -> tuple[float, float]:
        return (self.speed_now, 0.0)

    def driving_heading(self, pose) -> None:
        """None: the grid world's robot turns at once, so no heading constrains where it can go next
        (an escape is then one of the moves)."""
        return

    # ------------------------------------------------------------------ sensing

    def observations(self) -> list[VDObservation]:
        """The VD's cells and the movers whose centre is in VD, now."""
        t0 = time.perf_counter()
        r, shape = self.world.robot.visual_range, self.world.robot.vd_shape
        lo, hi = window(self.grid.shape, self.cell, r)
        box = (slice(lo[0], hi[0]), slice(lo[1], hi[1]))
        vd = vd_mask(lo, (hi[0] - lo[0], hi[1] - lo[1]), self.cell, r, shape)
        states = np.where(self.occupied[box][vd], OCCUPIED, FREE)
        seen = []
        for m in self.movers:
            p = m.position(self.t)
            if in_vd(self.grid.cell_of(p), self.cell, r, shape):
                seen.append(MovingObstacle(position=p, velocity=m.velocity(self.t), radius=m.radius, t=self.t))
        self.timing["sensing"] += time.perf_counter() - t0
        return [VDObservation(t=self.t, box=box, mask=vd, states=states, movers=tuple(seen))]

    # ------------------------------------------------------------------ acting

    def apply(self, command) -> None:
        if not isinstance(command, Route):
            raise CommandError(f"the grid world moves cell by cell: it takes a Route, not {type(command).__name__}")
        nxt = command.target
        if nxt is not None:
            nxt = (int(nxt[0]), int(nxt[1]))
            di, dj = nxt[0] - self.cell[0], nxt[1] - self.cell[1]
            if max(abs(di), abs(dj)) > 1 and (di == 0 or dj == 0 or abs(di) == abs(dj)):
                # A straight drive of several cells (an escape from a mover, 0.5 m or 1 m): the paper's
                # robot moves one cell per step (3.2), so it takes the line's first cell and decides again there.
                di, dj = int(np.sign(di)), int(np.sign(dj))
                nxt = (self.cell[0] + di, self.cell[1] + dj)
            if max(abs(di), abs(dj)) != 1 or not self.grid.contains(nxt) or (self.world.robot.neighbourhood == 4 and di and dj):
                raise CommandError(f"planner asked for a move from {self.cell} to {nxt}")
        self.target = nxt

    def _static_clearance(self, points: np.ndarray) -> float:
        """Least distance from the robot's disc at the points to the true static shapes."""
        return float(self.geometry.distances(points).min()) - self.robot_radius

    def _mover_gap(self, ts: np.ndarray, pts: np.ndarray):
        """Per mover: the gaps between discs at the sample times; returns (min gap, first overlap (t, k, p), the share
        of the samples closer than DISCOMFORT_DISTANCE to a mover)."""
        best, first = math.inf, None
        nearest = np.full(len(ts), math.inf)
        for k, m in enumerate(self.movers):
            mp = m.positions(ts)
            gaps = np.hypot(*(pts - mp).T) - self.robot_radius - m.radius
            nearest = np.minimum(nearest, gaps)
            best = min(best, float(gaps.min()))
            hit = np.flatnonzero(gaps < 0.0)
            if len(hit) and (first is None or ts[hit[0]] < first[0]):
                first = (float(ts[hit[0]]), k, (float(pts[hit[0], 0]), float(pts[hit[0], 1])))
        return best, first, float(np.mean(nearest < DISCOMFORT_DISTANCE))

    def advance(self, until: float) -> Verdict | None:
        """One step to the target cell, or one straight step's time in place."""
        t0 = time.perf_counter()
        try:
            return self._step()
        finally:
            self.timing["physics"] += time.perf_counter() - t0

    def _step(self) -> Verdict | None:
        cell, t, grid = self.cell, self.t, self.grid
        if self.target is not None:
            nxt = self.target
            di, dj = nxt[0] - cell[0], nxt[1] - cell[1]
            dist = self.world.cell * (math.sqrt(2.0) if di and dj else 1.0)
            self.yaw = math.degrees(math.atan2(dj, di))
        else:
            nxt, dist = cell, 0.0
        duration = (dist if dist else self.world.cell) / self.speed
        self.speed_now = dist / duration
        n = max(1, math.ceil(duration / self.sample_dt - 1e-9))
        u = np.linspace(0.0, 1.0, n + 1)[1:]
        ts = t + u * duration
        a, b = np.array(grid.center(cell)), np.array(grid.center(nxt))
        pts = a[None, :] + u[:, None] * (b - a)[None, :]
        end_t = t + duration
        clear = self._static_clearance(pts)
        hit = None
        if self.movers:
            gap, hit, close = self._mover_gap(ts, pts)
            self.min_mover = min(self.min_mover, gap)
            self.discomfort_time += close * duration
            clear = min(clear, gap)
        self.min_clear = min(self.min_clear, clear)
        if hit is not None:
            end_t = hit[0]
        # Trajectory samples every TRAJECTORY_DT up to the step's end (or the collision).
        k_traj = max(1, math.ceil((end_t - t) / TRAJECTORY_DT - 1e-9))
        for q in range(1, k_traj + 1):
            tq = min(t + q * TRAJECTORY_DT, end_t)
            f = (tq - t) / duration
            self.trajectory.append((tq, float(a[0] + f * (b[0] - a[0])), float(a[1] + f * (b[1] - a[1])), self.yaw))
        if hit is not None:
            f = (hit[0] - t) / duration
            self.t = hit[0]
            self.x, self.y = float(a[0] + f * (b[0] - a[0])), float(a[1] + f * (b[1] - a[1]))
            body = f"mover[{hit[1]}]"
            return Verdict("collision", f"touched {body}", (_contact(hit[0], body, hit[2]),))
        self.t = end_t
        self.x, self.y = float(b[0]), float(b[1])
        if nxt != cell:
            self.steps += 1
            self.cell = nxt
            self.cells.append(nxt)
            if self.occupied[nxt]:
                body = self.names[self.labels[nxt]]
                return Verdict("collision", f"touched {body}", (_contact(self.t, body, grid.center(nxt)),))
        return None

    # ------------------------------------------------------------------ records

    def end(self) -> None:
        pass  # every step and hold ends with a sample

    def judgement(self) -> Judgement:
        extras = {"steps": self.steps, "cells": tuple(self.cells), "min_mover_distance": self.min_mover}
        if self.movers:
            extras["discomfort"] = self.discomfort_time / self.t if self.t > 0 else 0.0
        return Judgement(sim_time=self.t, min_clearance=self.min_clear, extras=extras)

    def scene(self):
        return None  # no camera: the recorder draws the true world from above (record/topview.py)

    def close(self) -> None:
        pass
