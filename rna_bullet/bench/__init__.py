"""The benchmark: every (world, planner, seed) as an independent job, on one machine or on a Dask cluster.

    rna-bullet bench rna_bullet/worlds/bench --planners rna,dstar-lite --seeds 2 --out out/bench

Jobs go through a ``concurrent.futures``-style executor: a local
``ProcessPoolExecutor`` by default, or a Dask ``distributed.Client`` (its
futures have the same interface: ``submit``, ``wait``). A job carries the world
file's text, so a remote worker needs no shared folder; the main process writes
every result, atomically, as ``runs/<world>__<planner>__<mode>__s<seed>.json``
(docs/results.md). At the end (and on Ctrl-C) ``results.csv``, ``summary.md``,
``summary.png`` and ``summary.html`` are written from the JSON files present.

Robustness: a job that raises, or whose worker process dies (BrokenProcessPool,
a killed Dask worker), is recorded as status ``error`` with its message, and the
other jobs go on: after a pool breaks, the jobs that were in flight are run again
one at a time in a fresh process, so only the job that crashes is marked. A
re-run skips jobs whose JSON exists (resume).

Modules: :mod:`.jobs` (what one run is, what a worker does, the reference
length and score), :mod:`.executors` (where jobs run), :mod:`.report`
(results.csv, summary.md, summary.png) and :mod:`.page` (summary.html); this package drives them.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from ..io import own_temporaries_removed, prepare_output, write_problem
from ..planning import PLANNERS
from ..result import RunResult
from ..world import World
from .executors import DaskExecutor, InlineExecutor, PoolExecutor, Progress, _Executor
from .jobs import (
    MODES,
    PROTOCOLS,
    BenchError,
    Job,
    barn_score,
    error_result,
    find_worlds,
    make_jobs,
    oracle_length,
    parse_planners,
    run_config,
    run_job,
    seed_matters,
    seed_note,
)
from .report import (
    CSV_COLUMNS,
    BenchReport,
    _existing,
    copies_note,
    distinct_runs,
    planner_stats,
    report_line,
    result_path,
    rows_for,
    seed_spread,
    seed_table,
    summary_markdown,
    write_reports,
)


def run_bench(
    jobs: Sequence[Job],
    worlds: dict[str, World],
    out: str | Path,
    executor: _Executor | None = None,
    job_fn: Callable[[Job], dict] = run_job,
    progress: bool = True,
    retry_errors: bool = False,
) -> BenchReport:
    """Run the jobs whose JSON is not yet in ``out/runs`` and write results.csv, summary.md, summary.png and summary.html;
    with ``progress``, a line on stderr at the end when some seeded runs were copies (:func:`.report.copies_note`)."""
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
        report.results, report.rows = write_reports(jobs, worlds, out)
    note = copies_note(report.rows)  # seeds that drove one trajectory are copies of one run, not trials
    if note and progress:
        print(note, file=sys.stderr)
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


# --------------------------------------------------------------------------- the command


def bench_command(
    worlds: Sequence[str], planners: str = ",".join(PLANNERS), seeds: int = 1, mode: str = "physics", out: str = "out/bench",
    workers: int | None = None, scheduler: str | None = None, progress: bool = True, retry_errors: bool = False,
    noise: tuple[float, float] | None = None, protocol: str = "standard",
) -> BenchReport:
    """Everything ``rna-bullet bench`` does; all input is checked (BenchError, WorldError) before any run.

    ``noise``: (range σ, dropout) for every run instead of each world's [sensor] values; ``protocol``: how runs
    are carried out and judged (jobs.PROTOCOLS: "standard", or "barn" for the BARN challenge's rules)."""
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
    if noise is not None and mode == "grid":
        raise BenchError("--noise needs --mode physics (the grid world has no lidar)")
    if noise is not None:
        try:
            run_config(noise)
        except ValueError as exc:
            raise BenchError(f"--noise {noise[0]:g},{noise[1]:g}: {exc}") from None
    paths = find_worlds(worlds)
    jobs, loaded = make_jobs(paths, names, seeds, mode, noise, protocol)  # WorldError on a bad world file
    # the workers first: a cluster that cannot be reached is an error before any folder is made
    if scheduler is not None:
        executor: _Executor = DaskExecutor(scheduler)
    elif workers == 0:
        executor = InlineExecutor()
    else:
        executor = PoolExecutor(workers or os.cpu_count() or 1)
    try:
        for folder in (out_path, out_path / "runs"):  # writable before any run; temporaries of killed benches removed
            try:
                prepare_output(folder, folder=True)
            except OSError as exc:
                raise BenchError(f"--out {out}: {write_problem(exc, folder)}") from None
        note = seed_note(loaded, seeds, mode, noise)
        if note and progress:
            print(note, file=sys.stderr)
        with own_temporaries_removed([out_path, out_path / "runs"]):
            return run_bench(jobs, loaded, out_path, executor, progress=progress, retry_errors=retry_errors)
    finally:
        executor.close()


__all__ = ["CSV_COLUMNS", "MODES", "PLANNERS", "PROTOCOLS", "BenchError", "BenchReport", "DaskExecutor", "InlineExecutor", "Job", "PoolExecutor",
           "barn_score", "bench_command", "copies_note", "distinct_runs", "error_result", "find_worlds", "make_jobs", "oracle_length", "parse_planners", "planner_stats",
           "report_line", "result_path", "rows_for", "run_bench", "run_config", "run_job", "seed_matters", "seed_note", "seed_spread",
           "seed_table", "summary_markdown", "write_reports"]
