"""VisionForceServo: vision across the hole and force along it at once (issue 20's "VF"; the source's unexplored
combination: "use visual information to servo left/right and up/down with respect to the target hole while using
force information to maintain contact with the task board and insert the plug").

The plug touches the board first (the touch that VS-FI ends its push with). Then each new stereo reading in which
both tags have poses gives the tool's measured pose in the board tag's frame, T_tag_ee = T_board_wrist
T_ee_wrist^-1, against the tool's pose at the hole, T_tag_d (the board's drawing, shifted by the attempt's search
plan). Its error across the hole's axis, e = (I - z_d z_d^T)(p_d - p_m) (tag frame), and the orientation error
r = log(R_m^T R_d) become a :class:`wbc.moves.GoToPose` goal relative to the tool, as in
:class:`wbc.executive.visual_servo.VisualServo` (gain ``kp``), with no motion along the hole's axis: there the
contact regulator holds F_z at ``contact_force`` (SPEC 8's spiral hold, the same gain). When the nose meets the
hole it drops and catches its rim: |F_xy| > ``hole_force`` ends the move ("hole found", the same hard stop as the
spiral's). The servo fails, so that the spiral can take over, when the plug has not dropped in within
``vf_timeout`` [s] or once the tool has slid ``vf_travel`` [m] across the board from where it touched (the
readings point it away from any hole), and when the tags are lost for ``lost_time`` [s]. Between readings the last
move runs on (under the same hold); a move that ends without finding the hole is restarted by the next reading.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from py_trees.common import Status

from wbc.executive.context import RobotContext
from wbc.executive.move_request import MoveRequest
from wbc.executive.visual_servo import TagServo
from wbc.geometry.rotations import exp_so3, log_so3
from wbc.moves import GoToPose, HardStop, Regulator

#: the phase name the servo logs
VF_PHASE = "VF servo"


class VisionForceServo(TagServo):
    """Servo across the hole ``waypoint()`` (T_tag_ee at the hole, called at initialise) by vision under a force
    hold along it until the hole is found (see the module docstring)."""

    def __init__(self, ctx: RobotContext, waypoint: Callable[[], np.ndarray], name: str = VF_PHASE) -> None:
        super().__init__(name, ctx, waypoint)
        self.errors: list[tuple[float, float]] = []

    def initialise(self) -> None:
        super().initialise()
        ctx = self.ctx
        self._p0 = self._tool_on_board()
        self.errors = []
        self._steps = 0
        c = ctx.insertion
        self._hold = Regulator("force", "z", "=", c.contact_force, gain=c.contact_gain,
                               tolerance=c.contact_tolerance, name="contact_hold")
        self._found = HardStop.until("force", "xy", ">", c.hole_force, name="hole_found")

    def _tool_on_board(self) -> np.ndarray:
        """The tool's position [m] in the base frame less the board's travel relative to the base (beside a
        moving line, the follower's estimate of the hole; none on a still board): where the tool is on the board."""
        p = self.ctx.T_base_ee()[:3, 3].copy()
        f = self.ctx.follower
        h = None if f is None else f.hole(self.ctx.now())
        return p if h is None else p - h[0]

    def _finish(self, ok: bool, label: str, value: float | None = None) -> Status:
        across = self.errors[-1][0] if self.errors else 0.0
        return self._record(ok, label, value, float(np.linalg.norm(self._tool_on_board() - self._p0)),
                            f"{self._steps} servo steps, last error across the hole {1e3 * across:.1f} mm")

    def update(self) -> Status:
        ctx, p = self.ctx, self.ctx.params
        if ctx.tracker is None or ctx.geometry is None:
            return self._finish(False, "no vision on this robot")
        now = ctx.now()
        mv = self._move
        if mv is not None and mv.done:
            res = mv.result()
            hit = next((e for e in res.ended_by if e.name == "hole_found"), None)
            if hit is not None:
                return self._finish(True, "hole found", float(hit.value))
        slid = float(np.linalg.norm(self._tool_on_board() - self._p0))
        if slid > p.vf_travel:
            return self._finish(False, f"slid {1e3 * slid:.0f} mm across the board without finding the hole")
        if now - self._t0 > p.vf_timeout:
            return self._finish(False, f"the plug did not drop in within {p.vf_timeout:g} s")
        view = ctx.tracker.latest
        if view is None or view.stamp <= self._stamp or not view.both:
            if now - self._t_usable >= p.lost_time:
                why = view.reading.status if view is not None else "no reading"
                return self._finish(False, f"lost the tags for {now - self._t_usable:.1f} s ({why})")
            return Status.RUNNING
        self._stamp = view.stamp
        self._t_usable = now
        T_m = self.tool_in_tag(view)
        R_m = T_m[:3, :3]
        z_d = self._T_d[:3, 2]
        e = self._T_d[:3, 3] - T_m[:3, 3]
        e -= z_d * float(z_d @ e)                          # across the hole's axis only: force holds the rest
        r = log_so3(R_m.T @ self._T_d[:3, :3])
        self.errors.append((float(np.linalg.norm(e)), float(np.max(np.abs(r)))))
        goal = np.eye(4)
        step = R_m.T @ (p.kp * e)
        step[2] = 0.0                                      # nothing along the tool's axis: the regulator's
        goal[:3, 3] = step
        goal[:3, :3] = exp_so3(p.kp * r)
        prim = GoToPose(goal, max_lin_speed=p.vf_speed, max_ang_speed=p.servo_turn,
                        tolerance=p.servo_step_tolerance, frame="ee")
        self._start(MoveRequest(prim, [self._hold, self._found], role="arm", timeout=p.servo_step_timeout,
                                contact=True))
        self._steps += 1
        self.feedback_message = f"{1e3 * self.errors[-1][0]:.1f} mm across the hole"
        return Status.RUNNING


__all__ = ["VF_PHASE", "VisionForceServo"]
