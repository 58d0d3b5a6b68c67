"""AccelerationLimit: bound how much each input may change in one tick."""

from __future__ import annotations

import numpy as np
from wbc.constraints.constraint import Constraint, ConstraintTerm, TickContext

from wbc.errors import ConfigError
from wbc.model.robot_model import Kinematics, RobotModel


class AccelerationLimit(ConstraintTerm):
    """|v_i - v_prev_i| <= a_max_i dt, with a_max [m/s^2, rad/s^2] a scalar or one value per input.

    Note: it can conflict with the joint-limit damper when a joint must be pushed back quickly; the controller
    resolves a crossed box in favour of the position-limit bounds (see QPController).
    """

    priority = 1

    def __init__(self, a_max: float | np.ndarray) -> None:
        a = np.asarray(a_max, dtype=float)
        if not (np.all(np.isfinite(a)) and np.all(a > 0)):
            raise ConfigError(f"a_max must be positive and finite; got {a_max!r}")
        self.a_max = a

    def compute(self, robot: RobotModel, kin: Kinematics, ctx: TickContext) -> Constraint:
        a = np.broadcast_to(self.a_max, (robot.nv,)) if self.a_max.ndim == 0 else self.a_max
        if a.shape != (robot.nv,):
            raise ConfigError(f"a_max has {a.shape[0]} values; the robot has {robot.nv} inputs {robot.input_names}")
        step = a * ctx.dt
        return Constraint.box("acceleration_limit", robot.nv, self._all(robot.nv), ctx.v_prev - step,
                              ctx.v_prev + step)

    def _all(self, nv: int) -> np.ndarray:
        idx = getattr(self, "_idx", None)
        if idx is None or len(idx) != nv:
            idx = self._idx = np.arange(nv)
        return idx
