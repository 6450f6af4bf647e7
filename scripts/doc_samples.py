"""The sample outputs in docs/: each one made by the program, rewritten here, checked by tests/test_doc_samples.py.

    python scripts/doc_samples.py            # rewrite every sample in docs/ from what the program prints now
    python scripts/doc_samples.py --check    # exit 1 naming each sample that differs from the program (the test's check)

A sample is the block after a marker line ``<!-- sample: NAME -->`` in a doc: the indented lines (or the
fenced block) that follow it. :data:`SAMPLES` says how each is made: the files it writes in a scratch folder
(shown as ``/tmp``), the ``rna-bullet`` commands it runs in this process, and which lines of their output it
shows. What the wall clock measures (wall time, planning milliseconds, timing) differs from run to run; it is
rewritten with the rest and compared as a number of any value (:func:`stable`).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import re
import sys
import tempfile
import textwrap
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent
DOCS = HERE / "docs"
MARKER = re.compile(r"^<!-- sample: ([\w-]+) -->$")

#: A world with one of everything, for the worlds the error samples break (6 x 4 m, a box 0.5 m high).
BASE = """\
name = "w"
size = [6.0, 4.0]
start = [0.75, 0.75]
goal = [5.25, 3.25]
[[box]]
center = [3.0, 1.0]
size = [0.5, 0.5]
height = 0.5
"""

MOVER_THROUGH_BOX = BASE + """\
[[mover]]
radius = 0.2
path = [[2.0, 1.0], [4.0, 1.0]]
speed = 0.2
"""

ONE_WHEEL_URDF = """\
<robot name="r">
  <link name="base"><inertial><mass value="5"/></inertial>
    <collision><geometry><cylinder radius="0.15" length="0.1"/></geometry></collision></link>
  <link name="w"><inertial><mass value="0.5"/></inertial><collision><geometry><cylinder radius="0.05" length="0.02"/></geometry></collision></link>
  <joint name="wheel" type="continuous"><parent link="base"/><child link="w"/><axis xyz="0 1 0"/>
    <limit velocity="10" effort="1"/></joint>
</robot>
"""


#: The disc with wheels turning at most 20 rad/s: 1 m/s.
SLOW_URDF = (HERE / "rna_bullet/assets/diff_drive.urdf").read_text().replace('velocity="40.0"', 'velocity="20.0"')


@dataclass(frozen=True)
class Command:
    """One ``rna-bullet`` command, run in a scratch folder holding ``files``; ``show`` picks its lines."""

    argv: tuple[str, ...]
    files: dict = field(default_factory=dict)
    show: Callable[[str, str, Path], list[str]] = lambda out, err, folder: err.splitlines()


@dataclass(frozen=True)
class Sample:
    name: str
    doc: str
    commands: tuple[Command, ...]


def stdout_line(out: str, err: str, folder: Path) -> list[str]:
    return out.splitlines()[:1]


def note_lines(out: str, err: str, folder: Path) -> list[str]:
    return [line for line in err.splitlines() if line.startswith("note:")]


def decision(n: int) -> Callable[[str, str, Path], list[str]]:
    return lambda out, err, folder: [line for line in err.splitlines() if line.startswith(f"#{n} ")]


def seed_table(out: str, err: str, folder: Path) -> list[str]:
    """summary.md's table over seeds (docs/results.md)."""
    lines = (folder / "out" / "summary.md").read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("| planner | category | worlds | seeds"))
    end = next((i for i in range(first, len(lines)) if not lines[i].startswith("|")), len(lines))
    return lines[first:end]


def _rounded(value, digits: int = 6):
    if isinstance(value, float):
        return float(f"{value:.{digits}g}")
    if isinstance(value, list):
        return [_rounded(v, digits) for v in value]
    if isinstance(value, dict):
        return {k: _rounded(v, digits) for k, v in value.items()}
    return value


def _cut(value: list, keep: int) -> list:
    return value if len(value) <= keep + 2 else value[:keep] + ["…", value[-1]]


