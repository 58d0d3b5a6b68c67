"""FrameTask: drive a frame (the end-effector by default) to a target pose."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from wbc.tasks.task import Task

from wbc.errors import ConfigError
from wbc.geometry.pose_error import check_target, check_twist, pose_error_into
from wbc.geometry.validation import cost_vector, positive
from wbc.model.manipulability import nh_damping, sqrt_det_gram_ws
from wbc.model.robot_model import Kinematics, RobotModel
from wbc.settings import Setting


@njit(cache=True)
def pose_rate(e: np.ndarray, k_lin: float, k_ang: float, max_lin: float, ff: np.ndarray, first: int,
              r: np.ndarray) -> None:
    """The pose law's desired rate r = K e + ff, over rows first .. first + len(e) - 1 of [linear; angular]:
    K = k_lin [1/s] on the linear rows and k_ang [1/s] on the angular ones, the linear part of K e capped at
    ``max_lin`` [m/s] (when the rows hold it: first == 0 and at least 3 rows), then the target's feed-forward twist
    ff (the same rows) added. FrameTask, the compiled default build and RMRC all take their rate from here."""
    m = e.shape[0]
    for i in range(m):
        r[i] = (k_lin if first + i < 3 else k_ang) * e[i]
    if first == 0 and m >= 3:
        speed = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
        if speed > max_lin:
            for i in range(3):
                r[i] *= max_lin / speed
    for i in range(m):
        r[i] += ff[i]


@njit(cache=True)
def singular_damping(J: np.ndarray, lam_max2: float, m0: float, G: np.ndarray, L: np.ndarray) -> float:
    """The damping lambda^2 of the pose task's pseudo-inverse near its singularities, RMRC's rule:
    lam_max2 (1 - (M_J / m0)^2) when M_J = sqrt(det(J J^T)) < m0, else 0
    (:func:`wbc.model.manipulability.nh_damping`); 0 when lam_max2 or m0 is not positive. Work arrays G, L (r, r)."""
    if lam_max2 <= 0.0 or m0 <= 0.0:
        return 0.0
    return nh_damping(sqrt_det_gram_ws(J, G, L), lam_max2, m0)


@njit(cache=True)
def singular_damping_bounded(J: np.ndarray, lam_max2: float, m0: float, factored: bool, Lw: np.ndarray,
                             w: np.ndarray, G: np.ndarray, L: np.ndarray) -> float:
    """:func:`singular_damping`, with M_J computed only when a lower bound of it does not already reach m0: with
    ``factored``, Lw is the Cholesky factor of J W^-1 J^T for the diagonal metric W = diag(w), and
    M_J >= det(Lw) min(w)^(r/2). Lw may be G or L (it is read before they are written)."""
    if lam_max2 <= 0.0:
        return 0.0
    bound = 0.0
    if factored:
        bound = 1.0
        wmin = w[0]
        for i in range(w.shape[0]):
            wmin = min(wmin, w[i])
        for i in range(Lw.shape[0]):
            bound *= Lw[i, i] * math.sqrt(wmin)
    if bound < m0:
        return singular_damping(J, lam_max2, m0, G, L)
    return 0.0


class FrameTask(Task):
    """Pose of the end-effector frame: e = [p_d - p; e_o] in world axes, J = the whole-body Jacobian.

    e_o is the quaternion orientation error of SPEC 4 (magnitude sin(angle), see wbc.geometry.rotations); the desired
    rate is gain e with its linear part capped at ``max_lin_speed`` [m/s] so far targets are approached at a bounded
    speed, plus the target's own twist when one is given (feed-forward: a moving target is then tracked without the lag
    |twist| / gain of the proportional law alone).
    Costs: ``position_cost`` [1/m^2] and ``orientation_cost`` [1/rad^2], scalars or 3-vectors (world axes).
    Rows with zero cost (e.g. PositionTask's orientation) are kept but weigh nothing.

    ``singular_damping`` (lambda_max, default 0.05) and ``singular_threshold`` (M_0, default 0.02) damp the pose
    task's pseudo-inverse near its singularities as RMRC does (lambda^2 = lambda_max^2 (1 - (M_J / M_0)^2) when
    M_J = sqrt(det(J J^T)) < M_0, else 0, :func:`singular_damping`): the QPController's projected hierarchy adds
    lambda^2 P^T P to the objective (P = I - N, the pose task's range-space projector); elsewhere the pose task is
    undamped, as RMRC's is. The desired rate is :func:`pose_rate`, which RMRC and the compiled default build use too.
    """

    size = 6
    _rows = slice(0, 6)
    max_lin_speed = Setting(positive, "cap on the linear part of the pose rate [m/s]")
    singular_damping = Setting(lambda name, v: positive(name, v, allow_zero=True),
                               "lambda_max of the damping near singularities [see above]")
    singular_threshold = Setting(positive, "M_0 below which the damping starts [see above]")

    def __init__(self, target: np.ndarray | None = None, position_cost: float | np.ndarray = 1.0,
                 orientation_cost: float | np.ndarray = 1.0, gain: float = 4.0, max_lin_speed: float = 0.5,
                 lm_damping: float = 0.0, singular_damping: float = 0.05,
                 singular_threshold: float = 0.02) -> None:
        cost = np.concatenate([cost_vector("position_cost", position_cost, 3),
                               cost_vector("orientation_cost", orientation_cost, 3)])[self._rows]
        super().__init__(cost, gain, lm_damping)
        self.max_lin_speed = max_lin_speed
        self.singular_damping = singular_damping
        self.singular_threshold = singular_threshold
        self.target: np.ndarray | None = None if target is None else check_target(target)
        self._e = np.zeros(6)
        self._r = np.zeros(6)
        self.twist = np.zeros(6)

    def set_target(self, target: np.ndarray, twist: np.ndarray | None = None) -> None:
        """Set the world target pose T_world_ee (4, 4) and, for a moving target, its feed-forward twist [v; w] (6,)
        in world axes [m/s; rad/s] (None: a still target). Raises wbc.TargetError if malformed or not finite."""
        self.target = check_target(target)
        check_twist(twist, self.twist)

    def full_error(self, kin: Kinematics) -> np.ndarray:
        """(6,) pose error of the frame to the target (position [m], orientation sin(angle) about a world axis)."""
        if self.target is None:
            raise ConfigError(f"{type(self).__name__} has no target: call set_target(T_world_ee) first")
        pose_error_into(kin.T, self.target, self._e)
        return self._e

    def error(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self.full_error(kin)[self._rows]

    def jacobian(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return kin.J[self._rows]

    def rate(self, e: np.ndarray) -> np.ndarray:
        """r = gain e with its linear part capped at max_lin_speed, plus the target's twist (:func:`pose_rate`)."""
        r = self._r[: len(e)]
        pose_rate(e, self.gain, self.gain, self.max_lin_speed, self.twist[self._rows], self._rows.start, r)
        return r
