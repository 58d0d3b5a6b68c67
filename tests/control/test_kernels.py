"""The compiled kernels agree with their NumPy references."""

import numpy as np
import pytest
import wbc.sim

import wbc
from wbc.control import kernels
from wbc.geometry.pose_error import pose_error
from wbc.geometry.rotations import exp_so3
from wbc.model.manipulability import manipulability_gradient_of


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


@pytest.mark.parametrize("kind", ["differential", "holonomic", None])
def test_whole_body_kernel_matches_pinocchio_and_numpy(kind):
    """kinematics(): T is Pinocchio's placement, J = Jq B with NumPy's input map, dB/dyaw by finite differences."""
    import pinocchio as pin

    robot = wbc.sim.mobile_wam(kind)
    rng = np.random.default_rng(8)
    for _ in range(5):
        q = robot.random_configuration(rng, 0.05)
        kin = robot.kinematics(q)
        pin.framesForwardKinematics(robot.model, robot.data, q)
        assert np.allclose(kin.T, robot.data.oMf[robot.ee_frame_id].homogeneous, atol=1e-14)
        B = np.array(robot.input_map(q))
        assert np.allclose(kin.J, kin.Jq @ B, atol=1e-14)
        assert np.abs(kin.J).max() > 0.1
        if kind is not None:
            h = 1e-7
            qp, qm = q.copy(), q.copy()
            qp[robot._yaw_i] += h
            qm[robot._yaw_i] -= h
            dB = (np.array(robot.input_map(qp)) - np.array(robot.input_map(qm))) / (2 * h)
            assert np.abs(dB).max() > 0.5
            robot.kinematics(q)
            assert np.allclose(robot._dB_yaw, dB, atol=1e-8)


def test_finalize_reports_violation_activity_and_clips():
    rng = np.random.default_rng(3)
    for _ in range(200):
        n, m = 5, int(rng.integers(0, 3))
        G, h = rng.normal(size=(m, n)), rng.normal(size=m)
        A, b = np.zeros((0, n)), np.zeros(0)
        lb, ub = -rng.uniform(0.1, 1, n), rng.uniform(0.1, 1, n)
        v = rng.uniform(-1.2, 1.2, n)
        if rng.random() < 0.3:
            v[0] = ub[0]
        ref_worst = kernels.violation(G, h, A, b, lb, ub, v)
        ref_active = kernels.any_active(G, h, lb, ub, v, 1e-9)
        last = np.full(n, 7.0)
        w = v.copy()
        worst, active = kernels.finalize(G, h, A, b, lb, ub, w, last, 1e-9)
        assert worst == ref_worst and active == ref_active
        if m == 0:          # the box-only form the fast path uses agrees
            w2, last2 = v.copy(), np.full(n, 7.0)
            assert kernels.finalize_box(lb, ub, w2, last2, 1e-9) == (worst, active)
            assert np.array_equal(w2, w) and np.array_equal(last2, last)
        if worst <= 1e-5:
            assert np.array_equal(w, np.clip(v, lb, ub)) and np.array_equal(last, w)
        else:
            assert np.array_equal(w, v) and np.all(last == 7.0)


def test_diagonal_projection_equals_the_general_one():
    rng = np.random.default_rng(9)
    for _ in range(50):
        n = int(rng.integers(7, 12))       # a null space to project into
        J = rng.normal(size=(6, n))
        w = rng.uniform(1e-6, 1e-2, n)
        h2 = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(1e-5, 1e-2, n))
        hp = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(1e-5, 1e-2, n))
        c2 = rng.normal(size=n)
        H0 = rng.normal(size=(n, n))
        H0 = H0 @ H0.T
        c0 = rng.normal(size=n)
        Ha, ca, Hb, cb = H0.copy(), c0.copy(), H0.copy(), c0.copy()
        Hpa, Hpb = 2 * H0, 2 * H0
        assert kernels.add_projected(J, np.diag(w), np.diag(h2), c2, Ha, ca)
        assert kernels.add_projected(J, np.diag(w), np.diag(hp), np.zeros(n), Hpa, np.zeros(n))
        work = (np.zeros((n, 6)), np.zeros((6, n)), np.zeros((6, 6)), np.zeros((6, 6)), np.zeros(n))
        assert kernels.add_projected_diag(J, w, h2, c2, Hb, cb, hp, Hpb, *work)
        assert np.abs(Ha - H0).max() > 1e-8 and np.abs(Hpa - 2 * H0).max() > 1e-8
        assert np.allclose(Ha, Hb, atol=1e-12 * np.abs(Ha).max()) and np.allclose(ca, cb, rtol=1e-9, atol=1e-12)
        assert np.allclose(Hpa, Hpb, atol=1e-12 * np.abs(Hpa).max())
    assert not kernels.add_projected_diag(J[:, :4], w[:4], h2[:4], c2[:4], Hb[:4, :4], cb[:4], hp[:4],
                                          Hpb[:4, :4], *work)
