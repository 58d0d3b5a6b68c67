"""The compiled build of QPController's default terms (wbc.control.fast_path): one call that composes the terms' own
compiled functions over the buffers of wbc.control.fast_layout.

The kernel takes Pinocchio's frame Jacobian and placement, the task objects' own arrays, the robot's kinematics
buffers and the fast path's float and integer buffers: 15 arguments, so that the call itself stays cheap (numba
unboxes every argument on every call, about 0.1 us each).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from wbc.constraints.constraint import merge_bounds
from wbc.constraints.joint_limit_damper import damper_bounds_sparse
from wbc.control.fast_layout import Aux, Field, Lim, Param, WorkM, WorkV, table_of, view1, view2, view3
from wbc.control.projected_hierarchy import add_projected_rows, floor_metric, projector_factors
from wbc.control.uniform_scale import uniform_scale
from wbc.geometry.pose_error import pose_error_into
from wbc.model.kinematics import RobotInfo, kin_views, whole_body
from wbc.model.manipulability import manipulability_gradient, manipulability_gradient_chain_ws
from wbc.tasks.base_task import (
    add_base_weight,
    held_metric_factors,
    hold_keeps_manipulability,
    hold_weight,
    metric_weight,
    position_error2,
)
from wbc.tasks.damping_task import add_damping
from wbc.tasks.frame_task import pose_rate, singular_damping_bounded
from wbc.tasks.manipulability_task import accumulate_linear
from wbc.tasks.posture_task import accumulate_selection
from wbc.tasks.task import accumulate_weighted


@njit(cache=True)
def default_qp(Jpin: np.ndarray, R: np.ndarray, t: np.ndarray, Td: np.ndarray, ff: np.ndarray, q: np.ndarray,
               frame_cost: np.ndarray, manip_cost: np.ndarray, posture_cost: np.ndarray, q_ref: np.ndarray,
               damping_cost: np.ndarray, rinfo: np.ndarray, kbuf: np.ndarray, F: np.ndarray, iw: np.ndarray) -> bool:
    """The QP of QPController's default terms in one compiled pass, from the same functions the terms use.

    First the kinematics (:func:`wbc.model.kinematics.whole_body`: Pinocchio's Jpin and (R, t) into the robot's
    buffer kbuf), then the terms: FrameTask (primary: :func:`~wbc.tasks.frame_task.pose_rate`, then
    :func:`~wbc.tasks.task.accumulate_weighted`), ManipulabilityTask and PostureTask (secondary, projected),
    BaseTask and DampingTask (the projection's metric, which acts in the null space, and the base's null-space
    weight with its hold; the range space is damped only near singularities,
    :func:`~wbc.tasks.frame_task.singular_damping_bounded`), VelocityLimit and LockedJoints (their boxes, packed from
    the terms), then JointLimitDamper (the box, in priority order: :func:`~wbc.constraints.constraint.merge_bounds`),
    then the uniform scaling into the velocity limits (Param.SCALE 1; with 2 the objective's unconstrained minimiser
    alone, unscaled, for the saturation in the null space). Writes H, and c, lb, ub as the rows of
    Field.CBOX; the primary-only objective (pose task and metric, scaled alike) into WorkM.HP and WorkV.CP for the
    two-stage solve; Field.AUX receives the pose error, the manipulability, the base cost, the damper flag, the
    scaling ratio and whether the objective's unconstrained minimiser (WorkV.SOL) lies in the box. Every array named
    here is a view of F or iw (wbc.control.fast_layout) or kbuf; the kernel allocates nothing. The task arrays
    (costs, q_ref) are passed as they are, so that changes made to them in place are seen. wbc.control.fast_path
    packs the parameters from the term objects; a test checks the result equals the modular build. Returns False
    (and builds nothing) if q is not finite.
    """
    for i in range(q.shape[0]):
        if not math.isfinite(q[i]):
            return False
    nq = Jpin.shape[1]
    nv = rinfo[RobotInfo.NV]
    whole_body(Jpin, R, t, q, rinfo, kbuf)
    Jq, B, J, T, dB = kin_views(kbuf, nq, nv)
    L = table_of(iw)
    p, aux, c_manip, g, ga = (view1(F, L, Field.PARAMS), view1(F, L, Field.AUX), view1(F, L, Field.C_MANIP),
                              view1(F, L, Field.GRAD), view1(F, L, Field.GA))
    lim, H, cbox, wv = view2(F, L, Field.LIM), view2(F, L, Field.H), view2(F, L, Field.CBOX), view2(F, L, Field.WORK_V)
    X, Y, L6, JX, fv = (view2(F, L, Field.X), view2(F, L, Field.Y), view2(F, L, Field.L6), view2(F, L, Field.JX),
                        view2(F, L, Field.FV))
    wm = view3(F, L, Field.WORK_M)
    nb = int(p[Param.NBASE])
    Hp = wm[WorkM.HP]
    c2, cp, w, h2 = wv[WorkV.C2], wv[WorkV.CP], wv[WorkV.W], wv[WorkV.H2]
    c = cbox[0]
    for i in range(nv):
        c[i] = 0.0
        c2[i] = 0.0
        h2[i] = 0.0
        w[i] = 0.0
        for j in range(nv):
            H[i, j] = 0.0
    # primary: the pose task, rate gain e with the linear part capped, plus the feed-forward twist
    e = aux[Aux.E:Aux.E + 6]
    pose_error_into(T, Td, e)
    r = wv[WorkV.ROW, :6]     # the row work vector is free until the projection, which reads r before using it
    pose_rate(e, p[Param.GAIN], p[Param.GAIN], p[Param.MAX_LIN], ff, 0, r)
    accumulate_weighted(J, frame_cost, r, 0.0, H, c)
    # secondary: manipulability climb (linear) and posture (selection)
    a0, na = int(p[Param.ARM0]), int(p[Param.NARM])
    tick = p[Param.TICK]
    p[Param.TICK] = tick + 1.0
    if tick % p[Param.REFRESH] == 0.0:
        if p[Param.ARM_ONLY] > 0.0:
            # work space: L6, JX, Y and X are free until the projection below
            M = manipulability_gradient_chain_ws(Jq[:, a0:a0 + na], ga, L6, JX, Y[:, :na], X[:na, 0:3], X[:na, 3:6])
            for i in range(g.shape[0]):
                g[i] = 0.0
            for i in range(na):
                g[a0 + i] = ga[i]
        else:
            M = manipulability_gradient(Jq, B, int(p[Param.YAW]), dB, g)
        accumulate_linear(B, g, -manip_cost[0], c_manip)
        aux[Aux.M] = M
    for i in range(nv):
        c2[i] += c_manip[i]
    ep = fv[:, 0]
    for k in range(na):
        ep[k] = q_ref[k] - q[a0 + k]
    accumulate_selection(nb, posture_cost, p[Param.POSTURE_GAIN], ep, h2, c2)
    # regularisers: base weight (in the metric, and its null-space part in H2) and damping
    hold = 0.0
    if p[Param.HAS_BASE] > 0.0:
        d2 = position_error2(T, Td)
        add_base_weight(p[Param.NULL_BASE], nb, h2)
        # BaseTask.null_weight's hold, decided after the projector's factors below
        hold = hold_weight(d2, ff, p[Param.NULL_BASE], p[Param.HOLD_COST], p[Param.HOLD_DIST])
        wb = metric_weight(d2, p[Param.COST_NEAR], p[Param.COST_FAR], p[Param.DISTANCE])
        aux[Aux.BASE_COST] = wb
        add_base_weight(wb, nb, w)
    add_damping(damping_cost, w)
    floor_metric(w)             # an input nothing else weighs: keeps the metric positive definite
    # the metric acts in the null space, with the secondary terms, not in the range: Hp = pose + N^T W N (the
    # primary-only objective), H = Hp + N^T H2 N (S, in a Cholesky scratch matrix free until the scaling)
    S = wm[WorkM.HF]
    for i in range(nv):
        cp[i] = c[i]
        for j in range(nv):
            Hp[i, j] = H[i, j]
            S[i, j] = 0.0
    projected = projector_factors(J, w, X, Y, L6, JX)
    if hold != 0.0 and projected:
        dh = wv[WorkV.SOL]          # free until the interior test: the held null-space metric
        for i in range(nv):
            dh[i] = w[i] + h2[i] + (hold if i < nb else 0.0)
        # work: X2 in WorkM.HOLD, the 6x6 Gram in WorkM.LW and its factor in JX (free until the uniform scaling and
        # the singular damping), gi, y, u, dc in free work vectors
        X2, dc = wm[WorkM.HOLD], wv[WorkV.DC]
        held_metric_factors(J, dh, c2, X2, dc)
        if hold_keeps_manipulability(B, g, J, X, L6, r, c2, X2, dc, wm[WorkM.LW, :6, :6], JX, wv[WorkV.GI],
                                     wv[WorkV.Y, :6], wv[WorkV.X]):
            add_base_weight(hold, nb, h2)
    # the range space is damped only near the pose task's singularities, as RMRC damps its pseudo-inverse
    # (lam2 P^T P, P = I - N, added to Hp and so to H); the projector's factor L6 bounds M_J from below, which spares
    # the exact M_J on most ticks (X, Y are all N needs: L6 and JX are free now)
    lam2 = singular_damping_bounded(J, p[Param.SING_LAM2], p[Param.SING_M0], projected, L6, w, JX, L6)
    if projected:
        add_projected_rows(X, Y, h2, c2, S, c, w, Hp, lam2, wv[WorkV.ROW])
    else:
        for i in range(nv):     # the pose task is singular to the metric: the plain sum this tick
            c[i] += c2[i]
            S[i, i] += h2[i]
            Hp[i, i] += w[i] + lam2
    for i in range(nv):
        for j in range(nv):
            H[i, j] = Hp[i, j] + S[i, j]
    # box: loose, then the velocity limits and the locked inputs (priority 3), then the joint-limit damper (2)
    lb, ub = cbox[1], cbox[2]
    for i in range(nv):
        lb[i] = -lim[Lim.LOOSE, i]
        ub[i] = lim[Lim.LOOSE, i]
    n_vel, n_locked = int(p[Param.N_VEL]), int(p[Param.N_LOCKED])
    vel_idx, locked_idx = view1(iw, L, Field.VEL_IDX)[:n_vel], view1(iw, L, Field.LOCKED_IDX)[:n_locked]
    merge_bounds(lb, ub, vel_idx, lim[Lim.VEL_LO, :n_vel], vel_idx, lim[Lim.VEL_HI, :n_vel])
    merge_bounds(lb, ub, locked_idx, lim[Lim.ZERO, :n_locked], locked_idx, lim[Lim.ZERO, :n_locked])
    aux[Aux.DAMPER] = 0.0
    if p[Param.DAMPER] > 0.0:
        lo_i, hi_i = view1(iw, L, Field.DAMPER_LO), view1(iw, L, Field.DAMPER_HI)
        lo_v, hi_v = fv[:, 1], fv[:, 2]
        counts = view1(iw, L, Field.COUNTS)
        damper_bounds_sparse(q[a0:a0 + na], lim[Lim.QMIN, nb:], lim[Lim.QMAX, nb:], lim[Lim.RHO_I, nb:],
                             lim[Lim.RHO_S, nb:], lim[Lim.ETA, nb:], nb, lo_i, lo_v, hi_i, hi_v, counts)
        if counts[0] + counts[1] > 0:
            aux[Aux.DAMPER] = 1.0
            merge_bounds(lb, ub, lo_i[:counts[0]], lo_v[:counts[0]], hi_i[:counts[1]], hi_v[:counts[1]])
    aux[Aux.RATIO] = 0.0
    aux[Aux.INTERIOR] = 0.0
    if p[Param.SCALE] > 0.0:
        x = wv[WorkV.X]
        uniform = p[Param.SCALE] == 1.0     # 2: the minimiser alone, unscaled (the saturation in the null space)
        ratio = uniform_scale(H, c, lb, ub, lim[Lim.VMAX], wm[WorkM.HF], wm[WorkM.LW], x, view1(iw, L, Field.FREE),
                              uniform)
        aux[Aux.RATIO] = ratio
        if uniform and ratio > 1.0:
            for i in range(nv):
                cp[i] /= ratio
        if ratio > 0.0:
            # uniform_scale solved H x = -c on the free inputs (the others held at zero): scaled, that minimiser of
            # the objective is the QP's solution whenever it lies in the box (a convex QP's unconstrained minimum)
            s = 1.0 / ratio if uniform and ratio > 1.0 else 1.0
            sol = wv[WorkV.SOL]
            inside = True
            nf = 0
            for i in range(nv):
                if lb[i] < ub[i]:
                    sol[i] = x[nf] * s
                    nf += 1
                    if not (lb[i] <= sol[i] <= ub[i]):     # NaN fails this too
                        inside = False
                else:
                    sol[i] = 0.0
                    if lb[i] != 0.0:
                        inside = False
            aux[Aux.INTERIOR] = 1.0 if inside else 0.0
    return True
