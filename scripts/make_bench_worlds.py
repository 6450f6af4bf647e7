"""Write the benchmark suite (rna_bullet/worlds/bench/*.toml) from fixed seeds.

    python scripts/make_bench_worlds.py            # rewrite the suite
    python scripts/make_bench_worlds.py OUT_DIR    # write it elsewhere

The suite (47 worlds) reuses the generators of scripts/make_worlds.py (clutter, maze, rooms,
u_trap, crossing, dynamic_dense) and adds a few parameterised ones (U-traps of
several sizes, grids of rooms with random doors, random movers over a field),
turned to several orientations. Every world is tagged with its category
(clutter, u_trap, rooms, maze, dynamic) and checked as it is written: it loads,
and the goal is reachable from the start on the true grid. A generated world
that is not reachable (dense clutter can close the way) is replaced by the next
seed of the same generator, and the seed actually used is in its description:
nothing is tuned by hand.

The crossing suite (rna_bullet/worlds/bench/crossing/*.toml, category "crossing") holds
N_CROSSING crossings of CrowdNav's two scenarios, circle and square crossing, in turn: 3-8
scripted movers at 0.5-1.5 times the robot's 1 m/s, radii 0.2-0.4 m, walking straight there
and back, the robot crossing a 4 m circle within 25 s with a 1 cm noisy lidar (see
crossing_world for the recipe and the rules a draw must keep).

The dynamic suite (rna_bullet/worlds/bench/dynamic/*.toml, category "movers" and
"dynabarn") holds worlds made for moving obstacles: 4 to 10 scripted movers
on pingpong segments and closed loops (triangles, rectangles) at 0.15-0.4 m/s,
radii 0.2-0.45 m, crossing the start-goal corridor and each other, each
keeping 1.6 m from the start and the goal and 0.6 m from every static obstacle
(walls included) so that waiting or stepping aside is always possible; and
DynaBARN-style worlds: BARN grids (../shared/benchmarks/barn/grid_files, every
21st in numerical order) with 2-4 movers on free lanes. Without the BARN files
the DynaBARN worlds present are left as they are.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import make_worlds as mw  # the shipped worlds' generators

from rna_bullet.world import (
    SHIPPED_WORLDS,
    Mover,
    RobotConfig,
    SensorConfig,
    StaticGeometry,
    World,
    box_cell_overlap,
    disc_cell_overlap,
    load_world,
    save_world,
    static_occupancy,
)

BENCH_DIR = SHIPPED_WORLDS / "bench"
DYNAMIC_SUBDIR = "dynamic"  # the dynamic suite, beside the suite: BENCH_DIR / DYNAMIC_SUBDIR
BARN_GRIDS = Path(__file__).resolve().parents[1] / ".." / "shared" / "benchmarks" / "barn" / "grid_files"
FIELD_MAX = 24.0  # every world fits in 24 x 24 m (the shipped U-trap is 24 m wide)


# --------------------------------------------------------------------------- transforms


def _rot_pt(p, size):
    """(x, y) turned 90° counter-clockwise about the field: the field (W, H) becomes (H, W)."""
    return (size[1] - p[1], p[0])


def rotate90(world: World, times: int = 1) -> World:
    """The world turned by ``times`` quarter turns counter-clockwise (start, goal, obstacles and movers)."""
    for _ in range(times % 4):
        s = world.size
        world = dataclasses.replace(
            world,
            size=(s[1], s[0]),
            start=_rot_pt(world.start, s),
            goal=_rot_pt(world.goal, s),
            start_yaw=None if world.start_yaw is None else world.start_yaw + 90.0,
            boxes=tuple(dataclasses.replace(b, center=_rot_pt(b.center, s), size=(b.size[1], b.size[0])) for b in world.boxes),
            cylinders=tuple(dataclasses.replace(c, center=_rot_pt(c.center, s)) for c in world.cylinders),
            movers=tuple(dataclasses.replace(m, path=tuple(_rot_pt(q, s) for q in m.path)) for m in world.movers),
        )
    return world


def mirror_x(world: World) -> World:
    """The world mirrored left to right."""
    w = world.size[0]

    def f(p):
        return (w - p[0], p[1])

    return dataclasses.replace(
        world,
        start=f(world.start),
        goal=f(world.goal),
        start_yaw=None if world.start_yaw is None else 180.0 - world.start_yaw,
        boxes=tuple(dataclasses.replace(b, center=f(b.center), yaw=-b.yaw) for b in world.boxes),
        cylinders=tuple(dataclasses.replace(c, center=f(c.center)) for c in world.cylinders),
        movers=tuple(dataclasses.replace(m, path=tuple(f(q) for q in m.path)) for m in world.movers),
    )


def named(world: World, name: str, category: str, description: str | None = None, extra_tags=()) -> World:
    tags = (category, *[t for t in (*world.tags, *extra_tags) if t != category])
    return dataclasses.replace(world, name=name, tags=tuple(dict.fromkeys(tags)), description=description or world.description)


# --------------------------------------------------------------------------- new generators


def u_trap_sized(width: float, depth: float, inside: bool, goal_dy: float, name: str) -> World:
    """A U of inner width ``width`` (across y) and depth ``depth`` (along x), open toward the start, the goal
    behind its bottom; the start inside the U (``inside``) or 1.75 m beyond its mouth. Field 20 x 20 m."""
    t, x0, yc = 0.5, 5.0, 10.0
    y_lo, y_hi = yc - width / 2, yc + width / 2
    x_mouth = x0 + t + depth
    boxes = (
        mw.rect(x0, y_lo - t, x0 + t, y_hi + t),  # the bottom, between start and goal
        mw.rect(x0 + t, y_lo - t, x_mouth, y_lo),
        mw.rect(x0 + t, y_hi, x_mouth, y_hi + t),
    )
    sx = math.floor(x_mouth - 1.5) + 0.25 if inside else math.floor(x_mouth + 1.5) + 0.75
    return World(
        name=name,
        description=f"A U-shaped trap {width:g} m across and {depth:g} m deep, start {'inside' if inside else 'before its mouth'}.",
        tags=("u_trap", "trap"),
        size=(20.0, 20.0),
        start=(sx, 10.25),
        goal=(1.75, 10.25 + goal_dy),
        boxes=boxes,
    )


def rooms_grid(seed: int, nx: int, ny: int, room: float, name: str) -> World:
    """nx x ny rooms of side ``room`` with 0.5 m walls; a random spanning tree of 1 m doors plus a few extra."""
    rng = np.random.default_rng(seed)
    t, door = 0.5, 1.0
    # Doors between neighbouring rooms: a random spanning tree (randomised DFS), then extra doors.
    opened: set[tuple[tuple[int, int], tuple[int, int]]] = set()
    seen = {(0, 0)}
    stack = [(0, 0)]
    while stack:
        i, j = stack[-1]
        options = [(a, b) for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)) if 0 <= a < nx and 0 <= b < ny and (a, b) not in seen]
        if not options:
            stack.pop()
            continue
        nxt = options[rng.integers(len(options))]
        opened.add(tuple(sorted(((i, j), nxt))))
        seen.add(nxt)
        stack.append(nxt)
    for i in range(nx):
        for j in range(ny):
            for nb in ((i + 1, j), (i, j + 1)):
                if nb[0] < nx and nb[1] < ny and rng.random() < 0.25:
                    opened.add(((i, j), nb))
    boxes = []
    slots = np.arange(0.5, room - 2.0 + 1e-9, 0.5)  # door offsets inside a wall, clear of the crossing walls
    for i in range(nx - 1):  # vertical walls at x = room·(i+1)
        x = room * (i + 1)
        for j in range(ny):
            y0, y1 = room * j, room * (j + 1)
            if ((i, j), (i + 1, j)) in opened:
                d = y0 + float(rng.choice(slots))
                boxes += [mw.rect(x - t, y0, x, d), mw.rect(x - t, d + door, x, y1)]
            else:
                boxes.append(mw.rect(x - t, y0, x, y1))
    for j in range(ny - 1):  # horizontal walls at y = room·(j+1)
        y = room * (j + 1)
        for i in range(nx):
            x0, x1 = room * i, room * (i + 1)
            if ((i, j), (i, j + 1)) in opened:
                d = x0 + float(rng.choice(slots))
                boxes += [mw.rect(x0, y - t, d, y), mw.rect(d + door, y - t, x1, y)]
            else:
                boxes.append(mw.rect(x0, y - t, x1, y))
    boxes = [b for b in boxes if b.size[0] > 1e-9 and b.size[1] > 1e-9]
    size = (nx * room, ny * room)
    return World(
        name=name,
        description=f"{nx} x {ny} rooms of {room:g} m with 1 m doors on a random spanning tree plus extras (seed {seed}).",
        tags=("rooms",),
        size=size,
        start=(1.25, 1.25),
        goal=(size[0] - 1.75, size[1] - 1.75),
        boxes=tuple(boxes),
    )


def _mover_ok(m: Mover, occ: np.ndarray, world: World, keep_away: float) -> bool:
    """The mover's path stays in the field, off static obstacles, and away from the start and the goal."""
    grid = world.grid
    for t in np.arange(0.0, (2 if m.mode == "pingpong" else 1) * m.length / m.speed, 0.2 / m.speed):
        p = m.position(float(t))
        if not (m.radius < p[0] < world.size[0] - m.radius and m.radius < p[1] < world.size[1] - m.radius):
            return False
        if math.dist(p, world.spawn_point) < m.radius + keep_away or math.dist(p, world.goal) < m.radius + keep_away:
            return False
        if np.any(occ & disc_cell_overlap(p, m.radius + 0.1, grid)):
            return False
    return True


