"""Robot descriptions that RobotModel reads right or refuses: small URDF/MJCF files written inline to tmp_path.

Each defect is shown first (Pinocchio's raw reading is wrong, or a bad case is detected) so that no test passes by
accident, then shown absent in RobotModel.
"""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from wbc.constraints import JointLimitDamper
from wbc.constraints.constraint import TickContext
from wbc.sim.paths import MOBILE_WAM_XML

import wbc
import wbc.model.description as desc
import wbc.model.mjcf_check as mjcf_check
from wbc.geometry.pose_error import check_target
from wbc.model.mjcf_reference import MjcfReference

BASE = ("base_x", "base_y", "base_yaw")


def _write(tmp_path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _mj_poses(path: str, q: dict[str, float]) -> tuple[mujoco.MjModel, mujoco.MjData]:
    m = mujoco.MjModel.from_xml_path(path)
    d = mujoco.MjData(m)
    for name, value in q.items():
        d.qpos[m.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(m, d)
    return m, d


def _mj_T(d: mujoco.MjData, kind: str, name: str) -> np.ndarray:
    obj = d.site(name) if kind == "site" else d.body(name)
    T = np.eye(4)
    T[:3, :3] = np.asarray(obj.xmat).reshape(3, 3)
    T[:3, 3] = obj.xpos
    return T


# ---------------------------------------------------------------- MJCF: a rotated, offset root body without a joint

_VEL = "".join(f'<numeric name="velocity_limit:j{i}" data="1.5"/>' for i in (1, 2, 3))


def _turned_arm(orientation: str, angle: str = "radian") -> str:
    """A 3-joint arm whose jointless base body is offset and turned (``orientation``) under <worldbody>."""
    return f"""<mujoco model="turned_arm">
  <compiler angle="{angle}"/>
  <custom>{_VEL}</custom>
  <worldbody>
    <body name="base" pos="0.4 -0.3 0.2" {orientation}>
      <geom type="cylinder" size="0.06 0.05" mass="2"/>
      <body name="mount" pos="0 0 0.05" quat="0.98877108 0.14943813 0 0">
        <site name="mount_site" pos="0.05 0 0"/>
        <body name="link1" pos="0 0 0.1">
          <joint name="j1" type="hinge" axis="0 0 1" range="-2.5 2.5"/>
          <geom type="sphere" size="0.04" mass="1"/>
          <body name="link2" pos="0 0 0.1" quat="0.9238795 0.3826834 0 0">
            <joint name="j2" type="hinge" axis="0 1 0" range="-2 2"/>
            <geom type="sphere" size="0.04" mass="1"/>
            <body name="link3" pos="0.3 0 0">
              <joint name="j3" type="hinge" axis="0 1 0" range="-2 2"/>
              <geom type="sphere" size="0.04" mass="1"/>
              <site name="tip" pos="0.25 0 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>"""


TURNS = {   # 90 deg about z, written four ways, and a general unnormalised quaternion
    "quat": ('quat="0.70710678 0 0 0.70710678"', "radian"),
    "euler_degrees": ('euler="0 0 90"', "degree"),
    "axisangle": ('axisangle="0 0 1 1.5707963268"', "radian"),
    "xyaxes": ('xyaxes="0 1 0 -1 0 0"', "radian"),
    "general_quat": ('quat="2 0.5 0.3 1"', "radian"),
}


@pytest.mark.parametrize("turn", sorted(TURNS))
def test_turned_root_body_gets_mujocos_kinematics(tmp_path, turn):
    path = _write(tmp_path, "arm.xml", _turned_arm(*TURNS[turn]))
    robot = wbc.RobotModel.from_mjcf(path, ee_frame="tip")
    raw = pin.buildModelFromMJCF(path)
    raw_data = raw.createData()
    rng = np.random.default_rng(7)
    worst_raw = worst = 0.0
    for _ in range(20):
        q = rng.uniform(-1.5, 1.5, 3)
        _, d = _mj_poses(path, dict(zip(robot.joint_names, q, strict=True)))
        pin.framesForwardKinematics(raw, raw_data, q)
        worst_raw = max(worst_raw, float(np.abs(raw_data.oMf[raw.getFrameId("tip")].homogeneous
                                                - _mj_T(d, "site", "tip")).max()))
        for kind, name in (("site", "tip"), ("site", "mount_site"), ("body", "base"), ("body", "mount"),
                           ("body", "link1"), ("body", "link3")):
            worst = max(worst, float(np.abs(robot.fk(q, frame=name) - _mj_T(d, kind, name)).max()))
    assert worst_raw > 0.1          # Pinocchio's own reading is off: the test sees the defect
    assert worst < 1e-9


def test_load_time_check_refuses_and_names_the_frame(tmp_path, monkeypatch):
    """With the correction withheld (a reference that reports no root placement), the check refuses the model."""
    path = _write(tmp_path, "arm.xml", _turned_arm(*TURNS["quat"]))

    class Uncorrected(MjcfReference):
        def __init__(self, p):
            super().__init__(p)
            self.root_placements = {}

    monkeypatch.setattr(mjcf_check, "_MJCF_REFERENCE", Uncorrected)
    with pytest.raises(wbc.ModelError) as info:
        wbc.RobotModel.from_mjcf(path, ee_frame="tip")
    msg = str(info.value)
    assert "MuJoCo" in msg and "neutral" in msg
    assert "'tip'" in msg or "'link3'" in msg or "'link2'" in msg
    assert " m and 90 deg away" in msg


def test_unchecked_load_warns(tmp_path, monkeypatch):
    path = _write(tmp_path, "arm.xml", _turned_arm(*TURNS["quat"]))
    monkeypatch.setattr(mjcf_check, "_MJCF_REFERENCE", None)
    with pytest.warns(wbc.ModelWarning, match="unchecked"):
        wbc.RobotModel.from_mjcf(path, ee_frame="tip")


_FRAMED = """<mujoco model="framed">
  <worldbody>
    <body name="l1">
      <joint name="j1" type="hinge" axis="0 0 1"/>
      <geom type="sphere" size="0.04" mass="1"/>
      <frame pos="0 0 0.2">
        <body name="l2">
          <joint name="j2" type="hinge" axis="0 1 0"/>
          <geom type="sphere" size="0.04" mass="1"/>
          <site name="tip" pos="0.2 0 0"/>
        </body>
      </frame>
    </body>
    {extra}
  </worldbody>
</mujoco>"""


@pytest.mark.parametrize(("extra", "dropped", "cause"), [
    ("", "j2", "<frame>"),
    ('<body name="other" pos="1 0 0"><joint name="k1" type="slide" axis="1 0 0"/>'
     '<geom type="sphere" size="0.04" mass="1"/></body>', "k1", "'other'"),
])
def test_joints_pinocchio_dropped_are_reported(tmp_path, extra, dropped, cause):
    path = _write(tmp_path, "framed.xml", _FRAMED.format(extra=extra))
    assert dropped not in list(pin.buildModelFromMJCF(path).names)     # the reader does drop it
    with pytest.raises(wbc.ModelError) as info:
        wbc.RobotModel.from_mjcf(path, ee_frame="l1")
    msg = str(info.value)
    assert repr(dropped) in msg and cause in msg


@pytest.mark.parametrize("base", ["differential", "holonomic", None])
def test_shipped_mobile_wam_loads_checked_and_without_warnings(base):
    kw = {"base_joints": BASE, "base": base} if base else {"arm_joints": [f"wam_j{i}" for i in range(1, 8)]}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robot = wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, ee_frame="ee", **kw)
    assert robot.nq == (10 if base else 7)
    # the check ran on it and found it in agreement (and the reference does see its joints)
    model = pin.buildModelFromMJCF(MOBILE_WAM_XML)
    ref = MjcfReference(MOBILE_WAM_XML)
    assert len(ref.joint_names) == 12
    assert mjcf_check._check_against_reference(model, ref, MOBILE_WAM_XML) < 1e-12


# ---------------------------------------------------------------- unbounded revolute joints

_CONTINUOUS = """<?xml version="1.0"?>
<robot name="continuous">
  <link name="root"/>
  <link name="a"><inertial><origin xyz="0.1 0 0"/><mass value="1.5"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="b"><inertial><mass value="2"/><inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <link name="c"><inertial><mass value="0.5"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <link name="tool"/>
  <joint name="ja" type="continuous"><parent link="root"/><child link="a"/><origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/>
    <axis xyz="0 0 1"/><limit effort="7" velocity="2"/></joint>
  <joint name="jb" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="5" velocity="1.5"/></joint>
  <joint name="jc" type="continuous"><parent link="b"/><child link="c"/><origin xyz="0.25 0 0"/>
    <axis xyz="0.6 0 0.8"/><limit effort="3" velocity="3"/></joint>
  <joint name="tool_fixed" type="fixed"><parent link="c"/><child link="tool"/><origin xyz="0.1 0.02 0"/></joint>
</robot>"""


def test_continuous_joints_become_one_angle(tmp_path):
    path = _write(tmp_path, "continuous.urdf", _CONTINUOUS)
    raw = pin.buildModelFromUrdf(path)
    assert raw.nq == 5 and raw.nv == 3            # Pinocchio's (cos, sin) pairs
    robot = wbc.RobotModel.from_urdf(path, ee_frame="tool")
    assert (robot.nq, robot.nv) == (3, 3)
    assert robot.joint_names == ("ja", "jb", "jc")
    np.testing.assert_array_equal(robot.q_min, [-np.inf, -1.5, -np.inf])
    np.testing.assert_array_equal(robot.q_max, [np.inf, 1.5, np.inf])
    np.testing.assert_array_equal(robot.v_max, [2.0, 1.5, 3.0])
    np.testing.assert_array_equal(robot.tau_max, [7.0, 5.0, 3.0])
    m = robot.model
    for j in range(1, raw.njoints):
        assert m.names[j] == raw.names[j]
        assert m.jointPlacements[j].isApprox(raw.jointPlacements[j])
        assert m.inertias[j].isApprox(raw.inertias[j])
    assert [(f.name, f.type) for f in m.frames] == [(f.name, f.type) for f in raw.frames]
    raw_data = raw.createData()
    rng = np.random.default_rng(1)
    for _ in range(10):
        q = np.array([rng.uniform(-6, 6), rng.uniform(-1.5, 1.5), rng.uniform(-6, 6)])
        q_raw = np.array([math.cos(q[0]), math.sin(q[0]), q[1], math.cos(q[2]), math.sin(q[2])])
        pin.framesForwardKinematics(raw, raw_data, q_raw)
        for name in ("tool", "b", "c"):
            T_raw = raw_data.oMf[raw.getFrameId(name, pin.FrameType.BODY)].homogeneous
            np.testing.assert_allclose(robot.fk(q, frame=name), T_raw, atol=1e-12)


def test_unbounded_joints_sample_and_rest_finitely(tmp_path):
    robot = wbc.RobotModel.from_urdf(_write(tmp_path, "continuous.urdf", _CONTINUOUS), ee_frame="tool")
    np.testing.assert_array_equal(robot.neutral(), np.zeros(3))
    rng = np.random.default_rng(0)
    draws = np.array([robot.random_configuration(rng, margin=0.1) for _ in range(300)])
    assert np.all(np.isfinite(draws))
    unbounded = draws[:, [0, 2]]
    assert np.all(np.abs(unbounded) <= math.pi) and unbounded.max() - unbounded.min() > 5.0
    assert np.all(np.abs(draws[:, 1]) <= 1.4)
    np.testing.assert_array_equal(robot.random_configuration(5), robot.random_configuration(5))   # a seed works


def test_unbounded_mjcf_hinge_and_huge_urdf_limits_are_infinite(tmp_path):
    mjcf = _turned_arm(*TURNS["quat"]).replace('<joint name="j3" type="hinge" axis="0 1 0" range="-2 2"/>',
                                               '<joint name="j3" type="hinge" axis="0 1 0"/>')
    robot = wbc.RobotModel.from_mjcf(_write(tmp_path, "arm.xml", mjcf), ee_frame="tip")
    assert robot.q_max[2] == np.inf and robot.q_min[2] == -np.inf and np.isfinite(robot.q_max[1])
    huge = _CONTINUOUS.replace('lower="-1.5" upper="1.5"', 'lower="-1e308" upper="1e305"')
    robot = wbc.RobotModel.from_urdf(_write(tmp_path, "huge.urdf", huge), ee_frame="tool")
    assert robot.q_min[1] == -np.inf and robot.q_max[1] == np.inf
    assert np.all(np.isfinite(robot.random_configuration(np.random.default_rng(2))))


def test_joint_limit_damper_ignores_unbounded_joints(tmp_path):
    robot = wbc.RobotModel.from_urdf(_write(tmp_path, "continuous.urdf", _CONTINUOUS), ee_frame="tool")
    damper = JointLimitDamper()
    ctx = TickContext(dt=0.002, v_prev=np.zeros(robot.nv))
    near = np.array([0.0, 1.45, 0.0])        # jb 5 cm from its limit: the damper acts on it (it can detect)
    con = damper.compute(robot, robot.kinematics(near), ctx)
    assert not con.inactive and list(con.ub_idx) == [1]
    far = np.array([1e4, 0.0, -1e4])          # unbounded joints far from zero: nothing to do
    assert damper.compute(robot, robot.kinematics(far), ctx).inactive


@pytest.mark.parametrize("controller", ["RMRC", "QPController"])
def test_controllers_run_on_unbounded_joints(tmp_path, controller):
    robot = wbc.RobotModel.from_urdf(_write(tmp_path, "continuous.urdf", _CONTINUOUS), ee_frame="tool")
    q = np.array([3.0, 0.4, -2.5])
    target = robot.fk(np.array([3.3, 0.5, -2.2]))
    ctrl = getattr(wbc, controller)(robot, dt=0.002)
    start = np.linalg.norm(robot.fk(q)[:3, 3] - target[:3, 3])
    assert start > 0.01
    for _ in range(200):
        v = ctrl.velocity(q, target)
        assert v.shape == (3,) and np.all(np.isfinite(v)) and np.all(np.abs(v) <= robot.v_max + 1e-9)
        q = robot.integrate(q, v, 0.002)
    assert np.linalg.norm(robot.fk(q)[:3, 3] - target[:3, 3]) < 0.5 * start


# ---------------------------------------------------------------- composite joints (several joints in one body)

_ONE_BODY_BASE = """<mujoco model="one_body_base">
  <custom><numeric name="velocity_limit:bx" data="0.5"/><numeric name="velocity_limit:by" data="0.5"/>
    <numeric name="velocity_limit:byaw" data="1"/><numeric name="velocity_limit:j1" data="1"/>
    <numeric name="velocity_limit:j2" data="1"/></custom>
  <worldbody>
    <body name="cart" pos="0 0 0.1">
      <joint name="bx" type="slide" axis="1 0 0"/>
      <joint name="by" type="slide" axis="0 1 0"/>
      <joint name="byaw" type="hinge" axis="0 0 1"/>
      <geom type="box" size="0.2 0.2 0.05" mass="10"/>
      <body name="l1" pos="0.1 0 0.2">
        <joint name="j1" type="hinge" axis="0 0 1" range="-2 2"/>
        <geom type="sphere" size="0.03" mass="1"/>
        <body name="l2" pos="0 0 0.2">
          <joint name="j2" type="hinge" axis="0 1 0" range="-2 2"/>
          <geom type="sphere" size="0.03" mass="1"/>
          <site name="tip" pos="0.3 0 0"/>
        </body>
      </body>
      {ptu}
    </body>
  </worldbody>
</mujoco>"""


@pytest.mark.parametrize("kw", [
    {"base_joints": ("bx", "by", "byaw"), "base": "differential"},
    {},                                        # the composite carries the end-effector (default arm joints)
    {"arm_joints": ["j1", "j2"]},
    {"arm_joints": ["j1", "j2", "Composite_bx"]},
])
def test_planar_base_in_one_body_is_refused_with_the_fix(tmp_path, kw):
    path = _write(tmp_path, "base.xml", _ONE_BODY_BASE.format(ptu=""))
    assert "JointModelComposite" in pin.buildModelFromMJCF(path).joints[1].shortname()   # what Pinocchio makes
    with pytest.raises(wbc.ModelError) as info:
        wbc.RobotModel.from_mjcf(path, ee_frame="tip", **kw)
    msg = str(info.value)
    assert "'cart'" in msg and "'bx', 'by', 'byaw'" in msg and "composite" in msg
    assert "body of its own, nested" in msg and '<joint name="by" .../>' in msg
    assert "JointModel" not in msg


def test_a_composite_off_the_chain_is_locked_and_checked(tmp_path):
    """A two-joint pan-tilt in one body, not carrying the end-effector: the model loads (the check moves it too)."""
    ptu = ('<body name="ptu" pos="0 0.1 0.3"><joint name="pan" type="hinge" axis="0 0 1" range="-1 1"/>'
           '<joint name="tilt" type="hinge" axis="0 1 0" range="-1 1"/><geom type="sphere" size="0.02" mass="0.2"/>'
           '<site name="cam" pos="0.05 0 0"/></body>')
    text = _ONE_BODY_BASE.format(ptu=ptu)
    text = text.replace('<joint name="bx" type="slide" axis="1 0 0"/>\n      <joint name="by" type="slide" '
                        'axis="0 1 0"/>\n      <joint name="byaw" type="hinge" axis="0 0 1"/>', "")
    path = _write(tmp_path, "ptu.xml", text)
    robot = wbc.RobotModel.from_mjcf(path, ee_frame="tip")
    assert robot.joint_names == ("j1", "j2")
    # the check compares the pan-tilt too: a wrong reading of it would be caught
    model, ref = pin.buildModelFromMJCF(path), MjcfReference(path)
    assert mjcf_check._place_root_bodies(model, ref.root_placements) == ["cart"]
    assert mjcf_check._check_against_reference(model, ref, path) < 1e-12
    ref.body_joints = {**ref.body_joints, "ptu": ("tilt", "pan")}      # a wrong idea of which coordinate is which
    with pytest.raises(wbc.ModelError, match="'cam'"):
        mjcf_check._check_against_reference(model, ref, path)


# ---------------------------------------------------------------- base joints by meaning

_CART = """<?xml version="1.0"?>
<robot name="cart">
  <link name="world"/><link name="s1"/><link name="s2"/><link name="cart"/>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <link name="tool"/>
  <joint name="{j1}" type="{t1}"><parent link="world"/><child link="s1"/><axis xyz="{a1}"/>
    <limit lower="-10" upper="10" effort="100" velocity="1"/></joint>
  <joint name="{j2}" type="{t2}"><parent link="s1"/><child link="s2"/><axis xyz="{a2}"/>
    <limit lower="-10" upper="10" effort="100" velocity="1"/></joint>
  <joint name="{j3}" type="{t3}"><parent link="s2"/><child link="cart"/><axis xyz="{a3}"/>
    <limit lower="-10" upper="10" effort="100" velocity="1"/></joint>
  <joint name="j1" type="revolute"><parent link="cart"/><child link="l1"/><origin xyz="0.1 0 0.4"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
  <joint name="tool_fixed" type="fixed"><parent link="l1"/><child link="tool"/><origin xyz="0.3 0 0"/></joint>
</robot>"""
_PLAIN = {"j1": "base_x", "t1": "prismatic", "a1": "1 0 0", "j2": "base_y", "t2": "prismatic", "a2": "0 1 0",
          "j3": "base_yaw", "t3": "revolute", "a3": "0 0 1"}


def _cart(tmp_path, **changes) -> str:
    return _write(tmp_path, "cart.urdf", _CART.format(**{**_PLAIN, **changes}))


def test_base_joints_in_the_right_order_load(tmp_path):
    robot = wbc.RobotModel.from_urdf(_cart(tmp_path), ee_frame="tool", base_joints=BASE, base="holonomic")
    assert robot.nv == 4


@pytest.mark.parametrize(("base_joints", "says"), [
    (("base_y", "base_x", "base_yaw"), ["'base_y' slides along world +y", "base_joints=('base_x', 'base_y', "
                                        "'base_yaw')"]),
    (("base_yaw", "base_x", "base_y"), ["'base_yaw' turns about world +z", "base_joints=('base_x', 'base_y', "
                                        "'base_yaw')"]),
    (("base_x", "base_x", "base_yaw"), ["'base_x' more than once", "'base_x' slides along world +x"]),
])
def test_swapped_or_repeated_base_joints_are_refused(tmp_path, base_joints, says):
    with pytest.raises(wbc.ModelError) as info:
        wbc.RobotModel.from_urdf(_cart(tmp_path), ee_frame="tool", base_joints=base_joints, base="holonomic")
    for text in says:
        assert text in str(info.value)


@pytest.mark.parametrize(("changes", "says"), [
    ({"a1": "-1 0 0"}, "'base_x' slides along world -x"),
    ({"a2": "0 0 1"}, "'base_y' slides along world +z"),
    ({"a3": "0 1 0"}, "'base_yaw' turns about world +y"),
    # the yaw first, then the slides: right at yaw 0, wrong once the yaw turns
    ({"j1": "base_yaw", "t1": "revolute", "a1": "0 0 1", "j3": "base_x", "t3": "prismatic", "a3": "1 0 0"},
     "with 'base_yaw' turned by 1 rad 'base_x' slides along world (0.54, 0.841, 0)"),
])
def test_base_joints_that_mean_something_else_are_refused(tmp_path, changes, says):
    path = _cart(tmp_path, **changes)
    with pytest.raises(wbc.ModelError) as info:
        wbc.RobotModel.from_urdf(path, ee_frame="tool", base_joints=BASE, base="differential")
    assert says in str(info.value)


# ---------------------------------------------------------------- frames, inputs, targets

_SAME_NAME = _CONTINUOUS.replace('<joint name="jb"', '<joint name="b"')


def test_ee_frame_shared_by_a_link_and_a_joint_is_the_link(tmp_path):
    path = _write(tmp_path, "same.urdf", _SAME_NAME)
    raw = pin.buildModelFromUrdf(path)
    with pytest.raises(ValueError):      # Pinocchio cannot tell them apart by name alone
        raw.getFrameId("b")
    robot = wbc.RobotModel.from_urdf(path, ee_frame="b")
    assert robot.model.frames[robot.ee_frame_id].type == pin.FrameType.BODY
    assert robot.joint_names == ("ja", "b")       # the arm is the link's chain (jc is locked)
    q = np.array([0.3, 0.7])
    raw_data = raw.createData()
    pin.framesForwardKinematics(raw, raw_data, np.array([math.cos(0.3), math.sin(0.3), 0.7, 1.0, 0.0]))
    link = raw_data.oMf[raw.getFrameId("b", pin.FrameType.BODY)].homogeneous
    np.testing.assert_allclose(robot.fk(q), link, atol=1e-12)
    np.testing.assert_allclose(robot.fk(q, frame="b"), link, atol=1e-12)


@pytest.mark.parametrize(("ee", "kw", "says"), [
    ("root", {}, "fixed to the world"),
    ("universe", {}, "fixed to the world"),
    ("a", {"arm_joints": ["jc"]}, "none of the joints kept (jc) moves it"),
])
def test_ee_frame_that_nothing_moves_is_refused(tmp_path, ee, kw, says):
    with pytest.raises(wbc.ModelError) as info:
        wbc.RobotModel.from_urdf(_write(tmp_path, "c.urdf", _CONTINUOUS), ee_frame=ee, **kw)
    assert says in str(info.value) and "tool" in str(info.value)      # and it suggests a frame that moves


@pytest.mark.parametrize(("q", "v", "dt", "says"), [
    ([0.0, np.nan, 0.0], [0.0, 0.0, 0.0], 0.01, "q is not finite"),
    ([0.0, 0.0], [0.0, 0.0, 0.0], 0.01, "shapes"),
    ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.0, "dt"),
    ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], -0.01, "dt"),
    ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], np.inf, "dt"),
    ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], np.nan, "dt"),
    ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], "fast", "numbers"),
])
def test_integrate_validates_q_and_dt(tmp_path, q, v, dt, says):
    robot = wbc.RobotModel.from_urdf(_write(tmp_path, "c.urdf", _CONTINUOUS), ee_frame="tool")
    np.testing.assert_allclose(robot.integrate(np.zeros(3), np.ones(3), 0.5), 0.5 * np.ones(3))
    with pytest.raises(wbc.TargetError, match=says):
        robot.integrate(np.array(q), np.array(v), dt)


