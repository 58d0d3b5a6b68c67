"""The baseline: resolved-motion rate control with a damped pseudo-inverse and a null-space manipulability climb.

Each tick (SPEC 4)::

    x_dot = K e + t_d                 e = [p_d - p; e_o], K = diag(k_lin I3, k_ang I3) [1/s], linear part capped;
                                      t_d the target's twist when it moves (feed-forward, optional)
    J+    = J^T (J J^T + lambda^2 I)^-1          one 6x6 Cholesky solve (compiled), no SVD
    v     = J+ x_dot + k_null (I - J+ J) B^T grad_q M

with J the whole-body Jacobian over the control inputs (base inputs, then arm joints) and B^T grad_q M the
manipulability gradient in input space. By default M is the arm's own manipulability (``manipulability="arm"``):
the base columns of the whole-body Jacobian grow with the lever arm from base to end-effector, so the whole-body
measure (``"whole_body"``) rewards a more stretched arm (see wbc.tasks.ManipulabilityTask).
The damping grows only near singularities of the Jacobian being inverted (Nakamura-Hanafusa):
lambda^2 = lambda_max^2 (1 - (M_J / M_0)^2) when M_J < M_0, else 0, with M_J = sqrt(det(J J^T)). The command is
scaled down uniformly (direction kept) so that every input respects its velocity limit. ``lock_base=True`` removes
the base columns (arm-only fine moves): the base inputs are then exactly zero.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from wbc.errors import ConfigError
from wbc.geometry.linalg import cho_solve, cholesky, gram
from wbc.geometry.pose_error import check_target, check_twist, pose_error_into
from wbc.geometry.validation import positive
from wbc.model.manipulability import nh_damping, sqrt_det_gram
from wbc.model.robot_model import RobotModel
from wbc.tasks.frame_task import pose_rate
from wbc.tasks.manipulability_task import accumulate_linear


def pose_law_gains(dt: float, k_lin: float, k_ang: float, max_lin_speed: float, k_null: float
                   ) -> tuple[float, float, float, float, float]:
    """Validated (dt [s], k_lin [1/s], k_ang [1/s], max_lin_speed [m/s], k_null) of the RMRC pose law."""
    return (positive("dt", dt), positive("k_lin", k_lin), positive("k_ang", k_ang),
            positive("max_lin_speed", max_lin_speed), positive("k_null", k_null, allow_zero=True))


def scale_to_limits(v: np.ndarray, v_max: np.ndarray) -> np.ndarray:
    """v scaled down uniformly (direction kept) so that |v_i| <= v_max_i for every i; v itself if already within."""
    ratio = float(np.max(np.abs(v) / v_max))
    if ratio > 1.0:
        v *= 1.0 / ratio
    return v


@njit(cache=True)
def damped_pinv_step(J: np.ndarray, xdot: np.ndarray, g: np.ndarray, k_null: float, lam_max2: float, m0: float,
                     out: np.ndarray) -> float:
    """RMRC's damped solve; returns M_J = sqrt(det(J J^T)) of the Jacobian being inverted.

    out = J^T A^-1 xdot + k_null (g - J^T A^-1 J g),  A = J J^T + lam2 I,
    lam2 = lam_max2 (1 - (M_J / m0)^2) when M_J < m0, else 0 (damping only near singularities).
    """
    r, n = J.shape
    L = np.zeros((r, r))
    M = sqrt_det_gram(J, L)
    lam2 = nh_damping(M, lam_max2, m0)
    A = gram(J)
    for i in range(r):
        A[i, i] += lam2 + 1e-12
    rhs = np.empty((r, 2))
    for i in range(r):
        s = 0.0
        for k in range(n):
            s += J[i, k] * g[k]
        rhs[i, 0] = xdot[i]
        rhs[i, 1] = s
    X = np.empty((r, 2))
    if not cholesky(A, L):
        out[:] = 0.0
        return M
    cho_solve(L, rhs, X)
    for i in range(n):
        s0 = 0.0
        s1 = 0.0
        for k in range(r):
            s0 += J[k, i] * X[k, 0]
            s1 += J[k, i] * X[k, 1]
        out[i] = s0 + k_null * (g[i] - s1)
    return M


@njit(cache=True)
def rmrc_command(T: np.ndarray, Td: np.ndarray, ff: np.ndarray, J: np.ndarray, g: np.ndarray, k_lin: float,
                 k_ang: float, max_lin: float, k_null: float, lam_max2: float, m0: float, v_max: np.ndarray,
                 e: np.ndarray, out: np.ndarray) -> float:
    """One RMRC command over the columns of J: pose error, capped rate K e plus the feed-forward twist ff
    (:func:`wbc.tasks.frame_task.pose_rate`), damped pseudo-inverse with the null-space climb k_null g, then a
    uniform scale into the velocity limits v_max. Writes the error into e and the command into out; returns M_J.
    The compiled form of the module docstring's law."""
    pose_error_into(T, Td, e)
    xdot = np.empty(6)
    pose_rate(e, k_lin, k_ang, max_lin, ff, 0, xdot)
    M = damped_pinv_step(J, xdot, g, k_null, lam_max2, m0, out)
    ratio = 0.0
    for i in range(out.shape[0]):
        ratio = max(ratio, abs(out[i]) / v_max[i])
    if ratio > 1.0:
        for i in range(out.shape[0]):
            out[i] /= ratio
    return M


