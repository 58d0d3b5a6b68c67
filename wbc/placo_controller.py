"""The ``velocity(q, target)`` contract of :class:`wbc.RMRC` over placo's kinematics solver, for comparisons.

placo (Rhoban) solves one weighted QP per call over a configuration *displacement* dq (its floating base's 6 and every
joint of the URDF), minimising sum_i w_i |A_i dq - b_i|^2 of its soft tasks subject to its hard constraints, with
``b_i`` the task's full error: one solve is one Gauss-Newton step towards the task's target. To give placo the same
closed-loop behaviour as RMRC, each tick hands it an intermediate target a rate-limited step away from the current
pose, so that its frame task asks for exactly the end-effector twist RMRC commands::

    e      = [p_d - p; e_o]                                  (wbc.kernels.pose_error; world axes)
    dp     = k_lin dt (p_d - p), capped at max_lin_speed dt  [m]
    p_sub  = p + dp,   R_sub = exp(k_ang dt e_o) R           (placo's error is log(R_sub R^T) = k_ang dt e_o)

The QP placo then solves over dq (its variable; ``v = dq / dt``):

* frame task on the end-effector (position and orientation, weight 1, soft);
* manipulability task (placo's ``ManipulabilityTask``, type "both"): placo writes it as the soft row
  lambda dq = grad M / (2 lambda) on every non-floating-base DoF, i.e. a pull of weight ``w lambda^2`` towards
  dq_0 = grad M / (2 lambda^2). With lambda = 1 / sqrt(2 k_null dt) the pull is dq_0 = k_null dt grad M, RMRC's
  null-space climb per tick, and w lambda^2 = ``damping`` (default 1e-5) also damps the solution near singularities.
  placo's M is that of the end-effector Jacobian over the planar joints (x, y, yaw) and the arm, not over the
  differential base's (v, omega): the gradient differs from RMRC's for a differential base;
* joint limits (``enable_joint_limits``): q_min <= q + dq <= q_max, hard, so a joint never crosses its limit;
* velocity limits (``enable_velocity_limits``): |dq_j| <= dt v_max_j, hard, from ``robot.v_max``;
* the floating base that placo adds to every URDF is masked (``mask_fbase(True)``); joints the RobotModel locks (the
  pan-tilt unit) are masked and held at zero; with ``base=None`` the planar joints are masked too.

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

placo needs a URDF: ``robot.source`` is used if it is one, otherwise (an MJCF) a URDF is generated from it with
:func:`wbc.sim.urdf.urdf_from_mjcf` (imported here, so that ``import wbc`` does not import MuJoCo).
"""

from __future__ import annotations

import math
import pathlib
import tempfile

import numpy as np
import pinocchio as pin

from . import kernels
from .errors import ConfigError, ModelError, SolverError, positive
from .pose_error import check_target, check_twist
from .rmrc import pose_law_gains, scale_to_limits
from .robot_model import RobotModel

_NONHOLONOMIC_SLACK = 1e-12  # [m] per tick: the two opposite half-spaces of the no-slip equality


def _load_placo_robot(robot: RobotModel):
    import placo

    source = str(robot.source or "")
    if not source or not pathlib.Path(source).is_file():
        raise ConfigError("PlacoController needs a RobotModel built from a URDF or MJCF file (RobotModel.from_urdf / "
                          f"from_mjcf); this one has source {source!r}")
    if source.lower().endswith(".urdf"):
        return placo.RobotWrapper(source)
    from wbc.sim.urdf import urdf_from_mjcf

    with tempfile.TemporaryDirectory(prefix="wbc_placo_") as tmp:
        path = pathlib.Path(tmp) / (pathlib.Path(source).stem + ".urdf")
        path.write_text(urdf_from_mjcf(source))
        return placo.RobotWrapper(str(path))


