"""The cluttered scene (issue 21, item 3): the parts' geometry around the target hole, the seeded draw, the parts
riding with the board, and the plant's count of arm-obstacle contacts (a gripper driven onto a part is counted; one
that stops short is not)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from wbc.sim import GroundTruth, Plant, approach_pose, build_scene, solve_arm
from wbc.sim.clutter import (
    NEAR_HOLE,
    NOMINAL_PILLAR_PLACE,
    PART_SHIFT,
    PART_TURN_DEG,
    PILLAR_SHIFT,
    ClutterLayout,
    ClutterPart,
    nominal_layout,
    pillar_place,
)
from wbc.sim.scene import ARM_CONTACT_BIT, default_board_pose

import wbc


@pytest.fixture(scope="module")
def clutter_scene():
    return build_scene(clutter=nominal_layout())


def test_the_parts_stand_out_of_the_board_near_the_hole_and_clear_of_the_approach():
    layout = nominal_layout()
    layout.check()
    assert {p.name for p in layout.parts} == {"block_top", "block_right", "clip"}
    assert {p.kind for p in layout.parts} == {"box", "capsule"}
    for p in layout.parts:
        corners = p.footprint()
        assert np.hypot(corners[:, 0], corners[:, 1]).max() <= NEAR_HOLE
        assert 0.015 <= p.height <= 0.03                     # a few cm out of the surface
        assert p.T[2, 3] == pytest.approx(p.height / 2.0)     # standing on the surface
        # the plug's straight approach: nothing within 2 cm of any hole's centre, 1 cm clear of the gripper's box
        for x in (-0.05, 0.0, 0.05):
            assert np.hypot(corners[:, 0] - x, corners[:, 1]).min() > 0.02
        assert np.all((np.abs(corners[:, 0]) > 0.03) | (np.abs(corners[:, 1]) > 0.035))
    assert NOMINAL_PILLAR_PLACE == pytest.approx(pillar_place(default_board_pose()))


def test_a_layout_that_blocks_the_hole_or_strays_is_refused():
    layout = nominal_layout()
    on_hole = ClutterPart("bad", "box", (0.005, 0.005, 0.01), (0.0, 0.0, 0.0))
    far = ClutterPart("bad", "box", (0.005, 0.005, 0.01), (0.0, 0.07, 0.0))
    on_neighbour = ClutterPart("bad", "box", (0.004, 0.004, 0.01), (0.05, 0.0, 0.0))
    for part, words in ((on_hole, "gripper"), (far, "from the target hole"), (on_neighbour, "hole at x")):
        with pytest.raises(wbc.ConfigError, match=words):
            ClutterLayout((*layout.parts, part), layout.pillar).check()
    with pytest.raises(wbc.ConfigError, match="kind"):
        ClutterPart("x", "cone", (0.01, 0.01), (0.0, 0.0, 0.0))
    with pytest.raises(wbc.ConfigError, match="differ"):
        ClutterLayout((layout.parts[0], layout.parts[0]), layout.pillar)
    with pytest.raises(wbc.ConfigError, match="seed"):
        ClutterLayout.draw(-1)
    with pytest.raises(wbc.ConfigError, match="ClutterLayout"):
        build_scene(clutter="yes")


def test_every_draw_keeps_the_layout_valid():
    for seed in range(300):
        ClutterLayout.draw(seed).check()


def test_the_draw_is_seeded_and_within_its_perturbation():
    a, b, c = ClutterLayout.draw(5), ClutterLayout.draw(5), ClutterLayout.draw(6)
    assert a == b and a != c and a.seed == 5
    nominal = nominal_layout()
    for layout in (a, c):
        layout.check()
        for p, q in zip(layout.parts, nominal.parts, strict=True):
            d = np.subtract(p.place, q.place)
            assert np.abs(d[:2]).max() <= PART_SHIFT and abs(d[2]) <= PART_TURN_DEG and np.any(d != 0.0)
            assert p.size == q.size
        d = np.subtract(layout.pillar.place, nominal.pillar.place)
        assert np.abs(d).max() <= PILLAR_SHIFT and np.any(d != 0.0)
    assert a.to_dict()["parts"][0]["name"] == "block_top"


def test_the_parts_ride_on_the_board_and_collide_with_the_arm(clutter_scene):
    m = clutter_scene.model
    board = m.body("board").id
    names = clutter_scene.clutter_geoms
    assert names == ("clutter_block_top", "clutter_block_right", "clutter_clip", "clutter_pillar")
    for n in names:
        g = m.geom(n)
        assert m.geom_conaffinity[g.id] & ARM_CONTACT_BIT and m.geom_contype[g.id] == 0
        assert m.geom_bodyid[g.id] == (0 if n == "clutter_pillar" else board)
    # on a moving line the carrier's slide takes them along: they are the board body's geoms
    line = build_scene(clutter=nominal_layout(), line=True)
    assert all(line.model.geom_bodyid[line.model.geom(n).id] == line.model.body("board").id for n in names[:3])
    # the plug meets them through pairs
    pairs = {frozenset((int(a), int(b))) for a, b in zip(m.pair_geom1, m.pair_geom2, strict=True)}
    assert frozenset((m.geom("plug_head").id, m.geom("clutter_block_top").id)) in pairs


def _drive_gripper_down(robot, plant, travel: float) -> None:
    """Release the plug (put it on the floor behind the robot) and drive the gripper ``travel`` [m] along the ee's
    z (towards the board) in 2 s, holding there for 0.5 s."""
    d = plant.index.data
    plant.release_gripper()
    q_plug = int(plant.model.joint("plug_free").qposadr[0])
    d.qpos[q_plug:q_plug + 3] = (-1.0, 0.0, 0.05)
    d.qvel[plant.index.plug_dof:plant.index.plug_dof + 6] = 0.0
    plant.step()
    ctrl = wbc.RMRC(robot, dt=plant.control_period, lock_base=True, k_null=0.0)
    q = robot.neutral()
    q[robot.arm_idx] = plant.arm_positions()
    T0 = robot.fk(q)
    target = T0.copy()
    for k in range(1250):
        q[robot.arm_idx] = plant.arm_positions()
        target[:3, 3] = T0[:3, 3] + T0[:3, 2] * min(travel * k / 1000.0, travel)
        plant.command_arm_velocity(ctrl.velocity(q, target)[robot.n_base:])
        plant.heartbeat()
        plant.step()


@pytest.mark.parametrize(("travel", "touches"), [(0.075, True), (0.04, False)])
def test_a_gripper_driven_onto_a_part_is_counted(robot, clutter_scene, travel, touches):
    # the plug's tip 6 cm off the surface, 3 cm above the hole: the gripper's box (y 5-55 mm) over block_top
    plant = Plant.from_scene(clutter_scene, seed=0,
                             arm_q=solve_arm(robot, approach_pose(clutter_scene, standoff=0.06, offset=(0.0, 0.03))))
    try:
        gt = GroundTruth(plant)
        plant.step()
        assert gt.arm_obstacle_contacts == 0
        _drive_gripper_down(robot, plant, travel)
        if touches:
            assert gt.arm_obstacle_contacts > 100         # pressed onto the part for the last half second at least
        else:
            assert gt.arm_obstacle_contacts == 0
        assert gt.arm_board_contacts == 0                 # the part, not the panel
    finally:
        plant.close()


def test_without_clutter_nothing_is_counted_as_an_obstacle(robot, scene):
    plant = Plant.from_scene(scene, seed=0,
                             arm_q=solve_arm(robot, approach_pose(scene, standoff=0.06, offset=(0.0, 0.03))))
    try:
        _drive_gripper_down(robot, plant, 0.075)
        gt = GroundTruth(plant)
        assert gt.arm_obstacle_contacts == 0 and scene.clutter_geoms == ()
    finally:
        plant.close()


def test_the_pillar_stands_on_the_floor_beside_the_park():
    p = nominal_layout().pillar
    T = p.T
    assert T[2, 3] - p.size[0] - p.size[1] == pytest.approx(0.0)       # its lower end on the floor
    x, y = p.place[:2]
    assert x > 0.45 + p.size[0] + 0.1                    # clear ahead of the parked base's front (x = 0.45 m)
    assert math.hypot(x - 1.05, y) < 0.8                 # beside the board, 0.6 m to its right
