"""A Rerun recording of a run (``rna-bullet run --rerun FILE.rrd``): an observer of the episode loop, to scrub through.

Everything is logged on one timeline, ``sim_time`` (simulated seconds), in world metres with z up, under

* ``world/...``, static: the field's outline, the walls, boxes and cylinders (3-D, in the scene's colours),
  the start and the goal; ``world/movers``: the movers' true positions at every tick;
* ``robot/pose`` (an arrow along its heading), ``robot/footprint`` (its outline), ``robot/speed``: at the spawn and
  every tick (kept, and sent as columns when the run ends: cheap); ``robot/trajectory``: the whole of it, at the end;
* ``map/memory``: the memory grid (unknown / free / occupied, the recordings' colours), when a decision is
  made (with ``dwa``, which drives the wheels itself and makes none: at each scan) and at the end, if it changed;
* ``sensor/scan``: each lidar scan's hit points (physics; the grid world has no lidar);
* ``tracks/estimates`` and ``tracks/predicted``: the tracked movers and their constant-velocity extrapolation
  over the planner's horizon (:data:`~rna_bullet.planning.avoidance.PLAN_HORIZON`), when they change (the loop
  gives tracks no identity, so they are one batch);
* ``plan/vd``, ``plan/subgoal``, ``plan/path``, ``plan/temporary``, ``plan/predicted`` and ``log/decisions``
  (the ``-v`` line, :func:`.decisions.decision_line`): once per decision, at the time it was made;
  ``log/run``: the summary line at the end.

The file is written to a temporary sibling and renamed when the run ends; an interrupted run (Ctrl-C) leaves no
file. It only reads the loop's view (and the true world, to show it): the run is the same with and without it.
Needs rerun-sdk (``pip install 'rna_bullet[viz]'``); ``rerun FILE.rrd`` opens it.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

try:
    import rerun as rr
    import rerun.blueprint as rrb
except ModuleNotFoundError as exc:  # an extra: say which, in one line
    raise ModuleNotFoundError("rna_bullet.record.rerun needs rerun-sdk: pip install 'rna_bullet[viz]'", name=exc.name) from None

from ..io import publish, temporary_sibling
from ..planning.avoidance import PLAN_HORIZON
from ..world import wall_boxes
from . import panel
from .decisions import NewDecisions, decision_line
from .recorder import FileRecorder
from .topview import HEADING_ARROW, HEADING_LENGTH, ROBOT_COLOUR, scene_rgb

TIMELINE = "sim_time"
APPLICATION = "rna_bullet"
PLAN_Z = 0.02  # metres: the plan's lines just above the memory grid (z = 0)
CIRCLE_SIDES = 64
SCAN_COLOUR = (255, 60, 60)


def nanoseconds(t: float) -> np.timedelta64:
    """Simulated seconds as the timeline's value (whole nanoseconds, rounded: the same for every entity)."""
    return np.timedelta64(round(t * 1e9), "ns")


def _at(xy, z: float) -> np.ndarray:
    """Points (…, 2) in the plane lifted to height z: (…, 3)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    return np.column_stack([xy, np.full(len(xy), z)])


def _circle(centre, radius: float, z: float) -> np.ndarray:
    """A closed circle about ``centre`` at height z as a line strip (CIRCLE_SIDES + 1, 3)."""
    a = np.linspace(0.0, 2 * math.pi, CIRCLE_SIDES + 1)
    return _at(np.column_stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)]), z)


def _cells(grid, cells) -> np.ndarray:
    """Centres (N, 2) of cells, metres."""
    return grid.centers(np.asarray(cells, dtype=np.int64).reshape(-1, 2)).reshape(-1, 2)


def vd_strip(grid, robot_cell, r: int, vd_shape: str, z: float = PLAN_Z) -> np.ndarray:
    """The visual domain's outline about ``robot_cell`` as a closed line strip (K, 3), metres (panel.vd_outline)."""
    kind, extent = panel.vd_outline(grid.shape, robot_cell, r, vd_shape)
    if kind == "circle":
        return _circle(grid.center(robot_cell), extent * grid.cell, z)
    i0, j0, i1, j1 = extent
    x0, y0, x1, y1 = i0 * grid.cell, j0 * grid.cell, (i1 + 1) * grid.cell, (j1 + 1) * grid.cell
    return _at([(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)], z)


