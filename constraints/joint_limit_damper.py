"""JointLimitDamper: a velocity damper that keeps every arm joint inside its position limits."""

from __future__ import annotations

import numpy as np
from numba import njit
from wbc.constraints.constraint import Constraint, ConstraintTerm, TickContext

from wbc.errors import ConfigError
from wbc.geometry.validation import positive
from wbc.model.robot_model import Kinematics, RobotModel
from wbc.settings import Setting


@njit(cache=True)
def damper_bounds_sparse(q: np.ndarray, q_min: np.ndarray, q_max: np.ndarray, rho_i: np.ndarray,
                         rho_s: np.ndarray, eta: np.ndarray, offset: int, lo_idx: np.ndarray, lo_val: np.ndarray,
                         hi_idx: np.ndarray, hi_val: np.ndarray, counts: np.ndarray) -> None:
    """Velocity-damper bounds of the joints q (:class:`JointLimitDamper`), only for the joints within their
    influence distance: input indices (offset + joint) and values of the active lower and upper bounds;
    counts = (n_lower, n_upper). rho_i, rho_s, eta are per joint, in each joint's own units (rad or m)."""
    n_lo = 0
    n_hi = 0
    for i in range(q.shape[0]):
        k = eta[i] / (rho_i[i] - rho_s[i])
        d_lo = q[i] - q_min[i]
        d_hi = q_max[i] - q[i]
        if d_lo <= rho_i[i]:
            lo_idx[n_lo] = offset + i
            lo_val[n_lo] = -k * (d_lo - rho_s[i])
            n_lo += 1
        if d_hi <= rho_i[i]:
            hi_idx[n_hi] = offset + i
            hi_val[n_hi] = k * (d_hi - rho_s[i])
            n_hi += 1
    counts[0] = n_lo
    counts[1] = n_hi


def _check(name: str, rho_i: float, rho_s: float, eta: float, unit: str) -> tuple[float, float, float]:
    if not (np.isfinite(rho_i) and np.isfinite(rho_s) and 0.0 <= rho_s < rho_i):
        raise ConfigError(f"need 0 <= rho_s < rho_i [{unit}] for {name} joints; got rho_s={rho_s}, rho_i={rho_i}")
    if not (np.isfinite(eta) and eta > 0):
        raise ConfigError(f"eta [{unit}/s] for {name} joints must be positive and finite; got {eta}")
    return float(rho_i), float(rho_s), float(eta)


class JointLimitDamper(ConstraintTerm):
    """Velocity damper (Faverjon and Tournassoud) on each arm joint, as bounds on its rate.

    With d = q - q_min the distance to the lower limit, when d <= rho_i (the influence distance)::

        -qdot <= eta (d - rho_s) / (rho_i - rho_s)

    so the joint may approach the limit at eta at the edge of the influence zone, at zero speed at the safety
    distance rho_s, and is pushed back out inside it. The same holds at the upper limit with d = q_max - q.
    The distances and the speed are in each joint's own units: for revolute joints ``rho_i`` [rad] (default 0.15),
    ``rho_s`` [rad] (0.02) and ``eta`` [rad/s] (1.0); for prismatic joints ``rho_i_linear`` [m] (0.03),
    ``rho_s_linear`` [m] (0.004) and ``eta_linear`` [m/s] (0.2), about what the revolute values give at the tip of
    a 0.2 m lever. The largest step towards a limit in one tick is eta dt (d - rho_s) / (rho_i - rho_s) < d - rho_s
    for any dt < (rho_i - rho_s) / eta, so one tick never crosses a limit (checked against the control period).
    Joints farther than rho_i from both limits, and joints without finite limits, produce no bound (inactive).
    """

    priority = 2
    rho_i = Setting(lambda n, v: positive(n, v), "influence distance of revolute joints [rad]")
    rho_s = Setting(lambda n, v: positive(n, v, allow_zero=True), "safety distance of revolute joints [rad]")
    eta = Setting(lambda n, v: positive(n, v), "approach speed of revolute joints [rad/s]")
    rho_i_linear = Setting(lambda n, v: positive(n, v), "influence distance of prismatic joints [m]")
    rho_s_linear = Setting(lambda n, v: positive(n, v, allow_zero=True), "safety distance of prismatic joints [m]")
    eta_linear = Setting(lambda n, v: positive(n, v), "approach speed of prismatic joints [m/s]")

    def __init__(self, rho_i: float = 0.15, rho_s: float = 0.02, eta: float = 1.0, rho_i_linear: float = 0.03,
                 rho_s_linear: float = 0.004, eta_linear: float = 0.2) -> None:
        self.rho_i, self.rho_s, self.eta = _check("revolute", rho_i, rho_s, eta, "rad")
        self.rho_i_linear, self.rho_s_linear, self.eta_linear = _check("prismatic", rho_i_linear, rho_s_linear,
                                                                       eta_linear, "m")
        self._cache: tuple | None = None
        self._params: tuple | None = None
        self._inactive = Constraint("joint_limit_damper", 0)

    def per_joint(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rho_i, rho_s, eta) for each arm joint of ``robot`` in its own units; the same arrays while neither the
        robot nor the settings change (the fast path compares them by identity)."""
        key = (id(robot), self.rho_i, self.rho_s, self.eta, self.rho_i_linear, self.rho_s_linear, self.eta_linear)
        if self._params is None or self._params[0] != key:
            _check("revolute", self.rho_i, self.rho_s, self.eta, "rad")     # the pairs, once they are all set
            _check("prismatic", self.rho_i_linear, self.rho_s_linear, self.eta_linear, "m")
            linear = ~robot.revolute[robot.arm_idx]
            arrays = tuple(np.where(linear, lin, rot) for lin, rot in
                           ((self.rho_i_linear, self.rho_i), (self.rho_s_linear, self.rho_s),
                            (self.eta_linear, self.eta)))
            self._params = (key, arrays)
        return self._params[1]

    def compute(self, robot: RobotModel, kin: Kinematics, ctx: TickContext) -> Constraint:
        rho_i, rho_s, eta = self.per_joint(robot)
        worst = float(np.min((rho_i - rho_s) / eta)) if len(eta) else np.inf
        if ctx.dt >= worst:
            raise ConfigError(f"dt={ctx.dt} s is too long for the damper: need dt < (rho_i - rho_s) / eta = "
                              f"{worst} s")
        key = id(robot)
        if self._cache is None or self._cache[0] != key:
            n = len(robot.arm_idx)
            self._cache = (key, np.ascontiguousarray(robot.q_min[robot.arm_idx]),
                           np.ascontiguousarray(robot.q_max[robot.arm_idx]),
                           np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros(n, dtype=np.int64), np.zeros(n),
                           np.zeros(2, dtype=np.int64))
        _, q_min, q_max, lo_i, lo_v, hi_i, hi_v, counts = self._cache
        q_arm = kin.q[robot.arm_idx]
        damper_bounds_sparse(q_arm, q_min, q_max, rho_i, rho_s, eta, robot.n_base, lo_i, lo_v, hi_i, hi_v,
                                     counts)
        n_lo, n_hi = int(counts[0]), int(counts[1])
        if n_lo == 0 and n_hi == 0:
            return self._inactive
        con = Constraint("joint_limit_damper", robot.nv)
        con.lb_idx, con.lb_val, con.ub_idx, con.ub_val = lo_i[:n_lo], lo_v[:n_lo], hi_i[:n_hi], hi_v[:n_hi]
        return con
