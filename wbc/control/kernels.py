"""Compiled (numba) kernels of the control tick's hot spots, with the same math as their NumPy references.

Only small dense loops live here; each kernel has a NumPy reference elsewhere in the package and a test that the
two agree. Compiled on first use and cached on disk (``cache=True``), so a new process pays the compile once.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# layout of a robot's kinematics buffer (RobotModel._kbuf): Jq (6, nq), B (nq, nv), J (6, nv), T (4, 4), dB (nq, nv)
# and of its integer description (RobotModel._rinfo): base rows x, y, yaw in q, n_base, nv, index of the yaw in q
R_IX, R_IY, R_IYAW, R_NBASE, R_NV, R_YAW = range(6)
N_RINFO = 6


@njit(cache=True)
def _cholesky(A: np.ndarray, L: np.ndarray) -> bool:
    """L L^T = A for a small symmetric positive-definite A; False when A is not (numerically) positive definite."""
    r = A.shape[0]
    scale = 0.0
    for i in range(r):
        scale = max(scale, A[i, i])
    tiny = 1e-13 * max(scale, 1e-300)
    for j in range(r):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if s <= tiny:
            return False
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, r):
            t = A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / d
        for i in range(j):
            L[i, j] = 0.0
    return True


@njit(cache=True)
def _cho_solve(L: np.ndarray, Bm: np.ndarray, X: np.ndarray) -> None:
    """X = (L L^T)^-1 Bm, column by column (forward then back substitution)."""
    r, m = Bm.shape
    for c in range(m):
        for i in range(r):
            t = Bm[i, c]
            for k in range(i):
                t -= L[i, k] * X[k, c]
            X[i, c] = t / L[i, i]
        for i in range(r - 1, -1, -1):
            t = X[i, c]
            for k in range(i + 1, r):
                t -= L[k, i] * X[k, c]
            X[i, c] = t / L[i, i]


@njit(cache=True)
def _matmul_into(X: np.ndarray, Y: np.ndarray, out: np.ndarray) -> None:
    """out = X @ Y by explicit loops (tiny matrices, any memory layout)."""
    n, k = X.shape
    m = Y.shape[1]
    for i in range(n):
        for j in range(m):
            s = 0.0
            for t in range(k):
                s += X[i, t] * Y[t, j]
            out[i, j] = s


@njit(cache=True)
def _matmul(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """X @ Y into a new array."""
    out = np.empty((X.shape[0], Y.shape[1]))
    _matmul_into(X, Y, out)
    return out


@njit(cache=True)
def _sym_product(X: np.ndarray, Y: np.ndarray, out: np.ndarray) -> None:
    """out = X @ Y for a product known to be symmetric (J J^T, J W^-1 J^T): the upper triangle, mirrored."""
    r, n = X.shape
    for i in range(r):
        for j in range(i, r):
            s = 0.0
            for t in range(n):
                s += X[i, t] * Y[t, j]
            out[i, j] = s
            out[j, i] = s


@njit(cache=True)
def _gram(J: np.ndarray) -> np.ndarray:
    """J J^T by explicit loops."""
    A = np.empty((J.shape[0], J.shape[0]))
    _sym_product(J, J.T, A)
    return A


@njit(cache=True)
def _chain_gradient(Jq: np.ndarray, Q: np.ndarray, g: np.ndarray) -> None:
    """g_k = <Q, dJq/dq_k> for a chain-ordered geometric Jacobian, by prefix and suffix sums
    (wbc.model.manipulability)."""
    n = Jq.shape[1]
    _chain_gradient_ws(Jq, Q, g, np.empty((n, 3)), np.empty((n, 3)))


@njit(cache=True)
def _chain_gradient_ws(Jq: np.ndarray, Q: np.ndarray, g: np.ndarray, c: np.ndarray, d: np.ndarray) -> None:
    """:func:`_chain_gradient` with work arrays c, d (n, 3)."""
    n = Jq.shape[1]
    for i in range(n):
        v0, v1, v2 = Jq[0, i], Jq[1, i], Jq[2, i]
        w0, w1, w2 = Jq[3, i], Jq[4, i], Jq[5, i]
        a0, a1, a2 = Q[0, i], Q[1, i], Q[2, i]
        b0, b1, b2 = Q[3, i], Q[4, i], Q[5, i]
        c[i, 0] = v1 * a2 - v2 * a1 + w1 * b2 - w2 * b1     # v_i x Qv_i + w_i x Qw_i  (k <= i)
        c[i, 1] = v2 * a0 - v0 * a2 + w2 * b0 - w0 * b2
        c[i, 2] = v0 * a1 - v1 * a0 + w0 * b1 - w1 * b0
        d[i, 0] = a1 * w2 - a2 * w1                         # Qv_i x w_i  (k > i)
        d[i, 1] = a2 * w0 - a0 * w2
        d[i, 2] = a0 * w1 - a1 * w0
    s0 = s1 = s2 = 0.0
    for k in range(n - 1, -1, -1):  # suffix sums over i >= k
        s0 += c[k, 0]
        s1 += c[k, 1]
        s2 += c[k, 2]
        g[k] = Jq[3, k] * s0 + Jq[4, k] * s1 + Jq[5, k] * s2
    p0 = p1 = p2 = 0.0
    for k in range(n):  # prefix sums over i < k
        g[k] += Jq[0, k] * p0 + Jq[1, k] * p1 + Jq[2, k] * p2
        p0 += d[k, 0]
        p1 += d[k, 1]
        p2 += d[k, 2]


@njit(cache=True)
def _sqrt_det_gram_ws(J: np.ndarray, G: np.ndarray, L: np.ndarray) -> float:
    """sqrt(det(J J^T)) through the Cholesky factor L of G = J J^T (both written); 0 when not positive definite."""
    _sym_product(J, J.T, G)
    if not _cholesky(G, L):
        return 0.0
    M = 1.0
    for i in range(L.shape[0]):
        M *= L[i, i]
    return M


@njit(cache=True)
def _sqrt_det_gram(J: np.ndarray, L: np.ndarray) -> float:
    """:func:`_sqrt_det_gram_ws` with its own work array."""
    return _sqrt_det_gram_ws(J, np.empty((J.shape[0], J.shape[0])), L)


@njit(cache=True)
def nh_damping(M: float, lam_max2: float, m0: float) -> float:
    """Nakamura-Hanafusa damping of a pseudo-inverse: lam_max2 (1 - (M / m0)^2) when M < m0, else 0."""
    return lam_max2 * (1.0 - (M / m0) ** 2) if M < m0 else 0.0


@njit(cache=True)
def manipulability_gradient_chain(Jq: np.ndarray, g: np.ndarray) -> float:
    """M = sqrt(det(Jq Jq^T)) and g = dM/dq of a chain's own Jacobian (no input map); 0 and g = 0 when singular."""
    n = Jq.shape[1]
    return manipulability_gradient_chain_ws(Jq, g, np.zeros((6, 6)), np.empty((6, 6)), np.empty((6, n)),
                                            np.empty((n, 3)), np.empty((n, 3)))


