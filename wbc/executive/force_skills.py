"""The force insertion's skills (SPEC 8, FI): the approach to a given rough alignment, touch the board, find the
hole, insert, check, release. Each is a :class:`MoveSkill` over one arm-only constrained move with SPEC 8's thresholds
(:class:`wbc.executive.params.InsertionConfig` ``c``; forces in the gripper (ee) frame, pushing into the board reads
F_z < 0), so the FI, VS-FI and force-insertion trees (:mod:`wbc.executive.strategies`) run the same implementation.
A move of known length times out :data:`wbc.executive.params.MOVE_TIMEOUT_MARGIN` after its nominal time.

* approach: :class:`wbc.moves.GoToPose` to the tool pose ``c.standoff`` in front of the spiral's starting point,
  plug axis along the hole's, relative to the blackboard's ``/wbc/alignment`` (T_<frame>_hole, frame): relative to
  a frame of the robot, so that the base's coarse odometry cancels out of the ee-to-hole move;
* touch: velocity along the tool's +z at ``c.touch_speed`` until F_z <= ``c.touch_force`` (hard stop
  "board_found"), at most ``travel`` [m] (completing that travel: board not found);
* find hole: :class:`wbc.moves.Spiral` in the tool's X-Y plane from the blackboard's ``/wbc/search_plan`` (start
  radius and phase), while an "=" :class:`wbc.moves.Regulator` holds F_z at ``c.contact_force`` with the rate gain
  ``c.contact_gain``; hard stop |F_xy| > ``c.hole_force`` ("hole_found": the nose dropped into a hole and caught on
  its rim while the spiral pulled on; a spiral that completes found no hole); the ee positions seen during it go to
  ``/wbc/spiral`` (for the next attempt's plan, :func:`wbc.executive.search_plan.next_search`);
* insert: push along +z until F_z <= ``c.bottom_force`` ("bottomed_out": the head bottomed out), at most
  ``c.insert_travel``; a push that ends otherwise still succeeds as a skill (the check decides), unless the move
  faulted or was halted;
* check: pull back along -z, first slowly (``c.check_slow_speed`` for ``c.check_slow_distance``: where a retained
  plug is felt, the pull's force rises at the arm's stiffness times the speed), then at ``c.pull_speed`` for the
  rest of ``c.pull_distance``. Success ("plug held") when F_z > ``c.check_force`` has held for ``c.check_hold``
  (:class:`HeldStop`: longer than a spurious reading's effect through the estimate's filters), or when the tool
  springs back along -z faster than ``c.letgo_speed`` after F_z read more than ``c.letgo_force`` (the gripper let go
  of a plug the board held: a force reading cannot move the arm, only a pull that opened the gripper releases the
  arm's deflection at once). A pull that completes means the plug came back with the gripper (failure);
* touch, insert and VS's push-through are guarded moves (:func:`wbc.executive.guarded_move.guarded`): each force
  stop is held still for ``c.confirm_window`` and confirmed, or found spurious and the move resumed; the hole search
  first holds still under the contact hold until the contact is made (:class:`ContactHeld`), then spirals;
* release: go on pulling back by ``c.release_distance``; the spring gripper lets go of the held plug (it succeeds
  when the move completes with |F_z| < :data:`wbc.executive.params.RELEASE_FORCE`, or with no pull felt over it, or
  after a felt pull that fell).
"""

from __future__ import annotations

import math

import numpy as np
from py_trees.common import Access, Status

from wbc.errors import ConfigError
from wbc.executive.context import RobotContext
from wbc.executive.guarded_move import guarded
from wbc.executive.move_request import MoveRequest
from wbc.executive.move_skill import MoveSkill, completed, stopped_by
from wbc.executive.params import (
    APPROACH_ANGLE_TOLERANCE,
    APPROACH_TIMEOUT,
    APPROACH_TURN,
    MOVE_TIMEOUT_MARGIN,
    RELEASE_FORCE,
)
from wbc.executive.search_plan import SearchPlan
from wbc.geometry.tool_pose import tool_pose_at
from wbc.moves import GoToPose, HardStop, MoveResult, MoveSample, MoveStatus, Regulator, Spiral, Velocity

