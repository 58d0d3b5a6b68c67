"""Yoshikawa's manipulability M = sqrt(det(J J^T)) and its analytic gradient with respect to the joint positions.

Pinocchio 3.8's Python API has no kinematic Hessian, so the gradient is derived from the Jacobian's own columns.
For a serial chain whose joints are ordered root to tip, with the geometric Jacobian taken at the end-effector point
in world-aligned axes (columns J_i = [v_i; w_i], v linear, w angular), the column derivatives are

    dv_i/dq_k = w_k x v_i  (k <= i),      w_i x v_k  (k > i)
    dw_i/dq_k = w_k x w_i  (k <= i),      0          (k > i)

(the joint k turns everything beyond it; a joint beyond i only moves the end-effector point). With the whole-body
Jacobian J = Jq B(q) (B maps base inputs to joint rates) and P = (J J^T)^-1 J, Jacobi's formula gives

    dM/dq_k = M [ <P B^T, dJq/dq_k> + <Jq^T P, dB/dq_k> ]

and the first inner product collapses, by the scalar triple product, into prefix and suffix sums over the columns:

    <Q, dJq/dq_k> = w_k . sum_{i>=k} (v_i x Qv_i + w_i x Qw_i)  +  v_k . sum_{i<k} (Qv_i x w_i),   Q = P B^T

which is O(n). :func:`manipulability_gradient_of` is the NumPy reference; :func:`manipulability_gradient` and
:func:`manipulability_gradient_chain` are the control tick's compiled forms of the same algebra (the tests in
tests/model/test_manipulability.py check them against each other and against finite differences).

The pseudo-inverse of a Jacobian is damped near its singularities by the manipulability (Nakamura-Hanafusa,
:func:`nh_damping`): RMRC's law and the QP's pose task both use it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from wbc.geometry.linalg import cho_solve, cholesky, matmul, sym_product


def manipulability_of(J: np.ndarray) -> float:
    """sqrt(det(J J^T)) of a (r, n) Jacobian; 0 at (and numerically below) a singularity."""
    d = float(np.linalg.det(J @ J.T))
    return math.sqrt(d) if d > 0.0 else 0.0


def manipulability_gradient_of(Jq: np.ndarray, B: np.ndarray | None = None,
                               dB: dict[int, np.ndarray] | None = None) -> tuple[float, np.ndarray]:
    """M and dM/dq for J = Jq B(q).

    Jq: (6, n) geometric Jacobian [linear; angular] of a serial chain at the end-effector point, world-aligned axes,
    columns in chain order. B: (n, m) input map (identity when None). dB: {k: dB/dq_k} for the few k where B depends
    on q (the base yaw). Returns (M, grad) with grad of shape (n,); grad is zero at a singularity (M = 0).
    """
    J = Jq if B is None else Jq @ B
    A = J @ J.T
    d = float(np.linalg.det(A))
    n = Jq.shape[1]
    if d <= 1e-300:
        return 0.0, np.zeros(n)
    M = math.sqrt(d)
    P = np.linalg.solve(A, J)                      # (6, m): (J J^T)^-1 J
    Q = P if B is None else P @ B.T               # (6, n)
    v, w = Jq[:3].T, Jq[3:].T                      # (n, 3) columns
    Qv, Qw = Q[:3].T, Q[3:].T
    c = np.cross(v, Qv) + np.cross(w, Qw)          # terms with k <= i
    dd = np.cross(Qv, w)                           # terms with k > i
    suffix = np.cumsum(c[::-1], axis=0)[::-1]      # sum over i >= k
    prefix = np.cumsum(dd, axis=0) - dd            # sum over i < k
    g = np.einsum("ij,ij->i", w, suffix) + np.einsum("ij,ij->i", v, prefix)
    if dB:
        JtP = Jq.T @ P                             # (n, m)
        for k, dBk in dB.items():
            g[k] += float(np.sum(JtP * dBk))
    return M, M * g


@njit(cache=True)
def nh_damping(M: float, lam_max2: float, m0: float) -> float:
    """Nakamura-Hanafusa damping lambda^2 of a pseudo-inverse whose Jacobian has manipulability M:
    lam_max2 (1 - (M / m0)^2) when M < m0, else 0."""
    return lam_max2 * (1.0 - (M / m0) ** 2) if M < m0 else 0.0


@njit(cache=True)
def sqrt_det_gram_ws(J: np.ndarray, G: np.ndarray, L: np.ndarray) -> float:
    """sqrt(det(J J^T)) through the Cholesky factor L of G = J J^T (both written); 0 when not positive definite."""
    sym_product(J, J.T, G)
    if not cholesky(G, L):
        return 0.0
    M = 1.0
    for i in range(L.shape[0]):
        M *= L[i, i]
    return M


@njit(cache=True)
def sqrt_det_gram(J: np.ndarray, L: np.ndarray) -> float:
    """:func:`sqrt_det_gram_ws` with its own work array."""
    return sqrt_det_gram_ws(J, np.empty((J.shape[0], J.shape[0])), L)


@njit(cache=True)
def chain_gradient_ws(Jq: np.ndarray, Q: np.ndarray, g: np.ndarray, c: np.ndarray, d: np.ndarray) -> None:
    """g_k = <Q, dJq/dq_k> for a chain-ordered geometric Jacobian, by the prefix and suffix sums of the module
    docstring; work arrays c, d (n, 3)."""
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
def chain_gradient(Jq: np.ndarray, Q: np.ndarray, g: np.ndarray) -> None:
    """:func:`chain_gradient_ws` with its own work arrays."""
    n = Jq.shape[1]
    chain_gradient_ws(Jq, Q, g, np.empty((n, 3)), np.empty((n, 3)))


@njit(cache=True)
def manipulability_gradient_chain_ws(Jq: np.ndarray, g: np.ndarray, L: np.ndarray, A: np.ndarray, P: np.ndarray,
                                     c: np.ndarray, d: np.ndarray) -> float:
    """:func:`manipulability_gradient_chain` with work arrays L, A (6, 6), P (6, n), c, d (n, 3) (the tick's form)."""
    r = Jq.shape[0]
    sym_product(Jq, Jq.T, A)                 # A = Jq Jq^T
    if not cholesky(A, L):
        for k in range(g.shape[0]):
            g[k] = 0.0
        return 0.0
    M = 1.0
    for i in range(r):
        M *= L[i, i]
    cho_solve(L, Jq, P)
    chain_gradient_ws(Jq, P, g, c, d)
    for k in range(g.shape[0]):
        g[k] *= M
    return M


@njit(cache=True)
def manipulability_gradient_chain(Jq: np.ndarray, g: np.ndarray) -> float:
    """M = sqrt(det(Jq Jq^T)) and g = dM/dq of a chain's own Jacobian (no input map); 0 and g = 0 when singular."""
    n = Jq.shape[1]
    return manipulability_gradient_chain_ws(Jq, g, np.zeros((6, 6)), np.empty((6, 6)), np.empty((6, n)),
                                            np.empty((n, 3)), np.empty((n, 3)))


@njit(cache=True)
def manipulability_gradient(Jq: np.ndarray, B: np.ndarray, yaw_i: int, dB: np.ndarray, g: np.ndarray) -> float:
    """M = sqrt(det(J J^T)) of J = Jq B and g = dM/dq (written into g), the algebra of the module docstring.

    Jq (6, n) chain-ordered geometric Jacobian, B (n, m) input map, dB (n, m) derivative of B with respect to q[yaw_i]
    (ignored when yaw_i < 0). Returns 0 with g = 0 when J J^T is not positive definite (at a singularity).
    """
    n = Jq.shape[1]
    J = matmul(Jq, B)
    L = np.zeros((6, 6))
    M = sqrt_det_gram(J, L)
    if M == 0.0:
        g[:] = 0.0
        return 0.0
    P = np.empty_like(J)
    cho_solve(L, J, P)
    chain_gradient(Jq, matmul(P, B.T), g)
    if yaw_i >= 0:
        JtP = matmul(Jq.T, P)
        acc = 0.0
        for i in range(n):
            for j in range(B.shape[1]):
                acc += JtP[i, j] * dB[i, j]
        g[yaw_i] += acc
    for k in range(n):
        g[k] *= M
    return M
