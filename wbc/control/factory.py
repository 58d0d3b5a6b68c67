"""make_controller: the controller a constrained move runs on, by kind ("qp" or "rmrc")."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

from wbc.constraints import ConstraintTerm, LockedJoints
from wbc.control.protocol import Controller
from wbc.control.qp_controller import QPController, default_constraints
from wbc.control.rmrc import RMRC
from wbc.errors import ConfigError, WbcError
from wbc.model.robot_model import RobotModel


@runtime_checkable
class RowSource(Protocol):
    """A move condition that compiles to a QP row: ``row()`` returns its constraint term (the same object on every
    call), which the move runner arms for the move (wbc.moves' row conditions)."""

    def row(self) -> ConstraintTerm: ...


def _row_term(r: object) -> ConstraintTerm:
    """The QP row term of a row condition, or :class:`ConfigError`."""
    try:
        term = r.row() if isinstance(r, RowSource) else None
    except WbcError:
        term = None
    if not isinstance(term, ConstraintTerm):
        raise ConfigError(f"rows must be MoveConstraints with mode 'row'; got {r!r}")
    return term


def make_controller(model: RobotModel, kind: str = "qp", *, arm_only: bool = True, lock_arm: bool = False,
                    rows: Sequence[RowSource] = (), dt: float = 0.002, **kwargs) -> Controller:
    """A controller for :func:`wbc.moves.run_move`: ``kind`` "qp" (wbc.QPController with its default constraint
    rows, plus LockedJoints(["base"]) when ``arm_only`` and the model has a base, plus the QP rows of the ``rows``
    conditions: wbc.moves' MoveConstraints with mode "row") or "rmrc" (wbc.RMRC with ``lock_base=arm_only``; it
    cannot take rows). ``lock_arm=True`` (QP only, with ``arm_only=False``): the arm's joints locked, the base alone
    moves (:class:`wbc.moves.DrivePath`). ``kwargs`` go to the constructor."""
    terms = [_row_term(r) for r in rows]
    if kind == "qp":
        cons = list(kwargs.pop("constraints", default_constraints(model)))
        if arm_only and model.base is not None:
            cons.append(LockedJoints(["base"]))
        if lock_arm:
            if arm_only or model.base is None:
                raise ConfigError("lock_arm=True needs a model with a base and arm_only=False (the base must move)")
            cons.append(LockedJoints([model.input_names[i] for i in range(model.n_base, model.nv)]))
        cons.extend(terms)
        return QPController(model, dt=dt, constraints=cons, **kwargs)
    if kind == "rmrc":
        if lock_arm:
            raise ConfigError("RMRC cannot lock the arm; use kind='qp' for a base-only drive")
        if rows:
            raise ConfigError("RMRC has no constraint rows; use kind='qp' for row constraints")
        return RMRC(model, dt=dt, lock_base=arm_only, **kwargs)
    raise ConfigError(f"unknown controller kind {kind!r}; valid: qp, rmrc")
