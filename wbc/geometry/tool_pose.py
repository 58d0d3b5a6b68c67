"""The tool pose that presents the plug to a hole: geometry shared by the strategies and the plant's ground truth."""

from __future__ import annotations

import numpy as np


def tool_pose_at(T_ref_hole: np.ndarray, standoff: float, offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """T_ref_ee with the plug's axis along the hole's (ee z into the board = -z of the hole), ee x down the board
    (-y of the hole), the tip ``standoff`` [m] in front of the surface and ``offset`` (hole x, hole y) [m] from its
    centre; ``T_ref_hole`` in board axes (z out of the surface), in any reference frame."""
    R_h = T_ref_hole[:3, :3]
    T = np.eye(4)
    T[:3, 0] = -R_h[:, 1]
    T[:3, 1] = -R_h[:, 0]
    T[:3, 2] = -R_h[:, 2]
    T[:3, 3] = T_ref_hole[:3, 3] + R_h @ np.array([offset[0], offset[1], standoff])
    return T
