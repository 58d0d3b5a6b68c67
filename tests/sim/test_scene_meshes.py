"""SceneMeshes: the drawn geoms of a MuJoCo model as body-frame meshes, and the bodies' poses."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from wbc.sim import BodyMeshes, MeshPart, SceneMeshes

from wbc.errors import ConfigError

MJCF = """
<mujoco>
  <asset>
    <material name="red" rgba="1 0 0 1"/>
    <texture name="chk" type="2d" builtin="checker" rgb1="1 1 1" rgb2="0 0 0" width="8" height="8"/>
    <material name="chk" texture="chk"/>
    <mesh name="tet" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1" face="0 2 1  0 1 3  0 3 2  1 2 3"/>
  </asset>
  <worldbody>
    <geom name="ground" type="plane" size="0 0 0.1"/>
    <body name="table" pos="1 0 0.5" euler="0 0 0.4">
      <geom name="top" type="box" size="0.3 0.2 0.01" pos="0 0 0.1" euler="0.1 0.2 0.3" rgba="0.2 0.3 0.4 1"/>
      <geom name="mat" type="plane" size="0.2 0.1 0.01" pos="0 0 0.2" material="chk"/>
      <geom name="plate" type="box" size="0.05 0.04 0.001" pos="0.1 0 0.3" euler="0.5 0 0" material="chk"/>
      <body name="lamp" pos="0 0 0.3">
        <geom name="bulb" type="sphere" size="0.03" material="red"/>
      </body>
    </body>
    <body name="arm" pos="0 0 1">
      <joint name="hinge" type="hinge" axis="0 1 0"/>
      <geom name="cap" type="capsule" size="0.02 0.1" pos="0.1 0 0" quat="0.7071068 0 0.7071068 0"/>
      <geom name="cyl" type="cylinder" size="0.03 0.05" pos="0 0.1 0" euler="0.3 0.2 0.1" rgba="0 1 0 0.5"/>
      <geom name="ball" type="sphere" size="0.04" pos="0 -0.1 0.02"/>
      <geom name="egg" type="ellipsoid" size="0.03 0.05 0.07" pos="0.05 0.05 0.1" euler="0.7 -0.2 1.1"/>
      <geom name="tet" type="mesh" mesh="tet" pos="0.2 0 0" euler="0 0.3 0"/>
      <geom name="ghost" type="box" size="0.1 0.1 0.1" rgba="1 1 1 0"/>
      <geom name="collision_copy" type="sphere" size="0.05" group="3"/>
      <body name="forearm" pos="0.2 0 0">
        <geom name="fore" type="box" size="0.05 0.01 0.02" material="red" rgba="0 0 1 1"/>
      </body>
    </body>
    <body name="puck" pos="0.5 0.5 0.2">
      <freejoint/>
      <geom name="puck_g" type="cylinder" size="0.05 0.01" material="red"/>
    </body>
    <body name="target" mocap="true" pos="0 1 1">
      <geom name="target_g" type="box" size="0.01 0.02 0.03" contype="0" conaffinity="0"/>
    </body>
    <body name="empty"><site name="s"/></body>
  </worldbody>
