"""The drive-up (SPEC 9's approach) and the moves around it: average several board-tag readings, drive the base to a
waypoint in front of the board, deploy the arm, move in; and at the end stow the arm and back away.

:func:`face_board` first turns the base towards the board when the search found it far to a side. Then
:class:`AverageBoardPose` collects ``readings`` board-tag poses in the odometry frame (T_odom_base T_base_board, one per
new reading, at the camera's rate) and keeps their mean on the blackboard's ``/wbc/T_odom_board``: the mean position,
and the rotation nearest (in the Frobenius sense) to the mean of the rotation matrices (its polar factor, by SVD).
A far, oblique tag can be so small and narrow in the images that each camera detects it in a few frames in a hundred
and both at once (a stereo pose) hardly ever; more waiting does not help there, coming closer does. So an averaging
still short of ``readings`` after ``averaging_settle`` [s] settles for what it has: the mean of the readings it got,
or, with none, the board estimate already on the blackboard (the search's or the monitor's last reading), with an
event saying so; the drive-up then brings the cameras near the tag, where the near averaging refines the park.

The approach runs twice: from the start (a far, coarse estimate), then, once in front of the board, from readings
taken there (near the tag, where they are far more precise), driving again only when the base is more than
``park_tolerance`` away from the refined goal.

The drive-up's goal: the target hole's estimate T_odom_hole = T_odom_board T_tag_hole; the base's origin
``park_distance`` [m] in front of it along the board's normal (its z axis projected on the floor), heading into the
board. The base drives there along :class:`wbc.moves.DrivePath` under the whole-body controller with the arm's
joints locked (stowed), the force safety limit riding on the move as on every move.

The deploy: unless a fixed posture is given, the arm goes to a posture solved for the board as last observed
(:func:`deploy_posture`), so that a board moved along the car, up or turned is met with the tool square to it.
"""

from __future__ import annotations

import math

import numpy as np
import py_trees
from py_trees.common import Access, Status

from wbc.errors import TargetError
from wbc.executive.context import RobotContext
from wbc.executive.move_request import MoveRequest
from wbc.executive.move_skill import MoveSkill, NoMove, completed
from wbc.executive.params import MOVE_TIMEOUT_MARGIN
from wbc.executive.vision_tracker import MONITOR_RATE, SERVO_RATE
from wbc.model.arm_ik import solve_arm
from wbc.moves import DrivePath, HardStop, JointPose, Velocity
from wbc.moves.primitive import QUINTIC_PEAK


def mean_pose(poses: list[np.ndarray]) -> np.ndarray:
    """(4, 4) the mean of rigid transforms: mean position, rotation = polar factor of the mean rotation matrix."""
    P = np.array(poses, dtype=float)
    U, _, Vt = np.linalg.svd(P[:, :3, :3].mean(axis=0))
    R = U @ Vt
    if np.linalg.det(R) < 0:
        U[:, -1] *= -1.0
        R = U @ Vt
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = P[:, :3, 3].mean(axis=0)
    return T


def line_fit(stamps, poses) -> tuple[np.ndarray, np.ndarray]:
    """The board's motion from stamped pose readings, the line running along the board's x axis: (the pose at the
    last stamp: the readings' :func:`mean_pose` rotation, the least-squares line's position there; the velocity
    (3,) [m/s] along the mean pose's x axis, the least-squares slope of position against time projected on it)."""
    t = np.asarray(stamps, dtype=float)
    P = np.array([T[:3, 3] for T in poses])
    T = mean_pose(poses)
    dt = t - t.mean()
    slope = (dt @ (P - P.mean(axis=0))) / max(float(dt @ dt), 1e-12)
    x = T[:3, 0]
    v = x * float(x @ slope)
    T[:3, 3] = P.mean(axis=0) + v * (t[-1] - t.mean())
    return T, v


