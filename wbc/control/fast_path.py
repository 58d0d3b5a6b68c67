"""The compiled fast path of QPController for its default terms.

When a controller holds exactly the default terms (FrameTask, ManipulabilityTask, PostureTask, BaseTask when there
is a base, DampingTask; VelocityLimit, JointLimitDamper, optionally LockedJoints; projected hierarchy), followed by
any number of row terms (``ConstraintTerm.rows_only``: inequality rows alone, such as CollisionAvoidance), this module
builds the same QP with one call of :func:`wbc.control.fast_kernel.default_qp`, which composes the terms' own
compiled functions and also does the kinematics (from Pinocchio's Jacobian to the robot's buffers): the same QP as
the modular build, without its per-term Python orchestration (README, "Speed"). The term objects stay the source of
every parameter: their settings are packed again whenever one was assigned (wbc.settings.revision), and their arrays
are passed to the kernel as they are, so a change takes effect at the next tick. A test checks that both builds give
the same QP; ``QPController(fast_path=False)`` forces the modular build. The row terms are not compiled: the
controller asks them for their rows after the kernel, over the kinematics the kernel wrote
(:meth:`DefaultFastPath.extra_rows`).
"""

from __future__ import annotations

import numpy as np

from wbc.constraints import JointLimitDamper, LockedJoints, VelocityLimit
from wbc.control.fast_kernel import default_qp
from wbc.control.fast_layout import INTEGER, Aux, Field, Lim, Param, WorkM, WorkV, layout, views
from wbc.errors import TargetError
from wbc.settings import revision
from wbc.tasks import BaseTask, DampingTask, FrameTask, ManipulabilityTask, PostureTask

_M, _RATIO, _INTERIOR, _DAMPER = int(Aux.M), int(Aux.RATIO), int(Aux.INTERIOR), int(Aux.DAMPER)


def default_terms(controller) -> tuple | None:
    """The controller's default term objects (frame, manip, posture, base or None, damping, velocity, damper, locked
    joints or None, the tuple of row terms after them), or None if its terms are not exactly the default kinds,
    optionally with one LockedJoints after them (the arm-only moves' controller), then any row terms
    (``rows_only``); subclasses and other terms use the modular build."""
    tasks = controller.tasks
    kinds = [type(t) for t in tasks]
    robot = controller.robot
    want = [FrameTask, ManipulabilityTask, PostureTask] + ([BaseTask] if robot.base is not None else []) + \
        [DampingTask]
    cons = [type(c) for c in controller.constraints]
    n_own = 3 if cons[2:3] == [LockedJoints] else 2
    extras = tuple(controller.constraints[n_own:])
    if kinds != want or cons[:2] != [JointLimitDamper, VelocityLimit] or not all(c.rows_only for c in extras):
        return None
    if controller.hierarchy != "projected" or robot.arm_slice is None:
        return None
    frame, manip, posture = tasks[0], tasks[1], tasks[2]
    base = tasks[3] if robot.base is not None else None
    if base is not None and base.frame_task is not frame:
        return None
    locked = controller.constraints[2] if n_own == 3 else None
    return (frame, manip, posture, base, tasks[-1], controller.constraints[1], controller.constraints[0], locked,
            extras)


