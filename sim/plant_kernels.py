"""Compiled (numba) kernels of the plant's per-period bookkeeping: the joint servo's reference, the sensor samples, and
the force estimate's wrench map. Same arithmetic, in the same order, as the NumPy code they replace (the model is
stated in :mod:`wbc.sim.plant` and :mod:`wbc.sim.plant_sensors`); compiled on first use and cached on disk
(``cache=True``).

They exist for speed only: each one replaces several small NumPy calls, whose call overheads dominate the plant's
Python cost per control period, with one compiled call (examples/benchmark_plant.py measures the loop).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def servo_reference(q_ref: np.ndarray, qd: np.ndarray, dt: float, lo: np.ndarray, hi: np.ndarray,
                    ctrl_p: np.ndarray, ctrl_v: np.ndarray) -> None:
    """q_ref += qd dt within [lo, hi]; ctrl_p = q_ref, ctrl_v = qd (the servo's position and velocity inputs)."""
    for i in range(q_ref.shape[0]):
        r = q_ref[i] + qd[i] * dt
        r = min(max(r, lo[i]), hi[i])
        q_ref[i] = r
        ctrl_p[i] = r
        ctrl_v[i] = qd[i]


@njit(cache=True)
def clip_finite(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Clip ``x`` into [lo, hi] in place if every entry is finite; False (``x`` untouched) otherwise."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    for i in range(x.shape[0]):
        x[i] = min(max(x[i], lo[i]), hi[i])
    return True


@njit(cache=True)
def sample_arm(noise: np.ndarray, scale: np.ndarray, q: np.ndarray, qd: np.ndarray, tau_con: np.ndarray,
               tau_act: np.ndarray, tau_grav: np.ndarray, tau_f: np.ndarray, alpha: float, q_meas: np.ndarray,
               qd_meas: np.ndarray, tau_meas: np.ndarray, tau_ext_meas: np.ndarray, take_torques: bool,
               take_joints: bool) -> None:
    """One 500 Hz sample of the arm's sensors. ``noise`` (21,): standard normal draws, scaled by ``scale`` into
    joint position, joint velocity and external torque noise. The external-torque estimate is low-pass filtered
    every tick, tau_f += alpha (tau_con + n_tau - tau_f); a sample that gets through copies it (and the servo's total
    torque tau_act + tau_grav) out, likewise the noisy joint positions and velocities."""
    n = q.shape[0]
    for i in range(n):
        tmp = tau_con[i] + noise[2 * n + i] * scale[2 * n + i]
        tmp -= tau_f[i]
        tmp *= alpha
        tau_f[i] += tmp
    if take_torques:
        for i in range(n):
            tau_ext_meas[i] = tau_f[i]
            tau_meas[i] = tau_act[i] + tau_grav[i]
    if take_joints:
        for i in range(n):
            q_meas[i] = q[i] + noise[i] * scale[i]
            qd_meas[i] = qd[i] + noise[n + i] * scale[n + i]


@njit(cache=True)
def _chol_factor(A: np.ndarray, mindiag: float) -> None:
    """In-place Cholesky L L^T = A (lower triangle) with pivots clamped at ``mindiag``, as mju_cholFactor."""
    n = A.shape[0]
    for j in range(n):
        t = A[j, j]
        for k in range(j):
            t -= A[j, k] * A[j, k]
        if t < mindiag:
            t = mindiag
        d = math.sqrt(t)
        A[j, j] = d
        inv = 1.0 / d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s * inv


@njit(cache=True)
def wrench_from_torques(jacp: np.ndarray, jacr: np.ndarray, a0: int, tau: np.ndarray, held: bool,
                        w_plug: np.ndarray, com: np.ndarray, ee: np.ndarray, R: np.ndarray, J: np.ndarray,
                        L: np.ndarray, w: np.ndarray, out: np.ndarray) -> None:
    """The estimated wrench: w = (J J^T)^-1 J tau with J the arm's (6, 7) Jacobian (columns a0.. of the site
    Jacobians ``jacp``, ``jacr``, world axes), Cholesky pivots clamped at 1e-8; minus the held plug's weight
    ``w_plug`` (m g [N]) acting at its centre of mass ``com`` about the ee origin ``ee`` if ``held``; ``w`` gets the
    world-axes wrench, ``out`` the same in the axes of ``R`` (R_world_frame): (R^T f, R^T t)."""
    n = J.shape[1]
    for i in range(3):
        for k in range(n):
            J[i, k] = jacp[i, a0 + k]
            J[3 + i, k] = jacr[i, a0 + k]
    for i in range(6):
        for j in range(i + 1):
            s = 0.0
            for k in range(n):
                s += J[i, k] * J[j, k]
            L[i, j] = s
            L[j, i] = s
    _chol_factor(L, 1e-8)
    b = np.empty(6)
    for i in range(6):
        s = 0.0
        for k in range(n):
            s += J[i, k] * tau[k]
        b[i] = s
    # forward then back substitution with the lower triangle
    for i in range(6):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * w[k]
        w[i] = s / L[i, i]
    for i in range(5, -1, -1):
        s = w[i]
        for k in range(i + 1, 6):
            s -= L[k, i] * w[k]
        w[i] = s / L[i, i]
    if held:
        gx, gy, gz = w_plug[0], w_plug[1], w_plug[2]
        ax, ay, az = com[0] - ee[0], com[1] - ee[1], com[2] - ee[2]
        w[0] -= gx
        w[1] -= gy
        w[2] -= gz
        w[3] -= ay * gz - az * gy
        w[4] -= az * gx - ax * gz
        w[5] -= ax * gy - ay * gx
    for c in range(3):
        f = 0.0
        t = 0.0
        for r in range(3):
            f += w[r] * R[r, c]
            t += w[3 + r] * R[r, c]
        out[c] = f
        out[3 + c] = t
