"""The robot's collision geometry: analytic distances to obstacles, the self-pair rule, the MJCF geoms, the broad
phase, and descriptions without geometry."""

import math

import numpy as np
import pytest
import wbc.sim
from collision_arm import write
from wbc.constraints import CollisionAvoidance
from wbc.sim.paths import MOBILE_WAM_XML
from wbc.sim.robots import MOBILE_WAM_ARM_JOINTS, MOBILE_WAM_BASE_JOINTS

import wbc
from wbc.model.collision_geometry import ALWAYS_TOUCH_SAMPLES


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    return wbc.RobotModel.from_urdf(write(tmp_path_factory.mktemp("arm")), "ee")


def test_min_distance_to_a_sphere_matches_the_analytic_value_and_is_negative_when_overlapping(arm):
    # at q = 0 link4's ball (r 0.05) is centred at (0.4, 0, 0.35); nothing else is nearer these spheres
    q = np.zeros(4)
    assert arm.min_distance(q, [wbc.Obstacle.sphere(0.1, [0.4, 0.0, 0.7])]) == pytest.approx(0.35 - 0.15, abs=1e-9)
    assert arm.min_distance(q, [wbc.Obstacle.sphere(0.1, [0.4, 0.0, 0.45])]) == pytest.approx(0.1 - 0.15, abs=1e-9)
    # turned by j1 a quarter turn about z, the ball is at (0, 0.4, 0.35)
    q[0] = math.pi / 2
    assert arm.min_distance(q, [wbc.Obstacle.sphere(0.1, [0.0, 0.4, 0.7])]) == pytest.approx(0.2, abs=1e-9)
    assert arm.min_distance(q, [wbc.Obstacle.sphere(0.1, [0.4, 0.0, 0.7])]) > 0.3
    assert arm.min_distance(q, []) == math.inf


def test_a_box_and_a_capsule_obstacle_give_their_analytic_distances(arm):
    q = np.zeros(4)
    T = np.eye(4)
    T[:3, 3] = [0.4, 0.0, 0.35 + 0.05 + 0.1 + 0.25]      # a box whose lower face is 0.1 m above the ball's top
    assert arm.min_distance(q, [wbc.Obstacle.box([0.05, 0.05, 0.25], T)]) == pytest.approx(0.1, abs=1e-6)
    R = np.eye(4)
    R[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]         # its segment along world y, through (0.4, 0, 0.6)
    R[:3, 3] = [0.4, 0.0, 0.6]
    assert arm.min_distance(q, [wbc.Obstacle.capsule(0.02, 0.4, R)]) == pytest.approx(0.25 - 0.07, abs=1e-6)


def test_witness_points_and_normal_are_in_the_world_frame_from_robot_to_obstacle(arm):
    pd = arm.pair_distances([wbc.Obstacle.sphere(0.1, [0.4, 0.0, 0.7])])
    pd.update(np.zeros(4))
    m = pd.near()
    k = int(np.argmin(pd.d[:m]))
    assert pd.pair_names[pd.index[k]] == "link4_0|obstacle:sphere0"
    assert np.allclose(pd.p1[k], [0.4, 0.0, 0.4]) and np.allclose(pd.p2[k], [0.4, 0.0, 0.6])
    assert np.allclose(pd.normal[k], [0.0, 0.0, 1.0])
    assert np.allclose(pd.p2[k] - pd.p1[k], pd.d[k] * pd.normal[k])


def test_self_pairs_follow_the_stated_rule(arm):
    assert set(arm.collision_pairs) == {("base_link_0", "link3_0"), ("base_link_0", "link3_1"),
                                        ("base_link_0", "link4_0"), ("link1_0", "link3_1"), ("link1_0", "link4_0")}
    ex = arm.collision.excluded
    assert ex[("link3_0", "link3_1")] == "same body"
    assert ex[("base_link_0", "link1_0")] == "adjacent bodies" and ex[("link3_1", "link4_0")] == "adjacent bodies"
    # the knuckle ball sits in link1's cylinder top at every configuration (j2 and j3 share their point)
    assert ex[("link1_0", "link3_0")] == "always touch"
    pd = arm.pair_distances([], self_collision=True)
    rng = np.random.default_rng(3)
    for _ in range(5):
        pd.update(arm.random_configuration(rng))
        m = pd.near()
        assert m == len(arm.collision_pairs)
    assert ALWAYS_TOUCH_SAMPLES >= 20


