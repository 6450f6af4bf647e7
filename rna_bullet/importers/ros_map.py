"""ROS map_server maps (map.yaml + image) → world files.

The semantics are those of map_server (ROS 1) / nav2_map_server (ROS 2):

* ``image``: the image's path, relative to the yaml's folder (or absolute).
  PGM (binary P5 and ASCII P2, any number of ``#`` comment lines in the
  header, maxval up to 65535) is read here; other formats (PNG, ...) through
  imageio, colour channels averaged, alpha ignored.
* ``resolution``: metres per pixel. ``origin: [x, y, yaw]``: the map-frame pose
  of the LOWER-left pixel's lower-left corner. Image row 0 is the top (largest y).
  The world's field starts at (0, 0): world = map + (−x, −y). A non-zero yaw is
  refused (the world's grid is axis-aligned; rotate the image instead) — map_server
  itself documents that much of the stack ignores yaw.
* ``negate``, ``occupied_thresh``, ``free_thresh``, ``mode``: a pixel of value v
  (maxval M) has shade s = v/M and occupancy p = 1 − s (p = s with negate).
  - ``trinary`` (default): occupied if p > occupied_thresh, free if p < free_thresh, else unknown.
  - ``scale``: occupied if p > occupied_thresh, free if p < free_thresh, else the cost
    round(100·(p − free)/(occ − free)); a cost of 100 (p = occupied_thresh) is lethal, i.e.
    occupied, lower costs are passable (costmap_2d's static layer, lethal_threshold 100).
    There are no unknown cells in scale mode (no alpha channel).
  - ``raw``: the value round(255·s) is the cell itself: 0..99 free, 100 occupied,
    101..255 unknown. As in nav2, ``negate`` does not apply to raw maps.
* Unknown cells become free or occupied (``--unknown``, default occupied).

The yaml is read with PyYAML's safe loader (``yaml.safe_load``'s own two steps, so that a
key given twice is caught with its line instead of the last one silently winning). Keys
map_server does not read are ignored with a :class:`~rna_bullet.importers.MapWarning`, as
map_server ignores them; every field it reads is checked, each problem a one-line
:class:`~rna_bullet.world.WorldError` naming the file and the field. Numbers may be
written as YAML 1.1 leaves them strings (``5e-2``, without a dot): they are read as
numbers, as map_server's yaml-cpp does.
"""

from __future__ import annotations

import math
import os
import re
import warnings
from pathlib import Path

import numpy as np

from ..text import printable
from ..world import WorldError, _show, read_input
from .common import (
    MAX_MAP_BYTES,
    MAX_MAP_PIXELS,
    MAX_P2_PIXELS,
    MAX_YAML_BYTES,
    MapWarning,
    check_cell,
    check_map_shape,
    check_margin,
    check_resolution,
    grid_world,
)

MAX_ORIGIN = 1e5  # metres: |origin x, y| (the world's coordinates stay within its length limit)
KNOWN_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode")
REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
MODES = ("trinary", "scale", "raw")

FREE, OCCUPIED, UNKNOWN = 0, 1, 2


# --------------------------------------------------------------------------- map.yaml


def parse_map_yaml(text: str, file: str) -> dict:
    """map.yaml's text → its top-level mapping, by PyYAML's safe loader; a key given twice is refused
    with its line, unknown keys are warned about (:class:`MapWarning`) and dropped."""
    import yaml

    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()  # yaml.safe_load = get_single_node + construct_document
        if node is None:
            return {}
        if not isinstance(node, yaml.MappingNode):
            raise WorldError(file, "", f"must be a mapping of 'key: value' fields (line {node.start_mark.line + 1})")
        seen: dict = {}
        for key_node, _ in node.value:
            if isinstance(key_node, yaml.ScalarNode):
                if key_node.value in seen:
                    raise WorldError(file, key_node.value, f"given twice (lines {seen[key_node.value]} and {key_node.start_mark.line + 1})")
                seen[key_node.value] = key_node.start_mark.line + 1
        data = loader.construct_document(node)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise WorldError(file, where, f"not valid YAML ({problem})") from None
    except ValueError as exc:  # an integer past the interpreter's digit limit
        why = "an integer of more than 4300 digits" if "digits" in str(exc) else str(exc)
        raise WorldError(file, "", f"not valid YAML for a map ({why})") from None
    except RecursionError:
        raise WorldError(file, "", "not valid YAML for a map (nested too deeply)") from None
    finally:
        loader.dispose()
    out = {}
    for key, value in data.items():
        if key in KNOWN_KEYS:
            out[key] = value
        else:
            warnings.warn(MapWarning(f"{printable(file, 200)}: {printable(str(key), 80)}: unknown field, ignored as map_server ignores it "
                                     f"(read: {', '.join(KNOWN_KEYS)})"), stacklevel=2)
    return out


