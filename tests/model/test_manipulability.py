"""The analytic manipulability gradient against central finite differences; M vanishes at a singularity."""

from __future__ import annotations

import numpy as np
import pytest
import wbc.sim as wbc_sim
from conftest import home, mobile_wam

import wbc
from wbc.model.manipulability import manipulability_gradient_of


def _fd_gradient(robot, q, arm_only, eps=1e-6):
    g = np.zeros(robot.nq)
    for k in range(robot.nq):
        dq = np.zeros(robot.nq)
        dq[k] = eps
        g[k] = (robot.manipulability(q + dq, arm_only) - robot.manipulability(q - dq, arm_only)) / (2 * eps)
    return g


@pytest.mark.parametrize("arm_only", [False, True], ids=["whole_body", "arm_only"])
def test_gradient_matches_finite_differences(any_robot, arm_only):
    robot = any_robot
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(20):
        q = robot.random_configuration(rng, margin=0.1, base_range=1.0)
        g = robot.manipulability_gradient(q, arm_only=arm_only)
        fd = _fd_gradient(robot, q, arm_only)
        assert g.shape == (robot.nq,)
        assert np.linalg.norm(fd) > 1e-4  # a non-trivial comparison
        np.testing.assert_allclose(g, fd, atol=1e-6 * max(1.0, np.linalg.norm(fd)))
        checked += 1
    assert checked == 20


def test_base_position_does_not_change_manipulability():
    """M of a planar base is invariant to where the base stands: the x, y entries of the gradient are zero."""
    robot = mobile_wam("holonomic")
    q = home(robot)
    g = robot.manipulability_gradient(q)
    assert np.linalg.norm(g[robot.arm_idx]) > 1e-3
    np.testing.assert_allclose(g[robot.base_idx[:2]], 0.0, atol=1e-12)


def test_manipulability_and_gradient_agree_with_the_free_functions():
    robot = mobile_wam(None)
    q = home(robot)
    M, g = wbc.manipulability_gradient_of(robot.arm_jacobian(q))
    assert M == pytest.approx(robot.manipulability(q), rel=1e-12)
    assert M == pytest.approx(wbc.manipulability_of(robot.arm_jacobian(q)), rel=1e-12)
    np.testing.assert_allclose(g, robot.manipulability_gradient(q), atol=1e-12)


def test_zero_at_a_singular_arm_pose():
    """Stretched straight up (all arm joints 0) joints 1, 3, 5 and 7 share one axis: the arm is singular."""
    fixed, mobile = mobile_wam(None), mobile_wam("differential")
    assert fixed.manipulability(home(fixed)) > 0.05  # well-conditioned when deployed
    q = fixed.neutral()
    assert fixed.manipulability(q) < 1e-9
    assert mobile.manipulability(mobile.neutral(), arm_only=True) < 1e-9
    assert np.all(fixed.manipulability_gradient(q) == 0.0)  # documented: zero gradient at M = 0, never NaN


def _dB(robot, q):
    """{yaw index: dB/dyaw} for the NumPy reference gradient (None for a fixed base)."""
    return None if robot.base is None else {robot.yaw_index: robot.manipulability_dB(q).copy()}


@pytest.mark.parametrize("kind", ["differential", "holonomic", None])
def test_manipulability_kernel_matches_numpy_reference(kind):
    robot = wbc_sim.mobile_wam(kind)
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = robot.random_configuration(rng, 0.05)
        kin = robot.kinematics(q)
        M, g = robot.manipulability_and_gradient(kin)
        M0, g0 = manipulability_gradient_of(kin.Jq, kin.B, _dB(robot, q))
        assert abs(M0) > 1e-3 and np.abs(g0).max() > 1e-3
        assert M == pytest.approx(M0, rel=1e-12)
        assert np.allclose(g, g0, atol=1e-12)


def test_manipulability_kernel_at_a_singularity_is_zero_not_nan():
    robot = wbc_sim.mobile_wam(None)
    q = robot.neutral()        # arm straight up: elbow and wrist singular
    M, g = robot.manipulability_and_gradient(robot.kinematics(q), arm_only=True)
    assert M == 0.0 and np.all(g == 0.0)
