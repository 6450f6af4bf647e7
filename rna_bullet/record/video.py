"""Offscreen MP4 recordings of a run: an observer of the episode loop (rna_bullet.episode).

Each frame, ``2·width × height`` pixels (1280 × 480 by default), is a caption
strip (time, world, camera; planner, status, the robot's position) above two
panels of ``width`` pixels (:class:`FrameLayout`): on the left the 3-D scene
rendered through the backend's camera (``view.scene``: PyBullet's TinyRenderer,
the only renderer in DIRECT mode, :mod:`rna_bullet.sim.camera`), with
the start and the goal marked on the ground (a white and a purple disc in a
dark rim, projected through the camera onto the pixels that show the ground,
so that what stands in front of them hides them: :meth:`SceneCamera.draw_markers`)
and the robot's heading drawn over it as a yellow arrow, the camera showing the
whole field (``view="world"``) or following the robot (``view="follow"``);
a grid-world run has no camera, and shows there the true world from above
(:mod:`.topview`: the shapes in the scene's colours, the start and goal discs, the movers, the robot, a scale
bar); on the right the planner's view (:mod:`.panel`, with its scale bar). Under each panel a legend
strip names its colours (left out of a small frame, where they would take
more than a third of its height). ``view="auto"`` (the default) takes the whole field
when the robot, seen whole, is at least :data:`MIN_ROBOT_PX` pixels across,
and follows the robot otherwise. Text is drawn with Pillow (:mod:`.draw`).

Frames are taken at a fixed rate of *simulated* time: frame k shows the first
control tick at or after k / fps, except the last frame, which shows the
run's final state (its status); a run of T simulated seconds gives
``floor(T·fps) + 1`` frames. (The latest frame is held back until the next
is taken, so that the end can replace it.) They are
streamed to ffmpeg (imageio-ffmpeg, H.264 in an MP4) as they are made, never
held in memory, into a temporary file next to the target that is renamed
when the run ends. A run interrupted (Ctrl-C) or a recorder dropped before
``on_end`` leaves no file behind; a run that ends with status "error" still
gets its (complete) recording, which is what one wants to look at.

The recorder only reads: it never steps the simulation, moves or adds a body
(the markers are drawn in the image, not placed in the scene, so no ray of the
lidar can meet them), or touches the run's random generator, so a run gives the
same trajectory with and without it.
"""

from __future__ import annotations

import math
import queue
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..constants import SCENE_COLOURS
from ..io import interrupts_deferred, publish, temporary_sibling
from . import draw
from . import panel as planner_panel
from .panel import BACKGROUND, PlannerPanel
from .recorder import FileRecorder
from .topview import (
    GOAL_MARKER,
    HEADING_ARROW,
    HEADING_LENGTH,
    MARKER_RIM,
    ROBOT_COLOUR,
    START_MARKER,
    TopView,
    draw_start_and_goal,
)

CAPTION_BG = (20, 20, 24)
CAPTION_FG = (240, 240, 240)
VIEWS = ("auto", "world", "follow")
VIEW_NAMES = {"world": "whole field", "follow": "following the robot", "top": "the true world from above"}
MIN_ROBOT_PX = 6.0  # view="auto" shows the whole field when the robot is then at least this many pixels across

# The 3-D panel's legend: the colours the scene gives the bodies (constants.SCENE_COLOURS).
SCENE_LEGEND = tuple(("cell", tuple(round(255 * v) for v in SCENE_COLOURS[kind][:3]), label)
                     for kind, label in (("wall", "wall"), ("box", "box"), ("cylinder", "cylinder"), ("mover", "mover"))) + (
    ("cell", ROBOT_COLOUR, "robot"), ("arrow", HEADING_ARROW, "heading"),
    ("marker", START_MARKER, "start"), ("marker", GOAL_MARKER, "goal"),
)
GROUND_RGB = np.asarray(SCENE_COLOURS["ground"][:3]) * 255
GROUND_LIT = (0.8, 1.0)  # the ground's brightness in a render, a fraction of its colour: TinyRenderer's light on a flat floor
GROUND_TOLERANCE = 3.0  # levels a ground pixel may differ from a multiple of the ground's colour
NEAR = 0.05  # metres: the camera's near plane (sim/camera.py); a point closer, or behind it, has no place in the image


