"""LineFollower: the base drives alongside a board on a moving line while the arm works on the board (issue 20).

The differential base cannot move sideways, so on a line it parks beside the board with its heading along the line
and the board on its left (the head's side; the arm reaches across to it). From then on:

* **Tracking.** Every new reading of the board tag (T_base_board at the frame's capture time,
  :class:`wbc.executive.vision_tracker.TagView`) is placed in a frame dead-reckoned from the follower's own
  commands (the base's pose at the capture time, integrated from the (v, omega) it was sent) and goes into a
  :class:`wbc.perception.BoardTracker` with the reading's own covariance (:func:`wbc.perception.reading_covariance`,
  scaled by :data:`READING_INFLATION`):
  there a board on a steady line is a constant-velocity target whatever the base's own changes of speed (tracked in
  the base's frame, each of them reads as the board's, and the gate rejected them), and the board's pose *relative to
  the base* and its rate follow at any robot time from the dead-reckoned base, the image's age compensated. The
  base's true motion differs from its commands only slowly (its servo's lag, the wheels): that difference is the
  board's slow apparent drift in the tracker's frame.
* **The base's command**, every control period: along the heading, a PID on the hole's along-track offset from the
  station (``station``: where the hole should stand in the base frame), e_x [m], its derivative the hole's drift from
  the two translations (the tracked board's less the base's commanded, :meth:`_drift`; at most
  :data:`MAX_RATE_TERM`): v = kp e_x + ki integral(e_x) + kd e_x', the integral started at the line's speed
  estimated before the base moved (so the base sets off at the line's pace), then cut to the base's speed and
  acceleration limits; the turn rate steers the hole's tracked lateral rate (the base's drift across the line)
  towards a slow closing of the lateral offset, omega = k_h (y' - u) / v with u = -k_l e_y (at most what a lean of
  :data:`MAX_LEAN` gives, and no turn further than that off the board's tracked axis), within ``max_turn`` [rad/s]:
  gently, since a turn of the base swings the tool along its axis (0.93 m from the base's origin, 0.02 rad/s is
  19 mm/s into or out of the board). The rate, not the board's tracked axis, is steered: a tag's tilt biases that
  axis by a degree or so, which at 0.1 m/s is a drift of 2 mm/s. Until the follower is :attr:`armed` (the base
  still settling, the arm stowed) the gains are higher and it may turn at :data:`SETTLE_TURN`; while the tool works
  on the board (:attr:`steady`) it does not turn at all.
* **The moving frame of the arm's moves**: :meth:`frame_motion` gives, for a move started now, the hole's translation
  relative to the base since then and its rate (:class:`wbc.moves.MoveExecution`'s ``frame_motion``): in the board's
  plane from the tracker, along its normal from the base's own commands (the line moves the board in its plane
  only) blended with the tracked depth at low frequency (:meth:`_track_normal`), so that the approach, touch, spiral and
  push are written relative to the board and the force regulators' references move with it.
* **Abort reasons** (:attr:`failure`, watched by :class:`LineWatch`): the tracker has accepted no reading for
  ``lost_time`` [s] ("the tracker lost the board"); once the base has settled beside the board (:attr:`armed`): the
  base has run at its speed limit for ``outrun_time`` [s] with the board ahead and the gap still growing ("the line
  outran the base"); the hole has been more than ``reach`` [m] from the station for ``outrun_time`` [s] ("the board
  left the arm's reach").
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import py_trees
from py_trees.common import Status

from wbc.moves.drive_path import planar_pose
from wbc.perception.board_tracker import BoardTracker, reading_covariance

#: the follower's gains: kp [1/s], ki [1/s^2], kd [-] on the along-track offset; heading [1/s] on the lateral rate
#: error and lean [1/s] the lateral rate asked per metre of lateral offset; and those two while settling
FOLLOW_GAINS = {"kp": 2.0, "ki": 1.0, "kd": 0.6, "heading": 0.3, "lean": 0.1, "settle_heading": 0.6,
                "settle_lean": 0.3}
#: the largest lean [rad] of the heading off the board's tracked axis the steering turns to
MAX_LEAN = math.radians(8.0)
#: below this speed [m/s] the steering law takes this speed (a slow base turns to little effect)
MIN_STEER_SPEED = 0.05
#: the readings' covariance (:func:`wbc.perception.reading_covariance`, fitted to a standing head looking ahead)
#: is scaled by this beside the line, where the head pans after the board and the tag is read from the side:
#: unscaled, a quarter of the readings fell outside the 99.9 % gate and the tracker restarted every few seconds
READING_INFLATION = 4.0
#: rejections in a row before the tracker restarts from the latest reading (the tracker's default is 3)
TRACKER_REJECTIONS = 8
#: the along-track rate [m/s] the PID's derivative term takes at most
MAX_RATE_TERM = 0.05
#: dead-reckoned poses kept (control periods: a second at 500 Hz, for the readings' capture times)
DR_HISTORY = 500
#: the time constant [s] of the board's smoothed axes (its heading and normal in the base frame)
AXES_SMOOTH_S = 3.0
#: the normal-travel filter's crossover [Hz] and damping (:meth:`LineFollower._track_normal`)
NORMAL_FILTER_HZ = 0.03
NORMAL_FILTER_DAMPING = 0.7
#: while settling beside the board (the arm still stowed): the largest turn rate [rad/s]
SETTLE_TURN = 0.1


class LineFollower:
    """Drive the base alongside the tracked board (see the module docstring). ``ctx``: the
    :class:`wbc.executive.context.RobotContext`; ``station`` (2,) [m]: where the hole should stand in the base frame
    (x along the heading, y to the left); ``line_speed`` [m/s]: the line's speed along the base's heading as estimated
    before the base moved (the integral's start); ``max_speed`` [m/s], ``max_accel`` [m/s^2], ``max_turn`` [rad/s]:
    the base's limits."""

    def __init__(self, ctx, station, line_speed: float, *, max_speed: float, max_accel: float = 0.5,
                 max_turn: float = 0.03, reach: float = 0.15,
                 outrun_time: float = 1.0, lost_time: float = 1.5) -> None:
        self.ctx = ctx
        self.station = np.asarray(station, dtype=float)
        self.max_speed, self.max_accel, self.max_turn = float(max_speed), float(max_accel), float(max_turn)
        self.reach, self.outrun_time = float(reach), float(outrun_time)
        self.tracker = BoardTracker(timeout=float(lost_time), max_rejections=TRACKER_REJECTIONS)
        self.p_tag_hole = ctx.board.T_tag_hole[:3, 3].copy()
        g = FOLLOW_GAINS
        self._integral = float(line_speed) / g["ki"]
        self.v = 0.0
        self.omega = 0.0
        #: the hole's travel [m] along the board's normal relative to the base, from the base's own commands, and
        #: its rate [m/s] (see :meth:`frame_motion`)
        self.normal_travel = 0.0
        self.normal_rate = 0.0
        self._normal_bias = 0.0
        self._depth0: float | None = None
        self.failure: str | None = None
        #: whether the reach and outrun aborts are armed (once the base has settled beside the board: while it
        #: catches up after the drive the board may well be far from the station)
        self.armed = False
        #: hold the heading (no turn at all) while the tool works on the board: any turn swings the tool along its
        #: axis, into or out of the board (set by the context for each move, from its request's ``contact``)
        self.steady = False
        self._est = None
        self._hole_dr: tuple[np.ndarray, np.ndarray] | None = None
        #: the base's pose (x, y, yaw) dead-reckoned from the follower's own commands since it started, and its
        #: last second: the frame the board is tracked in, where a board on a steady line is a steady target
        #: whatever the base's own speed changes (in the base's frame, each of them would read as the board's)
        self._dr = (0.0, 0.0, 0.0)
        self._dr_hist: deque = deque([(ctx.now(), 0.0, 0.0, 0.0)], maxlen=DR_HISTORY)
        self._axes: np.ndarray | None = None
        self._axes_t = -math.inf
        self._stamp = -math.inf
        self._t_last = ctx.now()
        self._t_saturated: float | None = None
        self._t_far: float | None = None

    # ------------------------------------------------------------------ tracking
    def _dr_at(self, t: float) -> tuple[float, float, float]:
        """The dead-reckoned base pose (x, y, yaw) at robot time ``t`` (the last one noted at or before it)."""
        for entry in reversed(self._dr_hist):
            if entry[0] <= t + 1e-9:
                return entry[1], entry[2], entry[3]
        return self._dr_hist[0][1:] if self._dr_hist else tuple(self._dr)

    @staticmethod
    def _rot(yaw: float) -> np.ndarray:
        return planar_pose(0.0, 0.0, yaw)[:3, :3]

    def feed(self, view) -> None:
        """Take a new tag view (its board reading, if it has one), into the dead-reckoned frame."""
        if view is None or view.T_base_board is None or view.stamp <= self._stamp:
            return
        self._stamp = view.stamp
        T_dr_base = planar_pose(*self._dr_at(view.stamp))
        T_left_tag = view.reading.tags[self.ctx.tracker.pipeline.board].T_left_tag
        R_dr_left = T_dr_base[:3, :3] @ view.T_base_board[:3, :3] @ T_left_tag[:3, :3].T
        cov = READING_INFLATION * reading_covariance(T_left_tag, R_dr_left)
        if self.tracker.update(view.stamp, T_dr_base @ view.T_base_board, cov):
            est = self._est = self.tracker.estimate(view.stamp)
            # the hole in the dead-reckoned frame at the estimate's time, and its velocity there (once per reading)
            v_dr = est.twist[:3] + np.cross(est.twist[3:], est.T[:3, :3] @ self.p_tag_hole)
            self._hole_dr = (est.T[:3, :3] @ self.p_tag_hole + est.T[:3, 3], v_dr)
            # the board's axes, smoothed: a tag's tilt reads a degree or more off at a metre, and 0.05 of tilt in
            # the normal is 5 mm/s of false travel at 0.1 m/s, or 50 mm of false depth across the base's 0.9 m
            if self._axes is None:
                self._axes = est.T[:3, :3].copy()
            else:
                a = min(1.0, max(0.0, est.t - self._axes_t) / AXES_SMOOTH_S)
                A = (1.0 - a) * self._axes + a * est.T[:3, :3]
                U, _, Vt = np.linalg.svd(A)
                self._axes = U @ Vt
            self._axes_t = est.t

    def hole(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """The hole's position [m] and velocity [m/s] relative to the base, in the base frame, at robot time ``t``
        (at or after the last command; None before a reading): the tracker's estimate in the dead-reckoned frame
        carried on at its velocity, seen from the dead-reckoned base."""
        est = self._est
        if est is None:
            return None
        p_at, v_dr = self._hole_dr
        p_dr = p_at + v_dr * (t - est.t)
        x, y, yaw = self._dr
        R = self._rot(yaw)
        p = R.T @ (p_dr - np.array([x, y, 0.0]))
        v = R.T @ v_dr - np.array([self.v - self.omega * p[1], self.omega * p[0], 0.0])
        return p, v

    def _drift(self) -> np.ndarray:
        """The hole's velocity relative to the base [m/s] from the two translations only (the board's tracked one
        less the base's commanded one), in the base frame: what the along-track PID and the steering act on. The
        base's own turn moves the hole too (omega z x p), but fed back within the period it would close an
        algebraic loop (the turn asked from the rate the turn makes): the turn is the steering's output, not its
        input."""
        return self._rot(self._dr[2]).T @ self._hole_dr[1] - np.array([self.v, 0.0, 0.0])

    def board_pose(self, t: float) -> np.ndarray | None:
        """T_base_board (4, 4) at robot time ``t`` (now): the last estimate's orientation, its position carried on
        at its velocity, seen from the dead-reckoned base (None before a reading)."""
        est = self._est
        if est is None:
            return None
        T = est.T.copy()
        T[:3, 3] += est.twist[:3] * (t - est.t)
        return np.linalg.inv(planar_pose(*self._dr)) @ T

    def board_axis(self) -> np.ndarray | None:
        """The board's x axis (the line's direction) in the base frame, smoothed over :data:`AXES_SMOOTH_S`."""
        return None if self._axes is None else self._rot(self._dr[2]).T @ self._axes[:, 0]

    def normal(self) -> np.ndarray | None:
        """The board's normal (its z axis) in the base frame, smoothed over :data:`AXES_SMOOTH_S`."""
        return None if self._axes is None else self._rot(self._dr[2]).T @ self._axes[:, 2]

    def frame_motion(self):
        """A ``frame_motion(t) -> (d, v)`` for a move started now (:class:`wbc.moves.MoveExecution`): the hole's
        translation relative to the base since now and its rate, in the move's world frame (the base's at the
        start, turned by the odometry's yaw). In the board's plane they are the tracker's; along the board's
        normal n, the board itself does not move (a line carries it along its own x axis), so the part along n is
        the base's own motion, integrated from its commands (:attr:`normal_travel`) rather than read from the
        stereo depth, whose noise the stiff contact along the tool's axis would turn into force."""
        t0 = self.ctx.now()
        first = self.hole(t0)
        if first is None:
            return None
        p0 = first[0].copy()
        n = self.normal().copy()
        P = np.eye(3) - np.outer(n, n)
        N0 = self.normal_travel
        R = self._rot(self.ctx.robot.base_odometry()[2])
        zero = np.zeros(3)

        def motion(t: float):
            h = self.hole(t)
            if h is None:
                return zero, zero
            d = P @ (h[0] - p0) + n * (self.normal_travel - N0)
            v = P @ h[1] + n * self.normal_rate
            return R @ d, R @ v

        return motion

    # ------------------------------------------------------------------ the base's command
    def command(self) -> tuple[float, float]:
        """This control period's (v [m/s], omega [rad/s]), also kept as :attr:`v`, :attr:`omega`, and the abort
        watch's clocks (see the module docstring)."""
        ctx, g = self.ctx, FOLLOW_GAINS
        now = ctx.now()
        dt = max(0.0, now - self._t_last)
        self._t_last = now
        # dead-reckon the base by the command it has been running on (the tracker's frame)
        x, y, yaw = self._dr
        self._dr = (x + self.v * math.cos(yaw) * dt, y + self.v * math.sin(yaw) * dt, yaw + self.omega * dt)
        self._dr_hist.append((now, *self._dr))
        if self.tracker.initialized and self.tracker.lost(now) and self.failure is None:
            self.failure = f"the tracker lost the board ({now - self._stamp:.1f} s without a reading)"
        h = self.hole(now)
        if h is None:
            return self.v, self.omega
        p, _ = h
        vrel = self._drift()
        self._track_normal(p, dt)
        e_x, e_y = p[0] - self.station[0], p[1] - self.station[1]
        self._integral += e_x * dt
        rate = min(max(float(vrel[0]), -MAX_RATE_TERM), MAX_RATE_TERM)   # a restarted tracker's speed is wild
        v_des = g["kp"] * e_x + g["ki"] * self._integral + g["kd"] * rate
        v_des = min(max(v_des, -self.max_speed), self.max_speed)
        step = self.max_accel * dt
        self.v = min(max(v_des, self.v - step), self.v + step)
        if abs(v_des) >= self.max_speed - 1e-9 and e_x * v_des > 0:
            self._integral -= e_x * dt                       # no wind-up while saturated
        # the heading: steer the base's drift across the line, the hole's tracked lateral rate (unbiased, where the
        # tag's tilt biases the board's axis by a degree or so), towards closing the lateral offset
        k_lat = g["lean"] if self.armed else g["settle_lean"]
        k_turn = g["heading"] if self.armed else g["settle_heading"]
        v_eff = math.copysign(max(abs(self.v), MIN_STEER_SPEED), self.v if self.v != 0.0 else 1.0)
        reach = abs(v_eff) * math.sin(MAX_LEAN)                  # the lateral rate a lean of MAX_LEAN gives
        wanted = min(max(-k_lat * e_y, -reach), reach)
        omega = k_turn * (float(vrel[1]) - wanted) / v_eff
        axis = self.board_axis()                                 # never lean further than MAX_LEAN off the line
        lean = -math.atan2(axis[1], axis[0])
        lean -= math.pi * round(lean / math.pi)
        if abs(lean) > MAX_LEAN and omega * lean > 0.0:
            omega = 0.0
        max_turn = 0.0 if self.steady else self.max_turn if self.armed else SETTLE_TURN
        self.omega = min(max(omega, -max_turn), max_turn)
        self._watch(now, e_x, v_des, float(vrel[0]))
        return self.v, self.omega

    def _track_normal(self, p: np.ndarray, dt: float) -> None:
        """Advance :attr:`normal_travel` and :attr:`normal_rate`: a complementary filter of the base's own motion
        along the board's normal n (a board point's velocity relative to the base is -(v x + omega z x p); its part
        along n, from the commands: exact in its changes, but biased by the error of the tracked n, a degree of
        which is 2 mm/s at 0.1 m/s) and the tracked hole's depth p . n (unbiased, but noisy): the model's rate plus
        a bias b, both pulled towards the depth at :data:`NORMAL_FILTER_HZ`."""
        n = self.normal()
        model = -(self.v * n[0] + self.omega * (p[0] * n[1] - p[1] * n[0]))
        if self._depth0 is None:
            self._n0 = n.copy()          # the depth is read along one fixed direction (the normal at the start)
            self._depth0 = float(p @ self._n0)
            self.normal_travel = 0.0
        depth = float(p @ self._n0)
        w = 2.0 * math.pi * NORMAL_FILTER_HZ
        err = (depth - self._depth0) - self.normal_travel
        self._normal_bias += dt * w * w * err
        self.normal_rate = model + self._normal_bias + 2.0 * NORMAL_FILTER_DAMPING * w * err
        self.normal_travel += self.normal_rate * dt

    def _watch(self, now: float, e_x: float, v_des: float, vrel: float) -> None:
        if self.failure is not None or not self.armed:
            return
        # outrun: at the speed limit with the board ahead and the gap still growing
        saturated = abs(v_des) >= self.max_speed - 1e-9 and e_x * v_des > 0 and e_x * vrel > 0
        self._t_saturated = (self._t_saturated or now) if saturated else None
        far = abs(e_x) > self.reach
        self._t_far = (self._t_far or now) if far else None
        if self._t_saturated is not None and now - self._t_saturated >= self.outrun_time:
            self.failure = (f"the line outran the base (at its {self.max_speed:g} m/s limit for "
                            f"{now - self._t_saturated:.1f} s, the board {1e3 * abs(e_x):.0f} mm ahead)")
        elif self._t_far is not None and now - self._t_far >= self.outrun_time:
            self.failure = (f"the board left the arm's reach ({1e3 * abs(e_x):.0f} mm from the station for "
                            f"{now - self._t_far:.1f} s)")

    def offset(self) -> tuple[float, float] | None:
        """The hole's (along, across) offset [m] from the station now (None before a reading)."""
        h = self.hole(self.ctx.now())
        return None if h is None else (float(h[0][0] - self.station[0]), float(h[0][1] - self.station[1]))


class LineWatch(py_trees.behaviour.Behaviour):
    """RUNNING while the base follows the line (or no line is followed); FAILURE with the follower's abort reason."""

    def __init__(self, ctx, name: str = "watch the line") -> None:
        super().__init__(name=name)
        self.ctx = ctx

    def update(self) -> Status:
        f = self.ctx.follower
        if f is not None and f.failure is not None:
            self.feedback_message = f.failure
            self.ctx.event(f"line: {f.failure}: aborting")
            return Status.FAILURE
        return Status.RUNNING


__all__ = ["AXES_SMOOTH_S", "FOLLOW_GAINS", "MAX_LEAN", "MAX_RATE_TERM", "MIN_STEER_SPEED", "NORMAL_FILTER_DAMPING",
           "NORMAL_FILTER_HZ", "READING_INFLATION", "SETTLE_TURN", "TRACKER_REJECTIONS", "LineFollower", "LineWatch"]