def track_strips(tracks, t: float, horizon: float = PLAN_HORIZON) -> list[np.ndarray]:
    """Each track's constant-velocity extrapolation from ``t`` to ``t + horizon`` (MovingObstacle.position_at), (2, 3)."""
    return [_at([tr.position_at(t), tr.position_at(t + horizon)], PLAN_Z) for tr in tracks]


def _boxes(boxes, colour) -> rr.Boxes3D:
    return rr.Boxes3D(
        centers=[(b.center[0], b.center[1], b.height / 2) for b in boxes],
        half_sizes=[(b.size[0] / 2, b.size[1] / 2, b.height / 2) for b in boxes],
        rotation_axis_angles=[rr.RotationAxisAngle(axis=(0, 0, 1), degrees=b.yaw) for b in boxes],
        colors=[colour] * len(boxes), fill_mode="solid",
    )


class RerunRecorder(FileRecorder):
    """An :class:`~rna_bullet.episode.Observer` that writes the run to a Rerun ``.rrd`` file (module docstring).

    ``ticks`` counts its ``on_tick`` calls, ``new_decisions.count`` the decisions it logged.
    """

    def __init__(self, path: str | Path, world):
        self.path = Path(path)
        self.world = world
        self.grid = world.grid
        self.outline = world.robot_model.outline.polygon()  # the footprint in the base frame
        self.new_decisions = NewDecisions(world)
        self.ticks = 0
        self.finished: Path | None = None
        self._scan = None  # the latest scan logged (by identity)
        self._tracks = None  # the latest tracks logged (by identity)
        self._memory: np.ndarray | None = None  # a copy of the memory grid last logged
        self._times: list[float] = []  # the spawn's and every view's time, pose and forward speed (sent at the end)
        self._poses: list[tuple[float, float, float]] = []
        self._speeds: list[float] = []
        self.rec = None
        self._tmp = temporary_sibling(self.path, suffix=".rrd")
        try:
            self.rec = rr.RecordingStream(APPLICATION)
            self.rec.set_log_time_enabled(False)  # the simulated clock only: the same run gives the same data
            self.rec.set_log_tick_enabled(False)
            self.rec.save(self._tmp, default_blueprint=self._blueprint())
            self._log_world()
        except BaseException:
            self._tmp.unlink(missing_ok=True)
            raise

    @staticmethod
    def _blueprint():
        return rrb.Blueprint(rrb.Horizontal(
            rrb.Spatial3DView(origin="/", name="world, robot, map, plan", contents=["+ /**", "- /log/**", "- /robot/speed"]),
            rrb.Vertical(rrb.TextLogView(origin="/log", name="decisions"), rrb.TimeSeriesView(origin="/robot/speed", name="speed (m/s)")),
            column_shares=[3, 1],
        ), collapse_panels=False)

    # ------------------------------------------------------------------ the static world

    def _log_world(self) -> None:
        w, rec = self.world, self.rec
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        sx, sy = w.size
        rec.log("world/field", rr.LineStrips3D([_at([(0, 0), (sx, 0), (sx, sy), (0, sy), (0, 0)], 0.0)], colors=[(120, 120, 120)]),
                static=True)
        walls = wall_boxes(w)
        if walls:
            rec.log("world/obstacles/walls", _boxes(walls, scene_rgb("wall")), static=True)
        if w.boxes:
            rec.log("world/obstacles/boxes", _boxes(w.boxes, scene_rgb("box")), static=True)
        if w.cylinders:
            rec.log("world/obstacles/cylinders", rr.Cylinders3D(
                centers=[(c.center[0], c.center[1], c.height / 2) for c in w.cylinders], radii=[c.radius for c in w.cylinders],
                lengths=[c.height for c in w.cylinders], colors=[scene_rgb("cylinder")] * len(w.cylinders), fill_mode="solid"), static=True)
        rec.log("world/start", rr.Points3D(_at([w.spawn_point], PLAN_Z), radii=0.08, colors=[panel.TRAJECTORY], labels=["start"]),
                static=True)
        rec.log("world/goal", rr.Points3D(_at([self.grid.center(w.goal_cell)], PLAN_Z), radii=0.1, colors=[panel.GOAL],
                                          labels=["goal"]), static=True)

    # ------------------------------------------------------------------ observer

    def on_tick(self, view) -> None:
        if self.rec is None:  # dropped
            return
        try:
            self._log(view)
            self.ticks += 1
        except BaseException:
            self.abort()
            raise

    def on_end(self, view, result) -> None:
        exc = sys.exc_info()[1]
        if isinstance(exc, (KeyboardInterrupt, SystemExit)):  # interrupted: no half-finished recording
            self.abort()
            return
        if self.rec is None:  # dropped
            return
        try:
            self._log(view, end=True)
            self._send_ticks()
            traj = np.asarray([s[1:3] for s in view.trajectory], dtype=float).reshape(-1, 2)
            if len(traj) > 1:
                self.rec.log("robot/trajectory", rr.LineStrips3D([_at(traj, PLAN_Z)], colors=[panel.TRAJECTORY]))
            if result is not None:
                self.rec.log("log/run", rr.TextLog(result.summary_line(), level="INFO"))
            self.rec.flush()
            self.rec.disconnect()  # the file is complete (its footer written) and closed
            publish(self._tmp, self.path)
            self.finished = self.path
        except BaseException:
            self.abort()
            raise

    # ------------------------------------------------------------------ one view

    def _log(self, view, end: bool = False) -> None:
        """What changed at this view is logged now; the pose and speed of every tick are kept for :meth:`_send_ticks`."""
        rec = self.rec
        new = self.new_decisions.observe(view)
        if new is not None:
            number, t_made, cell, decision = new
            rec.set_time(TIMELINE, duration=nanoseconds(t_made))  # when it was made: the previous view's time
            self._log_decision(number, t_made, cell, decision)
        if not self._times and view.trajectory and view.trajectory[0][0] < view.t:  # the spawn, where the first decision is made
            t0, x0, y0, yaw0 = view.trajectory[0]
            self._times.append(t0)
            self._poses.append((x0, y0, math.radians(yaw0)))
            self._speeds.append(0.0)
        self._times.append(view.t)
        self._poses.append(view.pose)
        self._speeds.append(float(view.velocity[0]))
        rec.set_time(TIMELINE, duration=nanoseconds(view.t))
        scan = getattr(view, "scan", None)
        new_scan = scan is not None and scan is not self._scan
        if new_scan:
            self._scan = scan
            rec.log("sensor/scan", rr.Points3D(_at(scan.hit_points, self.world.sensor.height), radii=0.025, colors=[SCAN_COLOUR]))
        if view.tracks is not self._tracks and (view.tracks or self._tracks):
            self._log_tracks(view.tracks, view.t)
        self._tracks = view.tracks
        if new is not None or end or (new_scan and view.decision is None):  # a controller (dwa) makes no decisions: per scan
            self._log_memory(view.memory)

    def _send_ticks(self) -> None:
        """The robot's pose, footprint and speed and the movers' true positions at every tick, as columns (cheap)."""
        rec, n = self.rec, len(self._times)
        if not n:
            return
        time = [rr.TimeColumn(TIMELINE, duration=np.array([nanoseconds(t) for t in self._times]))]
        pose = np.asarray(self._poses, dtype=float)
        x, y, yaw = pose[:, 0], pose[:, 1], pose[:, 2]
        c, s = np.cos(yaw), np.sin(yaw)
        rec.log("robot/pose", rr.Arrows3D.from_fields(colors=[HEADING_ARROW], radii=[0.02]), static=True)
        rec.send_columns("robot/pose", indexes=time, columns=rr.Arrows3D.columns(
            origins=np.column_stack([x, y, np.full(n, 0.1)]),
            vectors=np.column_stack([HEADING_LENGTH * c, HEADING_LENGTH * s, np.zeros(n)])))
        ring = np.vstack([self.outline, self.outline[:1]])  # (K + 1, 2), base frame
        gx = x[:, None] + c[:, None] * ring[:, 0] - s[:, None] * ring[:, 1]
        gy = y[:, None] + s[:, None] * ring[:, 0] + c[:, None] * ring[:, 1]
        rec.log("robot/footprint", rr.LineStrips3D.from_fields(colors=[ROBOT_COLOUR]), static=True)
        rec.send_columns("robot/footprint", indexes=time, columns=rr.LineStrips3D.columns(
            strips=list(np.stack([gx, gy, np.full(gx.shape, 0.05)], axis=-1))))
        rec.send_columns("robot/speed", indexes=time, columns=rr.Scalars.columns(scalars=self._speeds))
        movers = self.world.movers
        if movers:
            t = np.asarray(self._times, dtype=float)
            centres = np.stack([np.column_stack([m.positions(t), np.full(n, m.height / 2)]) for m in movers], axis=1)  # (n, M, 3)
            rec.log("world/movers", rr.Cylinders3D.from_fields(
                radii=[m.radius for m in movers], lengths=[m.height for m in movers], colors=[scene_rgb("mover")] * len(movers),
                fill_mode="solid"), static=True)
            rec.send_columns("world/movers", indexes=time,
                             columns=rr.Cylinders3D.columns(centers=centres.reshape(-1, 3)).partition([len(movers)] * n))

    def _log_decision(self, number: int, t: float, cell, decision) -> None:
        """One decision's plan and its ``-v`` line (the current time is when it was made)."""
        rec, g, r = self.rec, self.grid, self.world.robot
        rec.log("log/decisions", rr.TextLog(decision_line(number, t, cell, decision), level="INFO"))
        rec.log("plan/vd", rr.LineStrips3D([vd_strip(g, cell, r.visual_range, r.vd_shape)], colors=[panel.VD]))
        path = _cells(g, decision.path)
        rec.log("plan/path", rr.LineStrips3D([_at(path, PLAN_Z)] if len(path) > 1 else [], colors=[panel.PATH]))
        sub = [] if decision.subgoal is None else [decision.subgoal]
        self._log_cells("plan/subgoal", sub, panel.SUBGOAL, fill="majorwireframe")
        self._log_cells("plan/temporary", decision.temporary_obstacles, panel.TEMPORARY, fill="solid")
        hits = [pc.position for pc in decision.predicted_collisions]
        rec.log("plan/predicted", rr.Points3D(_at(hits, PLAN_Z), radii=0.08, colors=[panel.PREDICTED]))

    def _log_cells(self, entity: str, cells, colour, fill: str) -> None:
        centres = _cells(self.grid, cells)
        half = self.grid.cell / 2
        self.rec.log(entity, rr.Boxes3D(centers=_at(centres, PLAN_Z), half_sizes=[(half, half, 0.0)] * len(centres),
                                        colors=[colour], fill_mode=fill))

    def _log_tracks(self, tracks, t: float) -> None:
        rec = self.rec
        rec.log("tracks/estimates", rr.Points3D(_at([tr.position for tr in tracks], PLAN_Z),
                                                radii=[tr.radius for tr in tracks], colors=[panel.TRACK]))
        rec.log("tracks/predicted", rr.LineStrips3D(track_strips(tracks, t), colors=[panel.TRACK]))

    def _log_memory(self, memory) -> None:
        """The memory grid as a grid map over the field (row j at y = j·δ), when it changed since it was last logged."""
        if self._memory is not None and np.array_equal(memory, self._memory):
            return
        self._memory = np.array(memory, copy=True)
        nx, ny = memory.shape
        image = np.ascontiguousarray(panel.state_colours(memory).transpose(1, 0, 2))  # rows j (y), columns i (x)
        self.rec.log("map/memory", rr.GridMap(
            data=image.tobytes(), format=rr.components.ImageFormat(width=nx, height=ny, color_model="RGB", channel_datatype="U8"),
            cell_size=self.grid.cell, translation=(0.0, 0.0, 0.0), opacity=0.8))

    # ------------------------------------------------------------------ cleanup

    def abort(self) -> None:
        """Drop the recording: close the stream, delete the temporary file (idempotent)."""
        if self.finished is not None:
            return
        rec, self.rec = self.rec, None
        try:
            if rec is not None:
                rec.disconnect()
        finally:
            self._tmp.unlink(missing_ok=True)
