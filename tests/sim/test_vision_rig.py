"""The vision test rig (wbc.sim.vision_rig): the mobile WAM's stereo pair before the scene's tags, posed exactly."""

from __future__ import annotations

import math

import cv2
import mujoco
import numpy as np
import pytest
from wbc.sim import MOBILE_WAM_XML, VisionRig, build_scene
from wbc.sim.cameras import DEFAULT_DEGRADATION, stereo_camera_model
from wbc.sim.tags import BOARD_TAG, WRIST_TAG

import wbc

NO_GL = "no OpenGL backend works"


def _detector(win: int) -> cv2.aruco.ArucoDetector:
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.cornerRefinementWinSize = win
    return cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11), params)


def _capture(rig: VisionRig) -> tuple[np.ndarray, np.ndarray]:
    try:
        return rig.capture()
    except wbc.ConfigError as e:
        if NO_GL not in str(e):
            raise
        rig.close()
        pytest.skip(f"optional hardware: no OpenGL for offscreen rendering ({e})")


@pytest.fixture(scope="module")
def rig():
    r = VisionRig(seed=0, degradation=None, wrist_tag=True)
    yield r
    r.close()


def test_rig_cameras_are_the_mobile_wams(rig):
    wam = stereo_camera_model(mujoco.MjModel.from_xml_path(str(MOBILE_WAM_XML)))
    assert rig.camera_model == wam
    own = stereo_camera_model(rig.model)                  # what the rig's compiled cameras are
    assert (own.width, own.height, own.fovy_deg, own.fx, own.cx, own.cy) == (
        wam.width, wam.height, wam.fovy_deg, wam.fx, wam.cx, wam.cy)
    np.testing.assert_allclose(own.T_left_right, wam.T_left_right, atol=1e-12)
    for distance, angle in ((1.5, 0.0), (0.7, 35.0)):
        rig.place(distance, angle)
        T = np.linalg.inv(rig.T_world_camera("left")) @ rig.T_world_camera("right")
        np.testing.assert_allclose(T, wam.T_left_right, atol=1e-9)
        mid = 0.5 * (rig.T_world_camera("left")[:3, 3] + rig.T_world_camera("right")[:3, 3])
        np.testing.assert_allclose(rig.T_world_pair()[:3, 3], mid, atol=1e-12)
    # the board (and so its lighting) is where the plant's default board is
    sc = build_scene()
    d = mujoco.MjData(sc.model)
    mujoco.mj_forward(sc.model, d)
    np.testing.assert_allclose(rig.T_world_tag("board")[:3, 3], d.site(BOARD_TAG.name).xpos, atol=1e-12)
    np.testing.assert_allclose(rig.T_world_tag("board")[:3, :3], d.site(BOARD_TAG.name).xmat.reshape(3, 3),
                               atol=1e-12)


@pytest.mark.parametrize("distance, angle, offset", [(1.5, 0.0, (0.0, 0.0)), (0.5, 40.0, (0.05, -0.03)),
                                                     (2.5, -70.0, (0.0, 0.1))])
