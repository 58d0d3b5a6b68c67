"""CartesianBound: keep a frame's position inside an axis-aligned world box, as linear inequalities."""

from __future__ import annotations

import numpy as np
from wbc.constraints.constraint import Constraint, ConstraintTerm, TickContext

from wbc.errors import ConfigError
from wbc.model.robot_model import Kinematics, RobotModel


class CartesianBound(ConstraintTerm):
    """lower <= p <= upper for the end-effector position p [m] (world axes), as a Cartesian velocity damper:

        J_p,k v <= gain (upper_k - p_k),     -J_p,k v <= gain (p_k - lower_k)

    gain [1/s] sets how fast the frame may close on a face (the allowed speed shrinks linearly to zero at the face,
    so the bound is approached exponentially and never crossed by more than the linearisation error). A face farther
    than ``activation`` [m] gives no row. Use +-inf in lower/upper for an unbounded axis.
    """

    priority = 2
    rows_only = True        # inequality rows alone: the compiled default build takes it

    def __init__(self, lower: np.ndarray, upper: np.ndarray, gain: float = 20.0, activation: float = 0.05) -> None:
        lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        if lo.shape != (3,) or hi.shape != (3,) or np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo >= hi):
            raise ConfigError(f"lower and upper must be 3-vectors with lower < upper; got {lower!r}, {upper!r}")
        if not (np.isfinite(gain) and gain > 0 and np.isfinite(activation) and activation > 0):
            raise ConfigError("gain [1/s] and activation [m] must be positive and finite")
        self.lower, self.upper, self.gain, self.activation = lo, hi, float(gain), float(activation)

    def compute(self, robot: RobotModel, kin: Kinematics, ctx: TickContext) -> Constraint:
        p = kin.T[:3, 3]
        Jp = kin.J[:3]
        d_hi, d_lo = self.upper - p, p - self.lower
        rows_hi, rows_lo = d_hi <= self.activation, d_lo <= self.activation
        if not (rows_hi.any() or rows_lo.any()):
            return Constraint("cartesian_bound", robot.nv)
        G = np.vstack([Jp[rows_hi], -Jp[rows_lo]])
        h = np.concatenate([self.gain * d_hi[rows_hi], self.gain * d_lo[rows_lo]])
        return Constraint("cartesian_bound", robot.nv, G=G, h=h)
