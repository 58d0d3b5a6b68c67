"""wbc.model: the controller's model of the robot (Pinocchio): reading and checking URDF/MJCF descriptions,
kinematics, base models, manipulability, collision geometry and obstacles,
URDF export, arm inverse kinematics and the arm's nominal dynamics."""

from wbc.model.arm_dynamics import ArmDynamics
from wbc.model.arm_ik import solve_arm
from wbc.model.base_model import BASE_MODELS, BaseModel
from wbc.model.manipulability import manipulability_gradient_of, manipulability_of
from wbc.model.obstacle import Obstacle
from wbc.model.robot_model import Kinematics, RobotModel

__all__ = ["BASE_MODELS", "ArmDynamics", "BaseModel", "Kinematics", "Obstacle", "RobotModel",
           "manipulability_gradient_of", "manipulability_of", "solve_arm"]
