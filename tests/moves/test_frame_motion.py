"""A move written in a moving frame (MoveExecution's ``frame_motion``, issue 20): on the plant, the tool follows the
frame's motion while the primitive, the trace and the result see the move in that frame; bad set-ups are refused."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import HOME_ARM
from wbc.sim import GroundTruth, Plant

from wbc.errors import ConfigError
from wbc.moves import GoToPose, JointPose, MoveExecution, MoveStatus, make_controller, run_move

V = np.array([0.02, -0.01, 0.005])          # the frame's velocity [m/s] in the move's world


def _frame(plant):
    t0 = plant.time()

    def motion(t: float):
        return V * (t - t0), V.copy()

    return motion


@pytest.fixture(scope="module")
def qp(robot):
    return make_controller(robot, "qp")


def test_a_hold_in_a_moving_frame_carries_the_tool_with_it(robot, scene, qp):
    plant = Plant.from_scene(scene, seed=0, arm_q=HOME_ARM)
    p0 = GroundTruth(plant).ee_pose()[:3, 3].copy()
    hold = GoToPose(np.eye(4), frame="ee", tolerance=0.0005)          # stay where it started, in the frame
    res = run_move(plant, qp, robot, hold, timeout=1.5, frame_motion=_frame(plant))
    moved = GroundTruth(plant).ee_pose()[:3, 3] - p0
    # the base stands, so the world is the plant's: the tool travelled with the frame (to a millimetre) ...
    np.testing.assert_allclose(moved, V * res.duration, atol=1e-3)
    # ... while in the frame it stood still: the result and the trace are the move's own
    assert np.linalg.norm(res.displacement) < 1e-3
    tr = res.trace.arrays()
    assert np.max(np.linalg.norm(tr["position"] - tr["position"][0], axis=1)) < 1.5e-3
    assert res.status is MoveStatus.TIMEOUT or res.completed


def test_without_a_frame_the_same_hold_stays_in_the_world(robot, scene, qp):
    plant = Plant.from_scene(scene, seed=0, arm_q=HOME_ARM)
    p0 = GroundTruth(plant).ee_pose()[:3, 3].copy()
    run_move(plant, qp, robot, GoToPose(np.eye(4), frame="ee"), timeout=0.5)
    assert np.linalg.norm(GroundTruth(plant).ee_pose()[:3, 3] - p0) < 1e-3


def test_frame_motion_must_be_callable_and_a_joint_move_ignores_it(robot, scene, qp):
    plant = Plant.from_scene(scene, seed=0, arm_q=HOME_ARM)
    with pytest.raises(ConfigError, match="frame_motion must be a callable"):
        MoveExecution(plant, qp, robot, GoToPose(np.eye(4), frame="ee"), frame_motion=np.zeros(3))
    run = MoveExecution(plant, qp, robot, JointPose(HOME_ARM), frame_motion=_frame(plant))
    assert run.frame_motion is None                       # joints are not moved by a Cartesian frame
    run.cancel()
