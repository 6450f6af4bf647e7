"""Among movers as fast as the robot (issue 26): one crossing per kind of failure the crossing suite showed.

Each world in tests/data/crossing_*.toml is a crossing of the suite's kind (scripts/make_bench_worlds.py,
CrowdNav's circle and square crossings, the robot at 1 m/s, 1 cm range noise) on which the code before
issue 26 failed in that way: it dithered, froze, walked into a closing trap, or answered a fast mover too
late. Every run must arrive without a contact (PyBullet judges), and the observer below judges the way it
got there from the loop's view and the true movers (ground truth, for the judge only).
"""

from __future__ import annotations

import math
from pathlib import Path

from rna_bullet.episode import run
from rna_bullet.world import load_world

DATA = Path(__file__).resolve().parent / "data"


class Judge:
    """Per control tick: the evasive decisions' side of the straight way to the goal, the longest stretch the
    robot stood still (and whether it was evading then), and when each true mover was first reported moving."""

    def __init__(self, world):
        self.world, self.goal = world, world.grid.center(world.goal_cell)
        self.last, self.side, self.side_changes = None, 0, 0
        self.still_since, self.longest_still, self.longest_evading = None, 0.0, 0.0
        self.first_report: dict[int, float] = {}

    def on_tick(self, view) -> None:
        d = view.decision
        if d is not None and d is not self.last:
            self.last = d
            if d.status == "move" and d.next_cell is not None and (d.evaded or getattr(d, "timed", False)):
                (nx, ny), (x, y) = self.world.grid.center(d.next_cell), view.pose[:2]
                cross = (self.goal[0] - x) * (ny - y) - (self.goal[1] - y) * (nx - x)
                side = (cross > 1e-9) - (cross < -1e-9)
                if side:
                    self.side_changes += self.side not in (0, side)
                    self.side = side
        if abs(view.velocity[0]) < 0.05:
            self.still_since = view.t if self.still_since is None else self.still_since
            stood = view.t - self.still_since
            self.longest_still = max(self.longest_still, stood)
            if d is not None and d.evaded:
                self.longest_evading = max(self.longest_evading, stood)
        else:
            self.still_since = None
        for k, m in enumerate(self.world.movers):
            p = m.position(view.t)
            if k not in self.first_report and any(math.dist(tr.position_at(view.t), p) < 0.3 for tr in view.tracks):
                self.first_report[k] = view.t

    def on_end(self, view, result) -> None:
        pass


def crossing(name: str):
    world = load_world(DATA / f"crossing_{name}.toml")
    judge = Judge(world)
    result = run(world, planner="rna", observers=[judge])
    assert result.status == "arrived", (result.status, result.message)
    assert not result.collisions and result.extras["min_mover_distance"] > 0.0
    return result, judge


def test_the_evasion_commits_to_a_side_instead_of_flipping_at_every_decision():
    """Two movers cut the robot's way; its escapes went to one side and the other in turn (7 changes of side,
    then the time limit, before). A timed plan is kept while it is predicted clear, and a new one pays a
    second of hysteresis to take another first step: at most two changes of side, and the result counts them
    as the judge does."""
    result, judge = crossing("dithering")
    assert judge.side_changes <= 2, judge.side_changes
    assert result.extras["evasion_side_changes"] == judge.side_changes


def test_a_robot_waiting_for_a_gap_goes_when_the_gap_comes():
    """A crossing that the code before waited at for 3.5 s on end, and never crossed (the time limit): the timed
    plan waits for the gap it predicts and then drives through it. It arrives within 15 s and never stands
    still for 2 s."""
    result, judge = crossing("freezing")
    assert result.sim_time <= 15.0, result.sim_time
    assert judge.longest_still < 2.0, judge.longest_still


def test_no_step_leads_into_a_place_every_way_out_of_which_collides():
    """Each step predicted clear on its own led the robot, 20 s in, into a cell where every way out was
    predicted to collide, and it stood evading there for 0.8 s until a mover walked into it. A plan now ends
    only where the robot can stop, clear for the whole horizon: it never stands evading for half a second."""
    _, judge = crossing("closing_trap")
    assert judge.longest_evading < 0.5, judge.longest_evading


def test_a_fast_mover_in_view_from_the_first_scan_is_answered_in_time():
    """A mover at 1.5 m/s, in view from the first scan 1.2 m away, crosses just ahead of the robot, which drives
    off at once: reported moving after 0.7 s, it had reached the robot (0.7 s into the run). A fast clear mover
    is confirmed on its fourth centre: reported within 0.45 s, and the robot lets it pass."""
    _, judge = crossing("late_answer")
    assert judge.first_report.get(0, math.inf) <= 0.45, judge.first_report
