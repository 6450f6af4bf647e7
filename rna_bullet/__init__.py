"""rna_bullet: the RNA navigator (Robot Navigation Ants) on a differential-drive robot in PyBullet."""

from .world import World, WorldError, load_world

__all__ = ["World", "WorldError", "load_world"]
__version__ = "0.1.0"
