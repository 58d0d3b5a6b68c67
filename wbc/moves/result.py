"""What a constrained move returns: its status, how far it got, what ended it, and a trace for plots."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from wbc.moves.condition import Condition


class MoveStatus(enum.StrEnum):
    """How a move ended: its motion completed; a hard limit tripped (:attr:`MoveResult.ended_by` says which);
    the timeout passed; the robot's safety halted the arm (e.g. a lost heartbeat); or the controller failed
    (a solver error or a malformed reference: :attr:`MoveResult.message`); or its owner cancelled it."""

    COMPLETED = "completed"
    STOPPED_BY_CONSTRAINT = "stopped_by_constraint"
    TIMEOUT = "timeout"
    HALTED = "halted"
    FAULTED = "faulted"
    CANCELLED = "cancelled"


class ConstraintEvent(NamedTuple):
    """A hard stop that tripped: the condition (a :class:`wbc.moves.HardStop`), the value it measured [its unit], and
    the robot's time [s]."""

    constraint: Condition
    value: float
    time: float

    @property
    def name(self) -> str:
        return self.constraint.name

    def to_dict(self) -> dict:
        return {"name": self.constraint.name, "constraint": self.constraint.describe(), "value": self.value,
                "time": self.time}


@dataclass
class MoveTrace:
    """One row per control tick (the start sample, then the sample after each step): time [s], measured ee position
    in the move's frame [m] (the model's forward kinematics of the measured joints, in the world, or in the moving
    frame of a move given one: :class:`wbc.moves.MoveExecution`'s ``frame_motion``), estimated wrench in the ee's
    axes [N, Nm], the reference position [m] in the same frame, and whether any regulator acted."""

    t: list = field(default_factory=list)
    position: list = field(default_factory=list)
    wrench: list = field(default_factory=list)
    reference: list = field(default_factory=list)
    regulating: list = field(default_factory=list)

    def append(self, t: float, position: np.ndarray, wrench: np.ndarray, reference: np.ndarray,
               regulating: bool) -> None:
        self.t.append(t)
        self.position.append(position.copy())
        self.wrench.append(wrench.copy())
        self.reference.append(reference.copy())
        self.regulating.append(regulating)

    def __len__(self) -> int:
        return len(self.t)

    def arrays(self) -> dict[str, np.ndarray]:
        """The trace as arrays: t (N,), position (N, 3), wrench (N, 6), reference (N, 3), regulating (N,)."""
        n = len(self.t)
        return {"t": np.asarray(self.t, dtype=float),
                "position": np.asarray(self.position, dtype=float).reshape(n, 3),
                "wrench": np.asarray(self.wrench, dtype=float).reshape(n, 6),
                "reference": np.asarray(self.reference, dtype=float).reshape(n, 3),
                "regulating": np.asarray(self.regulating, dtype=bool)}


def _json_float(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


@dataclass
class MoveResult:
    """The outcome of :func:`wbc.moves.run_move`, what an executive reasons over.

    ``status`` (:class:`MoveStatus`); ``progress`` how close the motion got to completion in [0, 1] (1 when
    completed; NaN for a primitive without a defined end, e.g. a plain :class:`wbc.moves.Velocity`: use
    ``distance``); ``ended_by`` the hard limits that tripped (empty unless stopped by a constraint), each a
    :class:`ConstraintEvent` (constraint, value, time); ``duration`` [s] from start to end on the robot's clock;
    ``distance`` [m] the net displacement of the ee from start to end, ``displacement`` (3,) its world vector;
    ``T_start``, ``T_end`` the measured ee poses; ``primitive`` its description; ``message`` a one-line account;
    ``ticks`` control periods run; ``regulated_ticks`` ticks in which a regulator acted; ``trace`` (None unless
    recorded); ``end_wrench`` (6,) the estimated wrench [N, Nm] in the ee's axes at the last sample.
    """

    status: MoveStatus
    progress: float
    ended_by: list[ConstraintEvent]
    duration: float
    start_time: float
    end_time: float
    distance: float
    displacement: np.ndarray
    T_start: np.ndarray
    T_end: np.ndarray
    primitive: dict
    message: str
    ticks: int
    regulated_ticks: int = 0
    trace: MoveTrace | None = None
    end_wrench: np.ndarray | None = None

    @property
    def completed(self) -> bool:
        return self.status is MoveStatus.COMPLETED

    @property
    def stopped(self) -> bool:
        """True when a hard limit ended the move."""
        return self.status is MoveStatus.STOPPED_BY_CONSTRAINT

    def stopped_by(self, constraint: Condition | str) -> bool:
        """Whether this constraint (or the constraint of this name) tripped."""
        return self.event(constraint) is not None

    def event(self, constraint: Condition | str) -> ConstraintEvent | None:
        """The trip event of this constraint (object or name), or None."""
        for e in self.ended_by:
            if e.constraint is constraint or e.constraint.name == constraint:
                return e
        return None

    def to_dict(self, trace: bool = False) -> dict:
        """JSON-ready dict (NaN progress becomes null); ``trace=True`` adds the trace's arrays as lists."""
        d = {"status": self.status.value, "progress": _json_float(self.progress),
             "ended_by": [e.to_dict() for e in self.ended_by], "duration": self.duration,
             "start_time": self.start_time, "end_time": self.end_time, "distance": self.distance,
             "displacement": self.displacement.tolist(), "primitive": self.primitive, "message": self.message,
             "ticks": self.ticks, "regulated_ticks": self.regulated_ticks,
             "end_wrench": None if self.end_wrench is None else [float(x) for x in self.end_wrench]}
        if trace and self.trace is not None:
            d["trace"] = {k: v.tolist() for k, v in self.trace.arrays().items()}
        return d

    def __repr__(self) -> str:
        ended = ", ".join(f"{e.name}={e.value:.3g}@{e.time:.3f}s" for e in self.ended_by)
        return (f"MoveResult({self.status.value}, progress={self.progress:.3f}, duration={self.duration:.3f} s"
                + (f", ended_by=[{ended}]" if ended else "") + ")")
