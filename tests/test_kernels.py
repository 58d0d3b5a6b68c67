"""The compiled kernels agree with their NumPy references."""

import numpy as np
import pytest
import wbc.sim

import wbc
from wbc import kernels
from wbc.manipulability import manipulability_gradient_of
from wbc.pose_error import pose_error
from wbc.rotations import exp_so3


@pytest.mark.parametrize("kind", ["differential", "holonomic", None])
def test_manipulability_kernel_matches_numpy_reference(kind):
    robot = wbc.sim.mobile_wam(kind)
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = robot.random_configuration(rng, 0.05)
        kin = robot.kinematics(q)
        M, g = robot.manipulability_and_gradient(kin)
        M0, g0 = manipulability_gradient_of(kin.Jq, kin.B, robot._dB(q))
        assert abs(M0) > 1e-3 and np.abs(g0).max() > 1e-3
        assert M == pytest.approx(M0, rel=1e-12)
        assert np.allclose(g, g0, atol=1e-12)


def test_manipulability_kernel_at_a_singularity_is_zero_not_nan():
    robot = wbc.sim.mobile_wam(None)
    q = robot.neutral()        # arm straight up: elbow and wrist singular
    M, g = robot.manipulability_and_gradient(robot.kinematics(q), arm_only=True)
    assert M == 0.0 and np.all(g == 0.0)


def test_pose_error_kernel_matches_quaternion_reference():
    rng = np.random.default_rng(2)
    for _ in range(50):
        T = np.eye(4)
        T[:3, :3] = exp_so3(rng.normal(size=3))
        T[:3, 3] = rng.normal(size=3)
        Td = np.eye(4)
        Td[:3, :3] = exp_so3(rng.normal(size=3))
        Td[:3, 3] = rng.normal(size=3)
        out = np.zeros(6)
        kernels.pose_error(T, Td, out)
        ref = pose_error(T, Td)
        assert np.abs(ref[3:]).max() > 1e-3
        assert np.allclose(out, ref, atol=1e-12)


def test_damped_step_equals_the_pseudo_inverse_law():
    rng = np.random.default_rng(9)
    J = rng.normal(size=(6, 9))
    xdot, g = rng.normal(size=6), rng.normal(size=9)
    out = np.zeros(9)
    kernels.damped_pinv_step(J, xdot, g, 0.7, 0.0, 1e-9, out)
    Jp = np.linalg.pinv(J)
    ref = Jp @ xdot + 0.7 * (np.eye(9) - Jp @ J) @ g
    assert np.allclose(out, ref, atol=1e-9)


def test_merge_box_gives_the_earlier_term_priority():
    lb, ub = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    kernels.merge_box(lb, ub, np.array([2.0, -0.5]), np.array([3.0, 0.5]))
    assert lb.tolist() == [1.0, -0.5] and ub.tolist() == [1.0, 0.5]


@pytest.mark.parametrize("kind", ["differential", "holonomic"])
def test_integrate_kernel_matches_the_base_model(kind):
    robot = wbc.sim.mobile_wam(kind)
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = robot.random_configuration(rng)
        v = rng.uniform(-robot.v_max, robot.v_max)
        q1 = robot.integrate(q, v, 0.3)
        ix, iy, iyaw = robot.base_idx
        ref = robot.base.integrate(q[ix], q[iy], q[iyaw], v[: robot.n_base], 0.3)
        assert np.abs(q1[robot.base_idx] - q[robot.base_idx]).max() > 1e-3
        assert np.allclose(q1[robot.base_idx], ref, atol=1e-12)
        assert np.allclose(q1[robot.arm_idx], q[robot.arm_idx] + 0.3 * v[robot.n_base:], atol=1e-12)
