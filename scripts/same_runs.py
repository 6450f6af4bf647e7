"""Are two checkouts' runs the same, trajectory for trajectory? For changes meant to alter only speed.

    python scripts/same_runs.py --other DIR [--sets shipped,bench,dynamic,crossing] [--every N] [--workers 2]

Runs every world of the chosen sets in this tree and in ``DIR`` (a git worktree of
another commit: ``git worktree add ../base main``), each run in a process whose
``rna_bullet`` is that tree's (PYTHONPATH), and compares what the judge and the
user see: status, simulated time, decisions, the trajectory (every sample, to the
digit the result file keeps), the contacts, and the least clearance to 1 mm.

Sets: ``shipped`` (every shipped world, every planner, physics and grid mode),
``bench`` (worlds/bench/*.toml, rna and dstar-lite, physics), ``dynamic``
(worlds/bench/dynamic, rna, physics), ``crossing`` (worlds/bench/crossing, every
N-th, rna, physics). Prints each run that differs and the first difference; exit 1
when any does. The other tree's runs are kept in ``out/same_runs/<its commit>.json``
(a clean tree's commit says what it runs), so a second comparison runs this tree only.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent
WORLDS = HERE / "rna_bullet" / "worlds"

#: One run through the public API, printed as the fields compared (so an older tree runs it too).
CHILD = ("import json, sys, rna_bullet; r = rna_bullet.run(sys.argv[1], planner=sys.argv[2], mode=sys.argv[3]); "
         "print(json.dumps({'status': r.status, 'sim_time': r.sim_time, 'decisions': r.decisions, "
         "'trajectory': json.loads(r.to_json())['trajectory'], 'collisions': [c.get('body') for c in r.collisions], "
         "'min_clearance': round(r.min_clearance, 3), 'package': rna_bullet.__file__}))")


def jobs(sets: list[str], every: int, planners: list[str]) -> list[tuple[Path, str, str]]:
    out: list[tuple[Path, str, str]] = []
    if "shipped" in sets:
        out += [(w, p, m) for w in sorted(WORLDS.glob("*.toml")) for p in planners for m in ("physics", "grid")]
    if "bench" in sets:
        out += [(w, p, "physics") for w in sorted((WORLDS / "bench").glob("*.toml")) for p in ("rna", "dstar-lite")]
    if "dynamic" in sets:
        out += [(w, "rna", "physics") for w in sorted((WORLDS / "bench" / "dynamic").glob("*.toml"))]
    if "crossing" in sets:
        out += [(w, "rna", "physics") for w in sorted((WORLDS / "bench" / "crossing").glob("*.toml"))[::every]]
    return out


def one(tree: Path, world: Path, planner: str, mode: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    done = subprocess.run([sys.executable, "-c", CHILD, str(world), planner, mode], check=False, env=env, cwd=tree,
                          capture_output=True, text=True)
    if done.returncode != 0:
        return {"status": "crashed", "stderr": done.stderr.strip().splitlines()[-1:]}
    r = json.loads(done.stdout.strip().splitlines()[-1])
    if not Path(r.pop("package")).resolve().is_relative_to(tree.resolve()):
        raise SystemExit(f"the run meant for {tree} imported another rna_bullet")
    return r


def commit_of(tree: Path) -> str | None:
    """The tree's commit when it has no uncommitted changes (then its runs can be kept), else None."""
    def git(*a):
        return subprocess.run(["git", *a], check=False, cwd=tree, capture_output=True, text=True)
    head, dirty = git("rev-parse", "HEAD"), git("status", "--porcelain", "--untracked-files=no")
    return head.stdout.strip() if head.returncode == 0 and not dirty.stdout.strip() else None


def first_difference(a: dict, b: dict) -> str | None:
    for key in ("status", "sim_time", "decisions", "collisions", "min_clearance"):
        if a.get(key) != b.get(key):
            return f"{key}: {a.get(key)} vs {b.get(key)}"
    ta, tb = a.get("trajectory", []), b.get("trajectory", [])
    for k, (pa, pb) in enumerate(zip(ta, tb)):
        if pa != pb:
            return f"trajectory sample {k}: {pa} vs {pb}"
    if len(ta) != len(tb):
        return f"trajectory length {len(ta)} vs {len(tb)}"
    return None


def main(argv=None) -> int:
    from rna_bullet.planning import planner_names

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--other", type=Path, required=True, metavar="DIR", help="the other checkout's top folder")
    ap.add_argument("--sets", default="shipped,bench,dynamic,crossing")
    ap.add_argument("--every", type=int, default=10, help="crossing set: every N-th world (default 10)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    todo = jobs(args.sets.split(","), args.every, list(planner_names()))
    print(f"{len(todo)} runs in each of {HERE} and {args.other.resolve()}")

    commit = commit_of(args.other)
    cache_file = HERE / "out" / "same_runs" / f"{commit}.json"
    cache = json.loads(cache_file.read_text()) if commit and cache_file.exists() else {}

    def key(job) -> str:
        world, planner, mode = job
        return f"{world.relative_to(WORLDS)} {planner} {mode}"

    def pair(job):
        if key(job) not in cache:
            cache[key(job)] = one(args.other, *job)
        return job, one(HERE, *job), cache[key(job)]

    differ = 0
    with ThreadPoolExecutor(max_workers=args.workers) as pool:
        for job, mine, theirs in pool.map(pair, todo):
            diff = first_difference(mine, theirs)
            if diff is not None:
                differ += 1
                print(f"DIFFERS {key(job)}: {diff}", flush=True)
    if commit:
        cache_file.parent.mkdir(parents=True, exist_ok=True)
        tmp = cache_file.with_suffix(".tmp")
        tmp.write_text(json.dumps(cache))
        tmp.replace(cache_file)
    print(f"{len(todo) - differ} of {len(todo)} runs the same")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
