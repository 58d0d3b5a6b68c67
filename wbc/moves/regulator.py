"""The force regulator of constrained moves (SPEC 6 and 7): the proportional force law as a rate.

Law. Along the regulated direction n (a linear axis of the constraint's frame, or for a magnitude such as |F_xy|
the direction of the measured force within those axes), with f_m the measured force component [N] and f_d the
constraint's bound [N], the end-effector is commanded the velocity

    v_n = k (f_m - f_d)        [m/s],   k = the constraint's ``gain`` [m/(N s)]

(for "<" and ">" regulators only while the bound is violated, and always for "="). The reference stops tracking
its own motion along n: each tick its n-component is re-based on the measured ee position and v_n is the
reference's velocity along n (fed forward to a controller that takes a twist; for one that does not, the reference
is put v_n / K_c ahead of the measured position, K_c the controller's tracking gain [1/s], which commands the same
velocity). The correction persists: when an inequality regulator lets go, the primitive continues from where the
regulator left the reference. Sign: pushing along the ee's +z into a surface reads f_z < 0; with f_d = -14 N, a
reading of -20 N gives v_z = -6 k (back off), -10 N gives +4 k (push on). The velocity may be capped
(``max_speed``).

Why a rate, not a step per tick. SPEC 6's p_cmd = kp (f_m - f_d) does not say how often the correction is applied.
The arm holds a contact through its joint servo, so the force follows the servo reference through the arm's
Cartesian stiffness K along n (here J Kq^-1 J^T at the deployed pose gives K = 1.4e4 N/m along the ee's z, the
contact itself being far stiffer): f = -K (x_ref - x_surface). Read as a position step every 2 ms tick, the loop
f_{i+1} - f_d = (1 - k K)(f_i - f_d) is stable only for k K < 2: the SPEC's 0.0015 m/N gives k K = 21 (NOTES
measured 4.5 against a 3000 N/m prototype: ejected in 49 of 50 trials). As a rate, df/dt = -K v_n = -k K (f - f_d):
a first-order loop with time constant 1 / (k K) (48 ms for k = 0.0015 m/(N s)) and a per-tick loop gain
k K dt = 0.04, far inside the discrete limit. Its real limit is the delay in the loop (the 500 Hz servo's ~50 rad/s
bandwidth, the force estimate's 8 ms low-pass filter, one tick of command latency). Measured on the plant (QP or
RMRC, arm only), a -15 N step from free space with a 4 mm gap, settling = within +-2 N and staying there, counted
from contact:

    k [m/(N s)]          0.0005  0.001  0.0015  0.003  0.005  0.006  0.008  0.010  0.012  0.0135
    settling [s]         0.49    0.21   0.15    0.084  0.044  0.042  0.062  0.14   0.22   never
    peak (estimate) [N]  -14.9   -15.5  -15.6   -17.8  -23.7  -28.1  -35.4  -59.4  -71.9  -85 (limit cycle)

The fastest settling is near k = 0.005 m/(N s) (k K about 70 1/s); from about 0.0135 (k K about 190 1/s) the tool
bounces off the surface at about 20 Hz. The overshoot of the faster gains is the impact of the free-space approach,
which runs at k |f_d| (75 mm/s at 0.005). examples/force_gain_study.py runs the SPEC's three gains. The rate form
keeps the source's gains meaningful: its 0.0015 m/N contact hold, read as 0.0015 m/(N s), is the slow, overshoot-free
end of this range; holding -14 N at it while sliding 30 mm at 10-20 mm/s measured F_z = -13.7 +- 0.4 N.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wbc.errors import ConfigError
from wbc.moves.conditions import MoveConstraint, MoveSample


class ForceRegulator:
    """One ``"regulator"`` :class:`wbc.moves.MoveConstraint` (see the module docstring)."""

    def __init__(self, spec: MoveConstraint) -> None:
        if not isinstance(spec, MoveConstraint) or spec.mode != "regulator":
            raise ConfigError(f"ForceRegulator needs a MoveConstraint with mode 'regulator'; got {spec!r}")
        self.spec = spec
        self.gain = float(spec.gain)
        self.max_speed = spec.max_speed

    def correction(self, sample: MoveSample) -> tuple[np.ndarray, float, float]:
        """(n (3,) world unit direction, v_n [m/s], measured value) of this tick; v_n = 0 while an inequality
        regulator's bound is met (then n may be zero too)."""
        value = self.spec.measure(sample)
        e = self.spec.error(value)
        if e == 0.0 and self.spec.relation != "=":
            return np.zeros(3), 0.0, value
        n = self.spec.direction(sample)
        v = self.gain * e
        if self.max_speed is not None:
            v = max(-self.max_speed, min(self.max_speed, v))
        return n, v, value


