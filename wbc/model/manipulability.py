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

which is O(n) and fully vectorised. The finite-difference test in tests/test_manipulability.py guards this algebra.
"""

from __future__ import annotations

import math

import numpy as np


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