class AverageBoardPose(py_trees.behaviour.Behaviour):
    """Average ``ctx.params.readings`` board-tag readings (see the module docstring). The readings also say whether
    the board moves (a line): the averaging watches on until its readings span ``params.line_watch`` [s] and fits their
    speed along the board's x axis (a few readings cannot tell: five far readings span about 0.3 s, over which a 0.1
    m/s board moves 30 mm against their ~25 mm spread, and a fit of them called such a board still in 4 of 40 line
    trials); a board faster than ``params.line_min_speed`` is written as moving (the blackboard's
    ``/wbc/line_velocity``, (3,) [m/s] in the odometry frame, and ``/wbc/T_odom_board`` the fitted pose at the end
    of the watch), otherwise ``/wbc/line_velocity`` is None and the estimate is the readings' mean.
    ``detect_line=False`` (the near averaging, in front of a board already found standing): the mean alone,
    ``/wbc/line_velocity`` untouched."""

    def __init__(self, name: str, ctx: RobotContext, detect_line: bool = True) -> None:
        super().__init__(name=name)
        self.ctx = ctx
        self.detect_line = bool(detect_line)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key("/wbc/T_odom_board", access=Access.WRITE)
        self.bb.register_key("/wbc/line_velocity", access=Access.WRITE)

    def initialise(self) -> None:
        self.ctx.phase = self.name
        self._poses: list[np.ndarray] = []
        self._local: list[tuple[float, np.ndarray]] = []    # (stamp, T_base_board): the base stands meanwhile
        self._watching = False
        self._stamp = -math.inf
        self._t0 = self.ctx.now()
        self._T_odom_base0 = self.ctx.T_odom_base()
        self.ctx.tracker.rate = SERVO_RATE             # every frame counts (a far, oblique tag is often missed)

    def terminate(self, new_status: Status) -> None:
        self.ctx.tracker.rate = MONITOR_RATE

    def _fit(self) -> tuple[np.ndarray, np.ndarray]:
        """The readings' :func:`line_fit` in the base frame."""
        return line_fit([s for s, _ in self._local], [T for _, T in self._local])

    def update(self) -> Status:
        ctx = self.ctx
        view = ctx.tracker.latest
        if view is not None and view.stamp > self._stamp and view.T_base_board is not None:
            self._stamp = view.stamp
            self._poses.append(ctx.T_odom_base() @ view.T_base_board)
            self._local.append((view.stamp, view.T_base_board))
        n = ctx.params.readings
        if len(self._poses) < n:
            self.feedback_message = f"{len(self._poses)} of {n} readings"
            if ctx.now() - self._t0 < ctx.params.averaging_settle:
                return Status.RUNNING
            return self._settle()
        p = ctx.params
        if not self.detect_line:
            return self._still(n)
        if not self._watching:
            self._watching = True
            _, v = self._fit()
            if float(np.linalg.norm(v)) > p.line_min_speed:
                ctx.event(f"the board seems to move ({1e3 * float(np.linalg.norm(v)):.0f} mm/s): watching it "
                          f"{p.line_watch:g} s")
        if ctx.now() - self._local[0][0] < p.line_watch:        # readings that stop coming end it on time too
            self.feedback_message = f"watching the board ({len(self._local)} readings)"
            return Status.RUNNING
        T, v = self._fit()
        speed = float(np.linalg.norm(v))
        if speed <= p.line_min_speed:
            return self._still(len(self._poses))
        T_ob = self._T_odom_base0
        T_now = T.copy()
        T_now[:3, 3] += v * (ctx.now() - self._local[-1][0])
        self.bb.set("/wbc/T_odom_board", T_ob @ T_now, overwrite=True)
        self.bb.set("/wbc/line_velocity", T_ob[:3, :3] @ v, overwrite=True)
        self.feedback_message = (f"the board moves at {1e3 * speed:.0f} mm/s along its x axis "
                                 f"({len(self._local)} readings over {self._local[-1][0] - self._local[0][0]:.1f} s)")
        ctx.event(self.feedback_message)
        return Status.SUCCESS

    def _still(self, n: int) -> Status:
        T = mean_pose(self._poses)
        self.bb.set("/wbc/T_odom_board", T, overwrite=True)
        if self.detect_line:
            self.bb.set("/wbc/line_velocity", None, overwrite=True)
        spread = float(np.max(np.linalg.norm(np.array(self._poses)[:, :3, 3] - T[:3, 3], axis=1)))
        self.feedback_message = f"board tag averaged over {n} readings (spread {1e3 * spread:.0f} mm)"
        self.ctx.event(self.feedback_message)
        return Status.SUCCESS

    def _settle(self) -> Status:
        """Short of readings after ``averaging_settle``: the mean of those taken, else the blackboard's estimate
        (RUNNING on, for the timeout to end it, when there is neither)."""
        ctx, n, k = self.ctx, self.ctx.params.readings, len(self._poses)
        wait = f"{ctx.params.averaging_settle:g} s"
        if k > 0:
            self.bb.set("/wbc/T_odom_board", mean_pose(self._poses), overwrite=True)
            self.feedback_message = f"board tag averaged over only {k} of {n} readings in {wait}: going on with them"
        elif self.bb.exists("/wbc/T_odom_board") and self.bb.get("/wbc/T_odom_board") is not None:
            self.feedback_message = f"no board reading in {wait}: going on with the last estimate"
        else:
            return Status.RUNNING
        if self.detect_line:
            self.bb.set("/wbc/line_velocity", None, overwrite=True)
        ctx.event(self.feedback_message)
        return Status.SUCCESS


