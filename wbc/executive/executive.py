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

from .context import RobotContext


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
            msg = node.feedback_message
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

    def run(self, blackboard: dict | None = None) -> ExecutiveResult:
        """Tick the tree until it ends or a bound passes; ``blackboard``: {key: value} set after the clear (the
        run's inputs, e.g. a rough alignment)."""
        ctx = self.ctx
        py_trees.blackboard.Blackboard.clear()
        for key, value in (blackboard or {}).items():
            py_trees.blackboard.Blackboard.set(key, value)
        self.tree.setup()
        t0, w0 = ctx.now(), time.perf_counter()
        ticks, k = 0, 0
        status = Status.RUNNING
        reason = None
        due = True
        try:
            while True:
                if due or k % self.every == 0:
                    self.tree.tick()
                    ticks += 1
                    status = self.root.status
                    if status != Status.RUNNING:
                        break
                if ctx.now() - t0 >= self.max_sim_time:
                    reason = f"the run exceeded its {self.max_sim_time:g} s of robot time"
                    break
                if k % 500 == 0 and time.perf_counter() - w0 >= self.max_wall_time:
                    reason = f"the run exceeded its {self.max_wall_time:g} s of wall time"
                    break
                mv = ctx.move
                running = mv is not None and not mv.done
                ctx.tick()
                k += 1
                due = running and mv.done           # a move ended: the tree reacts in the same control period
        finally:
            if self.root.status == Status.RUNNING:
                self.root.stop(Status.INVALID)
            ctx.halt_motion()
        tip = self.tree.tip()
        success = status == Status.SUCCESS
        if not success and reason is None:
            reason = failure_reason(self.root)
        if reason is not None:
            ctx.event(f"run ended: {reason}")
        return ExecutiveResult(success=success, status="timeout" if status == Status.RUNNING else status.value,
                               reason=None if success else reason, sim_time_s=ctx.now() - t0,
                               wall_time_s=time.perf_counter() - w0, ticks=ticks,
                               tip=None if tip is None else tip.name)


__all__ = ["Executive", "ExecutiveResult", "failure_reason"]
