"""The compiled fast path of QPController for its default terms.

Profiling the modular tick (Python orchestration of one kernel per term) put about 15 us of its 45 us in the
orchestration itself: method calls, attribute look-ups and some thirteen compiled-function dispatches. When a
controller holds exactly the default terms (FrameTask, ManipulabilityTask, PostureTask, BaseTask when there is a
base, DampingTask; VelocityLimit, JointLimitDamper; projected hierarchy) this module builds the same QP with one
call of :func:`wbc.kernels.default_qp`, which composes the very kernels the terms use. The task objects stay the
source of every parameter: they are read each tick, so changing a cost or a gain on them takes effect at once.
A test checks that both paths build the same QP; ``QPController(fast_path=False)`` forces the modular build.
"""

from __future__ import annotations

import numpy as np

from wbc.constraints import JointLimitDamper, LockedJoints, VelocityLimit
from wbc.tasks import BaseTask, DampingTask, FrameTask, ManipulabilityTask, PostureTask

from . import kernels as K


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
    """Packs the default terms' parameters and runs :func:`wbc.kernels.default_qp` (see the module docstring).

    Every array the kernel writes is allocated here once (the tick allocates nothing); ``Hp`` and ``cp`` are the
    primary-only objective of the last build, for the controller's two-stage solve.
    """

    def __init__(self, controller, terms: tuple) -> None:
        self.ctrl = controller
        self.terms = terms
        robot = controller.robot
        nv, na = robot.nv, len(robot.arm_idx)
        self.p = np.zeros(K.N_PARAMS)
        self.aux = np.zeros(K.N_AUX)
        self.c_manip = np.zeros(nv)
        self.g = np.zeros(robot.nq)
        self.cbox = np.zeros((3, nv))
        self.lim = np.zeros((K.N_LIM, nv))
        nb = robot.n_base
        self.lim[K.L_QMIN, nb:] = robot.q_min[robot.arm_idx]
        self.lim[K.L_QMAX, nb:] = robot.q_max[robot.arm_idx]
        self.lim[K.L_LOOSE] = controller._loose
        locked = terms[7]
        if locked is not None:
            self.lim[K.L_LOCKED, locked.indices(robot)] = 1.0
        self.wm = np.zeros((K.N_WORK_M, nv, nv))
        self.wv = np.zeros((K.N_WORK_V, nv))
        self.Hp, self.cp = self.wm[K.M_HP], self.wv[K.V_CP]
        self._X, self._Y = np.zeros((nv, 6)), np.zeros((6, nv))
        self._L6, self._JX = np.zeros((6, 6)), np.zeros((6, 6))
        self._ga = np.zeros(na)
        self._iw = np.zeros(2 * na + 2 + nv, dtype=np.int64)
        self._fv = np.zeros((na, 4))
        self._scale = None
        self._damper_key = None
        self.tick = 0
        p = self.p
        p[K.P_ARM0] = robot._arm_slice.start
        p[K.P_NARM] = na
        p[K.P_YAW] = robot._yaw_i
        p[K.P_NBASE] = nb
        p[K.P_HAS_BASE] = 1.0 if robot.base is not None else 0.0

    def build(self, kin, H: np.ndarray) -> np.ndarray:
        """Fill H and return cbox (rows c, lb, ub) for this tick."""
        frame, manip, posture, base, damping, vlim, damper, _ = self.terms
        robot = self.ctrl.robot
        p, lim = self.p, self.lim
        if vlim.scale != self._scale:
            self._scale = vlim.scale
            lim[K.L_VMAX] = vlim.scale * robot.v_max
        key = damper.per_joint(robot)
        if key is not self._damper_key:
            self._damper_key = key
            nb = robot.n_base
            lim[K.L_RHO_I, nb:], lim[K.L_RHO_S, nb:], lim[K.L_ETA, nb:] = key
        p[K.P_GAIN] = frame.gain
        p[K.P_MAX_LIN] = frame.max_lin_speed
        p[K.P_MANIP_COST] = manip.cost[0]
        p[K.P_RECOMPUTE] = 1.0 if self.tick % manip.refresh == 0 else 0.0
        p[K.P_ARM_ONLY] = 1.0 if manip.arm_only else 0.0
        p[K.P_POSTURE_GAIN] = posture.gain
        if base is not None:
            p[K.P_COST_NEAR] = base.cost_near
            p[K.P_COST_FAR] = base.cost_far
            p[K.P_DISTANCE] = base.distance
        p[K.P_DAMPER] = 1.0
        p[K.P_SCALE] = 1.0 if self.ctrl.scale_to_limits else 0.0
        if posture.q_ref is None:
            posture.q_ref = kin.q[robot.arm_idx].copy()
        dB = robot._dB_yaw
        if robot.base is not None:     # dB/dyaw of the input map, as RobotModel.manipulability_and_gradient
            robot.manipulability_dB(kin.q)
        K.default_qp(kin.Jq, kin.J, kin.T, kin.B, dB, frame.target, frame.twist, kin.q, frame.cost, posture.cost,
                     posture.q_ref, damping.cost, lim, p, self.c_manip, self.g, H, self.cbox, self.aux, self.wm,
                     self.wv, self._X, self._Y, self._L6, self._JX, self._ga, self._iw, self._fv)
        self.tick += 1
        manip.value = self.aux[K.A_M]
        return self.cbox
