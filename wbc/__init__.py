"""wbc: optimization-based whole-body control of mobile manipulators.

The classic pseudo-inverse RMRC (:class:`RMRC`) is kept as the baseline beside the weighted-QP controller; both see
the robot through :class:`RobotModel` (Pinocchio kinematics of an arm on an optional planar base).
"""

from wbc.campaign.runner import run_campaign
from wbc.control.placo_controller import PlacoController
from wbc.control.qp import QP
from wbc.control.qp_controller import QPController
from wbc.control.qp_solvers import available_backends
from wbc.control.rmrc import RMRC
from wbc.errors import (
    ClusterUnreachableError,
    ConfigError,
    ConstraintSpecError,
    ModelError,
    ModelWarning,
    PortInUseError,
    SolverError,
    TargetError,
    WbcError,
)
from wbc.executive.force_insertion import ForceInsertion
from wbc.executive.params import InsertionConfig
from wbc.executive.records import InsertionResult
from wbc.geometry.pose_error import pose_error
from wbc.geometry.rotations import orientation_error, quat_from_matrix
from wbc.lazy_exports import lazy_exports
from wbc.model.arm_ik import solve_arm
from wbc.model.base_model import BASE_MODELS, BaseModel
from wbc.model.manipulability import manipulability_gradient_of, manipulability_of
from wbc.model.obstacle import Obstacle
from wbc.model.robot_model import Kinematics, RobotModel, set_mjcf_reference  # noqa: F401 (set_mjcf_reference)
from wbc.moves import GoToPose, JointPose, MoveResult, MoveStatus, Spiral, Velocity, make_controller, run_move
from wbc.robot_interface import RobotInterface
from wbc.trials.insertion_trial import run_insertion

__version__ = "0.1.0"


#: names loaded on first use (they pull in the executive, py_trees and OpenCV)
_LAZY = {"run_trial": "trials.strategy_trial", "InsertionTrialResult": "trials.insertion_trial"}


__getattr__ = lazy_exports(__name__, _LAZY, _LAZY)[0]     # dir(wbc) stays the module's own


__all__ = [
    "BASE_MODELS",
    "BaseModel",
    "ClusterUnreachableError",
    "ConfigError",
    "ConstraintSpecError",
    "ForceInsertion",
    "GoToPose",
    "InsertionConfig",
    "InsertionResult",
    "InsertionTrialResult",
    "JointPose",
    "Kinematics",
    "ModelError",
    "ModelWarning",
    "MoveResult",
    "MoveStatus",
    "Obstacle",
    "PlacoController",
    "PortInUseError",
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
    "run_trial",
    "solve_arm",
]
