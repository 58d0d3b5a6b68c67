"""OrientationTask: the end-effector orientation alone (position free)."""

from __future__ import annotations

from wbc.tasks.frame_task import FrameTask


class OrientationTask(FrameTask):
    """e = e_o, the quaternion orientation error of SPEC 4 (world axes), J = the whole-body Jacobian's angular rows;
    the target's position is ignored."""

    size = 3
    _rows = slice(3, 6)
