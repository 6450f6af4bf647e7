"""The command line: ``rna-bullet list | check | run | bench | import`` (docs/cli.md).

Exit codes: 0 success (a run arrived), 1 a run that did not arrive, 2 bad input,
130 interrupted (Ctrl-C), 143 terminated (SIGTERM, handled as Ctrl-C is).
Errors are one line on stderr, never a traceback. Every output is checked
before any work starts: its folder is created and proven writable
(:func:`rna_bullet.io.prepare_output`).
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import sys
import threading
import warnings
from pathlib import Path

from .io import own_temporaries_removed, prepare_output, write_problem
from .text import counted, printable
from .world import WorldError, load_world, resolve_world_path


class UsageError(Exception):
    """Bad input found by the command line itself (exit 2)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM: raised in the main thread so that it unwinds exactly as Ctrl-C does (exit 143)."""


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors as one line (``error: ...``) instead of the usage text and a second line."""

    def error(self, message):
        self.exit(2, f"error: {self.prog}: {printable(message, 300)} (see {self.prog} --help)\n")


def _world_summary(path: Path, w) -> str:
    nx, ny = w.grid.shape
    return (
        f"{printable(str(path), 200)}: {printable(w.name)}: {w.size[0]:g} x {w.size[1]:g} m, {nx} x {ny} cells of {w.cell:g} m, "
        f"{counted(len(w.boxes), 'box', 'boxes')}, {counted(len(w.cylinders), 'cylinder')}, {counted(len(w.movers), 'mover')}"
    )


def _warn(message: str) -> None:
    """A warning: one line on stderr; the command goes on (and its exit code is not changed)."""
    print(f"warning: {printable(message, 500)}", file=sys.stderr)


def cmd_check(args) -> int:
    from .world import mover_obstacle_crossings

    status = 0
    for name in args.worlds:
        path = resolve_world_path(name)
        try:
            world = load_world(path)
        except WorldError as exc:
            print(f"error: {exc}", file=sys.stderr)
            status = 2
            continue
        print(_world_summary(path, world))
        for m, k, hit in mover_obstacle_crossings(world):
            mover = world.movers[m]
            end = 0 if k + 1 == len(mover.path) else k + 1  # a loop's closing segment
            names = ", ".join(hit[:3]) + (f" and {len(hit) - 3} more" if len(hit) > 3 else "")
            _warn(f"{printable(str(path), 200)}: mover[{m}].path: the way from path[{k}] to path[{end}] runs through {names} "
                  f"(a scripted mover passes through static obstacles; the world is used as it is)")
    return status


def cmd_list(args) -> int:
    """The shipped worlds (usable by name anywhere), with their sizes, tags and descriptions."""
    from .world import SHIPPED_WORLDS, shipped_worlds

    worlds = [load_world(p) for p in shipped_worlds()]
    width = max(len(w.name) for w in worlds)
    print(f"shipped worlds ({printable(str(SHIPPED_WORLDS), 200)}); give one by name, as in: rna-bullet run {worlds[0].name}")
    for w in worlds:
        tags = f" [{', '.join(w.tags)}]" if w.tags else ""
        movers = f", {counted(len(w.movers), 'mover')}" if w.movers else ""
        print(f"  {w.name:<{width}}  {w.size[0]:g} x {w.size[1]:g} m{movers}{tags}: {printable(w.description.strip(), 300)}")
    suite = sorted((SHIPPED_WORLDS / "bench").glob("*.toml"))
    if suite:
        print(f"and the benchmark suite, by the name bench: {len(suite)} worlds in {printable(str(SHIPPED_WORLDS / 'bench'), 200)} "
              f"(rna-bullet bench bench --mode grid runs them all)")
    return 0


def _out_path(value: str | None, suffix: str | tuple[str, ...], option: str) -> Path | None:
    if value is None:
        return None
    path = Path(value)
    suffixes = (suffix,) if isinstance(suffix, str) else suffix
    if path.suffix.lower() not in suffixes:
        raise UsageError(f"{option} {value}: the file must end in {' or '.join(suffixes)}")
    if os.path.isdir(path):
        raise UsageError(f"{option} {value}: is a directory")
    return path


