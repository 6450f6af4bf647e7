"""Where benchmark jobs run: in this process, in a local process pool, or on a Dask cluster.

All behind one ``concurrent.futures``-style interface (``submit``, wait for the
first done, tell a broken pool, restart); ``distributed`` is imported only by
:class:`DaskExecutor`. Also the progress line the bench prints.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable

from .jobs import BenchError, Job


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