#: [m] position tolerance of the move back over a spiral's start after a spiral without a find
RETURN_TOLERANCE = 0.002
#: spring-backs without a pull felt before them that the check pulls on after, at most
CHECK_RETRIES = 3
#: the check's pull-shape verdict: F_z above letgo_force this long [s] before a peak of at least CHECK_PEAK [N],
#: then CHECK_FALL [N] lower. The peak is below the check's own stop (check_force): the force estimate lags the true
#: pull, and where the true pull opened the gripper at 30 N beside a line the estimate had risen to 19.6 N (from
#: -32 N at the insertion's end) before it fell to 0
CHECK_RISE = 0.04
CHECK_PEAK = 15.0
CHECK_FALL = 8.0


def spiral_for(ctx: RobotContext, plan: SearchPlan) -> Spiral:
    c = ctx.insertion
    return Spiral(pitch=c.spiral_pitch, speed=c.spiral_speed, max_radius=c.spiral_radius,
                  start_radius=plan.start_radius, phase=plan.phase)


def plan_offset(ctx: RobotContext, plan: SearchPlan) -> tuple[float, float]:
    """(x, y) [m] in the tool's X-Y plane of the spiral's starting point from its centre: where the alignment
    waypoint moves so that the next spiral starts where its plan says."""
    return spiral_for(ctx, plan).start_offset()


def approach(ctx: RobotContext, name: str = "approach") -> MoveSkill:
    """GoToPose to the tool pose in front of the spiral's starting point (see the module docstring)."""
    c = ctx.insertion
    skill: MoveSkill

    def request() -> MoveRequest:
        T_fh, frame = skill.bb.get("/wbc/alignment")
        plan = skill.bb.get("/wbc/search_plan")
        goal = tool_pose_at(T_fh, c.standoff)
        ox, oy = plan_offset(ctx, plan)
        goal[:3, 3] += goal[:3, 0] * ox + goal[:3, 1] * oy
        prim = GoToPose(goal, max_lin_speed=c.approach_speed, max_ang_speed=APPROACH_TURN,
                        tolerance=(c.approach_tolerance, APPROACH_ANGLE_TOLERANCE), frame=frame)
        return MoveRequest(prim, timeout=APPROACH_TIMEOUT)

    skill = MoveSkill(name, ctx, request, completed("at the stand-off", "approach failed"))
    skill.bb.register_key("/wbc/alignment", access=Access.READ)
    skill.bb.register_key("/wbc/search_plan", access=Access.READ)
    return skill


def touch(ctx: RobotContext, travel: float | None = None, name: str = "touch") -> MoveSkill:
    """Forward until the board is felt (see the module docstring); ``travel`` [m] default standoff + margin."""
    c = ctx.insertion
    dist = travel if travel is not None else c.standoff + c.touch_margin
    return guarded(ctx, name, c.touch_speed, dist, c.touch_force, "board_found",
                   stopped_by("board_found", "board found", "board not found"))