def test_place_puts_the_board_tag_where_asked(rig, distance, angle, offset):
    rig.place(distance, angle, offset)
    T_pt = np.linalg.inv(rig.T_world_pair()) @ rig.T_world_tag("board")
    np.testing.assert_allclose(T_pt[:3, 3], [offset[0], -offset[1], distance], atol=1e-9)
    R = T_pt[:3, :3]
    np.testing.assert_allclose(R[:, 1], [0.0, -1.0, 0.0], atol=1e-9)          # upright: turned about its vertical
    # the face normal (tag z) is turned by `angle` from straight at the pair, towards the pair's right for angle > 0
    assert math.degrees(math.atan2(R[0, 2], -R[2, 2])) == pytest.approx(angle, abs=1e-9)
    # in the left camera: the same, 6 cm to the left camera's right
    T_lt = rig.T_left_tag("board")
    np.testing.assert_allclose(T_lt[:3, 3], T_pt[:3, 3] + [0.06, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(T_lt[:3, :3], R, atol=1e-9)
    if offset == (0.0, 0.0):     # aimed at the tag's centre: it projects onto the optical axis (plus the half baseline)
        cm = rig.camera_model
        c = cm.K @ T_lt[:3, 3]
        np.testing.assert_allclose(c[:2] / c[2], [cm.cx + cm.fx * 0.06 / distance, cm.cy], atol=1e-9)


def test_wrist_tag_keeps_its_place_in_the_view(rig):
    rig.place_wrist_tag(0.6, 20.0, (0.2, -0.15))
    before = np.linalg.inv(rig.T_world_pair()) @ rig.T_world_tag("wrist")
    rig.place(2.0, -30.0)
    after = np.linalg.inv(rig.T_world_pair()) @ rig.T_world_tag("wrist")
    np.testing.assert_allclose(after, before, atol=1e-9)
    np.testing.assert_allclose(after[:3, 3], [0.2, 0.15, 0.6], atol=1e-9)
    assert rig.tag_spec("wrist") is WRIST_TAG and rig.tag_spec("board_tag") is BOARD_TAG


def test_bad_placements_and_names_raise(rig):
    for args in ((0.0,), (-1.0,), (np.nan,), (np.inf,), (1.0, 81.0), (1.0, -90.0), (1.0, np.nan), (1.0, "left"),
                 (1.0, 0.0, (0.1, 0.2, 0.3)), (1.0, 0.0, (np.nan, 0.0)), (1.0, 0.0, 0.1)):
        with pytest.raises(wbc.ConfigError):
            rig.place(*args)
    with pytest.raises(wbc.ConfigError, match="valid tags: board, wrist"):
        rig.T_left_tag("hole")
    with pytest.raises(wbc.ConfigError, match="valid cameras"):
        rig.T_world_camera("middle")
    plain = VisionRig(seed=0)
    with pytest.raises(wbc.ConfigError, match="wrist_tag=True"):
        plain.T_left_tag("wrist")
    with pytest.raises(wbc.ConfigError, match="wrist_tag=True"):
        plain.place_wrist_tag(0.5)
    with pytest.raises(wbc.ConfigError):
        VisionRig(degradation=(0.4, -1.0, 5.0))


@pytest.mark.parametrize("distance, angle, win", [(0.5, 0.0, 5), (1.5, 0.0, 3), (1.5, 40.0, 3)])
def test_clean_renders_decode_at_the_projected_true_corners(rig, distance, angle, win):
    rig.place_wrist_tag(0.6, 20.0, (0.2, -0.15))
    rig.place(distance, angle)
    left, right = _capture(rig)
    assert left.shape == (768, 1024, 3) and left.dtype == np.uint8 and not np.array_equal(left, right)
    det = _detector(win)
    # at 0.5 m the board stands in front of the wrist tag (0.6 m away): only the board tag is seen
    expected = {BOARD_TAG.tag_id: "board"} if distance < 0.6 else {BOARD_TAG.tag_id: "board", WRIST_TAG.tag_id: "wrist"}
    for cam, img in (("left", left), ("right", right)):
        corners, ids, _ = det.detectMarkers(cv2.cvtColor(img, cv2.COLOR_RGB2GRAY))
        assert ids is not None and sorted(ids.ravel().tolist()) == sorted(expected), (cam, ids)
        for k, tag_id in enumerate(ids.ravel().tolist()):
            err = np.abs(corners[k][0] - rig.projected_corners(expected[tag_id], cam)).max()
            assert err < 1.0, (cam, expected[tag_id], err)


@pytest.mark.slow
def test_degraded_captures_are_seeded_and_still_decode():
    captures = []
    for seed in (3, 3, 4):
        with VisionRig(seed=seed) as r:
            r.place(1.5, 20.0)
            captures.append((_capture(r), _capture(r)))
    (a1, a2), (b1, _), (c1, _) = captures
    for i in (0, 1):
        np.testing.assert_array_equal(a1[i], b1[i])               # same seed, same images
    assert not np.array_equal(a1[0], a2[0])                      # each capture draws new noise
    assert not np.array_equal(a1[0], c1[0])                      # another seed, other noise
    with VisionRig(seed=3, degradation=None) as r:
        r.place(1.5, 20.0)
        clean = _capture(r)[0]
    # the default contrast factor about mid-grey (blur and noise keep the mean)
    assert a1[0].mean() - 127.5 == pytest.approx(DEFAULT_DEGRADATION[0] * (clean.mean() - 127.5), abs=0.5)
    assert abs(clean.mean() - 127.5) > 10.0
    corners, ids, _ = _detector(3).detectMarkers(cv2.cvtColor(a1[0], cv2.COLOR_RGB2GRAY))
    assert ids is not None and ids.ravel().tolist() == [BOARD_TAG.tag_id]
