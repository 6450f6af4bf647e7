"""The benchmark's ``summary.png`` (matplotlib): outcomes, path and time ratios per world category, planning time.

Four charts from the rows of ``results.csv`` (:func:`rna_bullet.bench.rows_for`):

* the outcome of every run per planner (arrived / collision / timeout /
  unreachable / error), as stacked bars of run counts;
* the planning time per decision (each run's median, ms) per planner, on a
  log scale so that fast and slow planners both show;
* the length ratio (metres driven / the A* optimum) and the time ratio
  (simulated time / T_opt) of the arrived runs, per world category and planner;
  a planner keeps its slot in every category, and a slot without a box says
  why ("no arrivals", or "no runs" of that planner there).

Run counts are ticked in whole numbers, log axes in plain numbers ("0.1",
"2", "50"). Distributions are box plots with every run as a dot on top; under
the charts, the planners' colours and, below them, a caption that says what the
boxes and whiskers are. PNG, SVG or PDF by the file name, written atomically
(:func:`~rna_bullet.record.figures.save_figure`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..result import STATUSES
from .figures import new_figure, plain_log_ticks, save_figure

SIZE = (1400, 1000)  # pixels of summary.png
STATUS_COLOURS = {"arrived": "#2ca02c", "collision": "#d62728", "timeout": "#ff7f0e", "unreachable": "#8c8c8c", "error": "#202020"}
WHISKER = 1.5  # Tukey's: whiskers reach the furthest run within WHISKER × the box's height beyond the box
CAPTION = (f"Boxes: the middle half of the runs (25th to 75th percentile); the line in a box: the median; whiskers: the furthest run "
           f"within {WHISKER:g} × the box's height beyond the box.\n"
           "Dots: every run; n: the runs counted in the boxes above it. Length ratio: metres driven / the A* optimum on the true "
           "static grid (below 1: the robot cut a corner the grid path goes around);\n"
           "time ratio: simulated time / (that optimum / the robot's speed); both for arrived runs only. "
           "Planning time: the median time per decision of each run (errors left out).")


PLANNER_TAB10 = (0, 4, 9, 6, 5, 8, 7)  # tab10's blue, purple, cyan, pink, brown, olive, grey: none an outcome's colour


def planner_colours(planners: Sequence[str]) -> dict[str, tuple]:
    """One colour per planner, in order, from matplotlib's tab10 without the outcomes' green, red and orange."""
    from matplotlib import colormaps

    tab = colormaps["tab10"]
    return {p: tab(PLANNER_TAB10[k % len(PLANNER_TAB10)]) for k, p in enumerate(planners)}


def _values(rows, key: str, **match) -> np.ndarray:
    vals = [r[key] for r in rows if all(r[k] == v for k, v in match.items()) and r[key] is not None]
    return np.asarray([v for v in vals if np.isfinite(v)], dtype=float)


def _boxes(ax, groups: list[np.ndarray], positions: list[float], colours: list, width: float) -> None:
    """Box plots (see :data:`CAPTION`) with each value as a dot, evenly spread across the box (no randomness)."""
    shown = [(g, x, c) for g, x, c in zip(groups, positions, colours) if len(g)]
    if not shown:
        return
    bp = ax.boxplot([g for g, _, _ in shown], positions=[x for _, x, _ in shown], widths=width, whis=WHISKER, showfliers=False,
                    patch_artist=True, manage_ticks=False, medianprops={"color": "black", "linewidth": 1.6})
    for patch, (_, _, c) in zip(bp["boxes"], shown):
        patch.set_facecolor((*c[:3], 0.35))
        patch.set_edgecolor(c)
    for g, x, c in shown:
        spread = np.linspace(-0.3, 0.3, len(g)) * width if len(g) > 1 else np.zeros(1)
        ax.scatter(x + spread[np.argsort(np.argsort(g))], g, s=14, color=c, edgecolors="white", linewidths=0.4, zorder=3)


def _outcomes(ax, rows, planners: Sequence[str]) -> None:
    from matplotlib.ticker import MaxNLocator

    y = np.arange(len(planners))[::-1]
    left = np.zeros(len(planners))
    for status in STATUSES:
        counts = np.array([sum(r["planner"] == p and r["status"] == status for r in rows) for p in planners], dtype=float)
        if not counts.any() and status == "error":
            continue
        ax.barh(y, counts, left=left, color=STATUS_COLOURS.get(status, "#bbbbbb"), edgecolor="white", label=status, height=0.6)
        for yy, lo, n in zip(y, left, counts):
            if n:
                ax.text(lo + n / 2, yy, f"{n:.0f}", ha="center", va="center", fontsize=9,
                        color="white" if status in ("arrived", "collision", "error") else "black")
        left += counts
    ax.set_yticks(y, planners)
    ax.set_xlabel("runs")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # counts: whole numbers only
    ax.set_xlim(0, max(left.max(), 1) * 1.02)
    ax.set_title("Outcome of every run")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=5, frameon=False, fontsize=9)


def _planning(ax, rows, planners: Sequence[str], colours) -> None:
    groups, dropped = [], 0
    for p in planners:
        v = np.asarray([r["planning_ms_p50"] for r in rows if r["planner"] == p and r["status"] != "error"
                        and r["planning_ms_p50"] is not None and np.isfinite(r["planning_ms_p50"])], dtype=float)
        dropped += int((v <= 0).sum())
        groups.append(v[v > 0])
    _boxes(ax, groups, list(range(len(planners))), [colours[p] for p in planners], 0.5)
    ax.set_yscale("log")
    plain_log_ticks(ax.yaxis)
    ax.set_xticks(range(len(planners)), [f"{p}\nn={len(g)}" for p, g in zip(planners, groups)])
    ax.set_xlim(-0.6, len(planners) - 0.4)
    ax.set_ylabel("ms per decision (log scale)")
    ax.set_title("Planning time per decision (median of each run)" + (f"; {dropped} runs of 0 ms left out" if dropped else ""))
    ax.grid(True, which="both", axis="y", color="#e6e6e6", linewidth=0.6)
    ax.set_axisbelow(True)


def _per_category(ax, rows, planners: Sequence[str], colours, key: str, title: str, ylabel: str) -> None:
    cats = sorted({r["category"] for r in rows})
    width = 0.8 / max(len(planners), 1)
    groups, positions, cols = [], [], []
    for ci, cat in enumerate(cats):
        for k, p in enumerate(planners):
            groups.append(_values(rows, key, planner=p, category=cat))
            positions.append(ci - 0.4 + width * (k + 0.5))
            cols.append(colours[p])
    _boxes(ax, groups, positions, cols, width * 0.8)
    for ci, cat in enumerate(cats):  # an empty slot says why, framed in its planner's colour
        for k, p in enumerate(planners):
            if not len(groups[ci * len(planners) + k]):
                ax.text(positions[ci * len(planners) + k], 0.5, _why_empty(rows, p, cat), transform=ax.get_xaxis_transform(),
                        rotation=90, ha="center", va="center", fontsize=9, color="#404040", zorder=4, gid=f"empty-slot:{p}:{cat}",
                        bbox={"boxstyle": "round,pad=0.3", "facecolor": "white", "edgecolor": colours[p], "linewidth": 1.2})
    counts = [sum(len(groups[ci * len(planners) + k]) for k in range(len(planners))) for ci in range(len(cats))]
    ax.set_xticks(range(len(cats)), [f"{c}\nn={n}" for c, n in zip(cats, counts)])
    ax.set_xlim(-0.5, max(len(cats), 1) - 0.5)
    ax.axhline(1.0, color="#606060", linestyle="--", linewidth=1.0, zorder=1)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, axis="y", color="#e6e6e6", linewidth=0.6)
    ax.set_axisbelow(True)
    if not cats:
        ax.text(0.5, 0.5, "no runs", transform=ax.transAxes, ha="center", va="center", color="#606060")


def _why_empty(rows, planner: str, category: str) -> str:
    """Why a (planner, category) slot of a ratio chart has no box: the planner's runs there did not arrive, or there were none."""
    status = [r["status"] for r in rows if r["planner"] == planner and r["category"] == category]
    if not status:
        return "no runs"
    return "no arrivals" if "arrived" not in status else "no ratio"


