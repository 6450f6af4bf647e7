"""Write the shipped worlds (rna_bullet/worlds/*.toml) from fixed designs and fixed seeds.

    python scripts/make_worlds.py            # rewrite the shipped worlds

Every world is checked as it is written: it loads, and the goal is reachable
from the start on the true grid (8-connected, no corner cutting).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.ndimage import label

from rna_bullet.grid import allowed_moves
from rna_bullet.world import SHIPPED_WORLDS, Box, Cylinder, Mover, World, load_world, save_world, static_occupancy


def rect(x0: float, y0: float, x1: float, y1: float, height: float = 1.0) -> Box:
    """A box spanning [x0, x1] × [y0, y1]."""
    return Box(center=((x0 + x1) / 2, (y0 + y1) / 2), size=(abs(x1 - x0), abs(y1 - y0)), height=height)


def reachable(world: World) -> bool:
    """Is the goal cell connected to the start cell on the true static grid (8-connected, no corner cuts)?"""
    occ = static_occupancy(world)
    seen = np.zeros_like(occ)
    seen[world.start_cell] = True
    frontier = [world.start_cell]
    moves = allowed_moves(occ, world.robot.neighbourhood)
    while frontier:
        nxt = []
        for i, j in frontier:
            for di, dj, _, ok in moves:
                a, b = i + di, j + dj
                if ok[i, j] and not seen[a, b]:
                    seen[a, b] = True
                    nxt.append((a, b))
        frontier = nxt
    return bool(seen[world.goal_cell])


def open_field() -> World:
    return World(
        name="open_field",
        description="An empty field: the straight run, the reference for path length.",
        size=(12.0, 12.0),
        start=(1.25, 1.25),
        goal=(10.75, 10.75),
    )


def clutter(seed: int = 7, density: float = 0.12, size=(16.0, 16.0), name="clutter") -> World:
    """Random boxes and cylinders on the 0.5 m grid, away from start and goal."""
    rng = np.random.default_rng(seed)
    start, goal = (1.25, 1.25), (size[0] - 1.25, size[1] - 1.25)
    boxes, cylinders = [], []
    occupied_area = 0.0
    target = density * size[0] * size[1]
    while occupied_area < target:
        x, y = rng.uniform(1.0, size[0] - 1.0), rng.uniform(1.0, size[1] - 1.0)
        if min(np.hypot(x - start[0], y - start[1]), np.hypot(x - goal[0], y - goal[1])) < 2.0:
            continue
        if rng.random() < 0.65:
            w, h = rng.choice([0.5, 1.0, 1.5]), rng.choice([0.5, 1.0, 1.5])
            cx, cy = round(x * 2) / 2 + (w / 2) % 0.5, round(y * 2) / 2 + (h / 2) % 0.5
            boxes.append(Box(center=(cx, cy), size=(float(w), float(h))))
            occupied_area += w * h
        else:
            r = float(rng.choice([0.2, 0.3, 0.4]))
            cylinders.append(Cylinder(center=(round(x * 2) / 2 + 0.25, round(y * 2) / 2 + 0.25), radius=r))
            occupied_area += np.pi * r * r
    return World(
        name=name,
        description=f"Random boxes and cylinders, {int(density * 100)}% of the field (seed {seed}).",
        size=size,
        start=start,
        goal=goal,
        boxes=tuple(boxes),
        cylinders=tuple(cylinders),
    )


def corridor() -> World:
    """A zig-zag corridor 1.5 m wide: along the bottom, back along the middle, out along the top."""
    boxes = (rect(0.0, 1.5, 13.5, 2.0), rect(2.5, 3.5, 16.0, 4.0))
    return World(
        name="corridor",
        tags=("trap",),
        description="A zig-zag corridor 1.5 m wide; the goal lies just above the start, 30 m of driving away.",
        size=(16.0, 5.5),
        start=(1.25, 0.75),
        goal=(1.25, 4.75),
        boxes=boxes,
    )


def u_trap() -> World:
    """A U-shaped wall open toward the robot, wider and deeper than the visual domain, between it and the goal."""
    boxes = (
        rect(5.0, 4.0, 5.5, 13.0),  # the bottom of the U, facing the start
        rect(5.5, 4.0, 9.5, 4.5),
        rect(5.5, 12.5, 9.5, 13.0),
    )
    return World(
        name="u_trap",
        description="A U-shaped trap 9 m across and 4.5 m deep, open toward the robot: wider than the 6.5 m visual domain.",
        tags=("trap",),
        size=(24.0, 17.0),
        start=(22.75, 8.25),
        goal=(1.75, 8.25),
        boxes=boxes,
    )


def rooms() -> World:
    """Three by two rooms with 1 m doors, not on the straight line."""
    t = 0.5
    boxes = [
        rect(6.5, 0.0, 6.5 + t, 3.0), rect(6.5, 4.0, 6.5 + t, 14.0 - 3.5),
        rect(13.5, 3.5, 13.5 + t, 9.5), rect(13.5, 10.5, 13.5 + t, 14.0), rect(13.5, 0.0, 13.5 + t, 2.5),
        rect(0.0, 7.0, 2.5, 7.0 + t), rect(3.5, 7.0, 6.5, 7.0 + t),
        rect(7.0, 7.0, 11.5, 7.0 + t), rect(12.5, 7.0, 13.5, 7.0 + t),
        rect(14.0, 7.0, 16.0, 7.0 + t), rect(17.0, 7.0, 20.0, 7.0 + t),
        rect(6.5, 11.5, 6.5 + t, 14.0),
    ]
    return World(
        name="rooms",
        tags=("trap",),
        description="Six rooms joined by 1 m doors; the way to the goal zig-zags through three of them.",
        size=(20.0, 14.0),
        start=(1.25, 1.25),
        goal=(18.75, 12.75),
        boxes=tuple(boxes),
    )


def maze(seed: int = 3, nx: int = 8, ny: int = 6, name: str = "maze", tags=("trap",)) -> World:
    """A perfect maze (recursive backtracker) of 1 m corridors and 0.5 m walls."""
    rng = np.random.default_rng(seed)
    pitch, wall = 1.5, 0.5
    right = np.ones((nx, ny), dtype=bool)  # wall on the east side of maze cell (i, j)
    top = np.ones((nx, ny), dtype=bool)
    seen = np.zeros((nx, ny), dtype=bool)
    stack = [(0, 0)]
    seen[0, 0] = True
    while stack:
        i, j = stack[-1]
        options = [(a, b) for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)) if 0 <= a < nx and 0 <= b < ny and not seen[a, b]]
        if not options:
            stack.pop()
            continue
        a, b = options[rng.integers(len(options))]
        if a == i + 1:
            right[i, j] = False
        elif a == i - 1:
            right[a, b] = False
        elif b == j + 1:
            top[i, j] = False
        else:
            top[a, b] = False
        seen[a, b] = True
        stack.append((a, b))
    corridor = pitch - wall
    size = (nx * pitch - wall, ny * pitch - wall)  # the boundary walls close the maze
    boxes = []
    for i in range(nx):
        for j in range(ny):
            x0, y0 = i * pitch, j * pitch
            if right[i, j] and i < nx - 1:
                boxes.append(rect(x0 + corridor, y0, x0 + pitch, y0 + corridor))
            if top[i, j] and j < ny - 1:
                boxes.append(rect(x0, y0 + corridor, x0 + corridor, y0 + pitch))
            if i < nx - 1 and j < ny - 1:  # the post where four walls may meet
                boxes.append(rect(x0 + corridor, y0 + corridor, x0 + pitch, y0 + pitch))
    return World(
        name=name,
        description=f"{'An' if str(nx).startswith('8') or nx in (11, 18) else 'A'} {nx}x{ny} perfect maze of 1 m corridors (seed {seed}).",
        tags=tuple(tags),
        size=size,
        start=(0.75, 0.75),
        goal=(size[0] - 0.75, size[1] - 0.75),
        boxes=tuple(boxes),
    )


def crossing() -> World:
    """Two movers cut the straight line from start to goal, back and forth."""
    movers = (
        Mover(radius=0.3, path=((6.0, 1.0), (6.0, 9.0)), speed=0.4, mode="pingpong", phase=0.5),
        Mover(radius=0.3, path=((10.5, 9.0), (10.5, 1.0)), speed=0.35, mode="pingpong", phase=13.0),
    )
    return World(
        name="crossing",
        description="Two movers pace across the straight line to the goal.",
        tags=("dynamic",),
        size=(16.0, 10.0),
        start=(1.25, 5.25),
        goal=(14.75, 5.25),
        movers=movers,
    )


def dynamic_dense() -> World:
    """Five movers in a 10 m square, several in the visual domain at once, and a few boxes."""
    movers = (
        Mover(radius=0.25, path=((5.0, 2.0), (5.0, 11.0)), speed=0.35, phase=0.0),
        Mover(radius=0.25, path=((8.0, 11.0), (8.0, 2.0)), speed=0.3, phase=3.0),
        Mover(radius=0.3, path=((3.0, 8.5), (13.0, 8.5)), speed=0.35, phase=4.0),
        Mover(radius=0.25, path=((11.0, 3.0), (14.0, 6.0), (11.0, 9.0)), speed=0.3, mode="loop", phase=0.0),
        Mover(radius=0.3, path=((13.0, 4.5), (3.0, 4.5)), speed=0.3, phase=6.0),
    )
    boxes = (rect(6.0, 6.0, 7.0, 7.0), rect(10.0, 10.5, 11.0, 12.0), rect(2.0, 10.5, 3.5, 11.0))
    return World(
        name="dynamic_dense",
        description="Five movers on crossing lines and a loop; several are in view at once.",
        tags=("dynamic",),
        size=(16.0, 13.0),
        start=(1.25, 1.25),
        goal=(14.75, 11.75),
        boxes=boxes,
        movers=movers,
    )


def default() -> World:
    """The demo: walls with gaps, clutter and two movers, about a minute and a half of driving."""
    boxes = (
        rect(5.0, 0.0, 5.5, 6.0),
        rect(5.0, 7.5, 5.5, 10.0),
        rect(9.0, 3.0, 9.5, 11.0),
        rect(12.0, 2.0, 14.0, 3.0),
        rect(13.5, 6.0, 14.0, 11.0),
        rect(2.0, 9.0, 3.0, 11.5),
        rect(16.0, 8.0, 17.5, 9.0),
    )
    cylinders = (Cylinder(center=(7.25, 3.25), radius=0.35), Cylinder(center=(11.25, 9.75), radius=0.4), Cylinder(center=(16.75, 4.25), radius=0.3))
    movers = (
        Mover(radius=0.3, path=((7.25, 5.0), (7.25, 12.5)), speed=0.35, phase=3.0),
        Mover(radius=0.3, path=((10.0, 1.5), (19.0, 1.5), (19.0, 5.5), (10.0, 5.5)), speed=0.4, mode="loop", phase=4.0),  # clear of the wall at y >= 6
    )
    return World(
        name="default",
        description="Mixed static and dynamic: two walls to get around, clutter, a pacing and a circling mover.",
        tags=("dynamic", "trap"),
        size=(20.0, 14.0),
        start=(1.25, 1.25),
        goal=(18.25, 12.75),
        boxes=boxes,
        cylinders=cylinders,
        movers=movers,
    )


SHIPPED = (open_field, clutter, corridor, u_trap, rooms, maze, crossing, dynamic_dense, default)


def main(out_dir: Path = SHIPPED_WORLDS) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    for make in SHIPPED:
        world = make()
        path = save_world(world, out_dir / f"{world.name}.toml")
        loaded = load_world(path)
        if not reachable(loaded):
            print(f"{path}: goal not reachable from start", file=sys.stderr)
            return 1
        n = int(label(static_occupancy(loaded))[1])
        print(f"{path}: {len(loaded.boxes)} boxes, {len(loaded.cylinders)} cylinders, {len(loaded.movers)} movers, {n} obstacle blobs")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else SHIPPED_WORLDS))
