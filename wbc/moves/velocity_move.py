"""Velocity: hold a constant end-effector twist until something stops it (or for a set distance or time)."""

from __future__ import annotations

import math

import numpy as np

from wbc.errors import ConfigError, TargetError
from wbc.geometry.rotations import exp_so3
from wbc.geometry.validation import finite_vector, positive
from wbc.moves.primitive import MoveStart, Primitive, check_frame
from wbc.moves.sample import MoveSample


class Velocity(Primitive):
    """Move with the constant twist ``twist`` = [v [m/s]; w [rad/s]] (6,), expressed in the axes of ``frame`` at
    the start of the move: "ee" (default: the start pose's axes, so the line stays straight even if the tool tilts),
    "world", or a named frame of the robot.

    Reference: p(t) = p_0 + R_f v t, R(t) = exp([R_f w]x t) R_0 (R_f the frame's rotation at the start), twist
    (R_f v, R_f w). By default it is held indefinitely: the move ends on a constraint or a timeout, progress is
    undefined (NaN) and the result reports the distance travelled instead. Optional ends:

    * ``distance`` [m]: the reference stops after that path length (needs a linear speed); complete when the
      measured displacement along v is within ``tolerance`` [m] (default 1 mm) of it (a regulator may have moved
      the ee across the line meanwhile); progress = measured displacement along v / distance, clipped to [0, 1];
    * ``duration`` [s]: complete at t >= duration; progress t / duration (a zero twist with a duration is a dwell).
    """

    def __init__(self, twist, frame: str = "ee", *, distance: float | None = None, duration: float | None = None,
                 tolerance: float = 0.001) -> None:
        super().__init__()
        self.twist = finite_vector("twist [m/s; rad/s]", twist, 6, TargetError)
        self.frame = check_frame(frame)
        if distance is not None and duration is not None:
            raise ConfigError("give a Velocity move a distance or a duration, not both")
        self.distance = None if distance is None else positive("distance [m]", distance)
        self.duration = None if duration is None else positive("duration [s]", duration)
        self.tolerance = positive("tolerance [m]", tolerance)
        self._speed = float(np.linalg.norm(self.twist[:3]))
        if self.distance is not None and self._speed == 0.0:
            raise ConfigError("a Velocity move with a distance needs a non-zero linear velocity")

    def _start(self, start: MoveStart) -> None:
        R_f = start.frame_pose(self.frame)[:3, :3]
        self._p0 = start.T_world_ee[:3, 3].copy()
        self._R0 = start.T_world_ee[:3, :3].copy()
        self._v = R_f @ self.twist[:3]
        self._w = R_f @ self.twist[3:]
        self._t_end = math.inf if self.distance is None else self.distance / self._speed
        self._dir = self._v / self._speed if self._speed > 0.0 else np.zeros(3)
        self._turning = bool(np.any(self._w != 0.0))
        self._tw = np.concatenate([self._v, self._w])

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        self._require_started()
        te = min(max(t, 0.0), self._t_end)
        T = np.eye(4)
        T[:3, 3] = self._p0 + self._v * te
        T[:3, :3] = exp_so3(self._w * te) @ self._R0 if self._turning else self._R0
        tw = self._tw.copy() if t < self._t_end else np.zeros(6)
        return T, tw

    def travelled(self, sample: MoveSample) -> float:
        """Measured displacement [m] along the commanded direction (the net distance if there is no linear
        velocity)."""
        d = sample.T_world_ee[:3, 3] - self._p0
        return float(d @ self._dir) if self._speed > 0.0 else float(np.linalg.norm(d))

    def progress(self, t: float, sample: MoveSample) -> float:
        if self.distance is not None:
            return min(1.0, max(0.0, self.travelled(sample) / self.distance))
        if self.duration is not None:
            return min(1.0, max(0.0, t / self.duration))
        return math.nan

    def done(self, t: float, sample: MoveSample) -> bool:
        if self.duration is not None:
            return t >= self.duration
        if self.distance is not None:
            return t >= self._t_end and self.travelled(sample) >= self.distance - self.tolerance
        return False

    def describe(self) -> dict:
        return {"primitive": self.name, "twist": self.twist.tolist(), "frame": self.frame,
                "distance": self.distance, "duration": self.duration}
