"""Do runs reproduce their trajectories to the digit? Every shipped world, every planner, both modes.

    python scripts/check_reproduce.py --ref e0b8433                       # this tree against a commit, one command
    python scripts/check_reproduce.py --write out/reproduce/before.json   # or in two: on the old code
    python scripts/check_reproduce.py --against out/reproduce/before.json # ... then on the new code

``--ref REV`` checks the commit out into a temporary ``git worktree`` (removed
afterwards, also on an error or Ctrl-C), runs every case there first (this
script in a child process whose ``rna_bullet`` is the worktree's, through
PYTHONPATH), then here, and compares the two (as ``--against``); ``--ref-dir
DIR`` takes an existing checkout instead. The runs of the reference are kept
in ``--keep FILE`` when given.

Runs every shipped world (worlds/*.toml) with every planner of ``rna_bullet.PLANNERS``
at one fixed seed in grid mode and in physics mode, the latter once with the
world's sensor and once with range noise and dropout (``--noise``, default
0.02 m and 5 %), through the public API ``rna_bullet.run`` only, so the same
script runs on any checkout. For each run it keeps what the run did: the
trajectory (every sample, as JSON's exact float text), status, message, sim
time, decisions, path length, collisions, predictions, sub-goals, and the
grid world's steps / cells / min_mover_distance (top-level fields on old code,
``extras`` on new). Wall times and timings are left out (they are not behaviour).

``--against FILE`` compares field by field with exact equality and prints every
run that differs and how. Differences in the grid world's fields that issue 14
redefined (:data:`GRID_REDEFINED`) are listed apart as "redefined"; everything
else, above all every trajectory sample, must be identical. ``min_clearance`` of
grid runs is compared only with ``--grid-clearance``. Exit status 0 when nothing
else differs, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rna_bullet
from rna_bullet.world import load_world, shipped_worlds

SEED = 3
KEYS = ("status", "message", "sim_time", "decisions", "path_length", "collisions", "predicted_collisions",
        "subgoals", "predicted_points", "min_clearance", "robot_radius", "trajectory")
GRID_KEYS = ("steps", "cells", "min_mover_distance")


def behaviour(d: dict) -> dict:
    """The parts of a result dict that are behaviour (wherever the code version keeps them)."""
    out = {k: d.get(k) for k in KEYS}
    if d.get("mode") == "grid":
        extras = d.get("extras") or {}
        out |= {k: extras.get(k, d.get(k)) for k in GRID_KEYS}
    return out


def cases(noise: tuple[float, float]):
    for path in shipped_worlds():
        for planner in rna_bullet.PLANNERS:
            if planner not in ("rna", "rna-paper", "dstar-lite", "astar-oracle"):
                continue  # planners added later (e.g. dwa) have no "before"
            yield path, planner, "grid", None
            yield path, planner, "physics", None
            yield path, planner, "physics", noise


def run_case(path: Path, planner: str, mode: str, noise) -> tuple[str, dict]:
    config = None if noise is None else rna_bullet.RunConfig(range_sigma=noise[0], dropout=noise[1])
    result = rna_bullet.run(load_world(path), planner=planner, seed=SEED, mode=mode, config=config)
    label = f"{path.stem}/{planner}/{mode}" + ("" if noise is None else f"/noise{noise[0]:g},{noise[1]:g}")
    return label, behaviour(json.loads(result.to_json()))


#: Grid-world fields whose definition issue 14 made the same as in physics (one loop, one result builder):
#: path_length is the trajectory polyline's length (was the sum of the steps: equal to ~1e-14 m), sub-goals and
#: predicted collision points are recorded (were physics only), a timeout says why (was ""), and min_clearance
#: is the distance to the true shapes (was to the occupied cells' squares).
GRID_REDEFINED = ("path_length", "subgoals", "predicted_points", "message", "min_clearance")


def _expected(label: str, key: str, a, b) -> bool:
    if "/grid" not in label or key not in GRID_REDEFINED:
        return False
    if key == "path_length":
        return abs(a - b) <= 1e-9
    if key in ("subgoals", "predicted_points"):
        return a == []  # recorded now, were not before
    if key == "message":
        return a == "" and b.startswith("time limit")
    return True


def compare(old: dict, new: dict, grid_clearance: bool) -> tuple[list[str], list[str]]:
    """(unexpected differences, differences from the grid world's redefined fields)."""
    problems, expected = [], []
    for label in sorted(set(old) | set(new)):
        if label not in new or label not in old:
            problems.append(f"{label}: only in the {'old' if label in old else 'new'} runs")
            continue
        a, b = old[label], new[label]
        for key in sorted(set(a) | set(b)):
            if key == "min_clearance" and "/grid" in label and not grid_clearance:
                continue
            if a.get(key) == b.get(key):
                continue
            if key == "trajectory":
                ta, tb = a[key], b[key]
                first = next((k for k, (s, q) in enumerate(zip(ta, tb)) if s != q), min(len(ta), len(tb)))
                problems.append(f"{label}: trajectory differs from sample {first} of {len(ta)}/{len(tb)}"
                                + (f": {ta[first]} vs {tb[first]}" if first < min(len(ta), len(tb)) else ""))
                continue
            line = f"{label}: {key} {str(a.get(key))[:60]} -> {str(b.get(key))[:60]}"
            (expected if _expected(label, key, a.get(key), b.get(key)) else problems).append(line)
    return problems, expected


HERE = Path(__file__).resolve()


def reference_runs(tree: Path, out: Path, passed: list[str]) -> None:
    """Run this script on the checkout ``tree`` (its rna_bullet through PYTHONPATH) writing its runs to ``out``."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    probe = subprocess.run([sys.executable, "-c", "import rna_bullet; print(rna_bullet.__file__)"], env=env, cwd=tree,
                           capture_output=True, text=True, check=True).stdout.strip()
    if not Path(probe).resolve().is_relative_to(tree.resolve()):
        raise SystemExit(f"the reference's rna_bullet resolved to {probe}, not inside {tree}")
    print(f"reference: {tree} (rna_bullet from {probe})", flush=True)
    subprocess.run([sys.executable, str(HERE), "--write", str(out), *passed], env=env, cwd=tree, check=True)


def with_reference(args, passed: list[str]) -> int:
    """--ref / --ref-dir: the reference's runs first (in a temporary worktree for --ref), then this tree's, compared."""
    tmp = Path(tempfile.mkdtemp(prefix="check_reproduce_"))
    tree = args.ref_dir
    added = False
    try:
        if tree is None:
            tree = tmp / "ref"
            subprocess.run(["git", "-C", str(HERE.parent), "worktree", "add", "--detach", str(tree), args.ref], check=True)
            added = True
        before = (args.keep or tmp / "ref.json").resolve()  # the child runs in the reference's folder
        reference_runs(tree, before, passed)
        print(f"this tree: {HERE.parent.parent}", flush=True)
        return main([*passed, "--against", str(before)])
    finally:
        if added:
            subprocess.run(["git", "-C", str(HERE.parent), "worktree", "remove", "--force", str(tree)], check=False)
        shutil.rmtree(tmp, ignore_errors=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", type=Path, help="write the runs' behaviour to this JSON file")
    ap.add_argument("--against", type=Path, help="compare with the runs of this JSON file (exact equality)")
    ap.add_argument("--ref", metavar="REV", help="compare with this commit's runs (in a temporary git worktree)")
    ap.add_argument("--ref-dir", type=Path, metavar="DIR", help="compare with the runs of the checkout in DIR")
    ap.add_argument("--keep", type=Path, metavar="FILE", help="with --ref/--ref-dir: keep the reference's runs in this file")
    ap.add_argument("--noise", default="0.02,0.05", help="SIGMA,DROPOUT of the noisy physics runs")
    ap.add_argument("--grid-clearance", action="store_true", help="also compare min_clearance of grid runs")
    ap.add_argument("--only", default="", help="run only the labels containing this text")
    args = ap.parse_args(argv)
    if args.ref is not None or args.ref_dir is not None:
        if args.ref is not None and args.ref_dir is not None or args.against or args.write:
            ap.error("--ref and --ref-dir exclude each other and --write/--against")
        passed = [f"--noise={args.noise}", f"--only={args.only}"] + (["--grid-clearance"] if args.grid_clearance else [])
        return with_reference(args, passed)
    noise = tuple(float(x) for x in args.noise.split(","))
    runs, t0 = {}, time.perf_counter()
    for path, planner, mode, nz in cases(noise):
        label = f"{path.stem}/{planner}/{mode}" + ("" if nz is None else f"/noise{nz[0]:g},{nz[1]:g}")
        if args.only and args.only not in label:
            continue
        label, runs[label] = run_case(path, planner, mode, nz)
        r = runs[label]
        print(f"{label:<48} {r['status']:<12} {r['sim_time']:>8.3f} s  {len(r['trajectory']):>5} samples", flush=True)
    print(f"{len(runs)} runs in {time.perf_counter() - t0:.0f} s wall (git HEAD {os.popen('git rev-parse --short HEAD').read().strip()})")
    if args.write:
        args.write.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.write.with_suffix(".tmp")
        tmp.write_text(json.dumps(runs))
        tmp.replace(args.write)
        print(f"wrote {args.write}")
    if args.against:
        old = json.loads(args.against.read_text())
        if args.only:
            old = {k: v for k, v in old.items() if args.only in k}
        problems, expected = compare(old, runs, args.grid_clearance)
        for p in expected:
            print("redefined", p)
        for p in problems:
            print("DIFFERS", p)
        samples = sum(len(r["trajectory"]) for r in runs.values())
        same = sum(r["trajectory"] == old[k]["trajectory"] for k, r in runs.items() if k in old)
        print(f"compared {len(runs)} runs with {args.against}: {same} of {len(runs)} trajectories identical "
              f"({samples} samples, exact float equality); {len(expected)} differences in the grid world's redefined "
              f"fields ({', '.join(GRID_REDEFINED)}); {len(problems)} other differences")
        return 1 if problems else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
