"""The compiled build of QPController's default terms (wbc.control.fast_path), and the layout of its one work buffer.

The kernel takes Pinocchio's frame Jacobian and placement, the task objects' own arrays, the robot's kinematics
buffer and the fast path's float and integer buffers: 14 arguments, so that the call itself stays cheap (numba
unboxes every argument on every call, about 0.1 us each).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from wbc.control.kernels import (
    R_NV,
    accumulate_linear,
    accumulate_weighted,
    add_projected_rows,
    damper_bounds_sparse,
    hold_keeps_manipulability,
    kin_views,
    manipulability_gradient,
    manipulability_gradient_chain_ws,
    merge_bounds,
    merge_box,
    pose_error,
    projector_factors,
    singular_damping,
    uniform_scale,
    whole_body,
)

# layout of the scalar parameter vector of default_qp (filled by wbc.control.fast_path each tick)
# (the tick counter P_TICK is advanced by the kernel: the gradient is refreshed when P_TICK % P_REFRESH == 0)
P_GAIN, P_MAX_LIN, P_REFRESH, P_TICK, P_ARM_ONLY, P_ARM0, P_NARM, P_YAW, P_POSTURE_GAIN, P_NBASE, \
    P_COST_NEAR, P_COST_FAR, P_DISTANCE, P_HAS_BASE, P_DAMPER, P_SCALE, P_NULL_BASE, P_HOLD_COST, \
    P_HOLD_DIST, P_SING_LAM2, P_SING_M0 = range(21)
N_PARAMS = 21
# layout of the auxiliary output vector: pose error (6), manipulability, base cost, damper active, scaling ratio,
# whether the objective's unconstrained minimiser lies in the box (then it is the QP's solution, in wv[V_SOL])
A_E, A_M, A_BASE_COST, A_DAMPER, A_RATIO, A_INTERIOR = 0, 6, 7, 8, 9, 10
N_AUX = 11
# rows of default_qp's limits array lim (nv columns): q_min, q_max (arm inputs), velocity limit, loose box,
# locked-input mask, damper rho_i, rho_s, eta (arm inputs, each joint's own units)
L_QMIN, L_QMAX, L_VMAX, L_LOOSE, L_LOCKED, L_RHO_I, L_RHO_S, L_ETA, L_VMIN = range(9)
N_LIM = 9
# work matrices (nv, nv) of default_qp: Cholesky scratch (2), primary-only Hessian Hp, the hold test's scratch; work
# vectors (nv,):
# secondary c2, primary-only cp, solve scratch, the diagonals of the metric W and of the secondary Hessian H2, a row,
# the unconstrained minimiser, the climbed gradient over the inputs and a 6-vector (for the base hold)
M_LW, M_HF, M_HP, M_HOLD = range(4)
N_WORK_M = 4
V_C2, V_CP, V_X, V_W, V_H2, V_ROW, V_SOL, V_GI, V_Y = range(9)
N_WORK_V = 9


@njit(cache=True)
def fast_offsets(nq: int, nv: int, na: int) -> tuple:
    """Offsets in the fast path's float buffer of p, aux, lim, H, cbox, c_manip, g, wm, wv, X, Y, L6, JX, ga, fv, and
    its length; the integer buffer holds iw (2 na + 2 + nv)."""
    o1 = N_PARAMS
    o2 = o1 + N_AUX
    o3 = o2 + N_LIM * nv
    o4 = o3 + nv * nv
    o5 = o4 + 3 * nv
    o6 = o5 + nv
    o7 = o6 + nq
    o8 = o7 + N_WORK_M * nv * nv
    o9 = o8 + N_WORK_V * nv
    o10 = o9 + 6 * nv
    o11 = o10 + 6 * nv
    o12 = o11 + 36
    o13 = o12 + 36
    o14 = o13 + na
    return (0, o1, o2, o3, o4, o5, o6, o7, o8, o9, o10, o11, o12, o13, o14, o14 + 4 * na)


def int_size(nv: int, na: int) -> int:
    """Length of the fast path's integer buffer."""
    return 2 * na + 2 + nv


