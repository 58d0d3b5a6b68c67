"""The compiled kernels of the projection mode (:class:`wbc.sim.tag_projection.TagProjector`): the rigid-pose check,
the tags' corners through the stereo pair with their visibility, and the detection draws with the corners' noise."""

from __future__ import annotations

import numpy as np
from numba import njit

#: nearest depth [m] a corner may have to count as in front of a camera
MIN_DEPTH_M = 1e-6
#: tolerance on ``R^T R - I`` and on the bottom row for a pose to count as rigid
RIGID_TOL = 1e-6
# columns of a tag's packed table (one row per size node): p, sigma, sigma_centre, then the bias (corner-major,
# alpha then beta)
_P, _SIG, _SIGC, _BIAS = 0, 1, 2, 3


@njit(cache=True)
def all_rigid(T: np.ndarray) -> bool:
    """Whether every (4, 4) of the stack ``T`` (n, 4, 4) is finite and rigid (tolerance :data:`RIGID_TOL`): R^T R = I,
    det R > 0, bottom row 0 0 0 1."""
    for k in range(T.shape[0]):
        for i in range(4):
            for j in range(4):
                if not np.isfinite(T[k, i, j]):
                    return False
            if abs(T[k, 3, i] - (1.0 if i == 3 else 0.0)) > RIGID_TOL:
                return False
        for i in range(3):
            for j in range(3):
                dot = T[k, 0, i] * T[k, 0, j] + T[k, 1, i] * T[k, 1, j] + T[k, 2, i] * T[k, 2, j]
                if abs(dot - (1.0 if i == j else 0.0)) > RIGID_TOL:
                    return False
        R = T[k]
        det = (R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1]) - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
               + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0]))
        if det <= 0.0:
            return False
    return True


@njit(cache=True)
def project_kernel(T, P, T_rl, fc, margin, far):
    """(n, 2, 4, 2) pixels of the tags' corners P (n, 4, 3) [m, tag frame] posed at T (n, 4, 4) [left camera frame]
    in the left and right (T_rl (4, 4): left camera in the right's frame) cameras, fc = [[fx, fy], [cx, cy]], and
    (n, 2) whether each camera can see each tag: every corner in front (depth > MIN_DEPTH_M), the face towards the
    camera (tag z . tag position < 0), every corner within [margin, far] [px]. A corner at or behind a camera is
    divided by depth 1."""
    n = T.shape[0]
    uv = np.empty((n, 2, 4, 2))
    visible = np.zeros((n, 2), dtype=np.bool_)
    Tc = np.empty((4, 4))
    for k in range(n):
        for c in range(2):
            if c == 0:
                Tc[:, :] = T[k]
            else:
                for i in range(4):
                    for j in range(4):
                        Tc[i, j] = (T_rl[i, 0] * T[k, 0, j] + T_rl[i, 1] * T[k, 1, j] + T_rl[i, 2] * T[k, 2, j]
                                    + T_rl[i, 3] * T[k, 3, j])
            ok = Tc[0, 2] * Tc[0, 3] + Tc[1, 2] * Tc[1, 3] + Tc[2, 2] * Tc[2, 3] < 0.0     # facing
            for q in range(4):
                x = Tc[0, 0] * P[k, q, 0] + Tc[0, 1] * P[k, q, 1] + Tc[0, 2] * P[k, q, 2] + Tc[0, 3]
                y = Tc[1, 0] * P[k, q, 0] + Tc[1, 1] * P[k, q, 1] + Tc[1, 2] * P[k, q, 2] + Tc[1, 3]
                z = Tc[2, 0] * P[k, q, 0] + Tc[2, 1] * P[k, q, 1] + Tc[2, 2] * P[k, q, 2] + Tc[2, 3]
                front = z > MIN_DEPTH_M
                inv = 1.0 / z if front else 1.0
                u = x * inv * fc[0, 0] + fc[1, 0]
                v = y * inv * fc[0, 1] + fc[1, 1]
                uv[k, c, q, 0] = u
                uv[k, c, q, 1] = v
                ok = ok and front and margin <= u <= far[0] and margin <= v <= far[1]
            visible[k, c] = ok
    return uv, visible


