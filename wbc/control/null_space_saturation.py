"""Saturation in the null space (SNS): the largest scaling of a task's rate that fits a velocity box, direction kept.

The idea is Flacco, De Luca and Khatib's (ICRA 2012; IEEE T-RO 2015): when the command that realises a task's rate
xdot asks some input for more than its bound, do not shrink every input together (uniform scaling, RMRC's way);
hold the input that leaves the box first at the bound it hits, solve the task again with the inputs still free, and
repeat. Each pass gives, over the free set F (the held set S, at the values v_S)::

    v_F(s) = s a_F + b_F,    a_F = J_F# xdot,    b_F = -J_F# (J_S v_S),
    J_F# = W_F^-1 J_F^T (J_F W_F^-1 J_F^T)^-1          (the metric-weighted pseudo-inverse of the free columns)

so that J v(s) = s xdot exactly for every s, and the task scale of the pass is the largest s in [0, 1] with
lb_F <= s a_F + b_F <= ub_F. The best scale over the passes is kept (with the held set that gave it); the passes end
when the scale reaches 1, or when fewer free inputs than task rows are left (J_F loses rank). Then a null-space
velocity v_n is added as far as the box allows: v = v(s*) + beta N_F v_n, N_F = I - J_F# J_F (zero on the held
inputs), beta the largest in [0, 1] keeping v in the box; N_F v_n leaves J v unchanged.

Inputs with lb_i >= ub_i (locked joints, a pinned damper) are held at lb_i from the start; inputs the caller marks
as not holdable are never held by a pass: when one of them is the critical input its bound caps the scale (the
passes end there). The uniform scaling of
the whole unscaled command v0 = J_F0# xdot + N_F0 v_n is the first candidate (when every held input is at zero), so
the result never scales the task less than uniform scaling would on the same box. Where v0 lies in the box it is
returned unchanged (scale 1). The arithmetic is one compiled function over caller-owned work arrays
(:class:`SnsWork`), which a control tick reuses: it allocates nothing. QPController's side of it is here too: the
option's parsing (:func:`saturation_option`), the step over a built QP (:func:`null_space_step`) and the uniform
scaling it falls back on (:func:`scale_uniformly`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from wbc.control.qp import QP
from wbc.control.solve_checks import violation
from wbc.errors import ConfigError
from wbc.geometry.linalg import cho_solve_vec, cholesky

#: QPController's saturation modes (what happens when the objective's minimiser leaves the box)
SATURATIONS = ("null_space", "uniform", "none")

#: relative size under which a column of the pass's task part counts as zero (its input is then not scaled by s)
_TINY = 1e-13


@njit(cache=True)
def _pass(J: np.ndarray, xdot: np.ndarray, w: np.ndarray, held: np.ndarray, vh: np.ndarray, a: np.ndarray,
          b: np.ndarray, K: np.ndarray, L: np.ndarray, y: np.ndarray, z: np.ndarray) -> bool:
    """One SNS pass: a = J_F# xdot and b = -J_F# (J_S v_S) on the free inputs (zero on the held ones, where b holds
    v_S). False when fewer free inputs than rows remain or J_F W_F^-1 J_F^T is not positive definite."""
    r, n = J.shape
    nf = 0
    for i in range(n):
        if held[i] == 0:
            nf += 1
    if nf < r:
        return False
    for p in range(r):                       # K = J_F W_F^-1 J_F^T, z = J_S v_S
        s = 0.0
        for i in range(n):
            if held[i] != 0:
                s += J[p, i] * vh[i]
        z[p] = s
        for q in range(p, r):
            t = 0.0
            for i in range(n):
                if held[i] == 0:
                    t += J[p, i] * J[q, i] / w[i]
            K[p, q] = t
            K[q, p] = t
    if not cholesky(K, L):
        return False
    for p in range(r):
        y[p] = xdot[p]
    cho_solve_vec(L, y, y)                   # y = K^-1 xdot
    cho_solve_vec(L, z, z)                   # z = K^-1 J_S v_S
    for i in range(n):
        if held[i] != 0:
            a[i] = 0.0
            b[i] = vh[i]
            continue
        sa = 0.0
        sb = 0.0
        for p in range(r):
            sa += J[p, i] * y[p]
            sb += J[p, i] * z[p]
        a[i] = sa / w[i]
        b[i] = -sb / w[i]
    return True


@njit(cache=True)
def _scale(a: np.ndarray, b: np.ndarray, lb: np.ndarray, ub: np.ndarray, held: np.ndarray, holdable: np.ndarray,
           tol: float) -> tuple:
    """(s, critical input, its bound) of v = s a + b on the free inputs: s the largest in [0, 1] with
    lb <= v <= ub there (-1 when no s in [0, 1] fits), the critical input the one whose bound caps s first (-1 when
    none does below 1; an input with a_i = 0 outside its box is critical at once; when no s fits and no bound caps
    s below 1, the input that needs the largest s to enter its box), and the bound it is held at: the one it crosses
    as s grows past the cap (ub for a_i > 0, lb for a_i < 0, the violated one for a_i = 0); critical -1 too when
    that input may not be held (holdable_i = 0)."""
    amax = 0.0
    for i in range(a.shape[0]):
        amax = max(amax, abs(a[i]))
    tiny = _TINY * max(amax, 1e-300)
    hi, lo, crit, bound = 1.0, 0.0, -1, 0.0
    crit_hi = math.inf
    lo_crit, lo_bound = -1, 0.0
    for i in range(a.shape[0]):
        if held[i] != 0:
            continue
        ai, bi = a[i], b[i]
        if ai > tiny:
            up, down, hit, miss = (ub[i] - bi) / ai, (lb[i] - bi) / ai, ub[i], lb[i]
        elif ai < -tiny:
            up, down, hit, miss = (lb[i] - bi) / ai, (ub[i] - bi) / ai, lb[i], ub[i]
        elif bi > ub[i] + tol or bi < lb[i] - tol:
            up, down, hit = -math.inf, math.inf, (ub[i] if bi > ub[i] else lb[i])
            miss = hit
        else:
            continue
        if up < crit_hi:
            crit_hi, crit, bound = up, i, hit
        if down > lo:
            lo, lo_crit, lo_bound = down, i, miss
    hi = min(hi, crit_hi)
    s = hi if lo <= hi + tol and hi >= 0.0 else -1.0
    if crit_hi >= 1.0:
        crit = -1
        if s < 0.0:         # no s <= 1 brings this input into its box: it is the one to hold (at the bound it misses)
            crit, bound = lo_crit, lo_bound
    if crit >= 0 and holdable[crit] == 0:
        crit = -1           # an input that may not be held caps the scale: no further pass
    return s, crit, bound


@njit(cache=True)
def null_space_saturation(J: np.ndarray, xdot: np.ndarray, w: np.ndarray, lb: np.ndarray, ub: np.ndarray,
                          v_null: np.ndarray, holdable: np.ndarray, out: np.ndarray, held: np.ndarray,
                          best_held: np.ndarray, vh: np.ndarray, a: np.ndarray, b: np.ndarray, m: np.ndarray,
                          K: np.ndarray, L: np.ndarray, y: np.ndarray, z: np.ndarray) -> float:
    """The SNS command of the module docstring; returns the task scale s in [0, 1] with J out = s xdot and
    lb <= out <= ub, or -1 when no s in [0, 1] fits (the box is empty, or no held set gives one; out is then zero).

    J (r, n) the task Jacobian over the inputs, xdot (r,) the task's rate [its units, e.g. m/s and rad/s], w (n,)
    the metric's diagonal (positive: the pseudo-inverse's weights, W = diag(w)), lb, ub (n,) the box [input units],
    v_null (n,) a velocity for the null space (any: its part along the task is removed, N_F0 v_null is what is
    added; zeros for none), holdable (n,) int64: 1 where a pass may hold the input at a bound, 0 where it may not
    (its bound then caps the scale: the passes end when it is the critical one). Writes the command into out (n,)
    and, per input, whether it ends held into held (n,) int64 (1 held at a bound by a pass, 2 fixed by the box,
    0 free). Work arrays best_held (n,) int64, vh, a, b, m (n,), K, L (r, r), y, z (r,).
    """
    r, n = J.shape
    tol = 1e-12
    fixed_nonzero = False
    for i in range(n):
        out[i] = 0.0
        if lb[i] > ub[i] + tol:
            held[i] = 0
            return -1.0
        if lb[i] >= ub[i]:
            held[i] = 2
            vh[i] = lb[i]
            fixed_nonzero = fixed_nonzero or lb[i] != 0.0
        else:
            held[i] = 0
            vh[i] = 0.0
    if not _pass(J, xdot, w, held, vh, a, b, K, L, y, z):
        return -1.0
    # the null-space velocity's free part, projected: m = N_F0 v_null (J m = 0)
    _project(J, w, held, v_null, m, K, L, y)
    # the unscaled command v0 = a + b + m: returned as it is when it fits
    inside = True
    for i in range(n):
        v = a[i] + b[i] + m[i]
        out[i] = v
        if v < lb[i] - tol or v > ub[i] + tol:
            inside = False
    if inside:
        return 1.0
    # the first candidate: v0 scaled uniformly (s v0 keeps J (s v0) = s xdot only when the held inputs are zero)
    best = -1.0
    if not fixed_nonzero:
        best = _uniform(out, lb, ub, held, tol)
    best_is_uniform = best >= 0.0
    for i in range(n):
        best_held[i] = held[i]
    # the passes: hold the critical input at the bound it hits, re-solve the task on the rest
    for _ in range(n + 1):
        s, crit, bound = _scale(a, b, lb, ub, held, holdable, tol)
        if s > best or (best_is_uniform and s >= best):
            best = s
            best_is_uniform = False
            for i in range(n):
                best_held[i] = held[i]
        if crit < 0 or s >= 1.0:
            break
        held[crit] = 1
        vh[crit] = bound
        if not _pass(J, xdot, w, held, vh, a, b, K, L, y, z):
            break
    if best < 0.0:
        for i in range(n):
            out[i] = 0.0
            held[i] = best_held[i]
        return -1.0
    if best_is_uniform:
        for i in range(n):
            out[i] *= best
            held[i] = best_held[i]
        return best
    # the best held set again (its values: the bound each input was held at), then the null-space velocity
    for i in range(n):
        held[i] = best_held[i]
    _pass(J, xdot, w, held, vh, a, b, K, L, y, z)
    _project(J, w, held, v_null, m, K, L, y)
    beta = 1.0
    for i in range(n):
        v = best * a[i] + b[i]
        if v > ub[i]:
            v = ub[i]
        elif v < lb[i]:
            v = lb[i]
        out[i] = v
        mi = m[i]
        if mi > 0.0:
            beta = min(beta, max(0.0, (ub[i] - v) / mi))
        elif mi < 0.0:
            beta = min(beta, max(0.0, (lb[i] - v) / mi))
    if beta > 0.0:
        for i in range(n):
            out[i] += beta * m[i]
    return best


@njit(cache=True)
def _uniform(v: np.ndarray, lb: np.ndarray, ub: np.ndarray, held: np.ndarray, tol: float) -> float:
    """The largest s in [0, 1] with lb <= s v <= ub on the free inputs (-1 when none)."""
    hi, lo = 1.0, 0.0
    for i in range(v.shape[0]):
        if held[i] != 0:
            continue
        vi = v[i]
        if vi > 0.0:
            hi = min(hi, ub[i] / vi)
            lo = max(lo, lb[i] / vi)
        elif vi < 0.0:
            hi = min(hi, lb[i] / vi)
            lo = max(lo, ub[i] / vi)
        elif lb[i] > tol or ub[i] < -tol:
            return -1.0
    if hi < 0.0 or lo > hi + tol:
        return -1.0
    return hi


@njit(cache=True)
def _project(J: np.ndarray, w: np.ndarray, held: np.ndarray, v: np.ndarray, m: np.ndarray, K: np.ndarray,
             L: np.ndarray, y: np.ndarray) -> None:
    """m = N_F v on the free inputs (zero on the held ones): m_F = v_F - W_F^-1 J_F^T K^-1 J_F v_F, with L the
    Cholesky factor of K = J_F W_F^-1 J_F^T that the last :func:`_pass` left."""
    r, n = J.shape
    for p in range(r):
        s = 0.0
        for i in range(n):
            if held[i] == 0:
                s += J[p, i] * v[i]
        y[p] = s
    cho_solve_vec(L, y, y)
    for i in range(n):
        if held[i] != 0:
            m[i] = 0.0
            continue
        s = 0.0
        for p in range(r):
            s += J[p, i] * y[p]
        m[i] = v[i] - s / w[i]


class SnsWork:
    """The work arrays of :func:`null_space_saturation` for n inputs and r task rows, allocated once; ``out`` holds
    the last command, ``held`` the last held flags, ``xdot`` a buffer for the task's rate (the caller's),
    ``holdable`` the inputs a pass may hold (all by default; the caller's to set)."""

    def __init__(self, n: int, r: int = 6) -> None:
        self.out, self.vh, self.a, self.b, self.m = (np.zeros(n) for _ in range(5))
        self.held, self.best_held = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        self.holdable = np.ones(n, dtype=np.int64)
        self.K, self.L = np.zeros((r, r)), np.zeros((r, r))
        self.y, self.z, self.xdot = np.zeros(r), np.zeros(r), np.zeros(r)

    def run(self, J: np.ndarray, xdot: np.ndarray, w: np.ndarray, lb: np.ndarray, ub: np.ndarray,
            v_null: np.ndarray) -> float:
        """:func:`null_space_saturation` into ``out`` and ``held``; returns the scale (-1 when none fits)."""
        r = J.shape[0]
        return null_space_saturation(J, xdot, w, lb, ub, v_null, self.holdable, self.out, self.held,
                                     self.best_held, self.vh, self.a, self.b, self.m, self.K[:r, :r],
                                     self.L[:r, :r], self.y[:r], self.z[:r])


def sns(J: np.ndarray, xdot: np.ndarray, lb: np.ndarray, ub: np.ndarray, w: np.ndarray | None = None,
        v_null: np.ndarray | None = None, holdable: np.ndarray | None = None) -> tuple[np.ndarray, float, np.ndarray]:
    """(v, s, held): :func:`null_space_saturation` as values, for inspection and tests (allocates; a control tick
    uses :class:`SnsWork`). ``w`` defaults to ones (the orthogonal pseudo-inverse), ``v_null`` to zeros,
    ``holdable`` (bools) to every input."""
    J = np.ascontiguousarray(J, dtype=float)
    r, n = J.shape
    work = SnsWork(n, r)
    if holdable is not None:
        work.holdable[:] = np.asarray(holdable, dtype=bool)
    w = np.ones(n) if w is None else np.ascontiguousarray(w, dtype=float)
    vn = np.zeros(n) if v_null is None else np.ascontiguousarray(v_null, dtype=float)
    s = work.run(J, np.ascontiguousarray(xdot, dtype=float), w, np.ascontiguousarray(lb, dtype=float),
                 np.ascontiguousarray(ub, dtype=float), vn)
    return work.out.copy(), s, work.held.copy()


def saturation_option(saturation: str | None, scale_to_limits: bool | None,
                      valid: tuple[str, ...] = SATURATIONS) -> str:
    """QPController's saturation mode from its two options (``saturation``, and the former switch
    ``scale_to_limits``: True is "uniform", False "none"), validated against ``valid``; :class:`ConfigError` when
    unknown or when the two contradict."""
    legacy = None if scale_to_limits is None else ("uniform" if scale_to_limits else "none")
    if saturation is None:
        return "null_space" if legacy is None else legacy
    if not isinstance(saturation, str) or saturation not in valid:
        raise ConfigError(f"unknown saturation {saturation!r}; valid: {', '.join(valid)}")
    if legacy is not None and legacy != saturation:
        raise ConfigError(f"scale_to_limits={scale_to_limits} means saturation={legacy!r}, which contradicts "
                          f"saturation={saturation!r}; give saturation alone (valid: {', '.join(valid)})")
    return saturation


def null_space_step(ctrl, qp: QP) -> np.ndarray | None:
    """The saturation in the null space for a wbc.QPController ``ctrl``'s own build ``qp`` (its module docstring),
    or None where it does not apply (no pose task or minimiser, a metric that is not diagonal, a minimiser inside
    the box) or no task scale s > 0 fits.

    From the build's unscaled minimiser v0: the task's rate xdot = J v0 (the pose task's rate r wherever the
    pseudo-inverse is not damped) and the SNS scale s (:class:`SnsWork`, over the box, with the metric's diagonal
    as the pseudo-inverse's weights and v0's null-space part as its null-space velocity); then the QP's objective
    minimised under its own constraints and J v = s xdot (one solve; with the base's hold while a damper binds,
    QPController._held_base). Where that solve fails, the SNS command itself if it meets the QP's rows (it meets
    the box by construction), else None. Sets ``last_scale`` (-1 when no s fitted) and ``last_stages`` (2 when it
    ran)."""
    fast, ft, kin = ctrl._fast, ctrl.frame_task, ctrl._kin
    if ft is None or kin is None or ctrl.last_ratio <= 0.0:
        return None
    own_fast = fast is not None and qp is ctrl._qp_fast
    v0 = fast.sol if own_fast else ctrl._minimiser
    if np.all(qp.lb <= v0) and np.all(v0 <= qp.ub):
        return None         # nothing saturates: the solver's answer (the rows, if any, may still bind)
    if own_fast:
        w = ctrl._metric_diag
    elif ctrl._project:
        W = ctrl._W
        w = np.diag(W).copy()
        if np.count_nonzero(W) != np.count_nonzero(w):
            return None     # a metric with off-diagonal terms: the SNS here weighs by a diagonal
    else:
        w = np.ones(qp.n)   # the weighted hierarchy has no metric: the orthogonal pseudo-inverse
    J = ft.jacobian(ctrl.robot, kin)
    r = J.shape[0]
    work = ctrl._sns
    xdot = work.xdot[:r]
    np.dot(J, v0, out=xdot)
    s = work.run(J, xdot, w, qp.lb, qp.ub, v0)
    ctrl.last_scale = s
    if not s > 0.0:
        return None
    ctrl.last_stages = 2
    if len(qp.b) == 0 and r == 6:
        A2, b2 = ctrl._A2, ctrl._b2
        A2[:] = J
        np.multiply(xdot, s, out=b2)
    else:
        A2, b2 = np.vstack([qp.A, J]), np.concatenate([qp.b, s * xdot])
    v2, status = ctrl._backend_solve(QP(qp.H, qp.c, qp.G, qp.h, A2, b2, qp.lb, qp.ub, qp.input_names, qp.rows))
    if status == "solved" and violation(qp.G, qp.h, A2, b2, qp.lb, qp.ub, v2) <= 1e-7:
        held = ctrl._held_base(qp, J, A2, b2, v2)
        return v2 if held is None else held
    v = work.out.copy()
    if violation(qp.G, qp.h, qp.A, qp.b, qp.lb, qp.ub, v) <= 1e-9:
        return v
    return None


def scale_uniformly(qp: QP, ratio: float) -> None:
    """The uniform scaling applied to a build's objective (c and cp divided by ``ratio``, the largest ratio of the
    minimiser's inputs to their limits, when above 1), for a null-space tick where no task scale fitted."""
    if ratio > 1.0:
        qp.c /= ratio
        if qp.cp is not None:
            qp.cp /= ratio
