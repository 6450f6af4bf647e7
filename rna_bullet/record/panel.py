"""The planner's view of one control tick, drawn with numpy (the right half of a recording frame).

What it shows, bottom layer first: the memory grid (unknown / free /
occupied), the cells the scout ants marked (tinted), the temporary obstacles
of a predicted collision, the visual domain's outline, the trajectory so far,
the MSAC path and its sub-goal, the goal, the tracked movers with velocity
arrows (1 s of motion), the predicted collision points, a scale bar (a round
number of metres, about a quarter of the field's width at most, labelled, in
the corner of the field farthest from the start and the goal: :func:`scale_bar`),
and the robot (a disc of its footprint, at least :data:`ROBOT_MIN_PX` in
radius, with a white notched arrowhead along its heading). :data:`LEGEND`
names the colours.

Geometry (the contract tests and readers rely on): for a panel of ``W × H``
pixels and a grid of ``nx × ny`` cells,

* ``s = min(W / nx, H / ny)``, floored to an integer when it is at least 1
  (pixels per cell);
* ``ox = floor((W − nx·s) / 2)``, ``oy = floor((H − ny·s) / 2)`` (the field is
  centred);
* cell ``(i, j)`` covers columns ``[ox + i·s, ox + (i+1)·s)`` and rows
  ``[oy + (ny−1−j)·s, oy + (ny−j)·s)`` — y up, as in the world;
* the point ``(x, y)`` in metres is at column ``ox + x/δ·s``, row
  ``oy + (ny − y/δ)·s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import draw

# Colours (RGB). PATH is used by nothing else, so a test can find the path by colour.
BACKGROUND = (45, 45, 48)
UNKNOWN_C = (150, 150, 150)
FREE_C = (238, 238, 238)
OCCUPIED_C = (25, 25, 25)
MARKED = (255, 205, 0)  # blended into the cells the ants marked
MARKED_ALPHA = 0.35
TEMPORARY = (235, 125, 0)
VD = (0, 160, 160)
TRAJECTORY = (40, 100, 230)
PATH = (225, 0, 205)
SUBGOAL = (0, 170, 0)
GOAL = (123, 44, 191)
TRACK = (220, 30, 30)  # the movers' red of the 3-D scene
PREDICTED = (255, 150, 0)
ROBOT = (10, 40, 120)
HEADING = (255, 255, 255)
ROBOT_MIN_PX = 8.0  # the robot's drawn radius at least, so its heading shows at any scale
SCALE_C = (250, 250, 250)  # the scale bar and its label: near white, not the robot's heading white
SCALE_BG_ALPHA = 0.75  # the scale bar's backdrop: BACKGROUND blended over the map
SCALE_FRACTION = 0.25  # the bar is at most this part of the field's drawn width

# The legend strip under the panel, in drawing order: (swatch, colour, label); swatches as in draw.legend_strip.
LEGEND = (
    ("cell", FREE_C, "free"), ("cell", OCCUPIED_C, "occupied"), ("cell", UNKNOWN_C, "unknown"),
    ("cell", tuple(round(f * (1 - MARKED_ALPHA) + m * MARKED_ALPHA) for f, m in zip(FREE_C, MARKED)), "marked by the ants"),
    ("cell", TEMPORARY, "temporary obstacle"), ("outline", VD, "visual domain"), ("line", TRAJECTORY, "trajectory"),
    ("path", PATH, "MSAC path"), ("outline", SUBGOAL, "sub-goal"), ("cross", GOAL, "goal"),
    ("track", TRACK, "mover seen, 1 s ahead"), ("cross", PREDICTED, "predicted collision"), ("robot", ROBOT, "robot, heading"),
)

_STATE_LUT = np.array([UNKNOWN_C, FREE_C, OCCUPIED_C], dtype=np.uint8)


@dataclass(frozen=True)
class PanelGeometry:
    """Where the field's cells fall in a panel of ``width × height`` pixels (see the module docstring)."""

    width: int
    height: int
    shape: tuple[int, int]  # (nx, ny)
    cell: float  # δ, metres
    scale: float  # pixels per cell
    ox: int
    oy: int

    @classmethod
    def fit(cls, shape: tuple[int, int], cell: float, width: int, height: int) -> PanelGeometry:
        nx, ny = shape
        s = min(width / nx, height / ny)
        if s >= 1.0:
            s = float(math.floor(s))
        ox = math.floor((width - nx * s) / 2)
        oy = math.floor((height - ny * s) / 2)
        return cls(width, height, (int(nx), int(ny)), float(cell), s, ox, oy)

    def to_px(self, xy) -> np.ndarray:
        """Metres (…, 2) → pixel (column, row) floats (…, 2)."""
        xy = np.asarray(xy, dtype=float)
        col = self.ox + xy[..., 0] / self.cell * self.scale
        row = self.oy + (self.shape[1] - xy[..., 1] / self.cell) * self.scale
        return np.stack([col, row], axis=-1)

    def cell_rect(self, i: int, j: int) -> tuple[float, float, float, float]:
        """(x0, y0, x1, y1): the pixel rectangle of cell (i, j), right and bottom edges excluded."""
        s = self.scale
        return (self.ox + i * s, self.oy + (self.shape[1] - 1 - j) * s, self.ox + (i + 1) * s, self.oy + (self.shape[1] - j) * s)

    def cell_center_px(self, ij) -> np.ndarray:
        """Pixel (column, row) floats of the centres of cells (…, 2)."""
        ij = np.asarray(ij, dtype=float)
        s = self.scale
        return np.stack([self.ox + (ij[..., 0] + 0.5) * s, self.oy + (self.shape[1] - ij[..., 1] - 0.5) * s], axis=-1)

    def pixel_cells(self) -> tuple[np.ndarray, np.ndarray]:
        """For each column the cell index i, for each row the cell index j; −1 outside the field."""
        s = self.scale
        cols = np.floor((np.arange(self.width) + 0.5 - self.ox) / s).astype(np.int64)
        rows = self.shape[1] - 1 - np.floor((np.arange(self.height) + 0.5 - self.oy) / s).astype(np.int64)
        cols[(cols < 0) | (cols >= self.shape[0])] = -1
        rows[(rows < 0) | (rows >= self.shape[1])] = -1
        return cols, rows


