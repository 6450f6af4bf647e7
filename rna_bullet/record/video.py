"""Offscreen MP4 recordings of a run: an observer of the runner's loop.

Each frame, ``2·width × height`` pixels, is a caption strip of
:data:`CAPTION_HEIGHT` pixels (time, planner, status, world) above two panels
of ``width × (height − CAPTION_HEIGHT)``: on the left the 3-D scene rendered by
PyBullet's TinyRenderer (the only renderer in DIRECT mode), the camera
following the robot (``view="follow"``) or showing the whole field
(``view="world"``); on the right the planner's view (:mod:`.panel`).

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

The recorder only reads: it never steps the simulation, moves a body, or
touches the run's random generator, so a run gives the same trajectory with
and without it.
"""

from __future__ import annotations

import math
import queue
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Self

import numpy as np
import pybullet as p

from ..io import publish, temporary_sibling
from . import draw
from .panel import BACKGROUND, PlannerPanel

CAPTION_HEIGHT = 12  # pixels: the caption strip across the top of each frame
CAPTION_BG = (20, 20, 24)
CAPTION_FG = (240, 240, 240)
VIEWS = ("follow", "world")


@dataclass(frozen=True)
class VideoConfig:
    """How a run is recorded. ``width`` is each panel's, ``height`` the whole frame's (both even)."""

    fps: float = 10.0  # frames per simulated second
    width: int = 320
    height: int = 240
    view: str = "follow"  # "follow" the robot, or the whole "world"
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
        if self.height < CAPTION_HEIGHT + 16:
            raise ValueError(f"height must be at least {CAPTION_HEIGHT + 16} pixels, got {self.height}")
        if self.view not in VIEWS:
            raise ValueError(f"view must be one of {', '.join(VIEWS)}, got {self.view!r}")

    @property
    def frame_size(self) -> tuple[int, int]:
        """(width, height) of a whole frame."""
        return (2 * self.width, self.height)

    @property
    def panel_size(self) -> tuple[int, int]:
        """(width, height) of each of the two panels."""
        return (self.width, self.height - CAPTION_HEIGHT)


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
        try:
            self._gen = imageio_ffmpeg.write_frames(
                str(self.tmp), size, fps=fps, codec="libx264", pix_fmt_in="rgb24", pix_fmt_out="yuv420p",
                quality=None, macro_block_size=2, ffmpeg_log_level="error",
                output_params=["-crf", str(crf), "-preset", preset, "-movflags", "+faststart"],
            )
            self._gen.send(None)  # start ffmpeg
        except BaseException:
            self.tmp.unlink(missing_ok=True)
            raise
        self.frames = 0
        self.done = False
        self.encoder_seconds = 0.0
        self._error: BaseException | None = None
        self._queue: queue.Queue | None = None
        self._thread: threading.Thread | None = None
        if threaded:
            self._queue = queue.Queue(maxsize=max(1, queue_frames))
            self._thread = threading.Thread(target=self._pump, name=f"mp4:{self.path.name}", daemon=True)
            self._thread.start()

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


class SceneCamera:
    """The 3-D panel: view and projection matrices for the follow or world camera, rendered by TinyRenderer."""

    def __init__(self, world, config: VideoConfig):
        self.world, self.config = world, config
        self.w, self.h = config.panel_size
        self._proj: dict[int, tuple] = {}

    def _projection(self, client: int):
        if client not in self._proj:
            self._proj[client] = p.computeProjectionMatrixFOV(
                fov=self.config.fov, aspect=self.w / self.h, nearVal=0.05, farVal=200.0, physicsClientId=client
            )
        return self._proj[client]

    def _view(self, client: int, pose):
        c = self.config
        if c.view == "follow":
            target, distance, yaw, pitch = (pose[0], pose[1], 0.0), c.follow_distance, c.follow_yaw, c.follow_pitch
        else:
            sx, sy = self.world.size
            pitch = -70.0
            aspect = self.w / self.h
            half_fov = math.radians(c.fov) / 2
            # fit the field's depth (foreshortened by the tilt) and width, with a margin for the walls
            need = max(sy * math.sin(math.radians(-pitch)) / 2 / math.tan(half_fov), sx / 2 / (math.tan(half_fov) * aspect))
            target, distance, yaw = (sx / 2, sy / 2, 0.0), 1.12 * need + 1.0, 0.0
        return p.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=target, distance=distance, yaw=yaw, pitch=pitch, roll=0.0, upAxisIndex=2, physicsClientId=client
        )

    def render(self, client: int, pose) -> np.ndarray:
        _, _, rgba, _, _ = p.getCameraImage(
            self.w, self.h, self._view(client, pose), self._projection(client), renderer=p.ER_TINY_RENDERER,
            flags=p.ER_NO_SEGMENTATION_MASK, shadow=0, physicsClientId=client,
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(self.h, self.w, 4)[..., :3]


def caption(view) -> str:
    """The caption strip's text for one view."""
    world = getattr(view.sim, "world", None)
    name = getattr(world, "name", "")
    x, y, _ = view.pose
    return f"t {view.t:7.2f} s   planner {view.planner}   status {view.status}   {name}   ({x:.2f}, {y:.2f})"


class VideoRecorder:
    """An :class:`~rna_bullet.runner.Observer` that writes the run to an MP4 (module docstring).

    ``stats`` holds the seconds the loop spent rendering (``render``:
    getCameraImage), drawing the planner panel and caption (``panel``) and
    handing frames to the encoder (``encode``: queueing them, and finishing
    the file at the end), the seconds of the pipe writes to ffmpeg themselves
    (``encoder``, on the writer thread; known once the file is finished), and
    the number of frames written and rendered (a tick that is due several
    frames renders once and writes it several times).
    """

    def __init__(self, path: str | Path, world, config: VideoConfig | None = None):
        self.path = Path(path)
        self.world = world
        self.config = config or VideoConfig()
        self.camera = SceneCamera(world, self.config)
        pw, ph = self.config.panel_size
        self.panel = PlannerPanel(world, pw, ph)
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

    def frame(self, view) -> np.ndarray:
        """One whole frame for a view (also usable without writing a file)."""
        pw = self.config.width
        out = np.empty((self.config.height, 2 * pw, 3), dtype=np.uint8)
        t0 = time.perf_counter()
        out[CAPTION_HEIGHT:, :pw] = self.camera.render(view.sim.client, view.pose)
        t1 = time.perf_counter()
        out[CAPTION_HEIGHT:, pw:] = self.panel.render(view)
        out[:CAPTION_HEIGHT] = CAPTION_BG
        draw.text(out, 4, (CAPTION_HEIGHT - draw.GLYPH_H) // 2, caption(view), CAPTION_FG)
        out[CAPTION_HEIGHT:, pw - 1] = BACKGROUND  # a thin divider between the panels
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

    def close(self) -> None:
        """Abort unless :meth:`on_end` has finished the file."""
        if self.finished is None:
            self.abort()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001, S110 - nothing to report to from a finaliser
            pass
