"""The insertion scene: robot description shared with the controller, board and holes, contact settings, tags."""

from __future__ import annotations

import math

import cv2
import mujoco
import numpy as np
import pytest
import wbc.sim
from wbc.sim import plane_drawing as CP
from wbc.sim import scene as S
from wbc.sim.tags import BOARD_TAG, WRIST_TAG, tag_corners, tag_image

import wbc


@pytest.fixture(scope="module")
def scene():
    return S.build_scene()


def _site_pose(m, d, name):
    T = np.eye(4)
    T[:3, :3] = d.site(name).xmat.reshape(3, 3)
    T[:3, 3] = d.site(name).xpos
    return T


def test_scene_robot_is_the_controllers_robot(scene):
    """FK of the scene's ee (and flange) equals wbc.sim.mobile_wam's, for random configurations."""
    robot = wbc.sim.mobile_wam()
    m = scene.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = robot.random_configuration(rng, base_range=2.0)
        for name, value in zip(robot.joint_names, q, strict=True):
            d.qpos[m.joint(name).qposadr[0]] = value
        mujoco.mj_kinematics(m, d)
        for frame in ("ee", "flange"):
            err = np.abs(_site_pose(m, d, frame) - robot.fk(q, frame)).max()
            assert err < 1e-9, (frame, err)


def test_physics_options_are_the_measured_ones(scene):
    m = scene.model
    assert m.opt.timestep == pytest.approx(0.001)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert m.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON
    assert m.opt.iterations == 100
    plug_geoms = {m.geom(g).id for g in S.PLUG_COLLISION_GEOMS}
    floor = m.geom("floor").id
    board = m.body("board").id
    n_board = 0
    for i in range(m.npair):
        pair = {m.pair_geom1[i], m.pair_geom2[i]}
        assert pair & plug_geoms
        if floor in pair:
            continue
        assert all(m.geom_bodyid[g] == board for g in pair - plug_geoms)
        n_board += 1
        np.testing.assert_allclose(m.pair_solref[i], [0.002, 1.0])
        np.testing.assert_allclose(m.pair_solreffriction[i], [0.02, 1.0])
        np.testing.assert_allclose(m.pair_solimp[i], [0.95, 0.99, 0.0005, 0.5, 2.0])
        assert m.pair_dim[i] == 3 and m.pair_friction[i][0] == pytest.approx(0.3) and m.pair_margin[i] == 0.0
    # nose, shank and head meet every board geom
    board_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == board and m.geom_contype[g]]
    n_rings = sum(1 for g in board_geoms if m.geom(g).name.startswith("hole_"))
    assert n_rings == 3 * scene.config.hole_boxes
    assert n_board == len(S.PLUG_COLLISION_GEOMS) * len(board_geoms)
    # the plug takes part in no default collision (only the explicit pairs)
    for g in plug_geoms:
        assert m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0


def test_three_holes_50mm_apart_radius_3mm(scene):
    cfg = scene.config
    centres = scene.hole_centers_world
    assert np.linalg.norm(centres[0] - centres[1]) == pytest.approx(0.05)
    assert np.linalg.norm(centres[2] - centres[1]) == pytest.approx(0.05)
    np.testing.assert_allclose(centres[1], S.default_board_pose()[:3, 3])
    m = scene.model
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    for k, name in enumerate(S.HOLES):
        # each ring box's inner face lies at the hole radius (the apothem of a regular polygon)
        centre = centres[k]
        for i in range(cfg.hole_boxes):
            g = m.geom(f"hole_{name}_{i:02d}")
            R = d.geom_xmat[g.id].reshape(3, 3)
            inner = d.geom_xpos[g.id] - R[:, 0] * m.geom_size[g.id][0]
            radial = inner - centre
            radial -= (radial @ scene.T_world_board[:3, 2]) * scene.T_world_board[:3, 2]
            assert np.linalg.norm(radial) == pytest.approx(cfg.hole_radius, abs=1e-6)
        # a probe of the hole's radius passes through; a slightly larger one touches a ring box
        assert _probe_hits(m, d, centre, scene.T_world_board, 0.95 * cfg.hole_radius) is False
        corner = cfg.hole_radius / math.cos(math.pi / cfg.hole_boxes)
        assert _probe_hits(m, d, centre, scene.T_world_board, 1.05 * corner)


def _probe_hits(m, d, centre, T_board, radius) -> bool:
    """True if a ring of rays parallel to the hole's axis, at ``radius`` from it, hits a board geom."""
    z = T_board[:3, 2]
    x, y = T_board[:3, 0], T_board[:3, 1]
    board = m.body("board").id
    geomid = np.zeros(1, dtype=np.int32)
    for a in np.linspace(0.0, 2.0 * math.pi, 48, endpoint=False):
        start = centre + radius * (math.cos(a) * x + math.sin(a) * y) + 0.01 * z
        dist = mujoco.mj_ray(m, d, start, -z, None, 1, -1, geomid)
        if dist >= 0 and dist < 0.02 and m.geom_bodyid[geomid[0]] == board:
            return True
    return False


