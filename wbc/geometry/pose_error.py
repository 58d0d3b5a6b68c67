"""The end-effector pose error shared by every controller, e = [p_d - p; e_o] in world axes, and the checks of a
target pose and twist.

:func:`pose_error` computes e_o from quaternions (:func:`wbc.geometry.rotations.orientation_error`);
:func:`pose_error_into` is the control tick's compiled form of the same error, from the rotation matrices alone.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from wbc.errors import TargetError
from wbc.geometry.linalg import all_finite
from wbc.geometry.rotations import orientation_error


@njit(cache=True)
def pose_error_into(T: np.ndarray, Td: np.ndarray, out: np.ndarray) -> None:
    """out = [p_d - p; vee(skew(R_d R^T))], the control tick's pose error (no quaternions).

    With R_e = R_d R^T (the world-frame rotation taking the current orientation to the desired one), the skew part
    (R_e - R_e^T) / 2 = sin(theta) [a]x, so its vee is sin(theta) a: exactly the world-frame quaternion error of
    :func:`pose_error` (tests/geometry/test_pose_error.py checks they agree)."""
    for i in range(3):
        out[i] = Td[i, 3] - T[i, 3]
    # Re = Rd R^T, only the off-diagonal entries the vee needs
    re21 = Td[2, 0] * T[1, 0] + Td[2, 1] * T[1, 1] + Td[2, 2] * T[1, 2]
    re12 = Td[1, 0] * T[2, 0] + Td[1, 1] * T[2, 1] + Td[1, 2] * T[2, 2]
    re02 = Td[0, 0] * T[2, 0] + Td[0, 1] * T[2, 1] + Td[0, 2] * T[2, 2]
    re20 = Td[2, 0] * T[0, 0] + Td[2, 1] * T[0, 1] + Td[2, 2] * T[0, 2]
    re10 = Td[1, 0] * T[0, 0] + Td[1, 1] * T[0, 1] + Td[1, 2] * T[0, 2]
    re01 = Td[0, 0] * T[1, 0] + Td[0, 1] * T[1, 1] + Td[0, 2] * T[1, 2]
    out[3] = 0.5 * (re21 - re12)
    out[4] = 0.5 * (re02 - re20)
    out[5] = 0.5 * (re10 - re01)


@njit(cache=True)
def pose_problem(T: np.ndarray) -> int:
    """0 if T is a finite (4, 4) pose with an orthonormal, right-handed rotation (to 1e-6) and the bottom row
    0 0 0 1 (to 1e-9); 1 if not finite; 2 if the rotation is not; 3 if the bottom row is not."""
    for i in range(4):
        for j in range(4):
            if not math.isfinite(T[i, j]):
                return 1
    if abs(T[3, 0]) > 1e-9 or abs(T[3, 1]) > 1e-9 or abs(T[3, 2]) > 1e-9 or abs(T[3, 3] - 1.0) > 1e-9:
        return 3
    for i in range(3):
        for j in range(3):
            s = T[0, i] * T[0, j] + T[1, i] * T[1, j] + T[2, i] * T[2, j]
            if abs(s - (1.0 if i == j else 0.0)) > 1e-6:
                return 2
    det = (T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1]) - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
           + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0]))
    return 0 if det > 0.0 else 2


def check_target(target: np.ndarray) -> np.ndarray:
    """A (4, 4) finite homogeneous target pose [R p; 0 0 0 1], or :class:`TargetError`: R orthonormal with det +1
    (to 1e-6) and the bottom row 0 0 0 1 (to 1e-9)."""
    try:
        T = np.asarray(target, dtype=float)
    except (TypeError, ValueError):
        raise TargetError(f"target must be a (4, 4) homogeneous pose T_world_ee of numbers; got {target!r}") from None
    if T.shape != (4, 4):
        raise TargetError(f"target must be a (4, 4) homogeneous pose T_world_ee; got shape {T.shape}")
    problem = pose_problem(T)
    if problem == 1:
        raise TargetError("target pose is not finite (NaN or inf)")
    if problem == 2:
        raise TargetError("target rotation is not orthonormal with det +1")
    if problem == 3:
        raise TargetError(f"target's bottom row must be 0 0 0 1 (a homogeneous pose [R p; 0 0 0 1]); got {T[3]}")
    return T


def check_twist(twist: np.ndarray | None, out: np.ndarray) -> np.ndarray:
    """A feed-forward twist [v; w] (6,) in world axes [m/s; rad/s] written into ``out`` (zeros for None), or
    :class:`TargetError` when malformed or not finite."""
    if twist is None:
        out.fill(0.0)
        return out
    t = np.asarray(twist, dtype=float)
    if t.shape != (6,):
        raise TargetError(f"twist must be a (6,) world twist [v; w]; got shape {t.shape}")
    if not all_finite(t):
        raise TargetError("twist is not finite (NaN or inf)")
    out[:] = t
    return out


def pose_error(T: np.ndarray, T_d: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """(6,) error [p_d - p; e_o] in world axes [m; sin(angle) about the world axis]; zero when T == T_d."""
    e = np.empty(6) if out is None else out
    e[:3] = T_d[:3, 3] - T[:3, 3]
    e[3:] = orientation_error(T[:3, :3], T_d[:3, :3])
    return e
