"""Tiny numpy raster primitives for the recordings: rectangles, thick polylines, discs, polygons, text.

Images are ``(H, W, 3)`` uint8 arrays, indexed ``img[row, col]``; points are
``(x, y)`` in pixels with x to the right and y **down** (image convention);
the callers convert metres to pixels. Everything clips to the image, so a
shape partly or wholly outside it is drawn partly or not at all.

Text is drawn with Pillow in DejaVu Sans (the TrueType font that matplotlib
ships), anti-aliased and blended into the image; without that file, Pillow's
own scalable default font.
"""

from __future__ import annotations

import functools
import importlib.util
from pathlib import Path

import numpy as np

Colour = tuple[int, int, int]

TEXT_SIZE = 15  # pixels: the font's em size, readable in a 1280 × 480 frame


@functools.lru_cache(maxsize=16)
def font(size: int = TEXT_SIZE):
    """The recordings' font at ``size`` pixels (cached)."""
    from PIL import ImageFont

    spec = importlib.util.find_spec("matplotlib")
    if spec is not None and spec.origin:
        path = Path(spec.origin).parent / "mpl-data" / "fonts" / "ttf" / "DejaVuSans.ttf"
        if path.is_file():
            return ImageFont.truetype(str(path), size)
    return ImageFont.load_default(size)


def line_height(size: int = TEXT_SIZE) -> int:
    """Pixels from the top of the tallest letter to the bottom of the lowest descender."""
    ascent, descent = font(size).getmetrics()
    return ascent + descent


def text_size(s: str, size: int = TEXT_SIZE) -> tuple[int, int]:
    """(width, height) in pixels of ``s`` drawn by :func:`text`."""
    return (int(np.ceil(font(size).getlength(s))) if s else 0, line_height(size))


def text_mask(s: str, size: int = TEXT_SIZE) -> np.ndarray:
    """The coverage (0…1, float32) of ``s`` in a box of :func:`text_size`."""
    from PIL import Image, ImageDraw

    w, h = text_size(s, size)
    im = Image.new("L", (max(w, 1), h))
    ImageDraw.Draw(im).text((0, 0), s, font=font(size), fill=255)
    return np.asarray(im, dtype=np.float32) / 255.0


def text(img: np.ndarray, x: int, y: int, s: str, colour: Colour, size: int = TEXT_SIZE) -> None:
    """Draw ``s`` with the top-left corner of its :func:`text_size` box at pixel (x, y)."""
    if s:
        paint_alpha(img, int(x), int(y), text_mask(s, size), colour)


def paint_alpha(img: np.ndarray, x: int, y: int, alpha: np.ndarray, colour: Colour) -> None:
    """Blend ``colour`` into ``img`` with the weights ``alpha`` (h, w) placed at (x, y)."""
    h, w = img.shape[:2]
    mh, mw = alpha.shape
    x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + mw, w), min(y + mh, h)
    if x0 >= x1 or y0 >= y1:
        return
    a = alpha[y0 - y:y1 - y, x0 - x:x1 - x, None]
    region = img[y0:y1, x0:x1].astype(np.float32)
    img[y0:y1, x0:x1] = (region + (np.asarray(colour, np.float32) - region) * a + 0.5).astype(np.uint8)


def fill_rect(img: np.ndarray, x0: float, y0: float, x1: float, y1: float, colour: Colour) -> None:
    """Fill the pixels with x0 ≤ col < x1 and y0 ≤ row < y1 (bounds rounded to integers)."""
    h, w = img.shape[:2]
    c0, r0 = max(int(np.rint(x0)), 0), max(int(np.rint(y0)), 0)
    c1, r1 = min(int(np.rint(x1)), w), min(int(np.rint(y1)), h)
    if c0 < c1 and r0 < r1:
        img[r0:r1, c0:c1] = colour


def rect_outline(img: np.ndarray, x0: float, y0: float, x1: float, y1: float, colour: Colour, thickness: int = 1) -> None:
    """The border, ``thickness`` pixels wide, of the rectangle of :func:`fill_rect` (drawn inside it)."""
    t = thickness
    fill_rect(img, x0, y0, x1, y0 + t, colour)
    fill_rect(img, x0, y1 - t, x1, y1, colour)
    fill_rect(img, x0, y0, x0 + t, y1, colour)
    fill_rect(img, x1 - t, y0, x1, y1, colour)


