"""The skills of a trial on a moving line (issue 20): park beside the board, follow it, and leave it.

* :class:`OnLine` succeeds when the far averaging found the board moving (the blackboard's ``/wbc/line_velocity``),
  fails otherwise: the approach's branch.
* :func:`drive_alongside`: a base drive (:class:`wbc.moves.DrivePath`) to the station beside the board where it will
  be when the base gets there: heading along the board's x axis, either way round so that the board is on the
  base's left, the hole ``params.line_station`` (ahead, to the left) of the base's origin. The path's own time is
  predicted from the turn-drive-turn plan (:func:`wbc.moves.drive_path.path_segments`) and the goal moved by the
  line's speed over it, twice over (the second plan from the moved goal).
* :class:`FollowLine`: hands the base to a :class:`wbc.executive.line_follower.LineFollower` (its integral started at
  the line's speed along the new heading) and the tool's waypoints their roll ``params.line_roll``; succeeds once the
  hole has stood within ``params.line_settle`` [m] of the station along the line and ``params.line_settle_across``
  [m] across it (the differential base closes a lateral offset only slowly, by leaning its heading; the deploy
  posture is solved for wherever the board is) for ``params.line_settle_time`` [s].
* :class:`StopFollowing`: takes the base back (stopped).
* :func:`retreat`: after an abort, the tool straight back off the board along its axis by ``params.line_retreat``
  [m] (relative to the board while the base still follows it).
"""

from __future__ import annotations

import math

import numpy as np
import py_trees
from py_trees.common import Access, Status

from wbc.executive.context import RobotContext
from wbc.executive.drive_up import floor_normal
from wbc.executive.executive import failure_reason
from wbc.executive.line_follower import LineFollower
from wbc.executive.move_request import MoveRequest
from wbc.executive.move_skill import MoveSkill, NoMove, completed
from wbc.executive.params import MOVE_TIMEOUT_MARGIN
from wbc.moves import DrivePath, HardStop, Velocity
from wbc.moves.drive_path import path_segments


class OnLine(py_trees.behaviour.Behaviour):
    """SUCCESS when whether the board was found moving (``/wbc/line_velocity`` set) is ``want``, else FAILURE
    (with no feedback: a branch not taken is no reason for a failure)."""

    def __init__(self, want: bool) -> None:
        name = "the board moves?" if want else "the board stands?"
        super().__init__(name=name)
        self.want = bool(want)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key("/wbc/line_velocity", access=Access.READ)

    def update(self) -> Status:
        moving = self.bb.exists("/wbc/line_velocity") and self.bb.get("/wbc/line_velocity") is not None
        return Status.SUCCESS if moving == self.want else Status.FAILURE


class Following(py_trees.behaviour.Behaviour):
    """SUCCESS while the base follows a line, else FAILURE (with no feedback)."""

    def __init__(self, ctx: RobotContext, name: str = "following a line?") -> None:
        super().__init__(name=name)
        self.ctx = ctx

    def update(self) -> Status:
        return Status.SUCCESS if self.ctx.follower is not None else Status.FAILURE


class NoteFailure(py_trees.decorators.Decorator):
    """Its child's status, noting why it failed (:func:`wbc.executive.executive.failure_reason`, taken at once:
    a selector moving on clears the failed branch's statuses) in :attr:`reason`."""

    def __init__(self, child: py_trees.behaviour.Behaviour) -> None:
        super().__init__(name=child.name, child=child)
        self.reason: str | None = None

    def update(self) -> Status:
        if self.decorated.status == Status.FAILURE:
            self.reason = failure_reason(self.decorated)
            self.feedback_message = self.reason
        return self.decorated.status


class Failed(py_trees.behaviour.Behaviour):
    """FAILURE, with the reason ``noted`` (a :class:`NoteFailure`) failed for: the end of a fallback that cleaned
    up after it."""

    def __init__(self, noted: NoteFailure, name: str = "trial failed") -> None:
        super().__init__(name=name)
        self.noted = noted

    def initialise(self) -> None:
        self.feedback_message = self.noted.reason or f"{self.noted.name} failed"

    def update(self) -> Status:
        return Status.FAILURE


def line_heading(T_odom_board: np.ndarray) -> np.ndarray:
    """(3,) the base's heading beside the board: along the board's x axis on the floor, the way round that puts the
    board on the base's left."""
    x = T_odom_board[:3, 0].copy()
    x[2] = 0.0
    x /= max(float(np.linalg.norm(x)), 1e-9)
    toward = -floor_normal(T_odom_board)               # from the base towards the board
    left = np.array([-x[1], x[0], 0.0])
    return x if float(left @ toward) > 0.0 else -x


def station_goal(ctx: RobotContext, T_odom_board: np.ndarray) -> np.ndarray:
    """(x, y, yaw) of the base with the board's hole at ``params.line_station`` of it, heading along the line."""
    h = line_heading(T_odom_board)
    left = np.array([-h[1], h[0], 0.0])
    ahead, side = ctx.params.line_station
    p = (T_odom_board @ ctx.board.T_tag_hole)[:3, 3] - ahead * h - side * left
    return np.array([p[0], p[1], math.atan2(h[1], h[0])])