@njit(cache=True)
def manipulability_gradient_chain_ws(Jq: np.ndarray, g: np.ndarray, L: np.ndarray, A: np.ndarray, P: np.ndarray,
                                     c: np.ndarray, d: np.ndarray) -> float:
    """:func:`manipulability_gradient_chain` with work arrays L, A (6, 6), P (6, n), c, d (n, 3) (the tick's form)."""
    r = Jq.shape[0]
    _sym_product(Jq, Jq.T, A)                # A = Jq Jq^T
    if not _cholesky(A, L):
        for k in range(g.shape[0]):
            g[k] = 0.0
        return 0.0
    M = 1.0
    for i in range(r):
        M *= L[i, i]
    _cho_solve(L, Jq, P)
    _chain_gradient_ws(Jq, P, g, c, d)
    for k in range(g.shape[0]):
        g[k] *= M
    return M


@njit(cache=True)
def manipulability_gradient(Jq: np.ndarray, B: np.ndarray, yaw_i: int, dB: np.ndarray, g: np.ndarray) -> float:
    """M = sqrt(det(J J^T)) of J = Jq B and g = dM/dq (written into g); see wbc.model.manipulability for the algebra.

    Jq (6, n) chain-ordered geometric Jacobian, B (n, m) input map, dB (n, m) derivative of B with respect to q[yaw_i]
    (ignored when yaw_i < 0). Returns 0 with g = 0 when J J^T is not positive definite (at a singularity).
    """
    n = Jq.shape[1]
    J = _matmul(Jq, B)
    L = np.zeros((6, 6))
    M = _sqrt_det_gram(J, L)
    if M == 0.0:
        g[:] = 0.0
        return 0.0
    P = np.empty_like(J)
    _cho_solve(L, J, P)
    _chain_gradient(Jq, _matmul(P, B.T), g)
    if yaw_i >= 0:
        JtP = _matmul(Jq.T, P)
        acc = 0.0
        for i in range(n):
            for j in range(B.shape[1]):
                acc += JtP[i, j] * dB[i, j]
        g[yaw_i] += acc
    for k in range(n):
        g[k] *= M
    return M


