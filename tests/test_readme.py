"""The README runs: every Python block and every shell command in it is executed, from a temporary folder
laid out as a clone (its ``examples/`` and ``.venv``, nothing else), with the installed ``rna-bullet`` and ``python`` first on PATH, as a user who has
activated ``.venv`` has them.

A command that is expected to fail says so in its comment, ``# exits N: why``, and must exit with N; every
other command must exit 0, and every file it names with ``--out``, ``--plot``, ``--record`` or ``-o`` must
exist afterwards. ``make`` targets are the exception: ``make test`` is this suite and ``make demo`` records a
minute-long video, so they are dry-run (``make -n``) in the repository, which shows the target exists and
what it would run. The README names a user's ``map.yaml``; the folder gets the small one that
examples/import_ros_map.py writes.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from rna_bullet.result import validate_result_dict

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
EXECUTED = ("sh", "python")  # fenced blocks of these languages are run
NOT_CODE = ("", "toml", "json")  # plain fences (the layout) and data shown, not run


def fenced_blocks() -> list[tuple[str, str]]:
    """(language, text) of every fenced block, in order."""
    return [(m.group(1), m.group(2)) for m in re.finditer(r"^```(\w*)\n(.*?)^```", README.read_text(encoding="utf-8"), re.MULTILINE | re.DOTALL)]


def run_blocks() -> list[tuple[str, str]]:
    return [(lang, text) for lang, text in fenced_blocks() if lang in EXECUTED]


def shell_commands(block: str) -> list[tuple[str, int]]:
    """The commands of a shell block (heredocs and continued lines kept whole), each with its expected exit code."""
    lines, out, k = block.splitlines(), [], 0
    while k < len(lines):
        line = lines[k]
        k += 1
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        command = [line]
        heredoc = re.search(r"<<-?\s*'?\"?(\w+)'?\"?", line)
        if heredoc:
            while k < len(lines) and lines[k].strip() != heredoc.group(1):
                command.append(lines[k])
                k += 1
            command.append(lines[k])
            k += 1
        while command[-1].endswith("\\") and k < len(lines):
            command.append(lines[k])
            k += 1
        marked = re.search(r"#\s*exits (\d+)\b", line)
        out.append(("\n".join(command), int(marked.group(1)) if marked else 0))
    return out


def outputs_named(command: str) -> list[str]:
    return re.findall(r"(?:--out|--plot|--record|-o)\s+(\S+)", command.split("#")[0])


@pytest.fixture(scope="module")
def user_folder(tmp_path_factory) -> Path:
    """A folder laid out as a clone is where the README's commands run: its examples and its .venv (this Python's)."""
    folder = tmp_path_factory.mktemp("readme_user")
    (folder / "examples").symlink_to(ROOT / "examples")
    (folder / ".venv").symlink_to(Path(sys.executable).parent.parent)
    return folder


def user_env() -> dict:
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env.pop("PYTHONPATH", None)
    return env


def test_the_readme_opens_with_what_it_is_then_the_two_commands_and_the_activation():
    text = README.read_text(encoding="utf-8")
    first_block = fenced_blocks()[0]
    assert text.startswith("# rna_bullet\n") and text.index("RNA") < text.index("```")
    assert [c.split()[:2] for c, _ in shell_commands(first_block[1])] == [["make", "demo"], ["make", "test"]]
    assert ". .venv/bin/activate" in text[: text.index("## Usage")]


def test_every_fenced_block_is_either_run_or_not_code():
    for lang, text in fenced_blocks():
        assert lang in EXECUTED + NOT_CODE, f"a ```{lang} block would escape tests/test_readme.py:\n{text[:200]}"
    assert sum(lang == "python" for lang, _ in fenced_blocks()) >= 1 and sum(lang == "sh" for lang, _ in fenced_blocks()) >= 3


@pytest.mark.parametrize("index", range(len(run_blocks())), ids=lambda k: f"block{k + 1}-{run_blocks()[k][0]}")
def test_readme_block_runs_as_shown(index, user_folder):
    lang, block = run_blocks()[index]
    env = user_env()
    if lang == "python":
        proc = subprocess.run([sys.executable, "-c", block], cwd=user_folder, env=env, capture_output=True, text=True,
                              timeout=300, check=False)
        assert proc.returncode == 0, f"README Python block {index + 1}:\n{block}\n{proc.stderr[-3000:]}"
        if "result.save(" in block:
            saved = json.loads((user_folder / "run.json").read_text())
            assert validate_result_dict(saved) == [] and saved["status"] == "arrived"
        return
    for command, expected in shell_commands(block):
        if command.startswith("make "):
            target = command.split()[1]
            proc = subprocess.run(["make", "-n", "-C", str(ROOT), target], env=env, capture_output=True, text=True, timeout=60, check=False)
            assert proc.returncode == 0 and ("rna-bullet" if target == "demo" else "pytest") in proc.stdout, (command, proc.stdout, proc.stderr)
            continue
        proc = subprocess.run(["bash", "-c", command], cwd=user_folder, env=env, capture_output=True, text=True, timeout=300, check=False)
        assert proc.returncode == expected, f"README command {command!r}: exit {proc.returncode}, expected {expected}\n{proc.stderr[-3000:]}"
        assert "Traceback" not in proc.stderr, proc.stderr
        if expected == 0:
            for name in outputs_named(command):
                assert (user_folder / name).exists(), f"README command {command!r} did not write {name}"


def test_make_demo_ends_by_saying_what_it_wrote_and_how_to_activate():
    proc = subprocess.run(["make", "-n", "-C", str(ROOT), "demo"], capture_output=True, text=True, timeout=60, check=False)
    tail = proc.stdout.strip().splitlines()[-6:]
    assert proc.returncode == 0
    assert any("out/demo.mp4" in line for line in tail) and any(". .venv/bin/activate" in line for line in tail), tail
