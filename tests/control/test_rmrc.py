"""wbc.RMRC: the issue's reach bar, velocity limits, the locked base, the base keeping the arm conditioned, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import home, mobile_wam

import wbc
from wbc.control.rmrc import damped_pinv_step
from wbc.geometry.rotations import rotation_angle
from wbc.trials.demo import reach_demo

DT = 0.002
POS_TOL = 1e-3                   # [m]
ANG_TOL = math.radians(0.5)      # [rad]


def _reachable_target(robot, rng):
    """fk of a random configuration near the deployed pose (so the target is reachable)."""
    q = home(robot)
    lo, hi = robot.q_min[robot.arm_idx] + 0.05, robot.q_max[robot.arm_idx] - 0.05
    q[robot.arm_idx] = np.clip(q[robot.arm_idx] + rng.uniform(-0.8, 0.8, len(robot.arm_idx)), lo, hi)
    if robot.base is not None:
        q[robot.base_idx] = rng.uniform(-0.5, 0.5, 3)
    return robot.fk(q)


def _errors(robot, q, T_d):
    T = robot.fk(q)
    return float(np.linalg.norm(T_d[:3, 3] - T[:3, 3])), rotation_angle(T[:3, :3], T_d[:3, :3])


def _reach(robot, ctrl, q, T_d, max_ticks=5000):
    """Closed loop until within tolerance; returns (q, ticks, position error, angle error, worst |v_i|/v_max_i, vs)."""
    worst, vs = 0.0, []
    for _ in range(max_ticks):
        v = ctrl.velocity(q, T_d)
        assert v.shape == (robot.nv,) and np.all(np.isfinite(v))
        worst = max(worst, float(np.max(np.abs(v) / robot.v_max)))
        vs.append(v)
        q = robot.integrate(q, v, ctrl.dt)
        pos, ang = _errors(robot, q, T_d)
        if pos < POS_TOL and ang < ANG_TOL:
            break
    return q, len(vs), pos, ang, worst, np.array(vs)


# ---------------------------------------------------------------- the issue's bar


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["differential", "holonomic"])
def test_reaches_20_random_targets_within_1mm_and_half_a_degree(kind):
    robot = mobile_wam(kind)
    rng = np.random.default_rng(2024)
    reached, worst_ratio, far = 0, 0.0, 0
    for _ in range(20):
        T_d = _reachable_target(robot, rng)
        q0 = home(robot)
        pos0, ang0 = _errors(robot, q0, T_d)
        far += pos0 > 0.05 or ang0 > math.radians(5.0)     # the targets are real moves, not the start
        ctrl = wbc.RMRC(robot, DT)
        _, _, pos, ang, worst, _ = _reach(robot, ctrl, q0, T_d)
        reached += pos < POS_TOL and ang < ANG_TOL
        worst_ratio = max(worst_ratio, worst)
    assert far >= 18
    assert reached == 20
    assert worst_ratio <= 1.0 + 1e-12     # velocity limits held at every tick
    assert worst_ratio > 0.5              # ... and were actually approached


def test_velocity_limits_hold_when_far_from_the_target():
    """A target 3 m away with a 5 m/s Cartesian cap saturates the command: every tick is scaled into the limits."""
    robot = mobile_wam("differential")
    q = home(robot)
    T_d = robot.fk(q)
    T_d[:3, 3] += [3.0, 1.0, 0.0]
    ctrl = wbc.RMRC(robot, DT, max_lin_speed=5.0)
    ratios = []
    for _ in range(300):
        v = ctrl.velocity(q, T_d)
        ratios.append(np.max(np.abs(v) / robot.v_max))
        q = robot.integrate(q, v, DT)
    assert max(ratios) <= 1.0 + 1e-12
    assert min(ratios) > 0.999   # saturated the whole time


def test_lock_base_gives_exactly_zero_base_inputs():
    robot = mobile_wam("differential")
    rng = np.random.default_rng(8)
    T_d = _reachable_target(robot, rng)
    T_d[:3, 3] += [0.2, 0.0, 0.0]   # forward, so that an unlocked base would want to drive
    ctrl = wbc.RMRC(robot, DT, lock_base=True)
    q0 = home(robot)
    _, _, _, _, _, vs = _reach(robot, ctrl, q0, T_d, max_ticks=500)
    assert np.abs(vs[:, robot.n_base:]).max() > 0.1      # the arm moved
    assert np.all(vs[:, : robot.n_base] == 0.0)
    free = wbc.RMRC(robot, DT).velocity(q0, T_d)
    assert np.abs(free[: robot.n_base]).max() > 1e-3     # unlocked, the same tick does use the base


def test_unlocked_base_keeps_the_arm_better_conditioned_at_the_edge_of_reach():
    """SPEC 4: as the arm stretches the base helps; arm-only manipulability stays higher than with the base locked."""
    for seed, kind in ((0, "differential"), (1, "differential"), (0, "holonomic")):
        free = reach_demo(seed=seed, base=kind, duration=3.0)
        locked = reach_demo(seed=seed, base="locked", duration=3.0)
        assert free["target_position_m"] == locked["target_position_m"]
        assert free["time_to_converge_s"] is not None and locked["time_to_converge_s"] is not None  # same job done
        assert locked["base_travel_m"] == 0.0 and free["base_travel_m"] > 0.05
        # the target is at the edge of the reach: locked, the arm ends worse conditioned than it started
        assert locked["final_arm_manipulability"] < 0.8 * locked["initial_arm_manipulability"]
        assert free["min_arm_manipulability"] > 1.15 * locked["min_arm_manipulability"]
        assert free["final_arm_manipulability"] > 1.5 * locked["final_arm_manipulability"]


# ---------------------------------------------------------------- robustness and errors


@pytest.mark.parametrize("kind", ["differential", None])
def test_singular_start_gives_finite_commands_and_progress(kind):
    robot = mobile_wam(kind)
    q = robot.neutral()                              # arm stretched straight up: singular
    assert robot.manipulability(q, arm_only=True) < 1e-9
    T_d = robot.fk(home(robot))
    pos0, ang0 = _errors(robot, q, T_d)
    ctrl = wbc.RMRC(robot, DT)
    for _ in range(1500):
        v = ctrl.velocity(q, T_d)
        assert np.all(np.isfinite(v))
        q = robot.integrate(q, v, DT)
    pos, ang = _errors(robot, q, T_d)
    assert np.all(np.isfinite(q))
    assert pos < 0.5 * pos0 and ang < 0.5 * ang0


@pytest.mark.parametrize("bad", [np.full((4, 4), np.nan), np.eye(3), np.diag([1.0, 1.0, -1.0, 1.0])])
def test_bad_target_raises_target_error(bad):
    robot = mobile_wam("differential")
    T = np.array(bad)
    with pytest.raises(wbc.TargetError):
        wbc.RMRC(robot, DT).velocity(home(robot), T)


def test_nan_in_one_entry_of_the_target_raises_target_error():
    robot = mobile_wam("differential")
    T = robot.fk(home(robot))
    T[0, 3] = np.nan
    with pytest.raises(wbc.TargetError):
        wbc.RMRC(robot, DT).velocity(home(robot), T)


def test_nan_configuration_raises_target_error():
    robot = mobile_wam("differential")
    q = home(robot)
    q[4] = np.nan
    with pytest.raises(wbc.TargetError):
        wbc.RMRC(robot, DT).velocity(q, robot.fk(home(robot)))


@pytest.mark.parametrize("kw", [{"dt": 0.0}, {"dt": float("nan")}, {"k_lin": -1.0}, {"k_ang": 0.0},
                                {"k_null": -0.1}, {"damping": float("inf")}, {"max_lin_speed": 0.0},
                                {"m_threshold": -1.0}])
def test_bad_gains_raise_config_error(kw):
    robot = mobile_wam("differential")
    with pytest.raises(wbc.ConfigError) as info:
        wbc.RMRC(robot, **kw)
    assert next(iter(kw)) in str(info.value)


def test_robot_must_be_a_robot_model():
    with pytest.raises(wbc.ConfigError):
        wbc.RMRC("mobile_wam", DT)


# ---------------------------------------------------------------- not tied to its own robot

_SIX_DOF_URDF = """<?xml version="1.0"?>
<robot name="six_dof_on_a_cart">
  <link name="world"/>
  <link name="cart_x"/>
  <link name="cart_y"/>
  <link name="cart"/>
  <joint name="base_x" type="prismatic"><parent link="world"/><child link="cart_x"/><axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="1000" velocity="0.8"/></joint>
  <joint name="base_y" type="prismatic"><parent link="cart_x"/><child link="cart_y"/><axis xyz="0 1 0"/>
    <limit lower="-100" upper="100" effort="1000" velocity="0.8"/></joint>
  <joint name="base_yaw" type="revolute"><parent link="cart_y"/><child link="cart"/><axis xyz="0 0 1"/>
    <limit lower="-100" upper="100" effort="1000" velocity="1.5"/></joint>
  {links}
