"""Head control (SPEC 9): the visual search that pans and tilts until the board's tag is seen, and the keep-in-view
monitor that points the head at the tags for the rest of the run.

:class:`VisualSearch` visits a pattern of head angles, dwelling ``search_dwell`` [s] at each once the head has
arrived (within ``search_arrival`` [rad]; parameters of :class:`wbc.executive.params.StrategyParams`), and succeeds on
the first reading taken since it began (on the way between stops too: each reading carries the head angles it was
taken at) in which the watched tags have poses. Its default pattern sweeps the pans of ``search_pans`` outwards from
straight ahead, right then left, at each of ``search_tilts`` in turn; a recovery search (``around_estimate=True``)
visits the offsets ``recovery_pans`` x ``recovery_tilts`` around the direction where the tags are expected, and
needs every tag the monitor watches; ``max_pan`` [rad] keeps the default pattern's pans within it (a search ahead).
It fails when the pattern is exhausted ("board tag not seen"); a board tag seen meanwhile by one camera only is
noted on the blackboard (``/wbc/board_glimpse``, its direction as an odometry-frame yaw from the tag's pixel centre
through that camera's intrinsics and the head's kinematics) and its one-camera poses (``/wbc/board_glimpses``), for
:func:`wbc.executive.glimpse.approach_glimpse`; the default pattern holds the head at the angles of the first glimpse
of a board far or oblique enough to be driven to (more glimpses, for the approach's speed fit; a near one is left to
the sweep) and gives up ``search_glimpse_patience`` [s] after it unless a stereo view came meanwhile ("board tag seen
by one camera only": moving the base costs less than the rest of the sweep).

:class:`TagsInView` is the monitor's condition: SUCCESS while the tags it watches had poses within ``lost_after`` [s]
(then it keeps the head on them, moving it as little as keeps each tag's expected direction within ``view_zone``
of the optical axis (:func:`least_head_motion`; a change under ``head_deadband`` is not sent), and the board's
estimate on the blackboard up to date), FAILURE otherwise. A
watched tag counts from the start when it is expected (``expect``: the board's, found by the search; the wrist's once
the arm is deployed), else once it has come into view; only such tags steer the head, and an expected tag that is
not seen within ``lost_after`` is lost like any other (the search then looks where it should be).
:func:`keep_in_view` puts the two together: a selector without memory (the condition is re-checked every tick, and a
running search is pre-empted as soon as the tags are back) under SuccessIsRunning and FailureIsRunning: the monitor
never ends (a search that finds nothing starts over), and the skills that need a reading bound their own waiting
(the averaging's timeout, the servo's ``lost_time``), failing with the reason.

The board's estimate is kept in the odometry frame: T_odom_board = T_odom_base (odometry) T_base_board (vision).
The wrist tag's position comes from the arm's kinematics: p_base = T_base_ee T_ee_wrist.
"""

from __future__ import annotations

import math

import numpy as np
import py_trees
from py_trees.common import Access, Status

from wbc.executive.context import RobotContext
from wbc.executive.drive_up import approach_goal
from wbc.executive.glimpse import Glimpse
from wbc.executive.vision_tracker import MONITOR_RATE, SERVO_RATE
from wbc.perception.monocular_pose import monocular_tag_poses

ROLES = ("board", "wrist")


def _expected_points(ctx: RobotContext, bb, watch: tuple[str, ...]) -> list[np.ndarray]:
    """Where (base frame [m]) the watched tags are expected: the board's from its estimate, the wrist's from the
    arm's kinematics."""
    pts = []
    if bb.exists("/wbc/T_odom_board") and bb.get("/wbc/T_odom_board") is not None:
        T = np.linalg.inv(ctx.T_odom_base()) @ bb.get("/wbc/T_odom_board")
        pts.append(T[:3, 3])
    if "wrist" in watch and ctx.geometry is not None:
        pts.append((ctx.T_base_ee() @ ctx.geometry.T_ee_wrist)[:3, 3])
    return pts


def _expected(ctx: RobotContext, bb, watch: tuple[str, ...]) -> np.ndarray | None:
    """The watched tags' mean expected position (base frame [m]), None if none is known."""
    pts = _expected_points(ctx, bb, watch)
    return np.mean(pts, axis=0) if pts else None


