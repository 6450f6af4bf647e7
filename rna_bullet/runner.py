"""The old home of ``run`` and ``RunConfig``: both live in :mod:`rna_bullet.episode` now (one loop for both modes)."""

from .episode import MODES, Episode, LoopView, Observer, RunConfig, run

__all__ = ["MODES", "Episode", "LoopView", "Observer", "RunConfig", "run"]
