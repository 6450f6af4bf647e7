"""What the recorders to a file share: the file is published whole when the run has ended (``on_end`` sets
``finished``), and dropped otherwise — on ``close``, at the end of a ``with`` block, or when collected."""

from __future__ import annotations

from pathlib import Path
from typing import Self


class FileRecorder:
    """A recorder that writes one file; subclasses give :meth:`abort` (drop the temporary) and set :attr:`finished`."""

    finished: Path | None = None  # the published file, once on_end has completed it

    def abort(self) -> None:
        raise NotImplementedError

    def close(self) -> None:
        """Abort unless :meth:`on_end` has finished the file."""
        if self.finished is None:
            self.abort()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001, S110 - nothing to report to from a finaliser
            pass
