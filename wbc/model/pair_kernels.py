"""Compiled kernels of the per-tick pair distances (wbc.model.collision_geometry.PairDistances): the bounding-sphere
broad phase over every pair at once, and the distance rates of the pairs the narrow phase (coal) found, written over
the joint rates and over the control inputs in one pass each."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def changed_into(q: np.ndarray, last: np.ndarray) -> bool:
    """Whether q differs from ``last`` (same length) in any entry; if so ``last`` takes q's values."""
    for i in range(q.shape[0]):
        if q[i] != last[i]:
            last[:] = q
            return True
    return False


@njit(cache=True)
def place_centres(centre: np.ndarray, moving: np.ndarray, moving_t: np.ndarray) -> None:
    """centre[moving[i]] = moving_t[i]: the moving shapes' bounding centres of this tick into the centre table."""
    for i in range(moving.shape[0]):
        k = moving[i]
        centre[k, 0] = moving_t[i, 0]
        centre[k, 1] = moving_t[i, 1]
        centre[k, 2] = moving_t[i, 2]


@njit(cache=True)
def broad_phase(centre: np.ndarray, first: np.ndarray, second: np.ndarray, reach2: np.ndarray,
                out: np.ndarray) -> int:
    """The candidates of the narrow phase: the index k of every pair with |c_first - c_second|^2 < reach2[k] into
    ``out``, in order; returns their count. reach2 = (within + r_1 + r_2)^2, or -1 where within + r_1 + r_2 < 0
    (never a candidate)."""
    n = 0
    for k in range(first.shape[0]):
        a, b = first[k], second[k]
        dx = centre[a, 0] - centre[b, 0]
        dy = centre[a, 1] - centre[b, 1]
        dz = centre[a, 2] - centre[b, 2]
        if dx * dx + dy * dy + dz * dz < reach2[k]:
            out[n] = k
            n += 1
    return n


@njit(cache=True)
def witness_rows(m: int, index: np.ndarray, d: np.ndarray, pn: np.ndarray, J: np.ndarray, mask: np.ndarray,
                 p1: np.ndarray, normal: np.ndarray, p2: np.ndarray, rows: np.ndarray) -> None:
    """For the first m pairs found (index, d, and pn: coal's witness point p1 and normal n of pair i in rows 2i and
    2i + 1): p1, normal, p2 = p1 + d n, and rows[i] = mask[index[i]] * (n . v_o + (p x n) . w) over the joint rates
    (J Pinocchio's (6, nv) world joint Jacobian, columns (v_o, w); p the midpoint of the witness points, on the line
    p1 + t n, so p x n is the same for both points)."""
    nv = J.shape[1]
    for i in range(m):
        nx, ny, nz = pn[2 * i + 1, 0], pn[2 * i + 1, 1], pn[2 * i + 1, 2]
        di = d[i]
        for a in range(3):
            p1[i, a] = pn[2 * i, a]
            normal[i, a] = pn[2 * i + 1, a]
            p2[i, a] = pn[2 * i, a] + di * pn[2 * i + 1, a]
        px = 0.5 * (p1[i, 0] + p2[i, 0])
        py = 0.5 * (p1[i, 1] + p2[i, 1])
        pz = 0.5 * (p1[i, 2] + p2[i, 2])
        cx = py * nz - pz * ny
        cy = pz * nx - px * nz
        cz = px * ny - py * nx
        k = index[i]
        for j in range(nv):
            g = nx * J[0, j] + ny * J[1, j] + nz * J[2, j] + cx * J[3, j] + cy * J[4, j] + cz * J[5, j]
            rows[i, j] = mask[k, j] * g


@njit(cache=True)
def damper_rows(m: int, rows: np.ndarray, B: np.ndarray, d: np.ndarray, d_safe: float, slope: float, G: np.ndarray,
                h: np.ndarray) -> None:
    """The velocity damper's rows over the inputs v: G[i] = -rows[i] B and h[i] = slope (d[i] - d_safe), for
    -(g B) v <= slope (d - d_safe), slope = gain / (d_influence - d_safe)."""
    nq, nv = B.shape
    for i in range(m):
        for j in range(nv):
            s = 0.0
            for r in range(nq):
                s += rows[i, r] * B[r, j]
            G[i, j] = -s
        h[i] = slope * (d[i] - d_safe)

