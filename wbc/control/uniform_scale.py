"""RMRC's uniform scaling into the velocity limits, applied to the QP's objective (QPController's
``saturation="uniform"``), and the objective's unconstrained minimiser it computes on the way."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from wbc.geometry.linalg import cho_solve_vec, cholesky


@njit(cache=True)
def uniform_scale(H: np.ndarray, c: np.ndarray, lb: np.ndarray, ub: np.ndarray, v_max: np.ndarray,
                  Hf: np.ndarray, Lf: np.ndarray, x: np.ndarray, idx: np.ndarray, apply: bool) -> float:
    """ratio = max_i |v_i| / v_max_i of the unconstrained minimiser v = -H^-1 c over the free inputs (lb_i < ub_i;
    the locked ones held at zero); when ratio > 1, c is divided by it (in place), which divides that minimiser by
    it: RMRC's uniform scaling into the velocity limits, applied to the objective, so that a saturated input slows
    the whole motion instead of making the other inputs distort it. Returns the ratio (0 when H is not positive
    definite on the free inputs: then c is left alone). With ``apply`` False, c is never divided (the minimiser and
    the ratio alone: the saturation in the null space starts from them). x[:nf] holds the unscaled minimiser on the
    free inputs idx[:nf] on return. Work arrays Hf, Lf (n, n), x (n,), idx (n,) int64.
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
    if not cholesky(Hf[:nf, :nf], Lf[:nf, :nf]):
        return 0.0
    for a in range(nf):
        x[a] = -c[idx[a]]
    cho_solve_vec(Lf[:nf, :nf], x[:nf], x[:nf])     # H_f x = -c_f
    ratio = 0.0
    for a in range(nf):
        vm = v_max[idx[a]]
        if vm > 0.0 and math.isfinite(vm):
            ratio = max(ratio, abs(x[a]) / vm)
    if apply and ratio > 1.0:
        for i in range(n):
            c[i] /= ratio
    return ratio


def scaled_minimiser(H: np.ndarray, c: np.ndarray, cp: np.ndarray, lb: np.ndarray, ub: np.ndarray,
                     v_max: np.ndarray, work: tuple, m: np.ndarray, apply: bool) -> float:
    """QPController's modular build through :func:`uniform_scale` (``work``: its Hf, Lf, x, idx): the ratio, c and
    the primary objective's linear term ``cp`` divided by it when ``apply`` and it is above 1, and the (scaled)
    unconstrained minimiser written into ``m`` (n,) on the free inputs, zero on the others (left alone when the
    ratio is 0)."""
    ratio = uniform_scale(H, c, lb, ub, v_max, *work, apply)
    if apply and ratio > 1.0:
        cp /= ratio
    if ratio > 0.0:
        x, idx = work[2], work[3]
        nf = int(np.count_nonzero(lb < ub))
        m.fill(0.0)
        m[idx[:nf]] = x[:nf] / (max(ratio, 1.0) if apply else 1.0)
    return ratio
