"""VelocityLimit: every control input within its limit (arm joint rates, base v and omega)."""

from __future__ import annotations

import numpy as np
from wbc.constraints.constraint import Constraint, ConstraintTerm, TickContext

from wbc.errors import ConfigError
from wbc.model.robot_model import Kinematics, RobotModel
from wbc.settings import Setting


def _scale(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must lie in (0, 1]; got {value!r}") from None
    if not (np.isfinite(v) and 0.0 < v <= 1.0):
        raise ConfigError(f"{name} must lie in (0, 1]; got {value!r}")
    return v


class VelocityLimit(ConstraintTerm):
    """|v_i| <= scale v_max_i for every input, with v_max from the robot description (SI: m/s, rad/s).

    ``scale`` in (0, 1] runs the robot below its rated speeds. Inputs with an infinite limit get no bound.
    """

    priority = 3
    scale = Setting(lambda name, v: _scale(name, v), "fraction (0, 1] of the rated speeds")

    def __init__(self, scale: float = 1.0) -> None:
        self.scale = scale
        self._cache: tuple[tuple, Constraint] | None = None

    def limits(self, robot: RobotModel) -> np.ndarray:
        """(nv,) scale v_max [m/s, rad/s], the bound on each input's speed (inf: none)."""
        return self.scale * robot.v_max

    def box(self, robot: RobotModel) -> Constraint:
        """The bounds -limit <= v_i <= limit on the inputs with a finite limit; the same object while neither the
        robot nor the scale changes (they do not depend on the tick)."""
        key = (id(robot), self.scale)
        if self._cache is None or self._cache[0] != key:
            ub = self.limits(robot)
            idx = np.flatnonzero(np.isfinite(ub))
            self._cache = (key, Constraint.box("velocity_limit", robot.nv, idx, -ub[idx], ub[idx]))
        return self._cache[1]

    def compute(self, robot: RobotModel, kin: Kinematics, ctx: TickContext) -> Constraint:
        return self.box(robot)