def find_hole(ctx: RobotContext, name: str = "find_hole") -> MoveSkill:
    """Make contact, then spiral under the contact hold until the nose catches in a hole (see the module docstring):
    first the arm holds still under the hold until |F_z - ``c.contact_force``| <= ``c.contact_tolerance`` has held
    for ``c.contact_settle`` [s] (:class:`ContactHeld`, "contact_made"; not within ``c.contact_timeout`` [s]: the
    skill fails, "no contact"), so that a touch that ended short of the board cannot waste the spiral. A spiral that
    completes without a find moves the tool back over its start and ``c.standoff`` off the board, then fails ("hole
    not found"): at the spiral's far turns the gripper can hide the board's tag from the cameras (beside a line, from
    both at every head angle, in 3 of 40 trials), and the next attempt's servo cannot start without it."""
    c = ctx.insertion
    hold = Regulator("force", "z", "=", c.contact_force, gain=c.contact_gain, tolerance=c.contact_tolerance,
                     name="contact_hold")
    found = HardStop.until("force", "xy", ">", c.hole_force, name="hole_found")
    positions: list[np.ndarray] = []
    state: dict = {"stage": "contact"}
    skill: MoveSkill

    def log(s: MoveSample) -> None:
        positions.append(s.T_world_ee[:3, 3].copy())

    def spiral_request() -> MoveRequest:
        positions.clear()
        spiral = spiral_for(ctx, skill.bb.get("/wbc/search_plan"))
        state["spiral"] = spiral
        return MoveRequest(spiral, [hold, found], timeout=spiral.duration + MOVE_TIMEOUT_MARGIN, on_tick=log,
                           contact=True)

    def return_request() -> MoveRequest:
        # back over the spiral's start and off the board, in the tool's frame (the board's moving frame on a line)
        R = state["R_end"]
        goal = np.eye(4)
        goal[:3, 3] = R.T @ (state["p_start"] - state["p_end"])
        goal[2, 3] -= c.standoff
        prim = GoToPose(goal, max_lin_speed=c.approach_speed, max_ang_speed=APPROACH_TURN,
                        tolerance=(RETURN_TOLERANCE, APPROACH_ANGLE_TOLERANCE), frame="ee")
        return MoveRequest(prim, timeout=APPROACH_TIMEOUT, contact=True)

    def request() -> MoveRequest:
        if skill.status != Status.RUNNING:          # a new search (not a restart after a halt)
            state["stage"] = "contact"
        if state["stage"] == "spiral":
            return spiral_request()
        if state["stage"] == "return":
            return return_request()
        made = ContactHeld(c.contact_force, c.contact_tolerance, c.contact_settle)
        return MoveRequest(Velocity(np.zeros(6), duration=c.contact_timeout), [hold, made],
                           timeout=c.contact_timeout + MOVE_TIMEOUT_MARGIN, contact=True)

    def judge(res: MoveResult):
        if state["stage"] == "return":          # the skill's verdict (the spiral's own record said why)
            return False, "hole not found", None
        if state["stage"] == "contact":
            e = res.event("contact_made")
            if e is not None:
                return True, (f"contact made (F_z within {c.contact_tolerance:g} N of {c.contact_force:g} N for "
                              f"{1e3 * c.contact_settle:.0f} ms, after {res.duration:.2f} s): searching"), None
            return False, f"no contact in {c.contact_timeout:g} s (F_z {float(res.end_wrench[2]):+.1f} N)", None
        for e in res.ended_by:
            if e.name == "hole_found":
                return True, "hole found", float(e.value)
        if res.completed:
            return False, "the spiral ended without a find: back over its start, off the board", None
        return False, f"search ended: {res.status.value}", None

    def keep(res: MoveResult, ok: bool) -> None:
        if state["stage"] != "spiral":
            return
        spiral = state["spiral"]
        center = spiral.center_world
        axes = res.T_start[:3, :2].copy()
        pos = np.array(positions) if positions else None
        info = {"positions": pos, "center": center, "axes": axes, "found": ok}
        if pos is not None:
            rel = (pos - center) @ axes
            info["radius_reached"] = float(np.max(np.hypot(rel[:, 0], rel[:, 1])))
            info["radius_end"] = float(math.hypot(rel[-1, 0], rel[-1, 1]))
        skill.bb.set("/wbc/spiral", info, overwrite=True)

    def then(res: MoveResult, ok: bool) -> MoveRequest | None:
        if state["stage"] == "contact" and ok:
            state["stage"] = "spiral"
            return spiral_request()
        if state["stage"] == "spiral" and not ok and res.completed:
            # the logged samples share one frame (the board's moving frame on a line)
            start, end = (positions[0], positions[-1]) if positions else (res.T_start[:3, 3], res.T_end[:3, 3])
            state.update(stage="return", p_start=start.copy(), p_end=end.copy(), R_end=res.T_end[:3, :3].copy())
            return return_request()
        return None

    skill = MoveSkill(name, ctx, request, judge, on_result=keep, then=then)
    skill.bb.register_key("/wbc/search_plan", access=Access.READ)
    skill.bb.register_key("/wbc/spiral", access=Access.WRITE)
    return skill


