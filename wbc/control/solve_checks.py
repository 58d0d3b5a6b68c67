"""The checks QPController makes on a solver's answer: the largest violation of the rows and the box, whether a
bound or row is active, and the clip into the box, in one compiled pass."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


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
