"""summary.html: a bench as one self-contained page, to open in a browser or send to someone.

The page needs no network: its CSS and script are inline, summary.png is embedded as a ``data:`` URI, and
the runs' trajectories and the worlds' shapes are one JSON block (``<script type="application/json">``). It
shows the table per planner and the table of runs (results.csv's rows and columns), both sortable by a click
on a column's header, the figure, and a replay of any run on a ``<canvas>``: the world's walls, boxes,
cylinders, the movers (their paths, and their discs where they were at that moment), start, goal and the
robot's pose over time, with play / pause and a time slider. A click on a run's row replays it; the address
``summary.html#run=K&t=end`` (or ``t=SECONDS``) opens run K (0-based, results.csv's order) at that time.

Every name (worlds, tags, planners, messages) is escaped: ``html.escape`` in the markup, and ``<``, ``>``, ``&``
as ``\\u003c`` ... in the JSON, so no name can end the script block. Same inputs, same bytes: no timestamps.
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..constants import WALL_THICKNESS
from ..io import atomic_write_text
from ..record.plot import GOAL_C, MOVER_C, ROBOT_C, STATIC_C, STATIC_EDGE, WALL_C
from ..result import RunResult
from ..world import World

#: The most poses a run's replay keeps: a longer trajectory is thinned evenly (its first and last pose kept).
MAX_FRAMES = 2000
#: Seconds between the samples of a mover's position in the page (the replay shows the sample at or before t).
MOVER_DT = 0.1
#: Pixels of the replay's canvas.
CANVAS_SIZE = (640, 480)
COLOURS = {"static": STATIC_C, "static_edge": STATIC_EDGE, "wall": WALL_C, "mover": MOVER_C, "goal": GOAL_C,
           "robot": ROBOT_C, "ahead": "#b8c4e0", "ground": "#ffffff", "contact": "#000000"}


@dataclass(frozen=True)
class Table:
    """A table as the report formats it: its column names and its rows of cell texts."""

    columns: Sequence[str]
    rows: Sequence[Sequence[str]]


def write_summary_html(path: str | Path, results: Sequence[RunResult], rows: Sequence[dict], worlds: dict[str, World],
                       planners: Table, runs: Table, figure: str | Path | None, overview: str) -> Path:
    """Write summary.html (atomically) for these results and their rows (:func:`.report.rows_for`, in one order);
    ``planners`` and ``runs``: the report's table per planner and results.csv's table; ``figure``: summary.png,
    embedded when it exists."""
    png = Path(figure).read_bytes() if figure is not None and Path(figure).is_file() else None
    return atomic_write_text(path, summary_html(results, rows, worlds, planners, runs, png, overview))


def summary_html(results: Sequence[RunResult], rows: Sequence[dict], worlds: dict[str, World], planners: Table, runs: Table,
                 png: bytes | None, overview: str) -> str:
    """The page's text: ``results[k]`` is the run of ``rows[k]`` and of ``runs.rows[k]``; ``png`` the figure's bytes, or None."""
    if len(results) != len(rows):
        raise ValueError(f"{len(results)} results for {len(rows)} rows")
    ends: dict[str, float] = {}  # per world of these runs, the latest end: the movers are sampled until then
    for r in results:
        if r.world in worlds:
            ends[r.world] = max(ends.get(r.world, 0.0), r.sim_time)
    data = {"colours": COLOURS, "runs": [run_data(r) for r in results],
            "worlds": {name: world_data(worlds[name], end) for name, end in sorted(ends.items())}}
    options = "".join(f'<option value="{k}">{_text(_run_label(row))}</option>' for k, row in enumerate(rows))
    figure = (f'<img alt="summary.png: outcomes, planning times, length and time ratios" '
              f'src="data:image/png;base64,{base64.b64encode(png).decode("ascii")}">' if png else "<p>No summary.png.</p>")
    w, h = CANVAS_SIZE
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>Benchmark summary</title>
<script>{_ERRORS_JS}</script>
<style>{_CSS}</style>
</head>
<body>
<pre id="errors" hidden></pre>
<h1>Benchmark summary</h1>
<p>{_text(overview)} Click a column's header to sort by it; click a run to replay it.</p>
<h2>Planners</h2>
{_table("planners", planners.columns, planners.rows)}
<h2 id="replay-title">Replay</h2>
<section id="replay">
<canvas id="canvas" width="{w}" height="{h}"></canvas>
<div id="controls">
<label>Run <select id="run">{options}</select></label>
<p><button id="play" type="button">Play</button> <label>speed <select id="speed">
<option value="1">1×</option><option value="4" selected>4×</option><option value="16">16×</option></select></label></p>
<p><input id="time" type="range" min="0" max="0" value="0" step="1"> <span id="clock"></span></p>
<p id="about"></p>
<p class="legend"><span style="color:{ROBOT_C}">■</span> robot and its way so far ·
<span style="color:{COLOURS['ahead']}">■</span> its way ahead · <span style="color:{STATIC_C}">■</span> static obstacle ·
<span style="color:{MOVER_C}">■</span> mover (dashed: its path) · ○ start · <span style="color:{GOAL_C}">★</span> goal ·
✕ contact</p>
</div>
</section>
<h2>Runs</h2>
<p>results.csv's rows and columns (docs/results.md).</p>
{_table("runs", runs.columns, runs.rows, clickable=True)}
<h2>Figures</h2>
{figure}
<script type="application/json" id="bench-data">{json_for_script(data)}</script>
<script>{_REPLAY_JS}</script>
</body>
</html>
"""