def with_movers(world: World, n: int, seed: int) -> World:
    """``n`` scripted movers across the start-goal line: pacing segments and, one in four, a closed loop."""
    rng = np.random.default_rng(seed)
    occ = static_occupancy(world)
    s, g = np.asarray(world.start), np.asarray(world.goal)
    along = (g - s) / np.linalg.norm(g - s)
    normal = np.array([-along[1], along[0]])
    movers: list[Mover] = []
    for k in range(n):
        for _attempt in range(2000):
            u = rng.uniform(0.2 + 0.6 * k / n, 0.2 + 0.6 * (k + 1) / n)  # spread along the line
            c = s + u * (g - s)
            radius = float(rng.choice([0.25, 0.3, 0.35]))
            speed = round(float(rng.uniform(0.2, 0.45)), 2)
            if k % 4 == 3 and _attempt < 1000:  # a loop: a triangle about a point near the line (else a segment)
                r = rng.uniform(1.0, 2.5)
                a0 = rng.uniform(0, 2 * np.pi)
                pts = [tuple(np.round(c + r * np.array([np.cos(a0 + q * 2 * np.pi / 3), np.sin(a0 + q * 2 * np.pi / 3)]), 2)) for q in range(3)]
                mode = "loop"
            else:  # a pacing segment roughly across the line
                ang = rng.uniform(-np.pi / 6, np.pi / 6)
                d = np.cos(ang) * normal + np.sin(ang) * along
                half = rng.uniform(1.5, 4.5)
                pts = [tuple(np.round(c - half * d, 2)), tuple(np.round(c + half * d, 2))]
                mode = "pingpong"
            m = Mover(radius=radius, path=tuple((float(x), float(y)) for x, y in pts), speed=speed, mode=mode)
            m = dataclasses.replace(m, phase=round(float(rng.uniform(0.0, m.length)), 2))
            if _mover_ok(m, occ, world, keep_away=1.0):
                movers.append(m)
                break
        else:
            raise RuntimeError(f"{world.name}: no room for mover {k} (seed {seed})")
    return dataclasses.replace(world, movers=tuple(movers))