@njit(cache=True)
def pose_error(T: np.ndarray, Td: np.ndarray, out: np.ndarray) -> None:
    """out = [p_d - p; vee(skew(R_d R^T))], the control tick's pose error (no quaternions).

    With R_e = R_d R^T (the world-frame rotation taking the current orientation to the desired one), the skew part
    (R_e - R_e^T) / 2 = sin(theta) [a]x, so its vee is sin(theta) a: exactly the world-frame quaternion error of
    wbc.geometry.rotations.orientation_error (tests/test_kernels.py checks they agree)."""
    for i in range(3):
        out[i] = Td[i, 3] - T[i, 3]
    # Re = Rd R^T, only the off-diagonal entries the vee needs
    re21 = Td[2, 0] * T[1, 0] + Td[2, 1] * T[1, 1] + Td[2, 2] * T[1, 2]
    re12 = Td[1, 0] * T[2, 0] + Td[1, 1] * T[2, 1] + Td[1, 2] * T[2, 2]
    re02 = Td[0, 0] * T[2, 0] + Td[0, 1] * T[2, 1] + Td[0, 2] * T[2, 2]
    re20 = Td[2, 0] * T[0, 0] + Td[2, 1] * T[0, 1] + Td[2, 2] * T[0, 2]
    re10 = Td[1, 0] * T[0, 0] + Td[1, 1] * T[0, 1] + Td[1, 2] * T[0, 2]
    re01 = Td[0, 0] * T[1, 0] + Td[0, 1] * T[1, 1] + Td[0, 2] * T[1, 2]
    out[3] = 0.5 * (re21 - re12)
    out[4] = 0.5 * (re02 - re20)
    out[5] = 0.5 * (re10 - re01)


@njit(cache=True)
def pose_problem(T: np.ndarray) -> int:
    """0 if T is a finite (4, 4) pose with an orthonormal, right-handed rotation and the bottom row 0 0 0 1 (to 1e-9);
    1 if not finite; 2 if the rotation is not; 3 if the bottom row is not."""
    for i in range(4):
        for j in range(4):
            if not math.isfinite(T[i, j]):
                return 1
    if abs(T[3, 0]) > 1e-9 or abs(T[3, 1]) > 1e-9 or abs(T[3, 2]) > 1e-9 or abs(T[3, 3] - 1.0) > 1e-9:
        return 3
    for i in range(3):
        for j in range(3):
            s = T[0, i] * T[0, j] + T[1, i] * T[1, j] + T[2, i] * T[2, j]
            if abs(s - (1.0 if i == j else 0.0)) > 1e-6:
                return 2
    det = (T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1]) - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
           + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0]))
    return 0 if det > 0.0 else 2


@njit(cache=True)
def accumulate_weighted(J: np.ndarray, cost: np.ndarray, r: np.ndarray, mu: float, H: np.ndarray,
                        c: np.ndarray) -> None:
    """H += J^T W J + mu I and c -= J^T W r, with W = diag(cost): a least-squares task added into the sums."""
    m, n = J.shape
    for a in range(n):
        for b in range(a, n):
            s = 0.0
            for k in range(m):
                s += J[k, a] * cost[k] * J[k, b]
            H[a, b] += s
            if b != a:
                H[b, a] += s
        H[a, a] += mu
        s = 0.0
        for k in range(m):
            s += J[k, a] * cost[k] * r[k]
        c[a] -= s


@njit(cache=True)
def merge_box(lb: np.ndarray, ub: np.ndarray, clb: np.ndarray, cub: np.ndarray) -> None:
    """Intersect [lb, ub] with [clb, cub], each new bound first clipped into the current box (priority order)."""
    for i in range(lb.shape[0]):
        lo, hi = clb[i], cub[i]
        if lo < lb[i]:
            lo = lb[i]
        if lo > ub[i]:
            lo = ub[i]
        if hi > ub[i]:
            hi = ub[i]
        if hi < lb[i]:
            hi = lb[i]
        lb[i] = lo
        ub[i] = hi


@njit(cache=True)
def violation(G: np.ndarray, h: np.ndarray, A: np.ndarray, b: np.ndarray, lb: np.ndarray, ub: np.ndarray,
              v: np.ndarray) -> float:
    """Largest violation of G v <= h, A v = b, lb <= v <= ub (0 when feasible; inf when v is not finite)."""
    worst = 0.0
    n = v.shape[0]
    for i in range(n):
        if not math.isfinite(v[i]):
            return math.inf
        worst = max(worst, lb[i] - v[i], v[i] - ub[i])
    for r in range(h.shape[0]):
        s = -h[r]
        for i in range(n):
            s += G[r, i] * v[i]
        worst = max(worst, s)
    for r in range(b.shape[0]):
        s = -b[r]
        for i in range(n):
            s += A[r, i] * v[i]
        worst = max(worst, abs(s))
    return worst


@njit(cache=True)
def any_active(G: np.ndarray, h: np.ndarray, lb: np.ndarray, ub: np.ndarray, v: np.ndarray, tol: float) -> bool:
    """Whether v lies on a bound of the box (one that leaves the input free, lb < ub) or on a row of G v <= h,
    within tol."""
    for i in range(v.shape[0]):
        if lb[i] < ub[i] and (v[i] - lb[i] <= tol or ub[i] - v[i] <= tol):
            return True
    for r in range(h.shape[0]):
        s = -h[r]
        for i in range(v.shape[0]):
            s += G[r, i] * v[i]
        if s >= -tol:
            return True
    return False


