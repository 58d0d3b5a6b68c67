"""Small dense linear algebra, compiled (numba): Cholesky factor and solves, products, finiteness.

The control tick's matrices are tiny (6 x 10 on the mobile WAM), so explicit loops cost less than BLAS calls and
allocate nothing when given their outputs. Every function is the foundation of the model's and the controller's
kernels; compiled on first use and cached on disk (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def cholesky(A: np.ndarray, L: np.ndarray) -> bool:
    """L L^T = A for a small symmetric positive-definite A (lower triangle of L written, its upper part zeroed);
    False when A is not (numerically) positive definite: a pivot at or below 1e-13 max_i A_ii."""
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
def cho_solve(L: np.ndarray, Bm: np.ndarray, X: np.ndarray) -> None:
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
def cho_solve_vec(L: np.ndarray, b: np.ndarray, x: np.ndarray) -> None:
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
def matmul_into(X: np.ndarray, Y: np.ndarray, out: np.ndarray) -> None:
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
def matmul(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """X @ Y into a new array."""
    out = np.empty((X.shape[0], Y.shape[1]))
    matmul_into(X, Y, out)
    return out


@njit(cache=True)
def sym_product(X: np.ndarray, Y: np.ndarray, out: np.ndarray) -> None:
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
def gram(J: np.ndarray) -> np.ndarray:
    """J J^T by explicit loops, into a new array."""
    A = np.empty((J.shape[0], J.shape[0]))
    sym_product(J, J.T, A)
    return A


@njit(cache=True)
def all_finite(x: np.ndarray) -> bool:
    """Whether every entry of a 1-D array is finite."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True
