"""Drawing MuJoCo's infinite planes (the floor) with coarse cells: the offscreen cameras' render cost is mostly the
floor's 200 x 200 quads (issue 22's vision speed)."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from wbc.geometry.validation import positive

#: the grid cell [m] an infinite plane is drawn with by :func:`coarse_planes` (MuJoCo's own: 1/100 of its reach)
PLANE_DRAW_CELL_M = 10.0


def coarse_planes(model: mujoco.MjModel, cell: float = PLANE_DRAW_CELL_M) -> mujoco.MjModel:
    """Draw the infinite planes of a compiled ``model`` (the floor) with a grid of ``cell`` [m] instead of MuJoCo's
    200 x 200 cells; returns ``model``, changed in place.

    MuJoCo draws an infinite plane as a square of 200 x 200 quads reaching R = 1.05 zfar extent + 2 / texrepeat
    around the camera (about 115 m here, so 1.1 m cells) for its per-vertex lighting: 40 000 quads that cost more to
    draw than the rest of the scene. Each such plane becomes a finite one of half-size R (rounded up to a whole
    number of texture periods, so the checker stays where it was) drawn in cells of ``cell`` (texture repeated per
    metre, as the infinite plane's is). Nothing else changes: a plane collides as an infinite plane whatever its
    size, and the model's extent (hence the clipping planes) was fixed at compile time. In the cameras' images only
    the floor's smooth shading moves, by at most a few grey levels (README, vision speed). A plane whose material is
    shared with other geoms is left as it is."""
    cell = positive("cell [m]", cell)
    reach = float(model.vis.map.zfar) * float(model.stat.extent)
    for i in range(model.ngeom):
        if model.geom_type[i] != mujoco.mjtGeom.mjGEOM_PLANE or min(model.geom_size[i, :2]) > 0.0:
            continue
        mat = int(model.geom_matid[i])
        if mat >= 0 and int(np.count_nonzero(model.geom_matid == mat)) > 1:
            continue
        half = []
        for k in (0, 1):
            repeat = float(model.mat_texrepeat[mat, k]) if mat >= 0 and model.mat_texrepeat[mat, k] > 0 else 1.0
            half.append(math.ceil((1.05 * reach + 2.0 / repeat) * repeat) / repeat)
        model.geom_size[i] = (half[0], half[1], cell / 2.0)
        if mat >= 0:
            model.mat_texuniform[mat] = 1
    return model


__all__ = ["PLANE_DRAW_CELL_M", "coarse_planes"]
