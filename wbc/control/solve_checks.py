"""The checks QPController makes on a solver's answer: the largest violation of the rows and the box, whether a
bound or row is active, and the clip into the box, in one compiled pass; and the safe command it falls back on when
an answer fails them."""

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
def rows_hold(G: np.ndarray, h: np.ndarray, v: np.ndarray) -> bool:
    """Whether G v <= h holds row by row, exactly (no tolerance)."""
    for r in range(h.shape[0]):
        s = 0.0
        for i in range(v.shape[0]):
            s += G[r, i] * v[i]
        if not s <= h[r]:
            return False
    return True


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


def verdict(worst: float) -> str:
    """The status of a solver's answer from its largest violation ``worst`` (:func:`finalize`): "solved" when it is
    within 1e-5, else the reason the answer is not to be used."""
    if not worst > 1e-5:
        return "solved"
    return "non-finite solution" if worst == np.inf else f"solution violates constraints by {worst:.2e}"


def safe_command(qp, robot, kin, ft) -> np.ndarray:
    """QPController's fallback for a failed solve of ``qp``: damped least squares on the pose task ``ft`` (a
    FrameTask or None) at the kinematics ``kin`` of ``robot``, clipped into the box; zero when the box or the task
    is unusable."""
    nv = qp.n
    lb, ub = qp.lb, qp.ub
    if not np.all(lb <= ub + 1e-12):
        return np.zeros(nv)
    v = np.zeros(nv)
    if kin is not None and ft is not None and ft.target is not None:
        J = ft.jacobian(robot, kin)
        r = ft.rate(ft.error(robot, kin))
        A = J @ J.T + 1e-2 * np.eye(J.shape[0])
        v = J.T @ np.linalg.solve(A, r)
        if not np.all(np.isfinite(v)):
            v = np.zeros(nv)
    zero_ok = np.all(lb <= 0.0) and np.all(ub >= 0.0)
    v = np.clip(v, lb, ub)
    if len(qp.b) or (len(qp.h) and np.any(qp.G @ v > qp.h)):
        # rows the clip cannot honour: stand still if that is feasible, else the clipped command
        return np.zeros(nv) if zero_ok and (not len(qp.h) or np.all(qp.h >= 0)) else v
    return v
