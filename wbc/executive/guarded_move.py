"""A guarded move whose force stop is confirmed before the skill takes it as real (touch, insert, push-through).

The move: velocity ``speed`` [m/s] along the tool's +z for at most ``travel`` [m], stopped when F_z <= ``bound``
[N] (a :class:`wbc.moves.HardStop` named ``stop``). A stop is provisional: the arm then holds still for
``c.confirm_window`` [s] (a zero-twist :class:`wbc.moves.Velocity` dwell; the joint servo holds its position), and
the mean F_z over the dwell's last :data:`wbc.executive.params.CONFIRM_TAIL` [s] decides:

* a real contact keeps pressing back, the servo holding its position against the board or the bottomed plug, so
  the reading stays near the bound: F_z <= ``c.confirm_fraction`` x ``bound`` confirms the stop;
* with ``probe`` [m] (the insert: the fins hold the arm's deflection, so a stop between them reads like a bottom-out
  when held still), a stop the dwell confirms is probed: the move pushes on for at most ``probe``; a real stop (the
  plug's head on the board) trips the same bound again within it, while a plug stopped early among the fins by a
  spurious reading moves on freely through the probe's travel: then it is spurious as below;
* a spurious reading (a spike in the force estimate) decays through the estimate's filters once it ends, and the
  reading returns to what the free move felt: then the event "<name>: spurious reading (...); going on" is logged and
  the same move resumes from where the arm is, for the rest of ``travel`` (the travel is summed along each move's
  starting tool axis), at most ``c.confirm_resumes`` times (a stop after that is taken as it is).

Every move of the skill (the provisional stop, the dwell, each resumption) is logged as a phase of the skill's name;
the last one carries the skill's verdict, which ``judge`` gives from the confirmed stop's result or from a move that
ended otherwise (completed its travel, timed out, faulted).
"""

from __future__ import annotations

import numpy as np
from py_trees.common import Status

from wbc.executive.context import RobotContext
from wbc.executive.move_request import MoveRequest
from wbc.executive.move_skill import Judge, MoveSkill
from wbc.executive.params import CONFIRM_TAIL, MOVE_TIMEOUT_MARGIN
from wbc.moves import HardStop, MoveResult, MoveSample, MoveStatus, Velocity

#: [m] a guarded move resumes only when more than this of its travel is left
MIN_TRAVEL = 1e-3


