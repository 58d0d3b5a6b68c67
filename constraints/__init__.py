"""wbc.constraints: QP rows over the control inputs (joint-limit dampers, velocity and acceleration limits, the
non-holonomic base, locked joints, Cartesian bounds, collision avoidance). Each term returns a :class:`Constraint`;
the controller only stacks them."""

from wbc.constraints.acceleration_limit import AccelerationLimit
from wbc.constraints.cartesian_bound import CartesianBound
from wbc.constraints.collision_avoidance import CollisionAvoidance
from wbc.constraints.constraint import Constraint, ConstraintTerm, TickContext
from wbc.constraints.joint_limit_damper import JointLimitDamper
from wbc.constraints.locked_joints import LockedJoints
from wbc.constraints.non_holonomic_base import NonHolonomicBase
from wbc.constraints.velocity_limit import VelocityLimit

__all__ = ["AccelerationLimit", "CartesianBound", "CollisionAvoidance", "Constraint", "ConstraintTerm",
           "JointLimitDamper", "LockedJoints", "NonHolonomicBase", "TickContext", "VelocityLimit"]
