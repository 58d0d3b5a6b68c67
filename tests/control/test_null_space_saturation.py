"""Saturation in the null space (wbc.control.null_space_saturation) and QPController's default saturation: where
nothing saturates the command is unchanged; where a bound binds the task's direction is kept (J v = s xdot) at a
scale at least uniform scaling's, inside the bounds; and on a torso lift at 0.01 m/s under a 7-joint arm, local
targets are reached at least 3x sooner than RMRC reaches them, with the end-effector's direction within 1 deg."""

import math
import pathlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.control.null_space_saturation import sns
from wbc.geometry.rotations import exp_so3

ARM = [("a1", "0 0 1", "0.1 0 0.3", 2.8, 3.6), ("a2", "0 1 0", "0 0 0.1", 1.9, 3.6),
       ("a3", "0 0 1", "0 0 0.2", 2.8, 3.0), ("a4", "0 1 0", "0 0 0.2", 2.6, 3.0),
       ("a5", "0 0 1", "0 0 0.2", 2.8, 2.0), ("a6", "0 1 0", "0 0 0.18", 1.9, 2.0),
       ("a7", "0 0 1", "0 0 0.08", 2.8, 2.0)]
HOME = np.array([0.2, 0.0, 0.5, 0.0, 1.6, 0.0, 0.7, 0.0])        # lift [m], then the arm [rad]


def _link(name):
    return (f'<link name="{name}"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" '
            'ixz="0" iyz="0"/></inertial></link>')


def _urdf(lift_speed):
    s = ['<?xml version="1.0"?><robot name="lift_arm">', _link("root"), _link("torso"),
         '<joint name="lift" type="prismatic"><parent link="root"/><child link="torso"/><origin xyz="0 0 0.5"/>'
         f'<axis xyz="0 0 1"/><limit lower="0" upper="0.4" effort="500" velocity="{lift_speed}"/></joint>']
    prev = "torso"
    for name, axis, xyz, lim, speed in ARM:
        s.append(_link(name + "_link"))
        s.append(f'<joint name="{name}" type="revolute"><parent link="{prev}"/><child link="{name}_link"/>'
                 f'<origin xyz="{xyz}"/><axis xyz="{axis}"/><limit lower="{-lim}" upper="{lim}" effort="50" '
                 f'velocity="{speed}"/></joint>')
        prev = name + "_link"
    s.append(_link("tool") + f'<joint name="tool_fixed" type="fixed"><parent link="{prev}"/><child link="tool"/>'
             '<origin xyz="0 0 0.1"/></joint></robot>')
    return "".join(s)


@pytest.fixture(scope="module")
def lift_arm(tmp_path_factory):
    """A fixed torso lift at 0.01 m/s under a 7-joint arm (2-3.6 rad/s)."""
    path = pathlib.Path(tmp_path_factory.mktemp("lift_arm")) / "lift_arm.urdf"
    path.write_text(_urdf(0.01))
    return wbc.RobotModel.from_urdf(str(path), ee_frame="tool")


def _home(robot):
    q = robot.neutral()
    q[robot.arm_idx] = HOME
    return q


def _targets(robot, n, seed):
    rng = np.random.default_rng(seed)
    T0 = robot.fk(_home(robot))
    out = []
    for _ in range(n):
        d = rng.normal(size=3)
        T = T0.copy()
        T[:3, 3] += rng.uniform(0.05, 0.15) * d / np.linalg.norm(d)
        T[:3, :3] = exp_so3(rng.uniform(-0.2, 0.2, 3) / math.sqrt(3)) @ T0[:3, :3]
        out.append(T)
    return out


def _angle(a, b):
    return math.acos(max(-1.0, min(1.0, float(a @ b) / (np.linalg.norm(a) * np.linalg.norm(b)))))


def _rate(ctrl, q):
    """The pose task's rate r and Jacobian J at q for the controller's current target."""
    ft = ctrl.frame_task
    kin = ctrl.robot.kinematics(q)
    return ft.rate(ft.error(ctrl.robot, kin)).copy(), ft.jacobian(ctrl.robot, kin).copy()


# ------------------------------------------------------------------ the step itself
def test_inside_the_box_the_command_is_the_unscaled_one():
    rng = np.random.default_rng(0)
    J, xdot = rng.normal(size=(6, 9)), 0.1 * rng.normal(size=6)
    v, s, held = sns(J, xdot, -np.ones(9), np.ones(9))
    v_pinv = np.linalg.pinv(J) @ xdot
    assert np.abs(v_pinv).max() < 1.0 and s == 1.0 and not held.any()
    np.testing.assert_allclose(v, v_pinv, atol=1e-12)


