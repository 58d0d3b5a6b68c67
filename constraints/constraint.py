"""The value a constraint term returns (:class:`Constraint`) and the base class of constraint terms.

A constraint term looks at the current kinematics and returns rows over the control inputs v:

* inequality rows ``G v <= h``;
* equality rows ``A v = b``;
* per-input bounds ``lb <= v <= ub`` (a box; most limits of a robot are boxes, and solvers treat boxes cheaply).

Only active rows are returned: an inactive row is dropped, never written as an infinite bound. A term with nothing
to say this tick returns a Constraint whose ``inactive`` is True.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from wbc.robot_model import Kinematics, RobotModel


def _empty(nv: int) -> np.ndarray:
    return np.zeros((0, nv))


@dataclass
class Constraint:
    """Rows of one constraint term over the (nv,) control inputs (see the module docstring)."""

    name: str
    nv: int
    G: np.ndarray = field(default=None)  # type: ignore[assignment]
    h: np.ndarray = field(default=None)  # type: ignore[assignment]
    A: np.ndarray = field(default=None)  # type: ignore[assignment]
    b: np.ndarray = field(default=None)  # type: ignore[assignment]
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.G is None:
            self.G, self.h = _empty(self.nv), np.zeros(0)
        if self.A is None:
            self.A, self.b = _empty(self.nv), np.zeros(0)

    @property
    def inactive(self) -> bool:
        return len(self.h) == 0 and len(self.b) == 0 and self.lb is None and self.ub is None

    def satisfied(self, v: np.ndarray, tol: float = 1e-6) -> bool:
        """Whether v meets every row of this constraint within ``tol``."""
        ok = bool(np.all(self.G @ v <= self.h + tol)) and bool(np.all(np.abs(self.A @ v - self.b) <= tol))
        if self.lb is not None:
            ok = ok and bool(np.all(v >= self.lb - tol))
        if self.ub is not None:
            ok = ok and bool(np.all(v <= self.ub + tol))
        return ok


@dataclass
class TickContext:
    """What a constraint term may need besides the kinematics: the control period and the previous command."""

    dt: float
    v_prev: np.ndarray


class ConstraintTerm(ABC):
    """A source of rows; subclasses implement :meth:`compute`.

    ``priority`` decides which bound wins when two terms' boxes cross (hardware limits over safety dampers over
    comfort limits): the controller intersects boxes from the highest priority down, clipping each lower-priority
    bound into the box the higher ones left.
    """

    priority: int = 1

    @abstractmethod
    def compute(self, robot: RobotModel, kin: Kinematics, ctx: TickContext) -> Constraint:
        """This tick's active rows."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
