"""The plant as a robot: interface, arm servo, base, odometry, pan-tilt, determinism of its random streams (the
faults: test_plant_faults.py; the plug: test_plug.py)."""

from __future__ import annotations

import numpy as np
import pytest
import wbc.sim
from wbc.sim import Faults, GroundTruth, Plant, PlantConfig

import wbc
from wbc.robot_interface import RobotInterface

UPRIGHT = np.zeros(7)
DEPLOY = wbc.sim.arm_posture("deploy")


def test_plant_is_a_robot_interface():
    p = Plant(seed=0)
    assert isinstance(p, RobotInterface)
    assert p.control_period == pytest.approx(0.002)
    for read, shape in ((p.arm_positions, (7,)), (p.arm_velocities, (7,)), (p.arm_torques, (7,)),
                        (p.external_torques, (7,)), (p.ee_wrench, (6,))):
        value = read()
        assert value.shape == shape and value.dtype == np.float64 and np.all(np.isfinite(value))
    x, y, yaw, stamp = p.base_odometry()
    assert all(np.isfinite([x, y, yaw, stamp]))
    assert len(p.pan_tilt()) == 2
    assert p.arm_halted() is False
    t0 = p.time()
    p.step()
    assert p.time() == pytest.approx(t0 + 0.002)


def test_abstract_interface_cannot_be_instantiated():
    with pytest.raises(TypeError):
        RobotInterface()


def test_reads_are_copies():
    p = Plant(seed=0)
    q = p.arm_positions()
    q[:] = 99.0
    assert not np.any(p.arm_positions() == 99.0)


def test_bad_commands_and_configs_raise():
    p = Plant(seed=0)
    with pytest.raises(wbc.TargetError):
        p.command_arm_velocity(np.zeros(6))
    with pytest.raises(wbc.TargetError):
        p.command_arm_velocity([np.nan] * 7)
    with pytest.raises(wbc.TargetError):
        p.command_base(np.inf, 0.0)
    with pytest.raises(wbc.TargetError):
        Plant(seed=0, arm_q=[0, 0, 0, 5.0, 0, 0, 0])
    with pytest.raises(wbc.ConfigError):
        Plant(seed=0, faults=Faults(sensor_drop_prob=1.5))
    with pytest.raises(wbc.ConfigError):
        Plant(seed=0, faults=Faults(drop_sensors=("sonar",)))
    with pytest.raises(wbc.ConfigError):
        Plant(seed=0, config=PlantConfig(control_period=0.0025))
    with pytest.raises(wbc.ConfigError, match="valid frames"):
        p.ee_wrench("nowhere")


def test_arm_tracks_a_velocity_command_within_torque_limits():
    """One joint follows 0.3 rad/s; the others hold; the servo's torque never leaves SPEC 2's limits."""
    p = Plant(seed=1, arm_q=DEPLOY)
    qdot = np.zeros(7)
    qdot[0] = 0.3
    q0 = GroundTruth(p).arm_positions()
    servo_max = np.zeros(7)
    for _ in range(500):
        p.command_arm_velocity(qdot)
        p.step()
        servo_max = np.maximum(servo_max, np.abs(GroundTruth(p).servo_torques()))
    q1 = GroundTruth(p).arm_positions()
    v = GroundTruth(p).arm_velocities()
    assert v[0] == pytest.approx(0.3, rel=0.02)
    assert q1[0] - q0[0] == pytest.approx(0.3 * 1.0, abs=0.01)
    assert np.abs(q1[1:] - q0[1:]).max() < 2e-3
    assert np.all(servo_max <= p.tau_max + 1e-9)
    # a command above the velocity limit is clipped to it
    p.command_arm_velocity(np.array([10.0, 0, 0, 0, 0, 0, 0]))
    for _ in range(200):
        p.step()
    assert GroundTruth(p).arm_velocities()[0] == pytest.approx(p.qdot_max[0], rel=0.03)


def test_torque_limits_hold_against_an_immovable_board():
    """Driving the plug into the flat board far past contact saturates the servo at its limits, never beyond."""
    from wbc.sim import approach_pose, solve_arm
    robot = wbc.sim.mobile_wam()
    p = Plant(seed=2)
    q = solve_arm(robot, approach_pose(p.scene, standoff=0.002, offset=(0.02, 0.0)))
    p.reset(arm_q=q)
    J = robot.arm_jacobian(np.concatenate([[0, 0, 0], q]))
    qdot = np.linalg.pinv(J) @ np.array([0.05, 0, 0, 0, 0, 0])     # 5 cm/s into the board
    worst = np.zeros(7)
    for _ in range(1000):
        p.command_arm_velocity(qdot)
        p.step()
        worst = np.maximum(worst, np.abs(GroundTruth(p).servo_torques()) / p.tau_max)
    assert worst.max() == pytest.approx(1.0, abs=1e-9)      # some joint saturated ...
    assert np.all(worst <= 1.0 + 1e-9)                        # ... and none went past its limit
    assert GroundTruth(p).max_penetration < 1e-3


