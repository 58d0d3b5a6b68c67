"""BaseTask: weigh base motion against arm motion, so the arm makes small corrections and the base large reaches."""

from __future__ import annotations

import math

import numpy as np

from wbc.errors import ConfigError
from wbc.robot_model import Kinematics, RobotModel

from .frame_task import FrameTask
from .task import Task, as_nonnegative


class BaseTask(Task):
    """e = 0, J = the selection of the base inputs, with a cost that falls as the end-effector's target gets far:

        cost(d) = cost_far + (cost_near - cost_far) exp(-(d / distance)^2)

    d [m] is the position error of the linked frame task (0 when none is linked). Near the target (d << distance)
    moving the base is expensive, so fine corrections are made by the arm alone (the base's odometry is too coarse
    for millimetre work, SPEC 2); for a far target the base becomes cheap and carries the reach. Units of the cost:
    1/(m/s)^2 for v, 1/(rad/s)^2 for omega.
    """

    def __init__(self, robot: RobotModel, frame_task: FrameTask | None = None, cost_near: float = 1.0,
                 cost_far: float = 1e-3, distance: float = 0.15) -> None:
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
        self._J = np.zeros((self.size, robot.nv))
        self._J[:, : self.size] = np.eye(self.size)
        self._e = np.zeros(self.size)

    def current_cost(self, kin: Kinematics) -> float:
        d = 0.0
        ft = self.frame_task
        if ft is not None and ft.target is not None:
            Td, T = ft.target, kin.T
            d = math.sqrt((Td[0, 3] - T[0, 3]) ** 2 + (Td[1, 3] - T[1, 3]) ** 2 + (Td[2, 3] - T[2, 3]) ** 2)
        return self.cost_far + (self.cost_near - self.cost_far) * math.exp(-((d / self.distance) ** 2))

    def error(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        self.cost.fill(self.current_cost(kin))
        return self._e

    def jacobian(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self._J