def clear_lanes(world: World, margin: float = 0.15) -> World:
    """The world without the static obstacles that lie in a mover's lane (its swept disc, plus a margin)."""
    grid = world.grid
    lanes = np.zeros(grid.shape, dtype=bool)
    for m in world.movers:
        for t in np.arange(0.0, (2 if m.mode == "pingpong" else 1) * m.length / m.speed, 0.2 / m.speed):
            lanes |= disc_cell_overlap(m.position(float(t)), m.radius + margin, grid)
    boxes = tuple(b for b in world.boxes if not np.any(lanes & box_cell_overlap(b, grid)))
    cylinders = tuple(c for c in world.cylinders if not np.any(lanes & disc_cell_overlap(c.center, c.radius, grid)))
    return dataclasses.replace(world, boxes=boxes, cylinders=cylinders)


# --------------------------------------------------------------------------- the suite


def reachable_variant(make, seed: int, tries: int = 50) -> tuple[World, int]:
    """make(seed), or make(seed + 1000·k) for the first k that gives a reachable world."""
    for k in range(tries):
        world = make(seed + 1000 * k)
        if mw.reachable(world):
            return world, seed + 1000 * k
    raise RuntimeError(f"no reachable world from seed {seed} in {tries} tries")


def suite() -> list[World]:
    worlds: list[World] = []
    # Clutter: six densities, two field sizes, two seeds each.
    for d_index, density in enumerate((0.05, 0.10, 0.15, 0.20, 0.25, 0.30)):
        for rep in range(2):
            size = (14.0, 14.0) if rep == 0 else (18.0, 18.0)
            base = 100 + 10 * d_index + rep
            world, used = reachable_variant(lambda sd, size=size, density=density: mw.clutter(seed=sd, density=density, size=size), base)
            worlds.append(named(world, f"clutter_d{round(density * 100):02d}_{rep}", "clutter"))
    # U-traps: sizes, start inside or before the mouth, four orientations.
    rng = np.random.default_rng(2024)
    for k in range(8):
        width, depth = float(rng.choice([5.0, 6.0, 7.0, 8.0, 9.0])), float(rng.choice([4.0, 5.0, 6.0, 7.0, 8.0]))
        goal_dy = float(rng.choice([-3.0, -1.5, 0.0, 1.5, 3.0]))
        w = u_trap_sized(width, depth, inside=k % 2 == 0, goal_dy=goal_dy, name="u")
        worlds.append(named(rotate90(w, k % 4), f"u_trap_{k}", "u_trap"))
    worlds.append(named(mw.u_trap(), "u_trap_shipped", "u_trap"))
    # Rooms: the shipped design in two orientations, and four seeded grids of rooms.
    worlds.append(named(mw.rooms(), "rooms_shipped", "rooms"))
    worlds.append(named(mirror_x(rotate90(mw.rooms())), "rooms_shipped_turned", "rooms"))
    for k, (nx, ny, room) in enumerate(((3, 3, 6.0), (3, 2, 6.5), (4, 3, 5.0), (2, 3, 6.0))):
        worlds.append(named(rooms_grid(300 + k, nx, ny, room, "r"), f"rooms_{k}", "rooms"))
    # Mazes: six seeded perfect mazes of several sizes.
    for k, (nx, ny) in enumerate(((6, 6), (8, 6), (8, 8), (10, 8), (12, 10), (13, 13))):
        worlds.append(named(mw.maze(seed=400 + k, nx=nx, ny=ny, name="m"), f"maze_{k}", "maze"))
    # Dynamic: 1 to 6 movers over an open field and over light clutter, and the shipped two.
    for n in range(1, 7):
        open_field = World(name="f", size=(14.0, 10.0), start=(1.25, 5.25), goal=(12.75, 4.75), description="")
        w = with_movers(open_field, n, seed=500 + n)
        worlds.append(named(w, f"dynamic_open_{n}", "dynamic", f"{n} scripted movers across an open field (seed {500 + n}).", ("dynamic",)))
        size = (16.0, 12.0)
        lanes = with_movers(World(name="f", size=size, start=(1.25, 1.25), goal=(14.75, 10.75)), n, seed=700 + n)

        def cluttered(sd, lanes=lanes, size=size):
            return clear_lanes(dataclasses.replace(mw.clutter(seed=sd, density=0.12, size=size), movers=lanes.movers))

        w, used = reachable_variant(cluttered, 600 + n)
        desc = f"{n} scripted movers over 12% clutter cleared from their lanes (clutter seed {used}, movers seed {700 + n})."
        worlds.append(named(w, f"dynamic_clutter_{n}", "dynamic", desc, ("dynamic",)))
    worlds.append(named(mw.crossing(), "dynamic_crossing_shipped", "dynamic"))
    worlds.append(named(mw.dynamic_dense(), "dynamic_dense_shipped", "dynamic"))
    return worlds


