"""PositionTask: the end-effector position alone (orientation free)."""

from __future__ import annotations

from wbc.tasks.frame_task import FrameTask


class PositionTask(FrameTask):
    """e = p_d - p [m] (world axes), J = the whole-body Jacobian's linear rows; the target's rotation is ignored."""

    size = 3
    _rows = slice(0, 3)
