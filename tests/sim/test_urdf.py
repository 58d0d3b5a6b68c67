"""The URDF generated from the MJCF describes the same robot: kinematics, limits, and the committed copy is current."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest
from wbc.sim.paths import MOBILE_WAM_XML
from wbc.sim.urdf import MOBILE_WAM_URDF, urdf_from_mjcf

import wbc

BASE = ("base_x", "base_y", "base_yaw")
ARM = tuple(f"wam_j{i}" for i in range(1, 8))


def _pair(base):
    kw = {"base_joints": BASE, "base": base} if base else {"arm_joints": ARM}
    return (wbc.RobotModel.from_urdf(MOBILE_WAM_URDF, ee_frame="ee", **kw),
            wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, ee_frame="ee", **kw))


@pytest.mark.parametrize("base", ["differential", "holonomic", None])
def test_forward_kinematics_agree(base):
    urdf, mjcf = _pair(base)
    assert urdf.joint_names == mjcf.joint_names
    assert urdf.input_names == mjcf.input_names
    rng = np.random.default_rng(3)
    frames = ("ee", "flange") + (("stereo_center",) if base else ())
    worst = 0.0
    for _ in range(100):
        q = mjcf.random_configuration(rng)
        for frame in frames:
            worst = max(worst, float(np.abs(urdf.fk(q, frame) - mjcf.fk(q, frame)).max()))
    assert worst < 1e-9


def test_forward_kinematics_agree_with_mujoco():
    """The generated URDF against MuJoCo itself (not only Pinocchio's MJCF reader), every joint moving."""
    import mujoco
    import pinocchio as pin

    m = mujoco.MjModel.from_xml_path(MOBILE_WAM_XML)
    d = mujoco.MjData(m)
    pm = pin.buildModelFromUrdf(MOBILE_WAM_URDF)
    pd = pm.createData()
    rng = np.random.default_rng(4)
    for _ in range(20):
        qm = np.zeros(m.nq)
        for j in range(m.njnt):
            lo, hi = m.jnt_range[j] if m.jnt_limited[j] else (-1.0, 1.0)
            qm[m.jnt_qposadr[j]] = rng.uniform(lo, hi)
        d.qpos[:] = qm
        mujoco.mj_kinematics(m, d)
        qp = np.zeros(pm.nq)
        for j in range(m.njnt):
            qp[pm.idx_qs[pm.getJointId(m.joint(j).name)]] = qm[m.jnt_qposadr[j]]
        pin.framesForwardKinematics(pm, pd, qp)
        for site in ("ee", "flange", "stereo_center", "base_center"):
            T = pd.oMf[pm.getFrameId(site)]
            np.testing.assert_allclose(T.translation, d.site(site).xpos, atol=1e-9)
            np.testing.assert_allclose(T.rotation, d.site(site).xmat.reshape(3, 3), atol=1e-9)


@pytest.mark.parametrize("base", ["differential", "holonomic", None])
def test_limits_agree(base):
    urdf, mjcf = _pair(base)
    np.testing.assert_array_equal(urdf.v_max, mjcf.v_max)
    np.testing.assert_array_equal(urdf.q_min, mjcf.q_min)
    np.testing.assert_array_equal(urdf.q_max, mjcf.q_max)
    np.testing.assert_array_equal(urdf.tau_max, mjcf.tau_max)
    assert np.all(np.isfinite(urdf.v_max))


def test_committed_urdf_is_current():
    assert pathlib.Path(MOBILE_WAM_URDF).read_text() == urdf_from_mjcf(MOBILE_WAM_XML), \
        "sim/assets/mobile_wam.urdf is stale: regenerate it with `python -m wbc.sim.urdf`"


def test_placo_loads_it():
    import placo

    robot = placo.RobotWrapper(MOBILE_WAM_URDF)
    assert set(BASE + ARM) <= set(robot.joint_names())
    for frame in ("ee", "flange", "stereo_center"):
        assert frame in robot.frame_names()


def test_masses_agree():
    import mujoco
    import pinocchio as pin

    m = mujoco.MjModel.from_xml_path(MOBILE_WAM_XML)
    pm = pin.buildModelFromUrdf(MOBILE_WAM_URDF)
    assert sum(inertia.mass for inertia in pm.inertias) == pytest.approx(float(m.body_mass.sum()), rel=1e-12)


def test_multi_joint_body_and_anchor(tmp_path):
    """A body with two joints and an off-origin hinge anchor exports to the same kinematics as MuJoCo's."""
    import mujoco
    import pinocchio as pin

    xml = """<mujoco><worldbody>
      <body name="b" pos="0.1 0.2 0.3" quat="0.9 0.1 0.3 0.2">
        <joint name="s" type="slide" axis="0 1 1"/>
        <joint name="h" type="hinge" axis="1 0 0" pos="0.05 -0.02 0.1" range="-1 1"/>
        <geom type="sphere" size="0.1"/>
        <body name="c" pos="0 0 0.4"><joint name="h2" type="hinge" axis="0 1 0" pos="0 0.1 0"/>
          <geom type="capsule" size="0.02 0.1"/><site name="tip" pos="0.1 0 0.2"/></body>
      </body></worldbody></mujoco>"""
    path = tmp_path / "two.xml"
    path.write_text(xml)
    urdf = tmp_path / "two.urdf"
    urdf.write_text(urdf_from_mjcf(path))
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    pm = pin.buildModelFromUrdf(str(urdf))
    pd = pm.createData()
    rng = np.random.default_rng(5)
    for _ in range(10):
        d.qpos[:] = rng.uniform(-1, 1, m.nq)
        mujoco.mj_kinematics(m, d)
        qp = np.zeros(pm.nq)
        for j in range(m.njnt):
            qp[pm.idx_qs[pm.getJointId(m.joint(j).name)]] = d.qpos[m.jnt_qposadr[j]]
        pin.framesForwardKinematics(pm, pd, qp)
        T = pd.oMf[pm.getFrameId("tip")]
        np.testing.assert_allclose(T.translation, d.site("tip").xpos, atol=1e-9)
        np.testing.assert_allclose(T.rotation, d.site("tip").xmat.reshape(3, 3), atol=1e-9)


def test_unsupported_joint_raises(tmp_path):
    path = tmp_path / "ball.xml"
    path.write_text('<mujoco><worldbody><body name="b"><joint name="j" type="ball"/><geom type="sphere" size="0.1"/>'
                    "</body></worldbody></mujoco>")
    with pytest.raises(wbc.ModelError, match="hinge and slide"):
        urdf_from_mjcf(path)


def test_missing_file_raises(tmp_path):
    with pytest.raises(wbc.ModelError):
        urdf_from_mjcf(tmp_path / "nope.xml")
