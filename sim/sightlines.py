"""Lines of sight from the cameras: whether other geometry hides a point from a camera's eye (MuJoCo ``mj_ray``).

A point p is hidden from eye e when the ray from e along u = (p - e) / |p - e| meets a geom drawn by the cameras
(:data:`wbc.sim.cameras.CAMERA_GEOM_GROUPS`) other than the point's own tag plate before it gets within 2 mm of p.
The ray skips the camera's own body (the head). A ray that meets the tag's own plate goes on through it (1 mm past
the hit; the plate is 0.4 mm thick) up to four times: what lies behind a thin plate still hides a point behind it.
"""

from __future__ import annotations

import mujoco
import numpy as np
from wbc.sim.cameras import CAMERA_GEOM_GROUPS


class Sightlines:
    """The ray test of the module docstring for the cameras of ``model`` (their body: that of ``camera``)."""

    def __init__(self, model: mujoco.MjModel, camera: str = "left") -> None:
        self.model = model
        #: geom groups a ray can hit (what the cameras draw is what can hide a tag)
        self.groups = np.zeros(6, dtype=np.uint8)
        self.groups[list(CAMERA_GEOM_GROUPS)] = 1
        #: the body carrying the cameras, which the rays skip
        self.head_body = int(model.cam_bodyid[model.camera(camera).id])

    def hidden(self, data: mujoco.MjData, eye: np.ndarray, points: np.ndarray, own_geom: int) -> bool:
        """Whether any of ``points`` (N, 3) [m, world] is hidden from ``eye`` (3,) by a geom other than ``own_geom``
        (the tag's plate), in ``data``."""
        geomid = np.zeros(1, dtype=np.int32)
        for p in points:
            ray = p - eye
            dist = float(np.linalg.norm(ray))
            u = ray / dist
            start, travelled = np.array(eye, dtype=float), 0.0
            for _ in range(4):
                hit = mujoco.mj_ray(self.model, data, start, u, self.groups, 1, self.head_body, geomid)
                if hit < 0.0 or travelled + hit >= dist - 2e-3:
                    break
                if int(geomid[0]) != own_geom:
                    return True
                step = hit + 1e-3                   # through the plate
                start = start + step * u
                travelled += step
        return False