@pytest.mark.parametrize("bottom", [[0.0, 0.0, 0.0, 2.0], [0.1, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]])
def test_target_with_a_wrong_bottom_row_is_refused(tmp_path, bottom):
    T = np.eye(4)
    T[:3, 3] = [0.3, 0.1, 0.4]
    assert check_target(T) is not None
    T[3] = bottom
    with pytest.raises(wbc.TargetError, match="bottom row"):
        check_target(T)
    robot = wbc.RobotModel.from_urdf(_write(tmp_path, "c.urdf", _CONTINUOUS), ee_frame="tool")
    for ctrl in (wbc.RMRC(robot, dt=0.002), wbc.QPController(robot, dt=0.002)):
        with pytest.raises(wbc.TargetError, match="bottom row"):
            ctrl.velocity(np.zeros(3), T)


# ---------------------------------------------------------------- velocity limits the description does not state

_NO_VELOCITY = (_CONTINUOUS.replace('<limit effort="7" velocity="2"/>', "")
                .replace('effort="5" velocity="1.5"', 'effort="5" velocity="0"'))


def test_missing_velocity_limits_get_defaults_and_one_warning(tmp_path):
    path = _write(tmp_path, "nov.urdf", _NO_VELOCITY)
    with pytest.warns(wbc.ModelWarning) as record:
        robot = wbc.RobotModel.from_urdf(path, ee_frame="tool")
    assert len(record) == 1
    msg = str(record[0].message)
    assert "'ja'" in msg and "'jb'" in msg and "'jc'" not in msg and "1.0 rad/s" in msg
    np.testing.assert_array_equal(robot.v_max, [desc.DEFAULT_REVOLUTE_VELOCITY, desc.DEFAULT_REVOLUTE_VELOCITY, 3.0])
    assert np.all(np.isfinite(robot.v_max))