def test_base_shapes_are_not_paired_with_each_other_on_the_mobile_wam():
    robot = wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, "ee", base_joints=MOBILE_WAM_BASE_JOINTS, base="differential",
                                     collision_groups=(1,))
    g = robot.collision
    base_shapes = {"wheel_l", "wheel_r", "wam_base", "ptu/geom0", "ptu_pan/geom0", "ptu_tilt/geom0"}
    assert base_shapes <= set(g.names)
    for a, b in robot.collision_pairs:
        assert not (a in base_shapes and b in base_shapes)
        assert {a, b} != {"wam_link1/geom0", "wam_link2/geom0"}      # adjacent
    assert ("wam_link2/geom0", "wam_link4/geom0") in robot.collision_pairs


def test_mjcf_contact_geoms_are_the_default_and_sit_where_mujoco_puts_them():
    import mujoco
    robot = wbc.sim.mobile_wam("differential")          # contype/conaffinity geoms only: the chassis and the deck
    assert robot.collision.names == ("chassis", "deck")
    arm = wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, "ee", arm_joints=MOBILE_WAM_ARM_JOINTS, collision_groups=(1,))
    m = mujoco.MjModel.from_xml_path(str(MOBILE_WAM_XML))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(5)
    q = arm.random_configuration(rng)
    for name, value in zip(arm.joint_names, q, strict=True):
        d.qpos[m.jnt_qposadr[m.joint(name).id]] = value
    mujoco.mj_kinematics(m, d)
    pd = arm.pair_distances([wbc.Obstacle.sphere(0.01, [5.0, 0.0, 0.0])])
    pd.update(q)
    for k, obj in enumerate(pd.geom_model.geometryObjects):
        if obj.name.startswith("obstacle:") or "/" not in obj.name:
            continue
        body = obj.name.split("/")[0]
        g = m.body_geomadr[m.body(body).id]
        assert np.allclose(pd.geom_data.oMg[k].translation, d.geom_xpos[g], atol=1e-6)
        assert np.allclose(pd.geom_data.oMg[k].rotation, d.geom_xmat[g].reshape(3, 3), atol=1e-6)


def test_the_broad_phase_skips_far_pairs(arm):
    near, far = wbc.Obstacle.sphere(0.1, [0.5, 0.0, 0.55]), wbc.Obstacle.sphere(0.1, [5.0, 5.0, 5.0])
    pd = arm.pair_distances([near, far])
    pd.update(np.zeros(4))
    assert pd.n_pairs == 8           # the four moving shapes with each obstacle (the base box is fixed, as they are)
    before = pd.queries
    m = pd.near(0.15)
    asked = pd.queries - before
    assert m == 1 and pd.pair_names[pd.index[0]] == "link4_0|obstacle:sphere0"
    assert 1 <= asked < 4            # no query for the far sphere, nor for the shapes far from the near one
    assert np.all(pd.lower_bounds()[4:] > 4.0)
    before = pd.queries
    pd.near()                        # without a bound every pair is asked
    assert pd.queries - before == 8


def test_one_configuration_is_queried_once_until_it_or_an_obstacle_changes(arm):
    near, far = wbc.Obstacle.sphere(0.1, [0.5, 0.0, 0.55]), wbc.Obstacle.sphere(0.1, [5.0, 5.0, 5.0])
    pd = arm.pair_distances([near, far], cached=False)
    q = np.zeros(4)
    pd.update(q)
    m, before = pd.near(0.15), pd.queries
    d = pd.d[:m].copy()
    pd.update(q.copy())              # the same configuration: nothing redone
    assert pd.near(0.15) == m and pd.queries == before and np.array_equal(pd.d[:m], d)
    T = np.eye(4)
    T[:3, 3] = [0.5, 0.0, 0.55]
    pd.place_obstacle(1, T)          # the far sphere moved onto the near one: the same q is placed again
    pd.update(q)
    assert pd.near(0.15) == 2 * m and pd.queries > before
    q[3] = 0.01                      # the same array, changed in place: a new configuration, queried again
    pd.update(q)
    before = pd.queries
    assert pd.near(0.15) >= 1 and pd.queries > before


