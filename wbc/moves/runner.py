"""run_move: execute one constrained move (a primitive plus constraints) on a robot, tick by tick.

Each control tick (the robot's period, 2 ms on the WAM), over the :class:`wbc.robot_interface.RobotInterface` only:

1. q for the model: the base pose (x, y, yaw) and the measured arm joints. Arm-only moves (``arm_only=True``,
   the default; the base's odometry is too coarse for millimetre work, SPEC 2) hold the base still
   (``command_base(0, 0)`` at the start and every 50 ms, so that a lost command cannot leave it moving) and use
   the odometry sampled at the move's start as the base pose. Whole-body
   moves start from that odometry sample and dead-reckon the base with the commanded (v, omega) through the
   model's base kinematics (10 Hz noisy odometry would make the ee estimate jump by centimetres).
2. The primitive's reference (T_ref, twist) at the time since the start; the regulators adjust it
   (:mod:`wbc.moves.regulator`).
3. ``controller.velocity(q, T_ref, twist)`` (the twist only if the controller takes one); arm-only moves need a
   controller whose base inputs are zero (:func:`make_controller`: QPController with LockedJoints(["base"]) or
   RMRC(lock_base=True)); joint-space primitives (JointPose) give the arm's joint velocities themselves.
4. ``command_arm_velocity``, ``command_base``, ``heartbeat``, ``step``.
5. Read the sensors again and evaluate the hard limits on that sample: one that left its envelope stops the move in
   this tick (zero arm velocity and zero base command sent at once; the result names it with its value and the
   time); then the robot's halt, the primitive's completion and the timeout.

A force safety limit rides on every move: |F| < ``safety_force`` [N] (default 60 N) in the ee's axes, as a hard
limit named "safety_force". Hard limits are checked on the start sample too (a move that starts outside an
envelope ends at once, with zero progress). Row constraints must already be among the controller's constraint
terms (``spec.row()``; :func:`make_controller` puts them there); the runner arms them for the move.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence

import numpy as np

from wbc.constraints import LockedJoints
from wbc.errors import ConfigError, SolverError, TargetError
from wbc.moves.conditions import MoveConstraint, MoveSample
from wbc.qp_controller import QPController, default_constraints
from wbc.rmrc import RMRC
from wbc.robot_interface import RobotInterface
from wbc.robot_model import RobotModel

from .primitive import MoveStart, Primitive, check_positive
from .regulator import RegulatorSet
from .result import ConstraintEvent, MoveResult, MoveStatus, MoveTrace

#: default force safety limit [N] on |F| (an unexpected collision stops the arm)
SAFETY_FORCE = 60.0
#: an arm-only move re-sends the zero base command this often [s] (a lost command must not leave the base moving)
BASE_HOLD_PERIOD = 0.05


def safety_constraint(limit: float = SAFETY_FORCE) -> MoveConstraint:
    """The hard limit |F_xyz| < ``limit`` [N] (ee axes) that rides on every move, named "safety_force"."""
    return MoveConstraint("force", "xyz", "<", limit, mode="hard", frame="ee", name="safety_force")


def make_controller(model: RobotModel, kind: str = "qp", *, arm_only: bool = True,
                    rows: Sequence[MoveConstraint] = (), dt: float = 0.002, **kwargs):
    """A controller for :func:`run_move`: ``kind`` "qp" (wbc.QPController with its default constraint rows, plus
    LockedJoints(["base"]) when ``arm_only`` and the model has a base, plus the rows of the ``rows`` constraints)
    or "rmrc" (wbc.RMRC with ``lock_base=arm_only``; it cannot take rows). ``kwargs`` go to the constructor."""
    rows = list(rows)
    for r in rows:
        if not isinstance(r, MoveConstraint) or r.mode != "row":
            raise ConfigError(f"rows must be MoveConstraints with mode 'row'; got {r!r}")
    if kind == "qp":
        cons = list(kwargs.pop("constraints", default_constraints(model)))
        if arm_only and model.base is not None:
            cons.append(LockedJoints(["base"]))
        cons.extend(r.row() for r in rows)
        return QPController(model, dt=dt, constraints=cons, **kwargs)
    if kind == "rmrc":
        if rows:
            raise ConfigError("RMRC has no constraint rows; use kind='qp' for row constraints")
        return RMRC(model, dt=dt, lock_base=arm_only, **kwargs)
    raise ConfigError(f"unknown controller kind {kind!r}; valid: qp, rmrc")


def takes_twist(controller) -> bool:
    """Whether ``controller.velocity`` accepts a feed-forward ``twist``."""
    try:
        return "twist" in inspect.signature(controller.velocity).parameters
    except (TypeError, ValueError):
        return False


def tracking_gain_of(controller) -> float | None:
    """The linear tracking gain [1/s] of a controller's pose law (QPController's FrameTask gain, RMRC's or
    PlacoController's k_lin), or None if it has none that can be read."""
    if isinstance(controller, QPController) and controller.frame_task is not None:
        return float(controller.frame_task.gain)
    k = getattr(controller, "k_lin", None)
    return float(k) if isinstance(k, (int, float)) else None


