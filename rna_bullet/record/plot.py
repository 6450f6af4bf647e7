"""One picture of a whole run over the true map, written as a PNG (numpy + imageio only).

Layers: the true static occupancy (cells, :func:`~rna_bullet.world.static_occupancy`)
with the exact outlines of the boxes and cylinders and the field's walls; the
movers' paths over the run (their scripted positions from t = 0 to the run's
end); the robot's trajectory; the start, the goal and the final pose; the
sub-goals (``result.subgoals``), the predicted collision points
(``result.predicted_points``) and the contacts (``result.collisions``). A
caption on top (world, planner, status, times) and a legend below.

The map uses the geometry of :class:`~rna_bullet.record.panel.PanelGeometry`
(integer pixels per cell when it is at least one, centred).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io import publish, temporary_sibling
from ..world import static_occupancy
from . import draw
from .panel import PanelGeometry

STRIP = 14  # caption and legend strips, pixels
BG = (45, 45, 48)
STRIP_BG = (20, 20, 24)
STRIP_FG = (240, 240, 240)
FREE_C = (246, 246, 246)
STATIC_C = (185, 185, 185)
OUTLINE = (60, 60, 60)
MOVER_PATH = (245, 130, 130)
MOVER_END = (200, 30, 30)
TRAJECTORY = (40, 100, 230)
START = (0, 150, 60)
GOAL = (210, 0, 0)
SUBGOAL = (0, 170, 0)
PREDICTED = (255, 150, 0)
CONTACT = (230, 0, 0)
ROBOT = (10, 40, 120)


@dataclass(frozen=True)
class PlotConfig:
    """The picture's size in pixels; ``height=None`` follows the field's aspect ratio."""

    width: int = 900
    height: int | None = None

    def __post_init__(self):
        if not isinstance(self.width, int) or self.width < 64:
            raise ValueError(f"width must be at least 64 pixels, got {self.width!r}")
        if self.height is not None and (not isinstance(self.height, int) or self.height < 2 * STRIP + 32):
            raise ValueError(f"height must be at least {2 * STRIP + 32} pixels, got {self.height!r}")

    def size_for(self, world) -> tuple[int, int]:
        """(width, height) of the picture for this world."""
        if self.height is not None:
            return self.width, self.height
        sx, sy = world.size
        return self.width, round(self.width * sy / sx) + 2 * STRIP


def run_picture(world, result, config: PlotConfig | None = None) -> np.ndarray:
    """The picture as an ``(height, width, 3)`` uint8 array."""
    config = config or PlotConfig()
    width, height = config.size_for(world)
    img = np.empty((height, width, 3), dtype=np.uint8)
    img[:] = BG
    map_img = img[STRIP:height - STRIP]  # a view: drawing on it draws on the picture
    grid = world.grid
    g = PanelGeometry.fit(grid.shape, world.cell, width, height - 2 * STRIP)
    s = g.scale
    line = max(1, round(s / 8))

    cols, rows = g.pixel_cells()
    inside = (rows[:, None] >= 0) & (cols[None, :] >= 0)
    occ = static_occupancy(world)
    lut = np.array([FREE_C, STATIC_C], dtype=np.uint8)
    cells = lut[occ[np.maximum(cols, 0)[None, :], np.maximum(rows, 0)[:, None]].astype(np.int64)]
    map_img[inside] = cells[inside]

    for b in world.boxes:
        corners = g.to_px(b.corners())
        draw.polyline(map_img, np.vstack([corners, corners[:1]]), OUTLINE, line)
    for c in world.cylinders:
        cx, cy = g.to_px(c.center)
        draw.circle(map_img, cx, cy, c.radius / g.cell * s, OUTLINE, line)
    x0, y0 = g.to_px((0.0, world.size[1]))
    x1, y1 = g.to_px((world.size[0], 0.0))
    draw.rect_outline(map_img, x0 - line, y0 - line, x1 + line, y1 + line, OUTLINE if world.walls else STATIC_C, line + 1)

    t_end = max(float(result.sim_time), 0.0)
    for m in world.movers:
        ts = np.linspace(0.0, t_end, max(math.ceil(t_end / 0.05), 1) + 1)
        pts = g.to_px(np.array([m.position(t) for t in ts]))
        draw.polyline(map_img, pts, MOVER_PATH, line)
        draw.circle(map_img, pts[-1, 0], pts[-1, 1], m.radius / g.cell * s, MOVER_END, line)

    traj = np.asarray([row[1:3] for row in result.trajectory], dtype=float).reshape(-1, 2)
    if len(traj):
        draw.polyline(map_img, g.to_px(traj), TRAJECTORY, line + 1)

    half = max(s * 0.3, 2.0)
    for _, i, j in result.subgoals:
        cx, cy = g.cell_center_px((i, j))
        draw.rect_outline(map_img, cx - half, cy - half, cx + half, cy + half, SUBGOAL, line)
    for _, x, y in result.predicted_points:
        cx, cy = g.to_px((x, y))
        draw.cross(map_img, cx, cy, half, PREDICTED, line)

    sx, sy = g.to_px(world.spawn_point)
    draw.disc(map_img, sx, sy, max(s * 0.35, 3.0), START)
    gx, gy = g.cell_center_px(world.goal_cell)
    draw.cross(map_img, gx, gy, max(s * 0.45, 3.0), GOAL, line + 1)
    if len(result.trajectory):
        _, x, y, yaw = result.trajectory[-1]
        cx, cy = g.to_px((x, y))
        r = max(result.robot_radius / g.cell * s, 2.5)
        draw.disc(map_img, cx, cy, r, ROBOT)
        draw.polyline(map_img, np.array([[cx, cy], [cx + r * math.cos(math.radians(yaw)), cy - r * math.sin(math.radians(yaw))]]),
                      (255, 255, 255), 1)
    for c in result.collisions:
        cx, cy = g.to_px(c["position"])
        draw.circle(map_img, cx, cy, max(s * 0.6, 5.0), CONTACT, line + 1)

    img[:STRIP] = STRIP_BG
    img[height - STRIP:] = STRIP_BG
    title = (f"{result.world} | {result.planner} | {result.status} in {result.sim_time:.2f} s | path {result.path_length:.2f} m | "
             f"min clearance {result.min_clearance:.3f} m | {result.predicted_collisions} predicted | {len(result.collisions)} contacts")
    draw.text(img, 4, (STRIP - draw.GLYPH_H) // 2, title, STRIP_FG)
    _legend(img, height - STRIP)
    return img


def _legend(img: np.ndarray, top: int) -> None:
    x = 4
    y = top + (STRIP - draw.GLYPH_H) // 2
    for colour, label in ((TRAJECTORY, "trajectory"), (MOVER_PATH, "movers"), (SUBGOAL, "sub-goals"),
                          (PREDICTED, "predicted collisions"), (CONTACT, "contacts"), (START, "start"), (GOAL, "goal"),
                          (STATIC_C, "static map")):
        draw.fill_rect(img, x, y, x + 7, y + 7, colour)
        draw.text(img, x + 10, y, label, STRIP_FG)
        x += 10 + draw.text_size(label)[0] + 10


def plot_run(world, result, path: str | Path, config: PlotConfig | None = None) -> Path:
    """Write :func:`run_picture` as a PNG at ``path`` (atomically; folders created as needed)."""
    import imageio.v2 as iio

    path = Path(path)
    img = run_picture(world, result, config)
    tmp = temporary_sibling(path, suffix=".png")
    try:
        iio.imwrite(tmp, img, format="png")
        publish(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