def json_for_script(data) -> str:
    """JSON safe inside a ``<script>`` block: ``<``, ``>`` and ``&`` as JSON escapes, so no text can close it."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def run_data(result: RunResult) -> dict:
    """What the replay needs of a run: its world's name, the poses (t, x, y, yaw in degrees; at most
    :data:`MAX_FRAMES`), the robot's radius and where it touched something."""
    traj = result.trajectory_array()
    if len(traj) > MAX_FRAMES:
        traj = traj[np.unique(np.linspace(0, len(traj) - 1, MAX_FRAMES).round().astype(int))]
    return {"world": result.world, "t": _rounded(traj[:, 0]), "x": _rounded(traj[:, 1]), "y": _rounded(traj[:, 2]),
            "yaw": _rounded(traj[:, 3], 1), "radius": _number(result.robot_radius),
            "contacts": [[_number(c["position"][0]), _number(c["position"][1])] for c in result.collisions]}


def world_data(world: World, t_end: float) -> dict:
    """A world's shapes for the replay, in metres: field, walls, boxes' corners, cylinders, start and goal, and each
    mover's path and its positions every :data:`MOVER_DT` seconds from 0 to ``t_end`` (flat x, y pairs)."""
    times = np.arange(math.floor(max(t_end, 0.0) / MOVER_DT) + 2) * MOVER_DT
    return {
        "size": list(world.size), "wall": WALL_THICKNESS if world.walls else 0.0,
        "boxes": [_rounded(b.corners().reshape(-1)) for b in world.boxes],
        "cylinders": [_rounded([*c.center, c.radius]) for c in world.cylinders],
        "movers": [{"radius": _number(m.radius), "path": _rounded(np.asarray(m.path).reshape(-1)), "loop": m.mode == "loop",
                    "xy": _rounded(m.positions(times).reshape(-1))} for m in world.movers],
        "dt": MOVER_DT, "start": _rounded(world.spawn_point), "goal": _rounded(world.grid.center(world.goal_cell)),
    }


def _rounded(values, digits: int = 3) -> list:
    """Numbers for the page: millimetres are enough, and fewer digits make a smaller page."""
    return [_number(v, digits) for v in np.asarray(values, dtype=float).reshape(-1)]


def _number(v, digits: int = 3) -> float | None:
    v = float(v)
    return round(v, digits) + 0.0 if math.isfinite(v) else None  # + 0.0: -0.0 as 0.0


def _text(s: str) -> str:
    return html.escape(str(s), quote=True)


def _run_label(row: dict) -> str:
    return f"{row['world']} · {row['planner']} · seed {row['seed']} · {row['status']}"


def _table(name: str, columns: Sequence[str], rows: Sequence[Sequence[str]], clickable: bool = False) -> str:
    """A sortable table of text cells (escaped); a column whose cells are all numbers (or empty) is marked ``num``
    (right-aligned, sorted as numbers); with ``clickable``, each row names its run (``data-run``)."""
    num = [all(_numeric(r[c]) for r in rows) and any(r[c] for r in rows) for c in range(len(columns))]
    mark = [' class="num"' if n else "" for n in num]
    head = "".join(f'<th scope="col"{m} title="sort by {_text(c)}">{_text(c)}</th>' for c, m in zip(columns, mark))
    body = "\n".join(
        (f'<tr data-run="{k}">' if clickable else "<tr>") + "".join(f"<td{m}>{_text(c)}</td>" for c, m in zip(cells, mark)) + "</tr>"
        for k, cells in enumerate(rows))
    return (f'<div class="scroll"><table class="sortable" id="{name}-table"><thead><tr>{head}</tr></thead>\n'
            f"<tbody>\n{body}\n</tbody></table></div>")


