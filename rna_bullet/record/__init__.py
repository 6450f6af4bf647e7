"""Recordings and pictures: an offscreen MP4 of a run (:mod:`.video`, drawn with numpy and Pillow), a picture of
the whole run (:mod:`.plot`) and the benchmark's summary picture (:mod:`.summary`), both drawn with matplotlib
(:mod:`.figures`: Agg, no pyplot, PNG / SVG / PDF by the file name), and a Rerun recording to scrub through
(:mod:`.rerun`, ``run --rerun``; the ``[viz]`` extra).

All write to a temporary sibling of the target and rename it when complete
(:func:`rna_bullet.io.publish`), so a target path holds a whole file or nothing new.
"""

from __future__ import annotations

__all__ = ["PlotConfig", "VideoConfig", "VideoRecorder", "plot_run"]


def __getattr__(name: str):  # lazy, so importing the package does not start pybullet or ffmpeg
    if name in ("VideoConfig", "VideoRecorder"):
        from . import video

        return getattr(video, name)
    if name in ("PlotConfig", "plot_run"):
        from . import plot

        return getattr(plot, name)
    raise AttributeError(name)
