"""Safe among moving obstacles, in physics: one scene per kind of failure seen in the dynamic benchmark.

Each scene is built so that the dangerous moment really happens (checked from the
run: the robot was waiting, or turning on the spot, when the mover came close),
and the run must end without any contact (PyBullet judges) for every planner
that shares the avoidance loop.
"""

from __future__ import annotations

import math

import pytest

from rna_bullet.episode import run
from rna_bullet.world import world_from_dict

PLANNERS = ("rna", "dstar-lite")


class Watch:
    """An observer: per control tick, the true distance from the robot's footprint to each mover's disc,
    and what the robot did (the decision's status, whether it was turning on the spot); and per mover, the
    ticks at which the robot tracked it (a reported mover within 0.3 m of its true centre)."""

    def __init__(self):
        self.ticks: list[tuple[float, str, bool, list[float]]] = []
        self.tracked: list[list[float]] = []

    def on_tick(self, view) -> None:
        x, y, _ = view.pose
        truth = [m.position(view.t) for m in view.world.movers]  # ground truth, to judge the scene
        gaps = [math.hypot(mx - x, my - y) - m.radius - view.robot_radius
                for m, (mx, my) in zip(view.world.movers, truth)]
        v, omega = view.velocity
        status = view.decision.status if view.decision is not None else "none"
        self.ticks.append((view.t, status, abs(v) < 0.05 and abs(omega) > 0.5, gaps))
        self.tracked += [[] for _ in range(len(truth) - len(self.tracked))]
        for k, (mx, my) in enumerate(truth):
            if any(math.dist(tr.position_at(view.t), (mx, my)) < 0.3 for tr in view.tracks):
                self.tracked[k].append(view.t)

    def on_end(self, view, result) -> None:
        pass


def scene(**extra):
    base = {"size": [12.0, 10.0], "start": [2.25, 5.25], "goal": [10.25, 5.25], "start_yaw": 0.0, "time_limit": 40.0}
    base.update(extra)
    return world_from_dict(base, file="test_dynamic_safety")


#: A 5 m x 5 m room (x 1-6, y 2-7, walls 0.3 m) whose only door (y 4-5, east wall) a mover keeps blocked,
#: pacing in it: the robot in the room has to wait there.
ROOM = [
    {"center": [3.5, 2.15], "size": [5.0, 0.3]}, {"center": [3.5, 6.85], "size": [5.0, 0.3]},
    {"center": [1.15, 4.5], "size": [0.3, 4.4]},
    {"center": [5.85, 3.15], "size": [0.3, 1.7]}, {"center": [5.85, 5.85], "size": [0.3, 1.7]},
]
DOOR_KEEPER = {"radius": 0.3, "path": [[5.5, 4.5], [6.9, 4.5]], "speed": 0.25, "mode": "pingpong"}


def waiting_scene():
    """In the room, waiting for the door, a mover drives straight at the robot along its row."""
    return scene(start=[2.25, 4.25], goal=[9.25, 4.25], box=ROOM, mover=[
        DOOR_KEEPER, {"radius": 0.3, "path": [[5.0, 4.25], [1.9, 4.25]], "speed": 0.25, "mode": "pingpong", "phase": 0.0}])


def pincer_scene():
    """In the room, waiting for the door, two movers close in on the robot along its row from opposite sides."""
    return scene(start=[3.25, 4.25], goal=[9.25, 4.25], box=ROOM, mover=[
        DOOR_KEEPER,
        {"radius": 0.3, "path": [[5.1, 4.4], [1.9, 4.4]], "speed": 0.3, "mode": "pingpong", "phase": 0.0},
        {"radius": 0.3, "path": [[1.9, 4.1], [5.1, 4.1]], "speed": 0.3, "mode": "pingpong", "phase": 0.0}])


def behind_scene():
    """The robot faces north with its goal due east: it must turn on the spot by 90° (backing does not
    help), while a mover comes up from behind along its axis, its disc 0.8 m off at the start."""
    return scene(start=[3.25, 5.25], start_yaw=90.0, goal=[10.25, 5.25], mover=[
        {"radius": 0.3, "path": [[3.25, 1.0], [3.25, 9.5]], "speed": 0.35, "mode": "pingpong", "phase": 2.98}])


def outcome(world, planner):
    watch = Watch()
    res = run(world, planner=planner, observers=[watch])
    return res, watch


def no_contact(res) -> None:
    assert res.collisions == () and res.status in ("arrived", "timeout"), res.summary_line()
    assert res.min_clearance > 0.0


@pytest.mark.parametrize("planner", PLANNERS)
def test_a_mover_driving_straight_at_a_waiting_robot_never_touches_it(planner):
    res, watch = outcome(waiting_scene(), planner)
    no_contact(res)
    assert any(status == "wait" and gaps[1] < 1.0 for _, status, _, gaps in watch.ticks), \
        "the mover never came within 1 m of the robot while it waited: the scene tests nothing"


def test_a_mover_arriving_from_behind_while_the_robot_turns_on_the_spot_never_touches_it():
    res, watch = outcome(behind_scene(), "rna")
    no_contact(res)
    assert any(turning and gaps[0] < 0.6 for _, _, turning, gaps in watch.ticks), \
        "the mover never came within 0.6 m while the robot turned on the spot: the scene tests nothing"
    near = [t for t, _, _, gaps in watch.ticks if gaps[0] < 0.6]
    assert any(near[0] - 0.5 <= t <= near[-1] for t in watch.tracked[0]), \
        "the robot never tracked the mover as it came near: its safety was luck"


def test_two_movers_closing_in_from_opposite_sides_never_touch_the_robot():
    res, watch = outcome(pincer_scene(), "rna")
    no_contact(res)
    assert any(gaps[1] < 1.0 and gaps[2] < 1.0 for _, _, _, gaps in watch.ticks), \
        "the two movers were never both within 1 m of the robot: the scene tests nothing"


def test_the_benchmark_run_where_the_robot_turned_to_and_fro_as_a_mover_came_along_its_row_ends_untouched():
    """movers_01 with a noisy lidar (σ 2 cm, 5 % dropout), seed 2: before waiting was checked like moving,
    the robot chose a different side-step on every scan, turning on the spot, until the mover hit it (19 s)."""
    from rna_bullet.episode import RunConfig
    from rna_bullet.world import SHIPPED_WORLDS, load_world

    world = load_world(SHIPPED_WORLDS / "bench" / "dynamic" / "movers_01.toml")
    res = run(world, planner="rna", seed=2, config=RunConfig(range_sigma=0.02, dropout=0.05))
    no_contact(res)
    assert res.predicted_collisions >= 1
