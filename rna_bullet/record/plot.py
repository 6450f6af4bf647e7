"""One picture of a whole run over the true map, drawn with matplotlib: PNG, SVG or PDF by the file name.

What it shows, in metres (axes ``x (m)``, ``y (m)``), bottom layer first:

* the static obstacles as the world file gives them (boxes, cylinders, grey)
  and the field's walls (dark grey, :data:`~rna_bullet.constants.WALL_THICKNESS` thick);
* each mover's swept area over the run (the ground its disc covered from
  t = 0 to the run's end, light red), the path of its centre, and its disc
  where it was when the robot passed it (at the trajectory's sample nearest
  to its true path, :func:`closest_approach`), labelled with that time, named
  as contacts name it (``mover[k]``), with a dotted line to where the robot
  was then; faint rings with their times show it at :data:`MOVER_MARKS`
  evenly spaced moments of the run (one ring for the times it was at one place);
* the robot's trajectory coloured by time (the colour bar, seconds);
* the start (white disc), the goal (purple star), the final pose (the
  robot's footprint with an arrow along its heading, haloed in white, drawn
  over the star and reaching beyond it);
* the sub-goals (``result.subgoals``, green squares) and the predicted
  collision points (``result.predicted_points``, orange plus signs);
* each contact (``result.collisions``) as a black cross, labelled with the
  body and the time, with the mover's disc at that moment when it was a
  mover, and the robot's footprint then (dashed) unless that was the end.

A title names the world, planner, status and times; a legend below names
every layer. Written atomically (:func:`~rna_bullet.record.figures.save_figure`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .figures import figure_rgb, new_figure, save_figure

TRAJECTORY_CMAP = "viridis"  # time along the trajectory: dark purple at t = 0 to yellow at the end
STATIC_C = "#a0a0a0"
STATIC_EDGE = "#505050"
WALL_C = "#404040"
MOVER_C = "#d62728"  # the movers' red of the 3-D scene
GOAL_C = "#7b2cbf"
START_C = "white"
SUBGOAL_C = "#2ca02c"
PREDICTED_C = "#ff8c00"
CONTACT_C = "black"
ROBOT_C = "#0a2878"
SWEEP_RES = 0.05  # metres per pixel of the movers' swept-area raster
MOVER_MARKS = 5  # faint rings of each mover at this many evenly spaced times, t = 0 to the run's end
GOAL_SIZE = 260  # the goal star's marker area, points²
GOAL_Z, FINAL_Z = 8, 11  # the final pose is drawn over the goal star (and the contacts' marks, 10)
BEYOND_GOAL_PT = 14.0  # points the final heading arrow reaches past its footprint, more than the star's radius
_MOVER_BODY = re.compile(r"^mover\[(\d+)\]$")


LAYOUT_WIDTH = 1000  # pixels: a narrower picture is this one drawn smaller (figures.new_figure), text and all


@dataclass(frozen=True)
class PlotConfig:
    """The picture's size in pixels (a vector file: the same × 72/DPI points); ``height=None`` follows the field.

    Below :data:`LAYOUT_WIDTH` pixels wide, the picture is the one of that width scaled down.
    """

    width: int = 1000
    height: int | None = None

    def __post_init__(self):
        if not isinstance(self.width, int) or self.width < 100:
            raise ValueError(f"width must be at least 100 pixels, got {self.width!r}")
        if self.height is not None and (not isinstance(self.height, int) or self.height < 100):
            raise ValueError(f"height must be at least 100 pixels, got {self.height!r}")

    def size_for(self, world) -> tuple[int, int]:
        """(width, height) of the picture for this world: the map takes about 80 % of the width, at the field's aspect."""
        if self.height is not None:
            return self.width, self.height
        sx, sy = world.size
        return self.width, round(self.width * (0.8 * sy / sx + 190 / max(self.width, LAYOUT_WIDTH)))


def _swept(mover, t_end: float, extent: tuple[float, float, float, float]) -> np.ndarray:
    """Boolean raster (rows from the top) of the ground the mover's disc covered over [0, t_end]."""
    x0, x1, y0, y1 = extent
    nx, ny = math.ceil((x1 - x0) / SWEEP_RES), math.ceil((y1 - y0) / SWEEP_RES)
    mask = np.zeros((ny, nx), dtype=bool)
    step = max(min(mover.radius / max(mover.speed, 1e-9) / 4, 0.05), 1e-3)
    ts = np.linspace(0.0, t_end, max(math.ceil(t_end / step), 1) + 1)
    pts = np.array([mover.position(t) for t in ts])
    k = math.ceil(mover.radius / SWEEP_RES)
    offs = np.arange(-k, k + 1)
    dc, dr = np.meshgrid(offs, offs)
    for x, y in pts:
        c = math.floor((x - x0) / SWEEP_RES)
        r = math.floor((y1 - y) / SWEEP_RES)
        cc, rr = c + dc, r + dr
        inside = (((cc + 0.5) * SWEEP_RES + x0 - x) ** 2 + (y1 - (rr + 0.5) * SWEEP_RES - y) ** 2 <= mover.radius ** 2)
        inside &= (cc >= 0) & (cc < nx) & (rr >= 0) & (rr < ny)
        mask[rr[inside], cc[inside]] = True
    return mask