def floor_normal(T_ref_hole: np.ndarray) -> np.ndarray:
    """(3,) unit vector along the board's normal (its z axis, out of the surface) projected on the floor."""
    n = T_ref_hole[:3, 2].copy()
    n[2] = 0.0
    return n / max(float(np.linalg.norm(n)), 1e-9)


def park_goal(ctx: RobotContext, T_odom_board: np.ndarray) -> np.ndarray:
    """(x, y, yaw) of the drive-up's goal in the odometry frame (see the module docstring)."""
    T_hole = T_odom_board @ ctx.board.T_tag_hole
    n = floor_normal(T_hole)
    p = T_hole[:3, 3] + ctx.params.park_distance * n
    return np.array([p[0], p[1], math.atan2(-n[1], -n[0])])


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _drive(ctx: RobotContext, goal, length: float, turns: float) -> MoveRequest:
    """A base-only :class:`DrivePath` to ``goal`` (x, y, yaw) at the params' speeds and ``drive_tolerance``, timed
    out ``drive_timeout_margin`` [s] after the path's own time for ``length`` [m] of driving and ``turns`` [rad] of
    turning, 1.875 (length / drive_speed + turns / drive_turn)."""
    p = ctx.params
    prim = DrivePath(goal, speed=p.drive_speed, turn_rate=p.drive_turn, tolerance=p.drive_tolerance)
    return MoveRequest(prim, role="drive", timeout=QUINTIC_PEAK * (length / p.drive_speed + turns / p.drive_turn)
                       + p.drive_timeout_margin)


def _turn_by(ctx: RobotContext, turn: float) -> MoveRequest:
    """Turn the base on the spot by ``turn`` [rad]."""
    x, y, yaw, _ = ctx.robot.base_odometry()
    return _drive(ctx, (x, y, yaw + turn), 0.0, abs(turn))


def face_board(ctx: RobotContext, name: str = "face the board", within: float | None = None) -> MoveSkill:
    """Turn the base on the spot towards the board's estimate when it lies more than ``within`` [rad] (default
    ``params.face_within``) off the base's heading (the stowed arm beside the head hides the board from one camera at
    large bearings; ahead, both see it)."""
    skill: MoveSkill
    within = ctx.params.face_within if within is None else within

    def request() -> MoveRequest | NoMove:
        T = np.linalg.inv(ctx.T_odom_base()) @ skill.bb.get("/wbc/T_odom_board")
        bearing = math.atan2(T[1, 3], T[0, 3])
        if abs(bearing) <= within:
            return NoMove(True, f"the board is {math.degrees(bearing):+.0f} deg off the heading: no turn needed")
        return _turn_by(ctx, bearing)

    skill = MoveSkill(name, ctx, request, completed("facing the board", "turn failed"))
    skill.bb.register_key("/wbc/T_odom_board", access=Access.READ)
    return skill