def _stamp(img: np.ndarray, cols: np.ndarray, rows: np.ndarray, colour: Colour, thickness: int) -> None:
    """Paint squares of side ``thickness`` centred on the given pixel positions (floats)."""
    h, w = img.shape[:2]
    lo = -(thickness // 2)
    offs = np.arange(lo, lo + thickness)
    shape = (len(cols), thickness, thickness)
    c = np.broadcast_to(np.floor(cols).astype(np.int64)[:, None, None] + offs[None, None, :], shape).ravel()
    r = np.broadcast_to(np.floor(rows).astype(np.int64)[:, None, None] + offs[None, :, None], shape).ravel()
    ok = (c >= 0) & (c < w) & (r >= 0) & (r < h)
    img[r[ok], c[ok]] = colour


def polyline_pixels(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sample points at most half a pixel apart along a polyline (N, 2) of (x, y) pixel points."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) == 0:
        return np.zeros(0), np.zeros(0)
    if len(pts) == 1:
        return pts[:, 0], pts[:, 1]
    seg = np.diff(pts, axis=0)
    n = np.maximum(np.ceil(np.hypot(seg[:, 0], seg[:, 1]) * 2.0).astype(np.int64), 1)
    k = np.repeat(np.arange(len(seg)), n)
    u = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    xy = pts[k] + seg[k] * u[:, None]
    xy = np.vstack([xy, pts[-1:]])
    return xy[:, 0], xy[:, 1]


def polyline(img: np.ndarray, points: np.ndarray, colour: Colour, thickness: int = 1) -> None:
    """A polyline through (x, y) pixel points, ``thickness`` pixels wide."""
    cols, rows = polyline_pixels(points)
    if len(cols):
        _stamp(img, cols, rows, colour, thickness)


def disc(img: np.ndarray, cx: float, cy: float, radius: float, colour: Colour) -> None:
    """Fill the pixels whose centres lie within ``radius`` of (cx, cy)."""
    h, w = img.shape[:2]
    r0, r1 = max(int(np.floor(cy - radius)), 0), min(int(np.ceil(cy + radius)) + 1, h)
    c0, c1 = max(int(np.floor(cx - radius)), 0), min(int(np.ceil(cx + radius)) + 1, w)
    if r0 >= r1 or c0 >= c1:
        return
    rr, cc = np.mgrid[r0:r1, c0:c1]
    inside = (cc + 0.5 - cx) ** 2 + (rr + 0.5 - cy) ** 2 <= radius * radius
    img[r0:r1, c0:c1][inside] = colour


def circle(img: np.ndarray, cx: float, cy: float, radius: float, colour: Colour, thickness: int = 1) -> None:
    """The outline of a circle, ``thickness`` pixels wide."""
    n = max(int(np.ceil(2 * np.pi * max(radius, 1.0) * 2)), 8)
    a = np.linspace(0.0, 2 * np.pi, n + 1)
    polyline(img, np.stack([cx + radius * np.cos(a), cy + radius * np.sin(a)], axis=1), colour, thickness)


def arrow(img: np.ndarray, x0: float, y0: float, x1: float, y1: float, colour: Colour, thickness: int = 1, head: float = 5.0) -> None:
    """A line from (x0, y0) to (x1, y1) with a two-stroke head at (x1, y1)."""
    polyline(img, np.array([[x0, y0], [x1, y1]]), colour, thickness)
    d = np.array([x1 - x0, y1 - y0], dtype=float)
    n = float(np.hypot(*d))
    if n < 1e-9:
        return
    d /= n
    for s in (1.0, -1.0):
        c, si = np.cos(s * 2.6), np.sin(s * 2.6)
        back = np.array([c * d[0] - si * d[1], si * d[0] + c * d[1]]) * min(head, n)
        polyline(img, np.array([[x1, y1], [x1 + back[0], y1 + back[1]]]), colour, thickness)


def cross(img: np.ndarray, cx: float, cy: float, half: float, colour: Colour, thickness: int = 1) -> None:
    """An X of half-size ``half`` centred on (cx, cy)."""
    polyline(img, np.array([[cx - half, cy - half], [cx + half, cy + half]]), colour, thickness)
    polyline(img, np.array([[cx - half, cy + half], [cx + half, cy - half]]), colour, thickness)


def blend(img: np.ndarray, mask: np.ndarray, colour: Colour, alpha: float) -> None:
    """Mix ``colour`` into the pixels of ``mask`` with weight ``alpha``."""
    if mask.any():
        px = img[mask].astype(np.float32)
        img[mask] = np.clip(px * (1.0 - alpha) + np.asarray(colour, np.float32) * alpha + 0.5, 0, 255).astype(np.uint8)


def fill_polygon(img: np.ndarray, points, colour: Colour) -> None:
    """Fill the pixels whose centres lie inside the polygon (N, 2) of (x, y) pixel points (even–odd rule)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    h, w = img.shape[:2]
    c0, r0 = max(int(np.floor(pts[:, 0].min())), 0), max(int(np.floor(pts[:, 1].min())), 0)
    c1, r1 = min(int(np.ceil(pts[:, 0].max())) + 1, w), min(int(np.ceil(pts[:, 1].max())) + 1, h)
    if len(pts) < 3 or c0 >= c1 or r0 >= r1:
        return
    px = np.arange(c0, c1) + 0.5
    py = (np.arange(r0, r1) + 0.5)[:, None]
    inside = np.zeros((r1 - r0, c1 - c0), dtype=bool)
    for (xa, ya), (xb, yb) in zip(pts, np.roll(pts, -1, axis=0)):
        if ya == yb:
            continue
        crosses = (ya <= py) != (yb <= py)
        x_at = xa + (py - ya) * (xb - xa) / (yb - ya)
        inside ^= crosses & (px < x_at)
    img[r0:r1, c0:c1][inside] = colour


def legend_layout(labels, width: int, size: int = TEXT_SIZE) -> list[list[int]]:
    """The entries (indices into ``labels``) of each row of a legend ``width`` pixels wide: as many per row as fit."""
    pad, side = legend_metrics(size)
    rows: list[list[int]] = [[]]
    x = pad
    for k, label in enumerate(labels):
        w = side + pad // 2 + text_size(label, size)[0]
        if rows[-1] and x + w > width - pad:
            rows.append([])
            x = pad
        rows[-1].append(k)
        x += w + 2 * pad
    return rows if rows[0] else []


def legend_metrics(size: int = TEXT_SIZE) -> tuple[int, int]:
    """(padding, swatch side) in pixels of a legend in text of ``size`` pixels."""
    return max(4, size // 2), line_height(size) - 2


def legend_height(labels, width: int, size: int = TEXT_SIZE) -> int:
    """Pixels of a legend strip ``width`` wide (see :func:`legend_strip`)."""
    n = len(legend_layout(labels, width, size))
    return n * (line_height(size) + 4) + 4 if n else 0


def legend_strip(items, width: int, swatch, size: int = TEXT_SIZE, bg: Colour = (20, 20, 24), fg: Colour = (240, 240, 240)) -> np.ndarray:
    """A legend: ``items`` (kind, colour, label) in rows across ``width`` pixels, each entry a swatch and its label.

    ``swatch(img, kind, colour, x0, y0, side)`` draws the entry's sample in the square of ``side`` pixels at (x0, y0).
    """
    labels = [label for _, _, label in items]
    img = np.empty((legend_height(labels, width, size), width, 3), dtype=np.uint8)
    img[:] = bg
    pad, side = legend_metrics(size)
    lh = line_height(size)
    for r, row in enumerate(legend_layout(labels, width, size)):
        y = 4 + r * (lh + 4)
        x = pad
        for k in row:
            kind, colour, label = items[k]
            swatch(img, kind, colour, x, y + (lh - side) // 2, side)
            text(img, x + side + pad // 2, y, label, fg, size)
            x += side + pad // 2 + text_size(label, size)[0] + 2 * pad
    return img
