"""The motion-primitive base class: a reference for the end-effector (or the arm's joints) as a function of time.

A primitive is told where the move starts (:meth:`Primitive.start`, with a :class:`MoveStart`), then asked each
control tick for its reference at the time ``t`` [s] elapsed since the start: a world pose T_world_ref (4, 4) and
that pose's own world twist [v [m/s]; w [rad/s]] (6,), which a controller with a feed-forward input adds to its
pose-error law (a controller without one tracks the pose alone, lagging by speed / gain). It also says how far the
motion has got (:meth:`Primitive.progress`, in [0, 1], or NaN where progress is undefined) and whether it is
complete (:meth:`Primitive.done`), both from what the robot measures (a :class:`wbc.moves.MoveSample`).

``space`` is ``"task"`` for primitives whose reference a Cartesian controller tracks, ``"joint"`` for joint-space
ones (:class:`wbc.moves.JointPose`), which give joint velocities directly (:meth:`Primitive.joint_command`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from wbc.errors import ConfigError, ModelError
from wbc.model.robot_model import RobotModel
from wbc.moves.sample import MoveSample

#: the peak of ds/dx of the quintic blend s(x) = 10 x^3 - 15 x^4 + 6 x^5 (at x = 1/2): a segment of length (or
#: angle) L taking T = QUINTIC_PEAK L / v_peak peaks at v_peak (JointPose, DrivePath)
QUINTIC_PEAK = 1.875


@dataclass
class MoveStart:
    """Where a move starts: the robot's clock ``t0`` [s], the measured ee pose ``T_world_ee`` (4, 4), the model
    configuration ``q`` (base pose from odometry, arm joints measured) and the ``model`` itself."""

    t0: float
    T_world_ee: np.ndarray
    q: np.ndarray
    model: RobotModel

    def frame_pose(self, frame: str) -> np.ndarray:
        """T_world_<frame> at the start: "ee" is the start pose, "world" the identity, any other name a frame of the
        model (:class:`wbc.ConfigError` naming the valid frames otherwise)."""
        if frame == "ee":
            return self.T_world_ee.copy()
        if frame == "world":
            return np.eye(4)
        try:
            return self.model.fk(self.q, frame)
        except ModelError as e:
            raise ConfigError(f"unknown primitive frame {frame!r}: valid frames are ee, world or a frame of the "
                              f"robot ({e})") from None


def check_frame(frame) -> str:
    """``frame`` if it is a non-empty string (a frame name), else :class:`wbc.ConfigError`."""
    if not isinstance(frame, str) or not frame:
        raise ConfigError(f"frame must be 'ee', 'world' or the name of a frame of the robot; got {frame!r}")
    return frame


class Primitive(ABC):
    """A motion primitive (see the module docstring). Subclasses implement :meth:`_start`, :meth:`reference`,
    :meth:`progress` and :meth:`done`; joint-space ones set ``space = "joint"`` and :meth:`joint_command`."""

    space: str = "task"

    def __init__(self) -> None:
        self._started: MoveStart | None = None

    @property
    def name(self) -> str:
        return type(self).__name__

    @property
    def started(self) -> MoveStart:
        if self._started is None:
            raise ConfigError(f"{self.name} has not been started: call start(MoveStart(...)) first")
        return self._started

    def _require_started(self) -> None:
        if self._started is None:
            raise ConfigError(f"{self.name} has not been started: call start(MoveStart(...)) first")

    def start(self, start: MoveStart) -> None:
        """Begin the motion from ``start`` (resets any previous run of this primitive)."""
        self._started = start
        self._start(start)

    @abstractmethod
    def _start(self, start: MoveStart) -> None:
        """Precompute the motion from the start pose."""

    @abstractmethod
    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(T_world_ref (4, 4), world twist (6,) [m/s; rad/s]) at ``t`` [s] since the start."""

    @abstractmethod
    def progress(self, t: float, sample: MoveSample) -> float:
        """How far the motion has got, in [0, 1] (NaN where undefined)."""

    @abstractmethod
    def done(self, t: float, sample: MoveSample) -> bool:
        """Whether the motion is complete."""

    def joint_command(self, t: float, q_arm: np.ndarray) -> np.ndarray:
        """(n_arm,) joint velocities [rad/s] (joint-space primitives only)."""
        raise ConfigError(f"{self.name} is a task-space primitive; it has no joint command")

    def describe(self) -> dict:
        """JSON-ready parameters of the primitive."""
        return {"primitive": self.name}
