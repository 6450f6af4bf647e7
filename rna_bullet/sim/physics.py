"""The physics world: one PyBullet client in DIRECT mode that owns every body of a World.

It builds the ground, boundary walls, boxes, static cylinders and scripted
movers; steps at a fixed 240 Hz, moving the movers kinematically as the pure
function of time of docs/world-format.md; reports robot contacts under the bodies' names
in the world's terms; and measures the robot's clearance. Ground truth lives
here and only here: the navigator sees the world through the lidar alone.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Self

import numpy as np
import pybullet as p

from ..constants import DISCOMFORT_DISTANCE, PHYSICS_HZ, SCENE_COLOURS, WALL_THICKNESS
from ..robot_model import RobotModel
from ..world import StaticGeometry, World, wall_boxes
from .robot import DiffDrive

DT = 1.0 / PHYSICS_HZ
SOLVER_ITERATIONS = 20
#: Physics steps of mover positions computed in one vectorised call per mover (1 s: the call's overhead is
#: then a fraction of a microsecond per step).
MOVER_BATCH = 240
#: A contact point counts when its distance (getContactPoints field 8) is at most this: touching or overlapping.
CONTACT_DISTANCE = 0.0
#: Metres between two measured points of the edges of a footprint that is not a disc (min_clearance).
OUTLINE_STEP = 0.005


def _outline_points(polygon: np.ndarray, step: float) -> np.ndarray:
    """The polygon's vertices and points along its edges at most ``step`` apart, (N, 2)."""
    out = []
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0)):
        n = max(1, math.ceil(float(np.hypot(*(b - a))) / step))
        out.append(a + np.linspace(0.0, 1.0, n, endpoint=False)[:, None] * (b - a))
    return np.vstack(out)


@dataclass(frozen=True)
class Contact:
    """A contact between the robot and a body other than the ground (`collisions` of docs/results.md)."""

    t: float
    body: str  # "box[3]", "cylinder[0]", "mover[1]" or "wall"
    position: tuple[float, float]

    def to_json(self) -> dict:
        return {"t": round(self.t, 6), "body": self.body, "position": [round(self.position[0], 6), round(self.position[1], 6)]}


