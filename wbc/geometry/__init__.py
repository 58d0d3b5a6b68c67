"""wbc.geometry: rotations (quaternions, roll-pitch-yaw, angles), pose errors and the tool pose at a hole."""

from wbc.geometry.pose_error import pose_error
from wbc.geometry.rotations import orientation_error, quat_from_matrix
from wbc.geometry.tool_pose import tool_pose_at

__all__ = ["orientation_error", "pose_error", "quat_from_matrix", "tool_pose_at"]
