"""Suite-wide rules. Tests that read the benchmark data (``../shared/benchmarks``) are marked
``needs_data(path)``, tests that drive a headless Chromium ``needs_browser`` (the fixture ``chromium``
gives its path): without the data or the browser they are skipped on a developer's machine, and fail
in CI (environment variable CI=true, set by .ci/run), where a missing one must not pass as green."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest


def in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() == "true"


def find_chromium() -> str | None:
    """The Chromium to test pages with: ``chromium`` on PATH, or /usr/bin/chromium; None without one."""
    found = shutil.which("chromium")
    if found:
        return found
    return "/usr/bin/chromium" if os.access("/usr/bin/chromium", os.X_OK) else None


@pytest.fixture
def chromium() -> str:
    """The path of the Chromium a ``needs_browser`` test drives."""
    path = find_chromium()
    assert path is not None, "mark the test needs_browser"
    return path


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "needs_data(path): reads benchmark data at path; skipped when it is missing, failed when CI=true"
    )
    config.addinivalue_line(
        "markers", "needs_browser: drives a headless Chromium; skipped when there is none, failed when CI=true"
    )


def _missing(message: str) -> None:
    if in_ci():
        pytest.fail(f"CI=true and {message}", pytrace=False)
    pytest.skip(message)


def pytest_runtest_setup(item):
    for mark in item.iter_markers("needs_data"):
        path = Path(mark.args[0])
        if not path.exists():
            _missing(f"benchmark data not found at {path} (../shared/benchmarks from the repo)")
    if item.get_closest_marker("needs_browser") and find_chromium() is None:
        _missing("no Chromium (chromium on PATH or /usr/bin/chromium; Debian: apt-get install chromium)")
