"""Fuzz the world loader, the importers and a short grid run with generated inputs, good and bad.

    .venv/bin/python scripts/fuzz_worlds.py N [--seed S] [--timeout 60] [--memory-mb 1536] [--max-rss-mb 500] [--keep DIR]

Case k (0 ≤ k < N) is generated from ``numpy.random.default_rng([S, k])`` alone, so any case can be
made again (``--only K``). About 70 % of the cases are world files: a valid world with 0-3
mutations (a field set to an edge value: integers beyond float range or of more than 4300 digits,
1e308, 5e-324, inf, nan, wrong types, 3000-deep arrays, long or odd keys, fields removed, grids
near and over the cell limit, many entries; or the file's bytes cut, flipped, not UTF-8), under
file names that may hold spaces, newlines, quotes, non-ASCII or 200 characters. The rest are
importer inputs: ROS map.yaml + PGM/PNG images, MovingAI .map (+ .scen) files and BARN .npy grids,
with header claims (10^11 columns, a (10^6, 10^6) shape), folders, truncations and bad values.

Each case runs in its own child process (``os.fork`` of this one, so the imports are paid once)
with its address space capped by ``resource.setrlimit(RLIMIT_AS)``: ``rna-bullet check`` (or
``rna-bullet import`` then ``check`` of the written world) through ``rna_bullet.cli.main``, and
for an accepted world a short grid run (``run(..., mode="grid")``, ``--steps`` decisions) whose result
must satisfy docs/results.md. A case fails when it raises (a traceback), runs longer than
``--timeout`` seconds (a hang), dies by a signal, writes a refusal that is not exactly one line
``error: ...`` naming one of its files, or peaks above ``--max-rss-mb`` (the children's
``ru_maxrss``, which counts the pages shared with this process too). Exit status 1 if any fails.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # forked children: no idle BLAS thread pools to inherit
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import collections
import datetime
import io
import json
import math
import re
import resource
import shutil
import signal
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rna_bullet import cli
from rna_bullet.episode import RunConfig, run
from rna_bullet.result import validate_result_dict
from rna_bullet.text import printable
from rna_bullet.world import MAX_GRID_CELLS, MAX_LENGTH, MIN_CELL, load_world

# --------------------------------------------------------------------------- TOML text


class Raw(str):
    """TOML text written as it is (integers of 5000 digits, 3000-deep arrays, broken syntax)."""


def _key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k, ensure_ascii=False).replace("\x7f", "\\u007f")


def toml_value(v) -> str:
    """One TOML value (inline): bools, ints of any size, floats with inf/nan, strings, arrays, inline tables."""
    if isinstance(v, Raw):
        return str(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return Raw(hex(v)) if v.bit_length() > 14000 else repr(v)  # str() refuses >4300 digits; hex does not
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, (datetime.date, datetime.datetime, datetime.time)):
        return v.isoformat()
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML for {type(v).__name__}")


def toml_text(data: dict) -> str:
    """A TOML document: scalars and arrays first, then [tables] and [[arrays of tables]] (one level)."""
    head, tail = [], []
    for k, v in data.items():
        if isinstance(v, dict) and not isinstance(v, Raw):
            tail.append(f"\n[{_key(k)}]")
            tail += [f"{_key(a)} = {toml_value(b)}" for a, b in v.items()]
        elif isinstance(v, list) and v and all(isinstance(e, dict) for e in v):
            for e in v:
                tail.append(f"\n[[{_key(k)}]]")
                tail += [f"{_key(a)} = {toml_value(b)}" for a, b in e.items()]
        else:
            head.append(f"{_key(k)} = {toml_value(v)}")
    return "\n".join(head + tail) + "\n"


# --------------------------------------------------------------------------- generated inputs


def edge_value(rng: np.random.Generator):
    """A value at an edge of what a field may hold."""
    pool = [
        0, -0.0, 1, -1, 2**53 + 1, 10**400, -(10**400), Raw("1" * int(rng.integers(4301, 6000))), 1e308, -1e308, 5e-324,
        math.inf, -math.inf, math.nan, 1e-9, 1e9, MAX_LENGTH, MAX_LENGTH * 1.0001, MIN_CELL * 0.999, 0.05, 2.0, 5.0, 5.0001, 36000.0,
        "x", "", "y" * int(rng.integers(100, 20000)), "a\nb", "\u202e\u0000", True, False, [], [1.0], [1.0, 2.0, 3.0], {}, {"a": 1},
        datetime.datetime(1979, 5, 27, 7, 32), [[1.0, 2.0], [3.0, 4.0]], ["a", "b"], [True, 1.0],
        Raw("[" * int(rng.integers(10, 3000)) + "]" * 0), Raw("[" * (d := int(rng.integers(50, 3000))) + "]" * d),
        Raw("{a = " * (d2 := int(rng.integers(50, 1500))) + "1" + "}" * d2),
    ]
    return pool[int(rng.integers(len(pool)))]


def odd_key(rng: np.random.Generator) -> str:
    pool = ["colour", "k" * int(rng.integers(1000, 100_000)), "new\nline", 'quo"te', "ünï©ødé", " ", "", "size ", "Size", "\x7f"]
    return pool[int(rng.integers(len(pool)))]


def base_world(rng: np.random.Generator) -> dict:
    """A valid world (most of the time): a field, start and goal in free cells, a few obstacles and movers."""
    if rng.random() < 0.06:  # near the grid-cell limit (either side of it)
        cell = float(rng.choice([0.05, 0.1, 0.25, 0.5]))
        side = math.sqrt(MAX_GRID_CELLS * rng.uniform(0.8, 1.2)) * cell
        sx, sy = side, side
    else:
        cell = float(rng.choice([0.5, 0.5, 0.25, 1.0, 0.2])) if rng.random() < 0.85 else round(float(rng.uniform(0.01, 2.0)), 3)
        sx, sy = (round(float(rng.uniform(max(cell, 2.0), 30.0)), 2) for _ in range(2))
    w: dict = {"size": [sx, sy], "cell": cell, "start": [round(sx * 0.1, 3), round(sy * 0.1, 3)],
               "goal": [round(sx * 0.9, 3), round(sy * 0.9, 3)]}
    if rng.random() < 0.3:
        w["name"] = str(rng.choice(["fuzz", "a world", "ünï", "x" * 300]))
    if rng.random() < 0.3:
        w["robot"] = {"speed": round(float(rng.uniform(0.05, 2.0)), 3), "visual_range": int(rng.integers(1, 12)),
                      "vd_shape": str(rng.choice(["square", "circle"])), "neighbourhood": int(rng.choice([4, 8])),
                      "safety_margin": round(float(rng.uniform(0.0, 0.3)), 3)}
    if rng.random() < 0.2:
        w["walls"] = bool(rng.random() < 0.5)
    if rng.random() < 0.2:
        w["time_limit"] = round(float(rng.uniform(1.0, 100.0)), 2)
    n_box = int(rng.integers(0, 6)) if rng.random() < 0.95 else int(rng.integers(500, 4000))
    w["box"] = [{"center": [round(float(rng.uniform(0.3, 0.7) * sx), 2), round(float(rng.uniform(0.0, 1.0) * sy), 2)],
                 "size": [round(float(rng.uniform(0.1, 2.0)), 2), round(float(rng.uniform(0.1, 2.0)), 2)],
                 **({"yaw": round(float(rng.uniform(-90, 90)), 1)} if rng.random() < 0.3 else {})} for _ in range(n_box)]
    w["cylinder"] = [{"center": [round(float(rng.uniform(0.3, 0.7) * sx), 2), round(float(rng.uniform(0.3, 0.7) * sy), 2)],
                      "radius": round(float(rng.uniform(0.1, 0.8)), 2)} for _ in range(int(rng.integers(0, 4)))]
    w["mover"] = [{"radius": round(float(rng.uniform(0.1, 0.5)), 2),
                   "path": [[round(float(rng.uniform(0.4, 0.6) * sx), 2), round(float(rng.uniform(0.2, 0.8) * sy), 2)] for _ in range(2)],
                   "speed": round(float(rng.uniform(0.1, 1.5)), 2), "mode": str(rng.choice(["pingpong", "loop"]))}
                  for _ in range(int(rng.integers(0, 3)))]
    for key in ("box", "cylinder", "mover"):
        if not w[key]:
            del w[key]
    return w


def _field_paths(w: dict):
    """(container, key) of every field of a world dict, entries included."""
    out = []
    for k, v in w.items():
        out.append((w, k))
        if isinstance(v, dict):
            out += [(v, a) for a in v]
        elif isinstance(v, list) and v and all(isinstance(e, dict) for e in v):
            for e in v:
                out += [(e, a) for a in e]
                for x in e.values():
                    if isinstance(x, list):
                        out += [(x, q) for q in range(len(x))]
        elif isinstance(v, list):
            out += [(v, q) for q in range(len(v))]
    return out


def mutate_world(rng: np.random.Generator, w: dict) -> dict:
    for _ in range(int(rng.choice([0, 1, 1, 2, 3]))):
        paths = _field_paths(w)
        op = rng.random()
        if op < 0.55 and paths:
            c, k = paths[int(rng.integers(len(paths)))]
            c[k] = edge_value(rng)
        elif op < 0.7 and paths:
            c, k = paths[int(rng.integers(len(paths)))]
            if isinstance(c, dict):
                del c[k]
        elif op < 0.85:
            tables = [w] + [v for v in w.values() if isinstance(v, dict)] + [e for v in w.values() if isinstance(v, list) for e in v if isinstance(e, dict)]
            tables[int(rng.integers(len(tables)))][odd_key(rng)] = edge_value(rng)
        else:
            table = str(rng.choice(["robot", "box", "mover"]))
            w[table] = edge_value(rng)
    return w


def world_bytes(rng: np.random.Generator) -> bytes:
    text = toml_text(mutate_world(rng, base_world(rng))).encode("utf-8")
    r = rng.random()
    if r < 0.05:
        text = text[: int(rng.integers(0, len(text) + 1))]
    elif r < 0.10:
        b = bytearray(text)
        for _ in range(int(rng.integers(1, 10))):
            b[int(rng.integers(len(b)))] = int(rng.integers(256))
        text = bytes(b)
    elif r < 0.12:
        text = b"\xef\xbb\xbf" + text
    elif r < 0.14:
        text = rng.integers(0, 256, int(rng.integers(0, 4000)), dtype=np.uint8).tobytes()
    elif r < 0.15:
        text = text + b"\nsize = [1.0, 1.0]\n"  # a key given twice
    return text


def odd_name(rng: np.random.Generator, stem: str, suffix: str) -> str:
    r = rng.random()
    if r < 0.75:
        return stem + suffix
    pool = [f"with space {stem}", f"new\nline {stem}", f"quo'te\"{stem}", f"ünï©ødé-{stem}", f"tab\t{stem}",
            ("n" * 200) + stem, f"{stem}\x1b[31m", f"{stem}.{suffix.lstrip('.').upper()}"]
    name = pool[int(rng.integers(len(pool)))]
    return name if name.endswith(suffix.upper()) else name + suffix


@dataclass
class Case:
    k: int
    kind: str  # world | ros | movingai | barn
    folder: Path
    source: Path
    args: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)  # every input file the case made (a refusal must name one)


def _pgm(rng, w: int, h: int, kind: str) -> bytes:
    maxval = int(rng.choice([255, 255, 65535, 1, 0, 70000]))
    hw, hh = w, h
    if rng.random() < 0.15:
        hw, hh = int(rng.choice([10**11, 10**6, 0, w])), int(rng.choice([10**6, h, 1]))
    header = f"{kind}\n{'# a comment' + chr(10) if rng.random() < 0.3 else ''}{hw} {hh}\n{maxval}\n".encode()
    vals = rng.choice([0, 205, 254, 255], size=w * h, p=[0.15, 0.05, 0.4, 0.4])
    if kind == "P5":
        body = vals.astype(np.uint8 if maxval < 256 else ">u2").tobytes()
    else:
        body = " ".join(map(str, vals.tolist())).encode()
    data = header + body
    if rng.random() < 0.1:
        data = data[: int(rng.integers(0, len(data)))]
    return data


def ros_case(rng, folder: Path, k: int) -> Case:
    w, h = int(rng.integers(1, 60)), int(rng.integers(1, 60))
    image = folder / str(rng.choice(["map.pgm", "map.png", "map.pgm"]))
    r = rng.random()
    files = []
    if r < 0.05:
        image.mkdir()
    elif r < 0.1:
        pass  # missing image
    elif image.suffix == ".png":
        import imageio.v3 as iio

        iio.imwrite(image, rng.choice([0, 205, 254], size=(h, w)).astype(np.uint8), extension=".png")
        files.append(image)
    else:
        image.write_bytes(_pgm(rng, w, h, str(rng.choice(["P5", "P2"]))))
        files.append(image)
    res = 0.05 if rng.random() < 0.7 else edge_value(rng)
    fields = {"image": image.name, "resolution": res, "origin": [0.0, 0.0, 0.0], "negate": 0, "occupied_thresh": 0.65,
              "free_thresh": 0.196, "mode": "trinary"}
    if rng.random() < 0.3:
        key = str(rng.choice(list(fields)))
        fields[key] = edge_value(rng)
    if rng.random() < 0.1:
        fields[odd_key(rng)] = 1
    lines = []
    for key, v in fields.items():
        if isinstance(v, list):
            v = "[" + ", ".join(str(x) for x in v) + "]"
        lines.append(f"{key}: {v if not isinstance(v, str) or v else repr(v)}")
    yaml = folder / odd_name(rng, "map", ".yaml")
    yaml.write_text("\n".join(lines) + "\n", encoding="utf-8", errors="surrogatepass")
    sx, sy = w * 0.05, h * 0.05
    args = ["--start", f"{rng.uniform(-0.2, 1.2) * sx:.3f},{rng.uniform(-0.2, 1.2) * sy:.3f}",
            "--goal", f"{rng.uniform(-0.2, 1.2) * sx:.3f},{rng.uniform(-0.2, 1.2) * sy:.3f}"]
    args += _import_options(rng)
    if rng.random() < 0.2:
        args += ["--unknown", str(rng.choice(["free", "occupied"]))]
    return Case(k, "ros", folder, yaml, args, [yaml, *files, image])


def _import_options(rng) -> list[str]:
    args = []
    if rng.random() < 0.2:
        args += ["--cell", repr(float(rng.choice([0.05, 0.1, 1e-300, 1e308, 0.5, 20.0, -1.0])))]
    if rng.random() < 0.1:
        args += ["--margin", repr(float(rng.choice([0.0, 0.05, 2.0, 1e9])))]
    return args


def movingai_case(rng, folder: Path, k: int) -> Case:
    w, h = int(rng.integers(1, 80)), int(rng.integers(1, 80))
    grid = rng.choice(list(".@T"), size=(h, w), p=[0.8, 0.15, 0.05])
    rows = ["".join(r) for r in grid]
    hw, hh = str(w), str(h)
    r = rng.random()
    if r < 0.1:
        hw = str(rng.choice(["100000000000", "²", "-3", "0", "1" * 5000, "12x"]))
    elif r < 0.15:
        hh = str(rng.choice(["100000000000", "٣", "", "1e3"]))
    elif r < 0.25 and rows:
        rows[int(rng.integers(len(rows)))] += str(rng.choice([".", "?", "é"]))
    elif r < 0.3:
        rows = rows[:-1]
    text = f"type {rng.choice(['octile', 'octile', 'octile', 'hex'])}\nheight {hh}\nwidth {hw}\nmap\n" + "\n".join(rows) + "\n"
    path = folder / odd_name(rng, "grid", ".map")
    path.write_text(text, encoding="utf-8")
    args = ["--start", f"{int(rng.integers(-2, w + 2))},{int(rng.integers(-2, h + 2))}",
            "--goal", f"{int(rng.integers(-2, w + 2))},{int(rng.integers(-2, h + 2))}"]
    files = [path]
    if rng.random() < 0.2:
        scen = folder / "grid.scen"
        lines = ["version 1"] + [f"0\t{path.name}\t{w}\t{h}\t{rng.integers(-1, w)}\t{rng.integers(-1, h)}\t{rng.integers(0, w)}\t{rng.integers(0, h)}\t5.0"
                                 for _ in range(int(rng.integers(0, 4)))]
        if rng.random() < 0.3:
            lines.append("garbage line " + "9" * int(rng.integers(1, 6000)))
        scen.write_text("\n".join(lines) + "\n")
        args = ["--scen", str(scen), "--problem", str(int(rng.integers(-1, 4)))]
        files.append(scen)
    if rng.random() < 0.15:
        args += ["--resolution", repr(float(rng.choice([1e-300, 1e308, 0.5, 2.0, 1e-5])))]
    return Case(k, "movingai", folder, path, args + _import_options(rng), files)


def barn_case(rng, folder: Path, k: int) -> Case:
    grid = (rng.random((30, 30)) < rng.uniform(0.0, 0.2)).astype(np.int64)
    grid[0, :] = grid[29, :] = 1
    path = folder / odd_name(rng, f"grid_{k}", ".npy")
    r = rng.random()
    buf = io.BytesIO()
    if r < 0.6:
        np.save(buf, grid)
    elif r < 0.7:  # a header that claims a huge array, followed by little data
        shape = tuple(int(x) for x in rng.choice([10**6, 30, 2**40], size=2))
        hdr = f"{{'descr': '<i8', 'fortran_order': False, 'shape': {shape}, }}"
        hdr += " " * (118 - len(hdr) - 11) + "\n"
        buf.write(b"\x93NUMPY\x01\x00" + len(hdr).to_bytes(2, "little") + hdr.encode() + b"\0" * 64)
    elif r < 0.75:
        np.save(buf, np.array([{"a": 1}, None], dtype=object), allow_pickle=True)  # a pickle: must never be loaded
    elif r < 0.8:
        np.save(buf, grid.astype(float))
    elif r < 0.85:
        np.save(buf, grid * 2)
    elif r < 0.9:
        np.save(buf, rng.integers(0, 2, size=tuple(int(x) for x in rng.integers(1, 40, size=int(rng.integers(1, 4))))))
    else:
        buf.write(rng.integers(0, 256, int(rng.integers(0, 300)), dtype=np.uint8).tobytes())
    data = buf.getvalue()
    if rng.random() < 0.1:
        data = data[: int(rng.integers(0, len(data) + 1))]
    path.write_bytes(data)
    args = []
    if rng.random() < 0.2:
        args += ["--start", f"{rng.uniform(-5, 1):.2f},{rng.uniform(-1, 15):.2f}", "--goal", f"{rng.uniform(-5, 1):.2f},{rng.uniform(-1, 15):.2f}"]
    return Case(k, "barn", folder, path, args + _import_options(rng), [path])


def make_case(seed: int, k: int, root: Path) -> Case:
    rng = np.random.default_rng([seed, k])
    folder = root / f"case_{k:05d}"
    folder.mkdir(parents=True)
    r = rng.random()
    if r < 0.7:
        path = folder / odd_name(rng, "world", ".toml")
        path.write_bytes(world_bytes(rng))
        return Case(k, "world", folder, path, [], [path])
    if r < 0.8:
        return ros_case(rng, folder, k)
    if r < 0.9:
        return movingai_case(rng, folder, k)
    return barn_case(rng, folder, k)


# --------------------------------------------------------------------------- running


@dataclass
class Outcome:
    case: Case
    verdict: str  # accepted | refused | traceback | hang | crash | bad-refusal | bad-result
    seconds: float
    max_rss_mb: float
    stderr: str = ""


def _short_grid_run(world_path: str, steps: int) -> int:
    result = run(load_world(world_path), mode="grid", config=RunConfig(max_decisions=steps))
    problems = validate_result_dict(json.loads(result.to_json()))
    if problems:
        print("invalid result: " + "; ".join(problems), file=sys.stderr)
        return 5
    return 0


def child_main(case: Case, steps: int) -> int:
    """In the child: what a user would run. 0 accepted (and a valid grid run), 2 refused, other: a failure."""
    if case.kind == "world":
        rc = cli.main(["check", str(case.source)])
        world = str(case.source)
    else:
        world = str(case.folder / "imported.toml")
        rc = cli.main(["import", str(case.source), *case.args, "--quiet", "-o", world])
        if rc == 0:
            rc = cli.main(["check", world])
            if rc != 0:
                print("a world the importer wrote fails check", file=sys.stderr)
                return 6
    if rc != 0:
        return rc
    return _short_grid_run(world, steps)


def run_case(case: Case, timeout: float, memory_mb: int, steps: int) -> Outcome:
    out_path, err_path = case.folder / "stdout.txt", case.folder / "stderr.txt"
    sys.stdout.flush()
    sys.stderr.flush()
    t0 = time.monotonic()
    pid = os.fork()
    if pid == 0:  # the child
        code = 3
        try:
            cap = memory_mb * 2**20
            resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
            for fd, p in ((1, out_path), (2, err_path)):
                f = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
                os.dup2(f, fd)
                os.close(f)
            code = child_main(case, steps)
        except BaseException:  # noqa: BLE001 - a traceback is what this harness looks for
            traceback.print_exc()
            code = 3
        finally:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                os._exit(code)
    status, usage = 0, None
    while True:
        wpid, status, usage = os.wait4(pid, os.WNOHANG)
        if wpid:
            break
        if time.monotonic() - t0 > timeout:
            os.kill(pid, signal.SIGKILL)
            _, status, usage = os.wait4(pid, 0)
            return Outcome(case, "hang", time.monotonic() - t0, usage.ru_maxrss / 1024, _read(err_path))
        time.sleep(0.002)
    seconds = time.monotonic() - t0
    rss = usage.ru_maxrss / 1024  # KiB on Linux
    err = _read(err_path)
    if os.WIFSIGNALED(status):
        return Outcome(case, "crash", seconds, rss, f"signal {os.WTERMSIG(status)}; " + err)
    code = os.WEXITSTATUS(status)
    if code == 0:
        return Outcome(case, "accepted" if _only_warnings(err) else "bad-refusal", seconds, rss, err)
    if code == 2:
        return Outcome(case, "refused" if _good_refusal(case, err) else "bad-refusal", seconds, rss, err)
    if code == 3 or "Traceback" in err:
        return Outcome(case, "traceback", seconds, rss, err)
    return Outcome(case, "bad-result", seconds, rss, err)


def _read(p: Path) -> str:
    try:
        return p.read_text(errors="backslashreplace")
    except OSError:
        return ""


def _only_warnings(err: str) -> bool:
    """Nothing on stderr but whole ``warning: ...`` lines (check's mover paths, import's ignored map.yaml keys)."""
    return not err.strip() or (err.endswith("\n") and all(line.startswith("warning: ") for line in err.splitlines()))


def _good_refusal(case: Case, err: str) -> bool:
    """Exactly one line, ``error: ...``, naming one of the case's files (as the messages show names), after
    any ``warning: ...`` lines."""
    lines = [line for line in err.splitlines() if not line.startswith("warning: ")]
    if len(lines) != 1 or not lines[0].startswith("error: ") or not err.endswith("\n"):
        return False
    names = {printable(str(p), 200) for p in case.files} | {printable(str(case.folder / "imported.toml"), 200)}
    names |= {printable(p.name, 200) for p in case.files}  # a yaml's image is named as the yaml gives it
    return any(n in lines[0] for n in names)


# --------------------------------------------------------------------------- the report


def _kind_of(message: str) -> str:
    """A refusal's message without its file name and numbers: to count the kinds of refusal."""
    text = message.split(": ", 2)[-1] if message.count(": ") >= 2 else message
    return re.sub(r"[-+]?\d[\d.,e+-]*", "N", text)[:70]