@dataclass(frozen=True)
class ScaleBar:
    """Where a scale bar falls in a panel (pixels): the bar from column ``x0`` to ``x1`` (excluded), rows ``y0`` to
    ``y1`` (excluded), standing for ``metres``; its label; the backdrop ``box`` (x0, y0, x1, y1) that holds both."""

    metres: float
    x0: int
    x1: int
    y0: int
    y1: int
    label: str
    text_size: int
    box: tuple[int, int, int, int]


def scale_bar(geom: PanelGeometry, world, text_size: int = draw.TEXT_SIZE) -> ScaleBar | None:
    """The scale bar of a panel of ``world``: the longest of 1, 2, 5 × 10^k metres within :data:`SCALE_FRACTION` of the
    field's drawn width, in the corner of the field (inset 4 pixels) farthest from the start and the goal; None when it
    would not fit in half the panel's width and a third of its height (a thumbnail)."""
    ppm = geom.scale / geom.cell
    nx, ny = geom.shape
    field_px = nx * geom.scale
    nice = [k * 10.0 ** e for e in range(-2, 5) for k in (1, 2, 5)]
    metres = max([m for m in nice if m * ppm <= SCALE_FRACTION * field_px], default=nice[0])
    length = round(metres * ppm)
    label = f"{metres:g} m"
    pad, lh = 4, draw.line_height(text_size)
    thick = max(2, round(lh / 6))
    w = max(length, draw.text_size(label, text_size)[0]) + 2 * pad
    h = lh + thick + 2 * pad
    if w > geom.width / 2 or h > geom.height / 3:
        return None
    fx0, fy0 = max(geom.ox, 0) + 4, max(geom.oy, 0) + 4  # the field's drawn rectangle, clipped to the panel, inset
    fx1, fy1 = min(geom.ox + field_px, geom.width) - 4, min(geom.oy + ny * geom.scale, geom.height) - 4
    corners = [(fx1 - w, fy1 - h), (fx0, fy0), (fx0, fy1 - h), (fx1 - w, fy0)]  # bottom right first: ties go there

    avoid = geom.to_px([world.spawn_point, world.grid.center(world.goal_cell)])

    def room(corner):
        cx, cy = corner[0] + w / 2, corner[1] + h / 2
        return min(math.dist((cx, cy), tuple(p)) for p in avoid)

    bx, by = (round(v) for v in max(corners, key=room))
    x0 = bx + (w - length) // 2
    y1 = by + h - pad
    return ScaleBar(metres, x0, x0 + length, y1 - thick, y1, label, text_size, (bx, by, bx + w, by + h))