def _prepare(path: Path | None, option: str) -> None:
    """The output's folder created and proven writable now, before any work (exit 2 otherwise)."""
    if path is None:
        return
    try:
        prepare_output(path)
    except OSError as exc:
        raise UsageError(f"{option} {printable(str(path), 160)}: {write_problem(exc, path.parent)}") from None


def _seed(text: str) -> int:
    """--seed: a whole number ≥ 0 (numpy's generators take no negative seeds)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def _import_pybullet_quietly() -> None:
    """PyBullet writes its build time to stderr when first imported; rna_bullet.sim imports it with stderr muted."""
    from . import sim  # noqa: F401


def parse_noise(text: str | None) -> tuple[float, float] | None:
    """``--noise SIGMA[,DROPOUT]`` or ``--noise off`` as (range σ in metres, dropout fraction); None when not given."""
    if text is None:
        return None
    if text.strip().lower() == "off":
        return 0.0, 0.0
    parts = text.split(",")
    try:
        if len(parts) > 2:
            raise ValueError
        values = [float(x) for x in parts]
    except ValueError:
        raise UsageError(f"--noise {text}: give SIGMA[,DROPOUT] in metres and as a fraction (e.g. 0.02,0.05), or off") from None
    sigma, dropout = values[0], values[1] if len(values) == 2 else 0.0
    from .episode import RunConfig

    try:
        RunConfig(range_sigma=sigma, dropout=dropout)  # the [sensor] table's own checks
    except ValueError as exc:
        raise UsageError(f"--noise {text}: {exc}") from None
    return sigma, dropout


RECORD_OPTIONS = (("--fps", "fps"), ("--width", "width"), ("--height", "height"), ("--view", "view"), ("--text-size", "text_size"))


def _needs(args, options, output: str, what: str) -> None:
    """Options that only shape an output are refused without it: they would silently do nothing."""
    idle = [flag for flag, key in options if getattr(args, key) is not None]
    if idle:
        raise UsageError(f"{', '.join(idle)}: no effect without {output} ({'they shape' if len(idle) > 1 else 'it shapes'} {what})")


def cmd_run(args) -> int:
    from .planning import planner_names, planner_spec, unknown_planner

    if args.mode == "physics":
        _import_pybullet_quietly()
    from .episode import RunConfig

    if args.planner not in planner_names():
        raise UsageError(f"--planner {args.planner}: {unknown_planner(args.planner)}")
    if args.mode not in planner_spec(args.planner).modes:
        raise UsageError(f"--planner {args.planner}: drives the wheels itself, so it needs --mode physics")
    noise = parse_noise(args.noise)
    config = RunConfig() if noise is None else RunConfig(range_sigma=noise[0], dropout=noise[1])
    out = _out_path(args.out, ".json", "--out")
    record = _out_path(args.record, ".mp4", "--record")
    plot = _out_path(args.plot, (".png", ".svg", ".pdf"), "--plot")
    rerun = _out_path(args.rerun, ".rrd", "--rerun")
    if rerun is not None:
        _require_rerun()
    if args.mode == "grid" and noise is not None:
        raise UsageError("--noise needs --mode physics (the grid world has no lidar)")
    if record is None:
        _needs(args, RECORD_OPTIONS, "--record", "the recording")
    if plot is None:
        _needs(args, (("--plot-width", "plot_width"),), "--plot", "the picture")
    video = plot_config = None
    if record is not None:
        from .record.video import VideoConfig

        try:
            video = VideoConfig(**{key: getattr(args, key) for _, key in RECORD_OPTIONS if getattr(args, key) is not None})
        except ValueError as exc:
            raise UsageError(f"--record: {exc}") from None
    if plot is not None:
        from .record.plot import PlotConfig

        try:
            plot_config = PlotConfig() if args.plot_width is None else PlotConfig(width=args.plot_width)
        except ValueError as exc:
            raise UsageError(f"--plot-width: {exc}") from None
    world = load_world(resolve_world_path(args.world))
    for path, option in ((out, "--out"), (record, "--record"), (plot, "--plot"), (rerun, "--rerun")):
        _prepare(path, option)
    with own_temporaries_removed(p.parent for p in (out, record, plot, rerun) if p is not None):
        return _run(args, world, config, out, record, video, plot, plot_config, rerun)


def _require_rerun() -> None:
    """--rerun needs the [viz] extra: without rerun-sdk, one line naming the install command, before anything runs."""
    try:
        from .record import rerun  # noqa: F401
    except ModuleNotFoundError as exc:
        if not (exc.name or "").startswith(("rerun", "pyarrow")):
            raise
        raise UsageError("--rerun needs rerun-sdk: pip install 'rna_bullet[viz]'") from None


def _run(args, world, config, out, record, video, plot, plot_config, rerun=None) -> int:
    """The run itself, once every input is checked and every output folder proven writable."""
    from .episode import run

    observers = []
    if record is not None:
        from .record.video import VideoRecorder

        observers.append(VideoRecorder(record, world, video))
    if rerun is not None:
        from .record.rerun import RerunRecorder

        observers.append(RerunRecorder(rerun, world))
    if args.verbose:
        from .record.decisions import DecisionLog

        observers.append(DecisionLog(world))
    elif not args.quiet and sys.stderr.isatty():  # a terminal: a progress line while it simulates
        from .record.progress import ProgressLine

        note = " (recording: 10-25x slower than a plain run)" if record is not None else ""
        observers.append(ProgressLine(sys.stderr, config.time_limit_for(world), printable(world.name), note=note))
    result = run(world, planner=args.planner, seed=args.seed, mode=args.mode, config=config, observers=observers)
    if out is not None:
        result.save(out)
    if plot is not None:
        from .record.plot import plot_run

        plot_run(world, result, plot, plot_config)
    if not args.quiet:
        print(result.summary_line())
    return 0 if result.status == "arrived" else 1


def cmd_import(args) -> int:
    """Import a ROS map.yaml, a MovingAI .map (+ .scen) or a BARN grid_N.npy into a world file (importers/)."""
    from .importers import MapWarning, import_map
    from .importers.boxes import parse_point
    from .world import save_world

    try:
        start = None if args.start is None else parse_point(args.start, "--start")
        goal = None if args.goal is None else parse_point(args.goal, "--goal")
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    out = _out_path(args.out, ".toml", "-o") or Path(Path(args.source).stem + ".toml")
    _prepare(out, "-o")
    with own_temporaries_removed([out.parent]), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MapWarning)
        try:
            imported = import_map(
                args.source, cell=args.cell, start=start, goal=goal, scen=args.scen, problem=args.problem,
                unknown=args.unknown, margin=args.margin, resolution=args.resolution, name=args.name,
                robot=args.robot, speed=args.speed, reference=args.path,
            )
            save_world(imported.world, out)
        finally:  # what the map's reader warned about, before the error if there is one
            for w in caught:
                if issubclass(w.category, MapWarning):
                    _warn(str(w.message))
    if not args.quiet:
        print(f"{printable(str(out), 200)}: {printable(imported.summary(), 400)}")
    return 0


def cmd_bench(args) -> int:
    """Run every (world, planner, seed) as a job (bench.py); exit 0 when no run ended in "error"."""
    from .bench import BenchError, bench_command, report_line

    try:
        report = bench_command(
            args.worlds, planners=args.planners, seeds=args.seeds, mode=args.mode, out=args.out, workers=args.workers,
            scheduler=args.scheduler, progress=not args.quiet, retry_errors=args.retry_errors, noise=parse_noise(args.noise),
            protocol=args.protocol,
        )
    except BenchError as exc:
        raise UsageError(str(exc)) from None
    if not args.quiet:
        print(report_line(report))
    return 1 if report.errors or any(r.status == "error" for r in report.results) else 0


SEED_HELP = ("the seed drives the lidar's range noise and dropout, and nothing else (worlds, movers and physics are "
             "deterministic): with a noise-free sensor every seed gives the same run")
NOISE_HELP = ("lidar range noise SIGMA (metres, Gaussian) and the fraction DROPOUT of rays that return nothing (default 0), "
              "e.g. 0.02,0.05, instead of the world's [sensor] range_sigma and dropout; 'off' for an exact sensor")

DOCS = ("The reference is in the repository's docs/: cli.md (the command line), world-format.md (world files),\n"
        "results.md (run results and a bench's files), algorithm.md (RNA and where the code goes beyond the paper).")


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = _Parser(prog="rna-bullet", description="The RNA navigator in PyBullet: list and check worlds, run, benchmark, import maps.",
                     epilog=DOCS, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"rna-bullet {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("list", epilog="docs/cli.md, section 'rna-bullet list', describes every option.", help="list the shipped worlds (usable by name anywhere) with their descriptions and tags")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("check", epilog="docs/cli.md, section 'rna-bullet check', describes every option.", help="validate world files and print a one-line summary of each (warnings on stderr, exit 0)")
    p.add_argument("worlds", nargs="+", metavar="WORLD", help="world files (.toml) or names of shipped worlds")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("run", epilog="docs/cli.md, section 'rna-bullet run', describes every option.", help="navigate one world and print a one-line summary (exit 0 on arrival, 1 otherwise)")
    p.add_argument("world", metavar="WORLD", help="a world file (.toml) or the name of a shipped world")
    p.add_argument("--planner", default="rna", help="rna (default), rna-paper, dstar-lite, astar-oracle or dwa (physics only)")
    p.add_argument("--seed", type=_seed, default=0, help=SEED_HELP + "; >= 0, default 0")
    p.add_argument("--mode", choices=("physics", "grid"), default="physics", help="PyBullet physics (default) or the paper's grid world")
    p.add_argument("--noise", metavar="SIGMA[,DROPOUT]", help=NOISE_HELP)
    p.add_argument("--out", metavar="FILE.json", help="write the run result (docs/results.md) here")
    p.add_argument("--record", metavar="FILE.mp4", help="write an MP4 recording of the run")
    p.add_argument("--plot", metavar="FILE.png", help="write a picture of the whole run: .png, or vector .svg / .pdf")
    p.add_argument("--rerun", metavar="FILE.rrd", help="write a Rerun recording to scrub through (rerun FILE.rrd opens it); "
                                                      "needs the [viz] extra")
    p.add_argument("--fps", type=float, help="with --record: frames per simulated second (default 10)")
    p.add_argument("--width", type=int, help="with --record: width of each panel in pixels, even (default 640; the frame is twice as wide)")
    p.add_argument("--height", type=int, help="with --record: height of the recording in pixels, even (default 480)")
    p.add_argument("--text-size", type=int, help="with --record: caption and legend text in pixels (default 15 at --height 480, less below)")
    p.add_argument("--view", choices=("auto", "world", "follow"),
                   help="with --record: the 3-D camera: the whole field, following the robot, or auto (default): the whole field when it fits")
    p.add_argument("--plot-width", type=int, help="with --plot: width of the picture in pixels (default 1000; height follows the field)")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="log every decision on stderr, one line each: t, cell, status, next cell, sub-goal, predicted collisions")
    p.add_argument("--quiet", action="store_true", help="print nothing")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("bench", epilog="docs/cli.md, section 'rna-bullet bench', describes every option.", help="run planners x worlds x seeds as parallel jobs; write JSONs, results.csv, summary.md, summary.png")
    p.add_argument("worlds", nargs="+", metavar="WORLD_OR_DIR", help="world files, folders of them (*.toml) or names of shipped worlds")
    p.add_argument("--planners", default="rna,rna-paper,dstar-lite,astar-oracle", help="comma-separated planners (default: rna,rna-paper,dstar-lite,astar-oracle; dwa, physics only, when named)")
    p.add_argument("--seeds", type=int, default=1, help="seeds 0..N-1 per world and planner (default 1). " + SEED_HELP
                   + "; a world whose runs would be identical runs once, and the bench says so")
    p.add_argument("--mode", choices=("physics", "grid"), default="physics", help="PyBullet physics (default) or the paper's grid world")
    p.add_argument("--noise", metavar="SIGMA[,DROPOUT]", help=NOISE_HELP)
    p.add_argument("--protocol", choices=("standard", "barn"), default="standard",
                   help="standard (default): arrival at the goal cell within the world's time limit; barn: the BARN challenge's "
                        "rules (within 1 m of the goal, 100 s, any contact fails) and its score, for imported BARN worlds")
    p.add_argument("--out", default="out/bench", metavar="DIR", help="output folder (default out/bench); runs already in it are skipped")
    p.add_argument("--workers", type=int, help="local worker processes (default: the number of CPUs; 0: run in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster (tcp://host:8786); needs the 'distributed' package")
    p.add_argument("--retry-errors", action="store_true", help="run again the jobs whose saved result is an error")
    p.add_argument("--quiet", action="store_true", help="no progress line, no summary line")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("import", epilog="docs/cli.md, section 'rna-bullet import', describes every option.", help="import a ROS map.yaml, a MovingAI .map (+ .scen) or a BARN grid_N.npy into a world file")
    p.add_argument("source", metavar="SOURCE", help="map.yaml (ROS map_server), NAME.map (MovingAI) or grid_N.npy (BARN)")
    p.add_argument("--cell", type=float, metavar="METRES", help="resample to this coarser cell (default: the map's own: ROS resolution, BARN 0.15 m, MovingAI --resolution)")
    p.add_argument("--start", metavar="X,Y", help="start in the source's frame: ROS map-frame metres, BARN metres, MovingAI map cell (column, row from the top)")
    p.add_argument("--goal", metavar="X,Y", help="goal, in the same frame as --start (BARN default: the challenge's start and goal)")
    p.add_argument("--scen", metavar="FILE", help="MovingAI scenario file: take start and goal from problem --problem")
    p.add_argument("--problem", type=int, metavar="K", help="problem number in --scen, 0-based in file order (default 0)")
    p.add_argument("--unknown", choices=("free", "occupied"), default="occupied", help="ROS maps: what unknown pixels become (default occupied)")
    p.add_argument("--margin", type=float, metavar="METRES", help="the world's [robot] safety_margin for obstacle inflation (default 0.05)")
    p.add_argument("--resolution", type=float, metavar="METRES", help="MovingAI: metres per map cell (default 1.0)")
    p.add_argument("--name", help="the world's name (default: from the file name)")
    p.add_argument("--robot", metavar="MODEL", help="the world's [robot] model: disc (default), jackal, or a URDF file")
    p.add_argument("--speed", type=float, metavar="M/S", help="the world's [robot] speed, at most the model's maximum (default 0.5)")
    p.add_argument("--path", metavar="FILE", help="BARN: the reference path path_N.npy for the challenge's metric "
                                                   "(default: ../path_files/path_N.npy beside the grid, if there)")
    p.add_argument("-o", "--out", metavar="WORLD.toml", help="the world file to write, atomically (default: SOURCE's stem + .toml here)")
    p.add_argument("--quiet", action="store_true", help="print nothing")
    # let "--start -2.5,-1" through: argparse takes only plain negative numbers for values, not pairs
    p._negative_number_matcher = re.compile(r"^-\d[\d.eE+-]*(,[-+]?[\d.eE+-]+)?$")
    p.set_defaults(func=cmd_import)
    return parser


def _on_sigterm(signum, frame):
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # once: the cleanup that follows is not cut short
    raise Terminated()


def main(argv: list[str] | None = None) -> int:
    for stream in (sys.stdout, sys.stderr):  # a name the terminal cannot show is escaped, not a crash
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse has printed its one-line error (or the help)
        return 2 if exc.code else 0
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if in_main_thread else None
    try:
        return args.func(args)
    except (WorldError, UsageError) as exc:
        print(f"error: {printable(str(exc), 500)}", file=sys.stderr)
        return 2
    except Terminated:
        print("terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
