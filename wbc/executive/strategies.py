"""The strategies of SPEC 8 as behaviour trees built from the same skills (SPEC 9's scenario), and the force
insertion alone from a given rough alignment (:func:`force_insertion_tree`, which :class:`wbc.ForceInsertion` runs).

    trial (sequence, memory)
      find the board (selector, memory)
        visual search                         pan and tilt until the board tag is seen by both cameras
        approach the glimpse -> search ahead  if one camera only saw it: drive in front of where its one-camera poses
                                              say it will be (or turn to it), search ahead
      approach (parallel: succeeds with the sequence)
        keep in view: board                   monitor (never ends while the tag can be found)
        sequence: face the board (if far to a side) -> approach it (if far) -> average readings (which also tell
                  a moving board) ->
                  park (selector): beside a moving board: drive alongside -> follow the line (settled);
                                   else: drive up -> average near readings -> refine the park (if off)
      deploy (parallel): keep in view: board | deploy arm -> move in (retried after a guard trip, move_in_tries)
      insert (parallel: succeeds with the sequence)
        keep in view: board + wrist           monitor, with a recovery search when a tag is lost
        sequence: [attempt clock] -> VS far waypoint (base + arm) ->
                  attempts (<= max_attempts) of the strategy's attempt -> release (pulled again if the first seems
                  held, up to release_tries)
      stow arm -> stop following (beside a line) -> back away -> claim the result (fails when vision saw the plug
      in a neighbouring hole)
    or, when that fails beside a line: retreat from the board -> stow arm -> stop following -> back away -> fail
    with the trial's own reason. Each monitored parallel also watches the line (an abort fails it,
    :class:`wbc.executive.line_follower.LineWatch`).

Attempts (sequence, memory):
* ``vs``: VS near waypoint (arm) -> push through the hole to the waypoint beyond it (stopped at F_z <=
  ``bottom_force``) -> check -> judge the hole;
* ``fi``: VS far waypoint (redone each attempt, here inside the attempt) -> touch the board -> find the hole ->
  insert -> check -> judge the hole (vision only as the rough alignment and the verdict);
* ``vs-fi``: VS near waypoint -> push through (stopped at F_z <= ``touch_force``: the board, or the fins in the hole,
  reached: the force insertion's touch) -> find the hole -> insert -> check -> judge the hole;
* ``vf``: as VS-FI, but the hole is found by vision and force at once
  (:class:`wbc.executive.vision_force.VisionForceServo`: the visual servo across the hole while the contact
  regulator holds the push along it), the spiral only when the plug does not drop in -> insert -> check -> judge.
The judgement (:mod:`wbc.executive.hole_judgement`) names the hole the plug is in from the readings taken while it
went in; the trial's last step claims success only if that is not a neighbour.
Each alignment waypoint is shifted by the search plan of the attempt loop (:class:`wbc.executive.attempts.Attempts`)
so that a retry explores a different part of the board; in FI the first search plan is the shifted far waypoint.
Every behaviour that can wait is bounded by a :class:`SimTimeout` (the searches by ``params.search_timeout``, the
averagings by ``params.averaging_timeout``, the servos by ``params.servo_timeout``).

The force insertion alone (sequence, memory): attempts (<= ``max_attempts``) of
approach -> touch -> find the hole -> insert -> check, then the release; the rough alignment and the first search
plan are the blackboard's ``/wbc/alignment`` and ``/wbc/search_plan``.
"""

from __future__ import annotations

import numpy as np
import py_trees
from py_trees.common import Access, ParallelPolicy, Status

from wbc.errors import ConfigError
from wbc.executive.attempts import Attempts
from wbc.executive.context import RobotContext
from wbc.executive.drive_up import (
    AverageBoardPose,
    approach_far_board,
    arm_pose,
    back_away,
    deploy_arm,
    drive_up,
    face_board,
    move_in,
)
from wbc.executive.force_skills import approach, check, find_hole, insert, plan_offset, push_through, release, touch
from wbc.executive.glimpse import approach_glimpse
from wbc.executive.head import VisualSearch, keep_in_view
from wbc.executive.hole_judgement import ClaimSuccess, JudgeHole
from wbc.executive.line_follower import LineWatch
from wbc.executive.line_skills import (
    Failed,
    Following,
    FollowLine,
    NoteFailure,
    OnLine,
    StopFollowing,
    drive_alongside,
    retreat,
)
from wbc.executive.sim_time import SimTimeout
from wbc.executive.vision_force import VisionForceServo
from wbc.executive.visual_servo import VisualServo
from wbc.executive.zero_force import with_zeroing

STRATEGIES = ("vs", "fi", "vs-fi", "vf")


