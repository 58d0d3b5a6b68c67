"""The compiled fast path of QPController for its default terms.

Profiling the modular tick (Python orchestration of one kernel per term) put about 15 us of its 45 us in the
orchestration itself: method calls, attribute look-ups and some thirteen compiled-function dispatches. When a
controller holds exactly the default terms (FrameTask, ManipulabilityTask, PostureTask, BaseTask when there is a
base, DampingTask; VelocityLimit, JointLimitDamper; projected hierarchy) this module builds the same QP with one
call of :func:`wbc.control.fast_kernel.default_qp`, which composes the very kernels the terms use and also does the
kinematics (from Pinocchio's Jacobian to the robot's buffers). The task objects stay the
source of every parameter: their settings are packed again whenever one was assigned (wbc.settings.revision), and
their arrays are passed to the kernel as they are, so a change takes effect at the next tick.
A test checks that both paths build the same QP; ``QPController(fast_path=False)`` forces the modular build.
"""

from __future__ import annotations

import numpy as np

from wbc.constraints import JointLimitDamper, LockedJoints, VelocityLimit
from wbc.control import fast_kernel as K
from wbc.errors import TargetError
from wbc.settings import revision
from wbc.tasks import BaseTask, DampingTask, FrameTask, ManipulabilityTask, PostureTask


def default_terms(controller) -> tuple | None:
    """The controller's default term objects (frame, manip, posture, base or None, damping, velocity, damper, locked
    joints or None), or None if its terms are not exactly the default kinds, optionally with one LockedJoints after
    them (the arm-only moves' controller); subclasses and other terms use the modular build."""
    tasks = controller.tasks
    kinds = [type(t) for t in tasks]
    robot = controller.robot
    want = [FrameTask, ManipulabilityTask, PostureTask] + ([BaseTask] if robot.base is not None else []) + \
        [DampingTask]
    cons = [type(c) for c in controller.constraints]
    if kinds != want or cons not in ([JointLimitDamper, VelocityLimit],
                                     [JointLimitDamper, VelocityLimit, LockedJoints]):
        return None
    if controller.hierarchy != "projected" or robot._arm_slice is None:
        return None
    frame, manip, posture = tasks[0], tasks[1], tasks[2]
    base = tasks[3] if robot.base is not None else None
    if base is not None and base.frame_task is not frame:
        return None
    locked = controller.constraints[2] if len(cons) == 3 else None
    return frame, manip, posture, base, tasks[-1], controller.constraints[1], controller.constraints[0], locked


