"""docs/ is the users' reference: every field the loader accepts, every result field, every command-line
option is documented there, its examples work, and nothing in the repository sends a user out of it."""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from rna_bullet import world as world_module
from rna_bullet.bench import CSV_COLUMNS
from rna_bullet.cli import build_parser
from rna_bullet.episode import RunConfig, run
from rna_bullet.result import RunResult, error_result
from rna_bullet.world import load_world, world_from_dict

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def sections(path: Path) -> dict[str, str]:
    """Heading text → the section's text, up to the next heading of the same or a higher level."""
    lines = path.read_text(encoding="utf-8").splitlines()
    heads = [(k, len(m.group(1)), m.group(2).strip()) for k, line in enumerate(lines) if (m := re.match(r"^(#+) (.*)$", line))]
    out = {}
    for n, (k, level, title) in enumerate(heads):
        end = next((k2 for k2, level2, _ in heads[n + 1:] if level2 <= level), len(lines))
        out[title] = "\n".join(lines[k + 1:end])
    return out


def table_rows(text: str) -> list[dict[str, str]]:
    """The rows of every markdown table in ``text``, each as {header (lower case): cell}."""
    rows, header = [], None
    for line in text.splitlines():
        if not line.startswith("|"):
            header = None
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
        if header is None:
            header = [c.lower() for c in cells]
        elif not all(re.fullmatch(r":?-+:?", c) for c in cells):
            rows.append(dict(zip(header, cells)))
    return rows


def first_cell_names(row: dict[str, str]) -> set[str]:
    """The backticked names in a row's first cell (`-v`, `--verbose` gives both)."""
    return set(re.findall(r"`([^`]+)`", next(iter(row.values()), "")))


# --------------------------------------------------------------------------- world files


def loader_tables() -> dict[str, set[str]]:
    """Every table the loader reads, with the keys it accepts: "" (top level), "robot", "box", ..., found from
    world.py's allowed-key sets (``_X_FIELDS``), so that a table added to the loader is checked here too."""
    sets = {name: value for name, value in vars(world_module).items() if re.fullmatch(r"_[A-Z]+_FIELDS", name) and isinstance(value, set)}
    top = sets.pop("_TOP_FIELDS")
    tables = {"": top}
    for name, keys in sets.items():
        prefix = name[1:-len("_FIELDS")].lower()
        matches = [t for t in top if t.startswith(prefix)]
        assert len(matches) == 1, f"{name}: which top-level field is its table? candidates {matches}"
        tables[matches[0]] = keys
    return tables


def world_section(table: str) -> str:
    secs = sections(DOCS / "world-format.md")
    if table == "":
        return secs["Top-level fields"]
    found = [text for title, text in secs.items() if re.search(rf"\[\[?{re.escape(table)}\]\]?", title)]
    assert found, f"docs/world-format.md has no section headed [{table}] or [[{table}]]"
    return found[0]


@pytest.mark.parametrize("table", sorted(loader_tables()), ids=lambda t: t or "top-level")
def test_every_field_the_loader_accepts_is_documented_with_unit_default_and_limits(table):
    keys = loader_tables()[table]
    rows = table_rows(world_section(table))
    documented = {}
    for row in rows:
        for name in first_cell_names(row):
            documented[name] = row
    heading_tables = {t for t in loader_tables() if t}
    missing = sorted(k for k in keys if k not in documented and not (table == "" and k in heading_tables))
    assert not missing, f"docs/world-format.md, [{table or 'top level'}]: fields the loader accepts but the docs do not list: {missing}"
    for key in keys & set(documented):
        row = documented[key]
        for column in ("unit", "default", "limits"):
            assert row.get(column, ""), f"docs/world-format.md: {table or 'top level'}.{key}: no {column!r} given"


def test_the_docs_list_no_field_the_loader_refuses():
    tables = loader_tables()
    for table, keys in tables.items():
        for row in table_rows(world_section(table)):
            for name in first_cell_names(row):
                assert name in keys, f"docs/world-format.md documents {table or 'top level'}.{name}, which the loader refuses"


def test_the_world_format_examples_load_as_written():
    blocks = re.findall(r"```toml\n(.*?)```", (DOCS / "world-format.md").read_text(encoding="utf-8"), re.DOTALL)
    assert blocks
    for block in blocks:
        data = tomllib.loads(block)
        world = world_from_dict(data)
        for table, keys in loader_tables().items():  # the example shows every field of every table it has
            entries = [data] if table == "" else ([data[table]] if isinstance(data.get(table), dict) else data.get(table, []))
            for entry in entries:
                assert set(entry) <= keys
        assert world.movers and world.boxes and world.cylinders


def test_visual_range_is_given_in_cells_wherever_it_is_mentioned():
    for path in [ROOT / "README.md", *DOCS.glob("*.md")]:
        for line in path.read_text(encoding="utf-8").splitlines():
            if "visual_range" in line:
                assert "cell" in line.lower(), f"{path.name}: visual_range without its unit (cells): {line}"


# --------------------------------------------------------------------------- results


def result_field_rows() -> dict[str, dict]:
    rows = {}
    for row in table_rows((DOCS / "results.md").read_text(encoding="utf-8")):
        if "field" in row:
            for name in first_cell_names(row):
                rows[name] = row
    return rows


