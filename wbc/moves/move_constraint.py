"""MoveConstraint: the compatibility constructor of the three uses of a condition.

``MoveConstraint(quantity, axes, relation, bound, mode="hard", **params)`` returns a :class:`wbc.moves.HardStop`
(``mode="hard"``), a :class:`wbc.moves.Regulator` (``"regulator"``: ``gain``, ``max_speed``) or a
:class:`wbc.moves.QpRow` (``"row"``: ``row_gain``), built from the same arguments; ``MoveConstraint.until(...)``
is :meth:`wbc.moves.HardStop.until`. Every use counts as a MoveConstraint for ``isinstance``. New code names the
use it means.
"""

from __future__ import annotations

from abc import ABC

from wbc.errors import ConstraintSpecError
from wbc.moves.hard_stop import HardStop
from wbc.moves.qp_row import QpRow
from wbc.moves.regulator import Regulator

#: mode -> use
USES = {"hard": HardStop, "regulator": Regulator, "row": QpRow}
MODES = tuple(USES)


class MoveConstraint(ABC):  # noqa: B024 (no abstract method: an ABC for its register(), the uses' common name)
    """``MoveConstraint(quantity, axes, relation, bound, mode="hard", **params)``: the use ``mode`` names (see the
    module docstring); an unknown mode raises :class:`wbc.ConstraintSpecError` naming the valid ones."""

    def __new__(cls, quantity: str, axes, relation: str, bound: float, mode: str = "hard", **params):
        if mode not in USES:
            raise ConstraintSpecError(f"unknown mode {mode!r}; valid modes: {', '.join(MODES)} (a regulator needs "
                                      "a gain)")
        return USES[mode](quantity, axes, relation, bound, **params)

    @classmethod
    def until(cls, quantity: str, axes, relation: str, bound: float, **kwargs) -> HardStop:
        """:meth:`wbc.moves.HardStop.until`: the hard stop that ends a move when ``value <relation> bound``."""
        return HardStop.until(quantity, axes, relation, bound, **kwargs)


for _use in USES.values():
    MoveConstraint.register(_use)

__all__ = ["MODES", "MoveConstraint"]
