"""wbc.solve_arm: the arm's inverse kinematics for setting up scenes (damped least squares over the model)."""

import numpy as np
import pytest
from wbc.sim import mobile_wam

import wbc


@pytest.fixture(scope="module")
def robot():
    return mobile_wam()


def test_reaches_poses_of_random_reachable_configurations(robot):
    rng = np.random.default_rng(0)
    base = (0.2, -0.1, 0.3)
    for _ in range(10):
        q = robot.neutral()
        q[robot.base_idx] = base
        q[robot.arm_idx] = wbc.model.arm_ik.ELBOW_UP_SEED + rng.uniform(-0.3, 0.3, 7)
        T = robot.fk(q)
        qa = wbc.solve_arm(robot, T, base)
        q2 = q.copy()
        q2[robot.arm_idx] = qa
        e = wbc.pose_error(robot.fk(q2), T)
        assert np.linalg.norm(e) < 1e-6
        assert np.all(qa >= robot.q_min[robot.arm_idx]) and np.all(qa <= robot.q_max[robot.arm_idx])


def test_an_unreachable_pose_is_a_target_error(robot):
    T = np.eye(4)
    T[:3, 3] = (5.0, 0.0, 1.0)
    with pytest.raises(wbc.TargetError, match="out of reach|no arm configuration"):
        wbc.solve_arm(robot, T)
