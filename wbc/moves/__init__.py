"""wbc.moves: constrained moves (SPEC 7): motion primitives, the force regulator, the move runner and its result.

A move is a primitive (:class:`GoToPose`, :class:`Velocity`, :class:`Spiral`, :class:`JointPose`,
:class:`DrivePath`) plus constraints
(:class:`wbc.moves.MoveConstraint`: hard limits, regulators, QP rows), run on a robot by :func:`run_move`,
which returns a :class:`MoveResult`.
"""

from .condition_row import MoveConstraintRow
from .conditions import MoveConstraint
from .drive_path import DrivePath, planar_pose
from .go_to_pose import GoToPose
from .joint_pose import JointPose
from .primitive import MoveStart, Primitive
from .regulator import ForceRegulator, RegulatorSet
from .result import ConstraintEvent, MoveResult, MoveStatus, MoveTrace
from .runner import (
           SAFETY_FORCE,
           MoveExecution,
           make_controller,
           run_move,
           safety_constraint,
           takes_twist,
           tracking_gain_of,
)
from .sample import MoveSample
from .spiral import Spiral
from .velocity_move import Velocity

__all__ = ["SAFETY_FORCE", "ConstraintEvent", "DrivePath", "ForceRegulator", "GoToPose", "JointPose",
           "MoveConstraint", "MoveConstraintRow", "MoveExecution", "MoveResult", "MoveSample", "MoveStart",
           "MoveStatus", "MoveTrace", "Primitive", "RegulatorSet", "Spiral", "Velocity", "make_controller",
           "planar_pose", "run_move", "safety_constraint", "takes_twist", "tracking_gain_of"]
