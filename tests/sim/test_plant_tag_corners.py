"""The plant's projection-mode tag sensor (Plant.camera_tag_corners): what the robot side gets instead of images
when campaigns run without rendering. Its corners agree with the rendered detector's, it keeps the camera's rate,
stamps and dropped frames, it is seeded, and a tag hidden behind other geometry is not seen."""

import numpy as np
import pytest
import wbc.sim
from wbc.sim import Plant, approach_pose, build_scene, plant_sensors, solve_arm
from wbc.sim.tags import BOARD_TAG, WRIST_TAG

import wbc
from wbc.perception import TagDetector

PAN_TILT = (-0.3, -0.25)        # the head turned to the board from the plant's default parking pose


def _parked(seed=0, **kwargs):
    """The plant as it starts, the head turned to the board: both cameras see the board tag."""
    return Plant(seed=seed, pan_tilt=PAN_TILT, **kwargs)


def _deployed(seed=0, **kwargs):
    """The arm deployed 5 cm from the board: the wrist tag in the left image, the board tag behind the last link."""
    robot = wbc.sim.mobile_wam()
    sc = build_scene()
    q = solve_arm(robot, approach_pose(sc, standoff=0.05))
    return Plant.from_scene(sc, seed=seed, arm_q=q, pan_tilt=PAN_TILT, **kwargs)


@pytest.mark.parametrize("make", [_parked, _deployed], ids=["board tag", "wrist tag, board tag hidden by the arm"])
def test_projected_corners_match_the_rendered_detection(make):
    """The same tags are seen by the same cameras in both modes (with the arm deployed, its last link hides a corner
    of the board tag from both: rendered and projected agree that it is not seen), at corners a few px apart."""
    plant = make()
    try:
        try:
            images = plant.camera_images()
        except wbc.ConfigError as e:
            pytest.skip(f"optional hardware: no OpenGL for offscreen rendering ({e})")
        det = TagDetector([BOARD_TAG.tag_id, WRIST_TAG.tag_id])
        rendered = [det.detect(img) for img in images]
        projected = plant.camera_tag_corners()
        assert any(rendered)
        for cam in (0, 1):
            assert set(rendered[cam]) == set(projected[cam]), (cam, set(rendered[cam]), set(projected[cam]))
            for tag_id in rendered[cam]:
                gap = np.abs(rendered[cam][tag_id] - projected[cam][tag_id]).max()
                assert gap < 3.0, (cam, tag_id, gap)      # both carry ~0.3 px noise and a per-tag bias
    finally:
        plant.close()


def test_rate_stamp_seed_and_dropped_frames():
    a, b, c = _parked(seed=4), _parked(seed=4), _parked(seed=5)
    fa, fb, fc = a.camera_tag_corners(), b.camera_tag_corners(), c.camera_tag_corners()
    tag = BOARD_TAG.tag_id
    assert np.array_equal(fa[0][tag], fb[0][tag])                  # the same seed, the same frame
    assert not np.array_equal(fa[0][tag], fc[0][tag])              # another seed, other noise
    assert a.camera_corners_stamp == 0.0
    a.step()
    assert a.camera_tag_corners() is fa                            # within one frame period (15 Hz): the same frame
    a.run(1.0 / a.config.camera_rate)
    again = a.camera_tag_corners()
    assert again is not fa and a.camera_corners_stamp > 0.0
    a.faults.sensor_drop_prob = 1.0
    a.faults.drop_sensors = ("camera",)
    a.run(1.5 / a.config.camera_rate)
    assert a.camera_tag_corners() is again                         # a dropped frame leaves the last one in place
    assert a.drop_counts["camera"] >= 1


def test_a_hidden_tag_is_not_seen(monkeypatch):
    """Rays from the cameras to the tag's corners: with the board tag's corners moved behind the board (every ray
    then hits the panel first), it disappears from both cameras."""
    plant = _parked()
    seen = plant.camera_tag_corners()
    assert BOARD_TAG.tag_id in seen[0] and BOARD_TAG.tag_id in seen[1]
    true_site = plant_sensors.site_pose

    def behind_the_board(model, data, name):
        T = true_site(model, data, name)
        if name == BOARD_TAG.name:
            T = T.copy()
            T[:3, 3] -= 0.05 * T[:3, 2]          # 5 cm behind the printed face, inside / behind the panel
        return T

    monkeypatch.setattr(plant_sensors, "site_pose", behind_the_board)
    plant.discard_camera_frames()                  # a new frame
    hidden = plant.camera_tag_corners()
    assert BOARD_TAG.tag_id not in hidden[0] and BOARD_TAG.tag_id not in hidden[1]


def test_the_robot_interface_has_no_smart_camera_by_default():
    class Bare(wbc.RobotInterface):
        pass

    for name in list(Bare.__abstractmethods__):
        setattr(Bare, name, lambda self, *a, **k: None)
    Bare.__abstractmethods__ = frozenset()
    with pytest.raises(NotImplementedError, match="camera_images"):
        Bare().camera_tag_corners()
