"""MoveSkill: a py_trees behaviour that runs one constrained move (:class:`wbc.moves.MoveExecution`) on the context.

initialise() builds the move from its request factory (which may read the blackboard) and starts it; update() is
RUNNING while the move runs and then SUCCESS or FAILURE by the skill's ``judge`` of the :class:`wbc.moves.MoveResult`;
terminate() cancels a move still running when the skill is pre-empted. A move that faulted or was halted by the arm's
safety sets the blackboard's ``/wbc/fatal`` (the attempt loop aborts on it). The skill knows nothing of the strategy
it serves: what it moves, and what counts as success, are given to it.
"""

from __future__ import annotations

from collections.abc import Callable

import py_trees
from py_trees.common import Access, Status

from wbc.moves import MoveResult, MoveStatus

from .context import MoveRequest, RobotContext

#: judge(result) -> (ok, label, value of the ending constraint or None)
Judge = Callable[[MoveResult], tuple[bool, str, float | None]]


def completed(label_ok: str, label_fail: str) -> Judge:
    """A judge for moves that must complete."""
    def judge(res: MoveResult) -> tuple[bool, str, float | None]:
        if res.completed:
            return True, label_ok, None
        return False, f"{label_fail} ({res.message})", None
    return judge


def stopped_by(name: str, label_ok: str, label_fail: str) -> Judge:
    """A judge for moves that must end on the hard limit ``name``."""
    def judge(res: MoveResult) -> tuple[bool, str, float | None]:
        for e in res.ended_by:
            if e.name == name:
                return True, label_ok, float(e.value)
        return False, label_fail, None
    return judge


class MoveSkill(py_trees.behaviour.Behaviour):
    """Run the move ``request()`` builds; ``judge`` decides success (see the module docstring); ``on_result`` (if
    given) sees every result (e.g. to keep it on the blackboard). A request factory may return a sentence instead
    of a move: there is nothing to do, and the skill succeeds with that sentence as its feedback."""

    def __init__(self, name: str, ctx: RobotContext, request: Callable[[], MoveRequest | str], judge: Judge,
                 on_result: Callable[[MoveResult, bool], None] | None = None) -> None:
        super().__init__(name=name)
        self.ctx, self.request, self.judge, self.on_result = ctx, request, judge, on_result
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key("/wbc/fatal", access=Access.WRITE)
        self._move = None
        self._skip: str | None = None

    def initialise(self) -> None:
        self.feedback_message = "starting"
        self.ctx.phase = self.name
        req = self.request()
        self._skip = req if isinstance(req, str) else None
        self._move = None if self._skip is not None else self.ctx.start_move(req)

    def update(self) -> Status:
        if self._skip is not None:
            self.feedback_message = self._skip
            self.ctx.event(f"{self.name}: {self._skip}")
            return Status.SUCCESS
        mv = self._move
        if mv is None:
            return Status.FAILURE
        if not mv.done:
            self.feedback_message = f"{mv.elapsed:.1f} s"
            return Status.RUNNING
        res = mv.result()
        ok, label, value = self.judge(res)
        if res.status in (MoveStatus.FAULTED, MoveStatus.HALTED):
            ok = False
            label = f"{self.name}: {res.message}"
            self.bb.set("/wbc/fatal", label, overwrite=True)
        self.ctx.record(self.name, res, ok, label, value)
        if self.on_result is not None:
            self.on_result(res, ok)
        self.feedback_message = label
        self._move = None
        return Status.SUCCESS if ok else Status.FAILURE

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self._move is not None and not self._move.done:
            self._move.cancel(f"{self.name} pre-empted")
        if new_status == Status.INVALID:
            self._move = None


__all__ = ["Judge", "MoveSkill", "completed", "stopped_by"]
