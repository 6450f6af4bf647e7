"""Tiny numpy raster primitives for the recordings: rectangles, thick polylines, discs, text.

Images are ``(H, W, 3)`` uint8 arrays, indexed ``img[row, col]``; points are
``(x, y)`` in pixels with x to the right and y **down** (image convention);
the callers convert metres to pixels. Everything clips to the image, so a
shape partly or wholly outside it is drawn partly or not at all.

The text uses a built-in 5×7 bitmap font (the classic column-encoded one),
so no PIL or matplotlib is needed.
"""

from __future__ import annotations

import numpy as np

Colour = tuple[int, int, int]

# 5×7 glyphs, one byte per column, bit 0 = top row.
_FONT: dict[str, tuple[int, int, int, int, int]] = {
    " ": (0x00, 0x00, 0x00, 0x00, 0x00), "!": (0x00, 0x00, 0x5F, 0x00, 0x00), '"': (0x00, 0x07, 0x00, 0x07, 0x00),
    "#": (0x14, 0x7F, 0x14, 0x7F, 0x14), "%": (0x23, 0x13, 0x08, 0x64, 0x62), "'": (0x00, 0x05, 0x03, 0x00, 0x00),
    "(": (0x00, 0x1C, 0x22, 0x41, 0x00), ")": (0x00, 0x41, 0x22, 0x1C, 0x00), "*": (0x14, 0x08, 0x3E, 0x08, 0x14),
    "+": (0x08, 0x08, 0x3E, 0x08, 0x08), ",": (0x00, 0x50, 0x30, 0x00, 0x00), "-": (0x08, 0x08, 0x08, 0x08, 0x08),
    ".": (0x00, 0x60, 0x60, 0x00, 0x00), "/": (0x20, 0x10, 0x08, 0x04, 0x02), ":": (0x00, 0x36, 0x36, 0x00, 0x00),
    "<": (0x08, 0x14, 0x22, 0x41, 0x00), "=": (0x14, 0x14, 0x14, 0x14, 0x14), ">": (0x00, 0x41, 0x22, 0x14, 0x08),
    "?": (0x02, 0x01, 0x51, 0x09, 0x06), "[": (0x00, 0x7F, 0x41, 0x41, 0x00), "]": (0x00, 0x41, 0x41, 0x7F, 0x00),
    "_": (0x40, 0x40, 0x40, 0x40, 0x40), "|": (0x00, 0x00, 0x7F, 0x00, 0x00),
    "0": (0x3E, 0x51, 0x49, 0x45, 0x3E), "1": (0x00, 0x42, 0x7F, 0x40, 0x00), "2": (0x42, 0x61, 0x51, 0x49, 0x46),
    "3": (0x21, 0x41, 0x45, 0x4B, 0x31), "4": (0x18, 0x14, 0x12, 0x7F, 0x10), "5": (0x27, 0x45, 0x45, 0x45, 0x39),
    "6": (0x3C, 0x4A, 0x49, 0x49, 0x30), "7": (0x01, 0x71, 0x09, 0x05, 0x03), "8": (0x36, 0x49, 0x49, 0x49, 0x36),
    "9": (0x06, 0x49, 0x49, 0x29, 0x1E),
    "A": (0x7E, 0x11, 0x11, 0x11, 0x7E), "B": (0x7F, 0x49, 0x49, 0x49, 0x36), "C": (0x3E, 0x41, 0x41, 0x41, 0x22),
    "D": (0x7F, 0x41, 0x41, 0x22, 0x1C), "E": (0x7F, 0x49, 0x49, 0x49, 0x41), "F": (0x7F, 0x09, 0x09, 0x09, 0x01),
    "G": (0x3E, 0x41, 0x49, 0x49, 0x7A), "H": (0x7F, 0x08, 0x08, 0x08, 0x7F), "I": (0x00, 0x41, 0x7F, 0x41, 0x00),
    "J": (0x20, 0x40, 0x41, 0x3F, 0x01), "K": (0x7F, 0x08, 0x14, 0x22, 0x41), "L": (0x7F, 0x40, 0x40, 0x40, 0x40),
    "M": (0x7F, 0x02, 0x0C, 0x02, 0x7F), "N": (0x7F, 0x04, 0x08, 0x10, 0x7F), "O": (0x3E, 0x41, 0x41, 0x41, 0x3E),
    "P": (0x7F, 0x09, 0x09, 0x09, 0x06), "Q": (0x3E, 0x41, 0x51, 0x21, 0x5E), "R": (0x7F, 0x09, 0x19, 0x29, 0x46),
    "S": (0x46, 0x49, 0x49, 0x49, 0x31), "T": (0x01, 0x01, 0x7F, 0x01, 0x01), "U": (0x3F, 0x40, 0x40, 0x40, 0x3F),
    "V": (0x1F, 0x20, 0x40, 0x20, 0x1F), "W": (0x3F, 0x40, 0x38, 0x40, 0x3F), "X": (0x63, 0x14, 0x08, 0x14, 0x63),
    "Y": (0x07, 0x08, 0x70, 0x08, 0x07), "Z": (0x61, 0x51, 0x49, 0x45, 0x43),
    "a": (0x20, 0x54, 0x54, 0x54, 0x78), "b": (0x7F, 0x48, 0x44, 0x44, 0x38), "c": (0x38, 0x44, 0x44, 0x44, 0x20),
    "d": (0x38, 0x44, 0x44, 0x48, 0x7F), "e": (0x38, 0x54, 0x54, 0x54, 0x18), "f": (0x08, 0x7E, 0x09, 0x01, 0x02),
    "g": (0x0C, 0x52, 0x52, 0x52, 0x3E), "h": (0x7F, 0x08, 0x04, 0x04, 0x78), "i": (0x00, 0x44, 0x7D, 0x40, 0x00),
    "j": (0x20, 0x40, 0x44, 0x3D, 0x00), "k": (0x7F, 0x10, 0x28, 0x44, 0x00), "l": (0x00, 0x41, 0x7F, 0x40, 0x00),
    "m": (0x7C, 0x04, 0x18, 0x04, 0x78), "n": (0x7C, 0x08, 0x04, 0x04, 0x78), "o": (0x38, 0x44, 0x44, 0x44, 0x38),
    "p": (0x7C, 0x14, 0x14, 0x14, 0x08), "q": (0x08, 0x14, 0x14, 0x18, 0x7C), "r": (0x7C, 0x08, 0x04, 0x04, 0x08),
    "s": (0x48, 0x54, 0x54, 0x54, 0x20), "t": (0x04, 0x3F, 0x44, 0x40, 0x20), "u": (0x3C, 0x40, 0x40, 0x20, 0x7C),
    "v": (0x1C, 0x20, 0x40, 0x20, 0x1C), "w": (0x3C, 0x40, 0x30, 0x40, 0x3C), "x": (0x44, 0x28, 0x10, 0x28, 0x44),
    "y": (0x0C, 0x50, 0x50, 0x50, 0x3C), "z": (0x44, 0x64, 0x54, 0x4C, 0x44),
}
GLYPH_W, GLYPH_H = 5, 7
ADVANCE = GLYPH_W + 1  # pixels per character at scale 1