class RegulatorSet:
    """The regulators of one move, applied in order to the primitive's reference each tick.

    ``feed_forward``: the controller takes the reference's twist (then v_n is fed forward and the reference's
    n-component equals the measured one); otherwise ``tracking_gain`` [1/s] K_c places the reference v_n / K_c
    ahead. Regulators on non-orthogonal directions are applied one after the other (each re-bases the reference
    along its own direction).
    """

    def __init__(self, specs: Sequence[MoveConstraint], feed_forward: bool, tracking_gain: float | None = None) -> None:
        self.regulators = [ForceRegulator(s) for s in specs]
        self.feed_forward = bool(feed_forward)
        if not self.feed_forward and self.regulators:
            if tracking_gain is None or not (np.isfinite(tracking_gain) and tracking_gain > 0):
                raise ConfigError("regulators over a controller without a feed-forward twist need its tracking gain "
                                  f"[1/s] (tracking_gain=...); got {tracking_gain!r}")
        self.tracking_gain = tracking_gain
        self.offset = np.zeros(3)
        self.active = np.zeros(len(self.regulators), dtype=bool)
        self.velocities = np.zeros(len(self.regulators))

    def __len__(self) -> int:
        return len(self.regulators)

    def reset(self) -> None:
        self.offset[:] = 0.0
        self.active[:] = False
        self.velocities[:] = 0.0

    def apply(self, sample: MoveSample, T_ref: np.ndarray, twist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The adjusted (T_ref, twist) (new arrays); updates :attr:`offset`, :attr:`active`, :attr:`velocities`."""
        # plain floats: a handful of 3-vector operations per tick, where NumPy's call overhead would dominate
        p0 = T_ref[:3, 3].tolist()
        off = self.offset.tolist()
        p = [p0[0] + off[0], p0[1] + off[1], p0[2] + off[2]]
        pm = sample.T_world_ee[:3, 3].tolist()
        tw = twist.tolist()
        for i, reg in enumerate(self.regulators):
            n, v, _ = reg.correction(sample)
            self.velocities[i] = v
            nx, ny, nz = n.tolist()
            on = nx != 0.0 or ny != 0.0 or nz != 0.0
            self.active[i] = on
            if not on:
                continue
            lead = 0.0 if self.feed_forward else v / self.tracking_gain
            d = (nx * pm[0] + ny * pm[1] + nz * pm[2]) + lead - (nx * p[0] + ny * p[1] + nz * p[2])
            p = [p[0] + nx * d, p[1] + ny * d, p[2] + nz * d]
            dv = nx * tw[0] + ny * tw[1] + nz * tw[2]
            if self.feed_forward:
                dv -= v
            tw[0] -= nx * dv
            tw[1] -= ny * dv
            tw[2] -= nz * dv
        self.offset[:] = (p[0] - p0[0], p[1] - p0[1], p[2] - p0[2])
        T = T_ref.copy()
        T[0, 3], T[1, 3], T[2, 3] = p
        return T, np.array(tw)