class PlacoController:
    """End-effector pose control through placo's ``KinematicsSolver`` with RMRC's gains (see the module docstring).

    Parameters: ``k_lin`` [1/s] and ``k_ang`` [1/s] task gains, ``max_lin_speed`` [m/s] cap on the commanded linear
    speed, ``k_null`` gain of the manipulability climb (0 replaces the manipulability task by a plain regularisation
    of weight ``damping``), ``damping`` the weight w lambda^2 of placo's manipulability (or regularisation) row,
    ``lock_base`` masks the base joints (arm-only moves), ``strict`` raises :class:`wbc.SolverError` on a failed solve
    instead of returning a zero command.

    After each call: ``status`` ("ok" or "failed"), ``last_error`` (6,) pose error, ``last_manipulability`` (placo's
    M of the planar-joint and arm Jacobian), ``last_dq`` placo's displacement over its own DoFs.
    """

    def __init__(self, robot: RobotModel, dt: float = 0.002, k_lin: float = 4.0, k_ang: float = 4.0,
                 max_lin_speed: float = 0.5, k_null: float = 2.0, damping: float = 1e-5,
                 lock_base: bool = False, strict: bool = False) -> None:
        import placo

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
        missing = [n for n in robot.joint_names if n not in names]
        if missing:
            raise ModelError(f"placo's model of {robot.source!r} lacks joints {missing}; it has {names}")
        if robot.ee_frame not in pr.frame_names():
            raise ModelError(f"placo's model has no frame {robot.ee_frame!r}")
        self._q_full = np.array(pr.state.q, dtype=float)  # floating base at identity, every joint at zero
        self._q_off = np.array([pr.get_joint_offset(n) for n in robot.joint_names], dtype=int)
        self._v_off = np.array([pr.get_joint_v_offset(n) for n in robot.joint_names], dtype=int)
        self._arm_v = self._v_off[robot.arm_idx]
        self._q_lo = robot.q_min.copy()
        self._q_hi = robot.q_max.copy()

        solver = pr.make_solver() if hasattr(pr, "make_solver") else placo.KinematicsSolver(pr)
        solver.dt = self.dt
        solver.mask_fbase(True)
        for n in names:
            if n not in robot.joint_names:
                solver.mask_dof(n)
        has_base = robot.base is not None
        if self.lock_base and has_base:
            for n in robot.base_joints:
                solver.mask_dof(n)
        # limits from the RobotModel (they may override the file's)
        for n, lo, hi in zip(robot.joint_names, robot.q_min, robot.q_max, strict=True):
            if n in robot.arm_joints:
                pr.set_joint_limits(n, float(lo), float(hi))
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
        self._yaw_i = robot._yaw_i

        self.frame_task = solver.add_frame_task(robot.ee_frame, np.eye(4))
        self.frame_task.configure("ee", "soft", 1.0, 1.0)
        if self.k_null > 0.0:
            lam = 1.0 / math.sqrt(2.0 * self.k_null * self.dt)
            self.manipulability_task = solver.add_manipulability_task(robot.ee_frame, "both", lam)
            self.manipulability_task.configure("manipulability", "soft", self.damping / lam**2)
        else:
            self.manipulability_task = None
            solver.add_regularization_task(self.damping)
        self.solver = solver
        self._v = np.zeros(robot.nv)
        self._e = np.zeros(6)
        self._ff = np.zeros(6)
        self.status = "ok"
        self.last_error = np.zeros(6)
        self.last_manipulability = 0.0
        self.last_dq = np.zeros(pr.model.nv)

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
        qf = self._q_full
        qf[self._q_off] = qc
        pr.state.q = qf
        pr.update_kinematics()
        T = pr.get_T_world_frame(robot.ee_frame)
        e = self._e
        kernels.pose_error(np.ascontiguousarray(T), T_d, e)
        dt = self.dt
        dp = self.k_lin * dt * e[:3]
        step = float(np.linalg.norm(dp))
        if step > self.max_lin_speed * dt:
            dp *= self.max_lin_speed * dt / step
        T_sub = np.array(T)
        T_sub[:3, 3] += dp + ff[:3] * dt
        T_sub[:3, :3] = pin.exp3((self.k_ang * e[3:] + ff[3:]) * dt) @ T[:3, :3]
        self.frame_task.T_world_frame = T_sub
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
        if self.manipulability_task is not None:
            self.last_manipulability = float(self.manipulability_task.manipulability)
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