def run_move(robot: RobotInterface, controller, model: RobotModel, primitive: Primitive,
             constraints: Sequence[MoveConstraint] = (), *, timeout: float = 30.0,
             safety_force: float = SAFETY_FORCE, arm_only: bool = True, tracking_gain: float | None = None,
             record: bool = True, on_tick: Callable[[MoveSample], None] | None = None) -> MoveResult:
    """Run ``primitive`` under ``constraints`` until it completes, a hard limit trips, ``timeout`` [s] of the
    robot's time passes, or the robot halts the arm (see the module docstring). Returns a :class:`MoveResult`.

    ``controller``: anything with ``velocity(q, T_world_ee[, twist]) -> v`` over ``model``'s inputs; ``model``: the
    controller's :class:`wbc.RobotModel`; ``tracking_gain`` [1/s]: only for regulators over a controller without a
    feed-forward twist whose gain cannot be read (:func:`tracking_gain_of`); ``record``: keep a trace;
    ``on_tick``: called with each tick's sample after the step (e.g. to log ground truth in a simulation).
    Raises :class:`wbc.ConfigError` for an unusable set-up (before anything is commanded, or after commanding zero
    velocity if an arm-only move's controller turns out to move the base) and :class:`wbc.ConstraintSpecError` for
    a constraint whose frame the model lacks.
    """
    # ------------------------------------------------------------------ set-up checks
    if not isinstance(model, RobotModel):
        raise ConfigError(f"model must be a wbc.RobotModel; got {type(model).__name__}")
    if not isinstance(primitive, Primitive):
        raise ConfigError(f"primitive must be a wbc.moves.Primitive; got {type(primitive).__name__}")
    timeout = check_positive("timeout [s]", timeout)
    cons = list(constraints)
    for c in cons:
        if not isinstance(c, MoveConstraint):
            raise ConfigError(f"constraints must be wbc.moves.MoveConstraint; got {type(c).__name__}")
        c.validate_frame(model)
    safety = safety_constraint(check_positive("safety_force [N]", safety_force))
    hard = [safety] + [c for c in cons if c.mode == "hard"]
    regs = [c for c in cons if c.mode == "regulator"]
    rows = [c for c in cons if c.mode == "row"]
    joint_space = primitive.space == "joint"
    if joint_space and (regs or rows):
        raise ConfigError(f"{primitive.name} moves in joint space: regulators and QP rows do not apply to it "
                          "(hard limits do)")
    if not joint_space and not callable(getattr(controller, "velocity", None)):
        raise ConfigError("controller must have velocity(q, T_world_ee[, twist])")
    terms = getattr(controller, "constraints", ())
    for c in rows:
        if not any(t is c.row() for t in terms):
            raise ConfigError(f"row constraint {c.name!r} is not among the controller's constraints: build the "
                              "controller with it (wbc.moves.make_controller(model, rows=[...]) or "
                              "QPController(model, constraints=[..., spec.row()]))")
    nb = model.n_base
    arm_idx = model.arm_idx
    if not arm_only and (model.base is None or nb != 2):
        raise ConfigError("a whole-body move needs a differential-drive base model (the robot takes (v, omega)); "
                          "use arm_only=True")
    feed_forward = takes_twist(controller) if not joint_space else False
    if regs and not feed_forward and tracking_gain is None:
        tracking_gain = tracking_gain_of(controller)
    regset = RegulatorSet(regs, feed_forward, tracking_gain)
    named = sorted({c.frame for c in cons if c.frame not in ("ee", "world")})
    need_twist = any(c.quantity == "velocity" for c in cons)
    dt = float(robot.control_period)
    base_repeat = max(1, int(round(BASE_HOLD_PERIOD / dt)))

    # ------------------------------------------------------------------ start
    q = model.neutral()
    if model.base is not None:
        x, y, yaw, _ = robot.base_odometry()
        q[model.base_idx] = (x, y, yaw)
    q_arm = robot.arm_positions()
    if len(q_arm) != len(arm_idx):
        raise ConfigError(f"the robot has {len(q_arm)} arm joints, the model {len(arm_idx)}")
    q[arm_idx] = q_arm
    v_base = np.zeros(max(nb, 0))
    u = np.zeros(model.nv)
    t0 = robot.time()
    T_start = model.kinematics(q).T.copy()

    def read() -> MoveSample:
        q[arm_idx] = robot.arm_positions()
        twist = None
        if need_twist:
            kin = model.kinematics(q)
            T = kin.T.copy()
            u[:nb] = v_base
            u[nb:] = robot.arm_velocities()
            twist = kin.J @ u
        else:
            T = model.fk(q)                 # the pose alone: a fifth of the cost of the Jacobian pass
        frames = {f: model.fk(q, f) for f in named}
        return MoveSample(robot.time(), T, robot.ee_wrench("ee"), twist, T_start, frames, q.copy())

    sample = read()
    primitive.start(MoveStart(t0, T_start.copy(), q.copy(), model))
    trace = MoveTrace() if record else None
    zero_arm = np.zeros(len(arm_idx))

    def stop() -> None:
        robot.command_arm_velocity(zero_arm)
        robot.command_base(0.0, 0.0)

    def trip(s: MoveSample) -> list[ConstraintEvent]:
        events = []
        for c in hard:
            val = c.measure(s)
            if not c.satisfied(val):
                events.append(ConstraintEvent(c, val, s.t))
        return events

    if trace is not None:
        trace.append(sample.t, sample.T_world_ee[:3, 3], sample.wrench_ee, T_start[:3, 3], False)
    status: MoveStatus | None = None
    ended: list[ConstraintEvent] = []
    message = ""
    ticks = 0
    regulated = 0
    first = True
    try:
        for c in rows:
            c.row().arm(T_start)
        if robot.arm_halted():
            status, message = MoveStatus.HALTED, "the arm was halted by its safety before the move started"
        else:
            ended = trip(sample)
            if ended:
                stop()
                status = MoveStatus.STOPPED_BY_CONSTRAINT
        while status is None:
            t = robot.time() - t0
            T_ref, tw = primitive.reference(t)
            if len(regset):
                T_ref, tw = regset.apply(sample, T_ref, tw)
                if regset.active.any():
                    regulated += 1
            if joint_space:
                qd_arm = primitive.joint_command(t, q[arm_idx])
                v_base[:] = 0.0
            else:
                try:
                    v = controller.velocity(q, T_ref, tw) if feed_forward else controller.velocity(q, T_ref)
                except (SolverError, TargetError) as e:
                    stop()
                    status, message = MoveStatus.FAULTED, f"controller failed: {e}"
                    break
                if arm_only:
                    if first and nb and float(np.max(np.abs(v[:nb]))) > 1e-9:
                        stop()
                        raise ConfigError("the controller moves the base in an arm-only move: use one with the "
                                          "base locked (wbc.moves.make_controller(model), QPController with "
                                          "LockedJoints(['base']), or RMRC(lock_base=True)), or arm_only=False")
                    v_base[:] = 0.0
                else:
                    v_base[:] = v[:nb]
                qd_arm = v[nb:]
            first = False
            robot.command_arm_velocity(qd_arm)
            if nb == 2 and not arm_only:
                robot.command_base(float(v_base[0]), float(v_base[1]))
            elif ticks % base_repeat == 0:
                robot.command_base(0.0, 0.0)
            robot.heartbeat()
            robot.step()
            ticks += 1
            if not arm_only:
                u[:nb] = v_base
                u[nb:] = 0.0
                q[:] = model.integrate(q, u, dt)
            sample = read()
            if on_tick is not None:
                on_tick(sample)
            if trace is not None:
                trace.append(sample.t, sample.T_world_ee[:3, 3], sample.wrench_ee, T_ref[:3, 3],
                             bool(regset.active.any()) if len(regset) else False)
            ended = trip(sample)
            if ended:
                stop()
                status = MoveStatus.STOPPED_BY_CONSTRAINT
                break
            if robot.arm_halted():
                stop()
                status, message = MoveStatus.HALTED, "the arm's safety halted it (missed heartbeat) during the move"
                break
            te = sample.t - t0
            if primitive.done(te, sample):
                stop()
                status = MoveStatus.COMPLETED
                break
            if te >= timeout - 1e-9:
                stop()
                status = MoveStatus.TIMEOUT
                break
    finally:
        for c in rows:
            c.row().disarm()
    te = sample.t - t0
    progress = 1.0 if status is MoveStatus.COMPLETED else primitive.progress(te, sample)
    if status is MoveStatus.STOPPED_BY_CONSTRAINT:
        message = "stopped by " + ", ".join(f"{e.name} ({e.value:.4g} {e.constraint.unit} at t = {e.time:.3f} s)"
                                            for e in ended)
    elif status is MoveStatus.COMPLETED:
        message = f"{primitive.name} completed in {te:.3f} s"
    elif status is MoveStatus.TIMEOUT:
        message = f"{primitive.name} timed out after {te:.3f} s"
    disp = sample.T_world_ee[:3, 3] - T_start[:3, 3]
    return MoveResult(status=status, progress=progress, ended_by=ended, duration=te, start_time=t0,
                      end_time=sample.t, distance=float(np.linalg.norm(disp)), displacement=disp,
                      T_start=T_start, T_end=sample.T_world_ee.copy(), primitive=primitive.describe(),
                      message=message, ticks=ticks, regulated_ticks=regulated, trace=trace,
                      end_wrench=sample.wrench_ee.copy())
