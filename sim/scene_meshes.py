"""Triangle meshes of a MuJoCo scene's visible geoms, grouped by body, and the bodies' poses for a viewer.

:class:`SceneMeshes` reads a compiled ``mujoco.MjModel`` once and turns every drawn geom into a triangle mesh in its
body's frame; a viewer (:class:`wbc.teleop.scene_view.SceneView`) places one node per body and moves the dynamic ones
with :meth:`SceneMeshes.poses`, so no mesh is ever re-sent. This is the only layer that reads MuJoCo: a viewer gets
plain numpy arrays.

Conventions
* Units SI (m). Vertices are (V, 3) float32 in the body frame (the geom's local ``pos``/``quat`` already applied),
  faces (F, 3) uint32, counter-clockwise seen from outside (outward normals by the right-hand rule).
* A pose is ``[x, y, z, qw, qx, qy, qz]`` (float64): the body frame in the world, MuJoCo's ``data.xpos`` and
  ``data.xquat`` (scalar-first unit quaternion, the ``wxyz`` viser expects); p_world = R(q) p_body + [x, y, z].
* Geom groups: the scene (``assets/scene.xml``, ``assets/mobile_wam.xml``, :mod:`wbc.sim.scene`) puts the geoms that
  collide and are also seen (chassis, deck, floor, board panel and hole rings, the plug's nose, shank and head) in
  group 0 and the visual-only ones (``contype`` 0: WAM links, wheels, housings, gripper, plug fins, tag plates and
  bracket) in group 1. No geom of either group duplicates another, so both are drawn (the cameras draw the same two,
  :data:`wbc.sim.cameras.CAMERA_GEOM_GROUPS`). The default, ``groups=(0, 1, 2)``, is MuJoCo's own viewer default: a
  model following the common convention of collision duplicates in group 3 is not drawn doubled either.
* Colour follows MuJoCo's rule: the geom's ``rgba`` unless it is the default (0.5, 0.5, 0.5, 1) and the geom has a
  material, then the material's. Geoms whose colour has alpha 0 are skipped. A material's 2D texture is given to a
  viewer only on a box with ``texrepeat`` 1 1 (the AprilTag plates): :attr:`MeshPart.texture` is then the image shown
  on the box's +z face. Any other textured geom (the checkered floor) gets the colour times the texture's mean colour.
* Bodies without a drawn geom are left out. A body is *static* when neither it nor any ancestor up to the world has a
  joint and it is not a mocap body: its pose never changes, so a viewer places it once (:meth:`static_poses`).
* Geom types: plane (finite: its half-sizes; a half-size 0 (infinite) becomes 5 m: a 10 m square), box, sphere,
  capsule, cylinder, ellipsoid (revolved meshes of 24 segments, 12 latitude bands; bounding boxes exact), mesh
  (the compiled ``mesh_vert``/``mesh_face``). Height fields and SDFs are not drawn (their names in :attr:`skipped`).
* A model edited after the meshes were built (the plant moves the board tag's geom for an occlusion fault) is not
  followed: the meshes are a snapshot of the geoms' sizes and local poses.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402

from wbc.errors import ConfigError  # noqa: E402
from wbc.geometry.rotations import matrix_from_quat  # noqa: E402

__all__ = ["MeshPart", "BodyMeshes", "SceneMeshes"]

_DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0], dtype=np.float32)
_PLANE_HALF_INFINITE = 5.0      # [m] half-size drawn for an infinite plane dimension
_SEGMENTS = 24                  # around the axis of revolved primitives (a multiple of 4: exact bounding boxes)
_BANDS = 12                     # latitude bands of a sphere (even: the equator is a ring)
_G = mujoco.mjtGeom


@dataclass(frozen=True, eq=False)
class MeshPart:
    """One drawn geom: ``vertices`` (V, 3) float32 [m] in its body's frame, ``faces`` (F, 3) uint32 (outward,
    counter-clockwise), ``rgba`` 4 floats in [0, 1]; ``geom_id`` its MuJoCo geom id.

    A textured tag plate also has ``texture`` (H, W, 3) uint8, the image printed on the box's +z face, upright seen
    from +z (row 0 along the face's +y edge, column 0 along its -x edge); ``texture_pose`` (7,) the face's centre and
    axes in the body frame ``[x, y, z, qw, qx, qy, qz]`` (face x right, y up, z out); ``texture_size`` (width along
    face x, height along face y) [m]."""

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    rgba: tuple[float, float, float, float]
    geom_id: int = -1
    texture: np.ndarray | None = None
    texture_pose: np.ndarray | None = None
    texture_size: tuple[float, float] | None = None


@dataclass(frozen=True, eq=False)
class BodyMeshes:
    """The drawn parts of one MuJoCo body (``body_id``); ``static``: its pose never changes (see the module)."""

    name: str
    static: bool
    parts: list[MeshPart] = field(default_factory=list)
    body_id: int = -1


# ---------------------------------------------------------------------------------------------------- primitives
def _lathe(profile: list[tuple[float, float]], n: int = _SEGMENTS) -> tuple[np.ndarray, np.ndarray]:
    """Surface of revolution about z of a (radius, z) profile running from bottom to top; a point of radius 0 is a
    pole (one vertex). Repeated points split the surface (sharp edges: separate vertices, no band between)."""
    th = 2.0 * np.pi * np.arange(n) / n
    c, s = np.cos(th), np.sin(th)
    verts, rings = [], []
    for r, z in profile:
        start = sum(len(v) for v in verts)
        if r == 0.0:
            verts.append(np.array([[0.0, 0.0, z]]))
            rings.append(np.full(n, start))
        else:
            verts.append(np.column_stack([r * c, r * s, np.full(n, z)]))
            rings.append(start + np.arange(n))
    faces = []
    j, k = np.arange(n), (np.arange(n) + 1) % n
    for i in range(len(profile) - 1):
        if profile[i] == profile[i + 1]:
            continue
        a, b = rings[i], rings[i + 1]
        faces.append(np.column_stack([a[j], a[k], b[k]]))
        faces.append(np.column_stack([a[j], b[k], b[j]]))
    f = np.concatenate(faces)
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]   # drop the poles' degenerate halves
    return np.concatenate(verts), f


def _sphere_profile(radius: float, z0: float = 0.0, lo: int = 0, hi: int = _BANDS) -> list[tuple[float, float]]:
    phi = -np.pi / 2 + np.pi * np.arange(lo, hi + 1) / _BANDS
    return [(0.0 if abs(p) == np.pi / 2 else radius * float(np.cos(p)), z0 + radius * float(np.sin(p))) for p in phi]


def _box(half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Box of half-sizes ``half``: 4 vertices per face (flat shading), 2 triangles per face."""
    verts, faces = [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            u, v = (axis + 1) % 3, (axis + 2) % 3          # (u, v, axis) right-handed: u x v = axis
            if sign < 0:
                u, v = v, u
            quad = np.zeros((4, 3))
            quad[:, axis] = sign * half[axis]
            quad[:, u] = np.array([-1, 1, 1, -1]) * half[u]
            quad[:, v] = np.array([-1, -1, 1, 1]) * half[v]
            base = 4 * len(verts)
            verts.append(quad)
            faces.append(base + np.array([[0, 1, 2], [0, 2, 3]]))
    return np.concatenate(verts), np.concatenate(faces)


def _primitive(model: mujoco.MjModel, g: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices and faces of geom ``g`` in its own frame, or None for a type that is not drawn."""
    t, size = int(model.geom_type[g]), np.asarray(model.geom_size[g], dtype=float)
    if t == _G.mjGEOM_PLANE:
        hx, hy = (float(v) if v > 0.0 else _PLANE_HALF_INFINITE for v in size[:2])
        return (np.array([[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]]),
                np.array([[0, 1, 2], [0, 2, 3]]))
    if t == _G.mjGEOM_BOX:
        return _box(size)
    if t == _G.mjGEOM_SPHERE:
        return _lathe(_sphere_profile(size[0]))
    if t == _G.mjGEOM_ELLIPSOID:
        v, f = _lathe(_sphere_profile(1.0))
        return v * size, f
    if t == _G.mjGEOM_CAPSULE:
        r, h = size[0], size[1]
        half = _BANDS // 2
        return _lathe(_sphere_profile(r, -h, 0, half) + _sphere_profile(r, h, half, _BANDS))
    if t == _G.mjGEOM_CYLINDER:
        r, h = size[0], size[1]
        return _lathe([(0.0, -h), (r, -h), (r, -h), (r, h), (r, h), (0.0, h)])
    if t == _G.mjGEOM_MESH:
        m = int(model.geom_dataid[g])
        va, vn = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
        fa, fn = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
        return np.array(model.mesh_vert[va:va + vn], dtype=float), np.array(model.mesh_face[fa:fa + fn])
    return None


def _texture(model: mujoco.MjModel, mat: int) -> tuple[np.ndarray | None, bool]:
    """(image (H, W, 3) uint8 of material ``mat``'s 2D RGB texture or None, whether it maps once onto a face)."""
    texid = np.asarray(model.mat_texid[mat]).ravel()
    t = int(texid[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] if texid.size > 1 else texid[0])
    if t < 0 or int(model.tex_type[t]) != int(mujoco.mjtTexture.mjTEXTURE_2D):
        return None, False
    h, w, c = int(model.tex_height[t]), int(model.tex_width[t]), int(model.tex_nchannel[t])
    a = int(model.tex_adr[t])
    img = np.asarray(model.tex_data[a:a + h * w * c], dtype=np.uint8).reshape(h, w, c)
    img = np.repeat(img, 3, axis=2) if c == 1 else img[:, :, :3]
    once = bool(np.allclose(model.mat_texrepeat[mat], 1.0)) and not bool(model.mat_texuniform[mat])
    return np.ascontiguousarray(img), once


def _safe_name(name: str, fallback: str) -> str:
    return name.replace("/", "_") if name else fallback


# ---------------------------------------------------------------------------------------------------- the meshes
class SceneMeshes:
    """The drawn geoms of ``model`` (a compiled ``mujoco.MjModel``) as meshes per body (see the module docstring).

    ``groups``: the geom groups drawn (MuJoCo's 0..5; default 0, 1, 2). Attributes: ``bodies`` (list of
    :class:`BodyMeshes`, MuJoCo body order), ``static_names`` and ``dynamic_names`` (the order of
    :meth:`static_poses` and :meth:`poses`), ``skipped`` (names of geoms of a type that is not drawn).
    """

    def __init__(self, model: mujoco.MjModel, groups: tuple[int, ...] = (0, 1, 2)) -> None:
        if not isinstance(model, mujoco.MjModel):
            raise ConfigError(f"SceneMeshes needs a compiled mujoco.MjModel; got {type(model).__name__}")
        try:
            groups = tuple(int(g) for g in groups)
        except (TypeError, ValueError):
            raise ConfigError(f"groups must be geom group numbers 0..5; got {groups!r}") from None
        if not groups or any(not 0 <= g < mujoco.mjNGROUP for g in groups):
            raise ConfigError(f"groups must be a non-empty set of geom groups 0..{mujoco.mjNGROUP - 1}; got {groups}")
        self.groups = groups
        self._nbody = int(model.nbody)
        self.skipped: list[str] = []
        parts: dict[int, list[MeshPart]] = {}
        for g in range(model.ngeom):
            if int(model.geom_group[g]) not in groups:
                continue
            part = self._part(model, g)
            if part is not None:
                parts.setdefault(int(model.geom_bodyid[g]), []).append(part)
        self.bodies = [BodyMeshes(_safe_name(model.body(b).name, f"body{b}"), self._is_static(model, b), parts[b], b)
                       for b in sorted(parts)]
        self.static_names = [b.name for b in self.bodies if b.static]
        self.dynamic_names = [b.name for b in self.bodies if not b.static]
        self._static_ids = np.array([b.body_id for b in self.bodies if b.static], dtype=np.intp)
        self._dynamic_ids = np.array([b.body_id for b in self.bodies if not b.static], dtype=np.intp)
        self._buf = np.zeros((len(self._dynamic_ids), 7))
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)     # static bodies sit where the model puts them, whatever qpos
        self._static = np.hstack([data.xpos[self._static_ids], data.xquat[self._static_ids]])

    @classmethod
    def from_plant(cls, plant, groups: tuple[int, ...] = (0, 1, 2)) -> SceneMeshes:
        """The meshes of ``plant``'s model (:class:`wbc.sim.Plant`, or anything with a ``.model`` MjModel)."""
        model = getattr(plant, "model", None)
        if not isinstance(model, mujoco.MjModel):
            raise ConfigError(f"from_plant needs a plant with a .model (mujoco.MjModel); got {type(plant).__name__}")
        return cls(model, groups)

    @staticmethod
    def _is_static(model: mujoco.MjModel, b: int) -> bool:
        while b > 0:
            if int(model.body_jntnum[b]) > 0 or int(model.body_mocapid[b]) >= 0:
                return False
            b = int(model.body_parentid[b])
        return True

    def _part(self, model: mujoco.MjModel, g: int) -> MeshPart | None:
        name = _safe_name(model.geom(g).name, f"geom{g}")
        rgba = np.array(model.geom_rgba[g], dtype=np.float32)
        mat = int(model.geom_matid[g])
        if mat >= 0 and np.array_equal(rgba, _DEFAULT_RGBA):
            rgba = np.array(model.mat_rgba[mat], dtype=np.float32)
        if rgba[3] <= 0.0:
            return None
        mesh = _primitive(model, g)
        if mesh is None:
            self.skipped.append(name)
            return None
        v, f = mesh
        R, p = matrix_from_quat(model.geom_quat[g]), np.asarray(model.geom_pos[g], dtype=float)
        texture = tex_pose = tex_size = None
        if mat >= 0:
            img, once = _texture(model, mat)
            if img is not None and once and int(model.geom_type[g]) == _G.mjGEOM_BOX:
                size = np.asarray(model.geom_size[g], dtype=float)
                texture, tex_size = img, (2.0 * float(size[0]), 2.0 * float(size[1]))
                tex_pose = np.concatenate([p + R[:, 2] * size[2], np.asarray(model.geom_quat[g], dtype=float)])
            elif img is not None:
                rgba = rgba * np.append(img.reshape(-1, 3).mean(axis=0) / 255.0, 1.0).astype(np.float32)
        return MeshPart(name=name, vertices=np.ascontiguousarray(v @ R.T + p, dtype=np.float32),
                        faces=np.ascontiguousarray(f, dtype=np.uint32),
                        rgba=tuple(float(min(1.0, max(0.0, c))) for c in rgba), geom_id=g,
                        texture=texture, texture_pose=tex_pose, texture_size=tex_size)

    # ------------------------------------------------------------------ poses
    def static_poses(self) -> np.ndarray:
        """(n_static, 7) poses ``[x, y, z, qw, qx, qy, qz]`` of the static bodies, ``static_names`` order (a copy)."""
        return self._static.copy()

    def poses(self, source, out: np.ndarray | None = None) -> np.ndarray:
        """(n_dynamic, 7) poses ``[x, y, z, qw, qx, qy, qz]`` (world, [m]) of the dynamic bodies in ``dynamic_names``
        order, read from ``source`` (a plant with ``.data`` or a ``mujoco.MjData`` after ``mj_forward``/``mj_step``).

        Written into ``out`` (a float64 (n_dynamic, 7) array) or, by default, into one preallocated buffer that the
        next call overwrites: copy it, or pass ``out``, to hand it to another thread. About 3.5 us (13 bodies)."""
        data = source if isinstance(source, mujoco.MjData) else getattr(source, "data", None)
        if not isinstance(data, mujoco.MjData):
            raise ConfigError(f"poses needs a plant with .data or a mujoco.MjData; got {type(source).__name__}")
        if data.xpos.shape[0] != self._nbody:
            raise ConfigError(f"the data has {data.xpos.shape[0]} bodies; these meshes' model has {self._nbody}")
        buf = self._buf
        if out is not None:
            if not (isinstance(out, np.ndarray) and out.shape == buf.shape and out.dtype == np.float64):
                raise ConfigError(f"out must be a float64 array of shape {buf.shape}")
            buf = out
        ids = self._dynamic_ids
        np.concatenate((data.xpos[ids], data.xquat[ids]), axis=1, out=buf)
        return buf

    def __repr__(self) -> str:
        n = sum(len(b.parts) for b in self.bodies)
        return (f"SceneMeshes({len(self.bodies)} bodies ({len(self.dynamic_names)} dynamic), {n} parts, "
                f"groups {self.groups})")
