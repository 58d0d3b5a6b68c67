"""The arm's named postures are keyframes of the robot description (sim/assets/mobile_wam.xml), read by MuJoCo from
the robot file and from the scene that includes it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import wbc.sim
from wbc.sim import ARM_POSTURES, MOBILE_WAM_XML, Plant, arm_posture, build_scene
from wbc.sim.postures import keyframe_arm

import wbc

EXPECTED = {
    "deploy": (0.0, 0.70, 0.0, 1.91, 0.0, -1.04, 0.0),
    "stow": (0.0, -1.4, 0.0, 2.9, 0.0, -1.4, 0.0),
    "ready": (0.0, 0.6, 0.0, 1.8, 0.0, 0.6, 0.0),
}


def test_the_robot_file_holds_the_three_postures():
    m = mujoco.MjModel.from_xml_path(MOBILE_WAM_XML)
    assert sorted(m.key(i).name for i in range(m.nkey)) == sorted(ARM_POSTURES) == sorted(EXPECTED)
    for name, q in EXPECTED.items():
        np.testing.assert_array_equal(arm_posture(name), q)
        np.testing.assert_array_equal(keyframe_arm(m, name), q)
        key = m.key(name).qpos
        assert key.shape == (m.nq,)
        np.testing.assert_array_equal(np.delete(key, [int(m.joint(f"wam_j{i}").qposadr[0]) for i in range(1, 8)]),
                                      0.0)                       # base and pan-tilt at zero


def test_the_scene_compiles_with_the_robot_keyframes():
    scene = build_scene()
    m = scene.model
    assert m.nkey == len(EXPECTED)
    plug = int(m.joint("plug_free").qposadr[0])
    for name, q in EXPECTED.items():
        np.testing.assert_array_equal(keyframe_arm(m, name), q)
        # the rest of a short key is the scene's qpos0: the plug at its body's rest pose
        np.testing.assert_array_equal(m.key(name).qpos[plug:plug + 7], m.qpos0[plug:plug + 7])


def test_each_posture_is_inside_the_joint_ranges_and_a_plant_starts_in_it():
    for name in ARM_POSTURES:
        p = Plant(seed=0, arm_q=arm_posture(name))
        np.testing.assert_array_equal(wbc.sim.GroundTruth(p).arm_positions(), EXPECTED[name])


def test_a_posture_is_a_new_array_and_an_unknown_one_names_the_known():
    a = arm_posture("deploy")
    a[:] = 9.0
    assert arm_posture("deploy")[1] == 0.70
    with pytest.raises(wbc.ConfigError, match="deploy, stow, ready"):
        arm_posture("parade")
    with pytest.raises(wbc.ConfigError, match="deploy, stow, ready"):
        keyframe_arm(build_scene().model, "parade")
