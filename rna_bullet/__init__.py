"""rna_bullet: the RNA navigator (Robot Navigation Ants) on a differential-drive robot in PyBullet.

    import rna_bullet
    world = rna_bullet.load_world("default")  # a shipped world by name, or any .toml path
    result = rna_bullet.run(world, planner="rna", seed=0, mode="physics")
    print(result.status, result.to_json()[:80])

``run`` is one :class:`Episode` (reset, tick until done) over a backend, PyBullet physics or
the paper's grid world (docs/architecture.md); planners are found by name in a registry
(``register_planner``); ``rna_bullet.env.NavEnv`` is a gymnasium environment over it.
Importing the package, loading worlds and grid-world runs do not import PyBullet.
"""

from .episode import Episode, RunConfig, run
from .planning import PLANNERS, MSACResult, make_planner, msac, planner_names, register_planner
from .result import RunResult
from .world import World, WorldError, load_world

__all__ = ["PLANNERS", "Episode", "MSACResult", "RunConfig", "RunResult", "World", "WorldError", "load_world", "make_planner",
           "msac", "planner_names", "register_planner", "run"]
__version__ = "0.1.0"
