"""PlacoController: wbc's velocity(q, target) contract over placo's kinematics solver (behavioural tests)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import placo
import pytest
from conftest import ARM_JOINTS, BASE_JOINTS, home, mobile_wam
from wbc.sim.urdf import MOBILE_WAM_URDF

import wbc
import wbc.control.placo_controller as placo_controller
from wbc.control.placo_controller import PlacoController
from wbc.geometry.rotations import rotation_angle
from wbc.model.urdf_export import urdf_from_model

DT = 0.002
BASES = ["differential", "holonomic", None]


@pytest.fixture(scope="module", params=BASES, ids=lambda b: str(b))
def robot(request):
    return mobile_wam(request.param)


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


@pytest.mark.slow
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
    robot = wbc.RobotModel.from_urdf(MOBILE_WAM_URDF, ee_frame="ee", base_joints=BASE_JOINTS, base="differential")
    q0, T_d = _reachable_target(robot, np.random.default_rng(7))
    _, pos, ang, _ = _run(robot, PlacoController(robot, dt=DT), q0, T_d, 3000)
    assert pos < 1e-3 and ang < math.radians(0.5)


def test_matches_rmrc_first_command_on_the_arm():
    """With no manipulability term, placo's first command is RMRC's damped least-squares step (same gains)."""
    robot = mobile_wam(None)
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
    robot = mobile_wam("differential")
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
    robot = mobile_wam("holonomic")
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


@pytest.mark.slow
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
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return np.array(data.oMf[robot.ee_frame_id].homogeneous)


def test_joint_limit_is_reached_not_crossed():
    robot = mobile_wam(None)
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
    robot = mobile_wam(None)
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
    robot = mobile_wam("differential")
    q0, T_d = _reachable_target(robot, np.random.default_rng(3))
    v = PlacoController(robot, dt=DT, lock_base=True).velocity(q0, T_d)
    assert np.all(v[: robot.n_base] == 0.0)
    assert np.linalg.norm(v[robot.n_base:]) > 1e-3


def test_nan_target_raises_target_error():
    robot = mobile_wam("differential")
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
    robot = mobile_wam("differential")
    with pytest.raises(wbc.ConfigError):
        PlacoController(robot, dt=0.0)
    with pytest.raises(wbc.ConfigError):
        PlacoController(robot, k_lin=-1.0)
    with pytest.raises(wbc.ConfigError):
        PlacoController(robot, damping=0.0)
    with pytest.raises(wbc.ConfigError):
        PlacoController("not a robot")


def test_works_from_a_model_without_a_file():
    """placo's model comes from robot.model, not from a file: a RobotModel built straight from Pinocchio works."""
    robot = wbc.RobotModel(pin.buildModelFromUrdf(MOBILE_WAM_URDF), "ee", arm_joints=ARM_JOINTS)
    assert robot.source == ""
    q0, T_d = _reachable_target(robot, np.random.default_rng(8))
    _, pos, ang, _ = _run(robot, PlacoController(robot, dt=DT), q0, T_d, 3000)
    assert pos < 1e-3 and ang < math.radians(0.5)


def test_placo_model_is_the_robot_model(robot):
    """placo holds exactly the controlled joints (the pan-tilt unit, locked in the RobotModel, is not a joint) and
    its end-effector pose matches robot.fk everywhere within the limits, not only at the construction's checks."""
    ctrl = PlacoController(robot, dt=DT)
    pr = ctrl.placo_robot
    assert sorted(pr.joint_names()) == sorted(robot.joint_names)
    rng = np.random.default_rng(9)
    for _ in range(20):
        q = robot.random_configuration(rng, base_range=2.0)
        ctrl._set_state(q)
        for frame in (robot.ee_frame, "flange", "wam_link3"):
            T_placo = np.asarray(pr.get_T_world_frame(frame))
            T = robot.fk(q, frame)
            assert np.linalg.norm(T_placo[:3, 3] - T[:3, 3]) < 1e-12
            assert rotation_angle(T_placo[:3, :3], T[:3, :3]) < 1e-12


def _shifted_model_urdf(shift: float):
    """An exporter whose model has the last joint moved by ``shift`` [m] along x (placo then disagrees)."""
    def export(model, name="robot", **kw):
        bad = pin.Model(model)
        j = bad.njoints - 1
        placement = pin.SE3(bad.jointPlacements[j])
        placement.translation = placement.translation + np.array([shift, 0.0, 0.0])
        bad.jointPlacements[j] = placement
        return urdf_from_model(bad, name, **kw)
    return export


