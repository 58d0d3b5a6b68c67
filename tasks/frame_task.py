"""FrameTask: drive a frame (the end-effector by default) to a target pose."""

from __future__ import annotations

import math

import numpy as np
from wbc.tasks.task import Task, as_cost

from wbc.control import kernels
from wbc.errors import ConfigError
from wbc.geometry.pose_error import check_target, check_twist
from wbc.geometry.validation import positive
from wbc.model.robot_model import Kinematics, RobotModel
from wbc.settings import Setting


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
    M_J = sqrt(det(J J^T)) < M_0, else 0): the QPController's projected hierarchy adds lambda^2 I to the objective;
    elsewhere the pose task is undamped, as RMRC's is.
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
        cost = np.concatenate([as_cost("position_cost", position_cost, 3),
                               as_cost("orientation_cost", orientation_cost, 3)])[self._rows]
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
        kernels.pose_error(kin.T, self.target, self._e)
        return self._e

    def error(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self.full_error(kin)[self._rows]

    def jacobian(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return kin.J[self._rows]

    def rate(self, e: np.ndarray) -> np.ndarray:
        r = np.multiply(e, self.gain, out=self._r[: len(e)])
        if self._rows.start == 0:   # the linear part is capped at max_lin_speed
            speed = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
            if speed > self.max_lin_speed:
                r[:3] *= self.max_lin_speed / speed
        r += self.twist[self._rows]
        return r