# --------------------------------------------------------------------------- the dynamic suite

MOVER_SPEEDS = (0.15, 0.4)  # m/s (the robot's V_R is 0.5)
MOVER_RADII = (0.2, 0.25, 0.3, 0.35, 0.4, 0.45)
ENDPOINT_CLEARANCE = 1.6  # metres from a mover's disc to the start and the goal
STATIC_CLEARANCE = 0.6  # metres from a mover's disc to every static obstacle and wall


def lane_points(m: Mover, spacing: float = 0.05) -> np.ndarray:
    """Points along a mover's walked polyline, at most ``spacing`` apart (its whole lane)."""
    pts, _ = m._walk
    out = [np.asarray(pts[0], dtype=float)]
    for a, b in itertools.pairwise(pts):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        n = max(math.ceil(np.linalg.norm(b - a) / spacing), 1)
        out += [a + (b - a) * (k / n) for k in range(1, n + 1)]
    return np.asarray(out)


def lane_clearances(m: Mover, world: World, geometry: StaticGeometry) -> tuple[float, float]:
    """The least distance from the mover's disc along its lane to (static obstacles and walls, start and goal)."""
    pts = lane_points(m)
    static = min(geometry.distance(q) for q in pts) - m.radius
    if not world.walls:
        static = min(static, float(np.min(np.minimum(pts, np.asarray(world.size) - pts))) - m.radius)
    ends = min(float(np.min(np.hypot(*(pts - np.asarray(e)).T))) for e in (world.spawn_point, world.goal)) - m.radius
    return static, ends


def _segments(m: Mover) -> list[tuple[np.ndarray, np.ndarray]]:
    pts, _ = m._walk
    return [(np.asarray(a, dtype=float), np.asarray(b, dtype=float)) for a, b in itertools.pairwise(pts)]