@njit(cache=True)
def damped_pinv_step(J: np.ndarray, xdot: np.ndarray, g: np.ndarray, k_null: float, lam_max2: float, m0: float,
                     out: np.ndarray) -> float:
    """RMRC's damped solve; returns M_J = sqrt(det(J J^T)) of the Jacobian being inverted.

    out = J^T A^-1 xdot + k_null (g - J^T A^-1 J g),  A = J J^T + lam2 I,
    lam2 = lam_max2 (1 - (M_J / m0)^2) when M_J < m0, else 0 (damping only near singularities).
    """
    r, n = J.shape
    L = np.zeros((r, r))
    M = _sqrt_det_gram(J, L)
    lam2 = nh_damping(M, lam_max2, m0)
    A = _gram(J)
    for i in range(r):
        A[i, i] += lam2 + 1e-12
    rhs = np.empty((r, 2))
    for i in range(r):
        s = 0.0
        for k in range(n):
            s += J[i, k] * g[k]
        rhs[i, 0] = xdot[i]
        rhs[i, 1] = s
    X = np.empty((r, 2))
    if not _cholesky(A, L):
        out[:] = 0.0
        return M
    _cho_solve(L, rhs, X)
    for i in range(n):
        s0 = 0.0
        s1 = 0.0
        for k in range(r):
            s0 += J[k, i] * X[k, 0]
            s1 += J[k, i] * X[k, 1]
        out[i] = s0 + k_null * (g[i] - s1)
    return M


@njit(cache=True)
def accumulate_linear(B: np.ndarray, g: np.ndarray, scale: float, out: np.ndarray) -> None:
    """out = scale B^T g (the gradient of a scalar mapped from joint space to the control inputs)."""
    n, m = B.shape
    for j in range(m):
        s = 0.0
        for i in range(n):
            s += B[i, j] * g[i]
        out[j] = scale * s


@njit(cache=True)
def add_projected_ws(J: np.ndarray, W: np.ndarray, H2: np.ndarray, c2: np.ndarray, H: np.ndarray, c: np.ndarray,
                     X: np.ndarray, Y: np.ndarray, L: np.ndarray, JX: np.ndarray, N: np.ndarray, T1: np.ndarray,
                     Lw: np.ndarray) -> bool:
    """:func:`add_projected` writing only into the given work arrays: X (n, r), Y (r, n), L and JX (r, r),
    N, T1 and Lw (n, n). The control tick's form (it allocates nothing)."""
    r, n = J.shape
    diagonal = True
    for i in range(n):
        for j in range(n):
            if i != j and W[i, j] != 0.0:
                diagonal = False
    if diagonal:                                           # X = W^-1 J^T
        for i in range(n):
            if W[i, i] <= 0.0:
                return False
            for k in range(r):
                X[i, k] = J[k, i] / W[i, i]
    else:
        if not _cholesky(W, Lw):
            return False
        _cho_solve(Lw, np.ascontiguousarray(J.T), X)
    _matmul_into(J, X, JX)
    if not _cholesky(JX, L):
        return False
    _cho_solve(L, J, Y)                                    # Y = (J W^-1 J^T)^-1 J
    _matmul_into(X, Y, N)
    for i in range(n):
        for j in range(n):
            N[i, j] = (1.0 if i == j else 0.0) - N[i, j]
    _matmul_into(H2, N, T1)                                # T1 = H2 N
    for i in range(n):
        s = 0.0
        for k in range(n):
            s += N[k, i] * c2[k]
            t = 0.0
            for m in range(n):
                t += N[m, i] * T1[m, k]
            H[i, k] += t
        c[i] += s
    return True


@njit(cache=True)
def add_projected(J: np.ndarray, W: np.ndarray, H2: np.ndarray, c2: np.ndarray, H: np.ndarray,
                  c: np.ndarray) -> bool:
    """H += N^T H2 N and c += N^T c2, with N = I - W^-1 J^T (J W^-1 J^T)^-1 J the W-weighted null-space projector.

    W (n, n) is the regularisation metric (the damping and base weights, positive definite). With secondary
    objectives projected by this N, the QP's stationarity condition premultiplied by the weighted pseudo-inverse
    gives J v = (I + (J W^-1 J^T)^-1)^-1 r for the primary rate r: the primary task cannot be biased at
    convergence, whatever the secondary tasks ask for, as long as no constraint is active (QPController resolves
    the hierarchy with two solves when one is). Returns False (and adds nothing) if W or J W^-1 J^T is not
    positive definite. Explicit loops: the matrices are tiny, so BLAS calls would cost more than the arithmetic.
    """
    r, n = J.shape
    return add_projected_ws(J, W, H2, c2, H, c, np.empty((n, r)), np.empty((r, n)), np.zeros((r, r)),
                            np.empty((r, r)), np.empty((n, n)), np.empty((n, n)), np.zeros((n, n)))


