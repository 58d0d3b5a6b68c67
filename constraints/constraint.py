"""The value a constraint term returns (:class:`Constraint`) and the base class of constraint terms.

A constraint term looks at the current kinematics and returns rows over the control inputs v:

* inequality rows ``G v <= h``;
* equality rows ``A v = b``;
* per-input bounds ``lb_i <= v_i <= ub_i`` (a box; most limits of a robot are boxes, and solvers treat boxes
  cheaply), held sparsely: only the inputs a term bounds, on the side it bounds.

Only active rows are returned: an inactive row is dropped, never written as an infinite bound. A term with nothing
to say this tick returns a Constraint whose ``inactive`` is True. The controller intersects the terms' boxes in
priority order (:func:`merge_bounds`; :func:`merge_box` for dense bounds).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from wbc.model.robot_model import Kinematics, RobotModel


@njit(cache=True)
def merge_box(lb: np.ndarray, ub: np.ndarray, clb: np.ndarray, cub: np.ndarray) -> None:
    """Intersect [lb, ub] with [clb, cub], each new bound first clipped into the current box (priority order)."""
    for i in range(lb.shape[0]):
        lo, hi = clb[i], cub[i]
        if lo < lb[i]:
            lo = lb[i]
        if lo > ub[i]:
            lo = ub[i]
        if hi > ub[i]:
            hi = ub[i]
        if hi < lb[i]:
            hi = lb[i]
        lb[i] = lo
        ub[i] = hi


@njit(cache=True)
def merge_bounds(lb: np.ndarray, ub: np.ndarray, lo_idx: np.ndarray, lo_val: np.ndarray, hi_idx: np.ndarray,
                 hi_val: np.ndarray) -> None:
    """Intersect the box [lb, ub] with sparse bounds, each first clipped into the current box (priority order)."""
    for k in range(lo_idx.shape[0]):
        i = lo_idx[k]
        lo = min(max(lo_val[k], lb[i]), ub[i])
        lb[i] = lo
    for k in range(hi_idx.shape[0]):
        i = hi_idx[k]
        hi = max(min(hi_val[k], ub[i]), lb[i])
        ub[i] = hi


def _empty(nv: int) -> np.ndarray:
    return np.zeros((0, nv))


_NO_IDX = np.zeros(0, dtype=np.int64)


@dataclass
class Constraint:
    """Rows of one constraint term over the (nv,) control inputs (see the module docstring).

    Bounds are sparse: ``lb_idx``/``lb_val`` hold only the inputs that have an active lower bound, ``ub_idx``/``ub_val``
    those with an active upper bound, so an unbounded side is absent rather than written as an infinity.
    ``labels``: one name per inequality row (what the row is about, e.g. the pair of shapes of a collision row), or
    empty; the QP then calls the rows "<name>[k]".
    """

    name: str
    nv: int
    G: np.ndarray = field(default=None)  # type: ignore[assignment]
    h: np.ndarray = field(default=None)  # type: ignore[assignment]
    A: np.ndarray = field(default=None)  # type: ignore[assignment]
    b: np.ndarray = field(default=None)  # type: ignore[assignment]
    lb_idx: np.ndarray = field(default_factory=lambda: _NO_IDX)
    lb_val: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ub_idx: np.ndarray = field(default_factory=lambda: _NO_IDX)
    ub_val: np.ndarray = field(default_factory=lambda: np.zeros(0))
    labels: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.G is None:
            self.G, self.h = _empty(self.nv), np.zeros(0)
        if self.A is None:
            self.A, self.b = _empty(self.nv), np.zeros(0)

    @classmethod
    def box(cls, name: str, nv: int, idx: np.ndarray, lower: np.ndarray | None, upper: np.ndarray | None
            ) -> Constraint:
        """Bounds lower <= v[idx] <= upper (either side may be None: no bound on that side)."""
        idx = np.asarray(idx, dtype=np.int64)
        con = cls(name, nv)
        if lower is not None:
            con.lb_idx, con.lb_val = idx, np.asarray(lower, dtype=float)
        if upper is not None:
            con.ub_idx, con.ub_val = idx, np.asarray(upper, dtype=float)
        return con

    @property
    def has_bounds(self) -> bool:
        return len(self.lb_idx) > 0 or len(self.ub_idx) > 0

    @property
    def inactive(self) -> bool:
        return len(self.h) == 0 and len(self.b) == 0 and not self.has_bounds

    def satisfied(self, v: np.ndarray, tol: float = 1e-6) -> bool:
        """Whether v meets every row of this constraint within ``tol``."""
        ok = bool(np.all(self.G @ v <= self.h + tol)) and bool(np.all(np.abs(self.A @ v - self.b) <= tol))
        ok = ok and bool(np.all(v[self.lb_idx] >= self.lb_val - tol))
        return ok and bool(np.all(v[self.ub_idx] <= self.ub_val + tol))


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
    #: True for a term whose rows are only inequalities G v <= h (never bounds or equalities): the compiled default
    #: build of QPController (wbc.control.fast_path) takes such terms beside its own
    rows_only: bool = False

    @abstractmethod
    def compute(self, robot: RobotModel, kin: Kinematics, ctx: TickContext) -> Constraint:
        """This tick's active rows."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
