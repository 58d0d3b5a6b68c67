"""Executive: tick a strategy's tree from the robot's control loop, in robot time, until it ends or a bound passes.

Every control period the context ticks (vision, the running move, heartbeat, step); every ``tree_period`` [s] (20 ms, 50
Hz: the executive's rate, slower than the 500 Hz arm loop that checks the moves' hard limits) the tree ticks once, and
also right after a move has ended, so that the next move starts in the same control period. The run ends when the root
succeeds or fails, after ``max_sim_time`` [s] of robot time, or after ``max_wall_time`` [s] of computing, whichever
comes first; the motion is then stopped. The blackboard is process-global in py_trees: :meth:`Executive.run` clears it
before the run.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import py_trees
from py_trees.common import Status

from wbc.errors import ConfigError
from wbc.executive.context import RobotContext


@dataclass
class ExecutiveResult:
    """How a run ended: ``success`` (the root succeeded), ``status`` (py_trees' status name, or "timeout"),
    ``reason`` (why it failed, None on success), ``sim_time_s`` [s], ``wall_time_s`` [s], ``ticks`` of the tree,
    ``tip`` the behaviour that was running or failed last."""

    success: bool
    status: str
    reason: str | None
    sim_time_s: float
    wall_time_s: float
    ticks: int
    tip: str | None = None


def failure_reason(root: py_trees.behaviour.Behaviour) -> str:
    """The deepest failed behaviour's feedback (or name): why the tree failed."""
    reason = None
    for node in root.iterate():
        if node.status == Status.FAILURE and node is not root:
            # a retry's own feedback ("final failure [...]") only counts its child's failures: the child says why
            msg = "" if isinstance(node, py_trees.decorators.Retry) else node.feedback_message
            if msg:
                reason = msg
            elif reason is None:
                reason = f"{node.name} failed"
    return reason or root.feedback_message or f"{root.name} failed"


class Executive:
    """Runs ``root`` on ``ctx`` (see the module docstring)."""

    def __init__(self, ctx: RobotContext, root: py_trees.behaviour.Behaviour, *, tree_period: float = 0.02,
                 max_sim_time: float = 180.0, max_wall_time: float = 600.0) -> None:
        for name, v in (("tree_period", tree_period), ("max_sim_time", max_sim_time),
                        ("max_wall_time", max_wall_time)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{name} must be a positive number of seconds; got {v!r}")
        self.ctx, self.root = ctx, root
        self.tree = py_trees.trees.BehaviourTree(root)
        self.every = max(1, int(round(tree_period / ctx.robot.control_period)))
        self.max_sim_time, self.max_wall_time = float(max_sim_time), float(max_wall_time)

    def show(self, status: bool = False) -> str:
        """The tree as text (py_trees' unicode rendering)."""
        return py_trees.display.unicode_tree(self.root, show_status=status)

    def begin(self, blackboard: dict | None = None) -> None:
        """Start a run: clear the blackboard, set ``blackboard`` ({key: value}, the run's inputs, e.g. a rough
        alignment), set the tree up. Then call :meth:`step` once per control period until it returns False (a
        caller with its own loop, e.g. an interactive viewer), and :meth:`finish`."""
        ctx = self.ctx
        py_trees.blackboard.Blackboard.clear()
        for key, value in (blackboard or {}).items():
            py_trees.blackboard.Blackboard.set(key, value)
        self.tree.setup()
        self._t0, self._w0 = ctx.now(), time.perf_counter()
        self._ticks, self._k = 0, 0
        self._status = Status.RUNNING
        self._reason: str | None = None
        self._due = True
        self._running = True

    def step(self) -> bool:
        """One control period: the tree if it is due (every ``tree_period`` and right after a move ended), then the
        context's tick (which steps the robot). False once the run has ended (the tree finished or a bound passed);
        the robot is then not stepped."""
        if not self._running:
            return False
        ctx = self.ctx
        if self._due or self._k % self.every == 0:
            self._tick_tree()
            self._ticks += 1
            self._status = self.root.status
            if self._status != Status.RUNNING:
                self._running = False
                return False
        if ctx.now() - self._t0 >= self.max_sim_time:
            self._reason = f"the run exceeded its {self.max_sim_time:g} s of robot time"
            self._running = False
            return False
        if self._k % 500 == 0 and time.perf_counter() - self._w0 >= self.max_wall_time:
            self._reason = f"the run exceeded its {self.max_wall_time:g} s of wall time"
            self._running = False
            return False
        mv = ctx.move
        moving = mv is not None and not mv.done
        ctx.tick()
        self._k += 1
        self._due = moving and mv.done               # a move ended: the tree reacts in the same control period
        return True

    def _tick_tree(self) -> None:
        """One tick of the tree. Without visitors or tick handlers this is py_trees' ``BehaviourTree.tick`` less
        its walk over every node for the (absent) full visitors, which cost more than the tick itself: the root's
        tick generator run out, and the tree's count advanced."""
        tree = self.tree
        if tree.visitors or tree.pre_tick_handlers or tree.post_tick_handlers:
            tree.tick()
            return
        for _ in self.root.tick():
            pass
        tree.count += 1

    def stop(self, reason: str) -> None:
        """End the run early with ``reason`` (e.g. a user's stop); :meth:`finish` then reports it as the failure."""
        if self._running:
            self._reason = str(reason)
            self._running = False

    def finish(self) -> ExecutiveResult:
        """End the run (a tree still running is stopped, the motion halted) and return its result."""
        ctx = self.ctx
        self._running = False
        if self.root.status == Status.RUNNING:
            self.root.stop(Status.INVALID)
        ctx.halt_motion()
        tip = self.tree.tip()
        status = self._status
        success = status == Status.SUCCESS
        reason = self._reason
        if not success and reason is None:
            reason = failure_reason(self.root)
        if reason is not None:
            ctx.event(f"run ended: {reason}")
        return ExecutiveResult(success=success, status="timeout" if status == Status.RUNNING else status.value,
                               reason=None if success else reason, sim_time_s=ctx.now() - self._t0,
                               wall_time_s=time.perf_counter() - self._w0, ticks=self._ticks,
                               tip=None if tip is None else tip.name)

    def run(self, blackboard: dict | None = None) -> ExecutiveResult:
        """Tick the tree until it ends or a bound passes (:meth:`begin`, :meth:`step` in a loop, :meth:`finish`)."""
        self.begin(blackboard)
        try:
            while self.step():
                pass
        finally:
            result = self.finish()
        return result


__all__ = ["Executive", "ExecutiveResult", "failure_reason"]