@njit(cache=True)
def projector_factors(J: np.ndarray, w: np.ndarray, X: np.ndarray, Y: np.ndarray, L: np.ndarray,
                      JX: np.ndarray) -> bool:
    """The factors of the W-weighted null-space projector N = I - X Y of J for a diagonal metric W = diag(w):
    X = W^-1 J^T (n, r), L the Cholesky factor of J X (r, r; JX is work space) and Y = (J X)^-1 J (r, n).
    False if W or J W^-1 J^T is not positive definite (or J has more rows than columns)."""
    r, n = J.shape
    if n < r:
        return False
    for i in range(n):
        if w[i] <= 0.0:
            return False
        for k in range(r):
            X[i, k] = J[k, i] / w[i]
    _sym_product(J, X, JX)                                 # J X = J W^-1 J^T
    if not _cholesky(JX, L):
        return False
    _cho_solve(L, J, Y)
    return True


@njit(cache=True)
def add_projected_rows(X: np.ndarray, Y: np.ndarray, h2: np.ndarray, c2: np.ndarray, H: np.ndarray, c: np.ndarray,
                       hp: np.ndarray, Hp: np.ndarray, lam2: float, row: np.ndarray) -> None:
    """With N = I - X Y and P = X Y (:func:`projector_factors`): H += N^T diag(h2) N and c += N^T c2, and
    Hp += N^T diag(hp) N + lam2 P^T P (the range-space damping), each row n_k of N computed once
    (N^T D N = sum_k d_k n_k n_k^T; N^T c2 = c2 - Y^T (X^T c2)). H and Hp must be symmetric on entry (only their
    upper triangles are accumulated, then mirrored). Work array row (n,)."""
    n, r = X.shape
    for a in range(r):                                     # row[:r] = X^T c2
        s = 0.0
        for i in range(n):
            s += X[i, a] * c2[i]
        row[a] = s
    for i in range(n):
        s = c2[i]
        for a in range(r):
            s -= Y[a, i] * row[a]
        c[i] += s
    for k in range(n):
        hk, pk = h2[k], hp[k]
        if hk == 0.0 and pk == 0.0 and lam2 == 0.0:
            continue
        for j in range(n):                                 # row k of N
            s = 0.0
            for a in range(r):
                s -= X[k, a] * Y[a, j]
            row[j] = s + (1.0 if j == k else 0.0)
        if hk != 0.0:
            for i in range(n):
                t = hk * row[i]
                for j in range(i, n):
                    H[i, j] += t * row[j]
        if pk != 0.0:
            for i in range(n):
                t = pk * row[i]
                for j in range(i, n):
                    Hp[i, j] += t * row[j]
        if lam2 != 0.0:                                    # row k of P = I - N
            for i in range(n):
                t = lam2 * ((1.0 if i == k else 0.0) - row[i])
                for j in range(i, n):
                    Hp[i, j] += t * ((1.0 if j == k else 0.0) - row[j])
    for i in range(n):
        for j in range(i + 1, n):
            H[j, i] = H[i, j]
            Hp[j, i] = Hp[i, j]


@njit(cache=True)
def hold_keeps_manipulability(B: np.ndarray, g: np.ndarray, J: np.ndarray, X: np.ndarray, L: np.ndarray,
                              r: np.ndarray, c2: np.ndarray, d: np.ndarray, X2: np.ndarray, G2: np.ndarray,
                              L2: np.ndarray, gi: np.ndarray, y: np.ndarray, u: np.ndarray) -> bool:
    """Whether a held command keeps the manipulability M from falling: g_v . (v_r + u) >= 0, with g_v = B^T g the
    climbed gradient over the inputs (g over q), v_r = X (J X)^-1 r the pose rate's share of the command (X = W^-1
    J^T, L the Cholesky factor of J X: :func:`projector_factors`) and u the null-space share under the held metric,
    u = argmin 1/2 u^T diag(d) u + c2^T u subject to J u = 0, i.e. u = -D^-1 (c2 - J^T lam),
    lam = (J D^-1 J^T)^-1 J D^-1 c2 (d: the metric plus the secondary and hold weights, c2 the secondary linear
    term). Work arrays X2 (n, >= r), G2, L2 (r, r), gi, u (n,), y (r,). False as well if J D^-1 J^T is singular."""
    r_, n = J.shape
    for j in range(n):                                     # gi = B^T g
        s = 0.0
        for i in range(B.shape[0]):
            s += B[i, j] * g[i]
        gi[j] = s
    _cho_solve_vec(L, r, y)                                # v_r = X y, (J X) y = r
    rate = 0.0
    for a in range(r_):
        t = 0.0
        for j in range(n):
            t += X[j, a] * gi[j]
        rate += t * y[a]
    for j in range(n):
        for a in range(r_):
            X2[j, a] = J[a, j] / d[j]
    _sym_product(J, X2, G2)
    if not _cholesky(G2, L2):
        return False
    for a in range(r_):                                    # y = J D^-1 c2
        t = 0.0
        for j in range(n):
            t += X2[j, a] * c2[j]
        y[a] = t
    _cho_solve_vec(L2, y, y)
    for j in range(n):
        t = c2[j] / d[j]
        for a in range(r_):
            t -= X2[j, a] * y[a]
        u[j] = -t
        rate += gi[j] * u[j]
    return rate >= 0.0


