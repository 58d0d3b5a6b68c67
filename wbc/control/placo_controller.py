"""The ``velocity(q, target)`` contract of :class:`wbc.RMRC` over placo's kinematics solver, for comparisons.

placo (Rhoban) solves one weighted QP per call over a configuration *displacement* dq (its floating base's 6 and every
joint of its model), minimising sum_i w_i |A_i dq - b_i|^2 of its soft tasks subject to its hard constraints, with
``b_i`` the task's full error: one solve is one Gauss-Newton step towards the task's target. To give placo the same
closed-loop behaviour as RMRC, each tick hands it an intermediate target a rate-limited step away from the current
pose, so that its frame task asks for exactly the end-effector twist RMRC commands::

    e      = [p_d - p; e_o]                                  (wbc.geometry.pose_error; world axes)
    dp     = k_lin dt (p_d - p), capped at max_lin_speed dt  [m]
    p_sub  = p + dp,   R_sub = exp(k_ang dt e_o) R           (placo's error is log(R_sub R^T) = k_ang dt e_o)

The QP placo then solves over dq (its variable; ``v = dq / dt``):

* frame task on the end-effector (position and orientation, weight 1, soft);
* the manipulability climb, as a joints task (placo's ``JointsTask``, soft, weight ``damping``) on every joint of
  the model whose targets are rewritten each tick to q + k_null dt grad M_arm(q): the row dq_j = k_null dt dM/dq_j,
  i.e. a pull of weight ``damping`` towards RMRC's null-space climb per tick, which also damps the solution near
  singularities. M_arm is the arm's own manipulability, ``robot.manipulability(q, arm_only=True)``, and its gradient
  ``robot.manipulability_gradient(q, arm_only=True)`` (zero on the base joints: their rows pull the base towards
  dq = 0), the quantity RMRC climbs by default. placo's own ``ManipulabilityTask`` is not used: it climbs the
  manipulability of the end-effector Jacobian over the planar joints and the arm, whose base columns grow with the
  lever arm, so it stretches the arm and lowers M_arm. With ``k_null=0`` the targets are q: a plain regularisation;
* joint limits (``enable_joint_limits``): q_min <= q + dq <= q_max, hard, so a joint never crosses its limit;
* velocity limits (``enable_velocity_limits``): |dq_j| <= dt v_max_j, hard, from ``robot.v_max``;
* the floating base that placo adds to every model is masked (``mask_fbase(True)``), and so are the base joints with
  ``lock_base``.

The base: placo has no wheel model for planar joints (its ``WheelTask`` needs wheel joints and a floating base), but
its ``JointSpaceHalfSpacesConstraint`` (A (q + dq) <= b, rewritten every tick) expresses the base's rows exactly:

* ``differential``: no sideways slip, -sin(yaw) dx + cos(yaw) dy = 0, as two opposite half-spaces (an equality with a
  1e-12 m slack); forward speed |cos(yaw) dx + sin(yaw) dy| <= dt v_max; placo's own limit bounds the yaw rate. The
  inputs are then v = cos(yaw) xdot + sin(yaw) ydot and omega = yawdot, with nothing lost in the projection.
* ``holonomic``: the body-frame limits |vx| <= vx_max, |vy| <= vy_max as four half-spaces (placo's per-joint limits
  are in world axes, which would let a rotated base exceed a body-frame limit by up to sqrt(2)); the inputs are the
  body-frame twist (vx, vy, wz) = (R(yaw)^T (xdot, ydot), yawdot).

The command is finally scaled uniformly into ``robot.v_max`` (a guard against the QP's tolerance; a no-op otherwise)
and, if placo's solver fails (it raises on an infeasible problem), the command is zero and ``status`` says "failed"
(``strict=True`` raises :class:`wbc.SolverError` instead). A q past a joint limit is clipped onto the limit before the
solve, so the hard limit rows stay feasible and the command leads back inside.

placo's model is read from a URDF that :mod:`wbc.model.urdf_export` writes from ``robot.model`` itself (the controlled
joints only; locked joints are fixed frames), in a temporary directory, without collision geometry, so placo computes
the very kinematics the RobotModel uses whatever file the RobotModel came from. The constructor checks it: placo's
end-effector pose must match ``robot.fk`` within ``FK_TOL_M`` [m] and ``FK_TOL_RAD`` [rad] at the neutral
configuration and at a few seeded ones within the limits, else :class:`wbc.ModelError`.
"""

from __future__ import annotations

import math
import pathlib
import tempfile

