"""The projected hierarchy of QPController: secondary objectives added through the pose task's null-space projector.

For the pose task's Jacobian J (r, n) and the regularisation metric W (the damping and base weights, positive
definite), the W-weighted null-space projector is N = I - W^-1 J^T (J W^-1 J^T)^-1 J. Secondary objectives
(H2, c2) enter the QP as N^T H2 N and N^T c2 (:func:`add_projected`), so they act only where the pose task leaves the
inputs free; with the diagonal metric of the default terms the projector is kept as its factors X = W^-1 J^T and
Y = (J X)^-1 J (:func:`projector_factors`), N = I - X Y, and the sums are accumulated row by row
(:func:`add_projected_rows`). Explicit loops: the matrices are tiny, so BLAS calls would cost more than the
arithmetic.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from wbc.geometry.linalg import cho_solve, cholesky, matmul_into, sym_product

#: the metric's weight of an input that no regularisation term weighs (keeps the metric positive definite)
BARE_WEIGHT = 1e-9


@njit(cache=True)
def floor_metric(W: np.ndarray) -> None:
    """W_ii = BARE_WEIGHT wherever W_ii <= 0: an input nothing else weighs keeps the metric positive definite. W is
    the (n, n) metric or its diagonal (n,)."""
    for i in range(W.shape[0]):
        if W.ndim == 1:
            if W[i] <= 0.0:
                W[i] = BARE_WEIGHT
        elif W[i, i] <= 0.0:
            W[i, i] = BARE_WEIGHT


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
        if not cholesky(W, Lw):
            return False
        cho_solve(Lw, np.ascontiguousarray(J.T), X)
    matmul_into(J, X, JX)
    if not cholesky(JX, L):
        return False
    cho_solve(L, J, Y)                                    # Y = (J W^-1 J^T)^-1 J
    matmul_into(X, Y, N)
    for i in range(n):
        for j in range(n):
            N[i, j] = (1.0 if i == j else 0.0) - N[i, j]
    matmul_into(H2, N, T1)                                # T1 = H2 N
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
    sym_product(J, X, JX)                                 # J X = J W^-1 J^T
    if not cholesky(JX, L):
        return False
    cho_solve(L, J, Y)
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