def least_head_motion(current: tuple[float, float], wanted: list[tuple[float, float]],
                      zone: tuple[float, float]) -> tuple[float, float]:
    """The head angles nearest ``current`` that put every direction of ``wanted`` ((pan, tilt) that would centre
    it) within ``zone`` (pan, tilt half-widths [rad]) of the optical axis; where they cannot all fit, their middle.
    A tag the pair already sees well is left where it is: the centre is not always the best view (the stowed arm
    hides the board from one camera at some head angles from which the other sees it)."""
    out = []
    for k in (0, 1):
        first, last = min(w[k] for w in wanted), max(w[k] for w in wanted)
        at_least, at_most = last - zone[k], first + zone[k]
        if max(abs(w[k] - current[k]) for w in wanted) <= zone[k]:
            out.append(current[k])                     # every direction already in the zone: no motion (this test,
            #                                            not the clip below, decides it, so rounding cannot move it)
        elif at_least > at_most:                       # the spread exceeds the zone: centre the spread
            out.append(0.5 * (first + last))
        else:
            out.append(min(max(current[k], at_least), at_most))
    return out[0], out[1]


class VisualSearch(py_trees.behaviour.Behaviour):
    """Pan and tilt until the tags are seen (see the module docstring)."""

    def __init__(self, name: str, ctx: RobotContext, watch: tuple[str, ...] = ("board",),
                 around_estimate: bool = False, max_pan: float | None = None) -> None:
        super().__init__(name=name)
        self.ctx, self.watch, self.around = ctx, tuple(watch), around_estimate
        self.max_pan = None if max_pan is None else float(max_pan)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key("/wbc/T_odom_board", access=Access.WRITE)
        self.bb.register_key("/wbc/board_glimpse", access=Access.WRITE)
        self.bb.register_key("/wbc/board_glimpses", access=Access.WRITE)
        self._glimpses: list[Glimpse] = []
        self._hold: tuple[float, float] | None = None

    def _pattern(self) -> list[tuple[float, float]]:
        ctx, p = self.ctx, self.ctx.params
        geo = ctx.geometry
        if self.around:
            target = _expected(ctx, self.bb, self.watch)
            pan0, tilt0 = geo.aim(target) if target is not None else ctx.robot.pan_tilt()
            stops = [(pan0 + dp, tilt0 + dt) for dp in p.recovery_pans for dt in p.recovery_tilts]
        else:                                       # a sweep per tilt, outwards from the middle, to and fro
            pans = sorted(v for v in p.search_pans if self.max_pan is None or abs(v) <= self.max_pan)
            right = [v for v in pans if v <= 0.0][::-1]
            left = [v for v in pans if v > 0.0]
            stops = []
            for k, tilt in enumerate(p.search_tilts):
                order = right + left if k % 2 == 0 else left[::-1] + right[::-1]
                stops.extend((pan, tilt) for pan in order)
        return [geo.clip(*s) for s in stops]

    def initialise(self) -> None:
        if not self.around:                            # a monitor's recovery runs beside the task: not a phase
            self.ctx.phase = self.name
        if self.ctx.tracker is None or self.ctx.geometry is None:
            self._stops, self._k, self._t0 = [], 0, self.ctx.now()
            return
        self._stops = self._pattern()
        self._t0 = self.ctx.now()
        self._last_glimpse = -math.inf
        self._first_glimpse = None
        self._hold = None
        if not self.around:                            # this search's glimpses (a recovery's are not noted)
            self._glimpses = []
            self.bb.set("/wbc/board_glimpses", (), overwrite=True)
        self._k = -1
        self._arrived = None
        self.ctx.tracker.rate = SERVO_RATE
        self._next()

    def _next(self) -> None:
        self._k += 1
        self._arrived = None
        if self._k < len(self._stops):
            self.ctx.robot.command_pan_tilt(*self._stops[self._k])

    def _glimpse(self, view) -> None:
        """Note the direction (odometry-frame yaw) of a board tag seen by one camera only: where to turn the base
        if the search finds no stereo view (the stowed arm hides the board from one camera at large bearings)."""
        obs = view.reading.tags[self.ctx.tracker.pipeline.board]
        corners = obs.corners_left if obs.seen_left else obs.corners_right
        if corners is None or obs.has_pose:
            return
        cal = self.ctx.tracker.pipeline.calibration
        K = cal.K_left if obs.seen_left else cal.K_right
        u, v = np.asarray(corners, dtype=float).mean(axis=0)
        d_cam = np.linalg.solve(K, np.array([u, v, 1.0]))
        T_base_left = self.ctx.geometry.T_base_left(*view.pan_tilt)
        T = T_base_left if obs.seen_left else T_base_left @ cal.T_left_right
        d = T[:3, :3] @ d_cam
        yaw = self.ctx.robot.base_odometry()[2] + math.atan2(d[1], d[0])
        self.bb.set("/wbc/board_glimpse", yaw, overwrite=True)
        if not self.around:                            # the glimpses of the search for the board, for its approach
            pipe = self.ctx.tracker.pipeline
            fid = next(f for f in pipe.fiducials if f.name == pipe.board)
            T_odom_left = self.ctx.T_odom_base() @ T_base_left
            cands = monocular_tag_poses(cal, fid, corners, "left" if obs.seen_left else "right")
            glimpse = Glimpse(view.stamp, tuple(T_odom_left @ c.T_left_tag for c in cands))
            self._glimpses.append(glimpse)
            self.bb.set("/wbc/board_glimpses", tuple(self._glimpses), overwrite=True)
            if self._hold is None and cands and self._far(glimpse.candidates[0]):
                # a board the base will drive to: hold the head where it saw the tag, for more glimpses over a
                # longer span (the speed the drive leads by; centring it can put it behind the arm); a near one
                # is left to the sweep, whose next stops often give both cameras a view
                self._hold = tuple(view.pan_tilt)
                self.ctx.robot.command_pan_tilt(*self._hold)
        if self._first_glimpse is None:
            self._first_glimpse = self.ctx.now()
            self.ctx.event(f"{self.name}: board tag glimpsed by the {'left' if obs.seen_left else 'right'} camera "
                           f"only, {math.degrees(math.atan2(d[1], d[0])):+.0f} deg from the base's heading")

    def _far(self, T_odom_tag: np.ndarray) -> bool:
        """Whether a tag there is one :func:`wbc.executive.glimpse.approach_glimpse` would drive to (further than
        ``approach_far`` or more than ``approach_oblique`` off its normal, :func:`approach_goal`)."""
        p = self.ctx.params
        x, y, _, _ = self.ctx.robot.base_odometry()
        goal, _, _ = approach_goal(T_odom_tag @ self.ctx.board.T_tag_hole, (x, y), p.approach_range, p.approach_far,
                                   p.approach_oblique)
        return goal is not None

    def _seen(self, view) -> bool:
        if view is None or view.stamp < self._t0:
            return False
        if "board" in self.watch and view.T_base_board is None and view.stamp > self._last_glimpse:
            self._last_glimpse = view.stamp
            self._glimpse(view)
        if "board" in self.watch and view.T_base_board is None:
            return False
        return not ("wrist" in self.watch and view.T_base_wrist is None)

    def update(self) -> Status:
        ctx = self.ctx
        if ctx.tracker is None or ctx.geometry is None:
            self.feedback_message = "no vision on this robot"
            return Status.FAILURE
        view = ctx.tracker.latest
        if self._seen(view):
            if view.T_base_board is not None:
                self.bb.set("/wbc/T_odom_board", ctx.T_odom_base() @ view.T_base_board, overwrite=True)
            self.feedback_message = (f"{' and '.join(self.watch)} tag found at pan {view.pan_tilt[0]:+.2f}, "
                                     f"tilt {view.pan_tilt[1]:+.2f} rad")
            ctx.event(f"{self.name}: {self.feedback_message}")
            return Status.SUCCESS
        if self._k >= len(self._stops):
            self.feedback_message = f"{' and '.join(self.watch)} tag not seen anywhere in the search"
            ctx.event(f"{self.name}: {self.feedback_message}")
            return Status.FAILURE
        if (not self.around and self._first_glimpse is not None
                and ctx.now() - self._first_glimpse >= ctx.params.search_glimpse_patience):
            self.feedback_message = "board tag seen by one camera only"
            ctx.event(f"{self.name}: {self.feedback_message}")
            return Status.FAILURE
        if self._hold is not None:
            self.feedback_message = "holding the head on a one-camera glimpse"
            return Status.RUNNING
        target = self._stops[self._k]
        pt = ctx.robot.pan_tilt()
        now = ctx.now()
        arrival = ctx.params.search_arrival
        if self._arrived is None and abs(pt[0] - target[0]) < arrival and abs(pt[1] - target[1]) < arrival:
            self._arrived = now
        if self._arrived is not None and now - self._arrived >= ctx.params.search_dwell:
            self._next()
        self.feedback_message = f"looking at stop {self._k + 1} of {len(self._stops)}"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self.ctx.tracker is not None:
            self.ctx.tracker.rate = MONITOR_RATE