def insert(ctx: RobotContext, name: str = "insert") -> MoveSkill:
    """Push until the head bottoms out (see the module docstring)."""
    c = ctx.insertion

    def judge(res: MoveResult):
        for e in res.ended_by:
            if e.name == "bottomed_out":
                return True, "plug inserted", float(e.value)
        return res.status not in (MoveStatus.FAULTED, MoveStatus.HALTED), "no bottom-out", None

    return guarded(ctx, name, c.insert_speed, c.insert_travel, c.bottom_force, "bottomed_out", judge,
                   probe=c.insert_probe)


def push_through(ctx: RobotContext, stop_force: float, travel: float, name: str = "push_through") -> MoveSkill:
    """VS's last waypoint: along the tool's axis to ``travel`` [m] ahead (beyond the surface), stopped when F_z
    reaches ``stop_force`` [N] (negative: pushing); success either way unless the move faulted (the check or the
    force search that follows decides)."""

    def judge(res: MoveResult):
        for e in res.ended_by:
            if e.name == "pushed":
                return True, f"stopped at {e.value:.1f} N", float(e.value)
        ok = res.status not in (MoveStatus.FAULTED, MoveStatus.HALTED)
        return ok, "reached the waypoint beyond the hole" if res.completed else res.message, None

    return guarded(ctx, name, ctx.params.through_speed, travel, stop_force, "pushed", judge)


class HeldStop(HardStop):
    """A debounced :class:`wbc.moves.HardStop`: the move halts once the value has stayed outside the envelope for
    ``hold`` [s] without a break (each control tick's sample inside the envelope starts the count again), so that
    a reading shorter than ``hold`` cannot end it. A fresh instance per move (it keeps the time the value left)."""

    def __init__(self, quantity: str, axes, relation: str, bound: float, *, hold: float, **kwargs) -> None:
        super().__init__(quantity, axes, relation, bound, **kwargs)
        if not (isinstance(hold, (int, float)) and math.isfinite(hold) and hold >= 0.0):
            raise ConfigError(f"hold must be a non-negative time [s]; got {hold!r}")
        self.hold = float(hold)
        self._t = 0.0
        self._since: float | None = None

    @classmethod
    def until_held(cls, quantity: str, axes, relation: str, bound: float, hold: float, **kwargs) -> HeldStop:
        """As :meth:`HardStop.until` ("stop when ``value <relation> bound``"), held for ``hold`` [s]."""
        stop = HardStop.until(quantity, axes, relation, bound, **kwargs)
        return cls(quantity, axes, stop.relation, stop.bound, hold=hold, frame=stop.frame, name=stop.name)

    def measure(self, sample: MoveSample) -> float:
        self._t = float(sample.t)
        return super().measure(sample)

    def satisfied(self, value: float) -> bool:
        if super().satisfied(value):
            self._since = None
            return True
        if self._since is None:
            self._since = self._t
        return self._t - self._since < self.hold - 1e-9


class ContactHeld(HeldStop):
    """A :class:`HeldStop` on the contact hold's error: halts the move once |F_z - ``target``| <= ``band`` [N] has
    held for ``hold`` [s] ("contact_made"; its value is the error |F_z - target| [N])."""

    def __init__(self, target: float, band: float, hold: float, name: str = "contact_made") -> None:
        super().__init__("force", "z", ">", band, hold=hold, name=name)
        self.target = float(target)

    def measure(self, sample: MoveSample) -> float:
        return abs(super().measure(sample) - self.target)


def pull_shape(state: dict, t: float, f: float, letgo_force: float) -> None:
    """One force reading ``f`` [N] (F_z, pulling > 0) at ``t`` [s] into the check's pull-shape verdict, kept in
    ``state`` (keys ``peak`` (start at -inf), ``t_peak``, ``above`` (None), ``fell`` (False)): ``fell`` turns True once
    F_z has stayed above ``letgo_force`` for :data:`CHECK_RISE` [s] before a peak of at least :data:`CHECK_PEAK` and
    has since fallen :data:`CHECK_FALL` below that peak (:func:`check`)."""
    if f > state["peak"]:
        state["peak"], state["t_peak"] = f, t
    if f > letgo_force:
        state["above"] = state["above"] if state["above"] is not None else t
    elif state["peak"] < CHECK_PEAK:
        state["above"] = None
    if (state["peak"] >= CHECK_PEAK and state["above"] is not None
            and state["t_peak"] - state["above"] >= CHECK_RISE and f <= state["peak"] - CHECK_FALL):
        state["fell"] = True


