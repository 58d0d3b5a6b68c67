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
    ``on_tick`` called with every sample of the move."""

    primitive: Primitive
    constraints: Sequence[Condition] = ()
    role: str = "arm"
    timeout: float = 30.0
    on_tick: Callable[[MoveSample], None] | None = None


__all__ = ["MoveRequest"]