@njit(cache=True)
def _cho_solve_vec(L: np.ndarray, b: np.ndarray, x: np.ndarray) -> None:
    """x = (L L^T)^-1 b for a lower-triangular L (x may be b)."""
    m = L.shape[0]
    for a in range(m):
        t = b[a]
        for k in range(a):
            t -= L[a, k] * x[k]
        x[a] = t / L[a, a]
    for a in range(m - 1, -1, -1):
        t = x[a]
        for k in range(a + 1, m):
            t -= L[k, a] * x[k]
        x[a] = t / L[a, a]


@njit(cache=True)
def add_projected_diag(J: np.ndarray, w: np.ndarray, h2: np.ndarray, c2: np.ndarray, H: np.ndarray, c: np.ndarray,
                       hp: np.ndarray, Hp: np.ndarray, X: np.ndarray, Y: np.ndarray, L: np.ndarray, JX: np.ndarray,
                       row: np.ndarray) -> bool:
    """:func:`add_projected` for a diagonal metric W = diag(w) and diagonal projected Hessians, for two objectives
    at once: H += N^T diag(h2) N and c += N^T c2, and Hp += N^T diag(hp) N (:func:`projector_factors`, then
    :func:`add_projected_rows`). Work arrays X (n, r), Y (r, n), L, JX (r, r), row (n,). Returns False (and adds
    nothing) if W or J W^-1 J^T is not positive definite."""
    if not projector_factors(J, w, X, Y, L, JX):
        return False
    add_projected_rows(X, Y, h2, c2, H, c, hp, Hp, 0.0, row)
    return True


@njit(cache=True)
def singular_damping(J: np.ndarray, lam_max2: float, m0: float, G: np.ndarray, L: np.ndarray) -> float:
    """RMRC's damping of the pose task's pseudo-inverse near its singularities, :func:`nh_damping` of
    M_J = sqrt(det(J J^T)); 0 when lam_max2 or m0 is not positive. Work arrays G, L (r, r)."""
    if lam_max2 <= 0.0 or m0 <= 0.0:
        return 0.0
    return nh_damping(_sqrt_det_gram_ws(J, G, L), lam_max2, m0)


@njit(cache=True)
def uniform_scale(H: np.ndarray, c: np.ndarray, lb: np.ndarray, ub: np.ndarray, v_max: np.ndarray,
                  Hf: np.ndarray, Lf: np.ndarray, x: np.ndarray, idx: np.ndarray) -> float:
    """ratio = max_i |v_i| / v_max_i of the unconstrained minimiser v = -H^-1 c over the free inputs (lb_i < ub_i;
    the locked ones held at zero); when ratio > 1, c is divided by it (in place), which divides that minimiser by
    it: RMRC's uniform scaling into the velocity limits, applied to the objective, so that a saturated input slows
    the whole motion instead of making the other inputs distort it. Returns the ratio (0 when H is not positive
    definite on the free inputs: then c is left alone). Work arrays Hf, Lf (n, n), x (n,), idx (n,) int64.
    """
    n = c.shape[0]
    nf = 0
    for i in range(n):
        if lb[i] < ub[i]:
            idx[nf] = i
            nf += 1
    if nf == 0:
        return 0.0
    for a in range(nf):
        for b in range(nf):
            Hf[a, b] = H[idx[a], idx[b]]
    if not _cholesky(Hf[:nf, :nf], Lf[:nf, :nf]):
        return 0.0
    for a in range(nf):
        x[a] = -c[idx[a]]
    _cho_solve_vec(Lf[:nf, :nf], x[:nf], x[:nf])     # H_f x = -c_f
    ratio = 0.0
    for a in range(nf):
        vm = v_max[idx[a]]
        if vm > 0.0 and math.isfinite(vm):
            ratio = max(ratio, abs(x[a]) / vm)
    if ratio > 1.0:
        for i in range(n):
            c[i] /= ratio
    return ratio


