"""Force insertion (SPEC 8 "FI"): touch the board, spiral for the hole under a contact-force hold, push the plug home,
and check that it held; retried from a shifted search when the check fails.

:class:`ForceInsertion` runs the strategy over the robot interface only (boundary 1 of DESIGN.md): it is given a rough
alignment, T_<frame>_hole, the pose of the hole in a frame of the robot (``config.alignment_frame``, the base by
default: what a visual servo or, until vision exists, the simulation's ground truth provides; board axes, z out of the
surface towards the robot), and runs the force insertion's skills (:mod:`wbc.executive.force_skills`, the same the FI
and VS-FI trees run), each one arm-only constrained move. One attempt:

1. **approach**: :class:`wbc.moves.GoToPose` to the tool pose ``standoff`` in front of the spiral's starting point,
   plug axis along the hole's (the ee's z into the board), relative to the alignment frame (so that the base's coarse
   odometry cancels out of the ee-to-hole move);
2. **touch** (board found): :class:`wbc.moves.Velocity` along the ee's +z at ``touch_speed`` until F_z <= -12 N
   (hard limit), at most ``standoff + touch_margin`` of travel (completing that travel = board not found);
3. **find hole**: :class:`wbc.moves.Spiral` in the ee's X-Y plane (pitch ``spiral_pitch``, speed ``spiral_speed``,
   out to ``spiral_radius``) while an "=" regulator holds F_z at -14 N with the gain 0.0015 m/(N s) (the rate form
   of the force law, :mod:`wbc.moves.regulator`); hard limit |F_xy| > 20 N: the plug's nose dropped into a hole and
   caught on its rim while the spiral pulled on; a spiral that completes found no hole;
4. **insert** (plug inserted): Velocity along +z at ``insert_speed`` until F_z <= -40 N (the head bottomed out), at
   most ``insert_travel``;
5. **check**: Velocity along -z at ``pull_speed`` for ``pull_distance``, with the hard limit F_z > +20 N: that stop
   means the plug held in the board (success); a pull that completes means the plug came back with the gripper
   (failure).

After a passed check a **release** move goes on pulling back (``release_distance``): the spring gripper lets go of the
held plug (in the plant at a 30 N pull) and the tool comes away. Every move carries the 60 N force safety limit.

Retries (SPEC 9: "re-spawn the insertion ... with the alignment waypoint shifted so that the next spiral explores a
different part of the board, using the end-effector poses seen during the last spiral"), up to ``max_attempts`` (3):
the measured ee positions of the last spiral, taken about its centre in its own plane, give the radius it reached
and where it ended. If the spiral found something but the check failed, the next spiral resumes one pitch inside the
radius where the last one stopped, turned by half a turn (its turns lie between the last one's: it crosses the
neighbourhood of the false or jammed find along new chords and then covers the rest of the disc). If the spiral
swept the whole disc without a find, the next one sweeps it again turned by half a turn (its path runs half a pitch
from the last one's everywhere; a third attempt turns by a quarter). If the board was not touched, the attempt is
repeated as it was. A move that faults or is halted (the arm's safety, a controller failure) ends the insertion.

The spiral's defaults (pitch 3 mm at 50 mm/s out to 25 mm): the nose drops into the hole only where the path passes
within about 1.5-2 mm of its axis, so the pitch keeps every point of the disc within 1.5 mm of the path; the radius
covers a 20 mm alignment error and stays short of the neighbouring holes 50 mm away. The measurements behind the
choice are in the README ("The force insertion alone").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from wbc.errors import ConfigError
from wbc.geometry.pose_error import check_target
from wbc.geometry.tool_pose import tool_pose_at  # noqa: F401 (re-exported: the strategies' public helper)
from wbc.model.robot_model import RobotModel
from wbc.moves import MoveResult, MoveStatus
from wbc.moves.conditions import MoveSample
from wbc.robot_interface import RobotInterface

#: phases of one attempt, in order (a failed phase ends the attempt), and the release after a passed check
PHASES = ("approach", "touch", "find_hole", "insert", "check")
RELEASE = "release"


@dataclass(frozen=True)
class InsertionConfig:
    """Thresholds (SPEC 8's table; forces [N] in the gripper (ee) frame, pushing into the board reads F_z < 0) and
    motion parameters (SI units) of :class:`ForceInsertion` (see the module docstring)."""

    touch_force: float = -12.0          # touch stops when F_z <= this
    contact_force: float = -14.0        # F_z the regulator holds during the spiral
    contact_gain: float = 0.0015        # [m/(N s)] the regulator's rate gain
    contact_tolerance: float = 2.0      # [N] band the "=" regulator counts as met (it acts regardless)
    hole_force: float = 20.0            # find-hole stops when |F_xy| > this
    bottom_force: float = -40.0         # insert stops when F_z <= this
    check_force: float = 20.0           # the check's pull stops (plug held) when F_z > this
    safety_force: float = 60.0          # |F| hard limit on every move
    standoff: float = 0.010             # [m] tip to surface at the end of the approach
    approach_speed: float = 0.10        # [m/s]
    approach_tolerance: float = 0.0005  # [m] (and 0.5 deg)
    touch_speed: float = 0.02           # [m/s]
    touch_margin: float = 0.015         # [m] travel beyond the standoff before "board not found"
    spiral_pitch: float = 0.003         # [m]
    spiral_speed: float = 0.05          # [m/s]
    spiral_radius: float = 0.025        # [m]
    insert_speed: float = 0.02          # [m/s]
    insert_travel: float = 0.035        # [m] at most (the plug's tip bottoms out 26 mm deep)
    pull_speed: float = 0.02            # [m/s]
    pull_distance: float = 0.03         # [m]
    release_speed: float = 0.02         # [m/s]
    release_distance: float = 0.02      # [m]
    max_attempts: int = 3
    alignment_frame: str = "base"       # frame of the robot model the rough alignment is given in

    def validate(self) -> None:
        """Raise :class:`wbc.ConfigError` naming the first bad field."""
        for name in ("contact_gain", "contact_tolerance", "hole_force", "check_force", "safety_force", "standoff",
                     "approach_speed", "approach_tolerance", "touch_speed", "touch_margin", "spiral_pitch",
                     "spiral_speed", "spiral_radius", "insert_speed", "insert_travel", "pull_speed", "pull_distance",
                     "release_speed", "release_distance"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0.0):
                raise ConfigError(f"InsertionConfig.{name} must be a positive finite number; got {v!r}")
        for name in ("touch_force", "contact_force", "bottom_force"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v < 0.0):
                raise ConfigError(f"InsertionConfig.{name} must be a negative force [N] (pushing into the board "
                                  f"reads F_z < 0); got {v!r}")
        if not (self.bottom_force < self.contact_force and -self.bottom_force < self.safety_force):
            raise ConfigError(f"need safety_force > |bottom_force| and bottom_force < contact_force; got "
                              f"{self.safety_force}, {self.bottom_force}, {self.contact_force}")
        if isinstance(self.max_attempts, bool) or not isinstance(self.max_attempts, int) or self.max_attempts < 1:
            raise ConfigError(f"InsertionConfig.max_attempts must be a positive integer; got {self.max_attempts!r}")
        if not isinstance(self.alignment_frame, str) or not self.alignment_frame:
            raise ConfigError(f"InsertionConfig.alignment_frame must name a frame; got {self.alignment_frame!r}")

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class PhaseOutcome:
    """One move of an attempt: ``name`` (one of :data:`PHASES` or "release"), the move's ``status``
    (:class:`wbc.moves.MoveStatus` value), ``ok`` (the phase did what the strategy needed), a ``label`` ("board
    found", "hole not found", ...), robot times [s] ``t_start``/``t_end``, ``value`` the reading of the constraint
    that ended it (None if none did), ``force`` the estimated force (F_x, F_y, F_z) [N] in the ee's axes at its end,
    ``distance`` [m] the ee's net displacement, ``message``."""

    name: str
    status: str
    ok: bool
    label: str
    t_start: float
    t_end: float
    value: float | None
    force: list[float]
    distance: float
    message: str

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    def to_dict(self) -> dict:
        d = asdict(self)
        d["duration"] = self.duration
        return d


@dataclass
class AttemptResult:
    """One attempt: ``index`` (1-based), its ``phases`` in order, its ``outcome`` (the label of the phase that ended it:
    "plug held" for a passed check), ``check_passed``, robot times [s], the ``spiral`` it ran (start radius and phase,
    the radius reached [m]) and ``events``: robot times [s] of "board_found", "hole_found", "plug_inserted" and
    "check" (those that happened)."""

    index: int
    phases: list[PhaseOutcome]
    outcome: str
    check_passed: bool
    t_start: float
    t_end: float
    spiral: dict = field(default_factory=dict)
    events: dict = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    def phase(self, name: str) -> PhaseOutcome | None:
        for p in self.phases:
            if p.name == name:
                return p
        return None

    def to_dict(self) -> dict:
        return {"index": self.index, "outcome": self.outcome, "check_passed": self.check_passed,
                "t_start": self.t_start, "t_end": self.t_end, "duration": self.duration, "spiral": self.spiral,
                "events": self.events, "phases": [p.to_dict() for p in self.phases]}


@dataclass
class ForceTrace:
    """The estimated force over the insertion, one row per control tick: ``t`` (N,) [s], ``force`` (N, 3) [N] in the
    ee's axes, ``phase`` (N,) index into :data:`PHASES` + ("release",), ``attempt`` (N,) 1-based; ``true_force``
    (N, 3), the wrist sensor's ground truth when a simulation recorded it (else None)."""

    t: np.ndarray
    force: np.ndarray
    phase: np.ndarray
    attempt: np.ndarray
    true_force: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.t)

    def to_dict(self) -> dict:
        d = {"t": self.t.tolist(), "force": self.force.tolist(), "phase": self.phase.tolist(),
             "attempt": self.attempt.tolist(), "phases": list(PHASES) + [RELEASE]}
        if self.true_force is not None:
            d["true_force"] = self.true_force.tolist()
        return d


@dataclass
class InsertionResult:
    """The outcome of one force insertion, as the robot knows it (no ground truth: the trial's record,
    :class:`wbc.trials.insertion_trial.InsertionTrialResult`, adds the hole the plug is really in).

    ``success``: the check passed (the robot cannot tell a neighbouring hole from the target); ``check_passed`` the
    last attempt's check stopped on +20 N; ``attempts`` run; ``sim_time_s`` [s] of robot time from the start of the
    first approach to the end of the last attempt (the release excluded: ``release_time_s``); ``attempt_results``
    with their phases; ``trace`` the force trace (None unless recorded); ``aborted`` a message if a move faulted or
    was halted; ``released`` whether the gripper let go after a passed check.
    """

    success: bool
    check_passed: bool
    attempts: int
    sim_time_s: float
    attempt_results: list[AttemptResult]
    config: dict
    release_time_s: float = 0.0
    released: bool | None = None
    aborted: str | None = None
    trace: ForceTrace | None = None

    @property
    def events(self) -> list[tuple[float, str, int]]:
        """(robot time [s], event name, attempt) of every attempt's board found, hole found, plug inserted, check."""
        out = []
        for a in self.attempt_results:
            out.extend((t, name, a.index) for name, t in a.events.items())
        return sorted(out)

    def to_dict(self, trace: bool = False) -> dict:
        """JSON-ready dict; ``trace=True`` adds the force trace."""
        d = {"success": self.success, "check_passed": self.check_passed, "attempts": self.attempts,
             "sim_time_s": self.sim_time_s, "release_time_s": self.release_time_s, "released": self.released,
             "aborted": self.aborted, "config": self.config,
             "attempt_results": [a.to_dict() for a in self.attempt_results]}
        if trace and self.trace is not None:
            d["trace"] = self.trace.to_dict()
        return d


# ================================================================================ geometry
@dataclass
class SearchPlan:
    """Where an attempt's spiral starts: ``start_radius`` [m] and ``phase`` [rad] of a spiral about the alignment's
    point (:class:`wbc.moves.Spiral`), and why (``reason``)."""

    start_radius: float = 0.0
    phase: float = 0.0
    reason: str = "first attempt: a spiral from the rough alignment"


def next_search(plan: SearchPlan, attempt: AttemptResult, positions: np.ndarray | None, center: np.ndarray | None,
                axes: np.ndarray | None, config: InsertionConfig) -> SearchPlan:
    """The next attempt's spiral from the last one's outcome and the ee positions seen during it (module
    docstring): ``positions`` (N, 3) world [m], ``center`` (3,) the spiral's centre and ``axes`` (3, 2) its plane's
    x and y directions (None if no spiral ran)."""
    pitch, R = config.spiral_pitch, config.spiral_radius
    if positions is None or len(positions) == 0 or center is None:
        return SearchPlan(plan.start_radius, plan.phase, "repeat: the last attempt did not reach the search")
    rel = (positions - center) @ axes
    r_seen = float(np.max(np.hypot(rel[:, 0], rel[:, 1])))
    r_end = float(math.hypot(rel[-1, 0], rel[-1, 1]))
    turned = plan.phase + (math.pi if attempt.index % 2 == 1 else math.pi / 2.0)
    if attempt.phase("find_hole") is not None and attempt.phase("find_hole").ok:
        r0 = min(max(0.0, r_end - pitch), R - pitch)
        return SearchPlan(r0, turned, f"the find at r = {r_end * 1e3:.1f} mm did not hold: resume from "
                                      f"r = {r0 * 1e3:.1f} mm, turned half a turn")
    if r_seen >= R - pitch:
        return SearchPlan(0.0, turned, f"the spiral swept to r = {r_seen * 1e3:.1f} mm without a find: sweep "
                                       "again between its turns")
    r0 = min(max(0.0, r_end - pitch), R - pitch)
    return SearchPlan(r0, plan.phase, f"the spiral stopped at r = {r_end * 1e3:.1f} mm: resume from "
                                      f"r = {r0 * 1e3:.1f} mm")


# ================================================================================ the strategy
class ForceInsertion:
    """SPEC 8's force insertion over a robot from a given rough alignment (see the module docstring).

    ``model``: the controller's :class:`wbc.RobotModel` (with a base, for the base-frame alignment); ``controller``:
    an arm-only controller over it (:func:`wbc.moves.make_controller`: the QP controller with the base locked, or
    RMRC with ``lock_base=True``); ``config``: :class:`InsertionConfig`.

    It runs the same skills as the FI and VS-FI trees (:mod:`wbc.executive.force_skills`, one implementation): the
    tree attempts(approach -> touch -> find hole -> insert -> check), then release, ticked by
    :class:`wbc.executive.Executive` in robot time.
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

    def tree(self, ctx):
        """The insertion's tree over a :class:`wbc.executive.RobotContext`."""
        import py_trees

        from wbc.executive import Attempts
        from wbc.executive import force_skills as fs

        attempt = py_trees.composites.Sequence(name="FI attempt", memory=True, children=[
            fs.approach(ctx), fs.touch(ctx), fs.find_hole(ctx), fs.insert(ctx), fs.check(ctx)])
        return py_trees.composites.Sequence(name="force insertion", memory=True, children=[
            Attempts(attempt, ctx, max_attempts=self.config.max_attempts), fs.release(ctx)])

    def run(self, robot: RobotInterface, T_frame_hole: np.ndarray, *, record: bool = True,
            on_tick: Callable[[MoveSample], None] | None = None) -> InsertionResult:
        """Run the insertion on ``robot`` from the rough alignment ``T_frame_hole`` (4, 4), the hole's pose in
        ``config.alignment_frame`` (board axes, z out of the surface). ``record``: keep the force trace;
        ``on_tick``: called after every control tick of a move with its sample (e.g. to log ground truth)."""
        from wbc.executive import Executive, RobotContext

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
        ex = Executive(ctx, self.tree(ctx), max_sim_time=c.max_attempts * 60.0 + 30.0)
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


def res_force(res: MoveResult) -> np.ndarray:
    """(3,) the estimated force [N] in the ee's axes at the end of a move (its last sample)."""
    return np.asarray(res.end_wrench[:3], dtype=float)


__all__ = ["PHASES", "RELEASE", "AttemptResult", "ForceInsertion", "ForceTrace", "InsertionConfig",
           "InsertionResult", "PhaseOutcome", "SearchPlan", "next_search", "tool_pose_at"]
