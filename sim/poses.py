"""Arm configurations for setting up scenes: the plug aligned with a hole, at a stand-off (tests, benchmarks, demos).

The arm's joints for such a pose come from :func:`wbc.model.arm_ik.solve_arm` (the core's inverse kinematics,
re-exported here for the scene builders' convenience); this module holds only the scene's geometry.
"""

from __future__ import annotations

import numpy as np
from wbc.sim.scene import Scene

from wbc.model.arm_ik import ELBOW_UP_SEED, solve_arm

__all__ = ["ELBOW_UP_SEED", "approach_pose", "solve_arm"]


def approach_pose(scene: Scene, hole: str = "target", standoff: float = 0.02,
                  offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """T_world_ee with the plug's axis along the hole's (ee z into the board), ee x pointing down the board (-y of the
    board), the tip ``standoff`` [m] in front of the surface and ``offset`` (board x, board y) [m] from the hole's
    centre. A negative stand-off puts the tip behind the surface. (:func:`wbc.geometry.tool_pose.tool_pose_at` on the
    hole's true pose.)"""
    from wbc.geometry.tool_pose import tool_pose_at

    return tool_pose_at(scene.hole_pose(hole), standoff, offset)