class MarkAttemptClock(py_trees.behaviour.Behaviour):
    """Notes the robot time at which attempts are timed from (the end of the rough base move and arm deployment,
    SPEC 10): ``ctx.attempt_clock`` and the blackboard's ``/wbc/attempt_clock``."""

    def __init__(self, ctx: RobotContext) -> None:
        super().__init__(name="start the attempt clock")
        self.ctx = ctx
        self.bb = self.attach_blackboard_client(name=self.name)
        self.bb.register_key("/wbc/attempt_clock", access=Access.WRITE)

    def update(self) -> Status:
        self.ctx.attempt_clock = self.ctx.now()
        self.bb.set("/wbc/attempt_clock", self.ctx.attempt_clock, overwrite=True)
        return Status.SUCCESS


def _waypoint(ctx: RobotContext, standoff: float, shifted: bool):
    """T_tag_ee of the tool waypoint ``standoff`` in front of the hole, moved by the search plan if ``shifted``."""
    bb = py_trees.blackboard.Client(name=f"waypoint {standoff:g}")
    bb.register_key("/wbc/search_plan", access=Access.READ)

    def waypoint() -> np.ndarray:
        T = ctx.board.tool_waypoint(standoff)
        if shifted and bb.exists("/wbc/search_plan"):
            ox, oy = plan_offset(ctx, bb.get("/wbc/search_plan"))
            T[:3, 3] += T[:3, 0] * ox + T[:3, 1] * oy
        T[:3, :3] = ctx.tool_waypoint(standoff)[:3, :3]             # the tool's roll (a line turns it)
        return T

    return waypoint


def _times(n: int) -> str:
    return {1: "once", 2: "twice"}.get(n, f"{n} times")


def _timed(child, seconds: float, ctx: RobotContext):
    return SimTimeout(child, seconds, ctx.now, name=f"{child.name} (<= {seconds:g} s)")


def attempt_tree(strategy: str, ctx: RobotContext) -> py_trees.behaviour.Behaviour:
    """One attempt of ``strategy`` (see the module docstring)."""
    p, c = ctx.params, ctx.insertion
    if strategy == "fi":
        children = [*with_zeroing(ctx, [touch(ctx, travel=p.far_standoff + p.far_tolerance + c.touch_margin),
                                        find_hole(ctx), insert(ctx), check(ctx)]), JudgeHole(ctx)]
        return py_trees.composites.Sequence(name="FI attempt", memory=True, children=children)
    near = _timed(VisualServo("VS near waypoint", ctx, _waypoint(ctx, p.near_standoff, True), p.near_tolerance,
                              whole_body=False), p.servo_timeout, ctx)
    if strategy == "vs":
        children = [near, *with_zeroing(ctx, [push_through(ctx, c.bottom_force, p.near_standoff + p.near_tolerance
                                                           + p.through_depth), check(ctx)]), JudgeHole(ctx)]
        return py_trees.composites.Sequence(name="VS attempt", memory=True, children=children)
    touch_near = push_through(ctx, c.touch_force, p.near_standoff + p.near_tolerance + c.touch_margin, name="touch")
    if strategy == "vf":
        # vision across the hole under the force hold; the spiral when the plug does not drop in
        search = py_trees.composites.Selector(name="find the hole", memory=True, children=[
            VisionForceServo(ctx, _waypoint(ctx, 0.0, True)), find_hole(ctx)])
        children = [near, *with_zeroing(ctx, [touch_near, search, insert(ctx), check(ctx)]), JudgeHole(ctx)]
        return py_trees.composites.Sequence(name="VF attempt", memory=True, children=children)
    children = [near, *with_zeroing(ctx, [touch_near, find_hole(ctx), insert(ctx), check(ctx)]), JudgeHole(ctx)]
    return py_trees.composites.Sequence(name="VS-FI attempt", memory=True, children=children)


def _monitored(name: str, ctx: RobotContext, watch: tuple[str, ...], task) -> py_trees.behaviour.Behaviour:
    """``task`` beside a keep-in-view monitor of ``watch`` (all expected in view) and the line's watch (an abort
    while the base follows a moving board): the parallel succeeds with the task and fails with it or an abort."""
    return py_trees.composites.Parallel(name=name, policy=ParallelPolicy.SuccessOnSelected([task]),
                                        children=[keep_in_view(ctx, watch, expect=watch), LineWatch(ctx), task])


