"""Verdicts of the benchmark scripts: every target printed as "met" or "NOT met", and the exit status.

A script states each target once, with what it measured (:meth:`Verdicts.check`), and ends with
``return verdicts.report()``: 0 when every target was met, 1 when one was missed. ``--no-verdict``
(:func:`add_verdict_flag`) keeps the printout but exits 0, for exploring settings. An error — a result
the benchmark cannot stand behind, such as a run that changed when it was only observed — is not a
target: it exits 2 whatever the flag says.
"""

from __future__ import annotations

import argparse
import sys


def add_verdict_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--no-verdict", action="store_true",
                        help="print the verdicts but exit 0 when a target is missed (for exploration)")


class Verdicts:
    """The targets of one benchmark run and whether each was met."""

    def __init__(self, enforce: bool = True) -> None:
        self.enforce = enforce
        self.targets: list[tuple[str, bool, str]] = []
        self.errors: list[str] = []

    def check(self, target: str, met: bool, measured: str) -> bool:
        """Record one target (e.g. "real-time factor ≥ 30x") and what was measured against it."""
        self.targets.append((target, bool(met), measured))
        return bool(met)

    def error(self, message: str) -> None:
        """Record an error: the run cannot be trusted; the script exits 2."""
        self.errors.append(message)

    def report(self, stream=None) -> int:
        """Print one line per target (and per error) and return the exit status."""
        stream = stream or sys.stdout
        print("targets:", file=stream)
        for target, met, measured in self.targets:
            print(f"  {'met' if met else 'NOT met'}: {target} (measured: {measured})", file=stream)
        for message in self.errors:
            print(f"error: {message}", file=sys.stderr)
        missed = sum(not met for _, met, _ in self.targets)
        if self.errors:
            return 2
        if missed and not self.enforce:
            print(f"{missed} target(s) NOT met; exit 0 (--no-verdict)", file=stream)
            return 0
        return 1 if missed else 0
