"""The true world seen from straight above: the left panel of a grid-world recording (no 3-D scene there).

The grid world has no camera, so its recordings show, where physics shows the
3-D scene, the world file's shapes in the scene's colours (walls, boxes,
cylinders; the movers where they are at the frame's time), the start and the
goal as discs on the ground (:func:`draw_start_and_goal`, as the 3-D scene
marks them) and the robot with its heading, on the same geometry as the planner
panel (:class:`.panel.PanelGeometry`), with its scale bar (:func:`.panel.scale_bar`).
The static part is drawn once. numpy only.
"""

from __future__ import annotations

import math

import numpy as np

from ..constants import SCENE_COLOURS
from . import draw
from .panel import BACKGROUND, GOAL, ROBOT_MIN_PX, PanelGeometry, draw_scale_bar, robot, scale_bar

ROBOT_COLOUR = (38, 115, 217)  # the URDF's body material, as the 3-D scene shows it
HEADING_ARROW = (255, 215, 0)  # as over the 3-D scene (video.HEADING_ARROW)
HEADING_LENGTH = 0.45  # metres ahead of the robot's centre
START_MARKER = (255, 255, 255)  # the start's disc on the ground (white, as in the --plot picture)
GOAL_MARKER = GOAL  # the goal's disc on the ground (the planner panel's goal purple)
MARKER_RIM = (20, 20, 20)
MARKER_RADIUS = 1.6  # the markers' radius in robot footprint radii: the robot standing on one leaves its rim in view
MARKER_MIN_PX = 5.0  # and at least this many pixels


def marker_radius(footprint_radius: float, pixels_per_metre: float) -> float:
    """Metres of the start's and goal's discs: :data:`MARKER_RADIUS` footprints, at least :data:`MARKER_MIN_PX` pixels."""
    return max(MARKER_RADIUS * footprint_radius, MARKER_MIN_PX / pixels_per_metre)


def ground_marker(img: np.ndarray, to_px, centre, radius: float, rim: float, colour, visible: np.ndarray | None = None) -> None:
    """A disc of ``radius`` metres on the ground at ``centre``: ``colour`` inside a :data:`MARKER_RIM` rim ``rim`` metres wide.

    ``to_px`` maps ground points (N, 2) in metres to pixel (column, row) floats (N, 2), NaN where it cannot (behind
    a camera): a top view's geometry or a camera's projection (a circle becomes the ellipse it is seen as). A disc
    with a point that does not map is left out. With ``visible`` (a mask of the image), only those pixels are
    painted: the ground that nothing stands in front of.
    """
    a = np.linspace(0.0, 2 * math.pi, 48, endpoint=False)
    unit = np.column_stack([np.cos(a), np.sin(a)])
    outlines = [(to_px(np.asarray(centre, dtype=float) + r * unit), c) for r, c in ((radius, MARKER_RIM), (radius - rim, colour))]
    if not all(np.isfinite(pts).all() for pts, _ in outlines):
        return
    for pts, c in outlines:
        inside = np.zeros(img.shape[:2], dtype=bool)
        draw.fill_polygon(inside, pts, True)
        img[inside if visible is None else inside & visible] = c


def draw_start_and_goal(img: np.ndarray, world, to_px, pixels_per_metre: float, visible: np.ndarray | None = None) -> None:
    """The start (:data:`START_MARKER`) and the goal (:data:`GOAL_MARKER`) of ``world`` as :func:`ground_marker` discs."""
    r = marker_radius(world.robot_model.footprint_radius, pixels_per_metre)
    for centre, colour in ((world.spawn_point, START_MARKER), (world.grid.center(world.goal_cell), GOAL_MARKER)):
        ground_marker(img, to_px, centre, r, max(0.2 * r, 1.5 / pixels_per_metre), colour, visible)


def scene_rgb(kind: str) -> tuple[int, int, int]:
    """A body's colour in the PyBullet scene (constants.SCENE_COLOURS), 0-255."""
    return tuple(round(255 * v) for v in SCENE_COLOURS[kind][:3])


class TopView:
    """Draws the true world at a view's time, ``width × height`` pixels."""

    def __init__(self, world, width: int, height: int, text_size: int = draw.TEXT_SIZE):
        self.world = world
        self.geom = g = PanelGeometry.fit(world.grid.shape, world.cell, width, height)
        img = np.empty((height, width, 3), dtype=np.uint8)
        img[:] = BACKGROUND
        x0, y0 = g.to_px((0.0, world.size[1]))
        x1, y1 = g.to_px((world.size[0], 0.0))
        draw.fill_rect(img, x0, y0, x1, y1, scene_rgb("ground"))
        cols = (np.arange(width) + 0.5 - g.ox) / g.scale * g.cell  # metres of each pixel column's centre
        rows = (g.shape[1] - (np.arange(height) + 0.5 - g.oy) / g.scale) * g.cell
        for b in world.boxes:
            self._fill(img, cols, rows, b.center, math.hypot(*b.size) / 2, scene_rgb("box"), self._box_test(b))
        for c in world.cylinders:
            self._fill(img, cols, rows, c.center, c.radius, scene_rgb("cylinder"),
                       lambda x, y, c=c: np.hypot(x - c.center[0], y - c.center[1]) < c.radius)
        if world.walls:
            draw.rect_outline(img, x0, y0, x1, y1, scene_rgb("wall"), max(2, round(0.1 / g.cell * g.scale)))
        draw_start_and_goal(img, world, g.to_px, g.scale / g.cell)
        self.scale_bar = scale_bar(g, world, text_size)
        draw_scale_bar(img, self.scale_bar)
        self.background = img

    @staticmethod
    def _box_test(b):
        c, s = math.cos(math.radians(b.yaw)), math.sin(math.radians(b.yaw))
        hx, hy = b.size[0] / 2, b.size[1] / 2

        def inside(x, y):
            dx, dy = x - b.center[0], y - b.center[1]
            return (np.abs(c * dx + s * dy) <= hx) & (np.abs(-s * dx + c * dy) <= hy)

        return inside

    @staticmethod
    def _fill(img, cols, rows, centre, reach, colour, inside) -> None:
        """Paint the pixels whose centres the shape covers, testing only its bounding window."""
        i = np.flatnonzero((cols >= centre[0] - reach) & (cols <= centre[0] + reach))
        j = np.flatnonzero((rows >= centre[1] - reach) & (rows <= centre[1] + reach))
        if len(i) and len(j):
            mask = inside(cols[i][None, :], rows[j][:, None])
            sub = img[j[0]:j[-1] + 1, i[0]:i[-1] + 1]
            sub[mask] = colour

    def render(self, view) -> np.ndarray:
        g = self.geom
        img = self.background.copy()
        for m in self.world.movers:
            c = g.to_px(m.position(view.t))
            draw.disc(img, c[0], c[1], max(m.radius / g.cell * g.scale, 2.0), scene_rgb("mover"))
        x, y, yaw = view.pose
        c = g.to_px((x, y))
        robot(img, c[0], c[1], max(view.robot_radius / g.cell * g.scale, ROBOT_MIN_PX), yaw, ROBOT_COLOUR)
        ppm = g.scale / g.cell
        e = g.to_px((x + HEADING_LENGTH * math.cos(yaw), y + HEADING_LENGTH * math.sin(yaw)))
        width = max(2, round(ppm * 0.04))
        draw.arrow(img, c[0], c[1], e[0], e[1], (0, 0, 0), width + 2, head=max(4.0, 0.18 * ppm))
        draw.arrow(img, c[0], c[1], e[0], e[1], HEADING_ARROW, width, head=max(4.0, 0.18 * ppm))
        return img
