"""wbc.constraints: QP rows over the control inputs (joint-limit dampers, velocity and acceleration limits, the
non-holonomic base, locked joints, Cartesian bounds). Each term returns a :class:`Constraint`; the controller only
stacks them."""

from .acceleration_limit import AccelerationLimit
from .cartesian_bound import CartesianBound
from .constraint import Constraint, ConstraintTerm, TickContext
from .joint_limit_damper import JointLimitDamper
from .locked_joints import LockedJoints
from .non_holonomic_base import NonHolonomicBase
from .velocity_limit import VelocityLimit

__all__ = ["AccelerationLimit", "CartesianBound", "Constraint", "ConstraintTerm", "JointLimitDamper", "LockedJoints",
           "NonHolonomicBase", "TickContext", "VelocityLimit"]