def result_json(name: str) -> Callable[[str, str, Path], list[str]]:
    """The result file ``name`` as docs/results.md shows it: one field per line, long lists cut, 6 digits."""

    def show(out: str, err: str, folder: Path) -> list[str]:
        data = json.loads((folder / name).read_text())
        data["world_file"] = "/…/rna_bullet/" + data["world_file"].split("/rna_bullet/", 1)[1]
        lines = ["{"]
        for i, (key, value) in enumerate(data.items()):
            value = _rounded(value)
            if isinstance(value, list):
                value = _cut(value, 2)
            text = json.dumps(value, ensure_ascii=False, separators=(", ", ": "))
            lines.append(f"  {json.dumps(key)}: {text}{',' if i < len(data) - 1 else ''}")
        return [*lines, "}"]

    return show


def check(world: str, argv: tuple[str, ...] = (), path: str = "worlds/w.toml") -> Command:
    """``rna-bullet check`` of a world file written at ``path``: its error or warning line."""
    return Command(("check", path, *argv), {path: world})


def broken(**fields) -> str:
    """BASE with these top-level fields set or added (TOML values as text)."""
    top, tables = BASE.split("[[box]]")
    kept = [line for line in top.splitlines() if line.split(" = ")[0] not in fields]
    return "\n".join([f"{k} = {v}" for k, v in fields.items()] + kept) + "\n[[box]]" + tables


RUN_CROSSING = ("run", "crossing", "-v", "--out", "crossing.json")
COPIES = ("bench", "corridor", "--planners", "astar-oracle", "--seeds", "2", "--noise", "0.02,0.05", "--workers", "0", "--out", "out")

SAMPLES = (
    Sample("run-line", "cli.md", (Command(RUN_CROSSING, show=stdout_line),)),
    Sample("decision-line", "cli.md", (Command(RUN_CROSSING, show=decision(5)),)),
    Sample("result-json", "results.md", (Command(RUN_CROSSING, show=result_json("crossing.json")),)),
    Sample("noise-errors", "cli.md", (Command(("run", "maze", "--noise", "0.02,1")), Command(("run", "maze", "--noise", "2cm")))),
    Sample("seeds-note", "cli.md", (Command(("bench", "corridor", "--planners", "astar-oracle", "--seeds", "5", "--workers", "0",
                                             "--out", "out"), show=note_lines),)),
    Sample("copies-note", "results.md", (Command(COPIES, show=note_lines),)),
    Sample("seed-table", "results.md", (Command(COPIES, show=seed_table),)),
    Sample("out-error", "cli.md", (Command(("run", "default", "--out", "results/r.json"), {"results": "a file, not a folder\n"}),)),
    Sample("barn-error", "cli.md", (Command(("bench", "worlds/maze.toml", "--protocol", "barn"),
                                            {"worlds/maze.toml": (HERE / "rna_bullet/worlds/maze.toml").read_text()}),)),
    Sample("sensor-errors", "world-format.md", (
        check(BASE + "[sensor]\nrate = 7.0\n"),
        check(BASE + "[sensor]\nrays = 20000\n"),
        check(BASE + "[sensor]\nrange = 50.0\n"),
        check(BASE + "[sensor]\nheight = 0.6\n"),
        check(BASE + "[sensor]\ndropout = 1.0\n"),
    )),
    Sample("mover-warning", "world-format.md", (check(MOVER_THROUGH_BOX),)),
    Sample("world-errors", "world-format.md", (
        check(BASE.replace("size = [0.5, 0.5]", "size = [0.5, -1.0]")),
        check(broken(tiem_limit="60")),
        check(BASE.replace("center = [3.0, 1.0]", "center = [1.0, 1.0]").replace("start = [0.75, 0.75]", "start = [1.0, 1.0]")),
    )),
    Sample("limit-errors", "world-format.md", (
        check(broken(size="[200.0, 200.0]", cell="0.1"), path="worlds/big.toml"),
        check(BASE + "[robot]\nspeed = 1e-9\n", path="worlds/slow.toml"),
    )),
    Sample("robot-errors", "world-format.md", (
        Command(("check", "mine.toml"), {"mine.toml": BASE + '[robot]\nmodel = "/tmp/robots/r.urdf"\n', "robots/r.urdf": ONE_WHEEL_URDF}),
        Command(("check", "slow.toml"), {"slow.toml": BASE + '[robot]\nmodel = "robots/slow.urdf"\nspeed = 1.5\n',
                                         "robots/slow.urdf": SLOW_URDF}),
    )),
    Sample("fov-error", "world-format.md", (check(BASE + "[sensor]\nfov = 400\n", path="w.toml"),)),
)


