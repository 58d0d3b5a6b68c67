"""The Task base: subclasses give an error and its Jacobian; the base weighs, damps and returns an Objective.

A task has an error e(q) (desired minus current, shape (m,)) and a Jacobian J (m, nv) of the *current* quantity
with respect to the control inputs, so that de/dt = -J v. The base class turns them into the weighted least-squares
objective (template method)::

    minimise 1/2 || W^1/2 (J v - r(e)) ||^2 + 1/2 mu ||v||^2,   r(e) = gain e [1/s],  mu = lm_damping e^T W e

    H = J^T W J + mu I,   c = -J^T W r(e)

W = diag(cost) weighs the task's rows; the Levenberg-Marquardt term mu (zero by default) regularises the task when
its error is large and vanishes at convergence, so it never biases the fixed point. A satisfied task (e = 0)
contributes no linear term, hence asks for no motion. :func:`accumulate_weighted` is that sum, compiled.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numba import njit
from wbc.tasks.objective import Objective

from wbc.geometry.validation import cost_vector, nonnegative
from wbc.model.robot_model import Kinematics, RobotModel
from wbc.settings import bump


@njit(cache=True)
def accumulate_weighted(J: np.ndarray, cost: np.ndarray, r: np.ndarray, mu: float, H: np.ndarray,
                        c: np.ndarray) -> None:
    """H += J^T W J + mu I and c -= J^T W r, with W = diag(cost): a least-squares task added into the sums."""
    m, n = J.shape
    for a in range(n):
        for b in range(a, n):
            s = 0.0
            for k in range(m):
                s += J[k, a] * cost[k] * J[k, b]
            H[a, b] += s
            if b != a:
                H[b, a] += s
        H[a, a] += mu
        s = 0.0
        for k in range(m):
            s += J[k, a] * cost[k] * r[k]
        c[a] -= s


class Task(ABC):
    """A weighted least-squares objective on the control inputs (see the module docstring)."""

    #: number of error rows; set by subclasses
    size: int = 0
    #: how a controller with a hierarchy combines the task: "primary" (pose tasks), "secondary" (posture,
    #: manipulability: projected into the primary's null space) or "regularizer" (damping, base weight: the
    #: metric of that projection). See QPController(hierarchy=...).
    role: str = "primary"

    def __init__(self, cost: float | np.ndarray = 1.0, gain: float = 1.0, lm_damping: float = 0.0) -> None:
        self.cost = cost
        self.gain = gain
        self.lm_damping = lm_damping

    # The public settings are validated whenever they are set, so that they can be changed between ticks (a scalar
    # cost becomes a vector of the task's size); each assignment advances wbc.settings.revision(), which tells the
    # compiled fast path to repack.
    @property
    def cost(self) -> np.ndarray:
        """(size,) non-negative row weights W = diag(cost); set a scalar or a vector of the task's size."""
        return self._cost

    @cost.setter
    def cost(self, value: float | np.ndarray) -> None:
        self._cost = cost_vector(f"{type(self).__name__}.cost", value, self.size)
        bump()

    @property
    def gain(self) -> float:
        """Rate gain [1/s] of r(e) = gain e."""
        return self._gain

    @gain.setter
    def gain(self, value: float) -> None:
        self._gain = nonnegative(f"{type(self).__name__}.gain", value)
        bump()

    @property
    def lm_damping(self) -> float:
        """Levenberg-Marquardt factor of mu = lm_damping e^T W e (0: none)."""
        return self._lm_damping

    @lm_damping.setter
    def lm_damping(self, value: float) -> None:
        self._lm_damping = nonnegative(f"{type(self).__name__}.lm_damping", value)
        bump()

    @abstractmethod
    def error(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        """(size,) error, desired minus current."""

    @abstractmethod
    def jacobian(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        """(size, nv) Jacobian of the current quantity with respect to the control inputs (de/dt = -J v)."""

    def rate(self, e: np.ndarray) -> np.ndarray:
        """Desired rate of the current quantity, r(e) = gain e (subclasses may saturate it)."""
        return self.gain * e

    def accumulate(self, robot: RobotModel, kin: Kinematics, H: np.ndarray, c: np.ndarray) -> None:
        """Add this task's objective into the running sums H (nv, nv) and c (nv,) (the controller's hot path)."""
        e = self.error(robot, kin)
        J = self.jacobian(robot, kin)
        mu = self.lm_damping * float(e @ (self.cost * e)) if self.lm_damping > 0.0 else 0.0
        accumulate_weighted(J, self.cost, self.rate(e) if self.gain > 0.0 else e, mu, H, c)

    def objective(self, robot: RobotModel, kin: Kinematics) -> Objective:
        """The weighted, damped least-squares objective of this task at the current kinematics."""
        obj = Objective.zeros(robot.nv)
        self.accumulate(robot, kin, obj.H, obj.c)
        return obj

    def __repr__(self) -> str:
        return f"{type(self).__name__}(cost={self.cost.tolist()}, gain={self.gain})"
