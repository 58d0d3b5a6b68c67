"""The ground truth reads the plant through its index (wbc.sim.plant_index) alone: no import circle, no private
attribute, valid across resets."""

from __future__ import annotations

import ast
import dataclasses
import pathlib
import types

import numpy as np
import pytest
import wbc.sim
from wbc.sim import GroundTruth, Plant, PlantIndex

SIM = pathlib.Path(wbc.sim.__file__).parent
DEPLOY = wbc.sim.arm_posture("deploy")


def _runtime_imports(path: pathlib.Path) -> set[str]:
    """Modules ``path`` imports outside ``if TYPE_CHECKING:`` blocks (at any depth, functions included)."""
    tree = ast.parse(path.read_text())
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip |= {id(n) for n in ast.walk(node)}
    out = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
    return out


def test_plant_and_ground_truth_do_not_import_each_other():
    assert "wbc.sim.plant" not in _runtime_imports(SIM / "ground_truth.py")
    assert "wbc.sim.ground_truth" not in _runtime_imports(SIM / "plant.py")
    for part in ("plant_sensors", "plant_faults", "plug", "plant_index", "plant_config"):
        assert not {"wbc.sim.plant", "wbc.sim.ground_truth"} & _runtime_imports(SIM / f"{part}.py"), part


def test_ground_truth_needs_nothing_but_the_index():
    p = Plant(seed=2, arm_q=DEPLOY)
    p.command_base(0.2, 0.3)
    p.run(0.2)
    full, bare = GroundTruth(p), GroundTruth(types.SimpleNamespace(index=p.index))
    for read in ("ee_pose", "base_pose", "base_velocity_body", "arm_positions", "arm_velocities", "arm_reference",
                 "servo_torques", "external_torques", "plug_velocity", "wrench", "board_pose", "hole_pose"):
        np.testing.assert_array_equal(getattr(full, read)(), getattr(bare, read)(), err_msg=read)
    assert full.plug_state() == bare.plug_state()
    np.testing.assert_array_equal(full.camera_pose("right"), bare.camera_pose("right"))
    np.testing.assert_array_equal(full.wrench("world"), bare.wrench("world"))


def test_a_ground_truth_stays_valid_across_a_reset():
    p = Plant(seed=3, arm_q=DEPLOY)
    truth = GroundTruth(p)
    p.command_arm_velocity(np.full(7, 0.2))
    p.run(0.1)
    p.release_gripper()
    p.run(0.1)
    assert not truth.plug_state().held
    p.reset(arm_q=DEPLOY)
    assert truth.plug_state() == GroundTruth(p).plug_state() and truth.plug_state().held
    np.testing.assert_array_equal(truth.arm_reference(), DEPLOY)
    np.testing.assert_array_equal(truth.arm_positions(), DEPLOY)
    assert truth.max_plug_speed == 0.0


def test_the_index_is_read_only_and_names_the_model():
    p = Plant(seed=0)
    ix = p.index
    assert isinstance(ix, PlantIndex) and ix.model is p.model and ix.data is p.data and ix.scene is p.scene
    with pytest.raises(dataclasses.FrozenInstanceError):
        ix.ee_site = 0
    assert ix.ee_site == p.model.site("ee").id and ix.plug_body == p.model.body("plug").id
    np.testing.assert_array_equal(p.data.qpos[ix.arm_q], np.zeros(7))
    assert ix.camera_model is p.camera_model
    np.testing.assert_array_equal(p.plug_weight, ix.m_plug * p.model.opt.gravity)