def _cross(p, q, a, b) -> bool:
    """Do segments p-q and a-b intersect (properly)?"""
    def side(u, v, w):
        return (v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0])
    return side(p, q, a) * side(p, q, b) < 0 and side(a, b, p) * side(a, b, q) < 0


def lanes_cross(m: Mover, n: Mover) -> bool:
    return any(_cross(p, q, a, b) for p, q in _segments(m) for a, b in _segments(n))


def crosses_corridor(m: Mover, world: World) -> bool:
    s, g = np.asarray(world.spawn_point), np.asarray(world.goal)
    return any(_cross(p, q, s, g) for p, q in _segments(m))


def random_mover(rng: np.random.Generator, world: World, kind: str) -> Mover:
    """One mover across the start-goal line: a pingpong segment, or a triangle or rectangle loop about a point on it."""
    s, g = np.asarray(world.spawn_point), np.asarray(world.goal)
    along = (g - s) / np.linalg.norm(g - s)
    normal = np.array([-along[1], along[0]])
    c = s + rng.uniform(0.15, 0.85) * (g - s) + rng.uniform(-0.8, 0.8) * normal
    radius = float(rng.choice(MOVER_RADII))
    speed = round(float(rng.uniform(*MOVER_SPEEDS)), 2)
    if kind == "pingpong":
        ang = rng.uniform(-np.pi / 4, np.pi / 4)
        d = np.cos(ang) * normal + np.sin(ang) * along
        half = rng.uniform(1.5, 4.0)
        pts = [c - half * d, c + half * d]
    elif kind == "triangle":
        r = rng.uniform(1.2, 2.5)
        a0 = rng.uniform(0, 2 * np.pi)
        pts = [c + r * np.array([np.cos(a0 + q * 2 * np.pi / 3), np.sin(a0 + q * 2 * np.pi / 3)]) for q in range(3)]
    else:  # a rectangle, turned
        hw, hh, a0 = rng.uniform(0.8, 2.2), rng.uniform(0.8, 2.2), rng.uniform(0, np.pi)
        u, v = np.array([np.cos(a0), np.sin(a0)]), np.array([-np.sin(a0), np.cos(a0)])
        pts = [c + sx * hw * u + sy * hh * v for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    m = Mover(radius=radius, path=tuple((round(float(x), 2), round(float(y), 2)) for x, y in pts), speed=speed,
              mode="pingpong" if kind == "pingpong" else "loop")
    return dataclasses.replace(m, phase=round(float(rng.uniform(0.0, m.length)), 2))


def _clear_around(world: World, movers, margin: float) -> World:
    """The world without the static obstacles whose cells come within ``margin`` of a mover's lane (and its disc)."""
    grid = world.grid
    lanes = np.zeros(grid.shape, dtype=bool)
    for m in movers:
        for q in lane_points(m, spacing=0.1):
            lanes |= disc_cell_overlap(tuple(q), m.radius + margin, grid)
    boxes = tuple(b for b in world.boxes if not np.any(lanes & box_cell_overlap(b, grid)))
    cylinders = tuple(c for c in world.cylinders if not np.any(lanes & disc_cell_overlap(c.center, c.radius, grid)))
    return dataclasses.replace(world, boxes=boxes, cylinders=cylinders, movers=tuple(movers))


def mover_world(k: int, seed: int) -> World:
    """Dynamic world k: an open or lightly cluttered field with 4-10 movers (seeded)."""
    rng = np.random.default_rng(seed)
    n = 4 + k % 7
    w, h = float(rng.choice([12.0, 14.0, 16.0, 18.0])), float(rng.choice([10.0, 12.0, 14.0]))
    if rng.random() < 0.5:  # across the field, or corner to corner
        start, goal = (1.25, round(float(rng.uniform(2.0, h - 2.0)) * 2) / 2 + 0.25), (w - 1.25, round(float(rng.uniform(2.0, h - 2.0)) * 2) / 2 + 0.25)
    else:
        start, goal = (1.25, 1.25), (w - 1.25, h - 1.25)
    if rng.random() < 0.5:
        start, goal = goal, start
    density = float(rng.choice([0.0, 0.0, 0.05, 0.08]))
    base = mw.clutter(seed=seed, density=density, size=(w, h)) if density else World(name="f", size=(w, h), start=start, goal=goal)
    base = dataclasses.replace(base, start=start, goal=goal)
    base = dataclasses.replace(base, boxes=tuple(b for b in base.boxes if _off(b.center, max(b.size) / 2 + 0.8, start, goal)),
                               cylinders=tuple(c for c in base.cylinders if _off(c.center, c.radius + 0.8, start, goal)))
    walls_only = dataclasses.replace(base, boxes=(), cylinders=())
    geometry = StaticGeometry(walls_only)
    kinds = ("pingpong", "triangle", "pingpong", "rectangle")
    movers: list[Mover] = []
    for i in range(n):
        for _attempt in range(4000):
            m = random_mover(rng, base, kinds[i % len(kinds)])
            st, ends = lane_clearances(m, walls_only, geometry)
            if st >= STATIC_CLEARANCE and ends >= ENDPOINT_CLEARANCE and crosses_corridor(m, base):
                movers.append(m)
                break
        else:
            raise RuntimeError(f"dynamic world {k}: no room for mover {i} (seed {seed})")
    world = _clear_around(base, movers, STATIC_CLEARANCE)
    geometry = StaticGeometry(world)
    for m in world.movers:  # checked against the exact shapes, after clearing
        st, ends = lane_clearances(m, world, geometry)
        assert st >= STATIC_CLEARANCE - 1e-9 and ends >= ENDPOINT_CLEARANCE - 1e-9, (k, seed)
    if not any(lanes_cross(a, b) for a, b in itertools.combinations(world.movers, 2)):
        raise ValueError("no two lanes cross")
    if not mw.reachable(world):
        raise ValueError("not reachable")
    return world


def _off(center, reach: float, *points) -> bool:
    return all(math.dist(center, q) > reach for q in points)


def dynabarn_world(grid_file: Path, seed: int) -> World:
    """A BARN world (the importer's placement) with 2-4 movers on free lanes of the field (seeded).

    A lane is a straight segment across the field (the robot's way runs along it), grown from a random
    point both ways while the mover's disc keeps
    DYNABARN_CLEARANCE from every cylinder and wall and ENDPOINT_CLEARANCE from the start and the goal.
    """
    from rna_bullet.importers import import_map

    rng = np.random.default_rng(seed)
    world = import_map(grid_file).world
    geometry = StaticGeometry(world)
    n = int(rng.integers(2, 5))
    movers: list[Mover] = []
    for i in range(n):
        for _attempt in range(4000):
            radius = float(rng.choice((0.2, 0.25, 0.3)))
            c = np.array([rng.uniform(0.5, world.size[0] - 0.5), rng.uniform(4.5, 11.5)])
            ang = rng.uniform(-DYNABARN_LANE_ANGLE, DYNABARN_LANE_ANGLE)  # across the field: the robot's way is along y
            d = np.array([np.cos(ang), np.sin(ang)])

            def ok(q, radius=radius):
                return (geometry.distance(tuple(q)) - radius >= DYNABARN_CLEARANCE
                        and min(math.dist(q, world.spawn_point), math.dist(q, world.goal)) - radius >= ENDPOINT_CLEARANCE)

            if not ok(c):
                continue
            ends = []
            for sign in (-1.0, 1.0):
                s = 0.0
                while s < 2.5 and ok(c + sign * (s + 0.05) * d):
                    s += 0.05
                ends.append(c + sign * s * d)
            if math.dist(*ends) < 1.5:
                continue
            m = Mover(radius=radius, path=tuple((round(float(x), 2), round(float(y), 2)) for x, y in ends),
                      speed=round(float(rng.uniform(*MOVER_SPEEDS)), 2))
            m = dataclasses.replace(m, phase=round(float(rng.uniform(0.0, m.length)), 2))
            st, e = lane_clearances(m, world, geometry)
            if st >= DYNABARN_CLEARANCE - 1e-9 and e >= ENDPOINT_CLEARANCE - 1e-9:
                movers.append(m)
                break
        else:
            raise RuntimeError(f"{grid_file.name}: no free lane for mover {i} (seed {seed})")
    robot = dataclasses.replace(world.robot, visual_range=DYNABARN_VISUAL_RANGE)
    return dataclasses.replace(world, movers=tuple(movers), robot=robot)


#: BARN's 0.15 m cells with the default r = 6 give a lidar of 1.4 m: a mover closing at 0.85 m/s would be
#: in sight for 1.6 s, less than tracking needs to confirm it. r = 20 (3 m, lidar 4.4 m) is the reach the
#: 0.5 m worlds have with r = 6.
DYNABARN_VISUAL_RANGE = 20
#: Lanes run across the field (within this of the x axis): a mover pacing along a one-robot-wide passage
#: of BARN would leave the robot only following and retreating before it, never a gap to wait for.
DYNABARN_LANE_ANGLE = 0.35
#: metres from a DynaBARN mover's disc to the cylinders and walls: at 0.25 m the lidar's hits of a mover
#: reversing at its lane's end beside a wall merged with the wall's and its track was lost there.
DYNABARN_CLEARANCE = 0.4
N_MOVER_WORLDS = 52


def dynamic_suite(barn_grids: Path | None = BARN_GRIDS) -> list[World]:
    """The dynamic suite: N_MOVER_WORLDS worlds with 4-10 movers, and the DynaBARN worlds when BARN is there."""
    worlds: list[World] = []
    for k in range(N_MOVER_WORLDS):
        for attempt in range(100):
            seed = 9000 + k + 1000 * attempt
            try:
                w = mover_world(k, seed)
            except (ValueError, RuntimeError):
                continue
            break
        else:
            raise RuntimeError(f"dynamic world {k}: no valid seed")
        desc = (f"{len(w.movers)} scripted movers (pingpong and loops) across the start-goal corridor, "
                f"{STATIC_CLEARANCE:g} m off static obstacles, {ENDPOINT_CLEARANCE:g} m off start and goal (seed {seed}).")
        worlds.append(named(dataclasses.replace(w, time_limit=None), f"movers_{k:02d}", "movers", desc, ("dynamic",)))
    if barn_grids is not None and barn_grids.is_dir():
        grids = sorted(barn_grids.glob("grid_*.npy"), key=lambda q: int(q.stem.split("_")[1]))[::21]
        for k, grid in enumerate(grids):
            w = dynabarn_world(grid, seed=9500 + k)
            desc = f"{w.description}; {len(w.movers)} movers on free lanes (seed {9500 + k})"
            worlds.append(named(w, f"dynabarn_{grid.stem.split('_')[1]}", "dynabarn", desc, ("dynamic",)))
    return worlds


# --------------------------------------------------------------------------- the crossing suite

#: CrowdNav's crossing scenarios (Chen et al., "Crowd-Robot Interaction", ICRA 2019; crowd_sim.py): humans
#: start on a circle of radius 4 m and walk to the opposite point (each coordinate perturbed by up to
#: ±v_pref/2), or start anywhere in one half of a 10 m square and walk to anywhere in the other; the
#: robot crosses from (0, -4) to (0, 4). Here the humans are scripted movers walking there and back.
CROSSING_SUBDIR = "crossing"
CIRCLE_RADIUS = 4.0
SQUARE_WIDTH = 10.0
DISCOMFORT = 0.2  # CrowdNav's discomfort distance: starts and goals keep it from every other agent's
CROSSING_ROBOT_SPEED = 1.0  # m/s, CrowdNav's v_pref
CROSSING_SPEED_RATIOS = (0.5, 1.5)  # a mover's speed, in the robot's
CROSSING_RADII = (0.2, 0.4)
CROSSING_MOVERS = (3, 8)
#: metres from a mover's disc, anywhere on its lane, to the robot's at its start and at its goal: the
#: robot is not run over before its first scan, and it can stop at the goal.
LANE_GAP = 0.3
#: metres: a mover crosses the scene (a square crossing's two points may lie close together; a mover pacing a
#: short lane at 1.5 m/s would turn every second, and no constant-velocity prediction holds for one)
MIN_LANE = 4.0
CROSSING_TIME_LIMIT = 25.0  # CrowdNav's time_limit
CROSSING_SIGMA = 0.01  # 1 cm range noise
CROSSING_VISUAL_RANGE = 8  # cells of 0.5 m: the lidar reaches 6 m, 1.5 m beyond the far humans' turning points
N_CROSSING = 500
CROSSING_SEED = 26000
CROSSING_CENTRE = (7.25, 7.25)  # a cell centre; the field is 14.5 m square, open (no walls)


def _segment_gap(p, a, b) -> float:
    """Distance from point p to segment a-b."""
    p, a, b = (np.asarray(q, dtype=float) for q in (p, a, b))
    d = b - a
    u = 0.0 if not d.any() else float(np.clip(np.dot(p - a, d) / np.dot(d, d), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + u * d)))