class Runner:
    """Runs commands in scratch folders, each distinct command once (three samples share the crossing run)."""

    def __init__(self, scratch: Path):
        self.scratch = scratch
        self._done: dict[tuple, tuple[str, str, Path]] = {}

    def run(self, command: Command) -> list[str]:
        from rna_bullet.cli import main

        key = (command.argv, tuple(sorted(command.files.items())))
        if key not in self._done:
            folder = self.scratch / f"c{len(self._done)}"
            for name, text in command.files.items():
                (folder / name).parent.mkdir(parents=True, exist_ok=True)
                (folder / name).write_text(text.replace("/tmp/", f"{folder}/"))
            folder.mkdir(parents=True, exist_ok=True)
            out, err = io.StringIO(), io.StringIO()
            with contextlib.chdir(folder), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                main(list(command.argv))
            self._done[key] = (out.getvalue().replace(f"{folder}/", "/tmp/"), err.getvalue().replace(f"{folder}/", "/tmp/"), folder)
        return command.show(*self._done[key])


def made(sample: Sample, runner: Runner) -> list[str]:
    """The sample's lines as the program prints them now."""
    return [line for command in sample.commands for line in runner.run(command)]


def blocks(text: str) -> dict[str, tuple[int, int, str]]:
    """Each marked sample of a doc: (first line, end line, indent or fence) of its block, by name."""
    lines = text.splitlines()
    found = {}
    for i, line in enumerate(lines):
        m = MARKER.match(line)
        if not m:
            continue
        j = i + 1
        while j < len(lines) and not lines[j].strip():
            j += 1
        if lines[j].startswith("|"):
            end = j
            while end < len(lines) and lines[end].startswith("|"):
                end += 1
            found[m.group(1)] = (j, end, "|")
        elif lines[j].startswith("```"):
            end = next(k for k in range(j + 1, len(lines)) if lines[k].startswith("```"))
            found[m.group(1)] = (j + 1, end, lines[j])
        else:
            end = j
            while end < len(lines) and lines[end].startswith("    "):
                end += 1
            found[m.group(1)] = (j, end, "    ")
    return found


def shown(sample: Sample) -> list[str]:
    """The sample's lines as its doc shows them."""
    lines = (DOCS / sample.doc).read_text(encoding="utf-8").splitlines()
    start, end, how = blocks("\n".join(lines))[sample.name]
    return [line[4:] if how == "    " else line for line in lines[start:end]]


VOLATILE = (
    (re.compile(r"wall \d+(\.\d+)? s"), "wall # s"),
    (re.compile(r"planning \d+\.\d+/\d+\.\d+ ms"), "planning #/# ms"),
    (re.compile(r'"(wall_time|planning_ms|timing)": (\{[^}]*\}|[\d.e-]+)'), r'"\1": #'),
)


def stable(lines: list[str]) -> list[str]:
    """The lines with what the wall clock measures replaced by #."""
    out = []
    for line in lines:
        for pattern, repl in VOLATILE:
            line = pattern.sub(repl, line)
        out.append(line)
    return out


def rewrite(sample: Sample, lines: list[str]) -> None:
    path = DOCS / sample.doc
    text = path.read_text(encoding="utf-8").splitlines()
    start, end, how = blocks("\n".join(text))[sample.name]
    text[start:end] = [("    " + line) if how == "    " else line for line in lines]
    path.write_text("\n".join(text) + "\n", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare, do not rewrite; exit 1 when a sample differs")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(HERE))
    differs = 0
    with tempfile.TemporaryDirectory() as scratch:
        runner = Runner(Path(scratch))
        for sample in SAMPLES:
            now = made(sample, runner)
            if stable(now) == stable(shown(sample)):
                continue
            differs += 1
            if args.check:
                print(f"docs/{sample.doc}, sample {sample.name}: the program now prints\n" + textwrap.indent("\n".join(now), "    "))
            else:
                rewrite(sample, now)
                print(f"docs/{sample.doc}: sample {sample.name} rewritten")
    return 1 if differs and args.check else 0


if __name__ == "__main__":
    sys.exit(main())