</mujoco>
"""

G = mujoco.mjtGeom
SYMMETRIC = {int(t) for t in (G.mjGEOM_BOX, G.mjGEOM_SPHERE, G.mjGEOM_ELLIPSOID, G.mjGEOM_CYLINDER, G.mjGEOM_CAPSULE)}


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(MJCF)


@pytest.fixture(scope="module")
def meshes(model) -> SceneMeshes:
    return SceneMeshes(model)


def _parts(meshes: SceneMeshes) -> dict[str, MeshPart]:
    return {p.name: p for b in meshes.bodies for p in b.parts}


def _mat(q: np.ndarray) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, dtype=float))
    return R.reshape(3, 3)


def _random_data(model, seed: int = 3) -> mujoco.MjData:
    rng = np.random.default_rng(seed)
    d = mujoco.MjData(model)
    d.qpos[model.joint("hinge").qposadr[0]] = rng.uniform(-3, 3)
    a = model.jnt_qposadr[model.body("puck").jntadr[0]]          # the puck's free joint
    d.qpos[a:a + 3] = rng.normal(size=3)
    q = rng.normal(size=4)
    d.qpos[a + 3:a + 7] = q / np.linalg.norm(q)
    d.mocap_pos[0] = rng.normal(size=3)
    q = rng.normal(size=4)
    d.mocap_quat[0] = q / np.linalg.norm(q)
    mujoco.mj_forward(model, d)
    return d


def _world_poses(meshes: SceneMeshes, d) -> dict[str, np.ndarray]:
    poses = dict(zip(meshes.dynamic_names, meshes.poses(d), strict=True))
    poses.update(zip(meshes.static_names, meshes.static_poses(), strict=True))
    return poses


def test_parts_bodies_and_colours(meshes, model):
    assert all(isinstance(b, BodyMeshes) for b in meshes.bodies)
    by_body = {b.name: sorted(p.name for p in b.parts) for b in meshes.bodies}
    assert by_body == {"world": ["ground"], "table": ["mat", "plate", "top"], "lamp": ["bulb"],
                       "arm": ["ball", "cap", "cyl", "egg", "tet"], "forearm": ["fore"], "puck": ["puck_g"],
                       "target": ["target_g"]}   # ghost (alpha 0) and collision_copy (group 3) skipped; empty left out
    parts = _parts(meshes)
    assert parts["bulb"].rgba == (1.0, 0.0, 0.0, 1.0)                    # default rgba: the material's
    assert parts["fore"].rgba == (0.0, 0.0, 1.0, 1.0)                    # the geom's rgba wins over the material
    assert parts["puck_g"].rgba == (1.0, 0.0, 0.0, 1.0)
    assert parts["ball"].rgba == (0.5, 0.5, 0.5, 1.0)                    # no material: MuJoCo's default grey
    assert np.allclose(parts["top"].rgba, (0.2, 0.3, 0.4, 1.0))
    assert np.allclose(parts["cyl"].rgba, (0.0, 1.0, 0.0, 0.5))
    assert np.allclose(parts["mat"].rgba, (0.5, 0.5, 0.5, 1.0), atol=0.02)   # untextured view: the checker's mean
    for p in parts.values():
        assert p.vertices.dtype == np.float32 and p.vertices.shape[1] == 3
        assert p.faces.dtype == np.uint32 and p.faces.shape[1] == 3 and p.faces.max() < len(p.vertices)
        assert all(0.0 <= c <= 1.0 for c in p.rgba) and len(p.rgba) == 4
    assert "collision_copy" in _parts(SceneMeshes(model, groups=(0, 3)))


def test_static_and_dynamic(meshes, model):
    assert meshes.static_names == ["world", "table", "lamp"]
    assert meshes.dynamic_names == ["arm", "forearm", "puck", "target"]    # a joint above, a free joint, mocap
    for b in meshes.bodies:
        assert b.static == (model.body_weldid[b.body_id] == 0)
    assert meshes.static_poses().shape == (3, 7) and meshes.poses(mujoco.MjData(model)).shape == (4, 7)


def test_centroids_follow_the_geoms_at_a_random_configuration(meshes, model):
    d = _random_data(model)
    poses = _world_poses(meshes, d)
    n = 0
    for b in meshes.bodies:
        p, q = poses[b.name][:3], poses[b.name][3:]
        assert np.allclose(p, d.xpos[b.body_id]) and np.allclose(q, d.xquat[b.body_id])
        R = _mat(q)
        for part in b.parts:
            world = part.vertices.astype(float) @ R.T + p
            g = part.geom_id
            if int(model.geom_type[g]) in SYMMETRIC:
                assert np.abs(world.mean(axis=0) - d.geom_xpos[g]).max() < 1e-5, part.name
                n += 1
            if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:     # every vertex where MuJoCo puts it
                m = model.geom_dataid[g]
                local = model.mesh_vert[model.mesh_vertadr[m]:model.mesh_vertadr[m] + model.mesh_vertnum[m]]
                expected = local @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g]
                assert np.abs(world - expected).max() < 1e-5
                assert len(part.faces) == model.mesh_facenum[m]
    assert n == 10


def test_bounding_boxes_match_the_sizes(meshes, model):
    for part in _parts(meshes).values():
        g = part.geom_id
        R = _mat(model.geom_quat[g])
        local = (part.vertices.astype(float) - model.geom_pos[g]) @ R       # back into the geom's frame
        s = model.geom_size[g]
        half = {G.mjGEOM_BOX: s, G.mjGEOM_SPHERE: [s[0]] * 3, G.mjGEOM_ELLIPSOID: s,
                G.mjGEOM_CYLINDER: [s[0], s[0], s[1]], G.mjGEOM_CAPSULE: [s[0], s[0], s[1] + s[0]],
                G.mjGEOM_PLANE: [s[0] or 5.0, s[1] or 5.0, 0.0]}.get(int(model.geom_type[g]))
        if half is None:
            continue
        assert np.allclose(local.max(axis=0), half, atol=1e-6), part.name
        assert np.allclose(local.min(axis=0), -np.asarray(half), atol=1e-6), part.name


def test_closed_meshes_face_outwards(meshes, model):
    for part in _parts(meshes).values():
        g = part.geom_id
        t, s = int(model.geom_type[g]), model.geom_size[g]
        if t == G.mjGEOM_PLANE:
            continue
        v = part.vertices.astype(float)[part.faces.astype(np.intp)]
        volume = np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0   # > 0: outward normals
        exact = {G.mjGEOM_BOX: 8 * np.prod(s), G.mjGEOM_SPHERE: 4 / 3 * np.pi * s[0] ** 3,
                 G.mjGEOM_ELLIPSOID: 4 / 3 * np.pi * np.prod(s), G.mjGEOM_CYLINDER: 2 * np.pi * s[0] ** 2 * s[1],
                 G.mjGEOM_CAPSULE: np.pi * s[0] ** 2 * (2 * s[1] + 4 / 3 * s[0]),
                 G.mjGEOM_MESH: 0.1 ** 3 / 6}[t]
        assert 0.95 * exact < volume <= exact * (1 + 1e-6), part.name


def test_texture_on_a_box_face(meshes, model):
    plate = _parts(meshes)["plate"]
    assert plate.texture is not None and plate.texture.dtype == np.uint8 and plate.texture.shape == (8, 8, 3)
    assert plate.texture_size == pytest.approx((0.1, 0.08))
    g = plate.geom_id
    face = model.geom_pos[g] + _mat(model.geom_quat[g])[:, 2] * model.geom_size[g][2]
    assert np.allclose(plate.texture_pose[:3], face) and np.allclose(plate.texture_pose[3:], model.geom_quat[g])
    assert _parts(meshes)["mat"].texture is None and _parts(meshes)["top"].texture is None


def test_poses_buffer_and_out(meshes, model):
    d = _random_data(model, seed=5)
    a = meshes.poses(d)
    assert meshes.poses(d) is a                     # one preallocated buffer
    out = np.zeros_like(a)
    assert meshes.poses(d, out=out) is out and np.array_equal(out, a)
    ids = [model.body(n).id for n in meshes.dynamic_names]
    assert np.array_equal(a, np.hstack([d.xpos[ids], d.xquat[ids]]))


def test_bad_input_raises_config_error(meshes, model):
    for bad in ("scene.xml", None, mujoco.MjData(model)):
        with pytest.raises(ConfigError, match="MjModel"):
            SceneMeshes(bad)
    for groups in ((), (6,), (-1,), ("a",), 3):
        with pytest.raises(ConfigError, match="groups"):
            SceneMeshes(model, groups=groups)
    with pytest.raises(ConfigError, match="plant"):
        SceneMeshes.from_plant(object())
    with pytest.raises(ConfigError, match="MjData"):
        meshes.poses(np.zeros((4, 7)))
    other = mujoco.MjModel.from_xml_string("<mujoco><worldbody><body><freejoint/><geom size='1'/></body>"
                                           "</worldbody></mujoco>")
    with pytest.raises(ConfigError, match="bodies"):
        meshes.poses(mujoco.MjData(other))
    for out in (np.zeros((3, 7)), np.zeros((4, 7), dtype=np.float32), [[0.0] * 7] * 4):
        with pytest.raises(ConfigError, match="out"):
            meshes.poses(mujoco.MjData(model), out=out)


# ---------------------------------------------------------------------------------------------------- the real scene
@pytest.fixture(scope="module")
def plant():
    from wbc.sim import Plant

    from wbc.trials.insertion_trial import default_scene

    p = Plant.from_scene(default_scene(), seed=0)
    yield p
    p.close()


def test_real_scene_meshes(plant):
    from wbc.sim.tags import tag_image

    meshes = SceneMeshes.from_plant(plant)
    names = {b.name for b in meshes.bodies}
    assert {f"wam_link{i}" for i in range(1, 8)} | {"gripper", "base", "board", "plug", "world"} <= names
    bodies = {b.name: b for b in meshes.bodies}
    assert bodies["board"].static and bodies["world"].static and not bodies["plug"].static
    assert not any(bodies[f"wam_link{i}"].static for i in range(1, 8))
    assert len(bodies["plug"].parts) == 7 and len(bodies["board"].parts) == 6 + 36 + 1
    assert meshes.skipped == []
    for b in meshes.bodies:
        for p in b.parts:
            assert len(p.vertices) and len(p.faces) and np.isfinite(p.vertices).all(), p.name
    # the tag plates carry their images, placed on the printed face (the tag site)
    tag = next(p for p in bodies["board"].parts if p.name == "board_tag")
    assert np.array_equal(tag.texture[:, :, 0], tag_image(0)) and tag.texture_size == pytest.approx((0.15875,) * 2)
    site = plant.model.site("board_tag")
    assert np.allclose(tag.texture_pose[:3], site.pos, atol=1e-9) and np.allclose(tag.texture_pose[3:], site.quat)
    assert next(p for p in bodies["gripper"].parts if p.name == "wrist_tag").texture is not None
    # static poses: where MuJoCo has the static bodies
    ids = [plant.model.body(n).id for n in meshes.static_names]
    assert np.allclose(meshes.static_poses(), np.hstack([plant.data.xpos[ids], plant.data.xquat[ids]]))


def test_real_scene_poses_follow_the_plant(plant):
    meshes = SceneMeshes.from_plant(plant)
    before = meshes.poses(plant).copy()
    plant.command_base(0.2, 0.0)
    ids = [plant.model.body(n).id for n in meshes.dynamic_names]
    for _ in range(5):
        for _ in range(10):
            plant.heartbeat()
            plant.step()
        P = meshes.poses(plant)
        assert np.isfinite(P).all()
        assert np.array_equal(P, np.hstack([plant.data.xpos[ids], plant.data.xquat[ids]]))
    base = meshes.dynamic_names.index("base")
    assert P[base, 0] - before[base, 0] > 1e-3                   # the base drove forward
    assert np.allclose(np.linalg.norm(P[:, 3:], axis=1), 1.0)