def closest_approach(mover, trajectory) -> float:
    """The time of the trajectory's sample at which the robot was nearest the mover's centre (0 without samples)."""
    traj = np.asarray([s[:3] for s in trajectory], dtype=float).reshape(-1, 3)
    if not len(traj):
        return 0.0
    gaps = np.hypot(*(traj[:, 1:3] - mover.positions(traj[:, 0])).T)
    return float(traj[int(np.argmin(gaps)), 0])


def _pose_at(trajectory, t: float) -> tuple[float, float, float]:
    """(x, y, yaw degrees) of the trajectory sample nearest to time t."""
    ts = np.array([s[0] for s in trajectory])
    k = int(np.argmin(np.abs(ts - t)))
    return tuple(trajectory[k][1:4])


def run_figure(world, result, config: PlotConfig | None = None):
    """The picture as a matplotlib :class:`~matplotlib.figure.Figure` (module docstring)."""
    from matplotlib import patches
    from matplotlib.collections import LineCollection
    from matplotlib.colors import ListedColormap
    from matplotlib.lines import Line2D

    from ..constants import WALL_THICKNESS

    config = config or PlotConfig()
    width, height = config.size_for(world)
    fig = new_figure(width, height, LAYOUT_WIDTH)
    fig.set_layout_engine("constrained")
    ax = fig.add_subplot()
    sx, sy = world.size
    wall = WALL_THICKNESS if world.walls else 0.0
    pad = wall + 0.1
    extent = (-pad, sx + pad, -pad, sy + pad)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_facecolor("white")
    ax.grid(True, color="#e6e6e6", linewidth=0.6, zorder=0)
    ax.set_axisbelow(True)
    handles = []

    # the static world
    for b in world.boxes:
        ax.add_patch(patches.Polygon(b.corners(), closed=True, facecolor=STATIC_C, edgecolor=STATIC_EDGE, linewidth=0.8, zorder=2))
    for c in world.cylinders:
        ax.add_patch(patches.Circle(c.center, c.radius, facecolor=STATIC_C, edgecolor=STATIC_EDGE, linewidth=0.8, zorder=2))
    if world.boxes or world.cylinders:
        handles.append(patches.Patch(facecolor=STATIC_C, edgecolor=STATIC_EDGE, label="static obstacle"))
    if world.walls:
        for xy, w, h in (((-wall, -wall), sx + 2 * wall, wall), ((-wall, sy), sx + 2 * wall, wall),
                         ((-wall, 0.0), wall, sy), ((sx, 0.0), wall, sy)):
            ax.add_patch(patches.Rectangle(xy, w, h, facecolor=WALL_C, edgecolor="none", zorder=2))
        handles.append(patches.Patch(facecolor=WALL_C, label="wall"))
    else:
        ax.add_patch(patches.Rectangle((0, 0), sx, sy, fill=False, edgecolor=WALL_C, linestyle=":", linewidth=1.0, zorder=2))

    # the movers over the run
    t_end = max(float(result.sim_time), 0.0)
    if world.movers:
        swept = np.zeros((math.ceil((extent[3] - extent[2]) / SWEEP_RES), math.ceil((extent[1] - extent[0]) / SWEEP_RES)), dtype=bool)
        for k, m in enumerate(world.movers):
            swept |= _swept(m, t_end, extent)
            ts = np.linspace(0.0, t_end, max(math.ceil(t_end / 0.05), 1) + 1)
            centre = np.array([m.position(t) for t in ts])
            ax.plot(centre[:, 0], centre[:, 1], color=MOVER_C, linewidth=0.8, linestyle="--", alpha=0.8, zorder=3)
            _mover_passed(ax, k, m, result.trajectory, t_end)
        x1 = extent[0] + swept.shape[1] * SWEEP_RES
        y0 = extent[3] - swept.shape[0] * SWEEP_RES
        ax.imshow(swept.astype(float), extent=(extent[0], x1, y0, extent[3]), origin="upper", interpolation="nearest",
                  cmap=ListedColormap([(1, 1, 1, 0), (*_rgb(MOVER_C), 0.22)]), vmin=0, vmax=1, zorder=1)
        ax.set_xlim(extent[0], extent[1])  # imshow resets the limits
        ax.set_ylim(extent[2], extent[3])
        handles.append(patches.Patch(facecolor=(*_rgb(MOVER_C), 0.22), edgecolor=MOVER_C, linestyle="--", label="mover: area swept, path, disc when nearest"))

    # the trajectory, coloured by time
    traj = np.asarray([s[:3] for s in result.trajectory], dtype=float).reshape(-1, 3)
    if len(traj) >= 2:
        segs = np.stack([traj[:-1, 1:3], traj[1:, 1:3]], axis=1)
        lc = LineCollection(segs, cmap=TRAJECTORY_CMAP, linewidths=2.4, zorder=5, capstyle="round", label="trajectory")
        lc.set_array((traj[:-1, 0] + traj[1:, 0]) / 2)
        lc.set_clim(0.0, max(traj[-1, 0], 1e-6))
        ax.add_collection(lc)
        bar = fig.colorbar(lc, ax=ax, shrink=0.85, pad=0.02)
        bar.set_label("time along the trajectory (s)")
        handles.append(Line2D([], [], color=lc.cmap(0.6), linewidth=2.4, label="trajectory (colour: time)"))

    # sub-goals and predicted collisions
    if result.subgoals:
        centres = np.array([world.grid.center((i, j)) for _, i, j in result.subgoals])
        ax.scatter(centres[:, 0], centres[:, 1], marker="s", s=28, facecolors="none", edgecolors=SUBGOAL_C, linewidths=1.4, zorder=6)
        handles.append(Line2D([], [], marker="s", linestyle="none", markerfacecolor="none", markeredgecolor=SUBGOAL_C,
                              markeredgewidth=1.4, label=f"sub-goal ({len(result.subgoals)})"))
    if result.predicted_points:
        pp = np.array([(x, y) for _, x, y in result.predicted_points])
        ax.scatter(pp[:, 0], pp[:, 1], marker="+", s=40, color=PREDICTED_C, linewidths=1.4, zorder=6)
        handles.append(Line2D([], [], marker="+", linestyle="none", color=PREDICTED_C, markeredgewidth=1.4,
                              label=f"predicted collision ({len(result.predicted_points)})"))

    # start, goal, final pose
    r = float(result.robot_radius) if result.robot_radius else 0.17
    ax.scatter(*world.spawn_point, marker="o", s=70, facecolors=START_C, edgecolors="black", linewidths=1.2, zorder=8)
    handles.append(Line2D([], [], marker="o", linestyle="none", markerfacecolor=START_C, markeredgecolor="black", label="start"))
    gx, gy = world.grid.center(world.goal_cell)
    ax.scatter(gx, gy, marker="*", s=GOAL_SIZE, color=GOAL_C, edgecolors="black", linewidths=0.8, zorder=GOAL_Z, gid="goal")
    handles.append(Line2D([], [], marker="*", linestyle="none", markersize=13, markerfacecolor=GOAL_C, markeredgecolor="black",
                          label="goal"))
    if len(result.trajectory):
        _robot(ax, *result.trajectory[-1][1:4], r, ROBOT_C, zorder=FINAL_Z, final=True)
        handles.append(Line2D([], [], marker=r"$\rightarrow$", linestyle="none", markersize=12, color=ROBOT_C,
                              label=f"robot at the end ({result.status})"))

    # contacts: where, and who was where at that moment
    for c in result.collisions:
        t = float(c["t"])
        if len(result.trajectory) and t < result.trajectory[-1][0] - 0.1:  # at the end, the final pose shows the robot
            _robot(ax, *_pose_at(result.trajectory, t), r, CONTACT_C, zorder=9, dashed=True)
        m = _MOVER_BODY.match(str(c["body"]))
        if m and int(m.group(1)) < len(world.movers):
            mover = world.movers[int(m.group(1))]
            ax.add_patch(patches.Circle(mover.position(t), mover.radius, facecolor=MOVER_C, alpha=0.75, edgecolor="black",
                                        linewidth=1.0, zorder=9))
        x, y = c["position"][:2]
        ax.scatter(x, y, marker="X", s=150, color=CONTACT_C, edgecolors="white", linewidths=1.0, zorder=10)
        ax.annotate(f"{c['body']}, t = {t:.2f} s", (x, y), xytext=(8, 8), textcoords="offset points", fontsize=9, zorder=10,
                    bbox={"boxstyle": "round,pad=0.2", "facecolor": "white", "edgecolor": "none", "alpha": 0.85})
    if result.collisions:
        handles.append(Line2D([], [], marker="X", linestyle="none", markersize=11, markerfacecolor=CONTACT_C, markeredgecolor="white",
                              label="contact, with the mover where it was then"))

    fig.suptitle(f"{result.world} · {result.planner} · {result.status} after {result.sim_time:.2f} s", fontsize=13)
    ax.set_title(f"path {result.path_length:.2f} m · least clearance {result.min_clearance:.3f} m · "
                 f"{_count(result.predicted_collisions, 'predicted collision')} · {_count(len(result.collisions), 'contact')} · "
                 f"{_count(result.decisions, 'decision')}", fontsize=9, color="#404040")
    fig.legend(handles=handles, loc="outside lower center", ncol=min(4, len(handles)), fontsize=9, frameon=False)
    return fig


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _rgb(colour: str) -> tuple[float, float, float]:
    from matplotlib.colors import to_rgb

    return to_rgb(colour)


