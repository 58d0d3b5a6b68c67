"""wbc.executive: the task executive on py_trees (SPEC 9): skills over the robot interface and the perception
package, the strategies VS, FI and VS-FI as trees of them, and the loop that ticks a tree in robot time."""

from wbc.executive.attempts import Attempts
from wbc.executive.context import MoveRequest, RobotContext, RunLog, StrategyParams
from wbc.executive.executive import Executive, ExecutiveResult, failure_reason
from wbc.executive.geometry import RigGeometry, TaskBoard
from wbc.executive.head import TagsInView, VisualSearch, keep_in_view, least_head_motion
from wbc.executive.move_skill import MoveSkill
from wbc.executive.sim_time import SimTimeout, SimWait
from wbc.executive.strategies import STRATEGIES, build_tree
from wbc.executive.vision_tracker import MONITOR_RATE, SERVO_RATE, VISION_MODES, TagView, VisionTracker
from wbc.executive.visual_servo import VisualServo

__all__ = ["MONITOR_RATE", "SERVO_RATE", "STRATEGIES", "VISION_MODES", "Attempts", "Executive", "ExecutiveResult",
           "MoveRequest", "MoveSkill", "RigGeometry", "RobotContext", "RunLog", "SimTimeout", "SimWait",
           "StrategyParams", "TagView", "TagsInView", "TaskBoard", "VisionTracker", "VisualSearch", "VisualServo",
           "build_tree", "failure_reason", "keep_in_view", "least_head_motion"]
