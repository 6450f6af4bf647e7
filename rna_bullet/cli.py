"""The command line: ``rna-bullet check | run | bench | import``.

Exit codes: 0 success (a run arrived), 1 a run that did not arrive, 2 bad input.
Errors are one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .world import WorldError, load_world, resolve_world_path


class UsageError(Exception):
    """Bad input found by the command line itself (exit 2)."""


def _world_summary(path: Path) -> str:
    w = load_world(path)
    nx, ny = w.grid.shape
    return (
        f"{path}: {w.name}: {w.size[0]:g} x {w.size[1]:g} m, {nx} x {ny} cells of {w.cell:g} m, "
        f"{len(w.boxes)} boxes, {len(w.cylinders)} cylinders, {len(w.movers)} movers"
    )


def cmd_check(args) -> int:
    status = 0
    for name in args.worlds:
        try:
            print(_world_summary(resolve_world_path(name)))
        except WorldError as exc:
            print(f"error: {exc}", file=sys.stderr)
            status = 2
    return status


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rna-bullet", description="The RNA navigator in PyBullet: check worlds, run, benchmark, import maps.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("check", help="validate world files and print a one-line summary of each")
    p.add_argument("worlds", nargs="+", metavar="WORLD", help="world files (.toml) or names of shipped worlds")
    p.set_defaults(func=cmd_check)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse has printed its usage message
        return 2 if exc.code else 0
    try:
        return args.func(args)
    except (WorldError, UsageError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