def draw_scale_bar(img: np.ndarray, bar: ScaleBar | None) -> None:
    """The bar of :func:`scale_bar` with end ticks and its label centred above it, on a translucent backdrop."""
    if bar is None:
        return
    bx0, by0, bx1, by1 = bar.box
    backdrop = np.zeros(img.shape[:2], dtype=bool)
    backdrop[max(by0, 0):by1, max(bx0, 0):bx1] = True
    draw.blend(img, backdrop, BACKGROUND, SCALE_BG_ALPHA)
    draw.fill_rect(img, bar.x0, bar.y0, bar.x1, bar.y1, SCALE_C)
    tick = bar.y1 - bar.y0 + 3
    draw.fill_rect(img, bar.x0, bar.y1 - tick, bar.x0 + 2, bar.y1, SCALE_C)
    draw.fill_rect(img, bar.x1 - 2, bar.y1 - tick, bar.x1, bar.y1, SCALE_C)
    tw = draw.text_size(bar.label, bar.text_size)[0]
    draw.text(img, (bar.x0 + bar.x1 - tw) // 2, bar.y0 - draw.line_height(bar.text_size), bar.label, SCALE_C, bar.text_size)


class PlannerPanel:
    """Draws :class:`~rna_bullet.episode.LoopView` states as the planner sees them.

    Keeps one piece of state between frames, the trajectory already drawn (a
    pixel mask grown with each new sample), so a long run costs the same per
    frame as a short one. Reads the view; never changes it.
    """

    def __init__(self, world, width: int, height: int, text_size: int = draw.TEXT_SIZE):
        self.world = world
        self.grid = world.grid
        self.geom = PanelGeometry.fit(self.grid.shape, world.cell, width, height)
        cols, rows = self.geom.pixel_cells()
        nx, ny = self.grid.shape
        # pixels outside the field index an extra row/column of background colour
        self._cols, self._rows = np.where(cols < 0, nx, cols), np.where(rows < 0, ny, rows)
        self._colours = np.empty((ny + 1, nx + 1, 3), dtype=np.uint8)  # [j, i]: the cell colours, transposed
        self._traj_mask = np.zeros((height, width), dtype=bool)
        self._traj_drawn = 0
        s = self.geom.scale
        self.line = max(1, round(s / 6))  # stroke width of thin features
        self.dot = max(2, round(s * 0.4))  # side of the path's cell marks
        self.goal_px = self.geom.cell_center_px(world.goal_cell)
        self.scale_bar = scale_bar(self.geom, world, text_size)
        self.vd_range, self.vd_shape = world.robot.visual_range, world.robot.vd_shape

    # ------------------------------------------------------------------ layers

    def _cells_image(self, memory: np.ndarray, decision) -> np.ndarray:
        """The memory grid with the marked and temporary cells, one colour per cell, scaled to pixels."""
        nx, ny = memory.shape
        colours = state_colours(memory)
        if decision is not None:
            marked = np.asarray(decision.marked, dtype=np.int64).reshape(-1, 2)
            if len(marked):
                ok = (marked[:, 0] >= 0) & (marked[:, 0] < nx) & (marked[:, 1] >= 0) & (marked[:, 1] < ny)
                m = np.zeros(memory.shape, dtype=bool)
                m[marked[ok, 0], marked[ok, 1]] = True
                draw.blend(colours, m, MARKED, MARKED_ALPHA)
            for c in decision.temporary_obstacles:
                if 0 <= c[0] < nx and 0 <= c[1] < ny:
                    colours[c[0], c[1]] = TEMPORARY
        table = self._colours
        table[:ny, :nx] = colours.transpose(1, 0, 2)
        table[ny, :] = BACKGROUND
        table[:, nx] = BACKGROUND
        return np.take(np.take(table, self._rows, axis=0), self._cols, axis=1)  # (H, W, 3)

    def _update_trajectory(self, trajectory) -> None:
        n = len(trajectory)
        if n < self._traj_drawn:  # a different run: start again
            self._traj_mask[:] = False
            self._traj_drawn = 0
        if n == 0 or n == self._traj_drawn:
            return
        first = max(self._traj_drawn - 1, 0)
        pts = np.asarray([s[1:3] for s in trajectory[first:n]], dtype=float)
        cols, rows = draw.polyline_pixels(self.geom.to_px(pts))
        layer = np.zeros(self._traj_mask.shape + (3,), dtype=np.uint8)
        draw._stamp(layer, cols, rows, (1, 1, 1), self.line)
        self._traj_mask |= layer[..., 0] > 0
        self._traj_drawn = n

    # ------------------------------------------------------------------ the frame

    def render(self, view) -> np.ndarray:
        """The panel for one view, ``(height, width, 3)`` uint8."""
        g, s = self.geom, self.geom.scale
        decision = view.decision
        img = self._cells_image(view.memory, decision)
        robot_cell = self.grid.cell_of(view.pose[:2])
        kind, extent = vd_outline(self.grid.shape, robot_cell, self.vd_range, self.vd_shape)
        if kind == "circle":
            c = g.cell_center_px(robot_cell)
            draw.circle(img, c[0], c[1], extent * s, VD, self.line)
        else:
            i0, j0, i1, j1 = extent
            x0, y0, _, _ = g.cell_rect(i0, j1)
            _, _, x1, y1 = g.cell_rect(i1, j0)
            draw.rect_outline(img, x0, y0, x1, y1, VD, self.line)
        self._update_trajectory(view.trajectory)
        img[self._traj_mask] = TRAJECTORY
        if decision is not None and len(decision.path):
            centres = g.cell_center_px(np.asarray(decision.path, dtype=float).reshape(-1, 2))
            draw.polyline(img, centres, PATH, self.line)
            half = self.dot / 2
            for cx, cy in centres:
                draw.fill_rect(img, cx - half, cy - half, cx + half, cy + half, PATH)
        if decision is not None and decision.subgoal is not None:
            x0, y0, x1, y1 = g.cell_rect(*decision.subgoal)
            draw.rect_outline(img, x0, y0, x1, y1, SUBGOAL, max(1, self.line))
        draw.cross(img, self.goal_px[0], self.goal_px[1], max(s * 0.4, 2.0), GOAL, self.line + 1)
        for tr in view.tracks:
            c = g.to_px(tr.position)
            draw.circle(img, c[0], c[1], max(tr.radius / g.cell * s, 2.0), TRACK, self.line)
            e = g.to_px((tr.position[0] + tr.velocity[0], tr.position[1] + tr.velocity[1]))  # one second ahead
            draw.arrow(img, c[0], c[1], e[0], e[1], TRACK, self.line, head=max(s * 0.5, 4.0))
        if decision is not None:
            for pc in decision.predicted_collisions:
                c = g.to_px(pc.position)
                draw.cross(img, c[0], c[1], max(s * 0.3, 2.0), PREDICTED, self.line)
        draw_scale_bar(img, self.scale_bar)
        x, y, yaw = view.pose
        c = g.to_px((x, y))
        footprint = getattr(view, "robot_radius", 0.17)
        robot(img, c[0], c[1], max(footprint / g.cell * s, ROBOT_MIN_PX), yaw)
        return img


def state_colours(memory: np.ndarray) -> np.ndarray:
    """The memory grid's cells in the panel's colours (unknown / free / occupied), ``(nx, ny, 3)`` uint8."""
    return _STATE_LUT[np.minimum(memory, 2)]


def vd_outline(shape: tuple[int, int], robot_cell, r: int, vd_shape: str) -> tuple[str, float | tuple[int, int, int, int]]:
    """The visual domain's outline as drawn, in cells: ("circle", its radius about the robot cell's centre), or
    ("square", (i0, j0, i1, j1): the in-field cells it spans, inclusive; there are no cells beyond the field to see)."""
    if vd_shape == "circle":
        return "circle", r + 0.5
    (ci, cj), (nx, ny) = robot_cell, shape
    return "square", (max(ci - r, 0), max(cj - r, 0), min(ci + r, nx - 1), min(cj + r, ny - 1))


def robot(img: np.ndarray, cx: float, cy: float, radius: float, yaw: float, colour=ROBOT) -> None:
    """The robot seen from above: a disc with a white notched arrowhead pointing along ``yaw`` (radians, counter-clockwise from +x)."""
    draw.disc(img, cx, cy, radius, colour)
    d = np.array([math.cos(yaw), -math.sin(yaw)])  # image y is down
    n = np.array([-d[1], d[0]])
    c = np.array([cx, cy])
    r = radius
    draw.fill_polygon(img, [c + 0.95 * r * d, c - 0.55 * r * d + 0.55 * r * n, c - 0.15 * r * d, c - 0.55 * r * d - 0.55 * r * n], HEADING)


def swatch(img: np.ndarray, kind: str, colour, x0: int, y0: int, side: int) -> None:
    """A legend sample of one of the panel's layers in the square of ``side`` pixels at (x0, y0)."""
    x1, y1 = x0 + side, y0 + side
    cx, cy, h = x0 + side / 2, y0 + side / 2, side / 2
    if kind == "cell":
        draw.fill_rect(img, x0, y0, x1, y1, colour)
        draw.rect_outline(img, x0, y0, x1, y1, (130, 130, 130))
    elif kind == "outline":
        draw.rect_outline(img, x0 + 1, y0 + 1, x1 - 1, y1 - 1, colour, 2)
    elif kind == "line":
        draw.polyline(img, np.array([[x0, cy], [x1, cy]]), colour, 3)
    elif kind == "path":
        draw.polyline(img, np.array([[x0, cy], [x1, cy]]), colour, 2)
        for px in (x0 + side * 0.2, x0 + side * 0.8):
            draw.fill_rect(img, px - 2, cy - 2, px + 2, cy + 2, colour)
    elif kind == "cross":
        draw.cross(img, cx, cy, h * 0.7, colour, 3)
    elif kind == "track":
        draw.circle(img, x0 + h * 0.7, cy, h * 0.6, colour, 2)
        draw.arrow(img, x0 + h * 0.7, cy, x1, cy, colour, 2, head=h * 0.6)
    elif kind == "robot":
        robot(img, cx, cy, h, 0.0, colour)
    else:
        raise ValueError(f"unknown legend swatch {kind!r}")


def legend(width: int, size: int = draw.TEXT_SIZE) -> np.ndarray:
    """The strip that names the panel's colours (:data:`LEGEND`), ``width`` pixels wide."""
    return draw.legend_strip(LEGEND, width, swatch, size, bg=BACKGROUND)
