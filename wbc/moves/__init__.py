"""wbc.moves: constrained moves (SPEC 7): motion primitives, the force regulator, the move runner and its result.

A move is a primitive (:class:`GoToPose`, :class:`Velocity`, :class:`Spiral`, :class:`JointPose`,
:class:`DrivePath`) plus constraints
(:class:`wbc.moves.MoveConstraint`: hard limits, regulators, QP rows), run on a robot by :func:`run_move`,
which returns a :class:`MoveResult`.
"""

from wbc.control.factory import make_controller
from wbc.control.protocol import takes_twist, tracking_gain_of
from wbc.moves.condition_row import MoveConstraintRow
from wbc.moves.conditions import MoveConstraint
from wbc.moves.drive_path import DrivePath, planar_pose
from wbc.moves.go_to_pose import GoToPose
from wbc.moves.joint_pose import JointPose
from wbc.moves.primitive import MoveStart, Primitive
from wbc.moves.regulator import ForceRegulator, RegulatorSet
from wbc.moves.result import ConstraintEvent, MoveResult, MoveStatus, MoveTrace
from wbc.moves.runner import (
           SAFETY_FORCE,
           MoveExecution,
           run_move,
           safety_constraint,
)
from wbc.moves.sample import MoveSample
from wbc.moves.spiral import Spiral
from wbc.moves.velocity_move import Velocity

__all__ = ["SAFETY_FORCE", "ConstraintEvent", "DrivePath", "ForceRegulator", "GoToPose", "JointPose",
           "MoveConstraint", "MoveConstraintRow", "MoveExecution", "MoveResult", "MoveSample", "MoveStart",
           "MoveStatus", "MoveTrace", "Primitive", "RegulatorSet", "Spiral", "Velocity", "make_controller",
           "planar_pose", "run_move", "safety_constraint", "takes_twist", "tracking_gain_of"]