def summary_figure(rows: Sequence[dict], planners: Sequence[str]):
    """The four charts as a matplotlib figure of :data:`SIZE` pixels (module docstring)."""
    from matplotlib.patches import Patch

    planners = list(planners) or sorted({r["planner"] for r in rows})
    colours = planner_colours(planners)
    fig = new_figure(*SIZE)
    fig.set_layout_engine("constrained")
    modes = ", ".join(sorted({r["mode"] for r in rows})) or "-"
    seeds = len({r["seed"] for r in rows})
    fig.suptitle(f"rna-bullet bench: {len(rows)} runs of {len(planners)} planners on {len({r['world'] for r in rows})} worlds "
                 f"({seeds} seed{'s' if seeds != 1 else ''}, mode {modes})", fontsize=14)
    grid = fig.add_gridspec(4, 2, height_ratios=(1.0, 1.0, 1e-3, 1e-3))  # the two thin rows: as tall as the layout makes them
    a, b, c, d = (fig.add_subplot(grid[r, k]) for r in (0, 1) for k in (0, 1))
    _outcomes(a, rows, planners)
    _planning(b, rows, planners, colours)
    _per_category(c, rows, planners, colours, "length_ratio", "Path length / the optimum, per world category", "length ratio (1 = optimum)")
    _per_category(d, rows, planners, colours, "time_ratio", "Time / the optimum's time, per world category", "time ratio (1 = T_opt)")
    # the planners' colours, then the caption: each hangs from an empty axes of no height, so the layout makes room for it
    key, foot = fig.add_subplot(grid[2, :]), fig.add_subplot(grid[3, :])
    key.axis("off")
    foot.axis("off")
    key.legend(handles=[Patch(facecolor=(*colours[p][:3], 0.35), edgecolor=colours[p], label=p) for p in planners],
               loc="upper center", ncol=len(planners), frameon=False, fontsize=10, title="planners", title_fontsize=10)
    foot.text(0.5, 1.0, CAPTION, transform=foot.transAxes, ha="center", va="top", fontsize=9, color="#404040", linespacing=1.5,
              gid="caption")
    fig.get_layout_engine().set(h_pad=0.06)
    return fig


def write_summary_png(rows: Sequence[dict], planners: Sequence[str], path: str | Path) -> Path:
    """Write :func:`summary_figure` at ``path`` (PNG, SVG or PDF by the suffix), atomically."""
    return save_figure(summary_figure(rows, planners), path)