def approach_goal(T_ref_hole: np.ndarray, base_xy, approach_range: float, far: float,
                  oblique: float) -> tuple[np.ndarray | None, float, float]:
    """(goal, r, off) of :func:`approach_far_board`: the base's distance ``r`` [m] from the hole on the floor and the
    angle ``off`` [rad] of its direction from the hole's floor normal; the goal (x, y, yaw) ``approach_range`` [m] out
    on that normal, facing the board, or None when ``r <= far`` and ``off <= oblique``."""
    n = floor_normal(T_ref_hole)
    d = np.array([base_xy[0] - T_ref_hole[0, 3], base_xy[1] - T_ref_hole[1, 3], 0.0])
    r = float(np.linalg.norm(d))
    off = math.acos(max(-1.0, min(1.0, float(d @ n) / max(r, 1e-9))))
    if r <= far and off <= oblique:
        return None, r, off
    g = T_ref_hole[:3, 3] + approach_range * n
    return np.array([g[0], g[1], math.atan2(-n[1], -n[0])]), r, off


def approach_far_board(ctx: RobotContext, name: str = "approach the far board") -> MoveSkill:
    """Drive to ``params.approach_range`` [m] in front of the board's estimate (blackboard ``/wbc/T_odom_board``, the
    search's reading; the goal on the hole's normal, facing the board, like :func:`park_goal` further out) when the
    base is further from the hole than ``params.approach_far`` [m] or sees the board more than
    ``params.approach_oblique`` [rad] off its normal: from there stereo readings of the tag come too seldom for the
    averaging (one in 8 s from 2.7 m and 44 deg off the normal in a line trial, where the board moving away was then
    lost; 5 in 0.3 s from 2.3 m and 20 deg), and a drive-up from one reading goes where the board was. Nothing is
    done for a board already near and in front."""
    skill: MoveSkill

    def request() -> MoveRequest | NoMove:
        x, y, _, _ = ctx.robot.base_odometry()
        T_hole = skill.bb.get("/wbc/T_odom_board") @ ctx.board.T_tag_hole
        p = ctx.params
        goal, r, off = approach_goal(T_hole, (x, y), p.approach_range, p.approach_far, p.approach_oblique)
        if goal is None:
            return NoMove(True, f"the board is {r:.2f} m away, {math.degrees(off):.0f} deg off its normal: near "
                                "enough")
        return _drive(ctx, goal, math.hypot(goal[0] - x, goal[1] - y), 2 * math.pi)

    skill = MoveSkill(name, ctx, request, completed("in front of the board", "approach failed"))
    skill.bb.register_key("/wbc/T_odom_board", access=Access.READ)
    return skill


def drive_up(ctx: RobotContext, name: str = "drive up", within: tuple[float, float] | None = None) -> MoveSkill:
    """Drive to the park goal from the blackboard's board estimate; with ``within`` (distance [m], angle [rad]),
    nothing is done when the base is already that close to the goal (the refining drive after a near reading)."""
    skill: MoveSkill

    def request() -> MoveRequest | NoMove:
        goal = park_goal(ctx, skill.bb.get("/wbc/T_odom_board"))
        x, y, yaw, _ = ctx.robot.base_odometry()
        off = math.hypot(goal[0] - x, goal[1] - y)
        turn = abs(_wrap(goal[2] - yaw))
        if within is not None and off <= within[0] and turn <= within[1]:
            return NoMove(True, f"already in front of the board ({1e3 * off:.0f} mm, {math.degrees(turn):.1f} deg "
                                "off)")
        return _drive(ctx, goal, off, 2 * math.pi)

    skill = MoveSkill(name, ctx, request, completed("in front of the board", "drive-up failed"))
    skill.bb.register_key("/wbc/T_odom_board", access=Access.READ)
    return skill


def back_away(ctx: RobotContext, name: str = "back away") -> MoveSkill:
    """Drive straight back by ``back_away`` [m]."""
    d = ctx.params.back_away

    def request() -> MoveRequest:
        x, y, yaw, _ = ctx.robot.base_odometry()
        return _drive(ctx, (x - d * math.cos(yaw), y - d * math.sin(yaw), yaw), d, 0.0)

    return MoveSkill(name, ctx, request, completed("backed away", "back-away failed"))


