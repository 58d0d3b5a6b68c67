"""JointPose: move the arm's joints to a fixed configuration (deploy, stow), arm only."""

from __future__ import annotations

import numpy as np

from wbc.errors import TargetError
from wbc.geometry.validation import finite_vector, positive
from wbc.moves.primitive import QUINTIC_PEAK, MoveStart, Primitive
from wbc.moves.sample import MoveSample


class JointPose(Primitive):
    """Move the arm to the joint angles ``q_arm`` [rad] (the model's arm joints, in order) in joint space, the base
    held still (deploy and stow, SPEC 9).

    Reference: a quintic blend q_ref(t) = q_0 + (q_arm - q_0) s(t / T), s(x) = 10 x^3 - 15 x^4 + 6 x^5 (zero
    velocity and acceleration at both ends), with T = 1.875 max_i |q_arm,i - q_0,i| / ``max_speed`` so that the
    fastest joint peaks at ``max_speed`` [rad/s] (1.875 is the peak of ds/dx). Command: qdot = qdot_ref +
    ``gain`` (q_ref - q) [1/s] (feed-forward plus a proportional correction). Complete when t >= T and every joint
    is within ``tolerance`` [rad] of q_arm; progress = 1 - max|q - q_arm| / max|q_0 - q_arm|, clipped to [0, 1].
    The reference pose the trace records is the forward kinematics of q_ref.
    """

    space = "joint"

    def __init__(self, q_arm, max_speed: float = 0.5, tolerance: float = 0.005, gain: float = 4.0) -> None:
        super().__init__()
        self.q_goal = np.array(q_arm, dtype=float)
        if self.q_goal.ndim != 1 or not np.all(np.isfinite(self.q_goal)):
            raise TargetError(f"q_arm must be a vector of finite joint angles [rad]; got {q_arm!r}")
        self.max_speed = positive("max_speed [rad/s]", max_speed)
        self.tolerance = positive("tolerance [rad]", tolerance)
        self.gain = positive("gain [1/s]", gain)

    def _start(self, start: MoveStart) -> None:
        model = start.model
        idx = model.arm_idx
        if len(self.q_goal) != len(idx):
            raise TargetError(f"q_arm needs {len(idx)} joint angles (the model's arm joints); got {len(self.q_goal)}")
        self.q_goal = finite_vector("q_arm [rad]", self.q_goal, len(idx), TargetError)
        lo, hi = model.q_min[idx], model.q_max[idx]
        if np.any(self.q_goal < lo) or np.any(self.q_goal > hi):
            raise TargetError(f"q_arm {np.round(self.q_goal, 3)} is outside the joint ranges {lo} .. {hi}")
        self._q = start.q.copy()
        self._idx = idx
        self._q0 = start.q[idx].copy()
        self._dq = self.q_goal - self._q0
        self._span = float(np.max(np.abs(self._dq))) if len(self._dq) else 0.0
        self.duration = QUINTIC_PEAK * self._span / self.max_speed

    def joint_reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(q_ref, qdot_ref) of the arm [rad, rad/s] at ``t`` [s]."""
        self._require_started()
        if self.duration <= 0.0 or t >= self.duration:
            return self.q_goal.copy(), np.zeros(len(self._dq))
        x = max(t, 0.0) / self.duration
        s = x * x * x * (10.0 + x * (-15.0 + 6.0 * x))
        ds = 30.0 * x * x * (1.0 - x) ** 2 / self.duration
        return self._q0 + s * self._dq, ds * self._dq

    def joint_command(self, t: float, q_arm: np.ndarray) -> np.ndarray:
        q_ref, qd_ref = self.joint_reference(t)
        return qd_ref + self.gain * (q_ref - q_arm)

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        q_ref, qd_ref = self.joint_reference(t)
        q = self._q.copy()
        q[self._idx] = q_ref
        model = self.started.model
        kin = model.kinematics(q)
        T = kin.T.copy()
        v = np.zeros(model.nv)
        v[model.n_base:] = qd_ref
        return T, kin.J @ v

    def error(self, sample: MoveSample) -> float:
        """max_i |q_i - q_arm,i| [rad] of the sample's configuration."""
        return float(np.max(np.abs(sample.q[self._idx] - self.q_goal))) if len(self._idx) else 0.0

    def progress(self, t: float, sample: MoveSample) -> float:
        e = self.error(sample)
        if e <= self.tolerance or self._span <= self.tolerance:
            return 1.0
        return min(1.0, max(0.0, 1.0 - e / self._span))

    def done(self, t: float, sample: MoveSample) -> bool:
        return t >= self.duration and self.error(sample) <= self.tolerance

    def describe(self) -> dict:
        return {"primitive": self.name, "q_arm": self.q_goal.tolist(), "max_speed": self.max_speed,
                "tolerance": self.tolerance}