@njit(cache=True)
def interval(nodes, x):
    """(i, f) of the piecewise-linear interpolation over ``nodes`` at ``x``, clamped (as :func:`_weights`)."""
    m = nodes.size
    if m == 1:
        return 0, 0.0
    xc = min(max(x, nodes[0]), nodes[m - 1])
    i = np.searchsorted(nodes, xc, side="right") - 1
    if i > m - 2:
        i = m - 2
    lo = nodes[i]
    return i, (xc - lo) / (nodes[i + 1] - lo)


@njit(cache=True)
def draw_kernel(uv, visible, table_index, stack, nodes, aspect_nodes, aspect_seg, u, z):
    """The detection draws and the noise of the module docstring for tags with true corners ``uv`` (n, 2, 4, 2) [px]
    and ``visible`` (n, 2): -> (corners (n, 2, 4, 2) [px], seen (n, 2)); a tag's tables are ``stack[table_index[k]]``
    (segments, :func:`_segments`), its draws ``u[k]`` (2,) uniform and ``z[k]`` (2, 2, 5) normal (camera, axis,
    shift + 4 corners)."""
    n = uv.shape[0]
    ncol = stack.shape[2] // 2
    corners = uv.copy()
    seen = np.zeros((n, 2), dtype=np.bool_)
    ax = np.empty((2, 2))
    w = np.empty(3)
    rows = np.empty((3, ncol))
    g = np.empty((3, 3))
    coef = np.empty((2, 4))
    for k in range(n):
        seg = stack[table_index[k]]
        for c in range(2):
            if not visible[k, c]:
                continue
            q = uv[k, c]
            # axes a = top + bottom, b = left + right (unit), widths w_a, w_b (mean lengths of those edge pairs)
            for e in range(2):
                if e == 0:
                    p1x, p1y, p2x, p2y = q[1, 0] - q[0, 0], q[1, 1] - q[0, 1], q[2, 0] - q[3, 0], q[2, 1] - q[3, 1]
                else:
                    p1x, p1y, p2x, p2y = q[3, 0] - q[0, 0], q[3, 1] - q[0, 1], q[2, 0] - q[1, 0], q[2, 1] - q[1, 1]
                sx, sy = p1x + p2x, p1y + p2y
                ls = np.sqrt(sx * sx + sy * sy)
                ax[e, 0], ax[e, 1] = sx / ls, sy / ls
                w[e] = 0.5 * (np.sqrt(p1x * p1x + p1y * p1y) + np.sqrt(p2x * p2x + p2y * p2y))
            w_n, w_w = min(w[0], w[1]), max(w[0], w[1])
            w[2] = w_n
            # size tables at (w_a, w_b, w_n); aspect tables at (w_b / w_a, w_a / w_b, w_w / w_n)
            for j in range(3):
                i, f = interval(nodes, w[j])
                for col in range(ncol):
                    rows[j, col] = seg[i, col] + seg[i, ncol + col] * f
                r = w[1] / w[0] if j == 0 else (w[0] / w[1] if j == 1 else w_w / w_n)
                gi, gf = interval(aspect_nodes, r)
                for col in range(3):
                    g[j, col] = aspect_seg[gi, col] + aspect_seg[gi, 3 + col] * gf
            if not u[k, c] < rows[2, _P] * g[2, 2]:
                continue
            seen[k, c] = True
            for e in range(2):
                sig = rows[e, _SIG] * g[e, 0]
                sig_c = min(rows[e, _SIGC] * g[e, 1], sig)
                sig_n = np.sqrt((4.0 / 3.0) * (sig * sig - sig_c * sig_c))
                zz = z[k, c, e]
                mean = (zz[1] + zz[2] + zz[3] + zz[4]) / 4.0
                for j in range(4):
                    # alpha_k read at w_a (e = 0), beta_k at w_b (e = 1)
                    coef[e, j] = sig_c * zz[0] + sig_n * (zz[1 + j] - mean) + rows[e, _BIAS + 2 * j + e]
            for j in range(4):
                corners[k, c, j, 0] += coef[0, j] * ax[0, 0] + coef[1, j] * ax[1, 0]
                corners[k, c, j, 1] += coef[0, j] * ax[0, 1] + coef[1, j] * ax[1, 1]
    return corners, seen


__all__ = ["MIN_DEPTH_M", "RIGID_TOL", "all_rigid", "draw_kernel", "interval", "project_kernel"]
