"""ManipulabilityTask: climb the whole-body manipulability M = sqrt(det(J J^T)) (a linear cost on its gradient)."""

from __future__ import annotations

import numpy as np
from numba import njit
from wbc.tasks.task import Task

from wbc.errors import ConfigError
from wbc.model.robot_model import Kinematics, RobotModel
from wbc.settings import Setting


@njit(cache=True)
def accumulate_linear(B: np.ndarray, g: np.ndarray, scale: float, out: np.ndarray) -> None:
    """out = scale B^T g: the gradient g of a scalar over q mapped to the control inputs (qdot = B v), scaled."""
    n, m = B.shape
    for j in range(m):
        s = 0.0
        for i in range(n):
            s += B[i, j] * g[i]
        out[j] = scale * s


def _at_least_one(name: str, value) -> int:
    try:
        n = int(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a whole number of ticks >= 1; got {value!r}") from None
    if n < 1 or n != value:
        raise ConfigError(f"{name} must be a whole number of ticks >= 1; got {value!r}")
    return n


def _measure(name: str, value) -> str:
    if value not in ManipulabilityTask.MEASURES:
        raise ConfigError(f"unknown manipulability measure {value!r}; valid: {', '.join(ManipulabilityTask.MEASURES)}")
    return value


class ManipulabilityTask(Task):
    """Linear cost c = -cost B^T grad_q M: the QP form of RMRC's null-space climb qdot0 = k grad M.

    The gradient is taken with respect to q (analytic, wbc.model.manipulability) and mapped to the control inputs by
    B(q)^T. The cost acts on the whole body: while the arm climbs, the pose task makes the base carry the reach
    (as the arm would stretch, the base drives closer).

    ``measure`` chooses which manipulability is climbed. "arm" (default) is that of the arm's own Jacobian, the
    quantity that says whether the arm is well-conditioned; it does not depend on the base pose. "whole_body" is
    that of the whole-body Jacobian [J_base J_arm]; its base columns grow with the lever arm from the base to the
    end-effector, so it peaks with the arm more stretched than the arm's own measure does, and stays high at the
    arm's own singularities, which the base columns fill in.
    With no quadratic term the climb's rate is the cost over the null-space curvature the other terms give (the
    damping, plus any posture or base null-space weight): with QPController's defaults 2e-5 / 1e-5 = 2, RMRC's
    k_null, so that the QP's climb is RMRC's.

    ``refresh`` > 1 recomputes the gradient every ``refresh`` ticks and reuses it in between (a slow secondary
    objective); the default 1 recomputes it every tick.

    For the template's error (desired minus current) the desired value is taken as 0, so error = -M and the
    Jacobian is dM/dv (1 row); the finite-difference test checks that pair. The objective itself is the linear
    climb, not a least-squares fit (:func:`accumulate_linear`, which the compiled default build calls too).
    """

    role = "secondary"

    size = 1

    MEASURES = ("arm", "whole_body")
    refresh = Setting(lambda name, v: _at_least_one(name, v), "ticks between gradient refreshes (1: every tick)")
    measure = Setting(lambda name, v: _measure(name, v), '"arm" (the arm\'s own Jacobian) or "whole_body"')

    @property
    def arm_only(self) -> bool:
        """Whether the measure is the arm's own manipulability."""
        return self._measure == "arm"

    def __init__(self, cost: float = 2e-5, measure: str = "arm", refresh: int = 1) -> None:
        super().__init__(cost, gain=1.0)
        self.measure = measure
        self.refresh = refresh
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
        return np.array([-self.value])

    def jacobian(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self.gradient(robot, kin)[None, :]

    def accumulate(self, robot: RobotModel, kin: Kinematics, H: np.ndarray, c: np.ndarray) -> None:
        """c -= cost B^T grad_q M (no quadratic term), the gradient refreshed every ``refresh`` ticks."""
        if self._c is None or self._c.shape != c.shape:
            self._c = np.zeros_like(c)
            self._tick = 0
        if self._tick % self.refresh == 0:
            M, g = robot.manipulability_and_gradient(kin, self.arm_only)
            self.value = M
            accumulate_linear(kin.B, g, -self.cost[0], self._c)
        self._tick += 1
        c += self._c