def _numeric(cell: str) -> bool:
    """An empty cell, or a finite number as the tables write them."""
    try:
        return cell == "" or math.isfinite(float(cell))
    except ValueError:
        return False


_CSS = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 1em 2em; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.5em; }
.scroll { overflow-x: auto; max-width: 100%; }
table { border-collapse: collapse; font-size: 13px; }
th, td { border: 1px solid #ddd; padding: 2px 6px; text-align: left; white-space: nowrap; }
.num { text-align: right; }
th { background: #f2f2f2; cursor: pointer; user-select: none; position: sticky; top: 0; }
th[aria-sort=ascending]::after { content: " ▲"; } th[aria-sort=descending]::after { content: " ▼"; }
#runs-table tbody tr { cursor: pointer; } #runs-table tbody tr:hover { background: #eef3ff; }
#runs-table tr.chosen { background: #dfe8ff; }
#replay { display: flex; gap: 1.5em; align-items: flex-start; flex-wrap: wrap; }
#canvas { border: 1px solid #ccc; background: #fff; }
#controls { max-width: 380px; } #controls select { max-width: 100%; } #about { overflow-wrap: anywhere; }
#time { width: 260px; vertical-align: middle; }
.legend { font-size: 12px; color: #555; }
#errors { color: #b00; border: 2px solid #b00; padding: 0.5em; }
img { max-width: 100%; }
"""

# Installed before anything else runs: an uncaught error is written into the page (and data-errors counts them),
# so that a headless browser's --dump-dom shows it.
_ERRORS_JS = """
window.onerror = function (message, source, line) {
  var box = document.getElementById("errors");
  if (box) { box.hidden = false; box.textContent += message + " (line " + line + ")\\n"; }
  document.documentElement.dataset.errors = String(Number(document.documentElement.dataset.errors || 0) + 1);
};
"""

_REPLAY_JS = """
// summary.html's script: sortable tables, and the replay of a run on the canvas.
// Data (the JSON block #bench-data): runs[k] = {world, t, x, y, yaw, radius, contacts} for the row data-run=k;
// worlds[name] = {size, wall, boxes (corners), cylinders, movers {radius, path, xy every dt s}, start, goal}.
// For tests: body's data-ready is "1" once set up, data-frames counts the frames drawn, data-run / data-t the one shown.
"use strict";
var DATA = JSON.parse(document.getElementById("bench-data").textContent);
var C = DATA.colours;

// ---- sorting: a click on a header sorts by its column, again reverses; columns marked "num" as numbers; empty cells last
function sortTable(table, col) {
  var th = table.tHead.rows[0].cells[col];
  var dir = th.getAttribute("aria-sort") === "ascending" ? -1 : 1;
  var rows = Array.prototype.slice.call(table.tBodies[0].rows);
  var text = function (row) { return row.cells[col].textContent; };
  var numeric = th.classList.contains("num");
  rows.sort(function (a, b) {
    var x = text(a), y = text(b);
    if (x === "" || y === "") { return (x === "") - (y === ""); }
    return dir * (numeric ? Number(x) - Number(y) : x.localeCompare(y));
  });
  Array.prototype.forEach.call(th.parentNode.cells, function (h) { h.removeAttribute("aria-sort"); });
  th.setAttribute("aria-sort", dir > 0 ? "ascending" : "descending");
  rows.forEach(function (r) { table.tBodies[0].appendChild(r); });
}
Array.prototype.forEach.call(document.querySelectorAll("table.sortable"), function (table) {
  Array.prototype.forEach.call(table.tHead.rows[0].cells, function (th, col) {
    th.addEventListener("click", function () { sortTable(table, col); });
  });
});

// ---- the replay
var canvas = document.getElementById("canvas"), ctx = canvas.getContext("2d");
var runSelect = document.getElementById("run"), slider = document.getElementById("time");
var playButton = document.getElementById("play"), speedSelect = document.getElementById("speed");
var run = null, world = null, view = null, playing = false, lastTick = null, playTime = 0;

function fit(w, run) {  // metres -> pixels: the field with its walls (or, without the world, the trajectory) fills the canvas
  var lo = [0, 0], hi = [1, 1];
  if (w) { lo = [-w.wall, -w.wall]; hi = [w.size[0] + w.wall, w.size[1] + w.wall]; }
  else { lo = [Math.min.apply(null, run.x) - 1, Math.min.apply(null, run.y) - 1];
         hi = [Math.max.apply(null, run.x) + 1, Math.max.apply(null, run.y) + 1]; }
  var s = Math.min((canvas.width - 20) / (hi[0] - lo[0]), (canvas.height - 20) / (hi[1] - lo[1]));
  var ox = (canvas.width - s * (hi[0] - lo[0])) / 2, oy = (canvas.height - s * (hi[1] - lo[1])) / 2;
  return { s: s, px: function (x) { return ox + s * (x - lo[0]); }, py: function (y) { return canvas.height - oy - s * (y - lo[1]); } };
}
function disc(x, y, r, fill, stroke) {
  ctx.beginPath(); ctx.arc(view.px(x), view.py(y), Math.max(r * view.s, 2), 0, 2 * Math.PI);
  if (fill) { ctx.fillStyle = fill; ctx.fill(); }
  if (stroke) { ctx.strokeStyle = stroke; ctx.stroke(); }
}
function polyline(flat, closed) {  // flat: x0, y0, x1, y1, ...
  ctx.beginPath();
  for (var i = 0; i < flat.length; i += 2) { ctx[i ? "lineTo" : "moveTo"](view.px(flat[i]), view.py(flat[i + 1])); }
  if (closed) { ctx.closePath(); }
}
function path(k0, k1) {  // the trajectory from pose k0 to pose k1
  ctx.beginPath();
  for (var k = k0; k <= k1; k++) { ctx[k > k0 ? "lineTo" : "moveTo"](view.px(run.x[k]), view.py(run.y[k])); }
}
function drawWorld(t) {
  var w = world;
  ctx.fillStyle = C.ground; ctx.fillRect(0, 0, canvas.width, canvas.height);
  if (!w) { return; }
  ctx.lineWidth = 1;
  if (w.wall > 0) {
    ctx.fillStyle = C.wall;
    ctx.fillRect(view.px(-w.wall), view.py(w.size[1] + w.wall), view.s * (w.size[0] + 2 * w.wall), view.s * (w.size[1] + 2 * w.wall));
    ctx.fillStyle = C.ground;
    ctx.fillRect(view.px(0), view.py(w.size[1]), view.s * w.size[0], view.s * w.size[1]);
  } else {
    ctx.setLineDash([2, 3]); ctx.strokeStyle = C.wall;
    ctx.strokeRect(view.px(0), view.py(w.size[1]), view.s * w.size[0], view.s * w.size[1]); ctx.setLineDash([]);
  }
  w.boxes.forEach(function (b) { polyline(b, true); ctx.fillStyle = C.static; ctx.fill(); ctx.strokeStyle = C.static_edge; ctx.stroke(); });
  w.cylinders.forEach(function (c) { disc(c[0], c[1], c[2], C.static, C.static_edge); });
  var i = Math.max(0, Math.floor(t / w.dt + 1e-9));
  w.movers.forEach(function (m) {
    ctx.setLineDash([4, 4]); ctx.strokeStyle = C.mover; polyline(m.path, m.loop); ctx.stroke(); ctx.setLineDash([]);
    var j = Math.min(i, m.xy.length / 2 - 1);
    ctx.globalAlpha = 0.75; disc(m.xy[2 * j], m.xy[2 * j + 1], m.radius, C.mover, "#000"); ctx.globalAlpha = 1;
  });
  disc(w.start[0], w.start[1], 0.12, "#fff", "#000");
  star(w.goal[0], w.goal[1]);
}
function star(x, y) {
  var r = 11, cx = view.px(x), cy = view.py(y);
  ctx.beginPath();
  for (var k = 0; k < 10; k++) {
    var a = -Math.PI / 2 + k * Math.PI / 5, rr = k % 2 ? r * 0.45 : r;
    ctx[k ? "lineTo" : "moveTo"](cx + rr * Math.cos(a), cy + rr * Math.sin(a));
  }
  ctx.closePath(); ctx.fillStyle = C.goal; ctx.fill(); ctx.strokeStyle = "#000"; ctx.stroke();
}
function poseIndex(t) {  // the last pose at or before t
  var lo = 0, hi = run.t.length - 1;
  while (lo < hi) { var mid = (lo + hi + 1) >> 1; if (run.t[mid] <= t) { lo = mid; } else { hi = mid - 1; } }
  return lo;
}
function draw(k) {  // the world at the time of pose k, the way driven so far, the robot
  var t = run.t[k], n = run.t.length;
  drawWorld(t);
  ctx.lineJoin = "round"; ctx.lineWidth = 2; ctx.strokeStyle = C.ahead; path(k, n - 1); ctx.stroke();
  ctx.lineWidth = 3; ctx.strokeStyle = C.robot; path(0, k); ctx.stroke();
  var x = run.x[k], y = run.y[k], a = run.yaw[k] * Math.PI / 180, r = run.radius;
  disc(x, y, r, C.robot, "#000");
  ctx.strokeStyle = "#fff"; ctx.lineWidth = 2; ctx.beginPath(); ctx.moveTo(view.px(x), view.py(y));
  ctx.lineTo(view.px(x + r * Math.cos(a)), view.py(y + r * Math.sin(a))); ctx.stroke();
  if (k === n - 1) {
    ctx.strokeStyle = C.contact; ctx.lineWidth = 3;
    run.contacts.forEach(function (c) {
      var cx = view.px(c[0]), cy = view.py(c[1]);
      ctx.beginPath(); ctx.moveTo(cx - 7, cy - 7); ctx.lineTo(cx + 7, cy + 7); ctx.moveTo(cx + 7, cy - 7); ctx.lineTo(cx - 7, cy + 7); ctx.stroke();
    });
  }
  document.getElementById("clock").textContent = "t = " + t.toFixed(2) + " s of " + run.t[n - 1].toFixed(2) + " s";
  slider.value = String(k);
  document.body.dataset.t = String(t);
  document.body.dataset.frames = String(Number(document.body.dataset.frames || 0) + 1);
}
function choose(index, t) {  // show run `index` at time t (seconds, or "end")
  run = DATA.runs[index]; world = DATA.worlds[run.world] || null; view = fit(world, run);
  runSelect.value = String(index);
  slider.max = String(run.t.length - 1);
  document.body.dataset.run = String(index);
  Array.prototype.forEach.call(document.querySelectorAll("#runs-table tbody tr"), function (tr) {
    tr.classList.toggle("chosen", tr.dataset.run === String(index));
  });
  document.getElementById("about").textContent = runSelect.options[runSelect.selectedIndex].text +
    (world ? "" : " (its world is not in this bench's worlds: the trajectory alone)");
  playTime = t === "end" ? run.t[run.t.length - 1] : Math.max(0, Number(t) || 0);
  draw(poseIndex(playTime));
}
function tick(now) {  // one animation frame of playing: simulated time advances at the chosen speed
  if (!playing) { return; }
  if (lastTick !== null) { playTime += (now - lastTick) / 1000 * Number(speedSelect.value); }
  lastTick = now;
  var end = run.t[run.t.length - 1];
  if (playTime >= end) { playTime = end; setPlaying(false); }
  draw(poseIndex(playTime));
  if (playing) { requestAnimationFrame(tick); }
}
function setPlaying(on) {
  playing = on; lastTick = null; playButton.textContent = on ? "Pause" : "Play";
  if (on) {
    if (playTime >= run.t[run.t.length - 1]) { playTime = 0; }
    requestAnimationFrame(tick);
  }
}
playButton.addEventListener("click", function () { setPlaying(!playing); });
slider.addEventListener("input", function () { setPlaying(false); playTime = run.t[Number(slider.value)]; draw(Number(slider.value)); });
runSelect.addEventListener("change", function () { setPlaying(false); choose(Number(runSelect.value), 0); });
document.querySelector("#runs-table tbody").addEventListener("click", function (e) {
  var tr = e.target.closest("tr");
  if (tr) { setPlaying(false); choose(Number(tr.dataset.run), 0); document.getElementById("replay-title").scrollIntoView(); }
});

// ---- start: the run and time the address names (#run=K&t=end|SECONDS), else the first run at its start
(function () {
  if (!DATA.runs.length) { canvas.hidden = true; document.body.dataset.ready = "1"; return; }
  var hash = new URLSearchParams(location.hash.slice(1));
  var k = Number(hash.get("run") || 0);
  choose(k >= 0 && k < DATA.runs.length ? Math.floor(k) : 0, hash.get("t") || 0);
  document.body.dataset.ready = "1";
})();
"""
