"""Regulator: a condition used to adjust the commanded motion by SPEC 6's proportional force law, as a rate.

Law. Along the regulated direction n (a linear axis of the condition's frame, or for a magnitude such as |F_xy|
the direction of the measured force within those axes), with f_m the measured force component [N] and f_d the
condition's bound [N], the end-effector is commanded the velocity

    v_n = k (f_m - f_d)        [m/s],   k = the regulator's ``gain`` [m/(N s)]

(for "<" and ">" regulators only while the bound is violated, and always for "="), capped to +-``max_speed``
[m/s] when one is given. The reference stops tracking its own motion along n: each tick its n-component is re-based
on the measured ee position and v_n is the reference's velocity along n (fed forward to a controller that takes a
twist; for one that does not, the reference is put v_n / K_c ahead of the measured position, K_c the controller's
tracking gain [1/s], which commands the same velocity). The correction persists: when an inequality regulator lets
go, the primitive continues from where the regulator left the reference. Sign: pushing along the ee's +z into a
surface reads f_z < 0; with f_d = -14 N, a reading of -20 N gives v_z = -6 k (back off), -10 N gives +4 k (push on).

Why a rate, not a step per tick. The arm holds a contact through its joint servo, so the force follows the servo
reference through the arm's Cartesian stiffness K along n: f = -K (x_ref - x_surface). Read as a position step
every tick, the loop f_{i+1} - f_d = (1 - k K)(f_i - f_d) is stable only for k K < 2, which SPEC 6's 0.0015 m/N
gain exceeds by far against the WAM's stiffness (README, "The plant, the constrained moves and the force servo").
As a rate, df/dt = -K v_n = -k K (f - f_d): a first-order loop with time constant 1 / (k K), whose per-tick gain
k K dt stays far inside the discrete limit; its real limit is the delay in the loop (the servo's bandwidth, the
force estimate's low-pass filter, one tick of command latency). ``examples/force_gain_study.py`` measures the step
response over the gains.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wbc.errors import ConfigError, ConstraintSpecError
from wbc.geometry.validation import finite
from wbc.model.robot_model import RobotModel
from wbc.moves.condition import Condition
from wbc.moves.sample import MoveSample


class Regulator(Condition):
    """Adjust the commanded twist by the force law while the value is outside the envelope, and always for "="
    (see the module docstring). Parameters as for :class:`wbc.moves.Condition`, plus ``gain`` (required: the force
    law's rate gain k [m/(N s)], positive) and ``max_speed`` (optional: a cap [m/s] on |v_n|, positive). The
    quantity must be a force on linear axes (x, y, z or a magnitude such as "xy")."""

    mode = "regulator"

    def __init__(self, quantity: str, axes, relation: str, bound: float, *, gain: float | None = None,
                 max_speed: float | None = None, tolerance: float | None = None, frame: str = "ee",
                 name: str | None = None, robot: RobotModel | None = None, **others) -> None:
        super().__init__(quantity, axes, relation, bound, tolerance=tolerance, frame=frame, name=name, robot=robot,
                         **others)
        if gain is None:
            raise ConstraintSpecError("a regulator needs a gain [m/(N s)] (the proportional force law's rate "
                                      "gain, e.g. 0.0015 for SPEC 8's contact hold)")
        self.gain = _finite_spec("gain", gain)
        if self.gain <= 0.0:
            raise ConstraintSpecError(f"a regulator's gain must be positive [m/(N s)]; got {gain}")
        if quantity != "force" or not self.linear:
            raise ConstraintSpecError("a regulator adjusts the motion with the proportional force law: it needs "
                                      "quantity 'force' on linear axes (x, y, z or a magnitude such as 'xy'); "
                                      "keep positions and velocities with a QpRow (mode 'row'), or stop on them with "
                                      "a HardStop (mode 'hard')")
        self.max_speed: float | None = None
        if max_speed is not None:
            self.max_speed = _finite_spec("max_speed", max_speed)
            if self.max_speed <= 0.0:
                raise ConstraintSpecError(f"max_speed must be positive [m/s]; got {max_speed}")

    def _extra_repr(self) -> str:
        return f", gain={self.gain:g}" + (f", max_speed={self.max_speed:g}" if self.max_speed is not None else "")

    def error(self, value: float) -> float:
        """The force error f_m - f_d [N]: value - bound for "=" (always), and for "<" / ">" only while the value is
        outside the envelope (zero while it is met)."""
        if self.relation == "=":
            return value - self.bound
        if self.relation == "<":
            return value - self.bound if value >= self.bound else 0.0
        return value - self.bound if value <= self.bound else 0.0


def _finite_spec(name: str, value) -> float:
    return finite(name, value, ConstraintSpecError)


class ForceRegulator:
    """The force law of one :class:`Regulator` (see the module docstring)."""

    def __init__(self, spec: Regulator) -> None:
        if not isinstance(spec, Regulator):
            raise ConfigError(f"ForceRegulator needs a wbc.moves.Regulator; got {spec!r}")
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

    def __init__(self, specs: Sequence[Regulator], feed_forward: bool, tracking_gain: float | None = None) -> None:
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


__all__ = ["ForceRegulator", "Regulator", "RegulatorSet"]