def test_every_field_of_a_physics_and_a_grid_result_is_documented():
    world = load_world("crossing")
    grid = run(world, mode="grid", config=RunConfig(max_decisions=3)).to_dict()
    physics = error_result(world, "rna", 0, "physics", "nothing ran").to_dict()  # the physics layout, without PyBullet
    assert set(physics) == set(grid) == set(RunResult.__dataclass_fields__) | {"format"}  # one layout for both modes
    documented = result_field_rows()
    missing = sorted((set(grid) | set(physics)) - set(documented))
    assert not missing, f"docs/results.md does not document the result fields {missing}"
    assert not sorted(set(documented) - set(grid) - set(physics)), "docs/results.md documents fields no result has"


def test_every_key_of_the_extras_of_a_run_among_movers_is_documented():
    text = sections(DOCS / "results.md")["`extras`: the mode's own numbers"]
    documented = {n for row in table_rows(text) if "key" in row for n in first_cell_names(row)}
    grid = run(load_world("crossing"), mode="grid", config=RunConfig(max_decisions=3)).to_dict()
    physics = run(load_world("crossing"), mode="physics", config=RunConfig(max_decisions=3)).to_dict()
    movers = {"min_mover_distance", "discomfort", "evasion_side_changes", "revisits"}
    assert set(grid["extras"]) == {"steps", "cells"} | movers
    assert set(physics["extras"]) == movers
    assert set(grid["extras"]) | set(physics["extras"]) <= documented


def test_every_results_csv_column_is_documented():
    text = sections(DOCS / "results.md")["A bench's files"]
    documented = {n for row in table_rows(text) if "column" in row for n in first_cell_names(row)}
    assert set(CSV_COLUMNS) == documented


def test_the_python_of_docs_results_runs_as_shown(tmp_path):
    blocks = re.findall(r"```python\n(.*?)```", (DOCS / "results.md").read_text(encoding="utf-8"), re.DOTALL)
    assert blocks
    code = "\n".join(blocks) + "\nassert same == result and xy.shape == (len(result.trajectory), 2)\n"
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr


# --------------------------------------------------------------------------- the command line


def subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


@pytest.mark.parametrize("command", sorted(subcommands()))
def test_every_option_of_every_command_is_documented_in_docs_cli(command):
    secs = sections(DOCS / "cli.md")
    text = secs.get(f"rna-bullet {command}")
    assert text is not None, f"docs/cli.md has no section 'rna-bullet {command}'"
    documented = {n for row in table_rows(text) if "option" in row or "argument" in row for n in first_cell_names(row)}
    for action in subcommands()[command]._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        names = set(action.option_strings) or {action.metavar or action.dest}
        assert names & documented, f"docs/cli.md, 'rna-bullet {command}': {sorted(names)} is not in a table"
    parser_options = {s for a in subcommands()[command]._actions for s in (a.option_strings or [a.metavar or a.dest])}
    stale = {n for n in documented if n.startswith("-")} - parser_options
    assert not stale, f"docs/cli.md, 'rna-bullet {command}': documents options the command does not have: {sorted(stale)}"


def test_help_points_to_the_docs():
    assert "docs/" in build_parser().format_help()
    for command, parser in subcommands().items():
        assert f"docs/cli.md, section 'rna-bullet {command}'" in parser.format_help()


# --------------------------------------------------------------------------- no link out of the repository


def test_no_user_facing_text_sends_the_reader_out_of_the_repository():
    texts = [ROOT / "README.md", *DOCS.glob("*.md"), *(ROOT / "rna_bullet").rglob("*.py"), *(ROOT / "examples").glob("*.py")]
    for path in texts:
        text = path.read_text(encoding="utf-8")
        assert "shared/spec" not in text and "../shared" not in text, f"{path.relative_to(ROOT)} points outside the repository"


def test_every_relative_link_in_the_readme_and_docs_resolves():
    for path in [ROOT / "README.md", *DOCS.glob("*.md")]:
        for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", path.read_text(encoding="utf-8")):
            if re.match(r"[a-z]+://", target):
                continue
            assert (path.parent / target).exists(), f"{path.relative_to(ROOT)}: link to {target}, which is not in the repository"


def test_every_anchor_a_doc_links_to_exists():
    def anchor(title: str) -> str:  # GitHub's: lower case, punctuation dropped, spaces as hyphens
        return re.sub(r"[^\w\- ]", "", title.lower()).replace(" ", "-")

    for path in [ROOT / "README.md", *DOCS.glob("*.md")]:
        for target, frag in re.findall(r"\]\(([^)#]*)#([^)]+)\)", path.read_text(encoding="utf-8")):
            doc = path.parent / target if target else path
            assert frag in {anchor(t) for t in sections(doc)}, f"{path.name}: #{frag} is no heading of {doc.name}"


def test_every_registered_planner_is_in_the_readme_table_and_the_results_planner_field():
    # the registry of a fresh import: tests of this session may have registered planners of their own
    names = subprocess.run([sys.executable, "-c", "from rna_bullet.planning import planner_names; print(*planner_names())"],
                           check=True, capture_output=True, text=True).stdout.split()
    assert "rna" in names and "dwa" in names
    readme = (ROOT / "README.md").read_text()
    table = readme[readme.index("## Planners"):readme.index("\n## ", readme.index("## Planners") + 1)]
    rows = {line.split("|")[1].strip().strip("`") for line in table.splitlines() if line.startswith("| `")}
    field = next(line for line in (DOCS / "results.md").read_text().splitlines() if line.startswith("| `planner` |"))
    assert set(names) <= rows, set(names) - rows
    assert all(f"`{name}`" in field for name in names), field