def test_the_broad_phase_bounds_hold_as_the_robot_moves():
    # the bounding centres are gathered from live views of the placements: after each update they must be the
    # shapes' own, and each bound must stay below the pair's true distance
    robot = wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, "ee", base_joints=MOBILE_WAM_BASE_JOINTS, base="differential",
                                     collision_groups=(1,))
    T = np.eye(4)
    T[:3, 3] = [0.9, 0.0, 1.0]
    obstacles = [wbc.Obstacle.sphere(0.05, [0.8, 0.1, 1.1]), wbc.Obstacle.box([0.05, 0.2, 0.2], T, attached_to="base")]
    pd = robot.pair_distances(obstacles, True)
    rng = np.random.default_rng(4)
    for _ in range(5):
        pd.update(robot.random_configuration(rng, margin=0.2))
        for k, M in enumerate(pd.geom_data.oMg):
            if k in set(pd.first.tolist()) | set(pd.second.tolist()):
                assert np.allclose(pd._centre[k], M.act(np.zeros(3)), atol=1e-12)
        bounds = pd.lower_bounds()
        m = pd.near()
        assert m == pd.n_pairs and np.all(bounds[pd.index[:m]] <= pd.d[:m] + 1e-9)
        assert np.allclose(pd.p2[:m] - pd.p1[:m], pd.d[:m, None] * pd.normal[:m], atol=1e-12)


def test_obstacles_attached_to_the_base_ride_with_it():
    robot = wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, "ee", base_joints=MOBILE_WAM_BASE_JOINTS, base="differential",
                                     collision_groups=(1,))
    q = robot.neutral()
    q[robot.arm_idx] = [0.0, 0.6, 0.0, 1.8, 0.0, 0.6, 0.0]
    T = np.eye(4)
    T[:3, 3] = [1.2, 0.0, 1.0]
    ob = wbc.Obstacle.box([0.05, 0.3, 0.3], T, attached_to="base")
    d0 = robot.min_distance(q, [ob])
    q2 = q.copy()
    q2[robot.base_idx] = [3.0, -2.0, 1.1]
    assert robot.min_distance(q2, [ob]) == pytest.approx(d0, abs=1e-9)
    world = wbc.Obstacle.box([0.05, 0.3, 0.3], T)
    assert robot.min_distance(q, [world]) == pytest.approx(d0, abs=1e-9)
    assert abs(robot.min_distance(q2, [world]) - d0) > 0.1
    with pytest.raises(wbc.ConfigError, match="frame"):
        robot.min_distance(q, [wbc.Obstacle.sphere(0.1, [0, 0, 0], attached_to="no_such_frame")])
    near_gripper = wbc.Obstacle.sphere(0.01, [0.0, 0.0, 0.3], attached_to="gripper")    # a carried tool
    assert robot.min_distance(q, [near_gripper]) == pytest.approx(
        robot.min_distance(q2, [near_gripper]), abs=1e-9)


def test_a_description_without_collision_geometry_is_refused_for_collision_avoidance(tmp_path):
    path = tmp_path / "bare.urdf"
    path.write_text(write(tmp_path).read_text().replace("<collision", "<visual").replace("</collision>",
                                                                                          "</visual>"))
    bare = wbc.RobotModel.from_urdf(path, "ee")
    assert bare.collision.empty and bare.collision_pairs == ()
    with pytest.raises(wbc.ModelError, match="collision"):
        CollisionAvoidance(bare, [], self_collision=True)
    with pytest.raises(wbc.ModelError, match="contype"):
        CollisionAvoidance(bare, [wbc.Obstacle.sphere(0.1, [1, 0, 0])], self_collision=False)
