"""run_move: execute one constrained move (a primitive plus conditions) on a robot, tick by tick.

The conditions are taken by their use (:class:`wbc.moves.HardStop`, :class:`wbc.moves.Regulator`,
:class:`wbc.moves.QpRow`). Each control tick (the robot's period), over the :class:`wbc.robot_interface.RobotInterface`
only:

1. q for the model: the base pose (x, y, yaw) and the measured arm joints. Arm-only moves (``arm_only=True``,
   the default; the base's odometry is too coarse for millimetre work, SPEC 2) hold the base still
   (``command_base(0, 0)`` at the start and every :data:`BASE_HOLD_PERIOD`, so that a lost command cannot leave it
   moving) and use the odometry sampled at the move's start as the base pose. Whole-body moves start from that
   odometry sample and dead-reckon the base with the commanded (v, omega) through the model's base kinematics
   (the odometry is too slow and noisy to place the ee between its samples).
2. The primitive's reference (T_ref, twist) at the time since the start; the regulators adjust it
   (:mod:`wbc.moves.regulator`).
3. ``controller.velocity(q, T_ref, twist)`` (the twist only if the controller takes one); arm-only moves need a
   controller whose base inputs are zero (:func:`make_controller`: QPController with LockedJoints(["base"]) or
   RMRC(lock_base=True)); joint-space primitives (JointPose) give the arm's joint velocities themselves.
4. ``command_arm_velocity``, ``command_base``, ``heartbeat``, ``step``.
5. Read the sensors again and evaluate the hard stops on that sample: one that left its envelope stops the move in
   this tick (zero arm velocity and zero base command sent at once; the result names it with its value and the
   time); then the robot's halt, the primitive's completion and the timeout.

A force safety limit rides on every move: |F| < ``safety_force`` [N] (default :data:`wbc.moves.SAFETY_FORCE`) in the
ee's axes, as a hard stop named "safety_force" (:func:`wbc.moves.safety_constraint`). Hard stops are checked on the
start sample too (a move that starts outside an envelope ends at once, with zero progress). QP rows must already be
among the controller's constraint terms (a :class:`wbc.moves.QpRow` is its own term; :func:`make_controller` puts
the ``rows`` there); the runner arms them for the move and disarms them when it ends.

A move on a moving workpiece (``frame_motion``, e.g. a board on a line followed by the base): the primitive, the
regulators, the hard stops and the completion all live in a frame that translates by ``d(t)`` [m] (in the move's
world frame, zero at the start) at ``v(t)`` [m/s], as ``frame_motion(t) -> (d, v)`` gives them. Each tick the
measured pose is taken into that frame (its position less ``d``, its twist less ``v``) before anything judges it,
and the final reference is taken out of it (plus ``d``, the twist plus ``v`` fed forward): a touch, a spiral or a
push relative to the board is written exactly as on a still board.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from wbc.control.protocol import Controller
from wbc.errors import ConfigError, SolverError, TargetError
from wbc.geometry.validation import positive
from wbc.model.robot_model import RobotModel
from wbc.moves.condition import Condition
from wbc.moves.hard_stop import SAFETY_FORCE, HardStop, safety_constraint
from wbc.moves.primitive import MoveStart, Primitive
from wbc.moves.qp_row import QpRow
from wbc.moves.regulator import Regulator, RegulatorSet
from wbc.moves.result import ConstraintEvent, MoveResult, MoveStatus, MoveTrace
from wbc.moves.sample import MoveSample
from wbc.robot_interface import RobotInterface

#: an arm-only move re-sends the zero base command this often [s] (a lost command must not leave the base moving)
BASE_HOLD_PERIOD = 0.05
#: the conditions a move takes: its three uses
_USES = (HardStop, Regulator, QpRow)


def run_move(robot: RobotInterface, controller, model: RobotModel, primitive: Primitive,
             constraints: Sequence[Condition] = (), *, timeout: float = 30.0,
             safety_force: float = SAFETY_FORCE, arm_only: bool = True, tracking_gain: float | None = None,
             record: bool = True, on_tick: Callable[[MoveSample], None] | None = None,
             frame_motion: Callable[[float], tuple[np.ndarray, np.ndarray]] | None = None) -> MoveResult:
    """Run ``primitive`` under ``constraints`` until it completes, a hard limit trips, ``timeout`` [s] of the
    robot's time passes, or the robot halts the arm (see the module docstring). Returns a :class:`MoveResult`.

    ``controller``: anything with ``velocity(q, T_world_ee[, twist]) -> v`` over ``model``'s inputs; ``model``: the
    controller's :class:`wbc.RobotModel`; ``tracking_gain`` [1/s]: only for regulators over a controller that is not
    a :class:`wbc.control.protocol.Controller` (it takes no feed-forward twist); ``record``: keep a trace;
    ``on_tick``: called with each tick's sample after the step (e.g. to log ground truth in a simulation);
    ``frame_motion``: the moving frame the move is written in (module docstring; None: the world's).
    Raises :class:`wbc.ConfigError` for an unusable set-up (before anything is commanded, or after commanding zero
    velocity if an arm-only move's controller turns out to move the base) and :class:`wbc.ConstraintSpecError` for
    a constraint whose frame the model lacks.

    A blocking loop over :class:`MoveExecution` (command, heartbeat, step, observe), which an executive that steps
    the robot itself drives tick by tick instead.
    """
    run = MoveExecution(robot, controller, model, primitive, constraints, timeout=timeout, safety_force=safety_force,
                        arm_only=arm_only, tracking_gain=tracking_gain, record=record, on_tick=on_tick,
                        frame_motion=frame_motion)
    try:
        while not run.done:
            run.command()
            if run.done:
                break
            robot.step()
            run.observe()
    finally:
        run.close()
    return run.result()


class MoveExecution:
    """One constrained move, advanced one control tick at a time by whoever steps the robot (:func:`run_move`, or an
    executive's simulation loop): :meth:`command` before the robot's step, :meth:`observe` after it, until
    :attr:`done`; then :meth:`result`. :meth:`cancel` ends it early (zero velocity sent; status CANCELLED).
    Arguments as for :func:`run_move`; the set-up is validated and the start sample read (and the hard limits
    checked on it) at construction."""

    def __init__(self, robot: RobotInterface, controller, model: RobotModel, primitive: Primitive,
                 constraints: Sequence[Condition] = (), *, timeout: float = 30.0,
                 safety_force: float = SAFETY_FORCE, arm_only: bool = True, tracking_gain: float | None = None,
                 record: bool = True, on_tick: Callable[[MoveSample], None] | None = None,
                 frame_motion: Callable[[float], tuple[np.ndarray, np.ndarray]] | None = None) -> None:
        if not isinstance(model, RobotModel):
            raise ConfigError(f"model must be a wbc.RobotModel; got {type(model).__name__}")
        if not isinstance(primitive, Primitive):
            raise ConfigError(f"primitive must be a wbc.moves.Primitive; got {type(primitive).__name__}")
        self.timeout = positive("timeout [s]", timeout)
        cons = list(constraints)
        for c in cons:
            if not isinstance(c, _USES):
                raise ConfigError(f"constraints must be wbc.moves.HardStop, Regulator or QpRow (e.g. built by "
                                  f"wbc.moves.MoveConstraint); got {type(c).__name__}")
            c.validate_frame(model)
        safety = safety_constraint(positive("safety_force [N]", safety_force))
        self.hard = [safety] + [c for c in cons if isinstance(c, HardStop)]
        regs = [c for c in cons if isinstance(c, Regulator)]
        self.rows = [c for c in cons if isinstance(c, QpRow)]
        self.joint_space = primitive.space == "joint"
        if self.joint_space and (regs or self.rows):
            raise ConfigError(f"{primitive.name} moves in joint space: regulators and QP rows do not apply to it "
                              "(hard limits do)")
        if not self.joint_space and not callable(getattr(controller, "velocity", None)):
            raise ConfigError("controller must have velocity(q, T_world_ee[, twist])")
        terms = getattr(controller, "constraints", ())
        for c in self.rows:
            if not any(t is c for t in terms):
                raise ConfigError(f"row constraint {c.name!r} is not among the controller's constraints: build the "
                                  "controller with it (wbc.moves.make_controller(model, rows=[...]) or "
                                  "QPController(model, constraints=[..., row]))")
        nb = self.nb = model.n_base
        self.arm_idx = arm_idx = model.arm_idx
        if not arm_only and (model.base is None or nb != 2):
            raise ConfigError("a whole-body move needs a differential-drive base model (the robot takes (v, omega)); "
                              "use arm_only=True")
        self.feed_forward = isinstance(controller, Controller) if not self.joint_space else False
        self.regset = RegulatorSet(regs, self.feed_forward, tracking_gain)
        self.named = sorted({c.frame for c in cons if c.frame not in ("ee", "world")})
        self.need_twist = any(c.quantity == "velocity" for c in cons)
        self.robot, self.controller, self.model, self.primitive = robot, controller, model, primitive
        self.arm_only = arm_only
        self.on_tick = on_tick
        if frame_motion is not None and not callable(frame_motion):
            raise ConfigError("frame_motion must be a callable t -> (d, v) (the moving frame's translation [m] and "
                              "velocity [m/s] since the move's start)")
        self.frame_motion = None if self.joint_space else frame_motion
        self.dt = float(robot.control_period)
        self.base_repeat = max(1, int(round(BASE_HOLD_PERIOD / self.dt)))

        # start
        q = self.q = model.neutral()
        if model.base is not None:
            x, y, yaw, _ = robot.base_odometry()
            q[model.base_idx] = (x, y, yaw)
        q_arm = robot.arm_positions()
        if len(q_arm) != len(arm_idx):
            raise ConfigError(f"the robot has {len(q_arm)} arm joints, the model {len(arm_idx)}")
        q[arm_idx] = q_arm
        self.v_base = np.zeros(max(nb, 0))
        self.u = np.zeros(model.nv)
        self.t0 = robot.time()
        self.T_start = model.kinematics(q).T.copy()
        self.sample = self._read()
        primitive.start(MoveStart(self.t0, self.T_start.copy(), q.copy(), model))
        self.trace = MoveTrace() if record else None
        self.zero_arm = np.zeros(len(arm_idx))
        if self.trace is not None:
            s = self.sample
            self.trace.append(s.t, s.T_world_ee[:3, 3], s.wrench_ee, self.T_start[:3, 3], False)
        self.status: MoveStatus | None = None
        self.ended: list[ConstraintEvent] = []
        self.message = ""
        self.ticks = 0
        self.regulated = 0
        self._first = True
        self._T_ref = self.T_start
        self._closed = False
        for c in self.rows:
            c.arm(self.T_start)
        if robot.arm_halted():
            self._finish(MoveStatus.HALTED, "the arm was halted by its safety before the move started")
        else:
            self.ended = self._trip(self.sample)
            if self.ended:
                self._finish(MoveStatus.STOPPED_BY_CONSTRAINT)

    # ------------------------------------------------------------------ internals
    def _read(self) -> MoveSample:
        robot, model, q = self.robot, self.model, self.q
        q[self.arm_idx] = robot.arm_positions()
        twist = None
        if self.need_twist:
            kin = model.kinematics(q)
            T = kin.T.copy()
            self.u[:self.nb] = self.v_base
            self.u[self.nb:] = robot.arm_velocities()
            twist = kin.J @ self.u
        else:
            T = model.fk(q)                 # the pose alone: a fifth of the cost of the Jacobian pass
        frames = {f: model.fk(q, f) for f in self.named}
        t = robot.time()
        if self.frame_motion is not None:   # into the moving frame the move is written in
            d, v = self.frame_motion(t)
            T[:3, 3] -= d
            if twist is not None:
                twist[:3] -= v
            for F in frames.values():
                F[:3, 3] -= d
        return MoveSample(t, T, robot.ee_wrench("ee"), twist, self.T_start, frames, q.copy())

    def _stop(self) -> None:
        self.robot.command_arm_velocity(self.zero_arm)
        self.robot.command_base(0.0, 0.0)

    def _trip(self, s: MoveSample) -> list[ConstraintEvent]:
        events = []
        for c in self.hard:
            val = c.measure(s)
            if not c.satisfied(val):
                events.append(ConstraintEvent(c, val, s.t))
        return events

    def _finish(self, status: MoveStatus, message: str = "") -> None:
        self._stop()
        self.status, self.message = status, message
        self.close()

    # ------------------------------------------------------------------ the tick
    @property
    def done(self) -> bool:
        """Whether the move has ended (:attr:`status` is set)."""
        return self.status is not None

    @property
    def elapsed(self) -> float:
        """Robot time [s] since the move started (at its latest sample)."""
        return self.sample.t - self.t0

    def command(self) -> None:
        """Compute and send this tick's commands (arm velocities, base command, heartbeat); a controller failure
        ends the move (FAULTED). Nothing is sent once the move is done."""
        if self.status is not None:
            return
        robot, primitive, sample = self.robot, self.primitive, self.sample
        nb, q = self.nb, self.q
        t = robot.time() - self.t0
        T_ref, tw = primitive.reference(t)
        if len(self.regset):
            T_ref, tw = self.regset.apply(sample, T_ref, tw)
            if self.regset.active.any():
                self.regulated += 1
        self._T_ref = T_ref                 # in the move's own frame, as the trace keeps the measured pose
        if self.frame_motion is not None and not self.joint_space:   # out of the moving frame
            d, v = self.frame_motion(robot.time())
            T_ref = T_ref.copy()
            T_ref[:3, 3] += d
            tw = np.array(tw, dtype=float)
            tw[:3] += v
        if self.joint_space:
            qd_arm = primitive.joint_command(t, q[self.arm_idx])
            self.v_base[:] = 0.0
        else:
            try:
                v = (self.controller.velocity(q, T_ref, tw) if self.feed_forward
                     else self.controller.velocity(q, T_ref))
            except (SolverError, TargetError) as e:
                self._finish(MoveStatus.FAULTED, f"controller failed: {e}")
                return
            if self.arm_only:
                if self._first and nb and float(np.max(np.abs(v[:nb]))) > 1e-9:
                    self._finish(MoveStatus.FAULTED, "the controller moves the base in an arm-only move")
                    raise ConfigError("the controller moves the base in an arm-only move: use one with the "
                                      "base locked (wbc.moves.make_controller(model), QPController with "
                                      "LockedJoints(['base']), or RMRC(lock_base=True)), or arm_only=False")
                self.v_base[:] = 0.0
            else:
                self.v_base[:] = v[:nb]
            qd_arm = v[nb:]
        self._first = False
        robot.command_arm_velocity(qd_arm)
        if nb == 2 and not self.arm_only:
            robot.command_base(float(self.v_base[0]), float(self.v_base[1]))
        elif self.ticks % self.base_repeat == 0:
            robot.command_base(0.0, 0.0)
        robot.heartbeat()

    def observe(self) -> None:
        """After the robot's step: dead-reckon the base, read the sensors, and end the move on a tripped hard limit,
        the arm's halt, the primitive's completion or the timeout."""
        if self.status is not None:
            return
        self.ticks += 1
        if not self.arm_only:
            self.u[:self.nb] = self.v_base
            self.u[self.nb:] = 0.0
            self.q[:] = self.model.integrate(self.q, self.u, self.dt)
        s = self.sample = self._read()
        if self.on_tick is not None:
            self.on_tick(s)
        if self.trace is not None:
            self.trace.append(s.t, s.T_world_ee[:3, 3], s.wrench_ee, self._T_ref[:3, 3],
                              bool(self.regset.active.any()) if len(self.regset) else False)
        self.ended = self._trip(s)
        if self.ended:
            self._finish(MoveStatus.STOPPED_BY_CONSTRAINT)
            return
        if self.robot.arm_halted():
            self._finish(MoveStatus.HALTED, "the arm's safety halted it (missed heartbeat) during the move")
            return
        te = s.t - self.t0
        if self.primitive.done(te, s):
            self._finish(MoveStatus.COMPLETED)
        elif te >= self.timeout - 1e-9:
            self._finish(MoveStatus.TIMEOUT)

    def cancel(self, reason: str = "cancelled") -> None:
        """End the move now (zero velocity sent): status CANCELLED with ``reason`` (no-op once done)."""
        if self.status is None:
            self._finish(MoveStatus.CANCELLED, reason)

    def close(self) -> None:
        """Disarm the move's QP rows (idempotent; done when the move ends)."""
        if not self._closed:
            self._closed = True
            for c in self.rows:
                c.disarm()

    def result(self) -> MoveResult:
        """The :class:`MoveResult` of the ended move (:class:`wbc.ConfigError` while it runs)."""
        if self.status is None:
            raise ConfigError("the move is still running: result() is available once it is done")
        s, status = self.sample, self.status
        te = s.t - self.t0
        progress = 1.0 if status is MoveStatus.COMPLETED else self.primitive.progress(te, s)
        message = self.message
        if status is MoveStatus.STOPPED_BY_CONSTRAINT:
            message = "stopped by " + ", ".join(f"{e.name} ({e.value:.4g} {e.constraint.unit} at t = {e.time:.3f} s)"
                                                for e in self.ended)
        elif status is MoveStatus.COMPLETED:
            message = f"{self.primitive.name} completed in {te:.3f} s"
        elif status is MoveStatus.TIMEOUT:
            message = f"{self.primitive.name} timed out after {te:.3f} s"
        disp = s.T_world_ee[:3, 3] - self.T_start[:3, 3]
        return MoveResult(status=status, progress=progress, ended_by=list(self.ended), duration=te,
                          start_time=self.t0, end_time=s.t, distance=float(np.linalg.norm(disp)), displacement=disp,
                          T_start=self.T_start, T_end=s.T_world_ee.copy(), primitive=self.primitive.describe(),
                          message=message, ticks=self.ticks, regulated_ticks=self.regulated, trace=self.trace,
                          end_wrench=s.wrench_ee.copy())