def check(ctx: RobotContext, name: str = "check") -> MoveSkill:
    """Pull back and judge whether the board held the plug (see the module docstring): at ``c.check_slow_speed``
    for ``c.check_slow_distance`` (and again, as long as F_z still reads below -``c.letgo_force`` at its end: the
    tool still pressing the plug in), then at ``c.pull_speed`` for the rest of ``c.pull_distance``; each part stops on
    F_z > ``c.check_force`` held for ``c.check_hold`` ("plug_held") or on the tool springing back along -z faster
    than ``c.letgo_speed`` ("let_go"). A spring-back counts as the gripper letting go of a held plug when F_z read
    more than ``c.letgo_force`` earlier in the check; otherwise it is logged and the pull goes on (at most
    :data:`CHECK_RETRIES` times). The pull's own shape counts too: F_z above ``c.letgo_force`` for
    :data:`CHECK_RISE` [s] up to a peak of :data:`CHECK_PEAK` [N] or more, then fallen by :data:`CHECK_FALL` [N],
    is a plug the board held until the gripper's spring opened (the fins push a plug that is not retained out of its
    hole: nothing else pulls back that hard). It matters where the arm is stiff along the tool's axis (reaching
    sideways beside a moving line): there the pull's force can pass the gripper's 30 N before the estimate has held
    above ``c.check_force`` for ``c.check_hold``, and the tool springs back too little to read as a spring-back."""
    c = ctx.insertion
    state = {"stage": "slow", "left": c.pull_distance, "slow_end": c.pull_distance - c.check_slow_distance,
             "peak": -math.inf, "retries": 0, "above": None, "fell": False}

    def log(s: MoveSample) -> None:
        pull_shape(state, float(s.t), float(s.wrench_ee[2]), c.letgo_force)

    def request() -> MoveRequest:
        if skill.status != Status.RUNNING:          # a new check (not a restart after a halt, nor the next stage)
            state.update(stage="slow", left=c.pull_distance, slow_end=c.pull_distance - c.check_slow_distance,
                         peak=-math.inf, retries=0, above=None, fell=False)
        slow = state["stage"] == "slow"
        speed = c.check_slow_speed if slow else c.pull_speed
        if slow and ctx.follower is not None:         # beside a line the arm reaches sideways, stiffer along the
            speed *= ctx.params.line_check_slowdown     # tool's axis: the pull's force rises twice as fast
        distance = max(state["left"] - state["slow_end"] if slow else state["left"], 1e-3)
        held = HeldStop.until_held("force", "z", ">", c.check_force, c.check_hold, name="plug_held")
        let_go = HardStop.until("velocity", "z", "<", -c.letgo_speed, name="let_go")
        return MoveRequest(Velocity([0, 0, -speed, 0, 0, 0], distance=distance), [held, let_go],
                           timeout=distance / speed + MOVE_TIMEOUT_MARGIN, on_tick=log, contact=True,
                           yields_across=True)

    def judge(res: MoveResult):
        for e in res.ended_by:
            if e.name == "plug_held":
                return True, "plug held", float(e.value)
        for e in res.ended_by:
            if e.name == "let_go" and state["peak"] > c.letgo_force:
                return True, "plug held: the gripper let go", state["peak"]
        if state["fell"]:
            return True, (f"plug held: the gripper let go (the pull rose to {state['peak']:+.1f} N and fell)"), \
                state["peak"]
        if state["stage"] == "slow" and res.completed:
            return True, "felt nothing yet: pulling on", None
        return False, "plug came back", None

    def then(res: MoveResult, ok: bool) -> MoveRequest | None:
        state["left"] -= float(max(0.0, -res.displacement @ res.T_start[:3, 2]))
        names = {e.name for e in res.ended_by}
        if "plug_held" in names or ("let_go" in names and ok) or (ok and state["fell"]):
            if "let_go" in names:
                ctx.event(f"{name}: the tool sprang back after F_z {state['peak']:+.1f} N: the gripper let go of "
                          "a held plug")
            return None
        if "let_go" in names and state["left"] > 1e-3 and state["retries"] < CHECK_RETRIES:
            state["retries"] += 1
            ctx.event(f"{name}: the tool moved back fast with no pull felt (F_z at most {state['peak']:+.1f} N); "
                      f"pulling on ({1e3 * state['left']:.0f} mm left)")
            return request()
        if state["stage"] == "slow" and ok and state["left"] > 1e-3:
            pressed = 0.0 if res.end_wrench is None else float(res.end_wrench[2])
            if pressed < -c.letgo_force and state["left"] > c.check_slow_distance:
                # the tool still presses the plug in (the board beside a line crept towards it): the slow pull has
                # only unloaded it, and a fast one from here would open the gripper before the estimate saw the pull
                state["slow_end"] = max(0.0, state["left"] - c.check_slow_distance)
                ctx.event(f"{name}: still pressing (F_z {pressed:+.1f} N): pulling on slowly")
                return request()
            state["stage"] = "fast"
            return request()
        return None

    skill = MoveSkill(name, ctx, request, judge, then=then)
    return skill