def _as_number(v):
    """A YAML value as a number when it is one: ints, floats, and the strings YAML 1.1 leaves for ``5e-2``."""
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            return v
    if isinstance(v, int) and not isinstance(v, bool):
        try:
            return float(v)
        except OverflowError:  # an integer beyond the float range
            return math.inf
    return v


def _number(data: dict, key: str, file: str, lo: float | None = None, hi: float | None = None, positive: bool = False) -> float:
    v = _as_number(data[key])
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise WorldError(file, key, f"must be a finite number, got {_show(v)}")
    if positive and v <= 0:
        raise WorldError(file, key, f"must be positive, got {v!r}")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise WorldError(file, key, f"must lie in [{lo}, {hi}], got {v!r}")
    return float(v)


def read_map_yaml(path: Path) -> dict:
    """Parse and validate map.yaml: image (a Path), resolution, origin (x, y, yaw), negate, thresholds, mode."""
    file = str(path)
    try:
        text = read_input(path, MAX_YAML_BYTES, "map.yaml").decode("utf-8")
    except UnicodeDecodeError:
        raise WorldError(file, "", "not a YAML text file (not UTF-8)") from None
    data = parse_map_yaml(text, file)
    for key, value in data.items():
        if value is None:
            raise WorldError(file, key, "has no value")
    for key in REQUIRED_KEYS:
        if key not in data:
            raise WorldError(file, key, "required field is missing")
    image = data["image"]
    if not isinstance(image, str) or not image:
        raise WorldError(file, "image", f"must be a file name, got {_show(image)}")
    res = check_resolution(_number(data, "resolution", file, positive=True), file, "resolution")
    origin = data["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise WorldError(file, "origin", f"must be a list [x, y, yaw], got {_show(origin)}")
    origin = [_as_number(v) for v in origin]
    for k, v in enumerate(origin):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or abs(v) > MAX_ORIGIN:
            raise WorldError(file, f"origin[{k}]", f"must be a number within ±{MAX_ORIGIN:g}, got {_show(v)}")
    if abs(origin[2]) > 1e-9:
        raise WorldError(
            file,
            "origin[2]",
            f"yaw {origin[2]:g} rad is not supported: the world's grid is axis-aligned (rotate the image and set yaw 0)",
        )
    negate = data["negate"]
    if negate in (0, 1, True, False) and not isinstance(negate, float):
        negate = bool(negate)
    else:
        raise WorldError(file, "negate", f"must be 0 or 1, got {_show(negate)}")
    occ_th = _number(data, "occupied_thresh", file, 0.0, 1.0)
    free_th = _number(data, "free_thresh", file, 0.0, 1.0)
    if free_th > occ_th:
        raise WorldError(file, "free_thresh", f"{free_th:g} exceeds occupied_thresh {occ_th:g}")
    mode = data.get("mode", "trinary")
    if mode not in MODES:
        raise WorldError(file, "mode", f"must be trinary, scale or raw, got {_show(mode)}")
    image_path = Path(image)
    if not image_path.is_absolute():
        image_path = path.parent / image_path
    if os.path.isdir(image_path):
        raise WorldError(file, "image", f"{image} is a directory, not an image file")
    if not os.path.lexists(image_path):
        raise WorldError(file, "image", f"no such image file {image} (a path relative to the yaml's folder, or absolute)")
    return {
        "image": image_path,
        "resolution": res,
        "origin": (float(origin[0]), float(origin[1]), float(origin[2])),
        "negate": negate,
        "occupied_thresh": occ_th,
        "free_thresh": free_th,
        "mode": mode,
    }


# --------------------------------------------------------------------------- images


def read_pgm(path: Path, file: str | None = None) -> tuple[np.ndarray, int]:
    """A PGM image (P5 or P2) → (values as int array (rows, cols), row 0 the top; maxval)."""
    file = file or str(path)
    data = read_input(path, MAX_MAP_BYTES, "map image")
    magic = data[:2]
    if magic not in (b"P5", b"P2"):
        raise WorldError(file, "magic", f"not a PGM image (starts with {data[:2]!r}; expected P5 or P2)")
    pos = 2
    tokens: list[int] = []
    n = len(data)
    while len(tokens) < 3:
        while pos < n and data[pos : pos + 1].isspace():
            pos += 1
        if pos < n and data[pos : pos + 1] == b"#":
            while pos < n and data[pos : pos + 1] not in (b"\n", b"\r"):
                pos += 1
            continue
        start = pos
        while pos < n and not data[pos : pos + 1].isspace() and data[pos : pos + 1] != b"#":
            pos += 1
        if start == pos:
            raise WorldError(file, "header", "truncated PGM header (needs width, height and maxval)")
        tok = data[start:pos]
        if not tok.isdigit() or len(tok) > 12:
            raise WorldError(file, "header", f"expected a number in the PGM header, got {tok[:20]!r}")
        tokens.append(int(tok))
    width, height, maxval = tokens
    if width <= 0 or height <= 0:
        raise WorldError(file, "header", f"image size {width} x {height} must be positive")
    if not 0 < maxval < 65536:
        raise WorldError(file, "maxval", f"must be 1..65535, got {maxval}")
    check_map_shape(height, width, file, "header", MAX_MAP_PIXELS if magic == b"P5" else MAX_P2_PIXELS)
    if magic == b"P5":
        if pos >= n or not data[pos : pos + 1].isspace():
            raise WorldError(file, "header", "no whitespace after maxval")
        pos += 1
        bpp = 1 if maxval < 256 else 2
        need = width * height * bpp
        body = data[pos : pos + need]
        if len(body) < need:
            raise WorldError(file, "data", f"truncated: {width} x {height} pixels need {need} bytes, found {len(body)}")
        arr = np.frombuffer(body, dtype=np.uint8 if bpp == 1 else ">u2").astype(np.uint16)
    else:
        text = re.sub(rb"#[^\n\r]*", b" ", data[pos:])
        parts = text.split()
        if len(parts) < width * height:
            raise WorldError(file, "data", f"truncated: {width} x {height} pixels, found {len(parts)} values")
        try:
            arr = np.array([int(p) for p in parts[: width * height]], dtype=np.int64)
        except (ValueError, OverflowError):
            raise WorldError(file, "data", "non-numeric pixel value in a P2 image") from None
    if arr.max(initial=0) > maxval:
        raise WorldError(file, "data", f"pixel value {int(arr.max())} exceeds maxval {maxval}")
    return arr.reshape(height, width), maxval


def read_image(path: Path) -> tuple[np.ndarray, int]:
    """Values (rows, cols), row 0 the top, and the maxval; PGM natively, other formats via imageio."""
    file = str(path)
    if not os.path.lexists(path):
        raise WorldError(file, "", "no such image file (the yaml's image field, relative to the yaml)")
    head = read_input(path, MAX_MAP_BYTES, "map image")[:2]  # also refuses a folder, a FIFO or a device
    if head in (b"P5", b"P2"):
        return read_pgm(path)
    try:
        from PIL import Image

        with Image.open(path) as im:  # reads the header only: the size is checked before decoding
            cols, rows = im.size
    except Exception as exc:  # noqa: BLE001 - any decoder failure is a bad input file
        raise WorldError(file, "", f"cannot be read as an image ({type(exc).__name__}: {str(exc)[:60]})") from None
    check_map_shape(rows, cols, file, "", MAX_MAP_PIXELS)
    try:
        import imageio.v3 as iio

        img = np.asarray(iio.imread(path))
    except Exception as exc:  # noqa: BLE001 - any decoder failure is a bad input file
        raise WorldError(file, "", f"cannot be read as an image ({type(exc).__name__}: {str(exc)[:60]})") from None
    if img.ndim == 3:
        channels = img.shape[2]
        img = img[:, :, : 3 if channels >= 3 else 1].mean(axis=2)  # alpha ignored
    if img.ndim != 2:
        raise WorldError(file, "", f"unsupported image shape {img.shape}")
    maxval = 65535 if img.dtype == np.uint16 else 255
    return np.rint(img).astype(np.uint16), maxval


def classify(values: np.ndarray, maxval: int, negate: bool, occupied_thresh: float, free_thresh: float, mode: str) -> np.ndarray:
    """Pixel values → FREE / OCCUPIED / UNKNOWN per map_server's modes (see the module docstring)."""
    shade = values / float(maxval)  # float64, as the thresholds
    out = np.full(values.shape, UNKNOWN, dtype=np.uint8)
    if mode == "raw":
        v = np.rint(shade * 255)
        out[v < 100] = FREE
        out[v == 100] = OCCUPIED
        return out
    p = shade if negate else np.subtract(1.0, shade, out=shade)  # in place: one float array for the whole map
    if mode == "trinary":
        out[p > occupied_thresh] = OCCUPIED
        out[p < free_thresh] = FREE
        return out
    # scale: occupied above the threshold and at the cost of 100 exactly (p == occupied_thresh)
    out[:] = FREE
    out[p >= occupied_thresh] = OCCUPIED
    return out


# --------------------------------------------------------------------------- import


def import_ros_map(path, *, cell=None, start=None, goal=None, unknown="occupied", margin=None, name=None, robot=None):
    path = Path(path)
    file = str(path)
    meta = read_map_yaml(path)
    values, maxval = read_image(meta["image"])
    states = classify(values, maxval, meta["negate"], meta["occupied_thresh"], meta["free_thresh"], meta["mode"])
    res = meta["resolution"]
    cell = check_cell(cell, res, file)
    margin = check_margin(margin, file)
    if start is None or goal is None:
        raise WorldError(file, "--start" if start is None else "--goal", "a ROS map has no start and goal: give --start X,Y and --goal X,Y in map-frame metres")
    ox, oy, _yaw = meta["origin"]
    shift = (0.0 - ox, 0.0 - oy)
    # image (row 0 top, col) → grid [i, j] with j = 0 at the bottom
    occ_img = (states == OCCUPIED) | ((states == UNKNOWN) & (unknown == "occupied"))
    occ_fine = np.ascontiguousarray(np.flipud(occ_img).T)
    counts = {s: int((states == v).sum()) for s, v in (("occupied", OCCUPIED), ("free", FREE), ("unknown", UNKNOWN))}
    notes = (
        (f"image {meta['image'].name}: {values.shape[1]} x {values.shape[0]} pixels of {res:g} m, mode {meta['mode']}, "
        f"negate {int(meta['negate'])}: {counts['occupied']} occupied, {counts['free']} free, {counts['unknown']} unknown (taken as {unknown})"),
        f"shift: world = map frame + ({shift[0]:g}, {shift[1]:g}) m (origin [{ox:g}, {oy:g}, 0] of the lower-left pixel → (0, 0))",
    )
    w_start = (start[0] + shift[0], start[1] + shift[1])
    w_goal = (goal[0] + shift[0], goal[1] + shift[1])
    return grid_world(
        file=file,
        name=name or path.stem,
        occ_fine=occ_fine,
        pad_occupied=unknown == "occupied",
        fine=res,
        cell=cell,
        start=w_start,
        goal=w_goal,
        shift=shift,
        margin=margin,
        start_field="--start",
        goal_field="--goal",
        describe_source=lambda x, y, c: f"({x:g}, {y:g}) (map frame; cell {c})",
        description=f"imported from ROS map {path.name} ({meta['mode']}, {res:g} m/pixel); world = map frame + ({shift[0]:g}, {shift[1]:g})",
        tags=("imported", "ros_map"),
        notes=notes,
        robot=robot,
    )