def _mover_passed(ax, k: int, mover, trajectory, t_end: float) -> None:
    """Mover k's disc when the robot passed it, labelled with the time, a dotted line to the robot then; faint rings at other times."""
    from matplotlib import patches

    t = closest_approach(mover, trajectory)
    x, y = mover.position(t)
    marks: list[tuple[tuple[float, float], list[float]]] = []  # where, and the times it was there (a pingpong returns)
    for tm in np.linspace(0.0, t_end, MOVER_MARKS):
        xy = mover.position(tm)
        if math.dist(xy, (x, y)) < mover.radius:  # under the disc of the passing
            continue
        same = [times for at, times in marks if math.dist(at, xy) < mover.radius]
        if same:
            same[0].append(tm)
        else:
            marks.append((xy, [tm]))
    for (xm, ym), times in marks:
        ax.add_patch(patches.Circle((xm, ym), mover.radius, fill=False, edgecolor=MOVER_C, linewidth=0.8, alpha=0.4, zorder=3))
        ax.text(xm, ym, ", ".join(f"{tm:.1f}" for tm in times) + " s", ha="center", va="center", fontsize=7, color=MOVER_C,
                alpha=0.7, zorder=3)
    ax.add_patch(patches.Circle((x, y), mover.radius, facecolor=(*_rgb(MOVER_C), 0.15), edgecolor=MOVER_C, linewidth=1.4, zorder=4,
                                gid=f"mover[{k}]-passed"))
    if len(trajectory):
        rx, ry, _ = _pose_at(trajectory, t)
        ax.plot([x, rx], [y, ry], color=MOVER_C, linewidth=1.0, linestyle=":", zorder=4)
    ax.text(x, y - mover.radius - 0.05, f"mover[{k}] at t = {t:.2f} s", ha="center", va="top", fontsize=8, color=MOVER_C,
            zorder=4)  # the name a contact gives it


