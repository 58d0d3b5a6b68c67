"""wbc.tasks: QP objectives over the control inputs (pose, position, orientation, manipulability, posture, base,
damping). Each task returns an :class:`Objective` (H, c); the controller only sums them."""

from .base_task import BaseTask
from .damping_task import DampingTask
from .frame_task import FrameTask
from .manipulability_task import ManipulabilityTask
from .objective import Objective
from .orientation_task import OrientationTask
from .position_task import PositionTask
from .posture_task import PostureTask
from .task import Task

__all__ = ["BaseTask", "DampingTask", "FrameTask", "ManipulabilityTask", "Objective", "OrientationTask",
           "PositionTask", "PostureTask", "Task"]
