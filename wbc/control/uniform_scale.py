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