@njit(cache=True)
def all_finite(x: np.ndarray) -> bool:
    """Whether every entry of a 1-D array is finite."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@njit(cache=True)
def integrate(q: np.ndarray, v: np.ndarray, dt: float, base_rows: np.ndarray, n_base: int, arm_idx: np.ndarray,
              out: np.ndarray) -> None:
    """out = q after holding inputs v for dt: exact SE(2) arc for the base (n_base 2: (v, omega), 3: (vx, vy, wz) in
    the base frame; 0: none), Euler step for the arm joints. The compiled twin of
    wbc.model.base_model.BaseModel.integrate.
    """
    for i in range(q.shape[0]):
        out[i] = q[i]
    if n_base > 0:
        ix, iy, iyaw = base_rows[0], base_rows[1], base_rows[2]
        if n_base == 2:
            vx, vy, w = v[0] * dt, 0.0, v[1] * dt
        else:
            vx, vy, w = v[0] * dt, v[1] * dt, v[2] * dt
        if abs(w) < 1e-9:
            a, b = 1.0 - w * w / 6.0, w / 2.0
        else:
            a, b = math.sin(w) / w, 2.0 * math.sin(0.5 * w) ** 2 / w   # (1 - cos w) / w without the cancellation
        dxb, dyb = a * vx - b * vy, b * vx + a * vy
        yaw = q[iyaw]
        c, s = math.cos(yaw), math.sin(yaw)
        out[ix] = q[ix] + c * dxb - s * dyb
        out[iy] = q[iy] + s * dxb + c * dyb
        out[iyaw] = yaw + w
    for j in range(arm_idx.shape[0]):
        out[arm_idx[j]] += v[n_base + j] * dt


@njit(cache=True)
def integrate_checked(q: np.ndarray, v: np.ndarray, dt: float, rinfo: np.ndarray, arm_idx: np.ndarray,
                      out: np.ndarray) -> int:
    """:func:`integrate` for a robot's integer description rinfo (R_* layout), after checking q and v: returns 0,
    or 1 if q is not finite, 2 if v is not (out untouched then). One call for RobotModel.integrate."""
    if not all_finite(q):
        return 1
    if not all_finite(v):
        return 2
    integrate(q, v, dt, rinfo[:3], rinfo[R_NBASE], arm_idx, out)
    return 0


@njit(cache=True)
def accumulate_selection(offset: int, cost: np.ndarray, gain: float, e: np.ndarray, H: np.ndarray,
                         c: np.ndarray) -> None:
    """accumulate_weighted for J = [0 I] (inputs offset..offset+m-1): H[i, i] += cost, c[i] -= cost gain e."""
    for k in range(e.shape[0]):
        i = offset + k
        H[i, i] += cost[k]
        c[i] -= cost[k] * gain * e[k]


@njit(cache=True)
def rmrc_command(T: np.ndarray, Td: np.ndarray, ff: np.ndarray, J: np.ndarray, g: np.ndarray, gains: np.ndarray,
                 max_lin: float, k_null: float, lam_max2: float, m0: float, v_max: np.ndarray, e: np.ndarray,
                 out: np.ndarray) -> float:
    """One RMRC command over the columns of J: pose error, capped rate K e plus the feed-forward twist ff, damped
    pseudo-inverse with the null-space climb k_null g, then a uniform scale into the velocity limits v_max. Writes
    the error into e and the command into out; returns M_J. The compiled twin of wbc.RMRC's documented law."""
    pose_error(T, Td, e)
    xdot = np.empty(6)
    for i in range(6):
        xdot[i] = gains[i] * e[i]
    speed = math.sqrt(xdot[0] * xdot[0] + xdot[1] * xdot[1] + xdot[2] * xdot[2])
    if speed > max_lin:
        for i in range(3):
            xdot[i] *= max_lin / speed
    for i in range(6):
        xdot[i] += ff[i]
    M = damped_pinv_step(J, xdot, g, k_null, lam_max2, m0, out)
    ratio = 0.0
    for i in range(out.shape[0]):
        ratio = max(ratio, abs(out[i]) / v_max[i])
    if ratio > 1.0:
        for i in range(out.shape[0]):
            out[i] /= ratio
    return M


@njit(cache=True)
def _clip_into(lb: np.ndarray, ub: np.ndarray, v: np.ndarray, last: np.ndarray) -> None:
    """v clipped into [lb, ub] in place, and copied into last."""
    for i in range(v.shape[0]):
        if v[i] < lb[i]:
            v[i] = lb[i]
        elif v[i] > ub[i]:
            v[i] = ub[i]
        last[i] = v[i]


@njit(cache=True)
def finalize(G: np.ndarray, h: np.ndarray, A: np.ndarray, b: np.ndarray, lb: np.ndarray, ub: np.ndarray,
             v: np.ndarray, last: np.ndarray, tol_active: float) -> tuple:
    """The checks QPController makes after every solve, in one pass: (worst, active), the largest violation of v
    (inf if not finite) and whether v lies on a bound or a row (:func:`any_active` with tol_active, before the clip).
    If the violation is within 1e-5, v is clipped into the box and copied into ``last``."""
    active = any_active(G, h, lb, ub, v, tol_active)
    worst = violation(G, h, A, b, lb, ub, v)
    if worst <= 1e-5:
        _clip_into(lb, ub, v, last)
    return worst, active


@njit(cache=True)
def finalize_box(lb: np.ndarray, ub: np.ndarray, v: np.ndarray, last: np.ndarray, tol_active: float) -> tuple:
    """:func:`finalize` for a problem with a box only (no rows): the fast path's QP."""
    active = False
    worst = 0.0
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            return math.inf, False
        worst = max(worst, lb[i] - v[i], v[i] - ub[i])
        if lb[i] < ub[i] and (v[i] - lb[i] <= tol_active or ub[i] - v[i] <= tol_active):
            active = True
    if worst <= 1e-5:
        _clip_into(lb, ub, v, last)
    return worst, active




