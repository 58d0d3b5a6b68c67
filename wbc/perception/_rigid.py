"""Small helpers on 4x4 rigid transforms shared by the perception modules (validation, inverse, rotation angle)."""

from __future__ import annotations

import numpy as np

from wbc.errors import ConfigError

#: Tolerance on ``R^T R - I`` and on the bottom row for a matrix to count as a rigid transform.
RIGID_TOL = 1e-6


def finite_matrix(value, name: str, shape: tuple[int, int], what: str) -> np.ndarray:
    """``value`` as a finite float64 array of ``shape``, or :class:`ConfigError` naming ``what`` it should be."""
    try:
        M = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a {shape} {what} of numbers; got {value!r}") from None
    if M.shape != shape:
        raise ConfigError(f"{name} must be a {shape} {what}; got shape {M.shape}")
    if not np.all(np.isfinite(M)):
        raise ConfigError(f"{name} must be finite; got {M.tolist()}")
    return M

def checked_rigid(T, name: str) -> np.ndarray:
    """``T`` as a (4, 4) float64 copy, or :class:`ConfigError` unless it is a proper rigid transform.

    Proper rigid: finite, bottom row (0, 0, 0, 1), rotation block R with ``max|R^T R - I| <= 1e-6`` and det(R) > 0.
    """
    M = finite_matrix(T, name, (4, 4), "homogeneous transform")
    if np.max(np.abs(M[3] - (0.0, 0.0, 0.0, 1.0))) > RIGID_TOL:
        raise ConfigError(f"{name} must have the bottom row 0 0 0 1; got {M[3].tolist()}")
    R = M[:3, :3]
    ortho = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if ortho > RIGID_TOL or np.linalg.det(R) <= 0.0:
        raise ConfigError(f"{name} is not a rigid transform: its rotation block must be orthonormal with det +1 "
                          f"(max|R^T R - I| = {ortho:.2e}, det = {np.linalg.det(R):.6f})")
    return M


_EYE4 = np.eye(4)
_EYE4.setflags(write=False)


def inv_rigid(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform: [R^T, -R^T t; 0 0 0 1]."""
    out = _EYE4.copy()
    R = T[:3, :3]
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def rigid(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The (4, 4) transform [R, t; 0 0 0 1]."""
    out = _EYE4.copy()
    out[:3, :3] = R
    out[:3, 3] = t
    return out


def frozen(a, dtype=np.float64) -> np.ndarray:
    """A read-only float64 copy of ``a`` (values at the public surface, never shared buffers)."""
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out
