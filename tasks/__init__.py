"""wbc.tasks: QP objectives over the control inputs (pose, position, orientation, manipulability, posture, base,
damping). Each task returns an :class:`Objective` (H, c); the controller only sums them."""

from wbc.tasks.base_task import BaseTask
from wbc.tasks.damping_task import DampingTask
from wbc.tasks.frame_task import FrameTask
from wbc.tasks.manipulability_task import ManipulabilityTask
from wbc.tasks.objective import Objective
from wbc.tasks.orientation_task import OrientationTask
from wbc.tasks.position_task import PositionTask
from wbc.tasks.posture_task import PostureTask
from wbc.tasks.task import Task

__all__ = ["BaseTask", "DampingTask", "FrameTask", "ManipulabilityTask", "Objective", "OrientationTask",
           "PositionTask", "PostureTask", "Task"]