@njit(cache=True)
def kin_offsets(nq: int, nv: int) -> tuple:
    """Offsets of Jq, B, J, T, dB in a kinematics buffer, and its length."""
    o_B = 6 * nq
    o_J = o_B + nq * nv
    o_T = o_J + 6 * nv
    o_dB = o_T + 16
    return 0, o_B, o_J, o_T, o_dB, o_dB + nq * nv


@njit(cache=True)
def kin_views(kbuf: np.ndarray, nq: int, nv: int) -> tuple:
    """(Jq, B, J, T, dB) as views of a kinematics buffer."""
    o_Jq, o_B, o_J, o_T, o_dB, end = kin_offsets(nq, nv)
    return (kbuf[o_Jq:o_B].reshape((6, nq)), kbuf[o_B:o_J].reshape((nq, nv)), kbuf[o_J:o_T].reshape((6, nv)),
            kbuf[o_T:o_dB].reshape((4, 4)), kbuf[o_dB:end].reshape((nq, nv)))


@njit(cache=True)
def whole_body(Jpin: np.ndarray, R: np.ndarray, t: np.ndarray, q: np.ndarray, rinfo: np.ndarray,
               kbuf: np.ndarray) -> None:
    """One pass from Pinocchio's frame Jacobian Jpin (6, nq) and frame placement (R, t) to the kinematics buffer:
    Jq = Jpin, T = [R t; 0 0 0 1], the base block of the input map B at the heading q[yaw] and its derivative dB/dyaw,
    and J = Jq B.

    B's arm block is the identity and its base block S(yaw): (v, omega) for n_base 2, (vx, vy, wz) for 3."""
    nq = Jpin.shape[1]
    Jq, B, J, T, dB = kin_views(kbuf, nq, rinfo[R_NV])
    for i in range(6):
        for j in range(nq):
            Jq[i, j] = Jpin[i, j]
    for i in range(3):
        for j in range(3):
            T[i, j] = R[i, j]
        T[i, 3] = t[i]
    T[3, 0] = 0.0
    T[3, 1] = 0.0
    T[3, 2] = 0.0
    T[3, 3] = 1.0
    n_base = rinfo[R_NBASE]
    if n_base > 0:
        yaw = q[rinfo[R_YAW]]
        c, s = math.cos(yaw), math.sin(yaw)
        ix, iy, iyaw = rinfo[R_IX], rinfo[R_IY], rinfo[R_IYAW]
        B[ix, 0] = c
        B[iy, 0] = s
        dB[ix, 0] = -s
        dB[iy, 0] = c
        if n_base == 2:
            B[iyaw, 1] = 1.0
        else:
            B[ix, 1] = -s
            B[iy, 1] = c
            B[iyaw, 2] = 1.0
            dB[ix, 1] = -c
            dB[iy, 1] = -s
    _matmul_into(Jq, B, J)


@njit(cache=True)
def damper_bounds_sparse(q: np.ndarray, q_min: np.ndarray, q_max: np.ndarray, rho_i: np.ndarray,
                         rho_s: np.ndarray, eta: np.ndarray, offset: int, lo_idx: np.ndarray, lo_val: np.ndarray,
                         hi_idx: np.ndarray, hi_val: np.ndarray, counts: np.ndarray) -> None:
    """Velocity-damper bounds of the joints q (see constraints.JointLimitDamper), only for the joints within their
    influence distance: input indices (offset + joint) and values of the active lower and upper bounds;
    counts = (n_lower, n_upper). rho_i, rho_s, eta are per joint, in each joint's own units (rad or m)."""
    n_lo = 0
    n_hi = 0
    for i in range(q.shape[0]):
        k = eta[i] / (rho_i[i] - rho_s[i])
        d_lo = q[i] - q_min[i]
        d_hi = q_max[i] - q[i]
        if d_lo <= rho_i[i]:
            lo_idx[n_lo] = offset + i
            lo_val[n_lo] = -k * (d_lo - rho_s[i])
            n_lo += 1
        if d_hi <= rho_i[i]:
            hi_idx[n_hi] = offset + i
            hi_val[n_hi] = k * (d_hi - rho_s[i])
            n_hi += 1
    counts[0] = n_lo
    counts[1] = n_hi


@njit(cache=True)
def merge_bounds(lb: np.ndarray, ub: np.ndarray, lo_idx: np.ndarray, lo_val: np.ndarray, hi_idx: np.ndarray,
                 hi_val: np.ndarray) -> None:
    """Intersect the box [lb, ub] with sparse bounds, each first clipped into the current box (priority order)."""
    for k in range(lo_idx.shape[0]):
        i = lo_idx[k]
        lo = min(max(lo_val[k], lb[i]), ub[i])
        lb[i] = lo
    for k in range(hi_idx.shape[0]):
        i = hi_idx[k]
        hi = max(min(hi_val[k], ub[i]), lb[i])
        ub[i] = hi