@njit(cache=True)
def fast_views(F: np.ndarray, nq: int, nv: int, na: int) -> tuple:
    """(p, aux, lim, H, cbox, c_manip, g, wm, wv, X, Y, L6, JX, ga, fv) as views of the float buffer F."""
    o = fast_offsets(nq, nv, na)
    return (F[o[0]:o[1]], F[o[1]:o[2]], F[o[2]:o[3]].reshape((N_LIM, nv)), F[o[3]:o[4]].reshape((nv, nv)),
            F[o[4]:o[5]].reshape((3, nv)), F[o[5]:o[6]], F[o[6]:o[7]], F[o[7]:o[8]].reshape((N_WORK_M, nv, nv)),
            F[o[8]:o[9]].reshape((N_WORK_V, nv)), F[o[9]:o[10]].reshape((nv, 6)), F[o[10]:o[11]].reshape((6, nv)),
            F[o[11]:o[12]].reshape((6, 6)), F[o[12]:o[13]].reshape((6, 6)), F[o[13]:o[14]],
            F[o[14]:o[15]].reshape((na, 4)))


@njit(cache=True)
def default_qp(Jpin: np.ndarray, R: np.ndarray, t: np.ndarray, Td: np.ndarray, ff: np.ndarray, q: np.ndarray,
               frame_cost: np.ndarray, manip_cost: np.ndarray, posture_cost: np.ndarray, q_ref: np.ndarray,
               damping_cost: np.ndarray, rinfo: np.ndarray, kbuf: np.ndarray, F: np.ndarray, iw: np.ndarray) -> bool:
    """The QP of QPController's default terms in one compiled pass, from the same kernels the terms use.

    First the kinematics (:func:`wbc.control.kernels.whole_body`: Pinocchio's Jpin and (R, t) into the robot's buffer
    kbuf), then the terms: FrameTask (primary), ManipulabilityTask and PostureTask (secondary, projected), BaseTask and
    DampingTask (the projection's metric, which acts in the null space; the range space is damped only near
    singularities, FrameTask.singular_damping), VelocityLimit and LockedJoints (lim[L_LOCKED] masks the locked inputs)
    then JointLimitDamper (box, in priority order), then the uniform scaling into the velocity limits (p[P_SCALE]).
    Writes H, and c, lb, ub as the rows of cbox; the primary-only objective (pose task and metric, scaled alike)
    into wm[M_HP] and wv[V_CP] for the two-stage solve; aux receives the pose error, the manipulability, the base
    cost, the damper flag and the scaling ratio. Every array named here is a view of F (:func:`fast_views`) or kbuf;
    the rest of F and iw are work space: the kernel allocates nothing. The task arrays (costs, q_ref) are passed as
    they are, so that changes made to them in place are seen. wbc.control.fast_path packs the parameters from the
    task objects; a test checks the result equals the modular build. Returns False (and builds nothing) if q is not
    finite.
    """
    for i in range(q.shape[0]):
        if not math.isfinite(q[i]):
            return False
    nq = Jpin.shape[1]
    nv = rinfo[R_NV]
    na = q_ref.shape[0]
    whole_body(Jpin, R, t, q, rinfo, kbuf)
    Jq, B, J, T, dB = kin_views(kbuf, nq, nv)
    p, aux, lim, H, cbox, c_manip, g, wm, wv, X, Y, L6, JX, ga, fv = fast_views(F, nq, nv, na)
    nb = int(p[P_NBASE])
    Hp = wm[M_HP]
    c2, cp, w, h2 = wv[V_C2], wv[V_CP], wv[V_W], wv[V_H2]
    c = cbox[0]
    for i in range(nv):
        c[i] = 0.0
        c2[i] = 0.0
        h2[i] = 0.0
        w[i] = 0.0
        for j in range(nv):
            H[i, j] = 0.0
    # primary: the pose task, rate gain e with the linear part capped, plus the feed-forward twist
    e = aux[A_E:A_E + 6]
    pose_error(T, Td, e)
    r = wv[V_ROW, :6]         # the row work vector is free until the projection, which reads r before using it
    for i in range(6):
        r[i] = p[P_GAIN] * e[i]
    speed = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    if speed > p[P_MAX_LIN]:
        for i in range(3):
            r[i] *= p[P_MAX_LIN] / speed
    for i in range(6):
        r[i] += ff[i]
    accumulate_weighted(J, frame_cost, r, 0.0, H, c)
    # secondary: manipulability climb (linear) and posture (selection)
    a0, na = int(p[P_ARM0]), int(p[P_NARM])
    tick = p[P_TICK]
    p[P_TICK] = tick + 1.0
    if tick % p[P_REFRESH] == 0.0:
        if p[P_ARM_ONLY] > 0.0:
            # work space: L6, JX, Y and X are free until the projection below
            M = manipulability_gradient_chain_ws(Jq[:, a0:a0 + na], ga, L6, JX, Y[:, :na], X[:na, 0:3], X[:na, 3:6])
            for i in range(g.shape[0]):
                g[i] = 0.0
            for i in range(na):
                g[a0 + i] = ga[i]
        else:
            M = manipulability_gradient(Jq, B, int(p[P_YAW]), dB, g)
        accumulate_linear(B, g, -manip_cost[0], c_manip)
        aux[A_M] = M
    for i in range(nv):
        c2[i] += c_manip[i]
    ep = fv[:, 0]
    for k in range(na):
        ep[k] = q_ref[k] - q[a0 + k]
    for k in range(na):     # PostureTask: a selection of the arm inputs (accumulate_selection, diagonal kept)
        h2[nb + k] += posture_cost[k]
        c2[nb + k] -= posture_cost[k] * p[P_POSTURE_GAIN] * ep[k]
    # regularisers: base weight (in the metric, and its null-space part in H2) and damping
    hold = 0.0
    if p[P_HAS_BASE] > 0.0:
        d2 = (Td[0, 3] - T[0, 3]) ** 2 + (Td[1, 3] - T[1, 3]) ** 2 + (Td[2, 3] - T[2, 3]) ** 2
        for i in range(nb):
            h2[i] += p[P_NULL_BASE]
        still = True
        for i in range(6):
            if ff[i] != 0.0:
                still = False
        if still:   # BaseTask.null_weight's hold, decided after the projector's factors below
            hold = (p[P_HOLD_COST] - p[P_NULL_BASE]) * math.exp(-d2 / (p[P_HOLD_DIST] * p[P_HOLD_DIST]))
        wb = p[P_COST_FAR] + (p[P_COST_NEAR] - p[P_COST_FAR]) * math.exp(-(d2 / (p[P_DISTANCE] * p[P_DISTANCE])))
        aux[A_BASE_COST] = wb
        for i in range(nb):
            w[i] += wb
    for i in range(nv):
        w[i] += damping_cost[i]
        if w[i] <= 0.0:
            w[i] = 1e-9         # an input nothing else weighs: keeps the metric positive definite
    # the metric acts in the null space, with the secondary terms, not in the range: Hp = pose + N^T W N (the
    # primary-only objective), H = Hp + N^T H2 N (S, in a Cholesky scratch matrix free until the scaling)
    S = wm[M_HF]
    for i in range(nv):
        cp[i] = c[i]
        for j in range(nv):
            Hp[i, j] = H[i, j]
            S[i, j] = 0.0
    # the range space is damped only near the pose task's singularities, as RMRC damps its pseudo-inverse
    # (lam2 P^T P, P = I - N, added to Hp and so to H); the projector's factor L6 of J W^-1 J^T bounds M_J from
    # below (M_J >= sqrt(det(J W^-1 J^T)) min(w)^(r/2)), which spares the exact M_J on most ticks
    projected = projector_factors(J, w, X, Y, L6, JX)
    if hold != 0.0 and projected:
        dh = wv[V_SOL]          # free until the interior test: the held null-space metric
        for i in range(nv):
            dh[i] = w[i] + h2[i] + (hold if i < nb else 0.0)
        # work: X2 in M_HOLD, the 6x6 Gram in M_LW and its factor in JX (free until the uniform scaling and the
        # singular damping), gi, y, u in free work vectors
        if hold_keeps_manipulability(B, g, J, X, L6, r, c2, dh, wm[M_HOLD], wm[M_LW, :6, :6], JX, wv[V_GI],
                                     wv[V_Y, :6], wv[V_X]):
            for i in range(nb):
                h2[i] += hold
    lam2 = 0.0
    if p[P_SING_LAM2] > 0.0:
        bound = 0.0
        if projected:
            bound = 1.0
            wmin = w[0]
            for i in range(nv):
                wmin = min(wmin, w[i])
            for i in range(6):
                bound *= L6[i, i] * math.sqrt(wmin)
        if bound < p[P_SING_M0]:
            lam2 = singular_damping(J, p[P_SING_LAM2], p[P_SING_M0], JX, L6)     # X, Y are all N needs
    if projected:
        add_projected_rows(X, Y, h2, c2, S, c, w, Hp, lam2, wv[V_ROW])
    else:
        for i in range(nv):     # the pose task is singular to the metric: the plain sum this tick
            c[i] += c2[i]
            S[i, i] += h2[i]
            Hp[i, i] += w[i] + lam2
    for i in range(nv):
        for j in range(nv):
            H[i, j] = Hp[i, j] + S[i, j]
    # box: loose, then velocity limits (priority 3), then the joint-limit damper (priority 2)
    lb, ub = cbox[1], cbox[2]
    for i in range(nv):
        lb[i] = -lim[L_LOOSE, i]
        ub[i] = lim[L_LOOSE, i]
    merge_box(lb, ub, lim[L_VMIN], lim[L_VMAX])     # velocity limits (priority 3)
    for i in range(nv):     # locked inputs (priority 3, with the velocity limits): v_i = 0
        if lim[L_LOCKED, i] > 0.0:
            lo = min(max(0.0, lb[i]), ub[i])
            lb[i] = lo
            ub[i] = lo
    aux[A_DAMPER] = 0.0
    if p[P_DAMPER] > 0.0:
        lo_i, hi_i = iw[:na], iw[na:2 * na]
        lo_v, hi_v = fv[:, 1], fv[:, 2]
        counts = iw[2 * na:2 * na + 2]
        damper_bounds_sparse(q[a0:a0 + na], lim[L_QMIN, nb:], lim[L_QMAX, nb:], lim[L_RHO_I, nb:],
                             lim[L_RHO_S, nb:], lim[L_ETA, nb:], nb, lo_i, lo_v, hi_i, hi_v, counts)
        if counts[0] + counts[1] > 0:
            aux[A_DAMPER] = 1.0
            merge_bounds(lb, ub, lo_i[:counts[0]], lo_v[:counts[0]], hi_i[:counts[1]], hi_v[:counts[1]])
    aux[A_RATIO] = 0.0
    aux[A_INTERIOR] = 0.0
    if p[P_SCALE] > 0.0:
        x = wv[V_X]
        ratio = uniform_scale(H, c, lb, ub, lim[L_VMAX], wm[M_HF], wm[M_LW], x, iw[2 * na + 2:])
        aux[A_RATIO] = ratio
        if ratio > 1.0:
            for i in range(nv):
                cp[i] /= ratio
        if ratio > 0.0:
            # uniform_scale solved H x = -c on the free inputs (the others held at zero): scaled, that minimiser of
            # the objective is the QP's solution whenever it lies in the box (a convex QP's unconstrained minimum)
            s = 1.0 / ratio if ratio > 1.0 else 1.0
            sol = wv[V_SOL]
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
            aux[A_INTERIOR] = 1.0 if inside else 0.0
    return True
