"""Suite-wide rules. Tests that read the benchmark data (``../shared/benchmarks``) are marked
``needs_data(path)``: without the data they are skipped on a developer's machine, and fail in CI
(environment variable CI=true, set by .ci/run), where a missing copy must not pass as green."""

from __future__ import annotations

import os
from pathlib import Path

import pytest


def in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() == "true"


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "needs_data(path): reads benchmark data at path; skipped when it is missing, failed when CI=true"
    )


def pytest_runtest_setup(item):
    for mark in item.iter_markers("needs_data"):
        path = Path(mark.args[0])
        if not path.exists():
            message = f"benchmark data not found at {path} (../shared/benchmarks from the repo)"
            if in_ci():
                pytest.fail(f"CI=true and {message}", pytrace=False)
            pytest.skip(message)
