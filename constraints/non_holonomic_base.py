"""NonHolonomicBase: no sideways slip of the base."""

from __future__ import annotations

import numpy as np
from wbc.constraints.constraint import Constraint, ConstraintTerm, TickContext

from wbc.model.robot_model import Kinematics, RobotModel


class NonHolonomicBase(ConstraintTerm):
    """The wheels' no-slip constraint, v_y = 0 in the base frame.

    For ``base="differential"`` it is implicit: the inputs (v, omega) cannot express sideways motion, so the term is
    inactive. For a base modelled in planar rates (``base="holonomic"``, inputs (vx, vy, wz) in the base frame) it is
    the equality row vy = 0, which makes that model behave as a differential drive.
    """

    priority = 3

    def compute(self, robot: RobotModel, kin: Kinematics, ctx: TickContext) -> Constraint:
        if robot.base is None or robot.base.kind != "holonomic":
            return Constraint("non_holonomic_base", robot.nv)
        A = np.zeros((1, robot.nv))
        A[0, 1] = 1.0
        return Constraint("non_holonomic_base", robot.nv, A=A, b=np.zeros(1))