class Simulation:
    """A World built in its own PyBullet client (DIRECT), stepped at 240 Hz."""

    def __init__(self, world: World, geometry: RobotModel | None = None):
        """``geometry``: the robot, by default the world's ``[robot] model``; another one is refused, so a
        run never drives a robot the world file does not name."""
        if geometry is not None and geometry.urdf != world.robot_model.urdf:
            raise ValueError(f"the world's robot is {world.robot.model!r} ({world.robot_model.urdf.name}), "
                             f"not {geometry.urdf.name}: a run drives the robot its world file names")
        geometry = geometry or world.robot_model
        self.world = world
        self.client = p.connect(p.DIRECT)
        self.t = 0.0
        self.steps = 0
        self.stepping_seconds = 0.0  # wall seconds inside stepSimulation (the rest of step() is bookkeeping)
        self.names: dict[int, str] = {}
        try:
            p.resetSimulation(physicsClientId=self.client)
            p.setGravity(0, 0, -9.81, physicsClientId=self.client)
            p.setTimeStep(DT, physicsClientId=self.client)
            # 20 constraint-solver iterations (PyBullet's default is 50) hold two wheels and two casters
            # on flat ground as well, at 8 % less time per step (measured with scripts/bench_loop.py).
            p.setPhysicsEngineParameter(numSolverIterations=SOLVER_ITERATIONS, physicsClientId=self.client)
            self.ground_id = self._build_ground()
            self._build_walls()
            self._build_static()
            self.mover_ids = [self._build_mover(k) for k in range(len(world.movers))]
            self._batch: list = []  # mover positions of MOVER_BATCH steps from _batch_start on (_movers_at_step)
            self._batch_start = 0
            self._mover_radii = [m.radius for m in world.movers]
            self._place_movers(0.0)
            x, y = world.spawn_point
            self.robot = DiffDrive(self.client, (x, y), math.radians(world.spawn_yaw), geometry)
            p.performCollisionDetection(physicsClientId=self.client)
        except Exception:
            p.disconnect(self.client)
            raise
        self._static_geometry = StaticGeometry(world)
        outline = geometry.outline
        # A footprint that is not a disc is measured by its outline: the polygon's vertices and its edges every
        # OUTLINE_STEP metres, in the base frame (the measure is then at most OUTLINE_STEP / 2 too large).
        self._outline = None if outline.kind == "disc" else _outline_points(outline.polygon(), OUTLINE_STEP)
        self._reach = outline.circumscribed_radius
        x, y, yaw = self.robot.pose()
        self._static_probe = (x, y, self._static_geometry.distance((x, y))) if self._outline is None else \
            (x, y, yaw, self._outline_distance((x, y, yaw)))
        self.min_mover_gap = math.inf  # the least gap between the footprint and a mover since t = 0, kept by step()
        self.discomfort_steps = 0  # steps ended closer than DISCOMFORT_DISTANCE to a mover
        self.min_clearance = self.clearance()  # the smallest clearance since t = 0, kept by step()

    # ------------------------------------------------------------------ building

    def _body(self, shape: int, half: tuple[float, float, float] | None, radius: float, height: float, pos, yaw: float, kind: str):
        c = self.client
        if shape == p.GEOM_BOX:
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=SCENE_COLOURS[kind], physicsClientId=c)
        else:
            col = p.createCollisionShape(p.GEOM_CYLINDER, radius=radius, height=height, physicsClientId=c)
            vis = p.createVisualShape(p.GEOM_CYLINDER, radius=radius, length=height, rgbaColor=SCENE_COLOURS[kind], physicsClientId=c)
        return p.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=col,
            baseVisualShapeIndex=vis,
            basePosition=pos,
            baseOrientation=p.getQuaternionFromEuler((0.0, 0.0, yaw)),
            physicsClientId=c,
        )

    def _build_ground(self) -> int:
        sx, sy = self.world.size
        c = self.client
        col = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c)
        vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=(sx / 2 + WALL_THICKNESS, sy / 2 + WALL_THICKNESS, 0.001), rgbaColor=SCENE_COLOURS["ground"], physicsClientId=c
        )
        gid = p.createMultiBody(0.0, col, vis, basePosition=(sx / 2, sy / 2, 0.0), physicsClientId=c)
        p.changeDynamics(gid, -1, lateralFriction=1.0, physicsClientId=c)
        self.names[gid] = "ground"
        return gid

    def _build_walls(self) -> None:
        for w in wall_boxes(self.world):
            half = (w.size[0] / 2, w.size[1] / 2, w.height / 2)
            self.names[self._body(p.GEOM_BOX, half, 0, w.height, (w.center[0], w.center[1], w.height / 2), 0.0, "wall")] = "wall"

    def _build_static(self) -> None:
        for k, b in enumerate(self.world.boxes):
            half = (b.size[0] / 2, b.size[1] / 2, b.height / 2)
            bid = self._body(p.GEOM_BOX, half, 0, b.height, (b.center[0], b.center[1], b.height / 2), math.radians(b.yaw), "box")
            self.names[bid] = f"box[{k}]"
        for k, cyl in enumerate(self.world.cylinders):
            bid = self._body(p.GEOM_CYLINDER, None, cyl.radius, cyl.height, (cyl.center[0], cyl.center[1], cyl.height / 2), 0.0, "cylinder")
            self.names[bid] = f"cylinder[{k}]"

    def _build_mover(self, k: int) -> int:
        m = self.world.movers[k]
        x, y = m.position(0.0)
        bid = self._body(p.GEOM_CYLINDER, None, m.radius, m.height, (x, y, m.height / 2), 0.0, "mover")
        self.names[bid] = f"mover[{k}]"
        return bid

    def _place_movers(self, t: float) -> None:
        self._put_movers([m.position(t) for m in self.world.movers])

    def _put_movers(self, xy) -> None:
        self._mover_xy = xy
        for m, bid, (x, y) in zip(self.world.movers, self.mover_ids, xy):
            p.resetBasePositionAndOrientation(bid, (x, y, m.height / 2), (0, 0, 0, 1), physicsClientId=self.client)

    def _movers_at_step(self, step: int) -> list:
        """Where the movers stand at physics step ``step`` (t = step·DT), computed for MOVER_BATCH steps at a time
        (one vectorised call per mover, the same numbers as Mover.position at each step's time)."""
        k = step - self._batch_start
        if not 0 <= k < len(self._batch):
            ts = np.arange(step, step + MOVER_BATCH) * DT
            self._batch = np.stack([m.positions(ts) for m in self.world.movers], axis=1).tolist()
            self._batch_start, k = step, 0
        return self._batch[k]

    # ------------------------------------------------------------------ running

    def step(self, n: int = 1) -> list[Contact]:
        """Advance n physics steps of 1/240 s; returns the robot's contacts seen after each.

        After every step the run's smallest clearance (:attr:`min_clearance`) is brought up to date.
        """
        contacts: list[Contact] = []
        for _ in range(n):
            self.steps += 1
            self.t = self.steps * DT
            if self.mover_ids:
                self._put_movers(self._movers_at_step(self.steps))
            t0 = time.perf_counter()
            p.stepSimulation(physicsClientId=self.client)
            self.stepping_seconds += time.perf_counter() - t0
            contacts.extend(self.robot_contacts())
            self._update_min_clearance()
        return contacts

    def _update_min_clearance(self) -> None:
        """Keep the smallest clearance so far, exactly, without measuring the static part at every step.

        The distance to the static obstacles is 1-Lipschitz in the robot's
        position: after a move of s metres from where it was last measured it
        is at least d − s, so while d − s stays above the minimum so far no
        step can lower it and the measurement is skipped. Movers are measured
        at every step.
        """
        if self._outline is not None:
            self._update_min_outline_clearance()
            return
        x, y, _ = self.robot.pose()
        rho = self.robot.geometry.footprint_radius
        best = self.min_clearance + rho
        if self._mover_xy:
            gap = min(math.hypot(mx - x, my - y) - r for (mx, my), r in zip(self._mover_xy, self._mover_radii)) - rho
            self._note_mover_gap(gap)
            best = min(best, gap + rho)
        qx, qy, d = self._static_probe
        if d - math.hypot(x - qx, y - qy) < best:
            d = self._static_geometry.distance((x, y))
            self._static_probe = (x, y, d)
            best = min(best, d)
        self.min_clearance = best - rho

    def _note_mover_gap(self, gap: float) -> None:
        self.min_mover_gap = min(self.min_mover_gap, gap)
        if gap < DISCOMFORT_DISTANCE:
            self.discomfort_steps += 1

    def _outline_distance(self, pose) -> float:
        """Least signed distance from the outline's points at ``pose`` to a static shape (walls included)."""
        return float(self._static_geometry.distances(self._placed(pose)).min())

    def _placed(self, pose) -> np.ndarray:
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        return self._outline @ np.array([[c, s], [-s, c]]) + np.array([x, y])

    def _mover_gap(self, pose) -> float:
        if not self.world.movers:
            return math.inf
        pts = self._placed(pose)
        return min(float(np.hypot(*(pts - (mx, my)).T).min()) - m.radius for (mx, my), m in zip(self._mover_xy, self.world.movers))

    def _update_min_outline_clearance(self) -> None:
        """As for a disc (below), with the outline: after a move of s metres and a turn of Δθ since the last
        measurement every point of the outline has moved at most s + R·|Δθ| (R its reach from the base)."""
        x, y, yaw = self.robot.pose()
        gap = self._mover_gap((x, y, yaw))
        if self.world.movers:
            self._note_mover_gap(gap)
        best = min(self.min_clearance, gap)
        qx, qy, qyaw, d = self._static_probe
        moved = math.hypot(x - qx, y - qy) + self._reach * abs(math.remainder(yaw - qyaw, 2 * math.pi))
        if d - moved < best:
            d = self._outline_distance((x, y, yaw))
            self._static_probe = (x, y, yaw, d)
            best = min(best, d)
        self.min_clearance = best

    def robot_contacts(self) -> list[Contact]:
        """Every contact between the robot and a non-ground body, one per body, named.

        ``getContactPoints`` also returns the manifold's points that are still apart, up to the
        contact processing threshold (a few centimetres); only a point whose distance (field 8)
        is ≤ 0 is a contact: a near miss is no collision (physics is the judge).
        """
        seen: dict[str, Contact] = {}
        for cp in p.getContactPoints(bodyA=self.robot.body_id, physicsClientId=self.client):
            other = cp[2]
            if other == self.ground_id or other == self.robot.body_id or cp[8] > CONTACT_DISTANCE:
                continue
            name = self.names.get(other, f"body[{other}]")
            if name not in seen:
                pos = cp[6]  # on the other body
                seen[name] = Contact(self.t, name, (pos[0], pos[1]))
        return list(seen.values())

    def clearance(self) -> float:
        """Distance from the robot's footprint (a disc, or the outline's points) to the nearest obstacle, walls
        and movers included."""
        if self._outline is not None:
            pose = self.robot.pose()
            return min(self._outline_distance(pose), self._mover_gap(pose))
        x, y, _ = self.robot.pose()
        d = self._static_geometry.distance((x, y))
        for (mx, my), m in zip(self._mover_xy, self.world.movers):  # where the movers stand now
            d = min(d, math.hypot(mx - x, my - y) - m.radius)
        return d - self.robot.geometry.footprint_radius

    def close(self) -> None:
        if self.client is not None and self.client >= 0:
            try:
                p.disconnect(self.client)
            except p.error:
                pass
            self.client = -1

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001, S110 - nothing to report to from a finaliser
            pass
