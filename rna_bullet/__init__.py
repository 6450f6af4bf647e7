"""rna_bullet: the RNA navigator (Robot Navigation Ants) on a differential-drive robot in PyBullet.

    import rna_bullet
    world = rna_bullet.load_world("default")  # a shipped world by name, or any .toml path
    result = rna_bullet.run(world, planner="rna", seed=0, mode="physics")
    print(result.status, result.to_json()[:80])
"""

from .planning import PLANNERS, MSACResult, make_planner, msac
from .result import RunResult
from .world import World, WorldError, load_world


def __getattr__(name: str):
    """``run`` and ``RunConfig`` load PyBullet: import them only when asked for."""
    if name in ("run", "RunConfig"):
        from . import runner

        return getattr(runner, name)
    raise AttributeError(f"module 'rna_bullet' has no attribute {name!r}")

__all__ = ["PLANNERS", "MSACResult", "RunConfig", "RunResult", "World", "WorldError", "load_world", "make_planner", "msac", "run"]
__version__ = "0.1.0"