def test_refuses_a_placo_model_that_disagrees(monkeypatch):
    robot = mobile_wam("differential")
    monkeypatch.setattr(placo_controller, "urdf_from_model", _shifted_model_urdf(1e-8))
    PlacoController(robot, dt=DT)  # within the 1e-6 m tolerance: accepted
    monkeypatch.setattr(placo_controller, "urdf_from_model", _shifted_model_urdf(1e-5))
    with pytest.raises(wbc.ModelError, match="disagree with the RobotModel's by 1e-05 m"):
        PlacoController(robot, dt=DT)


def test_construction_prints_nothing(capfd):
    """No output at construction, at the file-descriptor level (placo and Pinocchio print from C++)."""
    capfd.readouterr()
    for kind in BASES:
        PlacoController(mobile_wam(kind), dt=DT)
    PlacoController(wbc.RobotModel.from_urdf(MOBILE_WAM_URDF, ee_frame="ee", base_joints=BASE_JOINTS,
                                             base="differential"), dt=DT)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_capfd_sees_placo_warnings(capfd, tmp_path):
    """The check above can fail: capfd does capture placo's C++ self-collision warning (std::cerr), printed for a
    model with overlapping collision geometry."""
    box = '<collision><geometry><box size="0.2 0.2 0.2"/></geometry></collision>'
    inertial = ('<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>'
                '</inertial>')
    path = tmp_path / "robot.urdf"
    path.write_text(f'<robot name="r"><link name="a">{inertial}{box}</link><link name="b">{inertial}{box}</link>'
                    '<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
                    '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>')
    capfd.readouterr()
    placo.RobotWrapper(str(path))
    _, err = capfd.readouterr()
    assert "self collisions" in err


def test_null_space_motion_is_rmrcs_climb():
    """At a satisfied task the command is the null-space climb of the arm's manipulability, RMRC's (damping off)."""
    for kind in ("differential", "holonomic"):
        robot = mobile_wam(kind)
        q = home(robot)
        q[robot.arm_idx] += np.random.default_rng(10).uniform(-0.3, 0.3, len(robot.arm_idx))
        T = robot.fk(q)
        ctrl = PlacoController(robot, dt=DT)
        v_placo = ctrl.velocity(q, T)
        v_rmrc = wbc.RMRC(robot, dt=DT, damping=0.0).velocity(q, T)
        assert np.linalg.norm(v_rmrc) > 1e-2
        assert np.linalg.norm(v_placo - v_rmrc) < 0.01 * np.linalg.norm(v_rmrc)
        assert ctrl.last_manipulability == pytest.approx(robot.manipulability(q, arm_only=True), rel=1e-12)


FORWARD = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # plug axis (ee z) along world +x


def _far_reach_targets(robot):
    q0 = home(robot)
    shoulder = robot.fk(q0, frame="wam_link1")[:3, 3]
    d = np.array([0.9, 0.3, -0.3])
    far, edge = np.eye(4), np.eye(4)
    far[:3, :3] = edge[:3, :3] = FORWARD
    far[:3, 3] = [2.0 + shoulder[0], 0.3, shoulder[2] - 0.1]   # 2 m ahead: the base must drive
    edge[:3, 3] = shoulder + 0.98 * d / np.linalg.norm(d)      # at the edge of the arm's reach
    return q0, {"far": (far, 2500), "edge": (edge, 1500)}


@pytest.mark.parametrize("reach", ["far", "edge"])
def test_keeps_the_arm_as_well_conditioned_as_rmrc(reach):
    """On a far reach with the base free, placo's minimum arm manipulability over the run is at least 0.7 x RMRC's
    over the same ticks, it ends where RMRC ends (both climb M_arm), and it converges under 1 mm."""
    robot = mobile_wam("differential")
    q0, targets = _far_reach_targets(robot)
    T_d, ticks = targets[reach]
    assert np.linalg.norm(robot.fk(q0)[:3, 3] - T_d[:3, 3]) > 0.3
    m = {}
    for name, ctrl in (("rmrc", wbc.RMRC(robot, dt=DT)), ("placo", PlacoController(robot, dt=DT))):
        q = q0.copy()
        series = []
        for _ in range(ticks):
            series.append(robot.manipulability(q, arm_only=True))
            q = robot.integrate(q, ctrl.velocity(q, T_d), DT)
        series.append(robot.manipulability(q, arm_only=True))
        m[name] = np.array(series)
        e = wbc.pose_error(robot.fk(q), T_d)
        assert np.linalg.norm(e[:3]) < 1e-3, name
        assert math.asin(min(1.0, float(np.linalg.norm(e[3:])))) < math.radians(0.5), name
    assert m["placo"].min() >= 0.7 * m["rmrc"].min()
    assert m["placo"][-1] >= 0.9 * m["rmrc"][-1]
    assert m["placo"][-1] > m["placo"][0]  # it climbed
