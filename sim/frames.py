"""World poses and rotations of MuJoCo frames read from an ``MjData`` whose kinematics are current, and MuJoCo's own
quaternion conversions.

A pose is the (4, 4) homogeneous T_world_frame = [[R, p], [0, 1]] with R the frame's ``xmat`` (row-major 3x3) and p
its ``xpos`` [m]. Named frames for wrenches: "world" (R = I), "base" (the ``base_center`` site) or any site by name.

:func:`mj_quat_from_matrix` and :func:`mj_matrix_from_quat` are ``mju_mat2Quat`` and ``mju_quat2Mat``: what the sim
writes back into a model (spec quaternions, mocap poses) or reads out of one stays bit for bit MuJoCo's. They are not
:func:`wbc.geometry.rotations.quat_from_matrix` / ``matrix_from_quat``: MuJoCo's quaternion may have w < 0 (the
same rotation), and its arithmetic differs in the last bits (MuJoCo does not normalise the quaternion first).
"""

from __future__ import annotations

import mujoco
import numpy as np

from wbc.errors import ConfigError


def mj_quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """(4,) unit quaternion (w, x, y, z) of a rotation matrix by MuJoCo's ``mju_mat2Quat``."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q


def mj_matrix_from_quat(quat: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix of a unit quaternion (w, x, y, z) by MuJoCo's ``mju_quat2Mat``."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
    return R.reshape(3, 3)


def pose(xpos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
    """(4, 4) T_world_frame from a frame's position ``xpos`` (3,) [m] and rotation ``xmat`` (9,) or (3, 3)."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(xmat).reshape(3, 3)
    T[:3, 3] = xpos
    return T


def site_id(model: mujoco.MjModel, name: str) -> int:
    """Id of site ``name``, or :class:`wbc.ConfigError`."""
    try:
        return int(model.site(name).id)
    except KeyError:
        raise ConfigError(f"unknown site {name!r}") from None


def site_pose(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    """(4, 4) world pose of site ``name`` (e.g. 'board_tag', 'wrist_tag', 'hole_target', 'ft')."""
    sid = site_id(model, name)
    return pose(data.site_xpos[sid], data.site_xmat[sid])


def frame_rotation(model: mujoco.MjModel, data: mujoco.MjData, frame: str, base_site: int) -> np.ndarray:
    """R_world_frame (3, 3) of a named frame: 'world' (identity), 'base' (site ``base_site``) or any site; an
    unknown name raises :class:`wbc.ConfigError` listing the valid ones."""
    if frame == "world":
        return np.eye(3)
    if frame == "base":
        return data.site_xmat[base_site].reshape(3, 3)
    try:
        sid = model.site(frame).id
    except KeyError:
        names = ["world", "base"] + [model.site(i).name for i in range(model.nsite)]
        raise ConfigError(f"unknown frame {frame!r}; valid frames: {', '.join(names)}") from None
    return data.site_xmat[sid].reshape(3, 3)


def wrench_in(w_world: np.ndarray, R_world_frame: np.ndarray) -> np.ndarray:
    """(6,) wrench (f, t) given in world axes re-expressed in a frame's axes: (R^T f, R^T t)."""
    return (w_world.reshape(2, 3) @ R_world_frame).ravel()
