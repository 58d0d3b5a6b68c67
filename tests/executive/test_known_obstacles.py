"""KnownObstacles and CollisionAvoidance.place_obstacles: the robot's clutter posed from its board reading, in the
base frame for arm moves and the odometry's for the others; the controllers built with them; the refusals."""

from __future__ import annotations

import numpy as np
import pytest
from wbc.constraints import CollisionAvoidance
from wbc.sim.robots import mobile_wam

import wbc
from wbc.executive.known_obstacles import FRESH, PARKED, KnownObstacles
from wbc.moves.drive_path import planar_pose

HOME = np.array([0.0, 0.6, 0.0, 1.8, 0.0, 0.6, 0.0])


@pytest.fixture(scope="module")
def model():
    return mobile_wam(collision_groups=(1,))


def _known() -> KnownObstacles:
    T = np.eye(4)
    T[:3, 3] = (0.0, 0.05, 0.0125)
    part = wbc.Obstacle.box((0.012, 0.006, 0.0125), T, name="block")
    Tp = np.eye(4)
    Tp[:3, 3] = (0.65, -0.6, 1.0)
    pillar = wbc.Obstacle.capsule(0.06, 1.88, Tp, name="pillar")
    T_tag_hole = np.eye(4)
    T_tag_hole[:3, 3] = (0.0, 0.13, 0.0)
    return KnownObstacles([part], [pillar], T_tag_hole)


def test_poses_follow_the_board_reading_in_the_roles_frames():
    ko = _known()
    T_odom_base = planar_pose(0.3, -0.2, 0.4)
    # before any reading the board part waits far away; the pillar is where the drawing says
    arm = ko.poses("arm", 0.0, T_odom_base)
    assert arm[0][2, 3] == PARKED[2]
    assert np.allclose(T_odom_base @ arm[1], ko.fixed[0].T)
    T_base_tag = np.eye(4)
    T_base_tag[:3, 3] = (1.0, 0.1, 0.9)
    ko.see(1.0, T_base_tag, T_odom_base)
    arm = ko.poses("arm", 1.0 + FRESH / 2, T_odom_base)
    whole = ko.poses("whole", 1.0 + FRESH / 2, T_odom_base)
    expected = T_base_tag @ ko.T_tag_hole @ ko.board_parts[0].T
    assert np.allclose(arm[0], expected)
    assert np.allclose(whole[0], T_odom_base @ expected)
    assert np.allclose(whole[1], ko.fixed[0].T)
    # an old reading is carried over through the odometry: the base moved 0.1 m since, so did the part in its frame
    moved = T_odom_base @ planar_pose(0.1, 0.0, 0.0)
    late = ko.poses("arm", 1.0 + 2 * FRESH, moved)
    assert np.allclose(late[0][:3, 3], expected[:3, 3] - [0.1, 0.0, 0.0])
    # an older reading does not replace a newer one
    ko.see(0.5, np.eye(4), T_odom_base)
    assert ko.reading[0] == 1.0


def test_place_moves_the_terms_obstacles(model):
    ko = _known()
    term = ko.term(model, "arm")
    assert term is ko.term(model, "arm") and term.obstacles[0].attached_to == "base"
    assert ko.term(model, "whole").obstacles[0].attached_to == "world"
    q = model.neutral()
    q[model.arm_idx] = HOME
    far = term.distances.min_distance(q)
    assert far > 0.3
    # the board reading puts the part 5 cm in front of the tool
    T_base_ee = np.linalg.inv(model.fk(q, "base")) @ model.fk(q)
    T_base_tag = T_base_ee.copy()
    T_base_tag[:3, 3] += T_base_ee[:3, 2] * 0.05
    T_base_tag = T_base_tag @ np.linalg.inv(ko.T_tag_hole @ ko.board_parts[0].T)
    ko.see(2.0, T_base_tag, np.eye(4))
    ko.place("arm", 2.0, np.eye(4))
    near = term.distances.min_distance(q)
    # the gripper's face is 3 cm behind the tip, the part's near face 5 - 1.25 cm in front of it
    assert near == pytest.approx(0.03 + 0.05 - 0.0125, abs=1e-6)
    assert np.allclose(term.obstacles[0].T[:3, 3], T_base_ee[:3, 3] + 0.05 * T_base_ee[:3, 2])


def test_place_obstacles_checks_its_poses(model):
    term = CollisionAvoidance(model, [wbc.Obstacle.sphere(0.05, [2.0, 0.0, 1.0])], self_collision=False)
    with pytest.raises(wbc.ConfigError, match="one"):
        term.place_obstacles([np.eye(4), np.eye(4)])
    with pytest.raises(wbc.ConfigError, match="rigid"):
        term.place_obstacles([np.zeros((4, 4))])
    # a term over the same obstacles as another keeps its own distances when moved
    other = CollisionAvoidance(model, term.obstacles, self_collision=False)
    T = np.eye(4)
    T[:3, 3] = (5.0, 0.0, 1.0)
    term.place_obstacles([T])
    q = model.neutral()
    q[model.arm_idx] = HOME
    assert term.distances.min_distance(q) > other.distances.min_distance(q) + 2.0


def test_known_obstacles_refuse_bad_input(model):
    with pytest.raises(wbc.ConfigError, match="at least one"):
        KnownObstacles([], [], np.eye(4))
    ob = wbc.Obstacle.sphere(0.05, [0.0, 0.0, 0.0], attached_to="base")
    with pytest.raises(wbc.ConfigError, match="attached"):
        KnownObstacles([ob], [], np.eye(4))
    with pytest.raises(wbc.ConfigError, match="d_safe"):
        KnownObstacles([], [wbc.Obstacle.sphere(0.05, [0, 0, 0])], np.eye(4), d_safe=-1.0)


def test_the_context_builds_qp_controllers_with_the_terms(model):
    from wbc.sim import Plant

    from wbc.executive import RobotContext

    plant = Plant(seed=0)
    try:
        ko = _known()
        ctx = RobotContext(plant, model, obstacles=ko)
        for role, ctrl in ctx.controllers.items():
            assert ko.terms[role] in ctrl.constraints
        with pytest.raises(wbc.ConfigError, match="QP controller"):
            RobotContext(plant, model, controller="rmrc", obstacles=_known())
        assert RobotContext(plant, model).obstacles is None
    finally:
        plant.close()
