"""wbc.RobotModel: layout of q and v, name errors, the whole-body Jacobian, the base's control model, limits."""

from __future__ import annotations

import math
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import wbc.sim
from conftest import ARM_JOINTS, BASE_JOINTS, home, log_so3, mobile_wam
from hypothesis import given, settings
from hypothesis import strategies as st
from wbc.sim import MOBILE_WAM_XML

import wbc

# ---------------------------------------------------------------- layout


@pytest.mark.parametrize(("kind", "nq", "nv", "base_inputs"), [
    ("differential", 10, 9, ("v", "omega")),
    ("holonomic", 10, 10, ("vx", "vy", "wz")),
    (None, 7, 7, ()),
])
def test_sizes_and_input_names(kind, nq, nv, base_inputs):
    robot = mobile_wam(kind)
    assert (robot.nq, robot.nv) == (nq, nv)
    assert robot.input_names == base_inputs + ARM_JOINTS
    assert robot.joint_names == (BASE_JOINTS if kind else ()) + ARM_JOINTS
    assert robot.fk(robot.neutral()).shape == (4, 4)
    assert robot.jacobian(robot.neutral()).shape == (6, nv)


# ---------------------------------------------------------------- errors that name the valid choices


def test_unknown_ee_frame_lists_valid_frames():
    with pytest.raises(wbc.ModelError) as info:
        wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, ee_frame="plug_tip", base_joints=BASE_JOINTS, base="differential")
    msg = str(info.value)
    assert "plug_tip" in msg and "ee" in msg and "wam_link7" in msg


def test_unknown_frame_in_fk_lists_valid_frames():
    robot = mobile_wam("differential")
    with pytest.raises(wbc.ModelError) as info:
        robot.fk(home(robot), frame="shoulder")
    assert "shoulder" in str(info.value) and "wam_link1" in str(info.value)


@pytest.mark.parametrize("kw", [
    {"base_joints": ("base_x", "base_y", "base_theta"), "base": "differential"},
    {"arm_joints": ["wam_j1", "wam_j8"]},
])
def test_unknown_joint_lists_valid_joints(kw):
    with pytest.raises(wbc.ModelError) as info:
        wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, ee_frame="ee", **kw)
    msg = str(info.value)
    assert "valid joints" in msg and "base_yaw" in msg and "wam_j7" in msg


def test_unknown_base_kind_lists_choices():
    with pytest.raises(wbc.ModelError) as info:
        wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, ee_frame="ee", base_joints=BASE_JOINTS, base="skid")
    msg = str(info.value)
    assert "skid" in msg and "differential" in msg and "holonomic" in msg
    with pytest.raises(wbc.ModelError):
        wbc.sim.mobile_wam("tracked")


@pytest.mark.subprocess
def test_the_mobile_wam_factory_is_in_sim_and_importing_it_needs_no_mujoco(tmp_path):
    """wbc.sim.mobile_wam (the core no longer reaches into wbc.sim for it); base=None gives the arm joints alone."""
    assert not hasattr(wbc.RobotModel, "mobile_wam")
    assert mobile_wam(None).joint_names == ARM_JOINTS and mobile_wam("holonomic").base_joints == BASE_JOINTS
    code = "import sys, wbc.sim, wbc.sim.robots; wbc.sim.mobile_wam; assert 'mujoco' not in sys.modules"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_missing_file_is_a_model_error(tmp_path):
    with pytest.raises(wbc.ModelError):
        wbc.RobotModel.from_mjcf(tmp_path / "nope.xml", ee_frame="ee")


# ---------------------------------------------------------------- the whole-body Jacobian against finite differences


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_jacobian_matches_finite_differences_of_integrate(any_robot, seed):
    """Column i of J is the end-effector twist (world axes) produced by input i, through the base's control model."""
    robot = any_robot
    rng = np.random.default_rng(seed)
    q = robot.random_configuration(rng, margin=0.1)
    J = robot.jacobian(q)
    eps = 1e-6
    for i in range(robot.nv):
        e = np.zeros(robot.nv)
        e[i] = eps
        T_plus, T_minus = robot.fk(robot.integrate(q, e, 1.0)), robot.fk(robot.integrate(q, -e, 1.0))
        lin = (T_plus[:3, 3] - T_minus[:3, 3]) / (2 * eps)
        ang = log_so3(T_plus[:3, :3] @ T_minus[:3, :3].T) / (2 * eps)
        fd = np.concatenate([lin, ang])
        assert np.linalg.norm(fd) > 1e-3, f"input {robot.input_names[i]} does not move the end-effector"
        np.testing.assert_allclose(J[:, i], fd, atol=1e-7, err_msg=robot.input_names[i])


def test_differential_base_columns_depend_on_the_arm():
    """J_base = J_planar S(yaw): v's column is the heading, omega's is z x (lever arm from the yaw axis)."""
    robot = mobile_wam("differential")
    q = home(robot)
    q[robot.base_idx] = [0.4, -0.3, 0.7]
    J = robot.jacobian(q)
    yaw = q[robot.base_idx[2]]
    np.testing.assert_allclose(J[:, 0], [math.cos(yaw), math.sin(yaw), 0, 0, 0, 0], atol=1e-12)
    lever = robot.fk(q)[:3, 3] - np.array([0.4, -0.3, 0.0])
    np.testing.assert_allclose(J[:, 1], [*np.cross([0.0, 0.0, 1.0], lever), 0, 0, 1], atol=1e-12)
    q2 = q.copy()
    q2[robot.arm_idx[1]] += 0.5   # moving the arm changes omega's column
    assert np.linalg.norm(robot.jacobian(q2)[:, 1] - J[:, 1]) > 1e-2