def crossing_world(k: int, seed: int, robot_radius: float) -> World:
    """Crossing world k: a circle crossing (k even) or a square crossing (k odd) with 3-8 movers (seeded)."""
    rng = np.random.default_rng(seed)
    kind = "circle" if k % 2 == 0 else "square"
    cx, cy = CROSSING_CENTRE
    start, goal = (cx, cy - CIRCLE_RADIUS), (cx, cy + CIRCLE_RADIUS)
    n = int(rng.integers(CROSSING_MOVERS[0], CROSSING_MOVERS[1] + 1))
    agents = [(start, goal, robot_radius)]  # (start, goal, radius) of every agent placed
    movers: list[Mover] = []
    for i in range(n):
        radius = round(float(rng.uniform(*CROSSING_RADII)), 2)
        speed = round(float(rng.uniform(*CROSSING_SPEED_RATIOS)) * CROSSING_ROBOT_SPEED, 2)
        for _attempt in range(2000):
            if kind == "circle":
                a = rng.uniform(0.0, 2.0 * np.pi)
                p = np.array([CIRCLE_RADIUS * np.cos(a) + (rng.random() - 0.5) * speed,
                              CIRCLE_RADIUS * np.sin(a) + (rng.random() - 0.5) * speed])
                q = -p
            else:
                sign = -1.0 if rng.random() > 0.5 else 1.0
                p = np.array([rng.random() * SQUARE_WIDTH * 0.5 * sign, (rng.random() - 0.5) * SQUARE_WIDTH])
                q = np.array([rng.random() * SQUARE_WIDTH * 0.5 * -sign, (rng.random() - 0.5) * SQUARE_WIDTH])
            p, q = (tuple(round(float(v) + c, 2) for v, c in zip(pt, CROSSING_CENTRE)) for pt in (p, q))
            if math.dist(p, q) < MIN_LANE:
                continue
            apart = all(math.dist(e, f) >= radius + r + DISCOMFORT for s, g, r in agents for e in (p, q) for f in (s, g))
            lane = min(_segment_gap(e, p, q) for e in (start, goal)) - radius - robot_radius
            if apart and lane >= LANE_GAP:
                break
        else:
            raise RuntimeError(f"crossing world {k}: no room for mover {i} (seed {seed})")
        agents.append((p, q, radius))
        movers.append(Mover(radius=radius, path=(p, q), speed=speed, mode="pingpong"))
    what = "circle crossing (CrowdNav: start on a 4 m circle, goal opposite)" if kind == "circle" else \
        "square crossing (CrowdNav: start in one half of a 10 m square, goal in the other)"
    return World(
        name=f"crossing_{kind}_{k:03d}",
        description=f"A {what}: {n} scripted movers there and back at 0.5-1.5x the robot's 1 m/s (seed {seed}).",
        tags=("crossing", "dynamic"),
        size=(2 * cx, 2 * cy),
        start=start,
        goal=goal,
        walls=False,
        time_limit=CROSSING_TIME_LIMIT,
        robot=RobotConfig(speed=CROSSING_ROBOT_SPEED, visual_range=CROSSING_VISUAL_RANGE),
        sensor=SensorConfig(range_sigma=CROSSING_SIGMA),
        movers=tuple(movers),
    )