def test_explicit_velocity_limits_silence_the_warning(tmp_path):
    path = _write(tmp_path, "nov.urdf", _NO_VELOCITY)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robot = wbc.RobotModel.from_urdf(path, ee_frame="tool", velocity_limits={"ja": 0.8, "jb": 0.6})
    np.testing.assert_array_equal(robot.v_max, [0.8, 0.6, 3.0])
    with pytest.warns(wbc.ModelWarning) as record:
        wbc.RobotModel.from_urdf(path, ee_frame="tool", velocity_limits={"ja": 0.8})
    assert len(record) == 1 and "'jb'" in str(record[0].message) and "'ja'" not in str(record[0].message)


def test_prismatic_default_and_mjcf_without_numerics(tmp_path):
    text = _CART.format(**_PLAIN).replace('effort="100" velocity="1"', 'effort="100" velocity="0"')
    with pytest.warns(wbc.ModelWarning, match="'base_x', 'base_yaw'"):
        robot = wbc.RobotModel.from_urdf(_write(tmp_path, "cart0.urdf", text), ee_frame="tool", base_joints=BASE,
                                         base="differential")
    np.testing.assert_array_equal(robot.v_max[:2], [desc.DEFAULT_PRISMATIC_VELOCITY, desc.DEFAULT_REVOLUTE_VELOCITY])
    mjcf = _turned_arm(*TURNS["quat"]).replace(_VEL, "")
    with pytest.warns(wbc.ModelWarning, match="'j1', 'j2', 'j3'"):
        wbc.RobotModel.from_mjcf(_write(tmp_path, "arm.xml", mjcf), ee_frame="tip")


