"""The end-effector pose error shared by every controller: [p_d - p; orientation_error(R, R_d)] (world axes)."""

from __future__ import annotations

import numpy as np

from wbc.control import kernels
from wbc.errors import TargetError
from wbc.geometry.rotations import orientation_error


def check_target(target: np.ndarray) -> np.ndarray:
    """A (4, 4) finite homogeneous target pose [R p; 0 0 0 1], or :class:`TargetError`: R orthonormal with det +1
    (to 1e-6) and the bottom row 0 0 0 1 (to 1e-9)."""
    try:
        T = np.asarray(target, dtype=float)
    except (TypeError, ValueError):
        raise TargetError(f"target must be a (4, 4) homogeneous pose T_world_ee of numbers; got {target!r}") from None
    if T.shape != (4, 4):
        raise TargetError(f"target must be a (4, 4) homogeneous pose T_world_ee; got shape {T.shape}")
    problem = kernels.pose_problem(T)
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
    if not kernels.all_finite(t):
        raise TargetError("twist is not finite (NaN or inf)")
    out[:] = t
    return out


def pose_error(T: np.ndarray, T_d: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """(6,) error [p_d - p; e_o] in world axes [m; sin(angle) about the world axis]; zero when T == T_d."""
    e = np.empty(6) if out is None else out
    e[:3] = T_d[:3, 3] - T[:3, 3]
    e[3:] = orientation_error(T[:3, :3], T_d[:3, :3])
    return e