def release(ctx: RobotContext, name: str = "release") -> MoveSkill:
    """Pull on after a passed check until the gripper has let go (see the module docstring): judged let go when the
    pull completes with |F_z| < :data:`RELEASE_FORCE` or without F_z ever reaching :data:`RELEASE_PEAK` (nothing held
    on over the whole travel), or when the pull was felt (F_z rose to
    :data:`RELEASE_PEAK` or more during it) and has since fallen by :data:`RELEASE_DROP` or more (the gripper's
    spring opened; the estimate at the end can still carry a few newtons of the arm's own friction)."""
    c = ctx.insertion
    state = {"peak": -math.inf}

    def log(s: MoveSample) -> None:
        state["peak"] = max(state["peak"], float(s.wrench_ee[2]))

    def request() -> MoveRequest:
        state["peak"] = -math.inf
        return MoveRequest(Velocity([0, 0, -c.release_speed, 0, 0, 0], distance=c.release_distance),
                           timeout=c.release_distance / c.release_speed + MOVE_TIMEOUT_MARGIN, on_tick=log,
                           contact=True, yields_across=True)

    def judge(res: MoveResult):
        end, peak = float(res.end_wrench[2]), state["peak"]
        if res.completed and abs(end) < RELEASE_FORCE:
            return True, "gripper let go", None
        if res.completed and peak < RELEASE_PEAK:
            # a plug the board holds, still in the gripper, pulls past the gripper's 30 N within a millimetre of
            # this travel: a whole pull under RELEASE_PEAK held nothing (the end reading is the estimate's offset
            # while the arm moves, 8-12 N measured beside a line)
            return True, f"gripper let go (no pull felt: F_z at most {peak:+.1f} N over the pull)", None
        if res.completed and peak >= RELEASE_PEAK and peak - end >= RELEASE_DROP:
            return True, f"gripper let go (the pull fell from {peak:.1f} to {end:.1f} N)", None
        return False, "gripper still pulled", None

    return MoveSkill(name, ctx, request, judge)


#: the release's pull counts as felt from this F_z [N] on, and as let go once it has fallen by RELEASE_DROP [N]
RELEASE_PEAK = 15.0
RELEASE_DROP = 10.0


__all__ = ["CHECK_FALL", "CHECK_PEAK", "CHECK_RETRIES", "CHECK_RISE", "RELEASE_DROP", "RELEASE_PEAK",
           "RETURN_TOLERANCE", "ContactHeld", "HeldStop", "approach", "check", "find_hole", "insert", "plan_offset",
           "pull_shape", "push_through", "release", "spiral_for", "touch"]