def drive_alongside(ctx: RobotContext, name: str = "drive alongside") -> MoveSkill:
    """Drive to the station beside the moving board where it will be on arrival (module docstring)."""
    skill: MoveSkill
    p = ctx.params

    def request() -> MoveRequest | NoMove:
        T0 = skill.bb.get("/wbc/T_odom_board")
        v = skill.bb.get("/wbc/line_velocity")
        x, y, yaw, _ = ctx.robot.base_odometry()
        lead = 0.0
        for _ in range(2):
            T = T0.copy()
            T[:3, 3] += v * lead
            goal = station_goal(ctx, T)
            _, _, lead, length = path_segments((x, y, yaw), goal, p.drive_speed, p.drive_turn)
        prim = DrivePath(goal, speed=p.drive_speed, turn_rate=p.drive_turn, tolerance=p.drive_tolerance)
        ctx.event(f"{name}: the board will be {lead * float(np.linalg.norm(v)):.2f} m further on in the "
                  f"{lead:.1f} s drive")
        return MoveRequest(prim, role="drive", timeout=lead + p.drive_timeout_margin)

    skill = MoveSkill(name, ctx, request, completed("beside the board", "drive alongside failed"))
    skill.bb.register_key("/wbc/T_odom_board", access=Access.READ)
    skill.bb.register_key("/wbc/line_velocity", access=Access.READ)
    return skill


class FollowLine(py_trees.behaviour.Behaviour):
    """Start the line follower, then wait for it to settle (module docstring)."""

    def __init__(self, ctx: RobotContext, name: str = "follow the line") -> None:
        super().__init__(name=name)
        self.ctx = ctx
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key("/wbc/line_velocity", access=Access.READ)

    def initialise(self) -> None:
        ctx, p = self.ctx, self.ctx.params
        ctx.phase = self.name
        self._t0 = ctx.now()
        self._t_in: float | None = None
        if ctx.follower is None:
            yaw = ctx.robot.base_odometry()[2]
            v = np.asarray(self.bb.get("/wbc/line_velocity"), dtype=float)
            along = float(v[0] * math.cos(yaw) + v[1] * math.sin(yaw))
            v_max = min(p.line_max_speed, float(ctx.model.v_max[0]))      # the base's forward limit
            ctx.start_following(LineFollower(ctx, p.line_station, along, max_speed=v_max,
                                             max_accel=p.line_max_accel, reach=p.line_reach,
                                             outrun_time=p.line_outrun_time, lost_time=p.line_lost_time))
            ctx.tool_roll = p.line_roll
            ctx.event(f"following the line (set off at {1e3 * along:.0f} mm/s)")

    def update(self) -> Status:
        ctx, p = self.ctx, self.ctx.params
        f = ctx.follower
        if f.failure is not None:
            self.feedback_message = f.failure
            return Status.FAILURE
        now = ctx.now()
        off = f.offset()
        if off is None or abs(off[0]) > p.line_settle or abs(off[1]) > p.line_settle_across:
            self._t_in = None
        elif self._t_in is None:
            self._t_in = now
        if self._t_in is not None and now - self._t_in >= p.line_settle_time:
            self.feedback_message = (f"following: the hole {1e3 * off[0]:+.0f} mm along, {1e3 * off[1]:+.0f} mm "
                                     f"across from the station, the base at {1e3 * f.v:.0f} mm/s")
            ctx.event(self.feedback_message)
            f.armed = True
            return Status.SUCCESS
        if now - self._t0 > p.line_settle_timeout:
            self.feedback_message = (f"the base did not settle beside the board in {p.line_settle_timeout:g} s"
                                     + ("" if off is None else f" ({1e3 * off[0]:+.0f} mm along, "
                                                               f"{1e3 * off[1]:+.0f} mm across)"))
            return Status.FAILURE
        self.feedback_message = ("settling" if off is None
                                 else f"{1e3 * off[0]:+.0f} mm along, {1e3 * off[1]:+.0f} mm across the station")
        return Status.RUNNING


class StopFollowing(py_trees.behaviour.Behaviour):
    """Take the base back from the line follower (a no-op when none runs)."""

    def __init__(self, ctx: RobotContext, name: str = "stop following") -> None:
        super().__init__(name=name)
        self.ctx = ctx

    def update(self) -> Status:
        if self.ctx.follower is not None:
            self.ctx.stop_following()
            self.ctx.event("stopped following the line")
        self.ctx.tool_roll = 0.0
        return Status.SUCCESS


def retreat(ctx: RobotContext, name: str = "retreat from the board") -> MoveSkill:
    """Pull the tool back along its axis by ``params.line_retreat`` [m], giving way across it, stopped by a pull
    over ``params.move_in_force`` [N] (a plug still held by the board and the gripper); best effort: it succeeds
    however it ends, so that the arm is stowed after it (nothing to do when no line is followed)."""
    p = ctx.params
    guard = HardStop("force", "xyz", "<", p.move_in_force, name="retreat_force")

    def request() -> MoveRequest | NoMove:
        if ctx.follower is None:
            return NoMove(True, "no line followed: nothing to retreat from")
        return MoveRequest(Velocity([0, 0, -p.move_in_speed, 0, 0, 0], distance=p.line_retreat), [guard],
                           timeout=p.line_retreat / p.move_in_speed + MOVE_TIMEOUT_MARGIN, contact=True,
                           yields_across=True)

    def judge(res):
        return True, "clear of the board" if res.completed else f"pulled back as far as it went ({res.message})", None

    return MoveSkill(name, ctx, request, judge)


__all__ = ["Failed", "FollowLine", "Following", "NoteFailure", "OnLine", "StopFollowing", "drive_alongside",
           "line_heading", "retreat", "station_goal"]
