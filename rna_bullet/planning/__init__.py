"""The planners: RNA (paper Sections 3-4) and the D* Lite and A* baselines, behind one interface.

Planners are found by name in a registry (:func:`register_planner`, :func:`make_planner`):

* ``rna``: RNA with the memory-based sub-goal (docs/algorithm.md 3.1 [beyond]);
* ``rna-paper``: RNA with the paper's sub-goal rule;
* ``dstar-lite``: D* Lite with the free-space assumption (baseline);
* ``astar-oracle``: A* on the true static map (baseline; the one that needs the true map);
* ``dwa``: the Dynamic Window Approach over a global A* path, as move_base / Nav2 run it
  (:mod:`rna_bullet.control.dwa`); it drives the wheels itself, so it runs in physics only.

A planner of one's own is registered with a factory ``(PlannerConfig, true_static) → Planner``
(``true_static`` is the world's true static occupancy for planners registered with
``needs_true_map=True``, else None) and is then run by name in both modes, as the
built-in ones are (``examples/own_planner.py``). A planner registered with
``drives=True`` is a controller instead: every control period the loop asks it for a
wheel command, ``command(pose, velocity, planning map, tracks, goal_xy, t)`` → an object
with ``v``, ``omega``, ``status`` and ``clear_map`` (as :class:`~rna_bullet.control.dwa.DWACommand`),
in physics only; ``extras()``, when it has one, goes into the result's ``extras``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..text import did_you_mean
from .base import Planner, PlannerConfig
from .msac import MSACResult, msac

#: The built-in planners that run in both modes (the registry holds more, ``dwa`` among them: :func:`planner_names`).
PLANNERS = ("rna", "rna-paper", "dstar-lite", "astar-oracle")

PlannerFactory = Callable[[PlannerConfig, "np.ndarray | None"], Planner]


@dataclass(frozen=True)
class PlannerSpec:
    """One registry entry: how to build the planner, and whether it is handed the true static map."""

    name: str
    factory: PlannerFactory
    needs_true_map: bool = False  # the oracle's privilege: the world's true static occupancy
    description: str = ""
    drives: bool = False  # a controller: a wheel command every control period (physics only)

    @property
    def modes(self) -> tuple[str, ...]:
        """The modes it runs in: a controller needs the physics robot's wheels."""
        return ("physics",) if self.drives else ("physics", "grid")


def _rna(config, true_static):
    from .rna import RNAPlanner

    return RNAPlanner(config, memory=True)


def _rna_paper(config, true_static):
    from .rna import RNAPlanner

    return RNAPlanner(config, memory=False)


def _dstar_lite(config, true_static):
    from .dstar_lite import DStarLitePlanner

    return DStarLitePlanner(config)


def _astar_oracle(config, true_static):
    if true_static is None:
        raise ValueError("astar-oracle plans on the true static map: pass true_static")
    from .astar import AStarOraclePlanner

    return AStarOraclePlanner(config, true_static)


def _dwa(config, true_static):
    from ..control.dwa import DWAConfig, DWAController

    return DWAController(DWAConfig.for_robot(config.speed, config.turn.max_rate, reverse=config.turn.reverse,
                                             acceleration=config.acceleration), config)


_REGISTRY: dict[str, PlannerSpec] = {
    spec.name: spec
    for spec in (
        PlannerSpec("rna", _rna, description="RNA with the memory-based sub-goal"),
        PlannerSpec("rna-paper", _rna_paper, description="RNA with the paper's sub-goal rule"),
        PlannerSpec("dstar-lite", _dstar_lite, description="D* Lite with the free-space assumption"),
        PlannerSpec("astar-oracle", _astar_oracle, needs_true_map=True, description="A* on the true static map"),
        PlannerSpec("dwa", _dwa, description="the Dynamic Window Approach over a global A* path (physics only)", drives=True),
    )
}


def register_planner(name: str, factory: PlannerFactory, *, needs_true_map: bool = False, description: str = "",
                     drives: bool = False, replace: bool = False) -> PlannerSpec:
    """Make ``factory`` available as planner ``name`` to :func:`make_planner` and ``rna_bullet.run``.

    ``factory(config, true_static)`` returns an object with the :class:`~.base.Planner` interface;
    ``true_static`` is the true static occupancy when ``needs_true_map`` (else None); ``drives``:
    a controller (module docstring). An existing name is refused unless ``replace``.
    """
    if not isinstance(name, str) or not name or name != name.strip():
        raise ValueError(f"a planner's name must be a non-empty string without surrounding spaces, got {name!r}")
    if not callable(factory):
        raise TypeError(f"planner {name!r}: the factory must be callable, got {factory!r}")
    if name in _REGISTRY and not replace:
        raise ValueError(f"planner {name!r} is registered already (pass replace=True to replace it)")
    spec = PlannerSpec(name, factory, bool(needs_true_map), description, bool(drives))
    _REGISTRY[name] = spec
    return spec


def planner_names() -> tuple[str, ...]:
    """Every registered planner's name, the built-in ones first."""
    return tuple(_REGISTRY)


def planner_spec(name: str) -> PlannerSpec:
    """The registry entry of ``name``; a ValueError naming the known planners when there is none."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(unknown_planner(name)) from None


def unknown_planner(name) -> str:
    """The one-line reason a name is no planner: a guess when one is close, and the known ones."""
    return f"unknown planner {name!r}; {did_you_mean(name, _REGISTRY)}known planners: {', '.join(_REGISTRY)}"


def make_planner(name: str, config: PlannerConfig, true_static: np.ndarray | None = None) -> Planner:
    """A new planner of the given name (see :func:`planner_names`)."""
    spec = planner_spec(name)
    return spec.factory(config, true_static if spec.needs_true_map else None)


__all__ = ["PLANNERS", "MSACResult", "Planner", "PlannerConfig", "PlannerSpec", "make_planner", "msac", "planner_names",
           "planner_spec", "register_planner"]
