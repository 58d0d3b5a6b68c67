"""MuJoCo (the plant) and the controller's Pinocchio model, both read from the same MJCF, agree on the kinematics."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest
from conftest import ARM_JOINTS, BASE_JOINTS
from wbc.sim import MOBILE_WAM_XML

import wbc

SITES = ("ee", "flange", "base_center", "stereo_center")
BODIES = ("base", "wam_link1", "wam_link3", "wam_link5", "wam_link7", "gripper", "ptu_tilt")


@pytest.fixture(scope="module")
def mj():
    m = mujoco.MjModel.from_xml_path(MOBILE_WAM_XML)
    return m, mujoco.MjData(m)


@pytest.fixture(scope="module")
def robot():
    return wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, ee_frame="ee", base_joints=BASE_JOINTS, base="differential")


def _mj_pose(m, d, kind, name):
    obj = d.site(name) if kind == "site" else d.body(name)
    T = np.eye(4)
    T[:3, :3] = np.asarray(obj.xmat).reshape(3, 3)
    T[:3, 3] = obj.xpos
    return T


def test_mjcf_has_no_frame_element():
    # pinocchio's MJCF reader silently drops whatever sits under a <frame>
    root = ET.parse(MOBILE_WAM_XML).getroot()
    assert root.tag == "mujoco"
    assert list(root.iter("frame")) == []
    assert len(list(root.iter("body"))) > 10  # the parse did see the robot


def test_controller_model_has_the_base_and_arm_joints(robot):
    assert robot.joint_names == BASE_JOINTS + ARM_JOINTS


def test_forward_kinematics_agree_at_100_random_configurations(mj, robot):
    m, d = mj
    rng = np.random.default_rng(20240501)
    adr = {name: m.joint(name).qposadr[0] for name in robot.joint_names}
    lo, hi = robot.q_min.copy(), robot.q_max.copy()
    lo[robot.base_idx], hi[robot.base_idx] = [-3.0, -3.0, -np.pi], [3.0, 3.0, np.pi]
    worst = {name: 0.0 for name in SITES + BODIES}
    moved = 0.0
    for _ in range(100):
        q = rng.uniform(lo, hi)
        d.qpos[:] = 0.0        # pan and tilt stay at 0: the controller's model locks them there
        for i, name in enumerate(robot.joint_names):
            d.qpos[adr[name]] = q[i]
        mujoco.mj_kinematics(m, d)
        for kind, names in (("site", SITES), ("body", BODIES)):
            for name in names:
                T_mj = _mj_pose(m, d, kind, name)
                T_pin = robot.fk(q, frame=name)
                worst[name] = max(worst[name], float(np.abs(T_mj - T_pin).max()))
        moved = max(moved, float(np.linalg.norm(_mj_pose(m, d, "site", "ee")[:3, 3])))
    assert moved > 1.0  # the configurations really spread the robot out
    assert max(worst.values()) < 1e-9, worst


def test_mujoco_joint_ranges_match_the_controller_limits(mj, robot):
    m, _ = mj
    for i in robot.arm_idx:
        name = robot.joint_names[i]
        lo, hi = m.jnt_range[m.joint(name).id]
        assert (lo, hi) == pytest.approx((robot.q_min[i], robot.q_max[i]), abs=1e-12)
