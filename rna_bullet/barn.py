"""The BARN challenge's protocol and metric (the-barn-challenge's run.py; Perille et al., SSRR 2020).

A run starts at BARN's start (−2.25, 3.0) facing +y and must come within
1 m of the goal (−2.25, 13.0). The clock starts when the robot has moved
0.1 m from where it stood; the run fails on any collision or when 100 s have
passed. Its score is

    score = success · OT / clip(T, 2·OT, 8·OT),   OT = L / 2 m/s,

with T the time taken and L the length of the reference path: BARN's
``path_N.npy`` (grid cells (row, column)) in metres by the challenge's own
conversion, with the start and the goal added at its ends. A robot at 2 m/s
along the reference path would take OT; the score is at most 0.5 (T ≤ 2·OT)
and, for a success, at least 0.125 (T ≥ 8·OT).

Pure functions; the coordinates are BARN's (an imported world is BARN shifted
by ``importers.barn.SHIFT``, which changes no length).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

START = (-2.25, 3.0)  # BARN coordinates (metres)
GOAL = (-2.25, 13.0)
REFERENCE_SPEED = 2.0  # m/s: OT = L / REFERENCE_SPEED
TIME_LIMIT = 100.0  # s, from the moment the robot starts to move
GOAL_RADIUS = 1.0  # m: success once the robot is this close to the goal
START_RADIUS = 0.1  # m: the clock starts once the robot is this far from where it stood
CLIP = (2.0, 8.0)  # T is clipped to [2·OT, 8·OT]
#: Seconds a run under the protocol (``bench --protocol barn``) is given beyond TIME_LIMIT: the challenge's clock
#: starts only once the robot has moved START_RADIUS, so :func:`judge`, not the run's own limit, says when it ran out.
CLOCK_ALLOWANCE = 10.0


def path_point(row: float, col: float) -> tuple[float, float]:
    """A ``path_N.npy`` cell in BARN metres, by the challenge's conversion (run.py's path_coord_to_gazebo_coord):
    x = 0.15·row − 4.575, y = 0.15·col + 5.075 (0.15 m and 0.10 m off the cylinder grid's cell centres, as the
    challenge has it: the reference length, hence OT, is the challenge's own)."""
    radius = 0.075
    return (row * 2 * radius - radius - 30 * 2 * radius, col * 2 * radius + radius + 5)


def reference_length(path_cells, start=START, goal=GOAL) -> float:
    """L: the reference path (N, 2) of (row, column) cells in metres, with ``start`` and ``goal`` at its ends."""
    cells = np.asarray(path_cells, dtype=float).reshape(-1, 2)
    pts = np.array([start] + [path_point(r, c) for r, c in cells] + [goal], dtype=float)
    return float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))


def optimal_time(length: float, speed: float = REFERENCE_SPEED) -> float:
    """OT = L / 2 m/s (or L / ``speed``)."""
    return length / speed


def score(success: bool, time: float, length: float, speed: float = REFERENCE_SPEED) -> float:
    """success · OT / clip(T, 2·OT, 8·OT) for a run of T seconds against a reference path of L metres
    (OT = L / ``speed``: the challenge's 2 m/s unless given)."""
    ot = optimal_time(length, speed)
    if not success:
        return 0.0
    return ot / min(max(time, CLIP[0] * ot), CLIP[1] * ot)


@dataclass(frozen=True)
class BarnOutcome:
    """A run judged by the challenge's rules."""

    status: str  # "succeeded", "collided", "timeout" (100 s after it started to move) or "failed" (ended short of the goal)
    time: float  # T in seconds: from starting to move to reaching the goal radius (or to the end of the run)
    score: float

    @property
    def success(self) -> bool:
        return self.status == "succeeded"


def judge(trajectory: Sequence[Sequence[float]], goal, length: float, collided: bool = False) -> BarnOutcome:
    """The challenge's verdict on a run from its trajectory samples (t, x, y, ...), in the goal's coordinates.

    The clock starts when the robot is first ``START_RADIUS`` from its first sample (where it stood) and
    stops when it is first within ``GOAL_RADIUS`` of ``goal`` (both crossing times interpolated between
    samples, the robot moving straight between them). ``collided``: the run touched anything, which fails
    it whenever it happened. A run that never comes within the radius fails ("timeout" when its samples
    reach 100 s after the clock started).
    """
    samples = np.asarray([s[:3] for s in trajectory], dtype=float).reshape(-1, 3)
    if len(samples) == 0:
        return BarnOutcome("failed", 0.0, 0.0)
    t0 = _first_crossing(samples, samples[0, 1:3], START_RADIUS, outward=True)
    if t0 is None:  # it never moved
        t_end = float(samples[-1, 0]) - float(samples[0, 0])
        return BarnOutcome("timeout" if t_end >= TIME_LIMIT else "failed", t_end, 0.0)
    t1 = _first_crossing(samples, np.asarray(goal, dtype=float), GOAL_RADIUS, outward=False)
    if collided:
        end = t1 if t1 is not None else float(samples[-1, 0])
        return BarnOutcome("collided", min(end - t0, TIME_LIMIT), 0.0)
    if t1 is None or t1 - t0 >= TIME_LIMIT:
        elapsed = (float(samples[-1, 0]) if t1 is None else t1) - t0
        return BarnOutcome("timeout" if elapsed >= TIME_LIMIT else "failed", min(elapsed, TIME_LIMIT), 0.0)
    return BarnOutcome("succeeded", t1 - t0, score(True, t1 - t0, length))


def _first_crossing(samples: np.ndarray, centre: np.ndarray, radius: float, outward: bool) -> float | None:
    """The first time the robot's distance to ``centre`` reaches ``radius`` — leaving the circle (``outward``)
    or entering it — the robot moving straight between samples; None if it never does."""
    p = samples[:, 1:3] - centre
    f0 = float(p[0] @ p[0]) - radius * radius
    if (f0 >= 0) if outward else (f0 <= 0):
        return float(samples[0, 0])
    for k in range(len(p) - 1):
        a, d = p[k], p[k + 1] - p[k]
        qa, qb, qc = float(d @ d), 2.0 * float(a @ d), float(a @ a) - radius * radius
        disc = qb * qb - 4.0 * qa * qc
        if qa == 0.0 or disc < 0.0:
            continue
        # |a + u·d| = radius at u1 ≤ u2; inside the circle between them. Leaving from inside: u2; entering: u1.
        u = (-qb + math.sqrt(disc)) / (2 * qa) if outward else (-qb - math.sqrt(disc)) / (2 * qa)
        if 0.0 <= u <= 1.0:
            return float(samples[k, 0] + u * (samples[k + 1, 0] - samples[k, 0]))
    return None
