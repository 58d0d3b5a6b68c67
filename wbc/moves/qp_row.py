"""QpRow: a condition used as a QP row over the control inputs, keeping the value inside its envelope while a move
arms it (a :class:`wbc.constraints.ConstraintTerm`: put it among the controller's constraints, e.g.
``wbc.moves.make_controller(model, rows=[row])``; the move runner arms it for the duration of the move).

With n the condition's axis in world coordinates (a column of R_world_frame) and J the ee's whole-body Jacobian
(world axes; J_p its linear rows, J_w its angular rows):

* position, value s = n . (p - o) [m] (o the frame's origin; the start pose for "ee"), as a velocity damper:
  "<": n^T J_p v <= g (bound - s); ">": -n^T J_p v <= g (s - bound); "=": n^T J_p v = g (bound - s),
  g = ``row_gain`` [1/s]: the allowed speed towards the bound shrinks to zero at it, so it is approached
  exponentially and not crossed beyond the linearisation error;
* velocity, value n^T J v (J_p or J_w): "<": n^T J v <= bound; ">": -n^T J v <= -bound; "=": n^T J v = bound.

A named frame is taken at its pose of this tick (its own motion is not differentiated). Disarmed (between moves),
the term returns no rows. A force cannot be a row (the QP is over velocities and has no force model), nor can a
magnitude (not linear in the velocities) or an orientation (bound the angular velocity instead).
"""

from __future__ import annotations

import numpy as np

from wbc.constraints import Constraint, ConstraintTerm, TickContext
from wbc.errors import ConstraintSpecError
from wbc.geometry.validation import finite
from wbc.model.robot_model import Kinematics, RobotModel
from wbc.moves.condition import Condition

#: the rate [1/s] at which a position row's allowed speed towards its bound shrinks, unless given
DEFAULT_ROW_GAIN = 10.0


class QpRow(Condition, ConstraintTerm):
    """Keep the value inside the envelope through a QP row (see the module docstring). Parameters as for
    :class:`wbc.moves.Condition`, plus ``row_gain`` (position rows only: g [1/s], positive; default
    :data:`DEFAULT_ROW_GAIN`, as in :class:`wbc.constraints.CartesianBound`)."""

    mode = "row"
    priority = 1

    def __init__(self, quantity: str, axes, relation: str, bound: float, *, row_gain: float | None = None,
                 tolerance: float | None = None, frame: str = "ee", name: str | None = None,
                 robot: RobotModel | None = None, **others) -> None:
        super().__init__(quantity, axes, relation, bound, tolerance=tolerance, frame=frame, name=name, robot=robot,
                         **others)
        if quantity == "force":
            raise ConstraintSpecError("a force cannot be a QP row (the controller's QP is over velocities and "
                                      "has no force model); use a HardStop (mode 'hard') to stop on it or a "
                                      "Regulator (mode 'regulator') to adjust the motion")
        if self.magnitude:
            raise ConstraintSpecError(f"a row needs a single axis (a magnitude such as {''.join(self.axes)!r} is "
                                      "not linear in the velocities); give one row per axis")
        if quantity == "position" and not self.linear:
            raise ConstraintSpecError("position rows take linear axes (x, y, z) only: an orientation bound is "
                                      "not linear in the velocities; bound the angular velocity instead, or use "
                                      "a HardStop (mode 'hard')")
        self.row_gain = DEFAULT_ROW_GAIN if row_gain is None else finite("row_gain", row_gain, ConstraintSpecError)
        if self.row_gain <= 0.0:
            raise ConstraintSpecError(f"row_gain must be positive [1/s]; got {row_gain}")
        if quantity != "position" and row_gain is not None:
            raise ConstraintSpecError("row_gain applies only to position rows")
        self._T_start: np.ndarray | None = None

    # ------------------------------------------------------------------ the term
    def row(self) -> QpRow:
        """The QP row term: this object itself (the same on every call)."""
        return self

    @property
    def armed(self) -> bool:
        return self._T_start is not None

    def arm(self, T_world_start: np.ndarray) -> None:
        """Activate the rows for a move that starts at the ee pose ``T_world_start``."""
        self._T_start = np.array(T_world_start, dtype=float)

    def disarm(self) -> None:
        self._T_start = None

    def compute(self, robot: RobotModel, kin: Kinematics, ctx: TickContext) -> Constraint:
        name = f"move_row:{self.name}"
        if self._T_start is None:
            return Constraint(name, robot.nv)
        if self.frame == "world":
            R, o = np.eye(3), np.zeros(3)
        elif self.frame == "ee":
            if self.quantity == "position":
                R, o = self._T_start[:3, :3], self._T_start[:3, 3]
            else:
                R, o = kin.T[:3, :3], kin.T[:3, 3]
        else:
            Tf = robot.fk(kin.q, self.frame)
            R, o = Tf[:3, :3], Tf[:3, 3]
        n = R[:, int(self._idx[0])]
        rows = kin.J[:3] if self.linear else kin.J[3:]
        g = (n @ rows).reshape(1, -1)
        if self.quantity == "position":
            value = float(n @ (kin.T[:3, 3] - o))
            k = self.row_gain
            if self.relation == "<":
                return Constraint(name, robot.nv, G=g, h=np.array([k * (self.bound - value)]))
            if self.relation == ">":
                return Constraint(name, robot.nv, G=-g, h=np.array([k * (value - self.bound)]))
            return Constraint(name, robot.nv, A=g, b=np.array([k * (self.bound - value)]))
        if self.relation == "<":
            return Constraint(name, robot.nv, G=g, h=np.array([self.bound]))
        if self.relation == ">":
            return Constraint(name, robot.nv, G=-g, h=np.array([-self.bound]))
        return Constraint(name, robot.nv, A=g, b=np.array([self.bound]))

    def _extra_repr(self) -> str:
        return f", row_gain={self.row_gain:g}, armed={self.armed}"


#: the row term's former name (a QP row and its condition are one object now)
MoveConstraintRow = QpRow

__all__ = ["DEFAULT_ROW_GAIN", "MoveConstraintRow", "QpRow"]
