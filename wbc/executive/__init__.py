"""wbc.executive: the task executive on py_trees (SPEC 9): skills over the robot interface and the perception
package, the strategies VS, FI, VS-FI and VF (and the force insertion alone) as trees of them, the line follower
that drives the base beside a moving board, their parameters and records, and the loop that ticks a tree in robot
time."""

from wbc.executive.attempts import Attempts
from wbc.executive.context import RobotContext
from wbc.executive.executive import Executive, ExecutiveResult, failure_reason
from wbc.executive.force_insertion import ForceInsertion
from wbc.executive.geometry import RigGeometry, TaskBoard
from wbc.executive.head import TagsInView, VisualSearch, keep_in_view, least_head_motion
from wbc.executive.hole_judgement import HOLE_NAMES, ClaimSuccess, HoleJudgement, JudgeHole, judge_hole
from wbc.executive.line_follower import LineFollower, LineWatch
from wbc.executive.move_request import MoveRequest
from wbc.executive.move_skill import MoveSkill
from wbc.executive.params import InsertionConfig, StrategyParams
from wbc.executive.records import AttemptResult, ForceTrace, InsertionResult, PhaseOutcome
from wbc.executive.run_log import RunLog
from wbc.executive.search_plan import SearchPlan, next_search
from wbc.executive.sim_time import SimTimeout, SimWait
from wbc.executive.strategies import STRATEGIES, build_tree, force_insertion_tree
from wbc.executive.vision_tracker import MONITOR_RATE, SERVO_RATE, VISION_MODES, TagView, VisionTracker
from wbc.executive.visual_servo import VisualServo

__all__ = ["HOLE_NAMES", "ClaimSuccess", "HoleJudgement", "JudgeHole", "judge_hole",
           "MONITOR_RATE", "SERVO_RATE", "STRATEGIES", "VISION_MODES", "AttemptResult", "Attempts", "Executive",
           "ExecutiveResult", "ForceInsertion", "ForceTrace", "InsertionConfig", "InsertionResult", "LineFollower",
           "LineWatch", "MoveRequest",
           "MoveSkill", "PhaseOutcome", "RigGeometry", "RobotContext", "RunLog", "SearchPlan", "SimTimeout",
           "SimWait", "StrategyParams", "TagView", "TagsInView", "TaskBoard", "VisionTracker", "VisualSearch",
           "VisualServo", "build_tree", "failure_reason", "force_insertion_tree", "keep_in_view", "least_head_motion",
           "next_search"]
