"""PostureTask: keep the arm near a reference posture (the redundancy's tie-breaker)."""

from __future__ import annotations

import numpy as np
from numba import njit
from wbc.tasks.task import Task

from wbc.errors import ConfigError
from wbc.model.robot_model import Kinematics, RobotModel


@njit(cache=True)
def accumulate_selection(offset: int, cost: np.ndarray, gain: float, e: np.ndarray, H: np.ndarray,
                         c: np.ndarray) -> None:
    """The weighted least-squares sums for a selection Jacobian J = [0 I] (inputs offset .. offset + m - 1):
    H_ii += cost_k and c_i -= cost_k gain e_k, i = offset + k. H is the (n, n) Hessian or its diagonal (n,) (the
    compiled build keeps diagonal terms as vectors)."""
    for k in range(e.shape[0]):
        i = offset + k
        if H.ndim == 1:
            H[i] += cost[k]
        else:
            H[i, i] += cost[k]
        c[i] -= cost[k] * gain * e[k]


class PostureTask(Task):
    """e = q_ref - q over the arm joints [rad], J = the selection of the arm inputs.

    The base joints are left out: a posture for the base's world position has no meaning. ``q_ref`` is a full (nq,)
    configuration (its base entries are ignored) or an arm-only vector; None takes the first q it sees.
    """

    role = "secondary"

    def __init__(self, robot: RobotModel, q_ref: np.ndarray | None = None, cost: float | np.ndarray = 1e-2,
                 gain: float = 1.0) -> None:
        self.size = len(robot.arm_idx)
        super().__init__(cost, gain)
        self.q_ref: np.ndarray | None = None
        if q_ref is not None:
            self.set_reference(robot, q_ref)
        self._J = np.zeros((self.size, robot.nv))
        self._J[:, robot.n_base:] = np.eye(self.size)

    def set_reference(self, robot: RobotModel, q_ref: np.ndarray) -> None:
        q_ref = np.asarray(q_ref, dtype=float)
        if q_ref.shape == (robot.nq,):
            q_ref = q_ref[robot.arm_idx]
        if q_ref.shape != (self.size,) or not np.all(np.isfinite(q_ref)):
            raise ConfigError(f"q_ref must be finite, of shape ({robot.nq},) or ({self.size},); got {q_ref.shape}")
        self.q_ref = q_ref.copy()

    def accumulate(self, robot: RobotModel, kin: Kinematics, H: np.ndarray, c: np.ndarray) -> None:
        """H[arm, arm] += diag(cost), c[arm] -= cost gain e: the template's sums for a selection Jacobian."""
        e = self.error(robot, kin)
        accumulate_selection(robot.n_base, self.cost, self.gain, e, H, c)

    def error(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        if self.q_ref is None:
            self.q_ref = kin.q[robot.arm_idx].copy()
        return self.q_ref - kin.q[robot.arm_idx]

    def jacobian(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self._J