# ---------------------------------------------------------------- the base's control model


@settings(max_examples=40, deadline=None)
@given(v=st.floats(-0.5, 0.5), omega=st.floats(-1.0, 1.0), yaw=st.floats(-math.pi, math.pi),
       arm=st.lists(st.floats(-1.0, 1.0), min_size=7, max_size=7))
def test_differential_integrate_is_an_exact_arc(v, omega, yaw, arm):
    robot = mobile_wam("differential")
    q = home(robot)
    q[robot.base_idx] = [0.3, -0.2, yaw]
    u = np.array([v, omega, *arm])
    q_one = robot.integrate(q, u, 0.5)
    q_ten = q.copy()
    for _ in range(10):
        q_ten = robot.integrate(q_ten, u, 0.05)
    np.testing.assert_allclose(q_ten, q_one, atol=1e-12)
    # no sideways slip: the chord of an arc lies along the mean heading
    dx, dy = q_one[robot.base_idx[:2]] - q[robot.base_idx[:2]]
    mid = yaw + 0.5 * omega * 0.5
    assert abs(-math.sin(mid) * dx + math.cos(mid) * dy) < 1e-12
    # and the arc's length is |v| dt
    chord = math.hypot(dx, dy)
    arc = abs(v) * 0.5 * (1.0 if abs(omega) < 1e-9 else abs(math.sin(omega * 0.25) / (omega * 0.25)))
    assert chord == pytest.approx(arc, abs=1e-9)


def test_differential_base_never_moves_sideways():
    robot = mobile_wam("differential")
    rng = np.random.default_rng(5)
    q = home(robot)
    lateral_max = forward_total = 0.0
    for _ in range(500):
        u = rng.uniform(-robot.v_max, robot.v_max)
        B = robot.input_map(q)
        xdot, ydot = B[robot.base_idx[:2]] @ u
        yaw = q[robot.base_idx[2]]
        lateral_max = max(lateral_max, abs(-math.sin(yaw) * xdot + math.cos(yaw) * ydot))
        forward_total += abs(math.cos(yaw) * xdot + math.sin(yaw) * ydot)
        q = robot.integrate(q, u, 0.01)
    assert forward_total > 1.0  # it did drive
    assert lateral_max < 1e-12


def test_holonomic_inputs_are_a_body_frame_twist():
    robot = mobile_wam("holonomic")
    q = home(robot)
    q[robot.base_idx[2]] = math.pi / 2   # facing +y: body vx is world +y, body vy is world -x
    u = np.zeros(robot.nv)
    u[:3] = [0.2, 0.1, 0.0]
    q1 = robot.integrate(q, u, 1.0)
    np.testing.assert_allclose(q1[robot.base_idx], [-0.1, 0.2, math.pi / 2], atol=1e-12)


# ---------------------------------------------------------------- limits from the description


def _mjcf_numerics():
    out = {}
    for el in ET.parse(MOBILE_WAM_XML).getroot().iter("numeric"):
        if el.get("name", "").startswith("velocity_limit:"):
            out[el.get("name").split(":", 1)[1]] = float(el.get("data"))
    return out


@pytest.mark.parametrize(("kind", "base_from"), [
    ("differential", ("base_x", "base_yaw")),
    ("holonomic", ("base_x", "base_y", "base_yaw")),
    (None, ()),
])
def test_velocity_limits_come_from_the_mjcf_numerics(kind, base_from):
    lim = _mjcf_numerics()
    assert len(lim) >= 10
    expected = [lim[n] for n in base_from + ARM_JOINTS]
    np.testing.assert_array_equal(mobile_wam(kind).v_max, expected)


def test_velocity_limit_override():
    robot = wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, ee_frame="ee", base_joints=BASE_JOINTS, base="differential",
                                     velocity_limits={"wam_j1": 0.25})
    assert robot.v_max[robot.input_names.index("wam_j1")] == 0.25


def test_position_limits_come_from_the_mjcf():
    robot = mobile_wam("differential")
    arm_lo = [-2.6, -2.0, -2.8, -0.9, -4.76, -1.6, -3.0]
    arm_hi = [2.6, 2.0, 2.8, 3.1, 1.24, 1.6, 3.0]
    np.testing.assert_allclose(robot.q_min[robot.arm_idx], arm_lo)
    np.testing.assert_allclose(robot.q_max[robot.arm_idx], arm_hi)
    assert np.all(np.isinf(robot.q_min[robot.base_idx])) and np.all(np.isinf(robot.q_max[robot.base_idx]))


# ---------------------------------------------------------------- malformed input


@pytest.mark.parametrize("bad", [np.zeros(9), np.zeros((10, 1)), np.full(10, np.nan),
                                 np.r_[np.zeros(9), np.inf]])
def test_bad_q_raises_target_error(bad):
    robot = mobile_wam("differential")
    for call in (robot.fk, robot.jacobian, robot.manipulability, robot.manipulability_gradient):
        with pytest.raises(wbc.TargetError):
            call(bad)


def test_bad_v_shape_raises_target_error():
    robot = mobile_wam("differential")
    with pytest.raises(wbc.TargetError) as info:
        robot.integrate(home(robot), np.zeros(10), 0.01)
    assert "omega" in str(info.value)


def test_integrate_rejects_non_finite_inputs():
    robot = wbc.sim.mobile_wam("differential")
    v = np.zeros(robot.nv)
    v[3] = np.nan
    with pytest.raises(wbc.TargetError, match="not finite"):
        robot.integrate(robot.neutral(), v, 0.002)
