"""Matplotlib figures for the pictures (``--plot``, ``summary.png``): made without pyplot, saved atomically.

A :class:`matplotlib.figure.Figure` made directly (no pyplot, so no global
figure manager and no display) draws with the Agg rasteriser; its format
follows the file name: ``.png`` (RGB, exactly the figure's pixel size),
``.svg`` or ``.pdf`` (vector; the same size in points at :data:`DPI`).
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from ..io import publish, temporary_sibling

DPI = 100  # pixels per inch of a PNG; a vector file of W × H pixels is W·72/DPI × H·72/DPI points
FORMATS = (".png", ".svg", ".pdf")


def new_figure(width_px: int, height_px: int, layout_width: int = 0):
    """A figure of ``width_px × height_px`` pixels, white, with no pyplot state.

    Narrower than ``layout_width`` pixels, the figure is laid out at that width and drawn smaller (a lower
    dpi: text, lines and markers shrink with it) instead of crowding its text into the space; a vector file
    then has the laid-out size, ``width_px · s`` with ``s = layout_width / width_px``, times 72/DPI points.
    """
    from matplotlib.figure import Figure

    dpi = DPI * min(1.0, width_px / layout_width) if layout_width else DPI
    return Figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi, facecolor="white")


def plain_number(x: float) -> str:
    """``x`` in positional notation to 3 significant digits, trailing zeros dropped: "0.05", "1", "1.5", "2000"."""
    return np.format_float_positional(x, precision=3, unique=False, fractional=False, trim="-")


@functools.cache
def _plain_log_formatter():
    """The class of :func:`plain_log_ticks` (made at first use: matplotlib is imported only when a picture is drawn)."""
    from matplotlib.ticker import LogFormatter

    class PlainLogFormatter(LogFormatter):
        """The ticks matplotlib's log formatter labels, labelled as :func:`plain_number` instead of "2×10⁰"."""

        def __call__(self, x, pos=None):
            return plain_number(x) if super().__call__(x, pos) else ""

    return PlainLogFormatter


def plain_log_ticks(axis) -> None:
    """Label the ticks of a log-scale ``axis`` (an Axis: ``ax.yaxis``), major and minor, as plain numbers."""
    axis.set_major_formatter(_plain_log_formatter()(labelOnlyBase=False))
    axis.set_minor_formatter(_plain_log_formatter()(labelOnlyBase=False))


def figure_rgb(fig) -> np.ndarray:
    """The figure rasterised by Agg, ``(height, width, 3)`` uint8."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def save_figure(fig, path: str | Path) -> Path:
    """Write the figure in the format of ``path``'s suffix (one of :data:`FORMATS`), atomically; folders created as needed."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"{path}: the picture's file name must end in {', '.join(FORMATS)}")
    tmp = temporary_sibling(path, suffix=suffix)
    try:
        if suffix == ".png":
            from PIL import Image

            Image.fromarray(figure_rgb(fig)).save(tmp, format="PNG", optimize=False)
        else:
            import matplotlib
            from matplotlib.backends.backend_agg import FigureCanvasAgg

            FigureCanvasAgg(fig)  # attach a canvas: Figure.savefig needs one to pick the vector backend
            undated = {"Date": None} if suffix == ".svg" else {"CreationDate": None}  # the same run gives the same file
            with matplotlib.rc_context({"svg.hashsalt": "rna_bullet"}):
                fig.savefig(tmp, format=suffix[1:], dpi=DPI, metadata=undated)
        publish(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
