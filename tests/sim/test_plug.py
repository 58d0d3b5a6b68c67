"""The plug (wbc.sim.plug): the fins' detent force law, the gripper's release, the tip's place in the board."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import wbc.sim
from wbc.sim import GroundTruth, Plant
from wbc.sim.plug import Plug, tip_in_board

DEPLOY = wbc.sim.arm_posture("deploy")


def _plug_at(p, plug, depth, lateral=0.0):
    """Put the (released) plug's tip ``depth`` [m] beyond the target hole's surface, ``lateral`` [m] off its axis
    along board x, axis along the hole's, and set the fins' force."""
    T = p.scene.hole_pose("target")
    adr = int(p.model.joint("plug_free").qposadr[0])
    R = T[:3, :3] @ np.diag([1.0, -1.0, -1.0])             # plug z into the board
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, R.ravel())
    p.data.qpos[adr:adr + 3] = T[:3, 3] - depth * T[:3, 2] + lateral * T[:3, 0]
    p.data.qpos[adr + 3:adr + 7] = quat
    mujoco.mj_kinematics(p.model, p.data)
    plug.apply_fins()
    return p.data.xfrc_applied[p.index.plug_body, :3].copy()


def test_the_fins_force_law_along_the_hole_axis():
    """F = fin_force min(1, (d - b0) / ramp) in the band, falling to 0 over the last millimetre, along board +z;
    nothing outside the band or off the hole."""
    p = Plant(seed=0)
    cfg = p.config
    plug = Plug(p.index, cfg, lambda name, detail: None)
    z = p.scene.T_world_board[:3, 2]
    b0, b1 = cfg.fin_band
    cases = [(b0 - 0.002, 0.0), (b0 + 0.001, cfg.fin_force * 0.001 / cfg.fin_ramp), (0.015, cfg.fin_force),
             (b1 + 0.0004, cfg.fin_force * 0.6), (b1 + 0.002, 0.0)]
    for depth, expect in cases:
        np.testing.assert_allclose(_plug_at(p, plug, depth), expect * z, atol=1e-9, err_msg=str(depth))
    assert np.abs(_plug_at(p, plug, 0.015)).max() > 1.0                  # on again ...
    np.testing.assert_array_equal(_plug_at(p, plug, 0.015, lateral=0.004), 0.0)   # ... and off beside the hole


def test_tip_in_board_names_the_nearest_hole():
    p = Plant(seed=0)
    plug = Plug(p.index, p.config, lambda name, detail: None)
    spacing = p.scene.config.hole_spacing
    _plug_at(p, plug, 0.01, lateral=spacing + 0.001)       # inside the right hole, 1 mm off its axis
    _, depth, k, lateral = tip_in_board(p.index)
    assert wbc.sim.HOLES[k] == "right"
    assert depth == pytest.approx(0.01, abs=1e-9) and lateral == pytest.approx(0.001, abs=1e-9)
    assert plug.tip_depth() == pytest.approx(0.01, abs=1e-9)
    st = GroundTruth(p).plug_state()
    assert st.hole == "right" and st.depth == pytest.approx(0.01, abs=1e-9)
    assert math.isclose(st.lateral, lateral)


def test_released_plug_falls_to_the_floor_and_rests():
    p = Plant(seed=0, arm_q=DEPLOY)
    p.release_gripper()
    p.run(1.5)
    s = GroundTruth(p).plug_state()
    assert s.dropped and not s.held and not s.inserted
    z = p.data.xpos[p.model.body("plug").id][2]
    assert 0.0 < z < 0.035            # lying or standing on its head (the plug is 29 mm long)
    assert np.abs(GroundTruth(p).plug_velocity()).max() < 0.01
    x0 = GroundTruth(p).ee_pose()[0, 3]
    assert abs(p.data.xpos[p.model.body("plug").id][0] - x0) < 0.2      # not thrown across the room
    assert GroundTruth(p).max_floor_penetration < 0.02              # a 1 m fall: transient, see wbc.sim.scene
    assert any(name == "gripper_released" and why == "commanded" for _, name, why in p.events)