def guarded(ctx: RobotContext, name: str, speed: float, travel: float, bound: float, stop: str,
            judge: Judge, probe: float | None = None) -> MoveSkill:
    """The guarded move of the module docstring as a :class:`MoveSkill` named ``name``: along +z at ``speed``
    [m/s] for at most ``travel`` [m] until F_z <= ``bound`` [N] (the hard stop ``stop``), each stop confirmed over
    ``ctx.insertion.confirm_window`` (and, with ``probe`` [m], by pushing on that far); ``judge`` judges the
    confirmed stop's result (ended by ``stop``) or the move that ended otherwise."""
    c = ctx.insertion
    state: dict = {}
    skill: MoveSkill

    def reset() -> None:
        state.update(stage="move", done=0.0, resumes=0, stopped=None, tail=[], start=None, spurious=False)

    reset()

    def probe_move() -> MoveRequest:
        until = HardStop.until("force", "z", "<=", bound, name=stop)
        return MoveRequest(Velocity([0, 0, speed, 0, 0, 0], distance=probe), [until],
                           timeout=probe / speed + MOVE_TIMEOUT_MARGIN, contact=True, yields_across=True)

    def move() -> MoveRequest:
        left = max(travel - state["done"], MIN_TRAVEL)
        until = HardStop.until("force", "z", "<=", bound, name=stop)
        return MoveRequest(Velocity([0, 0, speed, 0, 0, 0], distance=left), [until],
                           timeout=left / speed + MOVE_TIMEOUT_MARGIN, contact=True, yields_across=True)

    def watch(s: MoveSample) -> None:
        if state["start"] is None:
            state["start"] = float(s.t)
        if s.t - state["start"] >= c.confirm_window - CONFIRM_TAIL - 1e-9:
            state["tail"].append(float(s.wrench_ee[2]))

    def dwell() -> MoveRequest:
        state.update(tail=[], start=None)
        return MoveRequest(Velocity(np.zeros(6), duration=c.confirm_window),
                           timeout=c.confirm_window + MOVE_TIMEOUT_MARGIN, on_tick=watch, contact=True,
                           yields_across=True)

    def request() -> MoveRequest:
        if skill.status != Status.RUNNING:          # a new run of the skill (not a restart after a halt)
            reset()
        return {"move": move, "probe": probe_move}.get(state["stage"], dwell)()

    def decide(res: MoveResult):
        first: MoveResult = state["stopped"]
        held = float(np.mean(state["tail"])) if state["tail"] else float(res.end_wrench[2])
        state["held"] = held
        state["spurious"] = held > c.confirm_fraction * bound
        if not state["spurious"] and probe is not None:
            return True, (f"F_z {held:+.1f} N after {1e3 * c.confirm_window:.0f} ms: pushing on "
                          f"{1e3 * probe:.1f} mm"), None
        if not state["spurious"]:
            ok, label, value = judge(first)
            return ok, f"{label} (confirmed: F_z {held:+.1f} N after {1e3 * c.confirm_window:.0f} ms)", value
        if state["resumes"] < c.confirm_resumes and travel - state["done"] > MIN_TRAVEL:
            return True, f"not confirmed (F_z {held:+.1f} N after {1e3 * c.confirm_window:.0f} ms)", None
        ok, label, value = judge(first)
        return ok, f"{label} (taken as it is after {state['resumes']} resumptions)", value

    def judge_any(res: MoveResult):
        if state["stage"] == "move":
            if res.stopped_by(stop) and res.status is MoveStatus.STOPPED_BY_CONSTRAINT:
                v = float(res.event(stop).value)
                return True, f"F_z {v:+.1f} N: holding still to confirm", v
            return judge(res)
        if state["stage"] == "probe":
            if res.stopped_by(stop) and res.status is MoveStatus.STOPPED_BY_CONSTRAINT:
                ok, label, value = judge(res)
                return ok, f"{label} (confirmed: the bound again within {1e3 * probe:.1f} mm)", value
            state["spurious"] = True
            if res.completed and state["resumes"] < c.confirm_resumes and travel - state["done"] > MIN_TRAVEL:
                return True, f"not confirmed: pushed on {1e3 * probe:.1f} mm freely", None
            return judge(state["stopped"] if res.completed else res)
        return decide(res)

    def then(res: MoveResult, ok: bool) -> MoveRequest | None:
        state["done"] += float(max(0.0, res.displacement @ res.T_start[:3, 2]))
        if state["stage"] == "move":
            if res.stopped_by(stop) and res.status is MoveStatus.STOPPED_BY_CONSTRAINT:
                state.update(stage="confirm", stopped=res)
                return dwell()
            return None
        if state["stage"] == "confirm" and not state["spurious"] and probe is not None:
            state["stage"] = "probe"
            return probe_move()
        if not state["spurious"] or state["resumes"] >= c.confirm_resumes or travel - state["done"] <= MIN_TRAVEL:
            return None
        if state["stage"] == "probe" and not res.completed:
            return None
        state["resumes"] += 1
        first = state["stopped"]
        why = (f"pushed on {1e3 * probe:.1f} mm freely" if state["stage"] == "probe" else
               f"{state['held']:+.1f} N after {1e3 * c.confirm_window:.0f} ms held still")
        ctx.event(f"{name}: spurious reading (F_z {first.event(stop).value:+.1f} N at t = "
                  f"{first.end_time:.3f} s, {why}); going on ({1e3 * (travel - state['done']):.1f} mm left)")
        state["stage"] = "move"
        return move()

    skill = MoveSkill(name, ctx, request, judge_any, then=then)
    return skill


__all__ = ["MIN_TRAVEL", "guarded"]