def test_board_pose_is_a_parameter():
    T = S.default_board_pose(distance=1.2, height=0.95, lateral=0.3)
    sc = S.build_scene(board_pose=T)
    np.testing.assert_allclose(sc.hole_centers_world[1], [1.2, 0.3, 0.95])
    d = mujoco.MjData(sc.model)
    mujoco.mj_kinematics(sc.model, d)
    np.testing.assert_allclose(d.site("hole_target").xpos, [1.2, 0.3, 0.95], atol=1e-12)
    # surface faces -x: the board's +z is the world's -x
    np.testing.assert_allclose(d.site("board_frame").xmat.reshape(3, 3)[:, 2], [-1.0, 0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("bad", [
    {"board_pose": np.diag([1.0, 1.0, -1.0, 1.0])},
    {"board_pose": np.full((4, 4), np.nan)},
    {"hole_radius": 0.02},
    {"hole_boxes": 3},
    {"plug_mass": 0.0},
    {"timestep": 0.002},
    {"arm_kp": (1.0, 2.0)},
])
def test_bad_scene_parameters_raise(bad):
    with pytest.raises(wbc.ConfigError):
        S.build_scene(**bad)


def test_unknown_scene_parameter_names_the_valid_ones():
    with pytest.raises(wbc.ConfigError, match="hole_radius"):
        S.build_scene(hole_radious=0.003)


def test_tag_images_decode_as_36h11():
    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11))
    for tag in (BOARD_TAG, WRIST_TAG):
        png = cv2.imread(str(S.ASSETS_DIR / tag.png_name), cv2.IMREAD_GRAYSCALE)
        np.testing.assert_array_equal(png, tag_image(tag.tag_id))      # the committed file is the generated one
        img = cv2.copyMakeBorder(png, 40, 40, 40, 40, cv2.BORDER_CONSTANT, value=255)
        _, ids, _ = det.detectMarkers(img)
        assert ids is not None and ids.ravel().tolist() == [tag.tag_id]
    assert BOARD_TAG.black_size == pytest.approx(0.127)
    assert BOARD_TAG.total_size == pytest.approx(0.127 * 10 / 8)


def test_rendered_tags_decode_with_the_projected_corner_order():
    """Both cameras see the board tag as id 0 with OpenCV's corner order at the projected true corners; with the
    arm deployed the left camera sees the wrist tag (id 1). Clean images (no degradation)."""
    from wbc.sim import GroundTruth, Plant, PlantConfig, approach_pose, solve_arm

    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11))
    clean = PlantConfig(camera_degradation=None)

    def check(plant, tag, cameras):
        for cam, img in zip(("left", "right"), plant.camera_images(), strict=True):
            if cam not in cameras:
                continue
            assert img.shape == (768, 1024, 3) and img.dtype == np.uint8
            corners, ids, _ = det.detectMarkers(cv2.cvtColor(img, cv2.COLOR_RGB2GRAY))
            assert ids is not None and tag.tag_id in ids.ravel(), (cam, ids)
            found = corners[list(ids.ravel()).index(tag.tag_id)][0]
            T_wc = GroundTruth(plant).camera_pose(cam)
            T_wt = GroundTruth(plant).site_pose(tag.name)
            P = tag_corners(tag.black_size) @ T_wt[:3, :3].T + T_wt[:3, 3]
            Pc = (P - T_wc[:3, 3]) @ T_wc[:3, :3]
            uv = Pc @ plant.camera_intrinsics(cam).T
            uv = uv[:, :2] / uv[:, 2:]
            assert np.abs(found - uv).max() < 2.0, (cam, found, uv)

    plant = wbc.sim.Plant(seed=0, pan_tilt=(-0.3, -0.25), config=clean)
    try:
        plant.camera_images()
    except wbc.ConfigError as e:
        plant.close()
        pytest.skip(f"optional hardware: no OpenGL for offscreen rendering ({e})")
    try:
        check(plant, BOARD_TAG, ("left", "right"))
        left, right = plant.camera_images()
        assert not np.array_equal(left, right)
    finally:
        plant.close()
    robot = wbc.sim.mobile_wam()
    sc = S.build_scene()
    q = solve_arm(robot, approach_pose(sc, standoff=0.05))
    plant = Plant.from_scene(sc, seed=0, arm_q=q, pan_tilt=(-0.3, -0.25), config=clean)
    try:
        check(plant, WRIST_TAG, ("left",))
    finally:
        plant.close()


def test_the_floor_is_drawn_coarse_but_collides_and_frames_as_an_infinite_plane(scene):
    m = scene.model
    raw = S.build_spec().compile()                    # the floor as scene.xml writes it: infinite
    f = m.geom("floor").id
    assert tuple(raw.geom_size[f]) == (0.0, 0.0, 0.05)
    # drawn as a finite square of MuJoCo's reach for an infinite plane, in 2 m cells, the checker per metre
    reach = 1.05 * m.vis.map.zfar * m.stat.extent + 2.0 / m.mat_texrepeat[m.geom_matid[f], 0]
    assert reach <= m.geom_size[f, 0] < reach + 0.125 and m.geom_size[f, 0] == m.geom_size[f, 1]
    assert m.geom_size[f, 2] == CP.PLANE_DRAW_CELL_M / 2 and m.mat_texuniform[m.geom_matid[f]]
    # the model's extent (clipping planes) is the infinite floor's, and a ball far beyond the square still lands on it
    assert m.stat.extent == raw.stat.extent and np.array_equal(m.stat.center, raw.stat.center)
    ball = mujoco.MjModel.from_xml_string(
        '<mujoco><statistic extent="1" center="0 0 0"/><worldbody><geom name="floor" type="plane" size="0 0 0.05"/>'
        '<body pos="100 0 0.5"><freejoint/><geom type="sphere" size="0.1"/></body></worldbody></mujoco>')
    assert CP.coarse_planes(ball).geom_size[0, 0] < 60.0
    d = mujoco.MjData(ball)
    for _ in range(1000):
        mujoco.mj_step(ball, d)
    assert d.qpos[2] == pytest.approx(0.1, abs=0.01)
    with pytest.raises(wbc.ConfigError, match="cell"):
        CP.coarse_planes(ball, cell=0.0)