def test_base_honours_the_non_holonomic_constraint():
    """A commanded arc: no sideways velocity in the base's own frame beyond 0.5 mm/s; forward and turn rates tracked."""
    p = Plant(seed=0)
    p.command_base(0.4, 0.5)
    lateral = []
    for _ in range(1500):
        p.step()
        lateral.append(GroundTruth(p).base_velocity_body()[1])
    fwd, lat, wz = GroundTruth(p).base_velocity_body()
    assert fwd == pytest.approx(0.4, rel=1e-3) and wz == pytest.approx(0.5, rel=1e-3)
    assert np.abs(lateral).max() < 5e-4
    assert abs(np.sum(lateral) * p.control_period) < 2e-3       # sideways drift [m] over the 3 s arc
    # commands above the limits are clipped; a stop command stops it
    p.command_base(5.0, 0.0)
    p.run(1.0)
    assert GroundTruth(p).base_velocity_body()[0] == pytest.approx(p.base_limits[0], rel=1e-3)
    p.command_base(0.0, 0.0)
    p.run(1.0)
    assert np.abs(GroundTruth(p).base_velocity_body()).max() < 1e-6


def test_odometry_rate_and_noise():
    cfg = PlantConfig()
    p = Plant(seed=3, config=cfg)
    stamps, res = [], []
    last = None
    for _ in range(int(40.0 / p.control_period)):
        p.step()
        x, y, yaw, stamp = p.base_odometry()
        if stamp != last:
            stamps.append(stamp)
            res.append(np.array([x, y, yaw]) - GroundTruth(p).base_pose())
            last = stamp
    stamps, res = np.array(stamps), np.array(res)
    np.testing.assert_allclose(np.diff(stamps), 0.1, atol=1e-9)          # 10 Hz
    # residual = drifting bias + white noise: successive differences have variance drift^2 + 2 noise^2
    expect = np.sqrt(np.square(cfg.odometry_drift) + 2.0 * np.square(cfg.odometry_noise))
    np.testing.assert_allclose(np.diff(res, axis=0).std(axis=0), expect, rtol=0.15)
    assert np.abs(res.mean(axis=0)).max() < 0.05


def test_pan_tilt_servo_moves_at_its_speed():
    p = Plant(seed=0)
    p.command_pan_tilt(0.6, -0.3)
    p.run(0.2)
    pan, tilt = p.pan_tilt()
    assert 0.2 < pan < 0.45            # 1.5 rad/s: about 0.3 rad after 0.2 s (the 50 Hz sample may lag a tick)
    p.run(0.6)
    pan, tilt = p.pan_tilt()
    assert pan == pytest.approx(0.6, abs=5e-3) and tilt == pytest.approx(-0.3, abs=5e-3)


def _run_scripted(seed, faults=None, ticks=400):
    p = Plant(seed=seed, arm_q=DEPLOY, faults=faults)
    out = []
    for k in range(ticks):
        p.command_arm_velocity(0.2 * np.sin(0.01 * k + np.arange(7)))
        p.command_base(0.2, 0.1)
        p.step()
        out.append(np.concatenate([p.arm_positions(), p.arm_velocities(), p.external_torques(), p.ee_wrench(),
                                   p.base_odometry(), GroundTruth(p).arm_positions(), GroundTruth(p).base_pose()]))
    return np.array(out)


def test_same_seed_same_run_different_seed_different_noise():
    a = _run_scripted(5)
    b = _run_scripted(5)
    c = _run_scripted(6)
    np.testing.assert_array_equal(a, b)
    true_cols = slice(-10, None)
    np.testing.assert_allclose(a[:, true_cols], c[:, true_cols], atol=1e-12)   # open loop: same physics ...
    assert np.abs(a[:, :7] - c[:, :7]).max() > 1e-6                          # ... different sensor noise
    assert np.abs(a[:, 27:30] - c[:, 27:30]).max() > 1e-4                     # different odometry noise


def test_sensor_faults_do_not_change_the_noise_of_other_streams():
    a = _run_scripted(5)
    b = _run_scripted(5, Faults(sensor_drop_prob=0.3, drop_sensors=("odometry",)))
    np.testing.assert_array_equal(a[:, :27], b[:, :27])
