"""The 3-D scene rendered offscreen by PyBullet's TinyRenderer (the only renderer in DIRECT mode).

The recorder (record/video.py) places the camera; this module only turns its
placement into PyBullet's matrices and an image. Rendering reads the scene and
changes nothing in it.
"""

from __future__ import annotations

import numpy as np
import pybullet as p


class SimScene:
    """Read-only rendering of one physics client's scene (what observers get instead of the Simulation)."""

    def __init__(self, client: int):
        self.client = client
        self._proj: dict[tuple, tuple] = {}

    def render(self, width: int, height: int, fov: float, target, distance: float, yaw: float, pitch: float
               ) -> tuple[np.ndarray, tuple, tuple]:
        """An RGB image (height, width, 3) of the camera looking at ``target`` from ``distance`` metres at
        ``yaw`` / ``pitch`` degrees, with the view and projection matrices it used (column-major, PyBullet's)."""
        key = (width, height, fov)
        if key not in self._proj:
            self._proj[key] = p.computeProjectionMatrixFOV(fov=fov, aspect=width / height, nearVal=0.05, farVal=200.0,
                                                           physicsClientId=self.client)
        proj = self._proj[key]
        view = p.computeViewMatrixFromYawPitchRoll(cameraTargetPosition=target, distance=distance, yaw=yaw, pitch=pitch,
                                                   roll=0.0, upAxisIndex=2, physicsClientId=self.client)
        _, _, rgba, _, _ = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER,
                                            flags=p.ER_NO_SEGMENTATION_MASK, shadow=0, physicsClientId=self.client)
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[..., :3], view, proj