class RMRC:
    """Damped pseudo-inverse RMRC with null-space manipulability climbing (see the module docstring).

    Parameters: ``k_lin`` [1/s] and ``k_ang`` [1/s] task gains, ``max_lin_speed`` [m/s] cap on the commanded linear
    speed, ``k_null`` gain of the manipulability climb, ``damping`` lambda_max, ``m_threshold`` M_0 below which damping
    starts, ``lock_base`` for arm-only moves.

    After each call: ``status`` ("ok"; "not run" before the first), ``last_error`` (6,) pose error,
    ``last_manipulability`` the climbed manipulability at q. Implements :class:`wbc.control.protocol.Controller`.
    """

    def __init__(self, robot: RobotModel, dt: float = 0.002, k_lin: float = 4.0, k_ang: float = 4.0,
                 max_lin_speed: float = 0.5, k_null: float = 2.0, damping: float = 0.05, m_threshold: float = 0.02,
                 lock_base: bool = False, manipulability: str = "arm") -> None:
        if not isinstance(robot, RobotModel):
            raise ConfigError(f"robot must be a wbc.RobotModel; got {type(robot).__name__}")
        self.robot = robot
        self.dt, self.k_lin, self.k_ang, self.max_lin_speed, self.k_null = pose_law_gains(dt, k_lin, k_ang,
                                                                                          max_lin_speed, k_null)
        self.damping = positive("damping", damping, allow_zero=True)
        self.m_threshold = positive("m_threshold", m_threshold)
        self.lock_base = bool(lock_base)
        if manipulability not in ("arm", "whole_body"):
            raise ConfigError(f"unknown manipulability measure {manipulability!r}; valid: arm, whole_body")
        self.manipulability = manipulability
        n0 = robot.n_base if self.lock_base else 0
        self._cols = slice(n0, robot.nv)
        self._v_cols = np.zeros(robot.nv - n0)
        self._ff = np.zeros(6)
        self._g = np.zeros(robot.nv)
        self._v_max_cols = np.ascontiguousarray(robot.v_max[self._cols])
        self.last_manipulability = 0.0
        self.last_error = np.zeros(6)
        self.status = "not run"

    @property
    def tracking_gain(self) -> float:
        """The pose law's linear rate gain k_lin [1/s] (the controller protocol's)."""
        return self.k_lin

    def velocity(self, q: np.ndarray, target: np.ndarray, twist: np.ndarray | None = None) -> np.ndarray:
        """Command v (nv,) for world target pose ``target`` (4, 4) at configuration q; finite and within limits.

        ``twist``: the target's own world twist [v; w] (6,) [m/s; rad/s] when it moves (feed-forward), else None.
        """
        robot = self.robot
        q = robot.check_q(q)
        T_d = check_target(target)
        ff = check_twist(twist, self._ff)
        kin = robot.kinematics(q)
        g = self._g
        if self.k_null > 0.0:
            M, g_q = robot.manipulability_and_gradient(kin, self.manipulability == "arm")
            accumulate_linear(kin.B, g_q, 1.0, g)
            self.last_manipulability = M
        cols = self._cols
        rmrc_command(kin.T, T_d, ff, kin.J[:, cols], g[cols], self.k_lin, self.k_ang, self.max_lin_speed, self.k_null,
                     self.damping**2, self.m_threshold, self._v_max_cols, self.last_error, self._v_cols)
        v = np.zeros(robot.nv)
        v[cols] = self._v_cols
        self.status = "ok"
        return v
