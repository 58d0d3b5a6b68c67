"""The compiled kinematics (wbc.model.kinematics) against Pinocchio, NumPy and the base model's own integration."""

import numpy as np
import pytest
import wbc.sim

from wbc.model.kinematics import kin_views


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
            qp[robot.yaw_index] += h
            qm[robot.yaw_index] -= h
            dB = (np.array(robot.input_map(qp)) - np.array(robot.input_map(qm))) / (2 * h)
            assert np.abs(dB).max() > 0.5
            robot.kinematics(q)
            assert np.allclose(kin_views(robot.buffers.kbuf, robot.nq, robot.nv)[4], dB, atol=1e-8)
