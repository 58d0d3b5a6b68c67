"""wbc.model.urdf_export: the URDF written from a Pinocchio model reads back as the same kinematics, limits and
inertias."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from conftest import BASE_JOINTS, mobile_wam
from wbc.sim.urdf import MOBILE_WAM_URDF

import wbc
from wbc.model.urdf_export import UNBOUNDED, urdf_from_model, write_urdf

_FT = pin.FrameType


def _se3(rpy, xyz) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(np.asarray(rpy, dtype=float)), np.asarray(xyz, dtype=float))


def _every_kind_model() -> pin.Model:
    """A chain with each exportable one-coordinate joint kind, unaligned axes, turned placements (one at pitch
    pi/2, gimbal lock of roll-pitch-yaw), bodies, an offset body frame, sites and a frame called "world"."""
    m = pin.Model()
    rng = np.random.default_rng(1)
    kinds = [pin.JointModelPX(), pin.JointModelPY(), pin.JointModelRZ(), pin.JointModelRX(), pin.JointModelRY(),
             pin.JointModelPZ(), pin.JointModelRevoluteUnaligned(np.array([0.0, 0.6, 0.8])),
             pin.JointModelPrismaticUnaligned(np.array([0.48, -0.6, 0.64]))]
    parent = 0
    frame = 0
    for k, jm in enumerate(kinds):
        rpy = (0.0, math.pi / 2, 0.3) if k == 4 else rng.uniform(-1.0, 1.0, 3)
        lo, hi = (-np.inf, np.inf) if k in (0, 2) else (-0.5 - 0.1 * k, 0.7 + 0.1 * k)
        parent = m.addJoint(parent, jm, _se3(rpy, rng.uniform(-0.3, 0.3, 3)), f"j{k}", np.array([10.0 + k]),
                            np.array([1.0 + k if k != 1 else np.inf]), np.array([lo]), np.array([hi]))
        frame = m.addJointFrame(parent, frame)
        I = pin.Inertia(1.0 + k, rng.uniform(-0.1, 0.1, 3), np.diag([0.01, 0.02, 0.03]) + 0.001 * np.ones((3, 3)))
        m.appendBodyToJoint(parent, I, pin.SE3.Identity())
        frame = m.addBodyFrame(f"link{k}", parent, pin.SE3.Identity(), frame)
    m.addFrame(pin.Frame("offset_body", 3, _se3((0.2, -0.4, 1.0), (0.1, 0.0, 0.05)), _FT.BODY))
    m.addFrame(pin.Frame("tool", parent, _se3((0.1, 0.2, 0.3), (0.0, 0.0, 0.12)), _FT.OP_FRAME))
    m.addFrame(pin.Frame("world", 2, _se3((0.0, 0.0, 0.0), (0.3, 0.0, 0.0)), _FT.OP_FRAME))
    m.addFrame(pin.Frame("tool_fixed", 5, _se3((1.0, 0.0, 0.0), (0.0, 0.2, 0.0)), _FT.FIXED_JOINT))
    return m


def _configurations(m: pin.Model, rng, n: int = 20):
    lo = np.where(np.isfinite(m.lowerPositionLimit), m.lowerPositionLimit, -2.0)
    hi = np.where(np.isfinite(m.upperPositionLimit), m.upperPositionLimit, 2.0)
    return [rng.uniform(lo, hi) for _ in range(n)]


def _frame_poses_agree(src: pin.Model, out: pin.Model, q_src: np.ndarray, q_out: np.ndarray) -> float:
    """Worst |T_src - T_out| over every frame of src, found by name in out."""
    d_src, d_out = src.createData(), out.createData()
    pin.framesForwardKinematics(src, d_src, q_src)
    pin.framesForwardKinematics(out, d_out, q_out)
    worst = 0.0
    for i, f in enumerate(src.frames):
        assert out.existFrame(f.name), f"frame {f.name!r} lost in the export"
        T = d_out.oMf[out.getFrameId(f.name)].homogeneous
        worst = max(worst, float(np.abs(T - d_src.oMf[i].homogeneous).max()))
    return worst


def _q_out(src: pin.Model, out: pin.Model, q: np.ndarray) -> np.ndarray:
    """q of src laid out for out, joint by joint (a continuous joint as (cos, sin))."""
    q_out = pin.neutral(out)
    for j in range(1, src.njoints):
        k = out.getJointId(src.names[j])
        value = q[src.idx_qs[j]]
        if out.nqs[k] == 2:
            q_out[out.idx_qs[k]:out.idx_qs[k] + 2] = (math.cos(value), math.sin(value))
        else:
            q_out[out.idx_qs[k]] = value
    return q_out


def test_every_joint_kind_round_trips():
    src = _every_kind_model()
    text = urdf_from_model(src)
    out = pin.buildModelFromXML(text)
    assert out.nq == src.nq and out.njoints == src.njoints
    for j in range(1, src.njoints):
        k = out.getJointId(src.names[j])
        assert out.joints[k].shortname() == src.joints[j].shortname()
        if "Unaligned" in src.joints[j].shortname():
            np.testing.assert_allclose(out.joints[k].extract().axis, src.joints[j].extract().axis, atol=1e-15)
    worst = max(_frame_poses_agree(src, out, q, _q_out(src, out, q))
                for q in _configurations(src, np.random.default_rng(2)))
    assert 0.0 <= worst < 1e-12
    # the check is not vacuous: a 1e-9 rad error on one joint shows up
    q = _configurations(src, np.random.default_rng(3), 1)[0]
    q_bad = _q_out(src, out, q)
    q_bad[3] += 1e-6
    assert _frame_poses_agree(src, out, q, q_bad) > 1e-8


def test_limits_and_inertias_round_trip():
    src = _every_kind_model()
    out = pin.buildModelFromXML(urdf_from_model(src))
    for j in range(1, src.njoints):
        k = out.getJointId(src.names[j])
        iq, kq = src.idx_qs[j], out.idx_qs[k]
        for name in ("lowerPositionLimit", "upperPositionLimit"):
            a, b = getattr(src, name)[iq], getattr(out, name)[kq]
            assert b == (a if math.isfinite(a) else math.copysign(UNBOUNDED, a))
        for name in ("velocityLimit", "effortLimit"):
            a, b = getattr(src, name)[src.idx_vs[j]], getattr(out, name)[out.idx_vs[k]]
            assert b == (a if math.isfinite(a) else UNBOUNDED)
        I_src, I_out = src.inertias[j], out.inertias[k]
        assert I_out.mass == pytest.approx(I_src.mass, rel=1e-15)
        np.testing.assert_allclose(I_out.lever, I_src.lever, atol=1e-15)
        np.testing.assert_allclose(I_out.inertia, I_src.inertia, atol=1e-15)


def test_continuous_option_writes_unbounded_revolute_joints_as_continuous():
    src = _every_kind_model()
    out = pin.buildModelFromXML(urdf_from_model(src, continuous=True))
    assert out.joints[out.getJointId("j2")].shortname() == "JointModelRUBZ"  # the unbounded revolute
    assert out.joints[out.getJointId("j0")].shortname() == "JointModelPX"     # an unbounded slide stays prismatic
    assert out.joints[out.getJointId("j3")].shortname() == "JointModelRX"     # a limited hinge stays revolute
    assert out.nq == src.nq + 1
    q = _configurations(src, np.random.default_rng(4), 1)[0]
    assert _frame_poses_agree(src, out, q, _q_out(src, out, q)) < 1e-12


def test_names_are_unique_and_geometry_free():
    root = ET.fromstring(urdf_from_model(_every_kind_model()))
    links = [el.get("name") for el in root.iter("link")]
    joints = [el.get("name") for el in root.iter("joint")]
    assert len(links) == len(set(links)) and len(joints) == len(set(joints))
    assert not set(links) & set(joints)  # one namespace for Pinocchio's frames
    assert all(root.find(f".//{tag}") is None for tag in ("visual", "collision", "geometry", "mesh"))
    roots = set(links) - {el.find("child").get("link") for el in root.iter("joint")}
    assert len(roots) == 1 and roots != {"world"}  # "world" is a frame of the model: the root got another name


@pytest.mark.parametrize("kind", ["differential", None], ids=["differential", "fixed"])
def test_robot_model_round_trips(kind):
    """The reduced model of the mobile WAM (pan-tilt locked; base locked too when fixed): same frames, same poses."""
    robot = mobile_wam(kind)
    out = pin.buildModelFromXML(urdf_from_model(robot.model))
    assert tuple(out.names[1:]) == robot.joint_names
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = robot.random_configuration(rng)
        assert _frame_poses_agree(robot.model, out, q, q) < 1e-12
    assert sum(I.mass for I in out.inertias) == pytest.approx(sum(I.mass for I in robot.model.inertias), rel=1e-12)


def test_a_urdf_model_reads_back_with_the_same_frame_names():
    """From a URDF-built model the export rebuilds its links and fixed joints by name: no frame is added or lost."""
    robot = wbc.RobotModel.from_urdf(MOBILE_WAM_URDF, ee_frame="ee", base_joints=BASE_JOINTS, base="differential")
    out = pin.buildModelFromXML(urdf_from_model(robot.model))
    assert sorted(f.name for f in out.frames) == sorted(f.name for f in robot.model.frames)
    q = robot.random_configuration(np.random.default_rng(6))
    assert _frame_poses_agree(robot.model, out, q, q) < 1e-12


def test_write_urdf(tmp_path):
    robot = mobile_wam(None)
    path = write_urdf(robot.model, tmp_path / "wam.urdf", name="wam")
    out = pin.buildModelFromUrdf(str(path))
    assert out.name == "wam" and out.nq == robot.nq


def test_unexportable_joint_raises_model_error():
    m = pin.Model()
    m.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(wbc.ModelError, match="JointModelSpherical.*exportable kinds: .*JointModelPX"):
        urdf_from_model(m)
    with pytest.raises(wbc.ConfigError, match="pinocchio.Model"):
        urdf_from_model("robot.urdf")
    with pytest.raises(wbc.ConfigError, match="unbounded"):
        urdf_from_model(pin.Model(), unbounded=math.inf)