def _robot(ax, x: float, y: float, yaw_deg: float, radius: float, colour, zorder: int, dashed: bool = False,
           final: bool = False) -> None:
    """The robot's footprint at (x, y) with an arrow along its heading; ``final``: haloed in white, the arrow
    reaching :data:`BEYOND_GOAL_PT` points past the footprint (so it shows over the goal star at any scale)."""
    from matplotlib import patches, patheffects
    from matplotlib.text import OffsetFrom

    halo = [patheffects.withStroke(linewidth=4.0, foreground="white")] if final else None
    ax.add_patch(patches.Circle((x, y), radius, fill=False, edgecolor=colour, linewidth=1.6, linestyle="--" if dashed else "-",
                                zorder=zorder, path_effects=halo))
    a = math.radians(yaw_deg)
    reach, beyond = (1.0, BEYOND_GOAL_PT) if final else (2.2, 0.0)
    head = OffsetFrom(ax.transData, (x + reach * radius * math.cos(a), y + reach * radius * math.sin(a)), unit="points")
    ax.annotate("", xy=(beyond * math.cos(a), beyond * math.sin(a)), xycoords=head, xytext=(x, y), textcoords="data",
                zorder=zorder, gid="final-heading" if final else None,
                arrowprops={"arrowstyle": "-|>", "color": colour, "linewidth": 1.6, "shrinkA": 0, "shrinkB": 0, "path_effects": halo})


def run_picture(world, result, config: PlotConfig | None = None) -> np.ndarray:
    """The picture as an ``(height, width, 3)`` uint8 array."""
    return figure_rgb(run_figure(world, result, config))


def plot_run(world, result, path: str | Path, config: PlotConfig | None = None) -> Path:
    """Write :func:`run_figure` at ``path`` as PNG, SVG or PDF by its suffix (atomically; folders created as needed)."""
    return save_figure(run_figure(world, result, config), path)
