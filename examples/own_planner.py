"""A planner of one's own, registered by name and run like the built-in ones in both modes.

    python examples/own_planner.py [WORLD]

``greedy`` steps to the free neighbour cell nearest the goal (straight-line distance)
that it has not stood on yet, and waits when there is none: no look-ahead, no movers
(it ignores them), so it is no match for RNA; it shows the interface only
(rna_bullet.planning.base.Planner: memory grid + robot cell + goal + tracks → Decision).
"""

import math
import sys

import rna_bullet
from rna_bullet.grid import moves
from rna_bullet.planning.base import OCCUPIED, Decision
from rna_bullet.world import resolve_world_path


class GreedyPlanner:
    name = "greedy"

    def __init__(self, config, true_static=None):
        self.config, self.visited = config, set()

    def decide(self, memory, robot_cell, goal_cell, movers, t, heading=None, position=None):
        if robot_cell == goal_cell:
            return Decision("arrived", None)
        self.visited.add(robot_cell)
        nx, ny = memory.shape
        free = [(robot_cell[0] + di, robot_cell[1] + dj) for di, dj in moves(self.config.neighbourhood)]
        free = [c for c in free if 0 <= c[0] < nx and 0 <= c[1] < ny and memory[c] != OCCUPIED and c not in self.visited]
        if not free:
            return Decision("wait", None)
        best = min(free, key=lambda c: math.dist(c, goal_cell))
        return Decision("move", best, path=(robot_cell, best), subgoal=goal_cell)


rna_bullet.register_planner("greedy", GreedyPlanner, description="the free neighbour nearest the goal")
world = rna_bullet.load_world(resolve_world_path(sys.argv[1] if len(sys.argv) > 1 else "open_field"))
for mode in ("grid", "physics"):
    print(rna_bullet.run(world, planner="greedy", mode=mode).summary_line())
