"""The suite's own rules (tests/conftest.py): a test that needs missing benchmark data, or a browser that is not
there, skips, but fails under CI=true."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest


@pytest.mark.parametrize("ci, code, word", [("", 0, "1 skipped"), ("true", 1, "CI=true and benchmark data not found")])
def test_a_test_needing_missing_data_skips_locally_and_fails_in_ci(tmp_path, ci, code, word):
    shutil.copy(Path(__file__).with_name("conftest.py"), tmp_path / "conftest.py")
    (tmp_path / "test_x.py").write_text(
        "import pytest\n\n@pytest.mark.needs_data('/nonexistent/benchmarks')\ndef test_reads_data():\n    pass\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "CI"} | ({"CI": ci} if ci else {})
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs", str(tmp_path)],
                          cwd=tmp_path, env=env, capture_output=True, text=True, check=False, timeout=120)
    assert proc.returncode == code, proc.stdout + proc.stderr
    assert word in proc.stdout, proc.stdout


@pytest.mark.parametrize("ci, code, word", [("", 0, "1 skipped"), ("true", 1, "CI=true and no Chromium")])
def test_a_test_needing_a_missing_browser_skips_locally_and_fails_in_ci(tmp_path, ci, code, word):
    rules = Path(__file__).with_name("conftest.py").read_text()
    assert rules.count('"/usr/bin/chromium"') == 2
    (tmp_path / "conftest.py").write_text(rules.replace('"/usr/bin/chromium"', '"/nonexistent/chromium"'))  # and none on PATH
    (tmp_path / "test_x.py").write_text("import pytest\n\n@pytest.mark.needs_browser\ndef test_opens_a_page(chromium):\n    pass\n")
    empty = tmp_path / "bin"
    empty.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "CI"} | {"PATH": str(empty)} | ({"CI": ci} if ci else {})
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs", str(tmp_path)],
                          cwd=tmp_path, env=env, capture_output=True, text=True, check=False, timeout=120)
    assert proc.returncode == code, proc.stdout + proc.stderr
    assert word in proc.stdout, proc.stdout
