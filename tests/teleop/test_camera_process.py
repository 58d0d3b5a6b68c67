"""The viewer's camera process: a snapshot of the plant rendered, the tags found and drawn in a child process."""

from __future__ import annotations

import numpy as np
import pytest
from wbc.sim import BOARD_TAG, WRIST_TAG, Plant, SnapshotCameras, arm_posture

from wbc.errors import ConfigError
from wbc.teleop.camera_process import CameraProcess
from wbc.trials.insertion_trial import default_scene
from wbc.trials.strategy_trial import start_base_pose


@pytest.mark.slow
def test_the_child_renders_a_snapshot_and_finds_the_board_tag():
    scene = default_scene()
    plant = Plant.from_scene(scene, seed=0, base_pose=start_base_pose(scene, (1.6, 0.0, 0.0)),
                             arm_q=arm_posture("stow"))
    try:
        cams = SnapshotCameras(plant)
        cams.snapshot()
        ids = (BOARD_TAG.tag_id, WRIST_TAG.tag_id)
        proc = CameraProcess(cams.renderer_spec(), ids, labels={BOARD_TAG.tag_id: "board"}, width=320)
        try:
            with pytest.raises(ConfigError, match="no frame was requested"):
                proc.result()
            state = cams.state()
            proc.request(state)
            with pytest.raises(ConfigError, match="already being made"):
                proc.request(state)
            left, right, seen, stamp, ms = proc.result()
            assert left.shape == (240, 320, 3) and right.shape == (240, 320, 3) and left.dtype == np.uint8
            assert BOARD_TAG.tag_id in seen[0] and BOARD_TAG.tag_id in seen[1], seen
            assert stamp == state["time"] and ms > 0
        finally:
            proc.close()
        with pytest.raises(ConfigError, match="failed: .*spec must be"):
            CameraProcess({"model": None, "names": ("left", "right"), "trimmed": True}, ids, start_timeout=60)
    finally:
        plant.close()
