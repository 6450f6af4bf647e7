"""MovingAI grid maps (``.map``, Sturtevant 2012) and scenarios (``.scen``) → world files.

``.map``: ``type octile``, ``height H``, ``width W``, ``map``, then H rows of W
characters; ``.`` and ``G`` passable, ``@ O T S W`` blocked. Row 0 is the TOP:
map cell (x = column, y = row) is the world's cell (i, j) = (x, H − 1 − y).

Metres: one map cell is ``resolution`` metres (default 1.0 m, ``--resolution``);
the world's ``cell`` defaults to that, so the world's grid is the map's grid and
the scenario's optimal lengths (8-connected, √2 diagonals, no corner cutting)
are the world's grid lengths times the cell. A 1 m cell holds the 0.17 m robot
with no inflation. ``--cell`` resamples to a coarser grid.

``.scen``: ``version 1`` then tab-separated ``bucket map width height
start_x start_y goal_x goal_y optimal_length``; ``--problem K`` (0-based, in
file order) takes line K's start and goal. ``--start/--goal X,Y`` instead give
map cells (column, row from the top) directly. Start and goal are placed at
their cells' centres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..world import WorldError, read_input
from .common import MAX_MAP_BYTES, check_cell, check_map_shape, check_margin, check_resolution, grid_world

PASSABLE = frozenset(".G")
BLOCKED = frozenset("@OTSW")


@dataclass(frozen=True)
class Problem:
    bucket: int
    map: str
    width: int
    height: int
    start: tuple[int, int]  # (column, row from the top)
    goal: tuple[int, int]
    optimal_length: float


def _read_text(path: Path, what: str) -> str:
    file = str(path)
    raw = read_input(path, MAX_MAP_BYTES, f"MovingAI {what} file")
    try:
        return raw.decode("ascii")
    except UnicodeDecodeError:
        raise WorldError(file, "", f"not a MovingAI {what} file (not ASCII text)") from None


def read_map(path: str | Path) -> np.ndarray:
    """The map as a bool array (rows, cols), True = blocked, row 0 the top."""
    path = Path(path)
    file = str(path)
    lines = _read_text(path, "map").splitlines()
    header: dict[str, str] = {}
    k = 0
    while k < len(lines) and lines[k].strip().lower() != "map":
        line = lines[k].strip()
        if line:
            parts = line.split()
            if len(parts) != 2 or parts[0].lower() not in ("type", "height", "width"):
                raise WorldError(file, f"line {k + 1}", f"expected 'type', 'height', 'width' or 'map', got {line[:40]!r}")
            if parts[0].lower() in header:
                raise WorldError(file, parts[0].lower(), f"given twice (line {k + 1})")
            header[parts[0].lower()] = parts[1]
        k += 1
    if k == len(lines):
        raise WorldError(file, "map", "the 'map' line is missing")
    for key in ("type", "height", "width"):
        if key not in header:
            raise WorldError(file, key, "required header line is missing")
    if header["type"] != "octile":
        raise WorldError(file, "type", f"only 'octile' maps are supported, got {header['type'][:20]!r}")
    dims = {}
    for key in ("height", "width"):
        v = header[key]
        if not (v.isascii() and v.isdigit() and len(v) <= 12) or int(v) <= 0:
            raise WorldError(file, key, f"must be a positive whole number, got {v[:20]!r}")
        dims[key] = int(v)
    h, w = dims["height"], dims["width"]
    check_map_shape(h, w, file, "width", unit="map cells")  # before the rows are read or the grid allocated
    rows = lines[k + 1 :]
    while rows and not rows[-1].strip():
        rows.pop()
    if len(rows) != h:
        raise WorldError(file, "map", f"height {h} but {len(rows)} rows follow the 'map' line")
    grid = np.zeros((h, w), dtype=bool)
    for r, row in enumerate(rows):
        row = row.rstrip("\r")
        if len(row) != w:
            raise WorldError(file, f"row {r}", f"has {len(row)} characters, width is {w}")
        bad = set(row) - PASSABLE - BLOCKED
        if bad:
            ch = min(bad)
            raise WorldError(file, f"row {r}", f"unknown terrain {ch!r} at column {row.index(ch)} (known: . G passable, @ O T S W blocked)")
        grid[r] = np.frombuffer(row.encode("ascii"), dtype=np.uint8) != ord(".")
        if "G" in row:
            grid[r] &= np.frombuffer(row.encode("ascii"), dtype=np.uint8) != ord("G")
    return grid


def read_scen(path: str | Path) -> list[Problem]:
    """All problems of a .scen file, in file order."""
    path = Path(path)
    file = str(path)
    lines = _read_text(path, "scenario").splitlines()
    if not lines or not lines[0].strip().lower().startswith("version"):
        raise WorldError(file, "line 1", "expected 'version 1'")
    out = []
    for n, line in enumerate(lines[1:], 2):
        if not line.strip():
            continue
        parts = line.rstrip("\r").split("\t")
        if len(parts) != 9:
            parts = line.split()
        if len(parts) != 9:
            raise WorldError(file, f"line {n}", f"expected 9 tab-separated fields (bucket map width height sx sy gx gy length), got {len(parts)}")
        try:
            ints = [int(parts[i]) for i in (0, 2, 3, 4, 5, 6, 7)]
            length = float(parts[8])
        except ValueError:
            raise WorldError(file, f"line {n}", f"non-numeric field in {line.strip()[:50]!r}") from None
        b, w, h, sx, sy, gx, gy = ints
        out.append(Problem(b, parts[1], w, h, (sx, sy), (gx, gy), length))
    if not out:
        raise WorldError(file, "", "no problems in the scenario file")
    return out


def import_movingai(path, *, cell=None, start=None, goal=None, scen=None, problem=None, margin=None, resolution=None, name=None,
                    robot=None):
    path = Path(path)
    file = str(path)
    blocked = read_map(path)
    h, w = blocked.shape
    res = check_resolution(1.0 if resolution is None else resolution, file, "--resolution")
    cell = check_cell(cell, res, file, "--resolution")
    margin = check_margin(margin, file)
    sfield, gfield = "--start", "--goal"
    desc_extra = ""
    if scen is not None:
        if start is not None or goal is not None:
            raise WorldError(str(scen), "--scen", "give either --scen/--problem or --start/--goal, not both")
        sfile = str(scen)
        problems = read_scen(scen)
        k = 0 if problem is None else problem
        if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < len(problems):
            raise WorldError(sfile, "--problem", f"must be 0..{len(problems) - 1} (0-based, in file order), got {problem!r}")
        pr = problems[k]
        if Path(pr.map).name != path.name:
            raise WorldError(sfile, f"problem {k}", f"is for map {pr.map!r}, not {path.name!r}")
        if (pr.width, pr.height) != (w, h):
            raise WorldError(sfile, f"problem {k}", f"is for a {pr.width} x {pr.height} map; {path.name} is {w} x {h}")
        start, goal = pr.start, pr.goal
        sfield = gfield = f"{Path(sfile).name}: problem {k}"
        desc_extra = f", problem {k} of {Path(sfile).name} (bucket {pr.bucket}, optimal length {pr.optimal_length:g} cells)"
        name = name or f"{path.stem}-p{k}"
    elif problem is not None:
        raise WorldError(file, "--problem", "needs --scen FILE")
    if start is None or goal is None:
        raise WorldError(file, "--start" if start is None else "--goal", "give --scen FILE --problem K, or --start X,Y and --goal X,Y (map cells: column, row from the top)")
    pts = []
    for fieldname, label, p in ((sfield, "start", start), (gfield, "goal", goal)):
        x, y = p
        if float(x) != int(x) or float(y) != int(y):
            raise WorldError(file, fieldname, f"{label} {p}: map cells are whole numbers (column, row)")
        x, y = int(x), int(y)
        if not (0 <= x < w and 0 <= y < h):
            raise WorldError(file, fieldname, f"{label} (column {x}, row {y}) lies outside the {w} x {h} map")
        if blocked[y, x]:
            raise WorldError(file, fieldname, f"{label} (column {x}, row {y}) is a blocked map cell")
        pts.append(((x + 0.5) * res, (h - 1 - y + 0.5) * res))
    occ_fine = np.ascontiguousarray(np.flipud(blocked).T)

    def describe(x, y, c):
        col, row = math.floor(x / res), h - 1 - math.floor(y / res)
        return f"map cell (column {col}, row {row}) (world cell {c})"

    return grid_world(
        file=file,
        name=name or path.stem,
        occ_fine=occ_fine,
        pad_occupied=True,
        fine=res,
        cell=cell,
        start=pts[0],
        goal=pts[1],
        shift=(0.0, 0.0),
        margin=margin,
        start_field=sfield,
        goal_field=gfield,
        describe_source=describe,
        description=f"imported from MovingAI map {path.name} ({w} x {h} cells of {res:g} m; row 0 of the map is the top){desc_extra}",
        tags=("imported", "movingai"),
        notes=(f"map cell (column x, row y) → world cell (x, {h - 1} − y) at {res:g} m per map cell",),
        robot=robot,
    )
