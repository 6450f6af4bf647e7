"""File output: atomic writes, recognisable temporaries, and output folders checked before a run.

Every file is written to a temporary name in its target folder, then renamed
(:func:`publish`), so a target holds its old content or all of the new, never a
part. Temporaries are named ``.rna-tmp-<pid>-<random>-<target name><suffix>``:
the process id says whose they are, so the process itself removes what it left
when it is interrupted (:func:`own_temporaries_removed`), and the next command
writing into the folder removes what a killed process left
(:func:`remove_temporaries`, called by :func:`prepare_output`).
"""

from __future__ import annotations

import os
import re
import signal
import tempfile
import threading
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from .text import printable

TEMP_PREFIX = ".rna-tmp-"
_TEMP_NAME = re.compile(re.escape(TEMP_PREFIX) + r"(\d+)-")
_UNSAFE = re.compile(r"[^A-Za-z0-9_.+-]")
#: Bytes of a file-name component made from a name (file systems allow 255; room is left for the rest).
MAX_COMPONENT = 160


def file_component(name: str) -> str:
    """A name (a world's, from someone else's file) as a part of a file name that is never a path: every
    character but letters, digits and ``_.+-`` percent-encoded (``/`` as %2F, so ``../x`` stays in its
    folder), a leading dot too (no hidden file, no ``..``); a long one cut, with a hash of the whole so
    two names stay two."""
    out = _UNSAFE.sub(lambda m: "".join(f"%{b:02X}" for b in m.group().encode("utf-8")), name)
    if out.startswith("."):
        out = "%2E" + out[1:]
    if len(out) > MAX_COMPONENT:
        import hashlib

        out = out[: MAX_COMPONENT - 17] + "~" + hashlib.sha256(name.encode("utf-8")).hexdigest()[:16]
    return out or "%"


_MARKDOWN = re.compile(r"([\\`*_\[\]<>|~])")


def markdown_text(text: str) -> str:
    """Text shown as it is in Markdown (a world's name in summary.md): its markup characters escaped."""
    return _MARKDOWN.sub(r"\\\1", text)


def temporary_sibling(path: str | Path, suffix: str | None = None) -> Path:
    """A fresh temporary file next to ``path`` (same folder, so the final rename is atomic)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f"{TEMP_PREFIX}{os.getpid()}-", suffix=f"-{path.name[:80]}{suffix or '.part'}", dir=path.parent)
    os.close(fd)
    return Path(tmp)


def publish(tmp: str | Path, path: str | Path) -> Path:
    """Give a finished temporary file the usual permissions (mkstemp makes it 0600) and rename it to ``path``."""
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp, 0o666 & ~mask)
    os.replace(tmp, path)
    return Path(path)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write text so that ``path`` holds either its old content or all of the new, never a part."""
    path = Path(path)
    tmp = temporary_sibling(path)
    try:
        tmp.write_text(text, encoding="utf-8")
        publish(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True  # someone else's process (or not a pid we can ask about): leave its files alone
    return True


def remove_temporaries(folder: str | Path, pid: int | None = None) -> list[Path]:
    """Delete the temporaries in ``folder`` of process ``pid``, or (None) of every process no longer running.

    Returns what was removed. Other files, and temporaries of running processes, are left alone.
    """
    removed = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    for name in names:
        m = _TEMP_NAME.match(name)
        if m is None:
            continue
        owner = int(m.group(1))
        if (owner == pid) if pid is not None else not _alive(owner):
            p = Path(folder) / name
            try:
                p.unlink()
                removed.append(p)
            except OSError:
                pass
    return removed


def prepare_output(path: str | Path, folder: bool = False) -> Path:
    """Make sure ``path`` (a file, or with ``folder`` a folder) can be written before any work starts.

    Creates the folder, removes temporaries killed processes left there, and proves it writable
    by creating and deleting a temporary. Raises OSError (with the path concerned) otherwise.
    """
    path = Path(path)
    target = path if folder else path.parent
    if not folder and path.is_dir():
        raise IsADirectoryError(21, "is a directory", str(path))
    target.mkdir(parents=True, exist_ok=True)
    if not target.is_dir():
        raise NotADirectoryError(20, "not a directory", str(target))
    remove_temporaries(target)
    try:
        Path(temporary_sibling(target / "probe")).unlink()
    except OSError as exc:
        raise type(exc)(exc.errno, exc.strerror, str(target)) from None
    return path


def write_problem(exc: OSError, path: str | Path) -> str:
    """Why an output cannot be written to ``path`` (the folder :func:`prepare_output` tried), for a one-line message."""
    where = printable(str(exc.filename or path), 160)
    if isinstance(exc, (FileExistsError, NotADirectoryError)):
        return f"cannot create the folder {where}: a file is in the way"
    return f"cannot write in {where} ({exc.strerror or type(exc).__name__})"


@contextmanager
def own_temporaries_removed(folders: Iterable[str | Path]) -> Iterator[None]:
    """On leaving (normally, on an error or on Ctrl-C / SIGTERM) delete this process's temporaries in ``folders``.

    Each writer removes its own temporary as it fails; this catches one cut short between
    creating its temporary and guarding it.
    """
    folders = list(dict.fromkeys(Path(f) for f in folders))
    try:
        yield
    finally:
        for f in folders:
            remove_temporaries(f, os.getpid())


@contextmanager
def interrupts_deferred() -> Iterator[None]:
    """Hold Ctrl-C and SIGTERM until the block is done, then act on them as usual (a no-op off the main thread).

    For a step that must not be cut in two: starting a child process that writes a file, between its fork and
    the code that owns it (cut there, ffmpeg outlived the run and wrote its temporary after the cleanup).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {sig: signal.signal(sig, lambda signum, frame: caught.append(signum)) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if caught:
            handler = previous[caught[0]]
            if callable(handler):
                handler(caught[0], None)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(caught[0])
