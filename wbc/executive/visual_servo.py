"""VisualServo (SPEC 5 and 8): drive the tool to a waypoint given relative to the board's tag, from stereo readings.

Each new reading in which both tags have poses gives the tool's measured pose in the board tag's frame,
T_tag_ee = T_board_wrist T_ee_wrist^-1, and the waypoint T_tag_d. The error e_t = p_d - p_m (tag frame) feeds the
PID law of SPEC 5, p_cmd = kp e_t + kd (e_t - e_{t-1}) + ki sum(e), with the gains carried by the skill (each
command); the orientation error r = log(R_m^T R_d) (a rotation vector in the tool's axes: roll, pitch, yaw about its
x, y, z for small angles) is scaled by kp. The command becomes a goal relative to the tool's current pose,
T_ee_goal = (R_m^T p_cmd, R_m^T exp(kp R_m r) R_m), i.e. a :class:`wbc.moves.GoToPose` in the ``ee`` frame that the
whole-body controller tracks (base and arm, or the arm alone) until the next reading replaces it: relative commands
need no global map, and the base's coarse odometry drops out.

Done when |e_t| <= the distance tolerance and each of |r_x|, |r_y|, |r_z| <= the angle tolerance (SPEC 8: 3 cm and
5 deg for the far waypoint), and, when a ``lateral_tolerance`` is given, the error's part across the board (in the
waypoint's x-y plane, |R_d[:, :2]^T e_t|) within it. Readings are used at the camera's rate (the tracker is set to
:data:`wbc.executive.vision_tracker.SERVO_RATE` while the servo runs). A reading without both tags (a tag hidden or
out of view) or no new frame (a dropped one) is never servoed on: the last command runs out; after ``hold_time``
without a usable reading the arm is stopped (hold); after ``lost_time`` the skill fails (the keep-in-view monitor
searches for the tags meanwhile).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import py_trees
from py_trees.common import Status

from wbc.executive.context import RobotContext
from wbc.executive.move_request import MoveRequest
from wbc.executive.records import PhaseOutcome
from wbc.executive.vision_tracker import MONITOR_RATE, SERVO_RATE
from wbc.geometry.rotations import exp_so3, log_so3
from wbc.moves import GoToPose


class TagServo(py_trees.behaviour.Behaviour):
    """What the servos on the tag readings share: the waypoint ``waypoint()`` (T_tag_ee, read at initialise into
    ``_T_d``), the clocks (``_t0`` the start, ``_t_usable`` the last usable reading, ``_stamp`` its stamp), vision at
    :data:`SERVO_RATE` while running (:data:`MONITOR_RATE` after), the tool's pose measured by a reading
    (:meth:`tool_in_tag`) and the phase logged at the end (:meth:`_record`). Subclasses say which move to cancel
    (:meth:`_cancel`)."""

    def __init__(self, name: str, ctx: RobotContext, waypoint: Callable[[], np.ndarray]) -> None:
        super().__init__(name=name)
        self.ctx, self.waypoint = ctx, waypoint
        self._move = None

    def initialise(self) -> None:
        ctx = self.ctx
        ctx.phase = self.name
        self._T_d = np.asarray(self.waypoint(), dtype=float)
        self._t0 = self._t_usable = ctx.now()
        self._stamp = -math.inf
        self._move = None
        if ctx.tracker is not None:
            ctx.tracker.rate = SERVO_RATE
        self.feedback_message = "waiting for a reading"

    def tool_in_tag(self, view) -> np.ndarray:
        """T_tag_ee (4, 4) measured by a reading with both tags: T_board_wrist T_ee_wrist^-1."""
        return view.reading.T_board_wrist @ np.linalg.inv(self.ctx.geometry.T_ee_wrist)

    def _start(self, req: MoveRequest) -> None:
        """Start the servo's move (kept, so that only it is ever cancelled by the servo)."""
        self._move = self.ctx.start_move(req)

    def _cancel(self, reason: str) -> None:
        """Cancel the servo's own move, never one a skill after it started (a composite stops a finished servo
        after its successor has begun)."""
        if self._move is not None and self.ctx.move is self._move and not self._move.done:
            self._move.cancel(reason)

    def _record(self, ok: bool, label: str, value: float | None, distance: float, message: str) -> Status:
        """End the servo: its move cancelled, a :class:`PhaseOutcome` logged (from the start to now, the force
        estimate at its end); returns its status."""
        ctx = self.ctx
        self._cancel(f"{self.name} ended")
        ctx.record_outcome(PhaseOutcome(name=self.name, status="completed" if ok else "failed", ok=ok, label=label,
                                        t_start=self._t0, t_end=ctx.now(), value=value,
                                        force=[float(x) for x in ctx.robot.ee_wrench("ee")[:3]],
                                        distance=distance, message=message))
        self.feedback_message = label
        return Status.SUCCESS if ok else Status.FAILURE

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            self._cancel(f"{self.name} pre-empted")
        if self.ctx.tracker is not None:
            self.ctx.tracker.rate = MONITOR_RATE