def ground_pixels(img: np.ndarray) -> np.ndarray:
    """Mask of the pixels of a render that show the ground: a multiple (within :data:`GROUND_LIT`) of its colour.

    No body has a colour proportional to the ground's in that range (the walls' grey is too dark, the background
    too white), so the mask is the ground nothing stands in front of.
    """
    px = img.astype(np.float32)
    k = px @ GROUND_RGB / float(GROUND_RGB @ GROUND_RGB)
    off = np.abs(px - k[..., None] * GROUND_RGB).max(axis=-1)
    return (off <= GROUND_TOLERANCE) & (k >= GROUND_LIT[0]) & (k <= GROUND_LIT[1])


@dataclass(frozen=True)
class FrameLayout:
    """Rows of a frame, top to bottom: the caption, the two panels, their legend strips (pixels)."""

    caption: int
    panel: int
    legend: int

    @property
    def panel_top(self) -> int:
        return self.caption

    @property
    def legend_top(self) -> int:
        return self.caption + self.panel


@dataclass(frozen=True)
class VideoConfig:
    """How a run is recorded. ``width`` is each panel's, ``height`` the whole frame's (both even)."""

    fps: float = 10.0  # frames per simulated second
    width: int = 640
    height: int = 480
    view: str = "auto"  # the whole "world", "follow" the robot, or "auto": the whole field when it fits (module docstring)
    text_size: int | None = None  # pixels: the caption's and legends' font size; None: text_px (15 in a 480-row frame)
    legend: bool | None = None  # legend strips under the panels; None: when they leave the panels 2/3 of the height
    crf: int = 20  # x264 quality: lower is better and bigger
    preset: str = "veryfast"  # x264 speed/size trade-off
    follow_distance: float = 4.0  # metres from the robot to the camera
    follow_pitch: float = -50.0  # degrees (negative: looking down)
    follow_yaw: float = 0.0  # degrees: the camera's fixed bearing (0: from −y, looking toward +y)
    fov: float = 60.0  # vertical field of view, degrees
    threaded: bool = True  # feed ffmpeg from a writer thread (a bounded queue of a few frames)

    def __post_init__(self):
        if not (self.fps > 0 and math.isfinite(self.fps)):
            raise ValueError(f"fps must be a positive number, got {self.fps}")
        for name in ("width", "height"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 16 or v % 2:
                raise ValueError(f"{name} must be an even number of pixels ≥ 16 (H.264 needs even sizes), got {v!r}")
        if self.view not in VIEWS:
            raise ValueError(f"view must be one of {', '.join(VIEWS)}, got {self.view!r}")
        if self.text_size is not None and (not isinstance(self.text_size, int) or not 6 <= self.text_size <= 64):
            raise ValueError(f"text_size must be a whole number of pixels from 6 to 64, got {self.text_size!r}")
        lay = self.layout
        if lay.panel < 16:
            raise ValueError(f"height {self.height} leaves {lay.panel} pixels for the panels under the caption ({lay.caption}) "
                             f"and legends ({lay.legend}); at least 16 are needed: make it taller or the text smaller")

    @property
    def text_px(self) -> int:
        """The text size in pixels: ``text_size``, or :data:`~.draw.TEXT_SIZE` scaled to the frame's height (8 at least)."""
        if self.text_size is not None:
            return self.text_size
        return max(8, min(draw.TEXT_SIZE, round(draw.TEXT_SIZE * self.height / 480)))

    @property
    def layout(self) -> FrameLayout:
        """Where the caption, the panels and the legends fall (depends on the text size and the panel width)."""
        caption = draw.line_height(self.text_px) + 8
        legend = 0
        if self.legend is not False:
            legend = max(draw.legend_height([label for *_, label in items], self.width, self.text_px)
                         for items in (SCENE_LEGEND, planner_panel.LEGEND))
            if self.legend is None and self.height - caption - legend < 2 * self.height / 3:
                legend = 0  # a small frame: the pictures matter more
        return FrameLayout(caption, self.height - caption - legend, legend)

    @property
    def frame_size(self) -> tuple[int, int]:
        """(width, height) of a whole frame."""
        return (2 * self.width, self.height)

    @property
    def panel_size(self) -> tuple[int, int]:
        """(width, height) of each of the two panels."""
        return (self.width, self.layout.panel)


class Mp4Stream:
    """Frames piped to ffmpeg as they come, into a temporary sibling of ``path``; renamed on :meth:`close`.

    With ``threaded`` (the default) a writer thread feeds ffmpeg from a small
    bounded queue (``queue_frames`` frames at most, so memory stays bounded),
    so the loop does not wait while ffmpeg takes in a frame; pipe writes
    release the GIL. ``encoder_seconds`` is the time spent in the pipe writes
    themselves (imageio-ffmpeg's ``send``), on whichever thread made them.
    """

    def __init__(self, path: str | Path, size: tuple[int, int], fps: float, crf: int = 20, preset: str = "veryfast",
                 threaded: bool = True, queue_frames: int = 4):
        import imageio_ffmpeg

        self.path = Path(path)
        self.size = size
        self.tmp = temporary_sibling(self.path, suffix=".mp4")
        self.frames = 0
        self.done = False
        self.encoder_seconds = 0.0
        self._error: BaseException | None = None
        self._queue: queue.Queue | None = None
        self._thread: threading.Thread | None = None
        self._gen = None
        try:  # until the writer runs, an interrupt (Ctrl-C, SIGTERM) stops ffmpeg and leaves no file
            self._gen = imageio_ffmpeg.write_frames(
                str(self.tmp), size, fps=fps, codec="libx264", pix_fmt_in="rgb24", pix_fmt_out="yuv420p",
                quality=None, macro_block_size=2, ffmpeg_log_level="error",
                output_params=["-crf", str(crf), "-preset", preset, "-movflags", "+faststart"],
            )
            with interrupts_deferred():  # an interrupt between ffmpeg's fork and the generator's guard orphaned it
                self._gen.send(None)  # start ffmpeg
                if threaded:
                    self._queue = queue.Queue(maxsize=max(1, queue_frames))
                    thread = threading.Thread(target=self._pump, name=f"mp4:{self.path.name}", daemon=True)
                    thread.start()
                    self._thread = thread
        except BaseException:
            self.done = True
            try:
                if self._queue is not None:
                    self._queue.put(None)  # a writer that started ends at once
                if self._gen is not None:
                    self._gen.close()
            except BaseException:  # noqa: BLE001, S110 - ffmpeg may already be gone (it gets the Ctrl-C too)
                pass
            self.tmp.unlink(missing_ok=True)
            raise

    def _send(self, frame: np.ndarray) -> None:
        t0 = time.perf_counter()
        self._gen.send(frame)
        self.encoder_seconds += time.perf_counter() - t0

    def _pump(self) -> None:
        q = self._queue
        try:
            while (frame := q.get()) is not None:
                self._send(frame)
        except BaseException as exc:  # noqa: BLE001 - handed to the loop's thread at its next append/close
            self._error = exc
            while q.get() is not None:  # keep taking frames so the loop never blocks on a dead writer
                pass

    def _raise_error(self) -> None:
        if self._error is not None:
            raise RuntimeError(f"writing {self.path} failed: {self._error!r}") from self._error

    def append(self, frame: np.ndarray) -> None:
        w, h = self.size
        if frame.shape != (h, w, 3) or frame.dtype != np.uint8:
            raise ValueError(f"frame must be ({h}, {w}, 3) uint8, got {frame.shape} {frame.dtype}")
        frame = np.ascontiguousarray(frame)
        if self._queue is None:
            self._send(frame)
        else:
            self._raise_error()
            self._queue.put(frame)  # the caller must not change the array afterwards (the recorder never does)
        self.frames += 1

    def _stop_thread(self, drop: bool) -> None:
        if self._thread is None:
            return
        if drop:  # abandon the frames still queued
            try:
                while True:
                    self._queue.get_nowait()
            except queue.Empty:
                pass
        self._queue.put(None)
        self._thread.join()
        self._thread = None

    def close(self) -> Path:
        """Finish the file and move it to ``path``; on any failure nothing is left behind."""
        if self.done:
            return self.path
        self.done = True
        try:
            self._stop_thread(drop=False)
            self._raise_error()
            self._gen.close()
            publish(self.tmp, self.path)
        except BaseException:
            self._kill()
            self.tmp.unlink(missing_ok=True)
            raise
        return self.path

    def _kill(self) -> None:
        try:
            self._stop_thread(drop=True)
        finally:
            try:
                self._gen.close()
            except BaseException:  # noqa: BLE001, S110 - ffmpeg may already be gone (it gets the Ctrl-C too)
                pass

    def abort(self) -> None:
        """Stop the writer and ffmpeg, and delete the temporary file."""
        if self.done:
            return
        self.done = True
        try:
            self._kill()
        finally:
            self.tmp.unlink(missing_ok=True)


def resolve_view(world, config: VideoConfig) -> str:
    """The camera of ``config.view``, with "auto" made "world" or "follow" (module docstring)."""
    if config.view != "auto":
        return config.view
    robot_px = 2 * world.robot_model.footprint_radius * SceneCamera(world, config, "world").pixels_per_metre()
    return "world" if robot_px >= MIN_ROBOT_PX else "follow"


class SceneCamera:
    """The 3-D panel's camera: where it stands for the follow or world view; the backend's scene renders it
    (:class:`rna_bullet.sim.camera.SimScene`, PyBullet's TinyRenderer)."""

    WORLD_PITCH = -70.0  # degrees: the whole-field camera's tilt

    def __init__(self, world, config: VideoConfig, view: str | None = None):
        self.world, self.config = world, config
        self.view = view or resolve_view(world, config)
        self.w, self.h = config.panel_size
        self._last: tuple[tuple, tuple] | None = None  # the (view, projection) matrices of the latest render

    def _world_distance(self) -> float:
        """How far the whole-field camera stands from the field's centre to see all of it, walls included."""
        sx, sy = self.world.size
        half_fov = math.radians(self.config.fov) / 2
        aspect = self.w / self.h
        # fit the field's depth (foreshortened by the tilt) and width, with a margin for the walls
        need = max(sy * math.sin(math.radians(-self.WORLD_PITCH)) / 2 / math.tan(half_fov), sx / 2 / (math.tan(half_fov) * aspect))
        return 1.12 * need + 1.0

    def pixels_per_metre(self) -> float:
        """Pixels per metre at the camera's target, across the line of sight."""
        distance = self.config.follow_distance if self.view == "follow" else self._world_distance()
        return (self.h / 2) / (distance * math.tan(math.radians(self.config.fov) / 2))

    def placement(self, pose) -> tuple[tuple[float, float, float], float, float, float]:
        """(target, distance, yaw, pitch) of the camera for the robot at ``pose``."""
        c = self.config
        if self.view == "follow":
            return (pose[0], pose[1], 0.0), c.follow_distance, c.follow_yaw, c.follow_pitch
        sx, sy = self.world.size
        return (sx / 2, sy / 2, 0.0), self._world_distance(), 0.0, self.WORLD_PITCH

    def render(self, scene, pose) -> np.ndarray:
        """The 3-D scene through the backend's ``scene`` (view.scene), robot at ``pose``."""
        img, view, proj = scene.render(self.w, self.h, self.config.fov, *self.placement(pose))
        self._last = (view, proj)
        return img

    def _clip(self, points) -> np.ndarray:
        """World points (…, 3) → clip coordinates (…, 4) in the latest render (w > 0: in front of the camera)."""
        view, proj = (np.asarray(m, dtype=float).reshape(4, 4).T for m in self._last)  # pybullet's are column-major
        pts = np.asarray(points, dtype=float)
        return np.concatenate([pts, np.ones(pts.shape[:-1] + (1,))], axis=-1) @ (proj @ view).T

    def project(self, points) -> np.ndarray:
        """World points (…, 3) in metres → pixel (column, row) floats (…, 2) in the latest render."""
        clip = self._clip(points)
        ndc = clip[..., :2] / clip[..., 3:4]
        return np.stack([(ndc[..., 0] + 1) / 2 * self.w, (1 - ndc[..., 1]) / 2 * self.h], axis=-1)

    def draw_markers(self, img: np.ndarray) -> None:
        """The start and the goal over the latest render: discs on the ground (topview.draw_start_and_goal), painted
        on the pixels that show the ground only (:func:`ground_pixels`), so the robot or a mover on one stays in front."""

        def to_px(xy):  # ground points; NaN behind the camera, where a projection mirrors
            pts = np.column_stack([xy, np.zeros(len(xy))])
            front = self._clip(pts)[:, 3] > NEAR
            out = np.full((len(pts), 2), np.nan)
            out[front] = self.project(pts[front])
            return out

        draw_start_and_goal(img, self.world, to_px, self.pixels_per_metre(), ground_pixels(img))

    def draw_heading(self, img: np.ndarray, pose) -> None:
        """The robot's heading over the latest render: an arrow from its centre, :data:`HEADING_LENGTH` ahead."""
        x, y, yaw = pose
        z = 0.12  # just above the robot's top
        (x0, y0), (x1, y1) = self.project([(x, y, z), (x + HEADING_LENGTH * math.cos(yaw), y + HEADING_LENGTH * math.sin(yaw), z)])
        ppm = self.pixels_per_metre()
        width = max(2, round(ppm * 0.04))
        draw.arrow(img, x0, y0, x1, y1, (0, 0, 0), width + 2, head=max(4.0, 0.18 * ppm))
        draw.arrow(img, x0, y0, x1, y1, HEADING_ARROW, width, head=max(4.0, 0.18 * ppm))


def scene_swatch(img: np.ndarray, kind: str, colour, x0: int, y0: int, side: int) -> None:
    """A legend sample of the 3-D scene: a body's colour, or the heading arrow."""
    if kind == "arrow":
        cy = y0 + side / 2
        draw.arrow(img, x0, cy, x0 + side, cy, (0, 0, 0), 4, head=side / 2)
        draw.arrow(img, x0, cy, x0 + side, cy, colour, 2, head=side / 2)
    elif kind == "marker":
        cx, cy = x0 + side / 2, y0 + side / 2
        draw.disc(img, cx, cy, side / 2, MARKER_RIM)
        draw.disc(img, cx, cy, side / 2 - 2, colour)
    else:
        planner_panel.swatch(img, kind, colour, x0, y0, side)


def caption(view, camera: str = "") -> tuple[str, str]:
    """The caption's text over the 3-D panel and over the planner panel, for one view."""
    name = getattr(getattr(view, "world", None), "name", "")
    x, y, _ = view.pose
    shown = ("" if camera == "top" else "3-D: ") + VIEW_NAMES.get(camera, camera)
    left = f"t = {view.t:6.2f} s    world {name}" + (f"    {shown}" if camera else "")
    right = f"planner {view.planner}: its map    {view.status}    robot at ({x:5.2f}, {y:5.2f}) m"
    return left, right


class VideoRecorder(FileRecorder):
    """An :class:`~rna_bullet.episode.Observer` that writes the run to an MP4 (module docstring).

    ``stats`` holds the seconds the loop spent rendering (``render``:
    getCameraImage), drawing the heading arrow, the planner panel, the caption
    and the legends (``panel``) and
    handing frames to the encoder (``encode``: queueing them, and finishing
    the file at the end), the seconds of the pipe writes to ffmpeg themselves
    (``encoder``, on the writer thread; known once the file is finished), and
    the number of frames written and rendered (a tick that is due several
    frames renders once and writes it several times).
    """

    def __init__(self, path: str | Path | None, world, config: VideoConfig | None = None):
        self.path = None if path is None else Path(path)  # None: only draws frames (:meth:`frame`; NavEnv.render)
        self.world = world
        self.config = config or VideoConfig()
        self.camera = SceneCamera(world, self.config)
        self.view = self.camera.view  # "world" or "follow"
        self.layout = self.config.layout
        pw, ph = self.config.panel_size
        self.panel = PlannerPanel(world, pw, ph, self.config.text_px)
        self._legends = self._legend_strips() if self.layout.legend else None
        self._top = None  # the grid world's top view, made at its first frame
        self._stream: Mp4Stream | None = None
        self._held: tuple[np.ndarray, int] | None = None  # the latest frame and how many times it is due
        self._scheduled = 0  # frames taken so far (written or held)
        self.finished: Path | None = None
        self.stats = {"render": 0.0, "panel": 0.0, "encode": 0.0, "encoder": 0.0, "frames": 0, "rendered": 0}

    # ------------------------------------------------------------------ observer

    def on_tick(self, view) -> None:
        due = self._frames_due(view.t)
        if due <= 0:
            return
        try:
            self._flush()
            self._held = (self.frame(view), due)
            self._scheduled += due
        except BaseException:
            self.abort()
            raise

    def on_end(self, view, result) -> None:
        exc = sys.exc_info()[1]
        if isinstance(exc, (KeyboardInterrupt, SystemExit)):  # interrupted: no half-finished recording
            self.abort()
            return
        try:
            due = self._frames_due(view.t)
            if due > 0:
                self._flush()
                self._scheduled += due
            else:  # the end falls in the last frame's slot: that frame shows the final state instead
                due = self._held[1] if self._held is not None else 1
            self._held = (self.frame(view), due)
            self._flush()
            t0 = time.perf_counter()
            self.finished = self._stream.close()
            self.stats["encode"] += time.perf_counter() - t0
            self.stats["encoder"] = self._stream.encoder_seconds
        except BaseException:
            self.abort()
            raise

    # ------------------------------------------------------------------ frames

    def _frames_due(self, t: float) -> int:
        """Frames whose time k/fps has come at time t and are not yet taken."""
        return math.floor(t * self.config.fps + 1e-9) + 1 - self._scheduled

    def _legend_strips(self) -> np.ndarray:
        """The two legend strips side by side, drawn once: the 3-D scene's on the left, the planner panel's on the right."""
        c, lay = self.config, self.layout
        out = np.empty((lay.legend, 2 * c.width, 3), dtype=np.uint8)
        out[:] = BACKGROUND
        for k, strip in enumerate((draw.legend_strip(SCENE_LEGEND, c.width, scene_swatch, c.text_px, bg=BACKGROUND),
                                   planner_panel.legend(c.width, c.text_px))):
            out[:len(strip), k * c.width:(k + 1) * c.width] = strip
        return out

    def frame(self, view) -> np.ndarray:
        """One whole frame for a view (also usable without writing a file)."""
        c, lay = self.config, self.layout
        pw = c.width
        out = np.empty((c.height, 2 * pw, 3), dtype=np.uint8)
        panels = out[lay.panel_top:lay.legend_top]
        t0 = time.perf_counter()
        scene = getattr(view, "scene", None)
        if scene is not None:
            panels[:, :pw] = self.camera.render(scene, view.pose)
            t1 = time.perf_counter()
            self.camera.draw_markers(panels[:, :pw])
            self.camera.draw_heading(panels[:, :pw], view.pose)
        else:  # no camera (the grid world): the true world from above
            if self._top is None:
                self._top = TopView(self.world, pw, lay.panel, c.text_px)
            panels[:, :pw] = self._top.render(view)
            t1 = time.perf_counter()
        panels[:, pw:] = self.panel.render(view)
        out[:lay.caption] = CAPTION_BG
        left, right = caption(view, self.view if scene is not None else "top")
        ty = (lay.caption - draw.line_height(c.text_px)) // 2
        draw.text(out[:, :pw - 1], 6, ty, left, CAPTION_FG, c.text_px)  # each caption clipped to its panel
        draw.text(out[:, pw:], 6, ty, right, CAPTION_FG, c.text_px)
        if self._legends is not None:
            out[lay.legend_top:] = self._legends
        out[:, pw - 1] = BACKGROUND  # a thin divider between the panels
        t2 = time.perf_counter()
        self.stats["render"] += t1 - t0
        self.stats["panel"] += t2 - t1
        self.stats["rendered"] += 1
        return out

    def _flush(self) -> None:
        """Write the frame held back (the latest one, held so that the end of a run can replace it)."""
        if self._held is None:
            return
        img, copies = self._held
        self._held = None
        t0 = time.perf_counter()
        if self._stream is None:
            if self.path is None:
                raise ValueError("this recorder has no file to write (path None): it only draws frames")
            c = self.config
            self._stream = Mp4Stream(self.path, c.frame_size, c.fps, c.crf, c.preset, threaded=c.threaded)
        for _ in range(copies):
            self._stream.append(img)
            self.stats["frames"] += 1
        self.stats["encode"] += time.perf_counter() - t0

    # ------------------------------------------------------------------ cleanup

    def abort(self) -> None:
        """Drop the recording: stop ffmpeg, delete the temporary file (idempotent)."""
        self._held = None
        if self._stream is not None:
            self._stream.abort()
