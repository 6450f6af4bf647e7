"""The run result (docs/results.md): one type for physics and grid-world runs, JSON in and out."""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .io import atomic_write_text
from .text import counted

FORMAT_VERSION = 1
STATUSES = ("arrived", "collision", "timeout", "unreachable", "error")
#: The grid world's extras (docs/results.md), top-level fields of results written before format 1's ``extras``.
GRID_EXTRAS = ("steps", "cells", "min_mover_distance")


def planning_stats(ms: list[float]) -> dict[str, float]:
    """mean / p50 / p95 / max of the per-decision planning times, in milliseconds."""
    if not ms:
        return {"mean": 0.0, "p50": 0.0, "p95": 0.0, "max": 0.0}
    a = np.asarray(ms, dtype=float)
    return {
        "mean": float(a.mean()),
        "p50": float(np.percentile(a, 50)),
        "p95": float(np.percentile(a, 95)),
        "max": float(a.max()),
    }


@dataclass(frozen=True, repr=False)
class RunResult:
    """One run of one planner on one world (docs/results.md: the fields of the spec plus a few extras)."""

    world: str
    world_file: str
    planner: str
    seed: int
    status: str
    sim_time: float
    wall_time: float
    decisions: int
    path_length: float
    min_clearance: float
    robot_radius: float
    collisions: tuple[dict, ...]
    planning_ms: dict
    predicted_collisions: int
    trajectory: tuple[tuple[float, float, float, float], ...]
    # Extras (the format allows added fields; docs/results.md, "Our extra fields"):
    mode: str = "physics"
    message: str = ""  # why a run ended as it did (the error for status "error")
    subgoals: tuple[tuple[float, int, int], ...] = ()  # [t, i, j] each time the local target changed
    predicted_points: tuple[tuple[float, float, float], ...] = ()  # [t, x, y] of each predicted collision
    timing: dict = field(default_factory=dict)  # wall seconds per stage: physics, sensing, perception, planning, control, observers
    extras: dict = field(default_factory=dict)  # the mode's own numbers (docs/results.md "extras"), e.g. the grid world's steps
    format: int = FORMAT_VERSION

    def __post_init__(self):
        if len(self.trajectory) == 1:  # a run of no duration (start = goal, an error at t = 0): its one pose, at start and end
            object.__setattr__(self, "trajectory", (tuple(self.trajectory[0]),) * 2)

    def __repr__(self) -> str:
        """A short repr (a notebook shows this): the outcome and counts, not the trajectory's samples."""
        return (f"RunResult(world={self.world!r}, planner={self.planner!r}, mode={self.mode!r}, seed={self.seed}, "
                f"status={self.status!r}, sim_time={self.sim_time:.2f}, path_length={self.path_length:.2f}, "
                f"min_clearance={self.min_clearance:.3f}, decisions={self.decisions}, collisions={len(self.collisions)}, "
                f"trajectory=<{len(self.trajectory)} samples>)")

    def trajectory_array(self) -> np.ndarray:
        """The trajectory as a float array of shape (n, 4): columns t (s), x, y (m), yaw (degrees)."""
        return np.asarray(self.trajectory, dtype=float).reshape(-1, 4)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["collisions"] = [dict(c) for c in self.collisions]
        d["trajectory"] = [list(s) for s in self.trajectory]
        d["subgoals"] = [list(s) for s in self.subgoals]
        d["predicted_points"] = [list(s) for s in self.predicted_points]
        if not math.isfinite(d["min_clearance"]):
            d["min_clearance"] = None
        d["extras"] = _json_value(self.extras)
        order = ["format", "world", "world_file", "planner", "seed", "status", "sim_time", "wall_time", "decisions", "path_length",
                 "min_clearance", "robot_radius", "collisions", "planning_ms", "predicted_collisions", "trajectory"]
        return {k: d[k] for k in order} | {k: v for k, v in d.items() if k not in order}

    def to_json(self, indent: int | None = None) -> str:
        return json.dumps(self.to_dict(), indent=indent)

    def save(self, path: str | Path) -> Path:
        """Write the JSON atomically (temporary name, then rename); folders are created as needed."""
        return atomic_write_text(path, self.to_json() + "\n")

    @classmethod
    def from_dict(cls, d: dict) -> RunResult:
        fields = {k: v for k, v in d.items() if k in cls.__dataclass_fields__}
        fields["collisions"] = tuple(fields.get("collisions", ()))
        fields["trajectory"] = tuple(tuple(s) for s in fields.get("trajectory", ()))
        fields["subgoals"] = tuple(tuple(s) for s in fields.get("subgoals", ()))
        fields["predicted_points"] = tuple(tuple(s) for s in fields.get("predicted_points", ()))
        if fields.get("min_clearance") is None:
            fields["min_clearance"] = math.inf
        extras = dict(d.get("extras") or {})
        for key in GRID_EXTRAS:  # a result written before ``extras``: its grid-world fields
            if key in d and key not in extras:
                extras[key] = d[key]
        if "cells" in extras:
            extras["cells"] = tuple(tuple(c) for c in extras["cells"])
        if "min_mover_distance" in extras and extras["min_mover_distance"] is None:
            extras["min_mover_distance"] = math.inf
        fields["extras"] = extras
        return cls(**fields)

    @classmethod
    def load(cls, path: str | Path) -> RunResult:
        return cls.from_dict(json.loads(Path(path).read_text()))

    def summary_line(self) -> str:
        p = self.planning_ms
        return (
            f"{self.world} [{self.planner}, {self.mode}, seed {self.seed}]: {self.status} in {self.sim_time:.2f} s sim, "
            f"path {self.path_length:.2f} m, min clearance {self.min_clearance:.3f} m, "
            f"planning {p['p50']:.2f}/{p['p95']:.2f} ms p50/p95, {counted(self.decisions, 'decision')}, "
            f"{counted(self.predicted_collisions, 'predicted collision')}, wall {self.wall_time:.1f} s"
            + (f" ({self.message})" if self.message and self.status != "arrived" else "")
        )


