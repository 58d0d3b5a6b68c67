"""DampingTask: penalise every input's speed (keeps the QP strictly convex and the motion smooth)."""

from __future__ import annotations

import numpy as np
from numba import njit
from wbc.tasks.task import Task

from wbc.model.robot_model import Kinematics, RobotModel


@njit(cache=True)
def add_damping(cost: np.ndarray, H: np.ndarray) -> None:
    """H_ii += cost_i for every input: the template's J^T W J with J = I, without the product. H is the (n, n)
    matrix or its diagonal (n,) (the compiled build keeps the metric as its diagonal)."""
    for i in range(cost.shape[0]):
        if H.ndim == 1:
            H[i] += cost[i]
        else:
            H[i, i] += cost[i]


class DampingTask(Task):
    """e = 0, J = I over all inputs: cost 1/2 sum_i cost_i v_i^2 (units of v: m/s, rad/s)."""

    role = "regularizer"

    def __init__(self, robot: RobotModel, cost: float | np.ndarray = 1e-3) -> None:
        self.size = robot.nv
        super().__init__(cost, gain=0.0)
        self._J = np.eye(robot.nv)
        self._e = np.zeros(robot.nv)

    def accumulate(self, robot: RobotModel, kin: Kinematics, H: np.ndarray, c: np.ndarray) -> None:
        """H += diag(cost) (:func:`add_damping`)."""
        add_damping(self.cost, H)

    def error(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self._e

    def jacobian(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self._J