@pytest.mark.parametrize(("limits", "says"), [({"ja": 0.0}, "positive"), ({"ja": -1.0}, "positive"),
                                              ({"ja": float("nan")}, "positive"), ({"jz": 1.0}, "valid joints")])
def test_bad_explicit_velocity_limits_are_refused(tmp_path, limits, says):
    with pytest.raises(wbc.ModelError, match=says):
        wbc.RobotModel.from_urdf(_write(tmp_path, "c.urdf", _CONTINUOUS), ee_frame="tool", velocity_limits=limits)


def test_model_warning_is_exported():
    assert "ModelWarning" in wbc.__all__ and issubclass(wbc.ModelWarning, UserWarning)
    assert callable(wbc.model.robot_model.set_mjcf_reference)


@pytest.mark.subprocess
def test_import_wbc_stays_free_of_mujoco_until_an_mjcf_is_loaded(tmp_path):
    code = ("import sys, wbc; assert 'mujoco' not in sys.modules, 'import wbc imported mujoco'; "
            f"wbc.RobotModel.from_mjcf({MOBILE_WAM_XML!r}, ee_frame='ee', arm_joints=['wam_j1', 'wam_j2']); "
            "assert 'mujoco' in sys.modules, 'the MJCF was not checked against MuJoCo'")
    # run outside the checkout, so that the installed package (not the source folder) is imported
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert done.returncode == 0, done.stderr


def test_a_urdf_planar_joint_is_refused_in_plain_words(tmp_path):
    planar = _CART.format(**{**_PLAIN, "t1": "planar"})
    with pytest.raises(wbc.ModelError) as info:
        wbc.RobotModel.from_urdf(_write(tmp_path, "planar.urdf", planar), ee_frame="tool")
    msg = str(info.value)
    assert "'base_x' is a planar joint" in msg and "three joints" in msg and "JointModel" not in msg
