"""The benchmark: every (world, planner, seed) as an independent job, on one machine or on a Dask cluster.

    rna-bullet bench rna_bullet/worlds/bench --planners rna,dstar-lite --seeds 2 --out out/bench

Jobs go through a ``concurrent.futures``-style executor: a local
``ProcessPoolExecutor`` by default, or a Dask ``distributed.Client`` (its
futures have the same interface: ``submit``, ``wait``). A job carries the world
file's text, so a remote worker needs no shared folder; the main process writes
every result, atomically, as ``runs/<world>__<planner>__<mode>__s<seed>.json``
(docs/results.md). At the end (and on Ctrl-C) ``results.csv``, ``summary.md`` and
``summary.png`` are written from the JSON files present.

Robustness: a job that raises, or whose worker process dies (BrokenProcessPool,
a killed Dask worker), is recorded as status ``error`` with its message, and the
other jobs go on: after a pool breaks, the jobs that were in flight are run again
one at a time in a fresh process, so only the job that crashes is marked. A
re-run skips jobs whose JSON exists (resume).

The reference length of a world is the A* optimum (planning/astar.py) on its
true static grid with the same robot inflation as every planner; the
BARN-style score of a run is ``1[arrived] · T_opt / clip(T, 2·T_opt, 8·T_opt)``
with ``T_opt = L_opt / V_R`` and ``T`` its simulated time (so at most 0.5).
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import io
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
import tomllib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .io import atomic_write_text, own_temporaries_removed, prepare_output, write_problem
from .planning import PLANNERS
from .record.summary import write_summary_png
from .result import STATUSES, RunResult
from .world import World, load_world, resolve_world_path, static_occupancy, unknown_world_problem, world_from_dict

MODES = ("physics", "grid")
CSV_COLUMNS = (
    "world", "category", "planner", "seed", "mode", "status", "sim_time", "path_length", "optimal_length", "length_ratio",
    "time_ratio", "min_clearance", "planning_ms_p50", "planning_ms_p95", "predicted_collisions", "wall_time", "score", "message",
)


class BenchError(ValueError):
    """Bad benchmark input (no worlds, unknown planner, bad option); the message is one line."""


# --------------------------------------------------------------------------- jobs


@dataclass(frozen=True)
class Job:
    """One run: a world (its file's text travels with the job), a planner, a seed and a mode."""

    world: str  # the world's name
    world_file: str  # where it was read, for the result
    world_text: str  # the TOML text, so a worker on another machine needs no file
    planner: str
    seed: int
    mode: str

    @property
    def key(self) -> str:
        return f"{self.world}__{self.planner}__{self.mode}__s{self.seed}"

    def load(self) -> World:
        return world_from_dict(tomllib.loads(self.world_text), file=self.world_file, default_name=Path(self.world_file).stem)


def error_result(job: Job, message: str, world: World | None = None, wall_time: float = 0.0) -> RunResult:
    """A run result of status "error" for a job that produced none (it raised, or its process died)."""
    from .result import error_result as make_error

    if world is None:
        try:
            world = job.load()
        except Exception:  # noqa: BLE001 - the message already says what went wrong
            world = None
    return make_error(world, job.planner, job.seed, job.mode, message, wall_time, world_name=job.world, world_file=job.world_file)


def run_job(job: Job) -> dict:
    """Run one job and return its result as a dict (what travels back from a worker). Never raises."""
    from .runner import run

    t0 = time.perf_counter()
    world = None
    try:
        world = job.load()
        result = run(world, planner=job.planner, seed=job.seed, mode=job.mode)
        if result.world_file != job.world_file:
            result = _replace(result, world_file=job.world_file)
    except Exception as exc:  # noqa: BLE001 - a failed job is a result
        result = error_result(job, f"{type(exc).__name__}: {exc}", world, time.perf_counter() - t0)
    return result.to_dict()


def _replace(result: RunResult, **changes) -> RunResult:
    import dataclasses

    return dataclasses.replace(result, **changes)


# --------------------------------------------------------------------------- input


def find_worlds(items: Iterable[str | Path]) -> list[Path]:
    """World files from files, folders (their *.toml, sorted) and names of shipped worlds; BenchError if none."""
    paths: list[Path] = []
    for item in items:
        p = resolve_world_path(item)  # a path, or a shipped world's (or the shipped suite's, "bench") name
        if os.path.isdir(p):  # (False, not an OSError, for a name too long)
            found = sorted(p.glob("*.toml"))
            if not found:
                raise BenchError(f"{p}: no world files (*.toml) in this folder")
            paths += found
        else:
            if not os.path.exists(p):
                raise BenchError(f"{item}: {unknown_world_problem(item, 'no such world file or folder')}")
            paths.append(p)
    if not paths:
        raise BenchError("no worlds given")
    return list(dict.fromkeys(paths))


def parse_planners(text: str | Sequence[str]) -> list[str]:
    names = [s.strip() for s in (text.split(",") if isinstance(text, str) else text)]
    names = [n for n in names if n]
    if not names:
        raise BenchError("--planners: no planner given")
    for n in names:
        if n not in PLANNERS:
            raise BenchError(f"--planners: unknown planner {n!r} (known: {', '.join(PLANNERS)})")
    return list(dict.fromkeys(names))


def make_jobs(world_paths: Sequence[Path], planners: Sequence[str], seeds: int | Sequence[int], mode: str) -> tuple[list[Job], dict[str, World]]:
    """All (world, planner, seed) jobs, every world loaded and validated first (WorldError on a bad file)."""
    if mode not in MODES:
        raise BenchError(f"--mode {mode}: unknown mode (known: {', '.join(MODES)})")
    seed_list = list(range(seeds)) if isinstance(seeds, int) else list(seeds)
    if not seed_list:
        raise BenchError("--seeds must be at least 1")
    worlds: dict[str, World] = {}
    files: dict[str, str] = {}
    texts: dict[str, str] = {}
    for path in world_paths:
        world = load_world(path)
        if world.name in worlds:
            raise BenchError(f"{path}: world name {world.name!r} is also the name of {files[world.name]}; names must be unique")
        worlds[world.name], files[world.name], texts[world.name] = world, str(path), path.read_text(encoding="utf-8")
    jobs = [Job(name, files[name], texts[name], planner, seed, mode) for name in worlds for planner in planners for seed in seed_list]
    return jobs, worlds


# --------------------------------------------------------------------------- the reference length


def oracle_length(world: World, robot_radius: float | None = None) -> float:
    """Shortest start→goal length in metres on the true static grid, inflated as the planners inflate it
    (A* of planning/astar.py, no corner cutting); inf when the goal cannot be reached."""
    from .grid import inflation_offsets
    from .planning.astar import astar
    from .planning.dstar_lite import FlatGrid, planning_grid

    if robot_radius is None:
        from .robot_model import RobotGeometry

        robot_radius = RobotGeometry.from_urdf().footprint_radius
    offsets = inflation_offsets(robot_radius, world.robot.safety_margin, world.cell)
    blocked = planning_grid(static_occupancy(world), world.start_cell, world.goal_cell, offsets)
    grid = FlatGrid(blocked.shape, world.robot.neighbourhood)
    grid.set_blocked(blocked)
    return astar(grid, world.start_cell, world.goal_cell).length * world.cell


def barn_score(status: str, sim_time: float, optimal_length: float, speed: float) -> float:
    """1[arrived] · T_opt / clip(T, 2·T_opt, 8·T_opt), T_opt = optimal_length / speed."""
    if status != "arrived" or not math.isfinite(optimal_length) or optimal_length <= 0:
        return 0.0
    t_opt = optimal_length / speed
    return t_opt / min(max(sim_time, 2 * t_opt), 8 * t_opt)


# --------------------------------------------------------------------------- executors


class _Executor:
    """What the bench needs of an executor: submit one job, wait for the first of some futures to finish."""

    in_flight = 1

    def submit(self, fn: Callable, job: Job):
        raise NotImplementedError

    def wait_first(self, futures) -> set:
        return cf.wait(futures, return_when=cf.FIRST_COMPLETED).done

    def broken(self, exc: BaseException) -> bool:
        return False

    def restart(self) -> None:
        pass

    def close(self, cancel: bool = False) -> None:
        pass


class InlineExecutor(_Executor):
    """Runs each job in this process when submitted (``--workers 0``): for debugging and tests."""

    def submit(self, fn, job):
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(job))
        except Exception as exc:  # noqa: BLE001
            fut.set_exception(exc)
        return fut


