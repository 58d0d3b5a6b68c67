"""BaseTask: weigh base motion against arm motion, so the arm makes small corrections and the base large reaches."""

from __future__ import annotations

import math

import numpy as np

from wbc.errors import ConfigError
from wbc.robot_model import Kinematics, RobotModel

from .frame_task import FrameTask
from .task import Task, as_nonnegative


class BaseTask(Task):
    """e = 0, J = the selection of the base inputs, with a cost that falls as the target gets far or the arm gets
    badly conditioned:

        cost = cost_far + (cost_near - cost_far) exp(-(d / distance)^2) min(1, M / m_good)^sharpness

    d [m] is the position error of the linked frame task (0 when none is linked); M the arm manipulability last
    computed by the linked manipulability task (the factor is 1 when none is linked). Near the target (d << distance)
    with a well-conditioned arm, moving the base is expensive, so fine corrections are made by the arm alone (the
    base's odometry is too coarse for millimetre work, SPEC 2); for a far target, or when the arm nears a singularity
    (stretched at the edge of its reach), the base becomes cheap and carries the reach. Units of the cost:
    1/(m/s)^2 for v, 1/(rad/s)^2 for omega. Defaults for the mobile WAM: m_good = 0.1 (its deployed pose has
    M = 0.103) and sharpness 16, so the base turns cheap as soon as the arm loses a tenth of its conditioning
    (factor 0.19 at M = 0.09, 0.03 at 0.08); measured on examples/compare_rmrc_qp.py, this kept the arm's minimum
    manipulability at 0.066 on the edge-of-reach scenario against 0.007 with the distance term alone, while a
    5 mm correction moves the base at 0.14 mm/s.
    """

    role = "regularizer"

    def __init__(self, robot: RobotModel, frame_task: FrameTask | None = None, cost_near: float = 1.0,
                 cost_far: float = 1e-3, distance: float = 0.15, manipulability_task=None,
                 m_good: float = 0.1, sharpness: float = 16.0) -> None:
        if robot.base is None:
            raise ConfigError("BaseTask needs a robot with a mobile base (base='differential' or 'holonomic')")
        self.size = robot.n_base
        super().__init__(1.0, gain=0.0)
        self.cost_near = as_nonnegative("cost_near", cost_near)
        self.cost_far = as_nonnegative("cost_far", cost_far)
        self.distance = as_nonnegative("distance", distance)
        if self.distance == 0.0:
            raise ConfigError("distance must be positive")
        self.frame_task = frame_task
        self.manipulability_task = manipulability_task
        self.m_good = as_nonnegative("m_good", m_good)
        if self.m_good == 0.0:
            raise ConfigError("m_good must be positive")
        self.sharpness = as_nonnegative("sharpness", sharpness)
        self._J = np.zeros((self.size, robot.nv))
        self._J[:, : self.size] = np.eye(self.size)
        self._e = np.zeros(self.size)

    def current_cost(self, kin: Kinematics) -> float:
        d = 0.0
        ft = self.frame_task
        if ft is not None and ft.target is not None:
            Td, T = ft.target, kin.T
            d = math.sqrt((Td[0, 3] - T[0, 3]) ** 2 + (Td[1, 3] - T[1, 3]) ** 2 + (Td[2, 3] - T[2, 3]) ** 2)
        near = math.exp(-((d / self.distance) ** 2))
        mt = self.manipulability_task
        if mt is not None and mt.value > 0.0:
            near *= min(1.0, mt.value / self.m_good) ** self.sharpness
        return self.cost_far + (self.cost_near - self.cost_far) * near

    def accumulate(self, robot: RobotModel, kin: Kinematics, H: np.ndarray, c: np.ndarray) -> None:
        """H[base, base] += cost (J is the base inputs' selection; the error is zero, so c is unchanged)."""
        w = self.current_cost(kin)
        self.cost.fill(w)
        for i in range(self.size):
            H[i, i] += w

    def error(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        self.cost.fill(self.current_cost(kin))
        return self._e

    def jacobian(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self._J