def build_tree(strategy: str, ctx: RobotContext) -> py_trees.behaviour.Behaviour:
    """The whole trial's tree for ``strategy`` ("vs", "fi" or "vs-fi"; see the module docstring)."""
    if strategy not in STRATEGIES:
        raise ConfigError(f"unknown strategy {strategy!r}; valid: {', '.join(STRATEGIES)}")
    p, c = ctx.params, ctx.insertion
    # a search that only glimpsed the tag with one camera drives in front of it (or turns to it) and searches ahead
    search = py_trees.composites.Selector(name="find the board", memory=True, children=[
        _timed(VisualSearch("visual search", ctx, ("board",)), p.search_timeout, ctx),
        py_trees.composites.Sequence(name="approach the glimpse and search ahead", memory=True, children=[
            approach_glimpse(ctx), _timed(VisualSearch("search ahead", ctx, ("board",), max_pan=p.search_ahead_pan),
                                         p.search_timeout, ctx)])])
    # a still board: drive up in front of it and refine the park from near readings; a moving one (the far
    # averaging's fit): park beside it, heading along the line, and follow it
    still = py_trees.composites.Sequence(name="park in front of the board", memory=True, children=[
        OnLine(want=False), drive_up(ctx),
        _timed(AverageBoardPose("average near readings", ctx, detect_line=False), p.averaging_timeout, ctx),
        drive_up(ctx, "refine the park", within=p.park_tolerance)])
    line = py_trees.composites.Sequence(name="park beside the moving board", memory=True, children=[
        OnLine(want=True), drive_alongside(ctx), FollowLine(ctx)])
    drive = py_trees.composites.Sequence(name="approach", memory=True, children=[
        face_board(ctx), approach_far_board(ctx),
        _timed(AverageBoardPose("average board readings", ctx), p.averaging_timeout, ctx),
        py_trees.composites.Selector(name="park", memory=True, children=[line, still])])
    # FI's spiral starts from the far waypoint: across the board it must be nearer the target than half the spacing
    far = _timed(VisualServo("VS far waypoint", ctx, _waypoint(ctx, p.far_standoff, strategy == "fi"),
                             p.far_tolerance, whole_body=True,
                             lateral_tolerance=p.fi_lateral_tolerance if strategy == "fi" else None),
                 p.servo_timeout, ctx)
    attempts = Attempts(attempt_tree(strategy, ctx), ctx, max_attempts=c.max_attempts)
    # a release judged on one force reading can be fooled by a spurious one: pull once more before giving up
    finish = [py_trees.decorators.Retry(name=f"release ({_times(p.release_tries)} at most)", child=release(ctx),
                                        num_failures=p.release_tries)]
    if strategy == "fi":                       # FI's alignment is the far waypoint: it is redone at each attempt
        attempts = Attempts(py_trees.composites.Sequence(name="FI attempt", memory=True, children=[
            far, attempt_tree("fi", ctx)]), ctx, max_attempts=c.max_attempts)
        insert_children = [MarkAttemptClock(ctx), attempts]
    else:
        insert_children = [MarkAttemptClock(ctx), far, attempts]
    # the move-in's guard may trip on a spurious force reading: it moves on from where it stopped, up to
    # move_in_tries times
    deploy = py_trees.composites.Sequence(name="deploy", memory=True, children=[
        deploy_arm(ctx),
        py_trees.decorators.Retry(name=f"move in ({p.move_in_tries} tries)", child=move_in(ctx),
                                  num_failures=p.move_in_tries)])
    insert_seq = py_trees.composites.Sequence(name="insert", memory=True, children=insert_children + finish)
    main = NoteFailure(py_trees.composites.Sequence(name=f"{strategy.upper()} trial", memory=True, children=[
        search,
        _monitored("approach with the board in view", ctx, ("board",), drive),
        _monitored("deploy with the board in view", ctx, ("board",), deploy),
        _monitored("insert with both tags in view", ctx, ("board", "wrist"), insert_seq),
        arm_pose(ctx, ctx.arm_posture("stow"), "stow arm"), StopFollowing(ctx), back_away(ctx), ClaimSuccess(ctx)]))
    # beside a moving line, a trial that fails (an abort, or the attempts spent) leaves the board: the tool pulled
    # back off it while the base still follows, the arm stowed, the base stopped and backed away
    leave = py_trees.composites.Sequence(name="leave the line", memory=True, children=[
        Following(ctx), retreat(ctx),
        py_trees.decorators.FailureIsSuccess(name="stow arm (best effort)", child=arm_pose(
            ctx, ctx.arm_posture("stow"), "stow arm after the abort")),
        StopFollowing(ctx),
        py_trees.decorators.FailureIsSuccess(name="back away (best effort)", child=back_away(
            ctx, "back away after the abort")), Failed(main)])
    return py_trees.composites.Selector(name=f"{strategy.upper()} trial or leave", memory=True,
                                        children=[main, leave])


def force_insertion_tree(ctx: RobotContext, max_attempts: int | None = None) -> py_trees.behaviour.Behaviour:
    """The force insertion alone from the blackboard's rough alignment (see the module docstring); ``max_attempts``
    defaults to ``ctx.insertion.max_attempts``."""
    n = ctx.insertion.max_attempts if max_attempts is None else max_attempts
    attempt = py_trees.composites.Sequence(name="FI attempt", memory=True, children=[
        approach(ctx), *with_zeroing(ctx, [touch(ctx), find_hole(ctx), insert(ctx), check(ctx)])])
    return py_trees.composites.Sequence(name="force insertion", memory=True, children=[
        Attempts(attempt, ctx, max_attempts=n), release(ctx)])


__all__ = ["STRATEGIES", "MarkAttemptClock", "attempt_tree", "build_tree", "force_insertion_tree"]
