"""LockedJoints: hold chosen inputs at zero (e.g. the base during arm-only fine moves)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from wbc.constraints.constraint import Constraint, ConstraintTerm, TickContext

from wbc.errors import unknown_name
from wbc.model.robot_model import Kinematics, RobotModel


class LockedJoints(ConstraintTerm):
    """v_i = 0 for the named inputs (bounds lb = ub = 0). ``"base"`` names all the base's inputs.

    Names are the robot's input names (``robot.input_names``: 'v', 'omega' or 'vx', 'vy', 'wz', then the arm joints).
    """

    priority = 3

    def __init__(self, names: Iterable[str]) -> None:
        self.names = tuple(names)
        self._cache: tuple[int, np.ndarray] | None = None

    def indices(self, robot: RobotModel) -> np.ndarray:
        """Sorted indices of the named inputs in v, or :class:`wbc.ModelError` for an unknown name."""
        idx = []
        for n in self.names:
            if n == "base":
                idx.extend(range(robot.n_base))
            elif n in robot.input_names:
                idx.append(robot.input_names.index(n))
            else:
                raise unknown_name("input", n, list(robot.input_names) + ["base"])
        return np.array(sorted(set(idx)), dtype=int)

    def box(self, robot: RobotModel) -> Constraint:
        """The bounds 0 <= v_i <= 0 on the named inputs (they do not depend on the tick)."""
        if self._cache is None or self._cache[0] != id(robot):
            self._cache = (id(robot), self.indices(robot))
        idx = self._cache[1]
        if len(idx) == 0:
            return Constraint("locked_joints", robot.nv)
        zeros = np.zeros(len(idx))
        return Constraint.box("locked_joints", robot.nv, idx, zeros, zeros)

    def compute(self, robot: RobotModel, kin: Kinematics, ctx: TickContext) -> Constraint:
        return self.box(robot)