import numpy as np
import pinocchio as pin

from wbc.control.rmrc import pose_law_gains, scale_to_limits
from wbc.errors import ConfigError, ModelError, SolverError
from wbc.geometry.pose_error import check_target, check_twist, pose_error_into
from wbc.geometry.rotations import rotation_angle
from wbc.geometry.validation import positive
from wbc.model.robot_model import RobotModel
from wbc.model.urdf_export import urdf_from_model

_NONHOLONOMIC_SLACK = 1e-12  # [m] per tick: the two opposite half-spaces of the no-slip equality
FK_TOL_M = 1e-6     # [m] placo's end-effector position against robot.fk at the construction check
FK_TOL_RAD = 1e-6   # [rad] likewise for its orientation
_FK_CHECKS = 4      # seeded configurations checked besides the neutral one


def _load_placo_robot(robot: RobotModel):
    """placo's RobotWrapper over the URDF of ``robot.model``, written to and read from a temporary directory; the
    URDF has no geometry and placo is told to ignore collision pairs, so it has none to report on."""
    import placo

    with tempfile.TemporaryDirectory(prefix="wbc_placo_") as tmp:
        path = pathlib.Path(tmp) / "robot.urdf"
        path.write_text(urdf_from_model(robot.model, name="wbc_robot"))
        return placo.RobotWrapper(str(path), int(placo.Flags.ignore_collisions))


def _check_configurations(robot: RobotModel) -> list[np.ndarray]:
    """The neutral configuration and ``_FK_CHECKS`` seeded ones, uniform within the limits (+-pi where unbounded)."""
    rng = np.random.default_rng(0)
    lo = np.where(np.isfinite(robot.q_min), robot.q_min, -math.pi)
    hi = np.where(np.isfinite(robot.q_max), robot.q_max, math.pi)
    return [robot.neutral()] + [rng.uniform(lo, hi) for _ in range(_FK_CHECKS)]