</robot>
"""


def _six_dof_urdf(tmp_path):
    """A 6R arm (yaw, pitch, pitch, roll, pitch, roll) with different lengths from the WAM's, on a planar cart."""
    joints = [("z", "0 0 0.3"), ("y", "0 0 0.1"), ("y", "0 0 0.4"), ("x", "0.35 0 0"), ("y", "0 0 0"),
              ("x", "0.08 0 0")]
    parts, parent = [], "cart"
    for i, (axis, xyz) in enumerate(joints, start=1):
        ax = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}[axis]
        parts.append(f'<link name="l{i}"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" '
                     f'iyy="0.01" iyz="0" izz="0.01"/></inertial></link>')
        parts.append(f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>'
                     f'<origin xyz="{xyz}"/><axis xyz="{ax}"/><limit lower="-2.5" upper="2.5" effort="50" '
                     f'velocity="2.0"/></joint>')
        parent = f"l{i}"
    parts.append('<link name="tool"/>')
    parts.append(f'<joint name="tool_fixed" type="fixed"><parent link="{parent}"/><child link="tool"/>'
                 '<origin xyz="0.1 0 0"/></joint>')
    path = tmp_path / "six_dof.urdf"
    path.write_text(_SIX_DOF_URDF.format(links="\n  ".join(parts)))
    return path


