"""PlacoController: wbc's velocity(q, target) contract over placo's kinematics solver (behavioural tests)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import wbc

pytest.importorskip("placo")

from wbc.sim.urdf import MOBILE_WAM_URDF  # noqa: E402

from wbc.placo_controller import PlacoController  # noqa: E402

DT = 0.002
BASES = ["differential", "holonomic", None]


@pytest.fixture(scope="module", params=BASES, ids=lambda b: str(b))
def robot(request):
    return wbc.RobotModel.mobile_wam(base=request.param)


def _reachable_target(robot, rng):
    """A start q and the pose of a nearby configuration (so it is reachable), both inside the joint limits."""
    q0 = robot.random_configuration(rng, margin=0.3, base_range=0.5)
    qt = q0.copy()
    qt[robot.arm_idx] += rng.uniform(-0.4, 0.4, len(robot.arm_idx))
    qt[robot.arm_idx] = np.clip(qt[robot.arm_idx], robot.q_min[robot.arm_idx] + 0.05, robot.q_max[robot.arm_idx] - 0.05)
    if robot.base is not None:
        qt[robot.base_idx] += rng.uniform([-0.3, -0.3, -0.5], [0.3, 0.3, 0.5])
    return q0, robot.fk(qt)


def _run(robot, ctrl, q, T_d, ticks, check=True):
    """Closed loop; returns (q, position error [m], angle error [rad], worst |v|/v_max)."""
    worst = 0.0
    for _ in range(ticks):
        v = ctrl.velocity(q, T_d)
        assert v.shape == (robot.nv,) and np.all(np.isfinite(v))
        worst = max(worst, float(np.max(np.abs(v) / robot.v_max)))
        q = robot.integrate(q, v, DT)
        if check:
            assert np.all(q >= robot.q_min - 1e-9) and np.all(q <= robot.q_max + 1e-9)
        e = wbc.pose_error(robot.fk(q), T_d)
        if np.linalg.norm(e[:3]) < 5e-4 and math.asin(min(1.0, np.linalg.norm(e[3:]))) < math.radians(0.25):
            break
    e = wbc.pose_error(robot.fk(q), T_d)
    return q, float(np.linalg.norm(e[:3])), math.asin(min(1.0, float(np.linalg.norm(e[3:])))), worst


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_converges_to_reachable_targets(robot, seed):
    rng = np.random.default_rng(seed)
    q0, T_d = _reachable_target(robot, rng)
    e0 = wbc.pose_error(robot.fk(q0), T_d)
    assert np.linalg.norm(e0[:3]) > 0.02  # not already there
    ctrl = PlacoController(robot, dt=DT)
    _, pos, ang, worst = _run(robot, ctrl, q0, T_d, 3000)
    assert pos < 1e-3
    assert ang < math.radians(0.5)
    assert worst <= 1.0 + 1e-9
    assert ctrl.status == "ok"


def test_works_from_a_urdf_model():
    robot = wbc.RobotModel.from_urdf(MOBILE_WAM_URDF, ee_frame="ee", base_joints=("base_x", "base_y", "base_yaw"),
                                     base="differential")
    q0, T_d = _reachable_target(robot, np.random.default_rng(7))
    _, pos, ang, _ = _run(robot, PlacoController(robot, dt=DT), q0, T_d, 3000)
    assert pos < 1e-3 and ang < math.radians(0.5)


def test_matches_rmrc_first_command_on_the_arm():
    """With no manipulability term, placo's first command is RMRC's damped least-squares step (same gains)."""
    robot = wbc.RobotModel.mobile_wam(base=None)
    q0, T_d = _reachable_target(robot, np.random.default_rng(11))
    v_placo = PlacoController(robot, dt=DT, k_null=0.0, damping=1e-9).velocity(q0, T_d)
    v_rmrc = wbc.RMRC(robot, dt=DT, k_null=0.0, damping=0.0).velocity(q0, T_d)
    assert np.linalg.norm(v_rmrc) > 0.1
    # the task is 6-D on a 7-joint arm: compare what each does to the end-effector
    J = robot.jacobian(q0)
    np.testing.assert_allclose(J @ v_placo, J @ v_rmrc, atol=1e-5)


def test_far_target_saturates_but_respects_velocity_limits(robot):
    ctrl = PlacoController(robot, dt=DT)
    q = robot.neutral()
    q[robot.arm_idx[3]] = 1.5
    T_d = robot.fk(q)
    T_d[:3, 3] += [1.5, -1.0, 0.1] if robot.base is not None else [0.3, -0.3, -0.2]
    _, _, _, worst = _run(robot, ctrl, q, T_d, 600)
    assert worst > 0.5  # the limits were actually approached
    assert worst <= 1.0 + 1e-9


def test_differential_base_does_not_slip():
    robot = wbc.RobotModel.mobile_wam(base="differential")
    ctrl = PlacoController(robot, dt=DT)
    q = robot.neutral()
    q[robot.arm_idx[3]] = 1.5
    q[robot.base_idx[2]] = 0.7
    T_d = robot.fk(q)
    T_d[:3, 3] += [0.0, -1.5, 0.0]  # straight sideways: the base must turn to get there
    ix, iy, _ = ctrl._v_off[robot.base_idx]
    moved = 0.0
    for _ in range(300):
        ctrl.velocity(q, T_d)
        yaw = q[robot.base_idx[2]]
        dx, dy = ctrl.last_dq[ix], ctrl.last_dq[iy]
        moved = max(moved, math.hypot(dx, dy))
        assert abs(-math.sin(yaw) * dx + math.cos(yaw) * dy) < 1e-9  # placo's own solution has no sideways part
        q = robot.integrate(q, ctrl.velocity(q, T_d), DT)
    assert moved > 1e-4


def test_holonomic_limits_hold_in_the_base_frame():
    robot = wbc.RobotModel.mobile_wam(base="holonomic")
    ctrl = PlacoController(robot, dt=DT, max_lin_speed=5.0)  # ask for more than the base can give
    q = robot.neutral()
    q[robot.arm_idx[3]] = 1.5
    q[robot.base_idx[2]] = math.pi / 4  # world-axis limits would allow sqrt(2) times the body-frame ones here
    T_d = robot.fk(q)
    T_d[:3, 3] += [2.0, 0.0, 0.0]
    worst = 0.0
    for _ in range(200):
        v = ctrl.velocity(q, T_d)
        worst = max(worst, float(np.max(np.abs(v[:2]) / robot.v_max[:2])))
        q = robot.integrate(q, v, DT)
    assert 0.9 < worst <= 1.0 + 1e-9


def test_never_crosses_joint_limits(robot):
    """Targets that would take joints past their limits: joints reach them but never cross."""
    rng = np.random.default_rng(5)
    for _ in range(2):
        q = robot.random_configuration(rng, margin=0.2, base_range=0.3)
        j = robot.arm_idx[rng.integers(len(robot.arm_idx))]
        q_beyond = q.copy()
        q_beyond[j] = robot.q_max[j] + 0.6  # pose of a configuration past the limit
        T_d = _fk_unlimited(robot, q_beyond)
        q[j] = robot.q_max[j] - 0.1
        ctrl = PlacoController(robot, dt=DT)
        q_end, _, _, _ = _run(robot, ctrl, q, T_d, 1500)
        assert np.all(q_end <= robot.q_max + 1e-9) and np.all(q_end >= robot.q_min - 1e-9)


def _fk_unlimited(robot, q):
    import pinocchio as pin

    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return np.array(data.oMf[robot.ee_frame_id].homogeneous)


def test_joint_limit_is_reached_not_crossed():
    robot = wbc.RobotModel.mobile_wam(base=None)
    q = np.zeros(robot.nq)
    q[3] = robot.q_max[3] - 0.05  # elbow near its upper limit
    q_beyond = q.copy()
    q_beyond[3] = robot.q_max[3] + 0.5
    T_d = _fk_unlimited(robot, q_beyond)
    ctrl = PlacoController(robot, dt=DT)
    closest = np.inf
    for _ in range(800):
        q = robot.integrate(q, ctrl.velocity(q, T_d), DT)
        assert np.all(q <= robot.q_max + 1e-12) and np.all(q >= robot.q_min - 1e-12)
        closest = min(closest, float(np.min(robot.q_max - q)))
    assert closest < 1e-3  # it pressed against a limit


def test_start_past_a_limit_leads_back():
    robot = wbc.RobotModel.mobile_wam(base=None)
    q = np.zeros(robot.nq)
    q[1] = robot.q_max[1] + 0.01
    T_d = robot.fk(np.zeros(robot.nq))
    v = PlacoController(robot, dt=DT).velocity(q, T_d)
    assert np.all(np.isfinite(v)) and v[1] <= 0.0


def test_satisfied_task_gives_zero_velocity_without_manipulability(robot):
    q = robot.random_configuration(np.random.default_rng(2), margin=0.3)
    v = PlacoController(robot, dt=DT, k_null=0.0).velocity(q, robot.fk(q))
    assert np.max(np.abs(v)) < 1e-6


def test_lock_base_gives_zero_base_inputs():
    robot = wbc.RobotModel.mobile_wam(base="differential")
    q0, T_d = _reachable_target(robot, np.random.default_rng(3))
    v = PlacoController(robot, dt=DT, lock_base=True).velocity(q0, T_d)
    assert np.all(v[: robot.n_base] == 0.0)
    assert np.linalg.norm(v[robot.n_base:]) > 1e-3


def test_nan_target_raises_target_error():
    robot = wbc.RobotModel.mobile_wam()
    ctrl = PlacoController(robot, dt=DT)
    T = robot.fk(robot.neutral())
    T[0, 3] = np.nan
    with pytest.raises(wbc.TargetError):
        ctrl.velocity(robot.neutral(), T)
    with pytest.raises(wbc.TargetError):
        ctrl.velocity(np.full(robot.nq, np.nan), robot.fk(robot.neutral()))
    with pytest.raises(wbc.TargetError):
        ctrl.velocity(robot.neutral(), np.eye(3))


def test_bad_configuration_raises_config_error():
    robot = wbc.RobotModel.mobile_wam()
    with pytest.raises(wbc.ConfigError):
        PlacoController(robot, dt=0.0)
    with pytest.raises(wbc.ConfigError):
        PlacoController(robot, k_lin=-1.0)
    with pytest.raises(wbc.ConfigError):
        PlacoController("not a robot")
    import pinocchio as pin

    bare = wbc.RobotModel(pin.buildModelFromUrdf(MOBILE_WAM_URDF), "ee", arm_joints=[f"wam_j{i}" for i in range(1, 8)])
    with pytest.raises(wbc.ConfigError, match="URDF or MJCF"):
        PlacoController(bare)
