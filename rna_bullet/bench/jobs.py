"""Benchmark jobs: one (world, planner, seed, mode) each, what a worker runs, and the reference length.

A job carries the world file's text, so a remote worker needs no shared folder.
The reference length of a world is the A* optimum (planning/astar.py) on its
true static grid with the same robot inflation as every planner; the
BARN-style score of a run is ``1[arrived] · T_opt / clip(T, 2·T_opt, 8·T_opt)``
with ``T_opt = L_opt / V_R`` and ``T`` its simulated time (so at most 0.5).
"""

from __future__ import annotations

import math
import os
import time
import tomllib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..io import file_component
from ..planning import planner_names, planner_spec, unknown_planner
from ..result import RunResult
from ..world import World, load_world, resolve_world_path, static_occupancy, unknown_world_problem, world_from_dict

MODES = ("physics", "grid")


class BenchError(ValueError):
    """Bad benchmark input (no worlds, unknown planner, bad option); the message is one line."""


@dataclass(frozen=True)
class Job:
    """One run: a world (its file's text travels with the job), a planner, a seed and a mode."""

    world: str  # the world's name
    world_file: str  # where it was read, for the result
    world_text: str  # the TOML text, so a worker on another machine needs no file
    planner: str
    seed: int
    mode: str
    noise: tuple[float, float] | None = None  # (range σ in metres, dropout) overriding the world's [sensor]
    protocol: str = "standard"  # or "barn": the BARN challenge's rules (PROTOCOLS)

    @property
    def key(self) -> str:
        """The run's file name (without ``.json``): the world's name escaped (:func:`~rna_bullet.io.file_component`),
        never a path."""
        noise = "" if self.noise is None else f"__noise{self.noise[0]:g}-{self.noise[1]:g}"
        protocol = "" if self.protocol == "standard" else f"__{self.protocol}"
        return f"{file_component(self.world)}__{self.planner}__{self.mode}__s{self.seed}{noise}{protocol}"

    def load(self) -> World:
        return world_from_dict(tomllib.loads(self.world_text), file=self.world_file, default_name=Path(self.world_file).stem)

    def config(self):
        """The run's RunConfig: the world's sensor, with the job's noise when it has one, under its protocol."""
        return run_config(self.noise, self.protocol)


#: How a run is carried out and judged: "standard" (arrival at the goal cell, the world's time limit; every
#: result field of FORMATS.md) or "barn" (the BARN challenge's rules, rna_bullet/barn.py: arrival within 1 m of
#: the goal point, 100 s from the moment the robot moves, any contact a failure, the challenge's score).
PROTOCOLS = ("standard", "barn")


def run_config(noise: tuple[float, float] | None, protocol: str = "standard"):
    from ..episode import RunConfig

    sensor = {} if noise is None else {"range_sigma": noise[0], "dropout": noise[1]}
    if protocol == "barn":
        from .. import barn

        return RunConfig(time_limit=barn.TIME_LIMIT + barn.CLOCK_ALLOWANCE, goal_radius=barn.GOAL_RADIUS, **sensor)
    return RunConfig(**sensor)


def seed_matters(world: World, mode: str, noise: tuple[float, float] | None = None) -> bool:
    """Does the seed change the run? It drives the lidar's noise and dropout only: not in the grid world,
    not with a noise-free sensor (worlds, movers and physics are deterministic)."""
    return mode == "physics" and run_config(noise).sensor_for(world).noisy


def error_result(job: Job, message: str, world: World | None = None, wall_time: float = 0.0) -> RunResult:
    """A run result of status "error" for a job that produced none (it raised, or its process died)."""
    from ..result import error_result as make_error

    if world is None:
        try:
            world = job.load()
        except Exception:  # noqa: BLE001 - the message already says what went wrong
            world = None
    return make_error(world, job.planner, job.seed, job.mode, message, wall_time, world_name=job.world, world_file=job.world_file)


def run_job(job: Job) -> dict:
    """Run one job and return its result as a dict (what travels back from a worker). Never raises."""
    from ..episode import run

    t0 = time.perf_counter()
    world = None
    try:
        world = job.load()
        result = run(world, planner=job.planner, seed=job.seed, mode=job.mode, config=job.config())
        if result.world_file != job.world_file:
            result = _replace(result, world_file=job.world_file)
    except Exception as exc:  # noqa: BLE001 - a failed job is a result
        result = error_result(job, f"{type(exc).__name__}: {exc}", world, time.perf_counter() - t0)
    return result.to_dict()


def _replace(result: RunResult, **changes) -> RunResult:
    import dataclasses

    return dataclasses.replace(result, **changes)


# --------------------------------------------------------------------------- input


def find_worlds(items: Iterable[str | Path]) -> list[Path]:
    """World files from files, folders (their *.toml, sorted) and names of shipped worlds; BenchError if none."""
    paths: list[Path] = []
    for item in items:
        p = resolve_world_path(item)  # a path, or a shipped world's (or the shipped suite's, "bench") name
        if os.path.isdir(p):  # (False, not an OSError, for a name too long)
            found = sorted(p.glob("*.toml"))
            if not found:
                raise BenchError(f"{p}: no world files (*.toml) in this folder")
            paths += found
        else:
            if not os.path.exists(p):
                raise BenchError(f"{item}: {unknown_world_problem(item, 'no such world file or folder')}")
            paths.append(p)
    if not paths:
        raise BenchError("no worlds given")
    return list(dict.fromkeys(paths))