class DefaultFastPath:
    """Packs the default terms' parameters and runs :func:`wbc.control.fast_kernel.default_qp` (see the module
    docstring).

    Every array the kernel writes is a view of one float buffer ``F`` (and one integer buffer), allocated here once
    (the tick allocates nothing); ``H`` and ``cbox`` (rows c, lb, ub) are the QP of the last build, ``Hp`` and ``cp``
    its primary-only objective, for the controller's two-stage solve, and ``sol`` the objective's unconstrained
    minimiser when ``aux[A_INTERIOR]`` says it lies in the box (then it is the QP's solution).
    """

    def __init__(self, controller, terms: tuple) -> None:
        self.ctrl = controller
        self.terms = terms
        robot = controller.robot
        nq, nv, na = robot.nq, robot.nv, len(robot.arm_idx)
        self.F = np.zeros(K.fast_offsets(nq, nv, na)[-1])
        self.I = np.zeros(K.int_size(nv, na), dtype=np.int64)
        (self.p, self.aux, self.lim, self.H, self.cbox, self.c_manip, self.g, self.wm, self.wv, *_) = \
            self._views(nq, nv, na)
        self.Hp, self.cp = self.wm[K.M_HP], self.wv[K.V_CP]
        self.sol = self.wv[K.V_SOL]
        nb = robot.n_base
        self.lim[K.L_QMIN, nb:] = robot.q_min[robot.arm_idx]
        self.lim[K.L_QMAX, nb:] = robot.q_max[robot.arm_idx]
        self.lim[K.L_LOOSE] = controller._loose
        locked = terms[7]
        if locked is not None:
            self.lim[K.L_LOCKED, locked.indices(robot)] = 1.0
        self._scale = None
        self._damper_key = None
        self._revision = -1
        self._args: tuple = (None,) * 10
        p = self.p
        p[K.P_ARM0] = robot._arm_slice.start
        p[K.P_NARM] = na
        p[K.P_YAW] = robot._yaw_i
        p[K.P_NBASE] = nb
        p[K.P_HAS_BASE] = 1.0 if robot.base is not None else 0.0
        p[K.P_DAMPER] = 1.0

    def _views(self, nq: int, nv: int, na: int) -> list[np.ndarray]:
        """NumPy views of F in the kernel's layout (wbc.control.fast_kernel.fast_offsets)."""
        o = K.fast_offsets(nq, nv, na)
        shapes = [(K.N_PARAMS,), (K.N_AUX,), (K.N_LIM, nv), (nv, nv), (3, nv), (nv,), (nq,),
                  (K.N_WORK_M, nv, nv), (K.N_WORK_V, nv), (nv, 6), (6, nv), (6, 6), (6, 6), (na,), (na, 4)]
        return [self.F[o[k]:o[k + 1]].reshape(shape) for k, shape in enumerate(shapes)]

    def _pack(self) -> None:
        """Copy the terms' scalar settings into the parameter vector (when :func:`wbc.settings.revision` moved)."""
        frame, manip, posture, base, damping, vlim, damper, _ = self.terms
        robot = self.ctrl.robot
        p, lim = self.p, self.lim
        if vlim.scale != self._scale:
            self._scale = vlim.scale
            lim[K.L_VMAX] = vlim.scale * robot.v_max
            lim[K.L_VMIN] = -lim[K.L_VMAX]
        key = damper.per_joint(robot)
        if key is not self._damper_key:
            self._damper_key = key
            nb = robot.n_base
            lim[K.L_RHO_I, nb:], lim[K.L_RHO_S, nb:], lim[K.L_ETA, nb:] = key
        p[K.P_GAIN] = frame.gain
        p[K.P_SING_LAM2] = frame.singular_damping ** 2
        p[K.P_SING_M0] = frame.singular_threshold
        p[K.P_MAX_LIN] = frame.max_lin_speed
        p[K.P_ARM_ONLY] = 1.0 if manip.arm_only else 0.0
        p[K.P_POSTURE_GAIN] = posture.gain
        p[K.P_REFRESH] = manip.refresh
        p[K.P_SCALE] = 1.0 if self.ctrl.scale_to_limits else 0.0
        if base is not None:
            p[K.P_COST_NEAR] = base.cost_near
            p[K.P_COST_FAR] = base.cost_far
            p[K.P_DISTANCE] = base.distance
            p[K.P_NULL_BASE] = base.null_cost
            p[K.P_HOLD_COST] = base.hold_cost
            p[K.P_HOLD_DIST] = base.hold_distance

    def build(self, q: np.ndarray):
        """Kinematics and the QP of this tick at q (of checked shape; its finiteness is checked here, in the kernel):
        fills H and cbox; returns the robot's Kinematics."""
        frame, manip, posture = self.terms[0], self.terms[1], self.terms[2]
        robot = self.ctrl.robot
        if posture.q_ref is None:
            posture.q_ref = q[robot.arm_idx].copy()
        if revision() != self._revision or posture.q_ref is not self._args[4]:
            self._pack()
            # the settings' arrays by identity: an assignment replaces them (and advances the revision)
            self._args = (frame.twist, frame.cost, manip.cost, posture.cost, posture.q_ref, self.terms[4].cost,
                          robot._rinfo, robot._kbuf, self.F, self.I)
            self._revision = revision()
        a = self._args
        if not K.default_qp(robot.ee_jacobian_pin(q), robot._ee_R, robot._ee_t, frame.target, a[0], q, *a[1:]):
            raise TargetError(f"q is not finite: {q}")
        manip.value = self.aux[K.A_M]
        kin = robot._kin
        kin.q = q
        return kin
