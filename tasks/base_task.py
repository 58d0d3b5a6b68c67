"""BaseTask: the weight of base motion against arm motion in the controller's metric."""

from __future__ import annotations

import math

import numpy as np
from wbc.tasks.frame_task import FrameTask
from wbc.tasks.task import Task, as_nonnegative

from wbc.errors import ConfigError
from wbc.geometry.validation import positive
from wbc.model.robot_model import Kinematics, RobotModel
from wbc.settings import Setting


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

    Null space: the base's weight inside the pose task's null space, 1/2 w_null |N v|_base^2 added to the projected
    secondary objective (N the pose task's null-space projector). It weighs the base's share of the self-motion the
    manipulability climb asks for, not the share of the reach itself:

        w_null = null_cost + (hold_cost - null_cost) exp(-(d / hold_distance)^2)   while the target is still,
        w_null = null_cost                                                         while it moves (a twist is given).

    ``null_cost`` (default 0) leaves the self-motion as RMRC's: with a uniform metric the climb moves base and arm
    along the orthogonal null-space projection of the gradient. ``hold_cost`` (default 1e-2, a thousand times the
    damping) holds the base once the end-effector is on a still target (``hold_distance`` 0.2 mm): the pose is
    reached, and what would move the base from then on is only the climb, which the arm's own self-motion carries
    on with. The hold is taken only on ticks where the held command would not lower the climbed manipulability
    (g . (v_r + u) >= 0, g its gradient over the inputs, v_r the pose rate's share of the command, u the null-space
    share with the base held); on the other ticks the base climbs as RMRC's does. Without that condition, on a tenth
    of the held-out Panda's far reaches the minimum fell 2e-6 to 1.6e-4 below RMRC's (the last 0.2 mm of the
    approach lowered M while the base was held); with the pose share alone as the test (g . v_r >= 0) the hold
    rarely engaged and saved little base travel. Measured with the condition (examples/compare_rmrc_qp.py's far
    reaches and 64 more per robot): wherever RMRC's path stays inside the joint limits the base travels no further
    than RMRC's (up to 16 % less; one Panda reach 21 um further over 0.34 m), at the same minimum arm manipulability
    within 1e-6.

    A heavy near-target cost (cost_near 0.5 over distance 0.15 m) makes fine corrections arm-only without locking
    the base, but the arm then stretches through the last 15 cm (the minimum arm manipulability fell from about
    RMRC's 0.10 to 0.065 on the far reaches); the package makes its fine moves arm-only by locking the base
    instead (LockedJoints), as the source system did.
    """

    role = "regularizer"
    cost_near = Setting(lambda name, v: positive(name, v, allow_zero=True), "metric weight at the target [see above]")
    cost_far = Setting(lambda name, v: positive(name, v, allow_zero=True), "metric weight far from the target")
    distance = Setting(positive, "distance scale of the near/far blend [m]")
    null_cost = Setting(lambda name, v: positive(name, v, allow_zero=True),
                        "weight of the base's share of the null-space motion [see above]")
    hold_cost = Setting(lambda name, v: positive(name, v, allow_zero=True),
                        "null-space weight of the base once on a still target [see above]")
    hold_distance = Setting(positive, "position error below which the hold takes over [m]")

    def __init__(self, robot: RobotModel, frame_task: FrameTask | None = None, cost_near: float = 0.0,
                 cost_far: float = 0.0, distance: float = 0.15, null_cost: float = 0.0, hold_cost: float = 1e-2,
                 hold_distance: float = 2e-4) -> None:
        if robot.base is None:
            raise ConfigError("BaseTask needs a robot with a mobile base (base='differential' or 'holonomic')")
        self.size = robot.n_base
        super().__init__(cost_far, gain=0.0)       # the cost setter: a uniform weight, cost_near = cost_far
        self.cost_near = cost_near
        self.distance = distance
        self.frame_task = frame_task
        self.null_cost = null_cost
        self.hold_cost = hold_cost
        self.hold_distance = hold_distance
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

    def null_weight(self, robot: RobotModel, kin: Kinematics, W: np.ndarray | None = None,
                    H2: np.ndarray | None = None, c2: np.ndarray | None = None, measure: str = "arm") -> float:
        """w_null of this tick (see the class docstring): a pure function of the kinematics, the target, the metric
        W (default: uniform) and the secondary objective so far (H2, c2; default: none). ``measure``: the
        manipulability the climb climbs ("arm" or "whole_body")."""
        ft = self.frame_task
        if ft is None or ft.target is None or np.any(ft.twist):
            return self.null_cost
        Td, T = ft.target, kin.T
        d2 = (Td[0, 3] - T[0, 3]) ** 2 + (Td[1, 3] - T[1, 3]) ** 2 + (Td[2, 3] - T[2, 3]) ** 2
        hold = (self.hold_cost - self.null_cost) * math.exp(-d2 / self.hold_distance ** 2)
        if hold == 0.0:
            return self.null_cost
        nv = robot.nv
        W = np.eye(nv) if W is None else W
        D = W + (np.zeros((nv, nv)) if H2 is None else H2)
        D[np.arange(self.size), np.arange(self.size)] += self.null_cost + hold
        c2 = np.zeros(nv) if c2 is None else c2
        J = ft.jacobian(robot, kin)
        try:
            X = np.linalg.solve(W, J.T)                    # the pose rate's share of the command
            v_r = X @ np.linalg.solve(J @ X, ft.rate(ft.error(robot, kin)))
            Dc, DJ = np.linalg.solve(D, c2), np.linalg.solve(D, J.T)   # the held null-space share
            u = -(Dc - DJ @ np.linalg.solve(J @ DJ, J @ Dc))
        except np.linalg.LinAlgError:
            return self.null_cost
        _, g = robot.manipulability_and_gradient(kin, measure == "arm")
        return self.null_cost + (hold if float(g @ (kin.B @ (v_r + u))) >= 0.0 else 0.0)

    def accumulate_null_space(self, robot: RobotModel, kin: Kinematics, H2: np.ndarray, c2: np.ndarray,
                              W: np.ndarray | None = None, measure: str = "arm") -> None:
        """H2[base, base] += w_null: a term of the secondary objective, which the controller projects into the
        pose task's null space (W: the controller's metric; H2, c2 hold the other secondary terms; measure: the
        climb's)."""
        w = self.null_weight(robot, kin, W, H2, c2, measure)
        for i in range(self.size):
            H2[i, i] += w

    def accumulate(self, robot: RobotModel, kin: Kinematics, H: np.ndarray, c: np.ndarray) -> None:
        """H[base, base] += cost (J is the base inputs' selection; the error is zero, so c is unchanged)."""
        w = self.current_cost(kin)
        for i in range(self.size):
            H[i, i] += w

    def error(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self._e

    def jacobian(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self._J
