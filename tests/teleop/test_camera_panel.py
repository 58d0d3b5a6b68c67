"""wbc.teleop.camera_panel: tag quadrilaterals drawn on a copy of an image, and the stereo panel's detection, drawing
and downsizing on a render of the scene with the board tag in view."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from wbc.sim import BOARD_TAG, WRIST_TAG, Plant, arm_posture

import wbc
from wbc.teleop.camera_panel import StereoPanel, annotate, tag_colour
from wbc.trials.insertion_trial import default_scene
from wbc.trials.strategy_trial import start_base_pose

H, W = 480, 640
QUAD = np.array([[280.0, 200.0], [360.0, 200.0], [360.0, 280.0], [280.0, 280.0]])    # TL, TR, BR, BL
MARGIN = 80       # [px] around the quad that its drawing and label may reach


def _background() -> np.ndarray:
    rng = np.random.default_rng(1)
    return rng.integers(60, 120, size=(H, W, 3), dtype=np.uint8)


def _edge_points(c: np.ndarray, n: int = 9) -> np.ndarray:
    """Points along the quad's four edges (corners excluded), (4 n, 2) [px]."""
    s = np.linspace(0.1, 0.9, n)[:, None]
    return np.concatenate([c[k] + s * (c[(k + 1) % 4] - c[k]) for k in range(4)])


def test_annotate_draws_the_quad_and_nothing_else():
    img = _background()
    before = img.copy()
    out = annotate(img, {5: QUAD})
    assert np.array_equal(img, before)                             # input untouched
    assert out.shape == img.shape and out.dtype == np.uint8 and out is not img
    colour = np.array(tag_colour(5))
    for x, y in np.round(_edge_points(QUAD)).astype(int):
        assert np.abs(out[y, x].astype(int) - colour).max() <= 40, (x, y, out[y, x])
    # corner 0 marked, the quad's inside and everything beyond the margin unchanged
    x0, y0 = QUAD[0].astype(int)
    assert np.abs(out[y0, x0].astype(int) - colour).max() <= 40
    assert np.array_equal(out[215:265, 295:345], img[215:265, 295:345])
    far = np.ones((H, W), dtype=bool)
    far[200 - MARGIN:280 + MARGIN, 280 - MARGIN:360 + MARGIN] = False
    assert np.array_equal(out[far], img[far])
    # the label: the default one is written, a given one replaces it
    assert not np.array_equal(annotate(img, {5: QUAD}, labels={5: "board"}), out)
    assert np.array_equal(annotate(img, {5: QUAD}, labels={6: "other"}), out)


def test_annotate_colours_tags_apart_and_handles_no_tags_and_bad_corners():
    img = _background()
    other = QUAD * 0.5 + 10.0
    out = annotate(img, {0: QUAD, 1: other})
    assert tag_colour(0) != tag_colour(1)
    for tag_id, quad in ((0, QUAD), (1, other)):
        x, y = np.round(_edge_points(quad)[4]).astype(int)
        assert np.abs(out[y, x].astype(int) - tag_colour(tag_id)).max() <= 40
    none = annotate(img, {})
    assert np.array_equal(none, img) and none is not img
    assert np.array_equal(annotate(img, {3: np.full((4, 2), np.nan)}), img)     # non-finite corners: skipped
    grey = annotate(img[..., 0].copy(), {5: QUAD})
    assert grey.shape == (H, W, 3)
    with pytest.raises(wbc.ConfigError, match=r"\(4, 2\)"):
        annotate(img, {5: QUAD[:3]})
    with pytest.raises(wbc.ConfigError, match="width"):
        StereoPanel([0], width=0)


@pytest.fixture(scope="module")
def stereo_pair() -> tuple[np.ndarray, np.ndarray]:
    """The plant's (degraded) stereo images at the start: straight ahead of the board, head at tilt 0."""
    scene = default_scene()
    plant = Plant.from_scene(scene, seed=0, base_pose=start_base_pose(scene, (2.0, 0.0, 0.0)),
                             arm_q=arm_posture("stow"))
    try:
        return plant.camera_images()
    finally:
        plant.close()


@pytest.mark.parametrize("width", [512, 300])
def test_stereo_panel_finds_the_board_tag_and_downsizes(stereo_pair, width):
    left, right = stereo_pair
    kept = left.copy(), right.copy()
    panel = StereoPanel([BOARD_TAG.tag_id, WRIST_TAG.tag_id], labels={BOARD_TAG.tag_id: "board"}, width=width)
    small_left, small_right, (ids_left, ids_right) = panel.process(left, right)
    assert np.array_equal(left, kept[0]) and np.array_equal(right, kept[1])
    assert BOARD_TAG.tag_id in ids_left and BOARD_TAG.tag_id in ids_right
    assert set(ids_left) == set(panel.last_corners[0]) and set(ids_right) == set(panel.last_corners[1])
    height = round(left.shape[0] * width / left.shape[1])
    assert small_left.shape == small_right.shape == (height, width, 3) and small_left.dtype == np.uint8
    # the quad is drawn where the tag is, at the panel's scale
    scale = width / left.shape[1]
    for image, small, corners in ((left, small_left, panel.last_corners[0]), (right, small_right,
                                                                            panel.last_corners[1])):
        plain = cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA).astype(int)
        changed = np.abs(small.astype(int) - plain).max(axis=-1) > 30
        for x, y in np.round(_edge_points(corners[BOARD_TAG.tag_id]) * scale).astype(int):
            assert changed[y - 1:y + 2, x - 1:x + 2].any(), (x, y)
        assert changed.mean() < 0.02