def parse_planners(text: str | Sequence[str]) -> list[str]:
    names = [s.strip() for s in (text.split(",") if isinstance(text, str) else text)]
    names = [n for n in names if n]
    if not names:
        raise BenchError("--planners: no planner given")
    for n in names:
        if n not in planner_names():
            raise BenchError(f"--planners: {unknown_planner(n)}")
    return list(dict.fromkeys(names))


def make_jobs(
    world_paths: Sequence[Path], planners: Sequence[str], seeds: int | Sequence[int], mode: str, noise: tuple[float, float] | None = None,
    protocol: str = "standard",
) -> tuple[list[Job], dict[str, World]]:
    """All (world, planner, seed) jobs, every world loaded and validated first (WorldError on a bad file).

    A world whose runs do not depend on the seed (:func:`seed_matters`) gets the first seed only:
    N copies of one run are not N trials. The BARN protocol needs physics and a [barn] table in every world."""
    if mode not in MODES:
        raise BenchError(f"--mode {mode}: unknown mode (known: {', '.join(MODES)})")
    if protocol not in PROTOCOLS:
        raise BenchError(f"--protocol {protocol}: unknown protocol (known: {', '.join(PROTOCOLS)})")
    if protocol == "barn" and mode != "physics":
        raise BenchError("--protocol barn needs --mode physics (the challenge judges contacts)")
    for name in planners:
        if mode not in planner_spec(name).modes:
            raise BenchError(f"--planners: {name} drives the wheels itself, so it needs --mode physics")
    seed_list = list(range(seeds)) if isinstance(seeds, int) else list(seeds)
    if not seed_list:
        raise BenchError("--seeds must be at least 1")
    worlds: dict[str, World] = {}
    files: dict[str, str] = {}
    texts: dict[str, str] = {}
    for path in world_paths:
        world = load_world(path)
        if protocol == "barn" and world.barn is None:
            raise BenchError(f"{path}: --protocol barn: the world has no [barn] reference_length "
                             "(import BARN's grid_N.npy with its path_N.npy: rna-bullet import)")
        if world.name in worlds:
            raise BenchError(f"{path}: world name {world.name!r} is also the name of {files[world.name]}; names must be unique")
        worlds[world.name], files[world.name], texts[world.name] = world, str(path), path.read_text(encoding="utf-8")
    jobs = [Job(name, files[name], texts[name], planner, seed, mode, noise, protocol) for name in worlds for planner in planners
            for seed in (seed_list if seed_matters(worlds[name], mode, noise) else seed_list[:1])]
    return jobs, worlds


def seed_note(worlds: dict[str, World], seeds: int, mode: str, noise: tuple[float, float] | None = None) -> str | None:
    """One line for the user when some worlds run once although more seeds were asked for, else None."""
    if seeds <= 1:
        return None
    if mode == "grid":
        return f"note: the grid world has no sensor noise, so all {seeds} seeds would give identical runs: each job runs once (seed 0)"
    fixed = [name for name, w in worlds.items() if not seed_matters(w, mode, noise)]
    if not fixed:
        return None
    which = "all worlds" if len(fixed) == len(worlds) else f"{len(fixed)} of {len(worlds)} worlds ({', '.join(fixed[:3])}{', ...' if len(fixed) > 3 else ''})"
    return (f"note: the sensor is noise-free on {which}, so all {seeds} seeds would give identical runs there: "
            f"each of those jobs runs once (seed 0); --noise SIGMA[,DROPOUT] makes the seeds matter")


# --------------------------------------------------------------------------- the reference length


def oracle_length(world: World, robot_radius: float | None = None) -> float:
    """Shortest start→goal length in metres on the true static grid, inflated as the planners inflate it
    (A* of planning/astar.py, no corner cutting); inf when the goal cannot be reached."""
    from ..grid import field_edge, inflation_offsets
    from ..planning.astar import astar
    from ..planning.dstar_lite import FlatGrid, planning_grid

    if robot_radius is None:  # as the planners inflate: the world's robot's inscribed radius
        robot_radius = world.robot_model.inscribed_radius
    offsets = inflation_offsets(robot_radius, world.robot.safety_margin, world.cell)
    blocked = planning_grid(static_occupancy(world), world.start_cell, world.goal_cell, offsets,
                            field_edge(robot_radius, world.cell))
    grid = FlatGrid(blocked.shape, world.robot.neighbourhood)
    grid.set_blocked(blocked)
    return astar(grid, world.start_cell, world.goal_cell).length * world.cell


def barn_score(status: str, sim_time: float, optimal_length: float, speed: float) -> float:
    """The BARN-style score of the standard protocol: 1[arrived] · T_opt / clip(T, 2·T_opt, 8·T_opt),
    T_opt = optimal_length / speed (the challenge's formula, barn.score, on our own optimum and speed)."""
    from ..barn import score

    if not math.isfinite(optimal_length) or optimal_length <= 0:
        return 0.0
    return score(status == "arrived", sim_time, optimal_length, speed)