def arm_pose(ctx: RobotContext, q_arm, name: str) -> MoveSkill:
    """Move the arm to a fixed joint pose ``q_arm`` [rad] (the deploy and stow postures,
    :meth:`RobotContext.arm_posture`)."""
    def request() -> MoveRequest:
        return MoveRequest(JointPose(q_arm, max_speed=ctx.params.arm_speed), timeout=ctx.params.arm_timeout)

    return MoveSkill(name, ctx, request, completed("done", "did not get there"))


def deploy_posture(ctx: RobotContext, T_odom_board: np.ndarray) -> tuple[np.ndarray, str | None]:
    """The deploy posture for the observed board: (7,) arm joints [rad] putting the tool at
    ``TaskBoard.tool_waypoint(deploy_standoff)`` of the board estimate ``T_odom_board`` (T_odom_tag), with the base
    where the odometry says it is, by damped least squares (:func:`wbc.model.arm_ik.solve_arm`) seeded from the
    description's deploy keyframe (so the elbow stays up) and held within the joint limits; and None. When no
    posture reaches that pose: the keyframe, and the sentence saying why."""
    q_key = ctx.model.posture("deploy")
    T_target = T_odom_board @ ctx.tool_waypoint(ctx.params.deploy_standoff)
    if ctx.follower is not None:             # beside a line the board is on the left: the keyframe turned to it
        q_key[0] += math.pi / 2
    x, y, yaw, _ = ctx.robot.base_odometry()
    try:
        q = solve_arm(ctx.model, T_target, base_pose=(x, y, yaw), seed=q_key)
    except TargetError as e:
        return q_key, f"no posture reaches the observed board ({e}): the keyframe"
    return q, None


def deploy_arm(ctx: RobotContext, name: str = "deploy arm") -> MoveSkill:
    """Deploy the arm: to ``StrategyParams.deploy_arm`` when given, else to :func:`deploy_posture` for the
    blackboard's board estimate (the keyframe, with an event, when none is there or the IK fails); beside a moving
    line, for the board where the line follower's tracker puts it now."""
    skill: MoveSkill

    def request() -> MoveRequest:
        if ctx.params.deploy_arm is not None:
            q = ctx.arm_posture("deploy")
        elif ctx.follower is not None and ctx.follower.board_pose(ctx.now()) is not None:
            q, why = deploy_posture(ctx, ctx.T_odom_base() @ ctx.follower.board_pose(ctx.now()))
            if why is not None:
                ctx.event(f"deploy arm: {why}")
        elif not skill.bb.exists("/wbc/T_odom_board"):
            q = ctx.arm_posture("deploy")
            ctx.event("deploy arm: no board estimate: the keyframe")
        else:
            q, why = deploy_posture(ctx, skill.bb.get("/wbc/T_odom_board"))
            if why is not None:
                ctx.event(f"deploy arm: {why}")
        return MoveRequest(JointPose(q, max_speed=ctx.params.arm_speed), timeout=ctx.params.arm_timeout)

    skill = MoveSkill(name, ctx, request, completed("done", "did not get there"))
    skill.bb.register_key("/wbc/T_odom_board", access=Access.READ)
    return skill


def move_in(ctx: RobotContext, name: str = "move in") -> MoveSkill:
    """Along the tool's axis by ``move_in`` [m] at ``move_in_speed`` [m/s] with a hard stop |F| < ``move_in_force``
    [N] in every direction."""
    p = ctx.params
    guard = HardStop("force", "xyz", "<", p.move_in_force, name="move_in_force")

    def request() -> MoveRequest:
        return MoveRequest(Velocity([0, 0, p.move_in_speed, 0, 0, 0], distance=p.move_in), [guard],
                           timeout=p.move_in / p.move_in_speed + MOVE_TIMEOUT_MARGIN)

    return MoveSkill(name, ctx, request, completed("moved in", "move-in stopped"))


__all__ = ["AverageBoardPose", "approach_far_board", "approach_goal", "arm_pose", "back_away", "deploy_arm",
           "deploy_posture", "drive_up", "face_board", "floor_normal", "line_fit", "mean_pose",
           "move_in", "park_goal"]
