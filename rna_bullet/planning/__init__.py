"""The planners: RNA (paper Sections 3-4) and the D* Lite and A* baselines, behind one interface.

``make_planner(name, config)`` is the one way to get a navigator by name:

* ``rna``: RNA with the memory-based sub-goal (docs/algorithm.md 3.1 [beyond]);
* ``rna-paper``: RNA with the paper's sub-goal rule;
* ``dstar-lite``: D* Lite with the free-space assumption (baseline);
* ``astar-oracle``: A* on the true static map (baseline; needs ``true_static``).
"""

from __future__ import annotations

import numpy as np

from .base import Planner, PlannerConfig
from .msac import MSACResult, msac

PLANNERS = ("rna", "rna-paper", "dstar-lite", "astar-oracle")


def make_planner(name: str, config: PlannerConfig, true_static: np.ndarray | None = None) -> Planner:
    """A new planner of the given name (see :data:`PLANNERS`)."""
    if name in ("rna", "rna-paper"):
        from .rna import RNAPlanner

        return RNAPlanner(config, memory=(name == "rna"))
    if name == "dstar-lite":
        from .dstar_lite import DStarLitePlanner

        return DStarLitePlanner(config)
    if name == "astar-oracle":
        if true_static is None:
            raise ValueError("astar-oracle plans on the true static map: pass true_static")
        from .astar import AStarOraclePlanner

        return AStarOraclePlanner(config, true_static)
    raise ValueError(f"unknown planner {name!r}; known planners: {', '.join(PLANNERS)}")


__all__ = ["PLANNERS", "MSACResult", "Planner", "PlannerConfig", "make_planner", "msac"]
