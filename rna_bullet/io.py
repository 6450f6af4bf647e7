"""Atomic file output: write to a temporary name in the target folder, then rename."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def temporary_sibling(path: str | Path, suffix: str | None = None) -> Path:
    """A fresh temporary file next to ``path`` (same folder, so the final rename is atomic)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or ".part", dir=path.parent)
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
