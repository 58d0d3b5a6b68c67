"""ManipulabilityTask: climb the whole-body manipulability M = sqrt(det(J J^T)) (a linear cost on its gradient)."""

from __future__ import annotations

import numpy as np

from wbc.robot_model import Kinematics, RobotModel

from .objective import Objective
from .task import Task


class ManipulabilityTask(Task):
    """Linear cost c = -cost B^T grad_q M: the QP form of RMRC's null-space climb qdot0 = k grad M.

    The gradient is taken with respect to q (analytic, wbc.manipulability) and mapped to the control inputs by
    B(q)^T, so with the whole-body Jacobian the base takes part: the arm relaxes while the base carries the reach.
    With no quadratic term the climb's step size is set by the other tasks' curvature (posture, damping), exactly
    as k_null sets it in RMRC. ``arm_only=True`` climbs the arm's own manipulability instead.

    ``refresh`` > 1 recomputes the gradient every ``refresh`` ticks and reuses it in between (a slow secondary
    objective); the default 1 recomputes it every tick.

    The error/Jacobian of the template are M itself and dM/dv (1 row), used by the finite-difference test; the
    objective is the linear climb, not a least-squares fit.
    """

    size = 1

    def __init__(self, cost: float = 0.05, arm_only: bool = False, refresh: int = 1) -> None:
        super().__init__(cost, gain=1.0)
        self.arm_only = bool(arm_only)
        self.refresh = max(1, int(refresh))
        self._tick = 0
        self._c: np.ndarray | None = None
        self.value = 0.0

    def gradient(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        """dM/dv (nv,): the gradient mapped to the control inputs."""
        M, g = robot.manipulability_and_gradient(kin, self.arm_only)
        self.value = M
        return kin.B.T @ g

    def error(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        self.gradient(robot, kin)
        return np.array([self.value])

    def jacobian(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self.gradient(robot, kin)[None, :]

    def objective(self, robot: RobotModel, kin: Kinematics) -> Objective:
        if self._c is None or self._tick % self.refresh == 0:
            self._c = -self.cost[0] * self.gradient(robot, kin)
        self._tick += 1
        return Objective(np.zeros((robot.nv, robot.nv)), self._c)
