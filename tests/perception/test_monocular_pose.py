"""The one-camera tag pose (wbc.perception.monocular_pose): exact corners give the true pose back as one of the two
candidates, from either camera; noisy far oblique corners keep it within a few centimetres; bad input is refused."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_perception import BOARD, SIZE, T_LR, K, angle_deg, facing, stereo_corners

from wbc.errors import ConfigError
from wbc.perception import Fiducial, StereoCalibration
from wbc.perception.monocular_pose import MonocularPose, monocular_tag_poses


@pytest.fixture(scope="module")
def cal() -> StereoCalibration:
    return StereoCalibration(K, K, T_LR, SIZE, dist_left=[0.02, -0.01, 0.0, 0.0], dist_right=[-0.01, 0.005, 0.0, 0.0])


@pytest.mark.parametrize("camera", ["left", "right"])
@pytest.mark.parametrize("T_true", [facing(1.5, 0.3, -0.1, 0.6, -0.2), facing(2.3, -0.4, 0.05, -1.0, 0.1),
                                    facing(0.8, 0.1, 0.1, 0.3, 0.4)], ids=["oblique", "far-steep", "near"])
def test_exact_corners_give_the_true_pose_first(cal, camera, T_true):
    left, right = stereo_corners(cal, BOARD, T_true)
    cands = monocular_tag_poses(cal, BOARD, left if camera == "left" else right, camera)
    assert 1 <= len(cands) <= 2
    assert all(isinstance(c, MonocularPose) and c.camera == camera for c in cands)
    assert cands[0].error_px <= cands[-1].error_px
    best = cands[0]
    assert np.allclose(best.T_left_tag, T_true, atol=1e-6)
    assert best.error_px < 1e-6
    assert not best.T_left_tag.flags.writeable


def test_the_other_candidate_is_the_flip_about_the_line_of_sight(cal):
    """A tag turned 0.9 rad about its vertical: the second candidate is turned about the other way (nearly twice
    the angle off), at nearly the same place, and reprojects worse."""
    T_true = facing(2.2, 0.2, 0.0, 0.9, 0.0)
    left, _ = stereo_corners(cal, BOARD, T_true)
    best, other = monocular_tag_poses(cal, BOARD, left, "left")
    assert other.error_px > best.error_px
    assert angle_deg(other.T_left_tag[:3, :3], T_true[:3, :3]) > 60.0
    assert np.linalg.norm(other.T_left_tag[:3, 3] - T_true[:3, 3]) < 0.05


@settings(max_examples=30, deadline=None)
@given(d=st.floats(1.8, 2.7), yaw=st.floats(0.6, 1.05), seed=st.integers(0, 2**31 - 1))
def test_noisy_far_oblique_corners_keep_position_within_centimetres(d, yaw, seed):
    """Corners with 0.3 px noise (the projection mode's at these sizes is 0.1-0.4 px) of a board tag 1.8-2.7 m away
    and 34-60 deg off its normal: one candidate lies within 6 cm and 8 deg of the truth (depth from the tag's size
    carries most of the error)."""
    cal = StereoCalibration(K, K, T_LR, SIZE)
    T_true = facing(d, 0.3, 0.0, yaw, 0.0)
    left, _ = stereo_corners(cal, BOARD, T_true)
    noisy = left + np.random.default_rng(seed).normal(0.0, 0.3, left.shape)
    cands = monocular_tag_poses(cal, BOARD, noisy, "left")
    assert cands
    errs = [(np.linalg.norm(c.T_left_tag[:3, 3] - T_true[:3, 3]), angle_deg(c.T_left_tag[:3, :3], T_true[:3, :3]))
            for c in cands]
    assert min(e[0] for e in errs) < 0.06
    assert min(e[1] for e in errs) < 8.0
    assert all(math.isfinite(c.error_px) for c in cands)


def test_bad_input_is_refused_with_the_valid_choices(cal):
    left, _ = stereo_corners(cal, BOARD, facing(1.5))
    with pytest.raises(ConfigError, match="left, right"):
        monocular_tag_poses(cal, BOARD, left, "middle")
    with pytest.raises(ConfigError, match=r"\(4, 2\)"):
        monocular_tag_poses(cal, BOARD, left[:3], "left")
    bad = left.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ConfigError, match="finite"):
        monocular_tag_poses(cal, BOARD, bad, "left")
    with pytest.raises(ConfigError, match="Fiducial"):
        monocular_tag_poses(cal, "board", left, "left")
    with pytest.raises(ConfigError, match="StereoCalibration"):
        monocular_tag_poses(K, BOARD, left, "left")
    assert isinstance(Fiducial("x", 3, 0.1), Fiducial)
