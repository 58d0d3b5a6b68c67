"""MoveRequest: what a skill asks the context to run, one constrained move."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from wbc.moves import Condition, MoveSample, Primitive


@dataclass(frozen=True)
class MoveRequest:
    """A constrained move to start: ``primitive``, its ``constraints`` (:class:`wbc.moves.HardStop` and
    :class:`wbc.moves.Regulator` conditions; the force safety limit is added by the context), the controller
    ``role`` ("arm": arm-only; "whole": base and arm; "drive": the base alone, the arm locked), ``timeout`` [s],
    ``on_tick`` called with every sample of the move; ``contact``: the tool works on the board (touching it, or
    about to), so that, beside a moving line, the base holds its heading meanwhile (a turn would swing the tool
    along its axis, into or out of the board); ``yields_across``: the move is held by the board through the plug (a
    push, the check's pull, the release), so that, beside a moving line, the tool gives way across its axis to the force
    it feels there (:meth:`RobotContext.start_move`)."""

    primitive: Primitive
    constraints: Sequence[Condition] = ()
    role: str = "arm"
    timeout: float = 30.0
    on_tick: Callable[[MoveSample], None] | None = None
    contact: bool = False
    yields_across: bool = False


__all__ = ["MoveRequest"]