def _worker_init(parent: int) -> None:
    """Each local worker: Ctrl-C is the main process's to handle, and the worker dies with the main process."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, args=(parent,), name="exit-with-parent", daemon=True).start()


def _exit_with_parent(parent: int, every: float = 0.5) -> None:
    """Parent-death check: when the main process is gone (even by SIGKILL) this worker is re-parented; then exit."""
    while os.getppid() == parent:
        time.sleep(every)
    os._exit(1)


class PoolExecutor(_Executor):
    """A local ProcessPoolExecutor (spawned workers: no inherited PyBullet or thread state)."""

    def __init__(self, workers: int):
        self.workers = workers
        self.in_flight = workers
        self._pool = self._new(workers)

    @staticmethod
    def _new(workers: int) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                      initializer=_worker_init, initargs=(os.getpid(),))

    def submit(self, fn, job):
        return self._pool.submit(fn, job)

    def broken(self, exc):
        return isinstance(exc, cf.process.BrokenProcessPool)

    def restart(self):
        self.close()
        self._pool = self._new(self.workers)

    def isolated(self, fn, job):
        """Run one job alone in a fresh one-process pool; returns its dict or raises what it raised."""
        pool = self._new(1)
        try:
            return pool.submit(fn, job).result()
        finally:
            _shutdown(pool, cancel=True)

    def close(self, cancel=False):
        _shutdown(self._pool, cancel)


def _shutdown(pool: cf.ProcessPoolExecutor, cancel: bool) -> None:
    if cancel:
        for proc in list(getattr(pool, "_processes", {}).values()):  # our own workers: stop what they run
            proc.terminate()
    pool.shutdown(wait=True, cancel_futures=cancel)


class DaskExecutor(_Executor):
    """A Dask distributed cluster (``distributed.Client``); ``distributed`` is imported only here."""

    def __init__(self, address_or_client):
        try:
            import distributed
        except ImportError:
            raise BenchError("--scheduler needs the 'distributed' package: pip install 'rna_bullet[cluster]'") from None
        self._distributed = distributed
        if isinstance(address_or_client, distributed.Client):
            self.client, self._own = address_or_client, False
        else:
            try:
                self.client = distributed.Client(address_or_client, timeout=10)
            except (OSError, TimeoutError, ValueError) as exc:
                raise BenchError(f"--scheduler {address_or_client}: cannot connect ({type(exc).__name__}: {exc})") from None
            self._own = True
        threads = sum(self.client.nthreads().values()) or 1
        self.in_flight = 2 * threads

    def submit(self, fn, job):
        return self.client.submit(fn, job, key=f"rna-bench-{job.key}-{os.getpid()}-{time.monotonic_ns()}", pure=False)

    def wait_first(self, futures):
        return set(self._distributed.wait(list(futures), return_when="FIRST_COMPLETED").done)

    def close(self, cancel=False):
        if self._own:
            self.client.close()


# --------------------------------------------------------------------------- progress


class Progress:
    """Progress on stderr: done/total, skipped, errors, elapsed, estimate of what is left.

    On a terminal one line is redrawn with \\r; otherwise (a file, a pipe, CI's log) each finished
    run is a plain line of its own, so a log holds no carriage returns.
    """

    def __init__(self, total: int, skipped: int, stream=None, enabled: bool = True):
        self.total, self.skipped, self.done, self.errors = total, skipped, 0, 0
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.monotonic()
        self.last = ""

    def update(self, status: str | None = None, label: str = "") -> None:
        if status is not None:
            self.done += 1
            self.errors += status == "error"
        if not self.enabled or (status is None and not self.tty):
            return
        n = self.total - self.skipped
        frac = self.done / n if n else 1.0
        width = 30
        filled = round(frac * width)
        bar = "#" * filled + "." * (width - filled)
        el = time.monotonic() - self.t0
        eta = f", ~{_hms(el / self.done * (n - self.done))} left" if self.done else ""
        line = f"{f'[{bar}] ' if self.tty else ''}{self.done}/{n} runs{f' ({self.skipped} done before)' if self.skipped else ''}" \
               f"{f', {self.errors} errors' if self.errors else ''}, {_hms(el)}{eta}"
        if label:
            line += f"  {label}"
        line = line[:150]
        if self.tty:
            self.stream.write("\r" + line + " " * max(0, len(self.last) - len(line)))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
        self.last = line

    def finish(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _hms(seconds: float) -> str:
    s = int(seconds)
    return f"{s // 3600}h{s // 60 % 60:02d}m{s % 60:02d}s" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


# --------------------------------------------------------------------------- the bench


@dataclass
class BenchReport:
    """What a bench did: how many runs it executed and skipped, and where it wrote."""

    out: Path
    executed: int = 0
    skipped: int = 0
    errors: int = 0
    wall_time: float = 0.0
    interrupted: bool = False
    results: list[RunResult] = field(default_factory=list)

    @property
    def csv(self) -> Path:
        return self.out / "results.csv"

    @property
    def summary_md(self) -> Path:
        return self.out / "summary.md"

    @property
    def summary_png(self) -> Path:
        return self.out / "summary.png"


def result_path(out: Path, job: Job) -> Path:
    return Path(out) / "runs" / f"{job.key}.json"


def _existing(path: Path) -> RunResult | None:
    try:
        return RunResult.load(path)
    except (OSError, ValueError, TypeError, KeyError):
        return None  # absent or unreadable: run it (again)


def run_bench(
    jobs: Sequence[Job],
    worlds: dict[str, World],
    out: str | Path,
    executor: _Executor | None = None,
    job_fn: Callable[[Job], dict] = run_job,
    progress: bool = True,
    retry_errors: bool = False,
) -> BenchReport:
    """Run the jobs whose JSON is not yet in ``out/runs`` and write results.csv, summary.md and summary.png."""
    out = Path(out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    todo = []
    for job in jobs:
        prev = _existing(result_path(out, job))
        if prev is None or (retry_errors and prev.status == "error"):
            todo.append(job)
    report = BenchReport(out=out, skipped=len(jobs) - len(todo))
    own = executor is None
    if own:
        executor = PoolExecutor(os.cpu_count() or 1) if todo else InlineExecutor()
    bar = Progress(len(jobs), report.skipped, enabled=progress)
    bar.update()
    try:
        _drive(todo, executor, job_fn, out, report, bar, worlds)
    except KeyboardInterrupt:
        report.interrupted = True
        executor.close(cancel=True)
        own = False
        raise
    finally:
        bar.finish()
        if own:
            executor.close()
        report.wall_time = time.monotonic() - t0
        report.results = write_reports(jobs, worlds, out)
    return report


def _record(out: Path, job: Job, d: dict | None, message: str, report: BenchReport, bar: Progress, worlds) -> None:
    if d is None:
        result = error_result(job, message, worlds.get(job.world))
    else:
        try:
            result = RunResult.from_dict(d)
        except (TypeError, ValueError, KeyError) as exc:
            result = error_result(job, f"the job returned no valid result ({type(exc).__name__}: {exc})", worlds.get(job.world))
    result.save(result_path(out, job))
    report.executed += 1
    report.errors += result.status == "error"
    bar.update(result.status, f"{job.world} {job.planner} s{job.seed}: {result.status}")


def _drive(todo: list[Job], executor: _Executor, job_fn, out: Path, report: BenchReport, bar: Progress, worlds) -> None:
    queue = list(reversed(todo))
    pending: dict = {}
    suspects: list[Job] = []  # in flight when a worker process died
    while queue or pending:
        while queue and not suspects and len(pending) < executor.in_flight:
            job = queue.pop()
            pending[executor.submit(job_fn, job)] = job
        for fut in executor.wait_first(pending):
            job = pending.pop(fut)
            try:
                d = fut.result()
            except Exception as exc:  # noqa: BLE001 - recorded, never lost
                if executor.broken(exc):
                    suspects.append(job)
                    continue
                _record(out, job, None, f"{type(exc).__name__}: {exc}", report, bar, worlds)
            else:
                _record(out, job, d, "", report, bar, worlds)
        if suspects and not pending:
            # The pool broke: every job still in it failed with it. Run each alone, so only the one that
            # crashes is marked, then go on with a fresh pool.
            for job in suspects:
                try:
                    d = executor.isolated(job_fn, job)
                except Exception as exc:  # noqa: BLE001
                    why = "the worker process died" if executor.broken(exc) else type(exc).__name__
                    _record(out, job, None, f"{why}: {exc}", report, bar, worlds)
                else:
                    _record(out, job, d, "", report, bar, worlds)
            suspects = []
            executor.restart()


# --------------------------------------------------------------------------- reports


def _fmt(x, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    return f"{x:.{digits}f}" if isinstance(x, float) else str(x)


def _category(world: World | None) -> str:
    if world is None or not world.tags:
        return "other"
    return world.tags[0]


def rows_for(results: Sequence[RunResult], worlds: dict[str, World]) -> list[dict]:
    """One CSV row (a dict over CSV_COLUMNS) per result."""
    from .robot_model import RobotGeometry

    radius = RobotGeometry.from_urdf().footprint_radius
    optimum = {name: oracle_length(w, radius) for name, w in worlds.items()}
    rows = []
    for r in results:
        world = worlds.get(r.world)
        opt = optimum.get(r.world, math.nan)
        ratio = r.path_length / opt if r.status == "arrived" and math.isfinite(opt) and opt > 0 else None
        speed = world.robot.speed if world is not None else math.nan
        score = barn_score(r.status, r.sim_time, opt, speed) if world is not None else 0.0
        time_ratio = r.sim_time / (opt / speed) if ratio is not None and world is not None else None
        rows.append({
            "world": r.world, "category": _category(world), "planner": r.planner, "seed": r.seed, "mode": r.mode, "status": r.status,
            "sim_time": r.sim_time, "path_length": r.path_length, "optimal_length": opt, "length_ratio": ratio,
            "time_ratio": time_ratio, "min_clearance": None if r.status == "error" else r.min_clearance, "planning_ms_p50": r.planning_ms.get("p50", 0.0),
            "planning_ms_p95": r.planning_ms.get("p95", 0.0), "predicted_collisions": r.predicted_collisions,
            "wall_time": r.wall_time, "score": score, "message": r.message,
        })
    return rows


def write_reports(jobs: Sequence[Job], worlds: dict[str, World], out: str | Path) -> list[RunResult]:
    """results.csv, summary.md and summary.png from the JSON files present for these jobs (atomic writes)."""
    out = Path(out)
    results = [r for job in jobs if (r := _existing(result_path(out, job))) is not None]
    rows = rows_for(results, worlds)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: _fmt(v, 4) if isinstance(v, float) else ("" if v is None else v) for k, v in row.items()})
    atomic_write_text(out / "results.csv", buf.getvalue())
    planners = list(dict.fromkeys(j.planner for j in jobs))
    atomic_write_text(out / "summary.md", summary_markdown(rows, planners, expected=len(jobs)))
    write_summary_png(rows, planners, out / "summary.png")
    return results


def planner_stats(rows: Sequence[dict], planner: str) -> dict:
    mine = [r for r in rows if r["planner"] == planner]
    counts = {s: sum(r["status"] == s for r in mine) for s in STATUSES}
    ratios = [r["length_ratio"] for r in mine if r["length_ratio"] is not None]
    times = [r["time_ratio"] for r in mine if r["time_ratio"] is not None]
    p50 = [r["planning_ms_p50"] for r in mine if r["status"] != "error"]
    p95 = [r["planning_ms_p95"] for r in mine if r["status"] != "error"]
    return {
        "runs": len(mine), **counts,
        "time_ratio_mean": float(np.mean(times)) if times else None,
        "ratio_mean": float(np.mean(ratios)) if ratios else None, "ratio_worst": float(np.max(ratios)) if ratios else None,
        "p50_median": float(np.median(p50)) if p50 else None, "p95_median": float(np.median(p95)) if p95 else None,
        "score": float(np.mean([r["score"] for r in mine])) if mine else None,
        "wall": float(sum(r["wall_time"] for r in mine)),
        "ratios": ratios, "p50s": p50,
    }


def summary_markdown(rows: Sequence[dict], planners: Sequence[str], expected: int | None = None) -> str:
    modes = sorted({r["mode"] for r in rows})
    worlds = sorted({r["world"] for r in rows})
    lines = ["# Benchmark summary", ""]
    lines.append(f"{len(rows)} runs{f' of {expected}' if expected is not None and expected != len(rows) else ''} "
                 f"on {len(worlds)} worlds, mode {', '.join(modes) or '-'}.")
    lines.append("")
    lines.append("| planner | runs | arrived | collision | timeout | unreachable | error | length ratio mean | worst "
                 "| time ratio mean | planning ms p50 (median) | p95 (median) | BARN score | wall s |")
    lines.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for p in planners:
        s = planner_stats(rows, p)
        lines.append(f"| {p} | {s['runs']} | {s['arrived']} | {s['collision']} | {s['timeout']} | {s['unreachable']} | {s['error']} "
                     f"| {_fmt(s['ratio_mean'])} | {_fmt(s['ratio_worst'])} | {_fmt(s['time_ratio_mean'])} | {_fmt(s['p50_median'], 2)} | {_fmt(s['p95_median'], 2)} "
                     f"| {_fmt(s['score'])} | {_fmt(s['wall'], 0)} |")
    cats = sorted({r["category"] for r in rows})
    if len(cats) > 1:
        lines += ["", "Arrivals by world category (arrived / runs):", ""]
        lines.append("| planner | " + " | ".join(cats) + " |")
        lines.append("|---|" + "---:|" * len(cats))
        for p in planners:
            cells = []
            for c in cats:
                mine = [r for r in rows if r["planner"] == p and r["category"] == c]
                cells.append(f"{sum(r['status'] == 'arrived' for r in mine)}/{len(mine)}")
            lines.append(f"| {p} | " + " | ".join(cells) + " |")
    bad = [r for r in rows if r["status"] != "arrived"]
    if bad:
        lines += ["", "Runs that did not arrive:", ""]
        for r in sorted(bad, key=lambda r: (r["planner"], r["world"], r["seed"])):
            msg = (r["message"] or "").replace("|", "/")
            lines.append(f"- {r['planner']} on {r['world']} (seed {r['seed']}): {r['status']}" + (f" - {msg}" if msg else ""))
    lines += [
        "",
        ("Length ratio: metres driven / the A* optimum on the true static grid (arrived runs only); time ratio: "
         "simulated time / T_opt (arrived runs only). "
         "BARN score: mean over runs of 1[arrived]·T_opt / clip(T, 2·T_opt, 8·T_opt), T_opt = optimum / V_R, "
         "T the run's simulated time (at most 0.5). Planning times: the median over runs of each run's p50 / p95 per decision."),
    ]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- the command


def bench_command(
    worlds: Sequence[str], planners: str = ",".join(PLANNERS), seeds: int = 1, mode: str = "physics", out: str = "out/bench",
    workers: int | None = None, scheduler: str | None = None, progress: bool = True, retry_errors: bool = False,
) -> BenchReport:
    """Everything ``rna-bullet bench`` does; all input is checked (BenchError, WorldError) before any run."""
    names = parse_planners(planners)
    if seeds < 1:
        raise BenchError(f"--seeds {seeds}: must be at least 1")
    if workers is not None and workers < 0:
        raise BenchError(f"--workers {workers}: must be 0 (in this process) or more")
    if scheduler is not None and workers is not None:
        raise BenchError("--workers and --scheduler exclude each other (the cluster has its own workers)")
    out_path = Path(out)
    if os.path.exists(out_path) and not os.path.isdir(out_path):
        raise BenchError(f"--out {out}: exists and is not a folder")
    paths = find_worlds(worlds)
    jobs, loaded = make_jobs(paths, names, seeds, mode)  # WorldError on a bad world file
    for folder in (out_path, out_path / "runs"):  # writable before any run; temporaries of killed benches removed
        try:
            prepare_output(folder, folder=True)
        except OSError as exc:
            raise BenchError(f"--out {out}: {write_problem(exc, folder)}") from None
    if scheduler is not None:
        executor: _Executor = DaskExecutor(scheduler)
    elif workers == 0:
        executor = InlineExecutor()
    else:
        executor = PoolExecutor(workers or os.cpu_count() or 1)
    try:
        with own_temporaries_removed([out_path, out_path / "runs"]):
            return run_bench(jobs, loaded, out_path, executor, progress=progress, retry_errors=retry_errors)
    finally:
        executor.close()


def report_line(report: BenchReport) -> str:
    counts = {s: sum(r.status == s for r in report.results) for s in STATUSES}
    told = ", ".join(f"{n} {s}" for s, n in counts.items() if n)
    return (f"{report.out}: {len(report.results)} runs ({report.executed} run now, {report.skipped} already done): {told or 'none'}; "
            f"wall {_hms(report.wall_time)}; {report.summary_md}")


__all__ = ["BenchError", "BenchReport", "Job", "barn_score", "bench_command", "find_worlds", "make_jobs", "oracle_length",
           "run_bench", "run_job", "write_reports"]