class TagsInView(py_trees.behaviour.Behaviour):
    """The keep-in-view condition (see the module docstring)."""

    def __init__(self, name: str, ctx: RobotContext, watch: tuple[str, ...] = ("board",),
                 expect: tuple[str, ...] = ("board",)) -> None:
        super().__init__(name=name)
        self.ctx, self.watch, self.expect = ctx, tuple(watch), tuple(expect)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key("/wbc/T_odom_board", access=Access.WRITE)
        self._seen = {r: -math.inf for r in ROLES}
        self._last_cmd = None
        self._started: float | None = None

    def update(self) -> Status:
        ctx = self.ctx
        if self._started is None:                       # the first tick: the expected tags count from now
            self._started = ctx.now()
            self._seen = {r: (self._started if r in self.expect else -math.inf) for r in ROLES}
        view = ctx.tracker.latest
        if view is not None:
            if view.T_base_board is not None:
                self._seen["board"] = view.stamp
                self.bb.set("/wbc/T_odom_board", ctx.T_odom_base() @ view.T_base_board, overwrite=True)
            if view.T_base_wrist is not None:
                self._seen["wrist"] = view.stamp
        now = ctx.now()
        # a tag is kept in view once it has come into view (the wrist tag, once the arm has deployed)
        active = tuple(r for r in self.watch if self._seen[r] > -math.inf)
        lost = [r for r in active if now - self._seen[r] > ctx.params.lost_after]
        if lost:
            msg = f"lost the {' and '.join(lost)} tag"
            if msg != self.feedback_message:
                ctx.event(msg)
            self.feedback_message = msg
            self._last_cmd = None
            return Status.FAILURE
        pts = _expected_points(ctx, self.bb, active)
        if pts:
            current = self._last_cmd if self._last_cmd is not None else ctx.robot.pan_tilt()
            cmd = ctx.geometry.clip(*least_head_motion(current, [ctx.geometry.aim(q) for q in pts],
                                                        ctx.params.view_zone))
            if self._last_cmd is None or max(abs(cmd[0] - self._last_cmd[0]),
                                             abs(cmd[1] - self._last_cmd[1])) > ctx.params.head_deadband:
                ctx.robot.command_pan_tilt(*cmd)
                self._last_cmd = cmd
        msg = f"{' and '.join(active)} in view"
        if self.feedback_message.startswith("lost"):
            ctx.event(f"{' and '.join(active)} tag back in view")
        self.feedback_message = msg
        return Status.SUCCESS


def keep_in_view(ctx: RobotContext, watch: tuple[str, ...], name: str = "keep in view",
                 expect: tuple[str, ...] = ("board",)) -> py_trees.behaviour.Behaviour:
    """The monitor: tags in view, else a recovery search, searching again when one finds nothing (see the module
    docstring); ``expect``: the watched tags that should be in view from the start."""
    sel = py_trees.composites.Selector(name=f"{name}: {' + '.join(watch)}", memory=False, children=[
        TagsInView(f"{' + '.join(watch)} in view", ctx, watch, expect),
        VisualSearch(f"search for the {' + '.join(watch)} tag", ctx, watch, around_estimate=True)])
    return py_trees.decorators.FailureIsRunning(name=name, child=py_trees.decorators.SuccessIsRunning(
        name=f"{name} (running)", child=sel))


__all__ = ["TagsInView", "VisualSearch", "keep_in_view", "least_head_motion"]