def report(outcomes: list[Outcome], seconds: float, args) -> int:
    n = len(outcomes)
    by = collections.Counter(o.verdict for o in outcomes)
    kinds = collections.Counter(o.case.kind for o in outcomes)
    rss = np.array([o.max_rss_mb for o in outcomes]) if outcomes else np.zeros(1)
    peak = max(outcomes, key=lambda o: o.max_rss_mb) if outcomes else None
    slow = max(outcomes, key=lambda o: o.seconds) if outcomes else None
    bad = [o for o in outcomes if o.verdict not in ("accepted", "refused")]
    over = [o for o in outcomes if o.max_rss_mb >= args.max_rss_mb]
    print(f"fuzz_worlds: {n} cases (seed {args.seed}) in {seconds:.0f} s: " + ", ".join(f"{v} {k}" for k, v in sorted(kinds.items())))
    print(f"  accepted {by['accepted']} (each with a valid {args.steps}-decision grid run), refused {by['refused']} "
          f"(each one line naming the file)")
    print(f"  tracebacks {by['traceback']}, hangs over {args.timeout:g} s {by['hang']}, crashes {by['crash']}, "
          f"bad refusals {by['bad-refusal']}, bad results {by['bad-result']}")
    if peak is not None:
        print(f"  peak RSS: max {peak.max_rss_mb:.0f} MB (case {peak.case.k}, {peak.case.kind}), p99 {np.percentile(rss, 99):.0f} MB, "
              f"median {np.median(rss):.0f} MB; limit {args.max_rss_mb} MB, address space capped at {args.memory_mb} MB")
        print(f"  slowest case: {slow.seconds:.1f} s (case {slow.case.k}, {slow.case.kind})")
    refusals = collections.Counter(_kind_of(o.stderr.strip()) for o in outcomes if o.verdict == "refused")
    print(f"  refusals by kind ({len(refusals)} kinds; the most common):")
    for kind, count in refusals.most_common(args.kinds):
        print(f"    {count:5d}  {kind}")
    for o in (bad + over)[:20]:
        last = o.stderr.strip().splitlines()[-3:] if o.stderr.strip() else ["(no output)"]
        print(f"  FAIL case {o.case.k} ({o.case.kind}, {o.verdict}, {o.seconds:.1f} s, {o.max_rss_mb:.0f} MB): {printable(str(o.case.source), 120)}")
        for line in last:
            print(f"      {printable(line, 200)}")
    return 1 if bad or over else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("n", type=int, help="number of generated cases")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", type=int, help="run case K alone (and keep its folder)")
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds before a case counts as a hang (default 60)")
    ap.add_argument("--memory-mb", type=int, default=1536, help="RLIMIT_AS of each child, MB (default 1536)")
    ap.add_argument("--max-rss-mb", type=int, default=500, help="a case peaking at this RSS or more fails (default 500)")
    ap.add_argument("--steps", type=int, default=20, help="decisions of the short grid run (default 20)")
    ap.add_argument("--kinds", type=int, default=15, help="kinds of refusal to list (default 15)")
    ap.add_argument("--keep", metavar="DIR", help="generate into DIR and keep it (default: a temporary folder, kept only for failures)")
    ap.add_argument("--quiet", action="store_true", help="no progress line")
    args = ap.parse_args(argv)
    root = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="rna-fuzz-"))
    root.mkdir(parents=True, exist_ok=True)
    ks = [args.only] if args.only is not None else range(args.n)
    t0 = time.monotonic()
    outcomes = []
    for i, k in enumerate(ks):
        case_dir = root / f"case_{k:05d}"
        if case_dir.exists():
            shutil.rmtree(case_dir)
        outcomes.append(run_case(make_case(args.seed, k, root), args.timeout, args.memory_mb, args.steps))
        if not args.quiet and (i % 50 == 49 or i + 1 == len(ks)):
            print(f"\r  {i + 1}/{len(ks)} cases, {time.monotonic() - t0:.0f} s", end="", file=sys.stderr, flush=True)
    if not args.quiet:
        print(file=sys.stderr)
    status = report(outcomes, time.monotonic() - t0, args)
    keep_all = args.keep or args.only is not None
    if not keep_all:
        failed = {o.case.folder for o in outcomes if o.verdict not in ("accepted", "refused") or o.max_rss_mb >= args.max_rss_mb}
        for o in outcomes:
            if o.case.folder not in failed:
                shutil.rmtree(o.case.folder, ignore_errors=True)
        if failed:
            print(f"  failed cases kept in {root}")
        else:
            shutil.rmtree(root, ignore_errors=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
