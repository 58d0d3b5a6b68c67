"""MoveConstraintRow: a constrained move's ``"row"`` condition compiled to QP rows over the control inputs."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from wbc.constraints import Constraint, ConstraintTerm, TickContext
from wbc.model.robot_model import Kinematics, RobotModel

if TYPE_CHECKING:
    from wbc.moves.conditions import MoveConstraint


class MoveConstraintRow(ConstraintTerm):
    """A ``"row"`` :class:`MoveConstraint` as QP rows over the control inputs v, active only while a move arms it.

    With n the constraint's axis in world coordinates (a column of R_world_frame) and J the ee's whole-body Jacobian
    (world axes; J_p its linear rows, J_w its angular rows):

    * position, value s = n . (p - o) [m] (o the frame's origin; the start pose for "ee"), as a velocity damper:
      "<": n^T J_p v <= g (bound - s); ">": -n^T J_p v <= g (s - bound); "=": n^T J_p v = g (bound - s),
      g = ``row_gain`` [1/s]: the allowed speed towards the bound shrinks to zero at it, so it is approached
      exponentially and not crossed beyond the linearisation error;
    * velocity, value n^T J v (J_p or J_w): "<": n^T J v <= bound; ">": -n^T J v <= -bound; "=": n^T J v = bound.

    A named frame is taken at its pose of this tick (its own motion is not differentiated). Disarmed (between
    moves), the term returns no rows.
    """

    priority = 1

    def __init__(self, spec: MoveConstraint) -> None:
        self.spec = spec
        self._T_start: np.ndarray | None = None

    @property
    def armed(self) -> bool:
        return self._T_start is not None

    def arm(self, T_world_start: np.ndarray) -> None:
        """Activate the rows for a move that starts at the ee pose ``T_world_start``."""
        self._T_start = np.array(T_world_start, dtype=float)

    def disarm(self) -> None:
        self._T_start = None

    def compute(self, robot: RobotModel, kin: Kinematics, ctx: TickContext) -> Constraint:
        s = self.spec
        name = f"move_row:{s.name}"
        if self._T_start is None:
            return Constraint(name, robot.nv)
        if s.frame == "world":
            R, o = np.eye(3), np.zeros(3)
        elif s.frame == "ee":
            if s.quantity == "position":
                R, o = self._T_start[:3, :3], self._T_start[:3, 3]
            else:
                R, o = kin.T[:3, :3], kin.T[:3, 3]
        else:
            Tf = robot.fk(kin.q, s.frame)
            R, o = Tf[:3, :3], Tf[:3, 3]
        n = R[:, int(s._idx[0])]
        rows = kin.J[:3] if s.linear else kin.J[3:]
        g = (n @ rows).reshape(1, -1)
        if s.quantity == "position":
            value = float(n @ (kin.T[:3, 3] - o))
            k = s.row_gain
            if s.relation == "<":
                return Constraint(name, robot.nv, G=g, h=np.array([k * (s.bound - value)]))
            if s.relation == ">":
                return Constraint(name, robot.nv, G=-g, h=np.array([k * (value - s.bound)]))
            return Constraint(name, robot.nv, A=g, b=np.array([k * (s.bound - value)]))
        if s.relation == "<":
            return Constraint(name, robot.nv, G=g, h=np.array([s.bound]))
        if s.relation == ">":
            return Constraint(name, robot.nv, G=-g, h=np.array([-s.bound]))
        return Constraint(name, robot.nv, A=g, b=np.array([s.bound]))

    def __repr__(self) -> str:
        return f"MoveConstraintRow({self.spec.describe()!r}, armed={self.armed})"
