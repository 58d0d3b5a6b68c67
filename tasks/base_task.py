"""BaseTask: the weight of base motion against arm motion in the controller's metric."""

from __future__ import annotations

import math

import numpy as np

from wbc.errors import ConfigError, positive
from wbc.robot_model import Kinematics, RobotModel
from wbc.settings import Setting, bump

from .frame_task import FrameTask
from .task import Task, as_nonnegative


class BaseTask(Task):
    """The base's two weights: in the metric (how the pose task shares the motion between base and arm), and inside
    the pose task's null space (how much the secondary tasks may move the base once the pose is held).

    Metric: e = 0, J = the selection of the base inputs, with a cost that may fall as the target gets far:

        cost = cost_far + (cost_near - cost_far) exp(-(d / distance)^2)

    d [m] is the position error of the linked frame task at this tick (0 when none is linked); nothing else is read,
    so the cost does not depend on which task was evaluated first. Units of the cost: 1/(m/s)^2 for v,
    1/(rad/s)^2 for omega. As a regulariser it is part of the metric of the null-space projection
    (QPController(hierarchy="projected")). The default 0 leaves the base with the DampingTask's weight, the same as
    every arm joint's: RMRC's pseudo-inverse shares the motion that way, letting the base carry the reach.

    Null space: ``null_cost`` adds 1/2 null_cost |N v|_base^2 to the projected secondary objective (N the pose task's
    null-space projector), which damps the base's share of the self-motion the manipulability climb and the
    posture pull ask for (during the reach and after it), not the share of the reach itself. Measured on
    examples/compare_rmrc_qp.py's far reaches (metric weight 0, posture 1e-5): without it the base travelled up to
    2.1 (mobile WAM) and 2.8 (held-out Panda) times RMRC's distance, with it 1.05 and 1.10, at the same minimum arm
    manipulability (within 0.3 % of RMRC's). Default 3e-3.

    A heavy near-target cost (cost_near 0.5 over distance 0.15 m) makes fine corrections arm-only without locking
    the base, but the arm then stretches through the last 15 cm (the minimum arm manipulability fell from about
    RMRC's 0.10 to 0.065 on the far reaches); the package makes its fine moves arm-only by locking the base
    instead (LockedJoints), as the source system did.
    """

    role = "regularizer"
    cost_near = Setting(lambda name, v: positive(name, v, allow_zero=True), "metric weight at the target [see above]")
    cost_far = Setting(lambda name, v: positive(name, v, allow_zero=True), "metric weight far from the target")
    distance = Setting(positive, "distance scale of the near/far blend [m]")

    def __init__(self, robot: RobotModel, frame_task: FrameTask | None = None, cost_near: float = 0.0,
                 cost_far: float = 0.0, distance: float = 0.15, null_cost: float = 3e-3) -> None:
        if robot.base is None:
            raise ConfigError("BaseTask needs a robot with a mobile base (base='differential' or 'holonomic')")
        self.size = robot.n_base
        super().__init__(cost_far, gain=0.0)       # the cost setter: a uniform weight, cost_near = cost_far
        self.cost_near = cost_near
        self.distance = distance
        self.frame_task = frame_task
        self.null_cost = null_cost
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

    @property
    def null_cost(self) -> float:
        """Weight of the base's share of the null-space motion [1/(m/s)^2, 1/(rad/s)^2] (see the class docstring)."""
        return self._null_cost

    @null_cost.setter
    def null_cost(self, value: float) -> None:
        self._null_cost = as_nonnegative("BaseTask.null_cost", value)
        bump()

    def accumulate_null_space(self, robot: RobotModel, kin: Kinematics, H2: np.ndarray, c2: np.ndarray) -> None:
        """H2[base, base] += null_cost: a term of the secondary objective, which the controller projects into the
        pose task's null space."""
        for i in range(self.size):
            H2[i, i] += self._null_cost

    def accumulate(self, robot: RobotModel, kin: Kinematics, H: np.ndarray, c: np.ndarray) -> None:
        """H[base, base] += cost (J is the base inputs' selection; the error is zero, so c is unchanged)."""
        w = self.current_cost(kin)
        for i in range(self.size):
            H[i, i] += w

    def error(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self._e

    def jacobian(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self._J