@pytest.mark.parametrize("kind", ["differential", "holonomic", None])
def test_converges_on_a_different_arm_from_a_urdf(tmp_path, kind):
    path = _six_dof_urdf(tmp_path)
    base_kw = {"base_joints": ("base_x", "base_y", "base_yaw"), "base": kind} if kind else {
        "arm_joints": [f"j{i}" for i in range(1, 7)]}
    robot = wbc.RobotModel.from_urdf(path, ee_frame="tool", **base_kw)
    assert robot.nv == {"differential": 8, "holonomic": 9, None: 6}[kind]
    assert robot.v_max[-1] == 2.0
    rng = np.random.default_rng(3)
    q0 = robot.neutral()
    q0[robot.arm_idx] = [0.2, 0.5, -1.0, 0.3, 0.6, 0.1]
    for _ in range(5):
        qt = q0.copy()
        qt[robot.arm_idx] += rng.uniform(-0.4, 0.4, 6)
        if kind:
            qt[robot.base_idx] += rng.uniform(-0.3, 0.3, 3)
        T_d = robot.fk(qt)
        assert _errors(robot, q0, T_d)[0] > 0.02
        _, _, pos, ang, worst, _ = _reach(robot, wbc.RMRC(robot, DT), q0, T_d)
        assert pos < POS_TOL and ang < ANG_TOL
        assert worst <= 1.0 + 1e-12


def test_damped_step_equals_the_pseudo_inverse_law():
    rng = np.random.default_rng(9)
    J = rng.normal(size=(6, 9))
    xdot, g = rng.normal(size=6), rng.normal(size=9)
    out = np.zeros(9)
    damped_pinv_step(J, xdot, g, 0.7, 0.0, 1e-9, out)
    Jp = np.linalg.pinv(J)
    ref = Jp @ xdot + 0.7 * (np.eye(9) - Jp @ J) @ g
    assert np.allclose(out, ref, atol=1e-9)