def crossing_suite(count: int = N_CROSSING, seed: int = CROSSING_SEED) -> list[World]:
    """The crossing suite: ``count`` worlds, circle and square crossings in turn, world k from seed + k."""
    from rna_bullet.robot_model import load_model

    radius = load_model("disc").footprint_radius
    return [crossing_world(k, seed + k, radius) for k in range(count)]


def write_suite(worlds: list[World], out_dir: Path, keep=lambda name: False) -> int:
    """Write the worlds to out_dir (stale files removed unless ``keep(name)``), each validated as written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    names = [w.name for w in worlds]
    assert len(set(names)) == len(names), "world names must be unique"
    for stale in out_dir.glob("*.toml"):
        if stale.stem not in names and not keep(stale.stem):
            stale.unlink()
    for world in worlds:
        assert world.size[0] <= FIELD_MAX and world.size[1] <= FIELD_MAX, world.name
        path = save_world(world, out_dir / f"{world.name}.toml")
        loaded = load_world(path)  # validates: endpoints off obstacles, movers off the start
        if not mw.reachable(loaded):
            print(f"{path}: goal not reachable from start", file=sys.stderr)
            return 1
        print(f"{path}: {loaded.size[0]:g}x{loaded.size[1]:g} m, {len(loaded.boxes)} boxes, "
              f"{len(loaded.cylinders)} cylinders, {len(loaded.movers)} movers")
    print(f"{len(worlds)} worlds in {out_dir}")
    return 0


def main(out_dir: Path = BENCH_DIR, barn_grids: Path | None = BARN_GRIDS) -> int:
    """The suite in out_dir, the dynamic suite in out_dir/dynamic, the crossing suite in out_dir/crossing."""
    if write_suite(suite(), out_dir):
        return 1
    barn = barn_grids is not None and barn_grids.is_dir()
    if not barn:
        print(f"{barn_grids}: no BARN grids; the DynaBARN worlds present are kept as they are", file=sys.stderr)
    if write_suite(dynamic_suite(barn_grids), out_dir / DYNAMIC_SUBDIR, keep=lambda name: not barn and name.startswith("dynabarn_")):
        return 1
    return write_suite(crossing_suite(), out_dir / CROSSING_SUBDIR)


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else BENCH_DIR))