def test_one_slow_input_is_held_and_the_rest_keep_the_direction():
    rng = np.random.default_rng(4)
    J, xdot = rng.normal(size=(6, 8)), rng.normal(size=6)
    v0 = np.linalg.pinv(J) @ xdot
    ub = np.full(8, 10.0)
    ub[0] = 0.05 * abs(v0[0])           # the slow input: 5 % of what the unscaled command asks of it
    lb = -ub
    v, s, held = sns(J, xdot, lb, ub)
    u = 1.0 / np.max(np.abs(v0) / ub)   # uniform scaling's scale
    assert u < 0.06 and s > 0.9 and s >= u
    assert held[0] == 1 and abs(abs(v[0]) - ub[0]) < 1e-12
    assert np.all(v >= lb - 1e-12) and np.all(v <= ub + 1e-12)
    assert _angle(J @ v, xdot) < 1e-6
    np.testing.assert_allclose(J @ v, s * xdot, atol=1e-9)


def test_locked_and_pinned_inputs_hold_their_value_and_the_null_velocity_stays_in_the_null_space():
    rng = np.random.default_rng(7)
    J, xdot = rng.normal(size=(6, 10)), 2.0 * rng.normal(size=6)
    lb, ub = -np.ones(10), np.ones(10)
    lb[3] = ub[3] = 0.0                 # locked
    lb[5] = ub[5] = 0.2                 # pinned by a damper pushing the joint off its limit
    vn = rng.normal(size=10)
    v, s, held = sns(J, xdot, lb, ub, w=rng.uniform(0.5, 2.0, 10), v_null=vn)
    assert s > 0 and held[3] == 2 and held[5] == 2 and v[3] == 0.0 and v[5] == 0.2
    np.testing.assert_allclose(J @ v, s * xdot, atol=1e-9)
    assert np.all(v >= lb - 1e-12) and np.all(v <= ub + 1e-12)


def test_an_input_that_may_not_be_held_caps_the_scale():
    rng = np.random.default_rng(4)
    J, xdot = rng.normal(size=(6, 8)), rng.normal(size=6)
    v0 = np.linalg.pinv(J) @ xdot
    ub = np.full(8, 10.0)
    ub[0] = 0.05 * abs(v0[0])
    holdable = np.ones(8, dtype=bool)
    holdable[0] = False
    v, s, held = sns(J, xdot, -ub, ub, holdable=holdable)
    assert s == pytest.approx(ub[0] / abs(v0[0])) and not held.any()


@settings(max_examples=150, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(6, 11), speed=st.floats(0.05, 5.0),
       null=st.booleans(), locked=st.booleans())
def test_bounds_hold_the_direction_is_kept_and_the_scale_is_at_least_uniforms(seed, n, speed, null, locked):
    rng = np.random.default_rng(seed)
    J, xdot = rng.normal(size=(6, n)), speed * rng.normal(size=6)
    ub, lb = rng.uniform(0.01, 2.0, n), -rng.uniform(0.01, 2.0, n)
    if locked and n > 6:
        lb[0] = ub[0] = 0.0
    w = rng.uniform(0.2, 5.0, n)
    vn = 0.3 * rng.normal(size=n) if null else np.zeros(n)
    v, s, held = sns(J, xdot, lb, ub, w=w, v_null=vn)
    free = lb < ub
    Jf, Wi = J[:, free], np.diag(1.0 / w[free])
    if np.linalg.matrix_rank(Jf) < 6:
        return
    v0 = np.zeros(n)
    v0[free] = Wi @ Jf.T @ np.linalg.solve(Jf @ Wi @ Jf.T, xdot)
    P = Wi @ Jf.T @ np.linalg.solve(Jf @ Wi @ Jf.T, Jf)
    v0[free] += vn[free] - P @ vn[free]                       # the unscaled command: task part + null part
    ratio = np.max(np.maximum(v0[free] / ub[free], v0[free] / lb[free]))
    uniform = min(1.0, 1.0 / ratio)
    assert 0.0 <= s <= 1.0
    assert s >= uniform - 1e-9, (s, uniform)
    assert np.all(v >= lb - 1e-10) and np.all(v <= ub + 1e-10)
    np.testing.assert_allclose(J @ v, s * xdot, atol=1e-8 * max(1.0, np.abs(xdot).max()))