class PlacoController:
    """End-effector pose control through placo's ``KinematicsSolver`` with RMRC's gains (see the module docstring).

    Parameters: ``k_lin`` [1/s] and ``k_ang`` [1/s] task gains, ``max_lin_speed`` [m/s] cap on the commanded linear
    speed, ``k_null`` gain of the arm-manipulability climb (0: none, the joints task then only regularises),
    ``damping`` the weight of the joints task (the pull towards q + k_null dt grad M_arm), ``lock_base`` masks the
    base joints (arm-only moves), ``strict`` raises :class:`wbc.SolverError` on a failed solve instead of returning a
    zero command. Raises :class:`wbc.ModelError` if placo's kinematics of the exported model disagree with the
    RobotModel's.

    After each call: ``status`` ("ok" or "failed"), ``last_error`` (6,) pose error, ``last_manipulability`` the arm's
    manipulability M_arm at q (the climbed quantity, as RMRC's), ``last_dq`` placo's displacement over its own DoFs.
    Implements :class:`wbc.control.protocol.Controller`.
    """

    def __init__(self, robot: RobotModel, dt: float = 0.002, k_lin: float = 4.0, k_ang: float = 4.0,
                 max_lin_speed: float = 0.5, k_null: float = 2.0, damping: float = 1e-5,
                 lock_base: bool = False, strict: bool = False) -> None:
        if not isinstance(robot, RobotModel):
            raise ConfigError(f"robot must be a wbc.RobotModel; got {type(robot).__name__}")
        self.robot = robot
        self.dt, self.k_lin, self.k_ang, self.max_lin_speed, self.k_null = pose_law_gains(dt, k_lin, k_ang,
                                                                                          max_lin_speed, k_null)
        self.damping = positive("damping", damping)
        self.lock_base = bool(lock_base)
        self.strict = bool(strict)

        self.placo_robot = pr = _load_placo_robot(robot)
        names = list(pr.joint_names())
        if sorted(names) != sorted(robot.joint_names):
            raise ModelError(f"placo's model has joints {names}; the RobotModel has {list(robot.joint_names)}")
        if robot.ee_frame not in pr.frame_names():
            raise ModelError(f"placo's model has no frame {robot.ee_frame!r}")
        self._q_full = np.array(pr.state.q, dtype=float)  # floating base at identity, every joint at zero
        self._q_off = np.array([pr.get_joint_offset(n) for n in robot.joint_names], dtype=int)
        self._v_off = np.array([pr.get_joint_v_offset(n) for n in robot.joint_names], dtype=int)
        if pr.model.nq != len(self._q_full) or pr.model.nv != pr.model.nq - 1 or len(set(self._q_off)) != robot.nq:
            raise ModelError(f"placo's model of the robot has nq={pr.model.nq}, nv={pr.model.nv}; expected a floating "
                             "base (7, 6) plus one coordinate per joint")
        self._check_kinematics()
        self._arm_v = self._v_off[robot.arm_idx]
        self._q_lo = robot.q_min.copy()
        self._q_hi = robot.q_max.copy()

        solver = pr.make_solver()
        solver.dt = self.dt
        solver.mask_fbase(True)
        has_base = robot.base is not None
        if self.lock_base and has_base:
            for n in robot.base_joints:
                solver.mask_dof(n)
        # limits from the RobotModel (they may override the model's: placo reads [0, 0] as "no limits")
        for n in robot.arm_joints:
            i = robot.model.idx_qs[robot.model.getJointId(n)]
            pr.set_joint_limits(n, float(robot.q_min[i]), float(robot.q_max[i]))
        for n, vmax in zip(robot.arm_joints, robot.v_max[robot.n_base:], strict=True):
            pr.set_velocity_limit(n, float(vmax))
        solver.enable_joint_limits(True)
        solver.enable_velocity_limits(True)

        self._base_rows = None
        if has_base:
            x, y, yaw = robot.base_joints
            vb = robot.v_max[: robot.n_base]
            if robot.base.kind == "differential":
                v_lin, w_max = float(vb[0]), float(vb[1])
                self._lin_max = np.array([v_lin, v_lin])  # forward |v|; the sideways rows carry the no-slip slack
                pr.set_velocity_limit(x, v_lin)
                pr.set_velocity_limit(y, v_lin)
            else:
                vx, vy, w_max = (float(a) for a in vb)
                self._lin_max = np.array([vx, vy])
                pr.set_velocity_limit(x, math.hypot(vx, vy))
                pr.set_velocity_limit(y, math.hypot(vx, vy))
            pr.set_velocity_limit(yaw, w_max)
            if not self.lock_base:
                self._A = np.zeros((4, pr.model.nq))
                self._b = np.zeros(4)
                self._ix, self._iy = (int(pr.get_joint_offset(n)) for n in (x, y))
                self._base_rows = solver.add_joint_space_half_spaces_constraint(self._A, self._b)
                self._base_rows.configure("base", "hard", 1.0)  # placo's default for this constraint is soft
        self._yaw_i = robot.yaw_index

        self.frame_task = solver.add_frame_task(robot.ee_frame, np.eye(4))
        self.frame_task.configure("ee", "soft", 1.0, 1.0)
        self.joints_task = solver.add_joints_task()
        self.joints_task.configure("manipulability", "soft", self.damping)
        self._joint_names = robot.joint_names
        self._q_pull = np.zeros(robot.nq)
        self.solver = solver
        self._v = np.zeros(robot.nv)
        self._e = np.zeros(6)
        self._ff = np.zeros(6)
        self.status = "ok"
        self.last_error = np.zeros(6)
        self.last_manipulability = 0.0
        self.last_dq = np.zeros(pr.model.nv)

    @property
    def tracking_gain(self) -> float:
        """The pose law's linear rate gain k_lin [1/s] (the controller protocol's)."""
        return self.k_lin

    def _set_state(self, q: np.ndarray) -> None:
        """placo's configuration to q (floating base at identity) and its kinematics updated."""
        qf = self._q_full
        qf[self._q_off] = q
        self.placo_robot.state.q = qf
        self.placo_robot.update_kinematics()

    def _check_kinematics(self) -> None:
        """:class:`ModelError` unless placo's end-effector pose matches ``robot.fk`` (see the module docstring)."""
        robot, pr = self.robot, self.placo_robot
        worst = (-1.0, 0.0, 0.0, None)  # (score, dp, da, q); score = max(dp / FK_TOL_M, da / FK_TOL_RAD), NaN as inf
        for q in _check_configurations(robot):
            self._set_state(q)
            T_placo = np.asarray(pr.get_T_world_frame(robot.ee_frame))
            T = robot.fk(q)
            dp = float(np.linalg.norm(T_placo[:3, 3] - T[:3, 3]))
            da = rotation_angle(T_placo[:3, :3], T[:3, :3])
            score = max(dp / FK_TOL_M, da / FK_TOL_RAD)
            score = score if math.isfinite(score) else math.inf
            if score > worst[0]:
                worst = (score, dp, da, q)
        score, dp, da, q = worst
        if score > 1.0:
            raise ModelError(f"placo's forward kinematics of frame {robot.ee_frame!r} disagree with the RobotModel's "
                             f"by {dp:.3g} m and {da:.3g} rad at q = {np.round(q, 4).tolist()} (tolerances "
                             f"{FK_TOL_M} m, {FK_TOL_RAD} rad)")

    def _update_base_rows(self, yaw: float, qx: float, qy: float) -> None:
        """Rows of A (q + dq) <= b for the base at heading yaw: forward and sideways displacement bounds."""
        c, s = math.cos(yaw), math.sin(yaw)
        A, b, ix, iy = self._A, self._b, self._ix, self._iy
        dt = self.dt
        fwd = c * qx + s * qy
        side = -s * qx + c * qy
        A[0, ix], A[0, iy], b[0] = c, s, fwd + dt * self._lin_max[0]
        A[1, ix], A[1, iy], b[1] = -c, -s, -fwd + dt * self._lin_max[0]
        side_max = _NONHOLONOMIC_SLACK if self.robot.base.kind == "differential" else dt * self._lin_max[1]
        A[2, ix], A[2, iy], b[2] = -s, c, side + side_max
        A[3, ix], A[3, iy], b[3] = s, -c, -side + side_max
        self._base_rows.A = A
        self._base_rows.b = b

    def velocity(self, q: np.ndarray, target: np.ndarray, twist: np.ndarray | None = None) -> np.ndarray:
        """Command v (nv,) in ``robot.input_names`` order for world target pose ``target`` (4, 4); finite, within
        ``robot.v_max``. ``twist``: the target's world twist [v; w] (6,) when it moves (feed-forward, added to the
        step), else None. Raises :class:`wbc.TargetError` for a malformed or non-finite q, target or twist."""
        robot = self.robot
        q = robot.check_q(q)
        T_d = check_target(target)
        ff = check_twist(twist, self._ff)
        pr = self.placo_robot
        qc = np.clip(q, self._q_lo, self._q_hi)  # a joint already past a limit: solve from the limit (feasible)
        self._set_state(qc)
        T = pr.get_T_world_frame(robot.ee_frame)
        e = self._e
        pose_error_into(np.ascontiguousarray(T), T_d, e)
        dt = self.dt
        dp = self.k_lin * dt * e[:3]
        step = float(np.linalg.norm(dp))
        if step > self.max_lin_speed * dt:
            dp *= self.max_lin_speed * dt / step
        T_sub = np.array(T)
        T_sub[:3, 3] += dp + ff[:3] * dt
        T_sub[:3, :3] = pin.exp3((self.k_ang * e[3:] + ff[3:]) * dt) @ T[:3, :3]
        self.frame_task.T_world_frame = T_sub
        pull = self._q_pull
        pull[:] = qc
        if self.k_null > 0.0:
            M, grad = robot.manipulability_and_gradient(robot.kinematics(qc), arm_only=True)
            pull += (self.k_null * dt) * grad
            self.last_manipulability = M
        task = self.joints_task
        for name, target in zip(self._joint_names, pull.tolist(), strict=True):
            task.set_joint(name, target)
        if self._base_rows is not None:
            self._update_base_rows(float(qc[self._yaw_i]), float(qc[robot.base_idx[0]]), float(qc[robot.base_idx[1]]))
        v = self._v
        v[:] = 0.0
        self.last_error[:] = e
        try:
            dq = self.solver.solve(False)
            message = "" if np.all(np.isfinite(dq)) else "placo returned a non-finite solution"
        except RuntimeError as exc:  # placo raises RuntimeError("QPError: ...") on an infeasible problem
            message = str(exc)
        if message:
            self.status = "failed"
            if self.strict:
                raise SolverError(f"placo's kinematics solver failed: {message}", problem=self.solver.problem)
            return v.copy()
        self.status = "ok"
        self.last_dq = dq
        v[robot.n_base:] = dq[self._arm_v] / dt
        if robot.base is not None and not self.lock_base:
            ix, iy, iyaw = self._v_off[robot.base_idx]
            xd, yd, wd = dq[ix] / dt, dq[iy] / dt, dq[iyaw] / dt
            c, s = math.cos(qc[self._yaw_i]), math.sin(qc[self._yaw_i])
            if robot.base.kind == "differential":
                v[0], v[1] = c * xd + s * yd, wd
            else:
                v[0], v[1], v[2] = c * xd + s * yd, -s * xd + c * yd, wd
        return scale_to_limits(v, robot.v_max).copy()
