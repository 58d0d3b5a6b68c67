"""wbc: optimization-based whole-body control of mobile manipulators.

The classic pseudo-inverse RMRC (:class:`RMRC`) is kept as the baseline beside the weighted-QP controller; both see
the robot through :class:`RobotModel` (Pinocchio kinematics of an arm on an optional planar base).
"""

from .base_model import BASE_MODELS, BaseModel
from .campaign import run_campaign
from .errors import ConfigError, ConstraintSpecError, ModelError, SolverError, TargetError, WbcError
from .insertion import ForceInsertion, InsertionConfig, InsertionResult
from .insertion_trial import run_insertion
from .manipulability import manipulability_gradient_of, manipulability_of
from .moves import GoToPose, JointPose, MoveResult, MoveStatus, Spiral, Velocity, make_controller, run_move
from .placo_controller import PlacoController
from .pose_error import pose_error
from .qp import QP
from .qp_controller import QPController
from .qp_solvers import available_backends
from .rmrc import RMRC
from .robot_interface import RobotInterface
from .robot_model import Kinematics, RobotModel
from .rotations import orientation_error, quat_from_matrix

__version__ = "0.1.0"

__all__ = [
    "BASE_MODELS",
    "BaseModel",
    "ConfigError",
    "ConstraintSpecError",
    "ForceInsertion",
    "GoToPose",
    "InsertionConfig",
    "InsertionResult",
    "JointPose",
    "Kinematics",
    "ModelError",
    "MoveResult",
    "MoveStatus",
    "PlacoController",
    "QP",
    "QPController",
    "RMRC",
    "RobotInterface",
    "RobotModel",
    "SolverError",
    "Spiral",
    "TargetError",
    "Velocity",
    "WbcError",
    "available_backends",
    "make_controller",
    "manipulability_gradient_of",
    "manipulability_of",
    "orientation_error",
    "pose_error",
    "quat_from_matrix",
    "run_campaign",
    "run_insertion",
    "run_move",
]
