"""The robot side's view of the tags: stereo readings at a stated rate, kept with the head angles they were taken at.

:class:`VisionTracker` asks the robot for a stereo frame at ``rate`` [Hz] (the camera's 15 Hz while a visual servo needs
it, :data:`MONITOR_RATE` otherwise: keeping tags in view needs no more, and a rendered frame is costly to compute:
README, "Stereo vision"), runs :class:`wbc.perception.StereoTagPipeline` on it (``mode`` "render": the images through
the tag detector, searched around the tags the last reading saw, and in whole every :data:`REACQUIRE_EVERY`-th frame
while it misses one; "project": the robot's on-board corner detector, :meth:`RobotInterface.camera_tag_corners`) and
keeps the latest reading, stamped with the frame's capture time (:meth:`RobotInterface.camera_capture_time`: the
request's time less the camera's latency), and the last :data:`HISTORY` of them (``history``,
oldest first). The robot hands back the same frame object when no new frame came (a dropped frame): that gives no new
reading. Poses are reported in the base frame through the head's kinematics at the head angles read when the frame
was taken (the tracker keeps the angles of the last :data:`HEAD_HISTORY_S`): T_base_tag = T_base_left(pan, tilt)
T_left_tag.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from wbc.errors import ConfigError
from wbc.executive.geometry import RigGeometry
from wbc.perception import StereoReading, StereoTagPipeline
from wbc.robot_interface import RobotInterface

#: vision modes: rendered images through the detector, or the robot's on-board corner detector
VISION_MODES = ("render", "project")
#: the camera's frame rate [Hz] (the servo's rate)
SERVO_RATE = 15.0
#: the rate [Hz] while only keeping tags in view
MONITOR_RATE = 5.0
#: how many of the latest views the tracker keeps (:attr:`VisionTracker.history`)
HISTORY = 32
#: how long [s] the head angles are kept, to look up those at a frame's capture time
HEAD_HISTORY_S = 0.5
#: rendered mode: while the last reading misses a tag, every this many-th frame searches the whole images for it (the
#: frames between are searched only around the tags it saw): a tag that comes into view is seen at most two frames
#: late, 0.13 s at the servo's rate, 0.4 s at the monitor's
REACQUIRE_EVERY = 3


@dataclass(frozen=True)
class TagView:
    """One reading with its context: ``reading`` (:class:`wbc.perception.StereoReading`), the head angles
    ``pan_tilt`` [rad] and the base frame poses ``T_base_board`` / ``T_base_wrist`` (None where the tag has no pose)."""

    reading: StereoReading
    pan_tilt: tuple[float, float]
    T_base_board: np.ndarray | None
    T_base_wrist: np.ndarray | None

    @property
    def stamp(self) -> float:
        return self.reading.stamp

    @property
    def both(self) -> bool:
        """Both tags have poses (a servo may use the reading)."""
        return self.reading.T_board_wrist is not None


class VisionTracker:
    """Stereo readings at a rate (see the module docstring). ``pipeline`` names the board and wrist fiducials."""

    def __init__(self, robot: RobotInterface, pipeline: StereoTagPipeline, geometry: RigGeometry,
                 mode: str = "project", rate: float = MONITOR_RATE) -> None:
        if mode not in VISION_MODES:
            raise ConfigError(f"unknown vision mode {mode!r}; valid: {', '.join(VISION_MODES)}")
        if pipeline.board is None or pipeline.wrist is None:
            raise ConfigError("the pipeline must name a board and a wrist fiducial")
        self.robot, self.pipeline, self.geometry, self.mode = robot, pipeline, geometry, mode
        self.rate = rate
        self._floor = 0.0
        self.latest: TagView | None = None
        self.history: deque[TagView] = deque(maxlen=HISTORY)
        self.frames = 0
        self._last_t = -np.inf
        self._last_frame = None
        self._hint: StereoReading | None = None
        self._since_search = REACQUIRE_EVERY          # frames since the images were last searched for missing tags
        self._head: deque[tuple[float, tuple[float, float]]] = deque()

    @property
    def rate(self) -> float:
        return self._rate

    @rate.setter
    def rate(self, hz: float) -> None:
        if not (isinstance(hz, (int, float)) and np.isfinite(hz) and hz > 0):
            raise ConfigError(f"vision rate must be a positive number [Hz]; got {hz!r}")
        self._rate = float(hz)

    @property
    def rate_floor(self) -> float:
        """The least rate [Hz] the frames are taken at whatever :attr:`rate` says (0: none; e.g. the camera's
        rate while the base follows a moving board)."""
        return self._floor

    @rate_floor.setter
    def rate_floor(self, hz: float) -> None:
        if not (isinstance(hz, (int, float)) and np.isfinite(hz) and hz >= 0):
            raise ConfigError(f"vision rate floor must be a non-negative number [Hz]; got {hz!r}")
        self._floor = float(hz)

    def reset(self) -> None:
        self.latest = None
        self.history.clear()
        self._last_t = -np.inf
        self._hint = None
        self._since_search = REACQUIRE_EVERY
        self._last_frame = None
        self._head.clear()

    def _head_at(self, stamp: float) -> tuple[float, float]:
        """The head angles in force at ``stamp`` [s]: the last change noted at or before it (the oldest kept when it is
        older still)."""
        for t, angles in reversed(self._head):
            if t <= stamp + 1e-9:
                return angles
        return self._head[0][1]

    def poll(self) -> TagView | None:
        """Note the head's angles; take and process a frame if one is due (returns the new view, else None)."""
        t = self.robot.time()
        head = self._head
        angles = self.robot.pan_tilt()
        if not head or head[-1][1] != angles:          # a new sample of the head (50 Hz): noted with its time
            head.append((t, angles))
        while len(head) > 1 and head[1][0] <= t - HEAD_HISTORY_S:
            head.popleft()                             # the oldest kept is the one in force HEAD_HISTORY_S ago
        if t < self._last_t + 1.0 / max(self._rate, self._floor) - 1e-9:
            return None
        self._last_t = t
        left, right = self.robot.camera_tag_corners() if self.mode == "project" else self.robot.camera_images()
        if left is self._last_frame:
            return None                                     # the same frame again (a dropped one): nothing new
        self._last_frame = left
        # the reading's stamp is the frame's capture time (the robot's now less the camera's latency)
        stamp = self.robot.camera_capture_time()
        stamp = min(t, stamp) if math.isfinite(stamp) else t
        # the head as it stood when the frame was taken
        pan, tilt = self._head_at(stamp)
        if self.mode == "project":
            reading = self.pipeline.process_corners(left, right, stamp)
        else:
            search = self._since_search >= REACQUIRE_EVERY - 1
            reading = self.pipeline.process(left, right, stamp, hint=self._hint, search_missing=search)
            self._since_search = 0 if search else self._since_search + 1
        self._hint = reading
        T_bl = self.geometry.T_base_left(pan, tilt)
        b, w = reading.tags[self.pipeline.board], reading.tags[self.pipeline.wrist]
        view = TagView(reading, (pan, tilt), T_bl @ b.T_left_tag if b.has_pose else None,
                       T_bl @ w.T_left_tag if w.has_pose else None)
        self.latest = view
        self.history.append(view)
        self.frames += 1
        return view


__all__ = ["MONITOR_RATE", "REACQUIRE_EVERY", "SERVO_RATE", "VISION_MODES", "TagView", "VisionTracker"]
