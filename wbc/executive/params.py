"""The executive's parameters, in one place: :class:`StrategyParams` (the visual servo, the set-up moves, the head,
the skills' fault handling) and :class:`InsertionConfig` (SPEC 8's force-insertion thresholds and motions), plus the
few fixed numbers the skills share (module constants, SI units). The force safety limit is the moves' own
(:data:`wbc.moves.SAFETY_FORCE`), read here, not restated.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from wbc.errors import ConfigError
from wbc.moves import SAFETY_FORCE

#: [s] a move of known length or duration times out this long after its nominal time
MOVE_TIMEOUT_MARGIN = 2.0
#: [rad/s] the approach's turn rate limit
APPROACH_TURN = 0.5
#: [rad] the approach's angle tolerance (the distance tolerance is InsertionConfig.approach_tolerance)
APPROACH_ANGLE_TOLERANCE = math.radians(0.5)
#: [s] the approach's timeout
APPROACH_TIMEOUT = 10.0
#: [N] the release has let go when |F_z| is below this at its end
RELEASE_FORCE = 5.0
#: [s] of robot time :class:`wbc.ForceInsertion` allows per attempt before it stops the run
ATTEMPT_TIME = 60.0
#: [s] of robot time it allows once more, for the release
RELEASE_TIME = 30.0
#: [s] a guarded move's stop is judged on the mean F_z over this last part of its confirmation window
CONFIRM_TAIL = 0.010


def _number(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


@dataclass
class StrategyParams:
    """SPEC 8's visual-servo numbers, the set-up moves, the head and the skills' fault handling (SI units; angles
    [rad]).

    Waypoints are tool poses relative to the board's tag (:meth:`TaskBoard.tool_waypoint`): ``far_standoff`` 7 cm
    from the surface (tolerance ``far_tolerance`` 3 cm, base and arm; FI, whose spiral starts from it, also needs
    its part across the board within ``fi_lateral_tolerance``, so that the spiral meets the target hole before a
    neighbour ``hole_spacing`` away), ``near_standoff`` 2 cm (``near_tolerance``
    1 cm, arm only), ``through_depth`` beyond the surface for VS's push through the hole at ``through_speed``;
    ``angle_tolerance`` 5 deg on each of roll, pitch and yaw; the PID gains ``kp`` 0.7 (SPEC), ``kd``, ``ki`` (the
    source gives none: 0); ``servo_speed`` / ``servo_speed_whole`` [m/s] and ``servo_turn`` [rad/s] the speed
    limits of each servo step, ``servo_step_tolerance`` (distance [m], angle [rad]) and ``servo_step_timeout`` [s]
    its move's; ``hold_time`` [s] without a usable reading before the servo stops the arm, ``lost_time`` [s] before
    it fails; ``servo_timeout`` [s] for a whole servo. VF (:class:`wbc.executive.vision_force.VisionForceServo`):
    the spiral takes over when the plug has not dropped in within ``vf_timeout`` [s] (about what the spiral itself
    takes to find the hole: 1.24 s on average over VS-FI's 30 varied compare trials) or the tool has slid
    ``vf_travel`` [m] (a hole's spacing is 50 mm: well short of a neighbour); servo steps at ``vf_speed`` [m/s],
    the spiral's own speed under the same contact (at 0.02 m/s the steps, not vision, set the pace: a 5 mm error
    closed at kp 0.7 per 67 ms reading asks for 0.05 m/s).

    Drive-up: ``park_distance`` [m] from the hole to the base's origin along the board's normal, ``readings``
    averaged first (each averaging bounded by ``averaging_timeout`` [s]; one still short of ``readings`` after
    ``averaging_settle`` [s] settles for the readings it has, :class:`wbc.executive.drive_up.AverageBoardPose`),
    ``park_tolerance`` (distance [m], angle
    [rad]) beyond which the park is refined from near readings, ``drive_speed`` [m/s], ``drive_turn`` [rad/s],
    ``drive_tolerance`` (distance [m], angle [rad]) of every base drive, timed out ``drive_timeout_margin`` [s]
    after the path's own time at those peak speeds (1.875 L / v for a length or angle L: the quintic blend's peak,
    :data:`wbc.moves.primitive.QUINTIC_PEAK`); ``face_within`` [rad]: the board
    is faced first when it lies further off the heading; the base drives to ``approach_range`` [m] in front of a board
    further than ``approach_far`` [m] or seen more than ``approach_oblique`` [rad] off its normal before the averaging
    (:func:`wbc.executive.drive_up.approach_far_board`);
    ``move_in`` [m] along the tool's axis at ``move_in_speed`` [m/s] after the deploy, under ``move_in_force`` [N]
    on |F| in every direction, tried ``move_in_tries`` times;
    ``back_away`` [m]; ``deploy_arm`` / ``stow_arm`` the arm's joint postures [rad], None (the default) for the
    robot description's ``deploy`` / ``stow`` postures (its MJCF keyframes, :meth:`wbc.RobotModel.posture`; the
    context resolves them, :meth:`RobotContext.arm_posture`), moved to at ``arm_speed`` [rad/s] within
    ``arm_timeout`` [s]; without an explicit ``deploy_arm`` the deploy posture is solved for the observed board
    (:func:`wbc.executive.drive_up.deploy_posture`: the tool ``deploy_standoff`` [m] in front of the observed target
    hole, its axis along the hole's, seeded from the keyframe); ``release_tries``: pulls at the release.

    Moving line (:mod:`wbc.executive.line_skills`): the far averaging calls the board moving when its readings'
    fitted speed along the board's x axis exceeds ``line_min_speed`` [m/s] after ``line_watch`` [s] of readings;
    the base then parks beside the board, heading along the line, the hole ``line_station`` (ahead [m], to the left
    [m]) of the base's origin, and follows it (:class:`wbc.executive.line_follower.LineFollower`, at most
    ``line_max_speed`` [m/s], ``line_max_accel`` [m/s^2]) until the hole has stood within ``line_settle`` [m] of
    that station along the line and ``line_settle_across`` [m] across it for ``line_settle_time`` [s] (at most
    ``line_settle_timeout`` [s]); the tool turns by
    ``line_roll`` [rad] about its axis so that the wrist tag faces the head; the trial aborts when the hole is
    ``line_reach`` [m] off the station, or the base at its speed limit with the board ahead, for
    ``line_outrun_time`` [s], or when no board reading was accepted for ``line_lost_time`` [s]; an abort pulls the
    tool ``line_retreat`` [m] back off the board before the arm is stowed. The check's first, slow pull runs at
    ``line_check_slowdown`` times its speed there: the arm reaching sideways is about twice as stiff along the tool's
    axis (a retained plug's pull force rose at 300 N/s against 150 N/s in front of a still board, measured on the
    same world), and the force estimate must see the pull before the gripper's 30 N opens it.

    Head: the visual search's ``search_pans`` and ``search_tilts`` [rad], ``search_dwell`` [s] per stop once the head
    is within ``search_arrival`` [rad] of it, each search bounded by ``search_timeout`` [s] and given up
    ``search_glimpse_patience`` [s] after one camera alone first saw the board's tag with no stereo view since, the
    head held where it saw it meanwhile (the base then drives in front of where the glimpses' one-camera poses say
    the board will be, or turns towards it, :func:`wbc.executive.glimpse.approach_glimpse`: a full sweep takes about
    25 s, and a board on a line moves on meanwhile), and the search after that keeps its pans within
    ``search_ahead_pan`` [rad]; a recovery search
    visits ``recovery_pans`` x ``recovery_tilts`` [rad] about the expected direction; ``lost_after`` [s] without a
    pose before a watched tag counts as lost; ``view_zone`` (pan, tilt) [rad] half-widths about the optical axis
    within which a tag is left where it is in the image (the cameras' half fields of view are about 33 and 26 deg);
    the head is re-commanded only when its command moves by more than ``head_deadband`` [rad].

    Faults: a skill asks again after ``ack_timeout`` [s] without its move starting (a lost request), and waits up to
    ``halt_patience`` [s] for the arm's halt to clear; the context clears a halt every ``halt_retry`` [s] and counts
    it recovered once the arm has stayed enabled ``halt_settle`` [s].
    """

    far_standoff: float = 0.07
    far_tolerance: float = 0.03
    fi_lateral_tolerance: float = 0.012
    near_standoff: float = 0.02
    near_tolerance: float = 0.01
    through_depth: float = 0.03
    through_speed: float = 0.02
    angle_tolerance: float = math.radians(5.0)
    kp: float = 0.7
    kd: float = 0.0
    ki: float = 0.0
    servo_speed: float = 0.10
    servo_speed_whole: float = 0.15
    servo_turn: float = 0.5
    servo_step_tolerance: tuple[float, float] = (5e-4, math.radians(0.3))
    servo_step_timeout: float = 5.0
    hold_time: float = 0.5
    lost_time: float = 4.0
    servo_timeout: float = 20.0
    vf_timeout: float = 1.5
    vf_travel: float = 0.012
    vf_speed: float = 0.05
    park_distance: float = 1.13
    park_tolerance: tuple[float, float] = (0.05, math.radians(3.0))
    readings: int = 5
    averaging_timeout: float = 10.0
    averaging_settle: float = 8.0
    drive_speed: float = 0.4
    drive_turn: float = 0.6
    drive_tolerance: tuple[float, float] = (0.03, math.radians(3.0))
    drive_timeout_margin: float = 5.0
    face_within: float = 0.35
    approach_range: float = 2.0
    approach_far: float = 2.5
    approach_oblique: float = 0.7
    line_min_speed: float = 0.02
    line_watch: float = 1.5
    line_station: tuple[float, float] = (0.2, 0.93)
    line_max_speed: float = 0.45
    line_max_accel: float = 0.5
    line_settle: float = 0.02
    line_settle_across: float = 0.05
    line_settle_time: float = 0.5
    line_settle_timeout: float = 10.0
    line_roll: float = -math.pi / 2
    line_reach: float = 0.15
    line_outrun_time: float = 1.0
    line_lost_time: float = 6.0
    line_retreat: float = 0.08
    line_check_slowdown: float = 0.5
    move_in: float = 0.04
    move_in_speed: float = 0.05
    move_in_force: float = 20.0
    move_in_tries: int = 3
    back_away: float = 0.5
    deploy_arm: tuple[float, ...] | None = None
    deploy_standoff: float = 0.16
    stow_arm: tuple[float, ...] | None = None
    arm_speed: float = 1.0
    arm_timeout: float = 15.0
    release_tries: int = 2
    search_pans: tuple[float, ...] = tuple(0.25 * k for k in range(-11, 12))
    search_tilts: tuple[float, ...] = (0.0, -0.35)
    search_dwell: float = 0.3
    search_arrival: float = 0.02
    search_timeout: float = 60.0
    search_glimpse_patience: float = 2.0
    search_ahead_pan: float = 0.75
    recovery_pans: tuple[float, ...] = (0.0, 0.3, -0.3, 0.6, -0.6)
    recovery_tilts: tuple[float, ...] = (0.0, 0.25, -0.25)
    lost_after: float = 1.0
    view_zone: tuple[float, float] = (0.35, 0.25)
    head_deadband: float = 0.01
    ack_timeout: float = 0.25
    halt_patience: float = 8.0
    halt_retry: float = 0.3
    halt_settle: float = 0.2

    def validate(self) -> None:
        """Raise :class:`wbc.ConfigError` naming the first bad field."""
        for name in ("far_standoff", "far_tolerance", "fi_lateral_tolerance", "near_standoff", "near_tolerance",
                     "through_depth", "through_speed", "angle_tolerance", "kp", "servo_speed", "servo_speed_whole",
                     "servo_turn",
                     "servo_step_timeout", "hold_time", "lost_time", "servo_timeout", "vf_timeout", "vf_travel",
                     "vf_speed", "park_distance", "approach_range", "approach_far", "approach_oblique",
                     "averaging_settle",
                     "averaging_timeout", "drive_speed", "drive_turn", "drive_timeout_margin", "face_within",
                     "line_min_speed", "line_watch", "line_max_speed", "line_max_accel", "line_settle",
                     "line_settle_across",
                     "line_settle_time", "line_settle_timeout", "line_reach", "line_outrun_time", "line_lost_time",
                     "line_retreat", "line_check_slowdown",
                     "move_in", "move_in_speed", "move_in_force", "back_away", "arm_speed", "arm_timeout",
                     "deploy_standoff", "search_dwell", "search_arrival", "search_timeout", "search_glimpse_patience",
                     "search_ahead_pan", "lost_after",
                     "head_deadband", "ack_timeout", "halt_patience", "halt_retry", "halt_settle"):
            v = getattr(self, name)
            if not (_number(v) and v > 0):
                raise ConfigError(f"StrategyParams.{name} must be a positive number; got {v!r}")
        for name in ("kd", "ki"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ConfigError(f"StrategyParams.{name} must be a non-negative gain; got {v!r}")
        for name in ("readings", "move_in_tries", "release_tries"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ConfigError(f"StrategyParams.{name} must be a positive integer; got {v!r}")
        if self.lost_time <= self.hold_time:
            raise ConfigError("StrategyParams.lost_time must exceed hold_time")
        if self.averaging_settle >= self.averaging_timeout:
            raise ConfigError("StrategyParams.averaging_settle must be shorter than averaging_timeout")
        for name, q in (("deploy_arm", self.deploy_arm), ("stow_arm", self.stow_arm)):
            if q is not None and (len(q) != 7 or not all(_number(x) for x in q)):
                raise ConfigError(f"StrategyParams.{name} needs 7 joint angles [rad] (or None: the description's "
                                  f"posture); got {q!r}")
        if not (len(self.line_station) == 2 and all(_number(x) for x in self.line_station)
                and self.line_station[1] > 0):
            raise ConfigError("StrategyParams.line_station must be (ahead [m], to the left [m]) with the board on the "
                              f"left (positive); got {self.line_station!r}")
        if not _number(self.line_roll):
            raise ConfigError(f"StrategyParams.line_roll must be a finite angle [rad]; got {self.line_roll!r}")
        for name in ("servo_step_tolerance", "drive_tolerance"):
            v = getattr(self, name)
            if len(v) != 2 or not all(_number(x) and x > 0 for x in v):
                raise ConfigError(f"StrategyParams.{name} must be (distance [m], angle [rad]), both positive; "
                                  f"got {v!r}")


@dataclass(frozen=True)
class InsertionConfig:
    """Thresholds (SPEC 8's table; forces [N] in the gripper (ee) frame, pushing into the board reads F_z < 0) and
    motion parameters (SI units) of the force insertion's skills (:mod:`wbc.executive.force_skills`)."""

    touch_force: float = -12.0          # touch stops when F_z <= this
    contact_force: float = -14.0        # F_z the regulator holds during the spiral
    contact_gain: float = 0.0015        # [m/(N s)] the regulator's rate gain
    contact_tolerance: float = 2.0      # [N] band the "=" regulator counts as met (it acts regardless)
    hole_force: float = 20.0            # find-hole stops when |F_xy| > this
    bottom_force: float = -40.0         # insert stops when F_z <= this
    check_force: float = 20.0           # the check's pull stops (plug held) when F_z > this
    safety_force: float = SAFETY_FORCE  # |F| hard limit on every move
    standoff: float = 0.010             # [m] tip to surface at the end of the approach
    approach_speed: float = 0.10        # [m/s]
    approach_tolerance: float = 0.0005  # [m] (the angle: APPROACH_ANGLE_TOLERANCE)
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
    check_hold: float = 0.020           # [s] F_z > check_force held this long stops the check (a spike is shorter)
    check_slow_speed: float = 0.003     # [m/s] the check's first part, where a retained plug is felt
    check_slow_distance: float = 0.004  # [m] length of that first part (then pull_speed)
    letgo_speed: float = 0.05           # [m/s] the tool springing back faster than this: the gripper let go
    letgo_force: float = 10.0           # [N] ... counted only when F_z read more than this earlier in the check
    confirm_window: float = 0.035       # [s] a guarded move's force stop is held still this long to confirm it
    confirm_fraction: float = 0.5       # ... and confirmed when F_z is still beyond this fraction of its bound
    confirm_resumes: int = 3            # a guarded move resumes after a spurious stop at most this often
    insert_probe: float = 0.002         # [m] the insert's confirmed stop pushes on this far (a real bottom-out
                                        #     trips again within it)
    contact_settle: float = 0.05        # [s] the spiral starts once |F_z - contact_force| <= contact_tolerance
                                        #     has held this long
    contact_timeout: float = 1.5        # [s] ... or the hole search fails (no contact made)

    def validate(self) -> None:
        """Raise :class:`wbc.ConfigError` naming the first bad field."""
        for name in ("contact_gain", "contact_tolerance", "hole_force", "check_force", "safety_force", "standoff",
                     "approach_speed", "approach_tolerance", "touch_speed", "touch_margin", "spiral_pitch",
                     "spiral_speed", "spiral_radius", "insert_speed", "insert_travel", "pull_speed", "pull_distance",
                     "release_speed", "release_distance", "check_hold", "check_slow_speed",
                     "check_slow_distance", "letgo_speed", "letgo_force", "confirm_window", "contact_settle",
                     "insert_probe", "contact_timeout"):
            v = getattr(self, name)
            if not (_number(v) and v > 0.0):
                raise ConfigError(f"InsertionConfig.{name} must be a positive finite number; got {v!r}")
        for name in ("touch_force", "contact_force", "bottom_force"):
            v = getattr(self, name)
            if not (_number(v) and v < 0.0):
                raise ConfigError(f"InsertionConfig.{name} must be a negative force [N] (pushing into the board "
                                  f"reads F_z < 0); got {v!r}")
        if not (self.bottom_force < self.contact_force and -self.bottom_force < self.safety_force):
            raise ConfigError(f"need safety_force > |bottom_force| and bottom_force < contact_force; got "
                              f"{self.safety_force}, {self.bottom_force}, {self.contact_force}")
        if isinstance(self.max_attempts, bool) or not isinstance(self.max_attempts, int) or self.max_attempts < 1:
            raise ConfigError(f"InsertionConfig.max_attempts must be a positive integer; got {self.max_attempts!r}")
        if isinstance(self.confirm_resumes, bool) or not isinstance(self.confirm_resumes, int) or \
                self.confirm_resumes < 0:
            raise ConfigError(f"InsertionConfig.confirm_resumes must be a non-negative integer; got "
                              f"{self.confirm_resumes!r}")
        if not (_number(self.confirm_fraction) and 0.0 < self.confirm_fraction < 1.0):
            raise ConfigError(f"InsertionConfig.confirm_fraction must be in (0, 1); got {self.confirm_fraction!r}")
        if self.confirm_window <= CONFIRM_TAIL:
            raise ConfigError(f"InsertionConfig.confirm_window must be longer than CONFIRM_TAIL ({CONFIRM_TAIL} s); "
                              f"got {self.confirm_window!r}")
        if self.contact_timeout <= self.contact_settle:
            raise ConfigError(f"InsertionConfig.contact_timeout ({self.contact_timeout}) must exceed contact_settle "
                              f"({self.contact_settle})")
        if self.check_slow_distance >= self.pull_distance:
            raise ConfigError(f"InsertionConfig.check_slow_distance ({self.check_slow_distance}) must be shorter than "
                              f"pull_distance ({self.pull_distance})")
        if not (self.letgo_force < self.check_force and self.letgo_speed > max(self.pull_speed,
                                                                              self.check_slow_speed)):
            raise ConfigError(f"need letgo_force < check_force and letgo_speed above both pull speeds; got "
                              f"{self.letgo_force}, {self.check_force}, {self.letgo_speed}")

        if not isinstance(self.alignment_frame, str) or not self.alignment_frame:
            raise ConfigError(f"InsertionConfig.alignment_frame must name a frame; got {self.alignment_frame!r}")

    def to_dict(self) -> dict:
        return asdict(self)


__all__ = ["APPROACH_ANGLE_TOLERANCE", "APPROACH_TIMEOUT", "APPROACH_TURN", "ATTEMPT_TIME", "CONFIRM_TAIL",
           "MOVE_TIMEOUT_MARGIN",
           "RELEASE_FORCE", "RELEASE_TIME", "InsertionConfig", "StrategyParams"]