def trajectory_id(result: RunResult) -> str:
    """A short fingerprint (12 hex digits) of the run's trajectory: two runs have the same id when their
    trajectories are equal sample for sample, so runs of one world with one id are copies of one run, not trials."""
    samples = np.ascontiguousarray(result.trajectory_array(), dtype="<f8") + 0.0  # + 0.0: -0.0 as 0.0, equal values alike
    return hashlib.sha1(samples.tobytes()).hexdigest()[:12]


def _json_value(value):
    """``extras`` as JSON takes it: tuples as lists, numpy numbers as Python's, inf and NaN as None."""
    if isinstance(value, dict):
        return {str(k): _json_value(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_value(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _robot_radius(world) -> float:
    """The footprint radius of the world's robot (the default robot's without a world, or when its model cannot be read)."""
    from .robot_model import RobotGeometry, RobotModelError

    if world is not None:
        try:
            return world.robot_model.footprint_radius
        except RobotModelError:
            pass
    return RobotGeometry.from_urdf().footprint_radius


def error_result(world, planner: str, seed: int, mode: str, message: str, wall_time: float = 0.0,
                 world_name: str | None = None, world_file: str | None = None) -> RunResult:
    """A run result of status "error" for a run that produced none (it could not start, it raised,
    or its process died): the robot at its spawn pose (the origin when ``world`` is None), nothing measured
    (``min_clearance`` 0). The one place that makes such results, for the runner and the bench alike."""
    x, y = world.spawn_point if world is not None else (0.0, 0.0)
    yaw = world.spawn_yaw if world is not None else 0.0
    return RunResult(
        world=world_name if world_name is not None else world.name, world_file=world_file if world_file is not None else world.source,
        planner=planner, seed=seed, status="error", sim_time=0.0, wall_time=wall_time, decisions=0, path_length=0.0,
        min_clearance=0.0, robot_radius=_robot_radius(world), collisions=(), planning_ms=planning_stats([]),
        predicted_collisions=0, trajectory=((0.0, float(x), float(y), float(yaw)),) * 2, mode=mode, message=message,
    )


def validate_result_dict(d: dict) -> list[str]:
    """Problems of a run-result dict against the format of docs/results.md (empty when it conforms); for tests and checkers."""
    problems = []
    types = {
        "format": int, "world": str, "world_file": str, "planner": str, "seed": int, "status": str, "sim_time": (int, float),
        "wall_time": (int, float), "decisions": int, "path_length": (int, float), "min_clearance": (int, float),
        "robot_radius": (int, float), "collisions": list, "planning_ms": dict, "predicted_collisions": int, "trajectory": list,
    }
    for key, typ in types.items():
        if key not in d:
            problems.append(f"{key}: missing")
        elif isinstance(d[key], bool) or not isinstance(d[key], typ):
            problems.append(f"{key}: {type(d[key]).__name__} is not {typ}")
    if problems:
        return problems
    if d["status"] not in STATUSES:
        problems.append(f"status: {d['status']!r} is not one of {STATUSES}")
    for key in ("mean", "p50", "p95", "max"):
        if not isinstance(d["planning_ms"].get(key), (int, float)):
            problems.append(f"planning_ms.{key}: missing or not a number")
    for k, c in enumerate(d["collisions"]):
        if set(c) < {"t", "body", "position"} or not isinstance(c["body"], str) or len(c["position"]) != 2:
            problems.append(f"collisions[{k}]: needs t, body, position [x, y]")
    traj = d["trajectory"]
    if not isinstance(d["min_clearance"], (int, float)) or not math.isfinite(d["min_clearance"]):
        problems.append("min_clearance: must be a finite number")
    if len(traj) < 2:
        problems.append("trajectory: needs at least two samples (the start and the end)")
    if not traj or any(len(s) != 4 or not all(isinstance(v, (int, float)) for v in s) for s in traj):
        problems.append("trajectory: needs [t, x, y, yaw_degrees] samples")
    else:
        t = np.array([s[0] for s in traj])
        if t[0] != 0.0:
            problems.append("trajectory: must start at t = 0")
        if np.any(np.diff(t) > 0.05 + 1e-9) or np.any(np.diff(t) < 0):
            problems.append("trajectory: samples must be increasing and at most 0.05 s apart")
        if abs(t[-1] - d["sim_time"]) > 0.05 + 1e-9:
            problems.append("trajectory: must run to the end of the run")
    return problems
