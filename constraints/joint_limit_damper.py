"""JointLimitDamper: a velocity damper that keeps every arm joint inside its position limits."""

from __future__ import annotations

import numpy as np

from wbc import kernels
from wbc.errors import ConfigError
from wbc.robot_model import Kinematics, RobotModel

from .constraint import Constraint, ConstraintTerm, TickContext


class JointLimitDamper(ConstraintTerm):
    """Velocity damper (Faverjon and Tournassoud) on each arm joint, as bounds on its rate.

    With d = q - q_min the distance to the lower limit, when d <= rho_i (the influence distance)::

        -qdot <= eta (d - rho_s) / (rho_i - rho_s)

    so the joint may approach the limit at eta [rad/s] at the edge of the influence zone, at zero speed at the
    safety distance rho_s, and is pushed back out inside it. The same holds at the upper limit with
    d = q_max - q. Defaults: rho_i = 0.15 rad, rho_s = 0.02 rad, eta = 1.0 rad/s. The largest step towards a limit
    in one tick is eta dt (d - rho_s) / (rho_i - rho_s) < d - rho_s for any dt < (rho_i - rho_s) / eta, so one tick
    never crosses a limit (checked against the control period when rows are computed).
    Joints farther than rho_i from both limits produce no bound (inactive).
    """

    priority = 2

    def __init__(self, rho_i: float = 0.15, rho_s: float = 0.02, eta: float = 1.0) -> None:
        if not (np.isfinite(rho_i) and np.isfinite(rho_s) and 0.0 <= rho_s < rho_i):
            raise ConfigError(f"need 0 <= rho_s < rho_i [rad]; got rho_s={rho_s}, rho_i={rho_i}")
        if not (np.isfinite(eta) and eta > 0):
            raise ConfigError(f"eta [rad/s] must be positive and finite; got {eta}")
        self.rho_i, self.rho_s, self.eta = float(rho_i), float(rho_s), float(eta)
        self._cache: tuple | None = None
        self._inactive = Constraint("joint_limit_damper", 0)

    def compute(self, robot: RobotModel, kin: Kinematics, ctx: TickContext) -> Constraint:
        if ctx.dt * self.eta >= self.rho_i - self.rho_s:
            raise ConfigError(f"dt={ctx.dt} s is too long for the damper: need dt < (rho_i - rho_s) / eta = "
                              f"{(self.rho_i - self.rho_s) / self.eta} s")
        key = id(robot)
        if self._cache is None or self._cache[0] != key:
            n = len(robot.arm_idx)
            self._cache = (key, np.ascontiguousarray(robot.q_min[robot.arm_idx]),
                           np.ascontiguousarray(robot.q_max[robot.arm_idx]),
                           np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros(n, dtype=np.int64), np.zeros(n),
                           np.zeros(2, dtype=np.int64))
        _, q_min, q_max, lo_i, lo_v, hi_i, hi_v, counts = self._cache
        q_arm = kin.q[robot.arm_idx]
        kernels.damper_bounds_sparse(q_arm, q_min, q_max, self.rho_i, self.rho_s, self.eta, robot.n_base, lo_i, lo_v,
                                     hi_i, hi_v, counts)
        n_lo, n_hi = int(counts[0]), int(counts[1])
        if n_lo == 0 and n_hi == 0:
            return self._inactive
        con = Constraint("joint_limit_damper", robot.nv)
        con.lb_idx, con.lb_val, con.ub_idx, con.ub_val = lo_i[:n_lo], lo_v[:n_lo], hi_i[:n_hi], hi_v[:n_hi]
        return con
