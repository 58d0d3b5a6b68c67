"""ForceInsertion: SPEC 8's force insertion ("FI") over a robot from a given rough alignment, retried from a
shifted search when the check fails; the runner of :func:`wbc.executive.strategies.force_insertion_tree`.

It sees the robot through its interface only (boundary 1 of DESIGN.md): it is given a rough alignment,
T_<frame>_hole, the pose of the hole in a frame of the robot (``config.alignment_frame``, the base by default: what a
visual servo or, in a simulation without vision, the ground truth provides; board axes, z out of the surface towards
the robot), and runs the force skills (:mod:`wbc.executive.force_skills`: approach, touch, find the hole, insert,
check, each one arm-only constrained move under the force safety limit ``config.safety_force``) in up to
``config.max_attempts`` attempts (:class:`wbc.executive.attempts.Attempts`, the next spiral planned by
:func:`wbc.executive.search_plan.next_search`), then the release after a passed check. A move that faults or is halted
ends the insertion. The choice of the spiral's defaults is in the README ("The force insertion alone").
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import py_trees

from wbc.errors import ConfigError
from wbc.executive.context import RobotContext
from wbc.executive.executive import Executive
from wbc.executive.params import ATTEMPT_TIME, RELEASE_TIME, InsertionConfig
from wbc.executive.records import PHASES, RELEASE, ForceTrace, InsertionResult
from wbc.executive.search_plan import SearchPlan
from wbc.executive.strategies import force_insertion_tree
from wbc.geometry.pose_error import check_target
from wbc.model.robot_model import RobotModel
from wbc.moves import MoveSample, MoveStatus
from wbc.robot_interface import RobotInterface


class ForceInsertion:
    """SPEC 8's force insertion over a robot from a given rough alignment (see the module docstring).

    ``model``: the controller's :class:`wbc.RobotModel` (with a base, for the base-frame alignment); ``controller``:
    an arm-only controller over it (:func:`wbc.moves.make_controller`: the QP controller with the base locked, or
    RMRC with ``lock_base=True``); ``config``: :class:`InsertionConfig`.

    It runs :func:`wbc.executive.strategies.force_insertion_tree` (the same force skills as the FI and VS-FI trees)
    on a :class:`wbc.executive.RobotContext` over the robot, ticked by :class:`wbc.executive.Executive` in robot
    time, bounded by :data:`wbc.executive.params.ATTEMPT_TIME` per attempt plus
    :data:`wbc.executive.params.RELEASE_TIME`.
    """

    def __init__(self, model: RobotModel, controller, config: InsertionConfig | None = None) -> None:
        if not isinstance(model, RobotModel):
            raise ConfigError(f"model must be a wbc.RobotModel; got {type(model).__name__}")
        self.model = model
        self.controller = controller
        self.config = config or InsertionConfig()
        self.config.validate()
        c = self.config
        if c.alignment_frame not in ("world", "ee"):
            model.frame_id(c.alignment_frame)          # a ModelError naming the valid frames

    def tree(self, ctx: RobotContext) -> py_trees.behaviour.Behaviour:
        """The insertion's tree over a :class:`wbc.executive.RobotContext`."""
        return force_insertion_tree(ctx, self.config.max_attempts)

    def run(self, robot: RobotInterface, T_frame_hole: np.ndarray, *, record: bool = True,
            on_tick: Callable[[MoveSample], None] | None = None) -> InsertionResult:
        """Run the insertion on ``robot`` from the rough alignment ``T_frame_hole`` (4, 4), the hole's pose in
        ``config.alignment_frame`` (board axes, z out of the surface). ``record``: keep the force trace;
        ``on_tick``: called after every control tick of a move with its sample (e.g. to log ground truth)."""
        T_fh = check_target(T_frame_hole)
        c = self.config
        ctx = RobotContext(robot, self.model, insertion=c, controllers={"arm": self.controller})
        rows: list[tuple] = []
        names = list(PHASES) + [RELEASE]
        if record:
            def trace_tick(s: MoveSample) -> None:
                f = s.wrench_ee
                k = names.index(ctx.phase) if ctx.phase in names else 0
                rows.append((s.t, float(f[0]), float(f[1]), float(f[2]), k, max(ctx.attempt, 1)))
            ctx.tick_hooks.append(trace_tick)
        if on_tick is not None:
            ctx.tick_hooks.append(on_tick)
        ex = Executive(ctx, self.tree(ctx), max_sim_time=c.max_attempts * ATTEMPT_TIME + RELEASE_TIME)
        t_first = robot.time()
        ex.run({"/wbc/alignment": (T_fh, c.alignment_frame), "/wbc/search_plan": SearchPlan()})
        attempts = ctx.log.attempts
        check_passed = bool(attempts) and attempts[-1].check_passed
        t_end = attempts[-1].t_end if attempts else robot.time()
        aborted = None
        if attempts and not check_passed:
            last = attempts[-1].phases[-1] if attempts[-1].phases else None
            if last is not None and last.status in (MoveStatus.FAULTED.value, MoveStatus.HALTED.value):
                aborted = f"attempt {attempts[-1].index}, {last.name}: {last.message}"
        release_time, released = 0.0, None
        rel = [p for p in ctx.log.phases if p.name == RELEASE]
        if check_passed and rel:
            released = rel[-1].ok
            attempts[-1].phases.append(rel[-1])
            release_time = rel[-1].t_end - t_end
        trace = None
        if record:
            a = np.array(rows, dtype=float).reshape(-1, 6)
            trace = ForceTrace(t=a[:, 0].copy(), force=a[:, 1:4].copy(), phase=a[:, 4].astype(int),
                               attempt=a[:, 5].astype(int))
        return InsertionResult(success=check_passed, check_passed=check_passed, attempts=len(attempts),
                               sim_time_s=t_end - t_first, attempt_results=list(attempts), config=c.to_dict(),
                               release_time_s=release_time, released=released, aborted=aborted, trace=trace)


__all__ = ["ForceInsertion"]
