"""Inverse kinematics of the arm alone: the joints that put the end-effector at a pose, the base held where it is.

:func:`solve_arm` is a damped least-squares iteration over the controller's own model (a :class:`wbc.RobotModel`):
dq = J^T (J J^T + lambda I)^-1 e with e the pose error (:func:`wbc.geometry.pose_error.pose_error`: position, then the
quaternion orientation error), lambda = 1e-6, the joints clipped into their limits after each step, from an elbow-up
seed. For setting up scenes (tests, benchmarks, demos); the controllers do not use it.
"""

from __future__ import annotations

import numpy as np

from wbc.errors import TargetError
from wbc.geometry.pose_error import pose_error
from wbc.model.robot_model import RobotModel

#: elbow-up seed that reaches a board in front of the base with the plug level
ELBOW_UP_SEED = np.array([0.0, 0.7, 0.0, 1.9, 0.0, -1.0, 0.0])


def solve_arm(robot: RobotModel, T_world_ee: np.ndarray, base_pose=(0.0, 0.0, 0.0), seed: np.ndarray | None = None,
              iterations: int = 300, tol: float = 1e-9) -> np.ndarray:
    """(7,) arm joints [rad] putting ``robot``'s ee at ``T_world_ee`` with the base at ``base_pose`` (x, y, yaw);
    :class:`wbc.TargetError` if the pose is out of reach (error above 1e-6 after ``iterations``)."""
    q = robot.neutral()
    if robot.base is not None:
        q[robot.base_idx] = base_pose
    q[robot.arm_idx] = ELBOW_UP_SEED if seed is None else seed
    lo, hi = robot.q_min[robot.arm_idx], robot.q_max[robot.arm_idx]
    e = np.zeros(6)
    for _ in range(iterations):
        kin = robot.kinematics(q)
        pose_error(kin.T, T_world_ee, e)
        if float(e @ e) < tol * tol:
            break
        J = kin.Jq[:, robot.arm_idx]
        dq = J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), e)
        q[robot.arm_idx] = np.clip(q[robot.arm_idx] + dq, lo, hi)
    err = float(np.linalg.norm(e))
    if err > 1e-6:
        raise TargetError(f"no arm configuration reaches the pose (residual {err:.2e}); move the base closer")
    return q[robot.arm_idx].copy()