def _glyph_masks() -> dict[str, np.ndarray]:
    rows = np.arange(GLYPH_H)[:, None]
    return {ch: ((np.asarray(cols)[None, :] >> rows) & 1).astype(bool) for ch, cols in _FONT.items()}


_GLYPHS = _glyph_masks()


def text_size(s: str, scale: int = 1) -> tuple[int, int]:
    """(width, height) in pixels of ``s`` drawn by :func:`text`."""
    return (max(len(s) * ADVANCE - 1, 0) * scale, GLYPH_H * scale)


def text(img: np.ndarray, x: int, y: int, s: str, colour: Colour, scale: int = 1) -> None:
    """Draw ``s`` with its top-left corner at pixel (x, y); unknown characters show as '?'."""
    if not s:
        return
    mask = np.zeros((GLYPH_H, len(s) * ADVANCE), dtype=bool)
    for k, ch in enumerate(s):
        mask[:, k * ADVANCE:k * ADVANCE + GLYPH_W] = _GLYPHS.get(ch, _GLYPHS["?"])
    if scale > 1:
        mask = mask.repeat(scale, axis=0).repeat(scale, axis=1)
    _paint_mask(img, x, y, mask, colour)


def _paint_mask(img: np.ndarray, x: int, y: int, mask: np.ndarray, colour: Colour) -> None:
    h, w = img.shape[:2]
    mh, mw = mask.shape
    x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + mw, w), min(y + mh, h)
    if x0 >= x1 or y0 >= y1:
        return
    sub = mask[y0 - y:y1 - y, x0 - x:x1 - x]
    img[y0:y1, x0:x1][sub] = colour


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
