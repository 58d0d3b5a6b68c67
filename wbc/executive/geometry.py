"""What the robot side knows of its own geometry and of the task board: the head's kinematics, the cameras' and the
wrist tag's mounts, and where the target hole lies relative to the board's tag.

On a real robot these come from the description, a hand-eye calibration and the board's drawing; in the simulation
the trial's wiring reads the nominal values from the plant's description (never the run's ground truth).

Head kinematics: T_base_left(pan, tilt) = T_base_tilt(pan, tilt) T_tilt_left, where T_base_tilt is the forward
kinematics of the pan-tilt chain (a :class:`wbc.RobotModel` over the description's ``pan`` and ``tilt`` joints, the
base fixed) and T_tilt_left the left camera's mount on the tilt link, in OpenCV axes (x right, y down, z forward).
:meth:`RigGeometry.aim` solves pan and tilt that put a point on the pair's optical axis (a few fixed-point
iterations of pan += atan2(y, x), tilt += atan2(-z, |xy|) in the camera mount's frame: exact for a pan axis through
the tilt axis, converging in 3-5 iterations for this head's offsets).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wbc.errors import ConfigError
from wbc.geometry.pose_error import check_target
from wbc.geometry.tool_pose import tool_pose_at
from wbc.model.robot_model import RobotModel


def _rigid(name: str, T) -> np.ndarray:
    try:
        return check_target(np.asarray(T, dtype=float)).copy()
    except Exception as e:  # noqa: BLE001 (the message names the field)
        raise ConfigError(f"{name} must be a (4, 4) rigid transform: {e}") from None


@dataclass
class TaskBoard:
    """The task board as the robot knows it (its drawing): ``T_tag_hole`` (4, 4), the target hole's frame (board
    axes: x right, y up, z out of the surface) in the board tag's frame; ``hole_spacing`` [m] between neighbouring
    holes (for the search's reach)."""

    T_tag_hole: np.ndarray
    hole_spacing: float = 0.05

    def __post_init__(self) -> None:
        self.T_tag_hole = _rigid("T_tag_hole", self.T_tag_hole)
        if not (isinstance(self.hole_spacing, (int, float)) and math.isfinite(self.hole_spacing)
                and self.hole_spacing > 0):
            raise ConfigError(f"hole_spacing must be a positive distance [m]; got {self.hole_spacing!r}")

    def tool_waypoint(self, standoff: float, offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """T_tag_ee: the tool (ee z into the board, the plug's axis along the hole's) with its tip ``standoff`` [m]
        in front of the surface (negative: beyond it) and ``offset`` (board x, y) [m] from the hole's centre."""
        return tool_pose_at(self.T_tag_hole, standoff, offset)


#: aims a RigGeometry remembers (the board's and the wrist tag's points, a few recent ones each)
_AIMS_KEPT = 8


@dataclass
class RigGeometry:
    """The robot's own geometry for vision: ``head`` (a :class:`wbc.RobotModel` of the pan-tilt chain, its two
    joints pan and tilt, its ee frame the tilt link), ``T_tilt_left`` (4, 4) the left camera's mount (OpenCV axes)
    on that link, ``T_ee_wrist`` (4, 4) the wrist tag's frame in the end-effector's."""

    head: RobotModel
    T_tilt_left: np.ndarray
    T_ee_wrist: np.ndarray
    _work: np.ndarray = field(default_factory=lambda: np.zeros(2), repr=False)
    #: the latest aims {(point, iterations): (pan, tilt)}: a tag's point in the base frame often stays put between
    #: readings, and an aim is a pure function of it
    _aims: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.head, RobotModel) or self.head.nq != 2:
            raise ConfigError("head must be a wbc.RobotModel over the two pan-tilt joints")
        self.T_tilt_left = _rigid("T_tilt_left", self.T_tilt_left)
        self.T_ee_wrist = _rigid("T_ee_wrist", self.T_ee_wrist)
        self.pan_range = (float(self.head.q_min[0]), float(self.head.q_max[0]))
        self.tilt_range = (float(self.head.q_min[1]), float(self.head.q_max[1]))

    def T_base_left(self, pan: float, tilt: float) -> np.ndarray:
        """(4, 4) the left camera (OpenCV axes) in the base frame at the head angles [rad]."""
        self._work[:] = (pan, tilt)
        return self.head.fk(self._work) @ self.T_tilt_left

    def clip(self, pan: float, tilt: float) -> tuple[float, float]:
        """The head angles clipped into the joints' ranges."""
        return (min(max(pan, self.pan_range[0]), self.pan_range[1]),
                min(max(tilt, self.tilt_range[0]), self.tilt_range[1]))

    def aim(self, p_base: np.ndarray, iterations: int = 8) -> tuple[float, float]:
        """(pan, tilt) [rad] that put the point ``p_base`` (base frame [m]) on the left camera's optical axis
        (clipped into the ranges; see the module docstring)."""
        p = np.append(np.asarray(p_base, dtype=float), 1.0)
        key = (p.tobytes(), iterations)
        hit = self._aims.get(key)
        if hit is not None:
            return hit
        pan, tilt = 0.0, 0.0
        for _ in range(iterations):
            d = np.linalg.inv(self.T_base_left(pan, tilt)) @ p     # OpenCV axes: z forward, x right, y down
            dpan = math.atan2(-d[0], d[2])
            dtilt = math.atan2(d[1], math.hypot(d[0], d[2]))
            pan, tilt = self.clip(pan + dpan, tilt + dtilt)
            if abs(dpan) + abs(dtilt) < 1e-6:
                break
        if len(self._aims) >= _AIMS_KEPT:
            self._aims.clear()
        self._aims[key] = (pan, tilt)
        return pan, tilt


__all__ = ["RigGeometry", "TaskBoard"]