# ------------------------------------------------------------------ the controller's default
def test_saturation_options_are_validated(lift_arm):
    assert wbc.QPController(lift_arm).saturation == "null_space"
    assert wbc.QPController(lift_arm, scale_to_limits=True).saturation == "uniform"
    assert wbc.QPController(lift_arm, scale_to_limits=False).saturation == "none"
    assert wbc.QPController(lift_arm, saturation="none", scale_to_limits=False).saturation == "none"
    with pytest.raises(wbc.ConfigError, match="null_space, uniform, none"):
        wbc.QPController(lift_arm, saturation="clip")
    with pytest.raises(wbc.ConfigError, match="contradicts"):
        wbc.QPController(lift_arm, saturation="null_space", scale_to_limits=True)
    ctrl = wbc.QPController(lift_arm)
    with pytest.raises(wbc.ConfigError, match="valid"):
        ctrl.saturation = "fast"
    ctrl.scale_to_limits = False
    assert ctrl.saturation == "none" and not ctrl.scale_to_limits


@pytest.mark.parametrize("fast_path", [True, False])
def test_with_one_slow_joint_the_command_keeps_the_tasks_direction(lift_arm, fast_path):
    """Local targets: the unscaled command asks the lift for more than 0.01 m/s; the default holds the lift at its
    limit, the arm makes up the rest, J v is parallel to the task's rate (1e-6 rad) at a scale at least uniform
    scaling's (which slows the whole command to the lift's speed)."""
    robot = lift_arm
    q = _home(robot)
    checked = 0
    for T in _targets(robot, 10, 1):
        ctrl = wbc.QPController(robot, fast_path=fast_path)
        uni = wbc.QPController(robot, fast_path=fast_path, saturation="uniform")
        assert (ctrl.fast_path is not None) == fast_path
        v = ctrl.velocity(q, T)
        uni.velocity(q, T)
        if uni.last_ratio <= 1.0:
            continue
        checked += 1
        r, J = _rate(ctrl, q)
        assert ctrl.status == "solved" and ctrl.last_stages == 2
        assert ctrl.last_scale >= 1.0 / uni.last_ratio
        assert _angle(J @ v, r) < 1e-6
        assert np.all(np.abs(v) <= robot.v_max * (1 + 1e-9))
        assert abs(v[0]) == pytest.approx(0.01, rel=1e-6)       # the lift at its limit
    assert checked >= 5


@pytest.mark.slow
def test_local_targets_are_reached_3x_sooner_than_rmrc_within_1_deg(lift_arm):
    """Ten seeded targets 5-15 cm away: the default reaches each (1 mm, 0.5 deg) at least 3x sooner than RMRC (which
    scales every input down to the lift's 0.01 m/s), and on every saturated tick the commanded end-effector velocity
    (J v's linear part) is within 1 deg of the task's."""
    robot = lift_arm
    dt = 0.002

    def reach(ctrl, T, seconds):
        q = _home(robot)
        worst = 0.0
        for k in range(int(seconds / dt)):
            Tq = robot.fk(q)
            if np.linalg.norm(Tq[:3, 3] - T[:3, 3]) < 1e-3 and wbc.geometry.rotations.rotation_angle(
                    Tq[:3, :3], T[:3, :3]) < math.radians(0.5):
                return k * dt, worst
            v = ctrl.velocity(q, T)
            if np.any(np.abs(v) >= robot.v_max * (1 - 1e-9)):
                r, J = _rate(ctrl, q) if isinstance(ctrl, wbc.QPController) else _rate(helper, q)
                worst = max(worst, _angle((J @ v)[:3], r[:3]))
            q = robot.integrate(q, v, dt)
        return math.inf, worst

    helper = wbc.QPController(robot)
    ratios = []
    for T in _targets(robot, 10, 0):
        t_qp, dev = reach(wbc.QPController(robot), T, 6.0)
        assert t_qp < 6.0 and math.degrees(dev) < 1.0, (t_qp, math.degrees(dev))
        helper.frame_task.set_target(T)
        t_rmrc, _ = reach(wbc.RMRC(robot), T, 3.0 * t_qp + 0.01)
        ratios.append(t_rmrc / t_qp)
        assert t_rmrc >= 3.0 * t_qp, (t_rmrc, t_qp)
