"""BaseTask: the weight of base motion against arm motion in the controller's metric."""

from __future__ import annotations

import math

import numpy as np

from wbc.errors import ConfigError
from wbc.robot_model import Kinematics, RobotModel

from .frame_task import FrameTask
from .task import Task, as_nonnegative


class BaseTask(Task):
    """e = 0, J = the selection of the base inputs, with a cost that may fall as the target gets far:

        cost = cost_far + (cost_near - cost_far) exp(-(d / distance)^2)

    d [m] is the position error of the linked frame task at this tick (0 when none is linked); nothing else is read,
    so the cost does not depend on which task was evaluated first. Units of the cost: 1/(m/s)^2 for v,
    1/(rad/s)^2 for omega. As a regulariser it is part of the metric of the null-space projection
    (QPController(hierarchy="projected")): it decides how the pose task shares the motion between base and arm.

    The default (cost_near = cost_far = 2e-5, the order of the DampingTask's 1e-5) weighs base and arm inputs alike,
    as RMRC's pseudo-inverse does, which lets the base carry the reach and keeps the arm well-conditioned.
    A heavy near-target cost (cost_near 0.5 over distance 0.15 m) makes fine corrections arm-only without locking
    the base, but the arm then stretches through the last 15 cm: on examples/compare_rmrc_qp.py's far reaches it
    lowered the minimum arm manipulability from about RMRC's 0.10 to 0.065. The package makes its fine moves
    arm-only by locking the base instead (LockedJoints), as the source system did.
    """

    role = "regularizer"

    def __init__(self, robot: RobotModel, frame_task: FrameTask | None = None, cost_near: float = 2e-5,
                 cost_far: float = 2e-5, distance: float = 0.15) -> None:
        if robot.base is None:
            raise ConfigError("BaseTask needs a robot with a mobile base (base='differential' or 'holonomic')")
        self.size = robot.n_base
        super().__init__(cost_far, gain=0.0)       # the cost setter: a uniform weight, cost_near = cost_far
        self.cost_near = as_nonnegative("cost_near", cost_near)
        self.distance = as_nonnegative("distance", distance)
        if self.distance == 0.0:
            raise ConfigError("distance must be positive")
        self.frame_task = frame_task
        self._J = np.zeros((self.size, robot.nv))
        self._J[:, : self.size] = np.eye(self.size)
        self._e = np.zeros(self.size)

    @property
    def cost(self) -> np.ndarray:
        """(n_base,) uniform weight, when cost_near == cost_far; otherwise the weight depends on the distance and
        :meth:`weights` gives it for a tick."""
        if self.cost_near != self.cost_far:
            raise ConfigError("BaseTask's weight depends on the target distance (cost_near != cost_far): read "
                              "cost_near and cost_far, or weights(kin) for one tick")
        return np.full(self.size, self.cost_far)

    @cost.setter
    def cost(self, value: float) -> None:
        """Setting ``cost`` sets a uniform weight: cost_near = cost_far = value."""
        self.cost_near = self.cost_far = as_nonnegative("BaseTask.cost", float(np.max(value)) if np.ndim(value)
                                                        else value)

    def current_cost(self, kin: Kinematics) -> float:
        """The cost of this tick (see the class docstring); a pure function of the kinematics and the target."""
        d = 0.0
        ft = self.frame_task
        if ft is not None and ft.target is not None:
            Td, T = ft.target, kin.T
            d = math.sqrt((Td[0, 3] - T[0, 3]) ** 2 + (Td[1, 3] - T[1, 3]) ** 2 + (Td[2, 3] - T[2, 3]) ** 2)
        near = math.exp(-((d / self.distance) ** 2))
        return self.cost_far + (self.cost_near - self.cost_far) * near

    def weights(self, kin: Kinematics) -> np.ndarray:
        """(n_base,) diagonal weights of this tick (the template's W, here all equal to :meth:`current_cost`)."""
        return np.full(self.size, self.current_cost(kin))

    def accumulate(self, robot: RobotModel, kin: Kinematics, H: np.ndarray, c: np.ndarray) -> None:
        """H[base, base] += cost (J is the base inputs' selection; the error is zero, so c is unchanged)."""
        w = self.current_cost(kin)
        for i in range(self.size):
            H[i, i] += w

    def error(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self._e

    def jacobian(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self._J