class DefaultFastPath:
    """Packs the default terms' parameters and runs :func:`wbc.control.fast_kernel.default_qp` (see the module
    docstring).

    Every array the kernel writes is a view of one float buffer ``F`` and one integer buffer ``I``, laid out by
    wbc.control.fast_layout and allocated here once (the tick allocates nothing). Buffers reused per tick: ``H`` and
    ``cbox`` (rows c, lb, ub) are the QP of the last build, ``Hp`` and ``cp`` its primary-only objective (for the
    controller's two-stage solve), ``metric`` the diagonal of its regularisation metric, ``sol`` the objective's
    unconstrained minimiser when :attr:`interior` says it lies in the box (then it is the QP's solution).
    """

    def __init__(self, controller, terms: tuple) -> None:
        self.ctrl = controller
        self.terms = terms
        robot = controller.robot
        nq, nv, na = robot.nq, robot.nv, len(robot.arm_idx)
        table, n_float, n_int = layout(nq, nv, na)
        self.F = np.zeros(n_float)
        self.I = np.zeros(n_int, dtype=np.int64)
        floats = [f for f in Field if f not in INTEGER]
        v = dict(zip(floats, views(self.F, table, floats), strict=True))
        ints = [f for f in Field if f in INTEGER]
        vi = dict(zip(ints, views(self.I, table, ints), strict=True))
        vi[Field.LAYOUT][:] = table
        self.p, self.aux, self.lim, self.H, self.cbox = v[Field.PARAMS], v[Field.AUX], v[Field.LIM], v[Field.H], \
            v[Field.CBOX]
        self.Hp, self.cp = v[Field.WORK_M][WorkM.HP], v[Field.WORK_V][WorkV.CP]
        self.metric, self.sol = v[Field.WORK_V][WorkV.W], v[Field.WORK_V][WorkV.SOL]
        self._vel_idx, self._locked_idx = vi[Field.VEL_IDX], vi[Field.LOCKED_IDX]
        nb = robot.n_base
        self.lim[Lim.QMIN, nb:] = robot.q_min[robot.arm_idx]
        self.lim[Lim.QMAX, nb:] = robot.q_max[robot.arm_idx]
        self.lim[Lim.LOOSE] = controller.loose_box
        locked = terms[7]
        p = self.p
        if locked is not None:
            box = locked.box(robot)
            self._locked_idx[:len(box.lb_idx)] = box.lb_idx
            p[Param.N_LOCKED] = len(box.lb_idx)
        self._scale = None
        self._damper_key = None
        self._revision = -1
        self._args: tuple = (None,) * 10
        self._buffers = robot.buffers
        p[Param.ARM0] = robot.arm_slice.start
        p[Param.NARM] = na
        p[Param.YAW] = robot.yaw_index
        p[Param.NBASE] = nb
        p[Param.HAS_BASE] = 1.0 if robot.base is not None else 0.0
        p[Param.DAMPER] = 1.0

    @property
    def manipulability(self) -> float:
        """The climbed manipulability at its last refresh."""
        return float(self.aux[_M])

    @property
    def ratio(self) -> float:
        """The uniform scaling's ratio of the last build (0 when not computed)."""
        return float(self.aux[_RATIO])

    @property
    def interior(self) -> bool:
        """Whether the last build's unconstrained minimiser (``sol``) lies in its box."""
        return bool(self.aux[_INTERIOR])

    @property
    def damper_active(self) -> bool:
        """Whether a joint-limit damper bound was active in the last build."""
        return bool(self.aux[_DAMPER])

    def _pack(self) -> None:
        """Copy the terms' scalar settings into the parameter vector (when :func:`wbc.settings.revision` moved)."""
        frame, manip, posture, base, damping, vlim, damper, *_ = self.terms
        robot = self.ctrl.robot
        p, lim = self.p, self.lim
        if vlim.scale != self._scale:
            self._scale = vlim.scale
            lim[Lim.VMAX] = vlim.limits(robot)
            box = vlim.box(robot)
            n = len(box.lb_idx)
            self._vel_idx[:n] = box.lb_idx
            lim[Lim.VEL_LO, :n], lim[Lim.VEL_HI, :n] = box.lb_val, box.ub_val
            p[Param.N_VEL] = n
        key = damper.per_joint(robot)
        if key is not self._damper_key:
            self._damper_key = key
            nb = robot.n_base
            lim[Lim.RHO_I, nb:], lim[Lim.RHO_S, nb:], lim[Lim.ETA, nb:] = key
        p[Param.GAIN] = frame.gain
        p[Param.SING_LAM2] = frame.singular_damping ** 2
        p[Param.SING_M0] = frame.singular_threshold
        p[Param.MAX_LIN] = frame.max_lin_speed
        p[Param.ARM_ONLY] = 1.0 if manip.arm_only else 0.0
        p[Param.POSTURE_GAIN] = posture.gain
        p[Param.REFRESH] = manip.refresh
        p[Param.SCALE] = {"uniform": 1.0, "null_space": 2.0}.get(self.ctrl.saturation, 0.0)
        if base is not None:
            p[Param.COST_NEAR] = base.cost_near
            p[Param.COST_FAR] = base.cost_far
            p[Param.DISTANCE] = base.distance
            p[Param.NULL_BASE] = base.null_cost
            p[Param.HOLD_COST] = base.hold_cost
            p[Param.HOLD_DIST] = base.hold_distance

    def build(self, q: np.ndarray):
        """Kinematics and the QP of this tick at q (of checked shape; its finiteness is checked here, in the kernel):
        fills H and cbox; returns the robot's Kinematics (its buffers, rewritten by the next build)."""
        frame, manip, posture = self.terms[0], self.terms[1], self.terms[2]
        robot = self.ctrl.robot
        buf = self._buffers
        if posture.q_ref is None:
            posture.q_ref = q[robot.arm_idx].copy()
        if revision() != self._revision or posture.q_ref is not self._args[4]:
            self._pack()
            # the settings' arrays by identity: an assignment replaces them (and advances the revision)
            self._args = (frame.twist, frame.cost, manip.cost, posture.cost, posture.q_ref, self.terms[4].cost,
                          buf.rinfo, buf.kbuf, self.F, self.I)
            self._revision = revision()
        a = self._args
        if not default_qp(robot.ee_jacobian_pin(q), buf.ee_R, buf.ee_t, frame.target, a[0], q, *a[1:]):
            raise TargetError(f"q is not finite: {q}")
        manip.value = self.aux[_M]
        kin = buf.kin
        kin.q = q
        return kin