class VisualServo(TagServo):
    """Servo the tool to ``waypoint()`` (T_tag_ee, called at initialise) within ``tolerance`` [m] and
    ``angle_tolerance`` [rad] (and ``lateral_tolerance`` [m] across the board, if given); ``whole_body``: base and
    arm move (else the arm alone; the arm alone too while the base follows a moving line); gains and limits from
    ``ctx.params`` unless given (see the module docstring)."""

    def __init__(self, name: str, ctx: RobotContext, waypoint: Callable[[], np.ndarray], tolerance: float,
                 whole_body: bool, *, kp: float | None = None, kd: float | None = None, ki: float | None = None,
                 angle_tolerance: float | None = None, lateral_tolerance: float | None = None) -> None:
        super().__init__(name, ctx, waypoint)
        p = ctx.params
        self.tolerance, self.whole_body = float(tolerance), whole_body
        self.kp = p.kp if kp is None else float(kp)
        self.kd = p.kd if kd is None else float(kd)
        self.ki = p.ki if ki is None else float(ki)
        self.angle_tolerance = p.angle_tolerance if angle_tolerance is None else float(angle_tolerance)
        self.lateral_tolerance = None if lateral_tolerance is None else float(lateral_tolerance)
        self.error: tuple[float, float] | None = None
        self.steps = 0

    def initialise(self) -> None:
        super().initialise()
        self._e_prev: np.ndarray | None = None
        self._e_sum = np.zeros(3)
        self._holding = False
        self.steps = 0
        self.error = None

    def _finish(self, ok: bool, label: str) -> Status:
        e = self.error
        return self._record(ok, label, None if e is None else e[0], 0.0 if e is None else e[0],
                            f"{self.steps} servo steps")

    def update(self) -> Status:
        ctx, p = self.ctx, self.ctx.params
        if ctx.tracker is None or ctx.geometry is None:
            return self._finish(False, "no vision on this robot")
        now = ctx.now()
        view = ctx.tracker.latest
        if view is None or view.stamp <= self._stamp or not view.both:
            idle = now - self._t_usable
            if idle >= p.lost_time:
                why = view.reading.status if view is not None else "no reading"
                return self._finish(False, f"lost the tags for {idle:.1f} s ({why})")
            if idle >= p.hold_time and not self._holding:
                self._cancel("holding: no usable reading")
                self._holding = True
                why = view.reading.status if view is not None else "no reading"
                ctx.event(f"{self.name}: holding, no usable reading for {idle:.1f} s ({why})")
            self.feedback_message = "holding" if self._holding else "waiting for a reading"
            return Status.RUNNING
        self._stamp = view.stamp
        self._t_usable = now
        if self._holding:
            ctx.event(f"{self.name}: both tags back, servoing again")
        self._holding = False
        T_m = self.tool_in_tag(view)
        R_m = T_m[:3, :3]
        e = self._T_d[:3, 3] - T_m[:3, 3]
        r = log_so3(R_m.T @ self._T_d[:3, :3])
        self.error = (float(np.linalg.norm(e)), float(np.max(np.abs(r))))
        across = (self.lateral_tolerance is None
                  or float(np.linalg.norm(self._T_d[:3, :2].T @ e)) <= self.lateral_tolerance)
        if self.error[0] <= self.tolerance and self.error[1] <= self.angle_tolerance and across:
            return self._finish(True, f"at the waypoint: {1e3 * self.error[0]:.1f} mm, "
                                      f"{math.degrees(self.error[1]):.1f} deg")
        self._e_sum += e
        de = e - self._e_prev if self._e_prev is not None else np.zeros(3)
        self._e_prev = e
        p_cmd = self.kp * e + self.kd * de + self.ki * self._e_sum
        goal = np.eye(4)
        goal[:3, 3] = R_m.T @ p_cmd
        goal[:3, :3] = exp_so3(self.kp * r)
        whole = self.whole_body and ctx.follower is None        # beside a line the base is the follower's
        speed = p.servo_speed_whole if whole else p.servo_speed
        prim = GoToPose(goal, max_lin_speed=speed, max_ang_speed=p.servo_turn, tolerance=p.servo_step_tolerance,
                        frame="ee")
        self._start(MoveRequest(prim, role="whole" if whole else "arm", timeout=p.servo_step_timeout))
        self.steps += 1
        self.feedback_message = f"{1e3 * self.error[0]:.0f} mm, {math.degrees(self.error[1]):.1f} deg"
        return Status.RUNNING


__all__ = ["TagServo", "VisualServo"]
