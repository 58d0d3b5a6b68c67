"""The end-effector wrench estimated from external joint torques against the wrist F/T sensor's ground truth."""

from __future__ import annotations

import numpy as np
import pytest
from wbc.sim import GroundTruth, Plant, PlantConfig, approach_pose, solve_arm

import wbc


def _static_push(robot, scene, seed, force, offset=(0.015, 0.0)):
    """Press the plug onto the flat board ``offset`` from the target hole until the estimate reads -force, then stop
    commanding motion (the servo holds its reference) and record estimate and truth for 0.3 s after 0.3 s."""
    T0 = approach_pose(scene, standoff=0.004, offset=offset)
    p = Plant.from_scene(scene, seed=seed, arm_q=solve_arm(robot, T0))
    ctrl = wbc.RMRC(robot, dt=p.control_period, lock_base=True, k_null=0.0)
    q = robot.neutral()
    target = T0.copy()
    t_hold = None
    est, true = [], []
    while p.time() < 4.0:
        q[robot.arm_idx] = p.arm_positions()
        if t_hold is None:
            target[:3, 3] = T0[:3, 3] + T0[:3, 2] * 0.01 * p.time()
            v = ctrl.velocity(q, target)[robot.n_base:]
            if p.ee_wrench()[2] <= -force:
                t_hold = p.time()
        else:
            v = np.zeros(7)
            if p.time() > t_hold + 0.6:
                break
            if p.time() > t_hold + 0.3:
                est.append(p.ee_wrench())
                true.append(GroundTruth(p).wrench())
        p.command_arm_velocity(v)
        p.step()
    assert t_hold is not None, "never reached the push force"
    return p, np.array(est), np.array(true)


@pytest.mark.parametrize("seed,force", [(0, 15.0), (1, 30.0)])
def test_static_push_estimate_matches_the_wrist_sensor(robot, scene, seed, force):
    p, est, true = _static_push(robot, scene, seed, force)
    f_est, f_true = est.mean(axis=0), true.mean(axis=0)
    assert f_true[2] < -3.0                                   # really pushing (the hold relaxes slowly, see below)
    err = abs(f_est[2] - f_true[2])
    assert err < max(0.1 * abs(f_true[2]), 1.5), (f_est, f_true)
    # the other axes: no spurious force or moment beyond the noise
    assert np.abs(f_est[:2] - f_true[:2]).max() < 1.0
    assert np.abs(f_est[3:] - f_true[3:]).max() < 0.3
    # tick by tick, the filtered estimate stays within a few newtons of the truth
    assert np.abs(est[:, 2] - true[:, 2]).max() < 3.0
    assert GroundTruth(p).max_penetration < 1e-3


def test_free_arm_reads_no_force(robot, scene):
    """Holding still in free space: the estimate (held plug's weight removed) averages to zero; the noise after the
    20 Hz filter is a few tenths of a newton."""
    q = solve_arm(robot, approach_pose(scene, standoff=0.05))
    p = Plant.from_scene(scene, seed=4, arm_q=q)
    p.run(0.3)
    w = []
    for _ in range(500):
        p.step()
        w.append(p.ee_wrench())
    w = np.array(w)
    assert np.abs(w.mean(axis=0)[:3]).max() < 0.15
    assert 0.02 < w[:, 2].std() < 1.0
    np.testing.assert_allclose(GroundTruth(p).wrench(), 0.0, atol=0.05)


def _noise_free_push(robot, scene, offset):
    """A plant with noise-free torques and no filtering, the arm pushed into the board for 0.8 s at 1 cm/s (world x)
    from 3 mm away at ``offset`` on the board, then held for 0.1 s."""
    cfg = PlantConfig(torque_noise=(0.0,) * 7, force_cutoff=1000.0)
    T0 = approach_pose(scene, standoff=0.003, offset=offset)
    p = Plant.from_scene(scene, seed=0, arm_q=solve_arm(robot, T0), config=cfg)
    qdot = np.linalg.pinv(robot.arm_jacobian(np.concatenate([[0, 0, 0], p.arm_positions()]))) @ [0.01, 0, 0, 0, 0, 0]
    for _ in range(400):
        p.command_arm_velocity(qdot)
        p.step()
    p.command_arm_velocity(np.zeros(7))
    p.run(0.1)
    return p


def test_noise_free_estimate_is_exact_in_any_frame(robot, scene):
    """With no torque noise the estimate equals the ground truth during a push, in the ee and base frames, and the
    world-frame estimate is the base-frame one turned by the odometry's yaw."""
    p = _noise_free_push(robot, scene, offset=(0.0, 0.02))
    for frame in ("ee", "base"):
        est, true = p.ee_wrench(frame), GroundTruth(p).wrench(frame)
        assert np.abs(true[:3]).max() > 5.0
        np.testing.assert_allclose(est, true, atol=0.05 + 0.01 * np.abs(true).max())
    yaw = p.base_odometry()[2]
    c, s = np.cos(yaw), np.sin(yaw)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    base = p.ee_wrench("base")
    np.testing.assert_allclose(p.ee_wrench("world"), np.concatenate([Rz @ base[:3], Rz @ base[3:]]), atol=1e-9)


def test_external_torques_are_the_arm_jacobian_transpose_of_the_wrench(robot, scene):
    """tau_ext (noise-free) = J_arm^T F for the true contact wrench F at the ee (world axes), the WAM's relation."""
    p = _noise_free_push(robot, scene, offset=(0.02, 0.0))
    q = np.concatenate([[0, 0, 0], GroundTruth(p).arm_positions()])
    J = robot.arm_jacobian(q)
    F = GroundTruth(p).wrench("world")
    # the held plug's weight also loads the joints: add it as a wrench about the ee
    w = p.plug_weight
    c = p.data.xipos[p.model.body("plug").id] - GroundTruth(p).ee_pose()[:3, 3]
    F_total = F + np.concatenate([w, np.cross(c, w)])
    tau = GroundTruth(p).external_torques()
    assert np.abs(tau).max() > 1.0
    np.testing.assert_allclose(tau, J.T @ F_total, atol=0.05 * np.abs(tau).max())
