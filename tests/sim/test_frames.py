"""Frame poses and rotations read from MuJoCo (wbc.sim.frames) and the cameras' lines of sight (wbc.sim.sightlines)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from wbc.sim import BOARD_TAG, Plant, tag_corners
from wbc.sim.frames import frame_rotation, mj_matrix_from_quat, mj_quat_from_matrix, pose, site_pose, wrench_in

import wbc
from wbc.geometry.rotations import matrix_from_quat, quat_from_matrix


def test_poses_and_named_frames():
    p = Plant(seed=0, base_pose=(0.3, -0.2, 0.4))
    m, d = p.model, p.data
    T = site_pose(m, d, "ee")
    np.testing.assert_array_equal(T, pose(d.site_xpos[p.index.ee_site], d.site_xmat[p.index.ee_site]))
    np.testing.assert_allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-12)
    assert T[3].tolist() == [0, 0, 0, 1]
    np.testing.assert_array_equal(frame_rotation(m, d, "world", p.index.base_site), np.eye(3))
    R_base = frame_rotation(m, d, "base", p.index.base_site)
    np.testing.assert_allclose(R_base[:2, :2], [[np.cos(0.4), -np.sin(0.4)], [np.sin(0.4), np.cos(0.4)]], atol=1e-12)
    np.testing.assert_array_equal(frame_rotation(m, d, "ee", p.index.base_site), T[:3, :3])
    with pytest.raises(wbc.ConfigError, match="valid frames: world, base, .*ee"):
        frame_rotation(m, d, "nowhere", p.index.base_site)
    with pytest.raises(wbc.ConfigError, match="unknown site"):
        site_pose(m, d, "nowhere")
    w = np.arange(6.0)
    np.testing.assert_allclose(wrench_in(w, R_base), np.concatenate([R_base.T @ w[:3], R_base.T @ w[3:]]))


def test_mujoco_quaternions_are_the_same_rotations_as_the_geometry_layer():
    """MuJoCo's conversions (what the sim writes into a model) and wbc.geometry.rotations' agree up to the
    quaternion's sign and rounding; they are kept apart so that a compiled model stays bit for bit MuJoCo's."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = rng.standard_normal(4)
        q /= np.linalg.norm(q)
        R = mj_matrix_from_quat(q)
        np.testing.assert_allclose(R, matrix_from_quat(q), atol=1e-14)
        a, b = mj_quat_from_matrix(R), quat_from_matrix(R)
        np.testing.assert_allclose(a * np.sign(a[0]), b, atol=1e-12)
    board = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    assert mj_quat_from_matrix(board)[0] < 0.0 < quat_from_matrix(board)[0]     # the same rotation, other sign


def test_a_sightline_is_blocked_by_other_geometry_not_by_the_tag_itself():
    p = Plant(seed=0, pan_tilt=(-0.3, -0.25))
    ix = p.index
    eye = p.data.cam_xpos[p.model.camera("left").id].copy()
    T_tag = site_pose(p.model, p.data, BOARD_TAG.name)
    corners = (T_tag @ np.c_[tag_corners(BOARD_TAG.black_size), np.ones(4)].T)[:3].T
    geom = ix.tag_geoms[BOARD_TAG.tag_id]
    assert not ix.sightlines.hidden(p.data, eye, corners, geom)
    behind = corners - 0.05 * T_tag[:3, 2]                  # 5 cm behind the printed face: the panel is in the way
    assert ix.sightlines.hidden(p.data, eye, behind, geom)
    assert ix.sightlines.groups.tolist() == [1, 1, 0, 0, 0, 0]
    assert ix.sightlines.head_body == int(p.model.cam_bodyid[p.model.camera("left").id])
    assert mujoco.mj_name2id(p.model, mujoco.mjtObj.mjOBJ_GEOM, BOARD_TAG.name) == geom
