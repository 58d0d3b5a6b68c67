"""MuJoCo's own reading of an MJCF file, by which the controller's Pinocchio model of it is corrected and checked.

:meth:`wbc.RobotModel.from_mjcf` builds its kinematics with Pinocchio's MJCF reader, which gets some files wrong
without a word; wbc.model.mjcf_check corrects and checks that model with this class, which compiles the file with
MuJoCo (only to read it: the plant's MuJoCo state is wbc.sim's) and answers:

* :attr:`root_placements`: the pose in the world of each body hung directly under ``<worldbody>`` without a joint,
  read from the compiled ``body_pos``/``body_quat``, so whatever the file wrote (``quat``, ``euler``, ``axisangle``,
  ``xyaxes``, ``zaxis``, degrees or radians) arrives as one (4, 4) matrix;
* :attr:`joint_names`: the named hinge and slide joints, in MuJoCo's order;
* :attr:`body_joints`: the named joints of each named body, in the order the file writes them (a body holding
  several becomes one composite joint in Pinocchio);
* :attr:`framed_joints` and :attr:`first_root`: what explains a joint Pinocchio left out (it reads nothing below a
  ``<frame>`` element and only the first body tree under ``<worldbody>``);
* :meth:`poses`: the world poses of the named bodies and sites for a configuration given by joint name;
* :attr:`keyframes`: the file's named keyframes (``<keyframe><key name=... qpos=...>``), each as {joint: value}
  over the named hinge and slide joints: the description's named postures;
* :attr:`geoms`: every geom of a named body as compiled (type, sizes, pose in its body, collision bits, group, a
  mesh's vertices), from which wbc.model.collision_geometry builds the controller's collision shapes.

Joint positions mean what they mean in MuJoCo's ``qpos``: a value ``x`` for a hinge with ``ref="r"`` is ``qpos = x``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping

import mujoco
import numpy as np

from wbc.errors import ModelError
from wbc.model.collision_geometry import MjcfGeom

_HINGE_SLIDE = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


def _pose(pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """(4, 4) homogeneous pose from a position [m] and a unit quaternion (w, x, y, z)."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
    T = np.eye(4)
    T[:3, :3] = R.reshape(3, 3)
    T[:3, 3] = pos
    return T


def _framed_joints(path: str) -> frozenset[str]:
    """Names of the joints written below a ``<frame>`` element of the file itself (included files are not read)."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return frozenset()
    names = set()
    for frame in root.iter("frame"):
        for joint in frame.iter("joint"):
            if joint.get("name"):
                names.add(joint.get("name"))
    return frozenset(names)


class MjcfReference:
    """An MJCF file compiled by MuJoCo, answering the questions of the module docstring.

    Raises :class:`wbc.ModelError` when MuJoCo cannot compile the file.
    """

    def __init__(self, path: str) -> None:
        try:
            m = mujoco.MjModel.from_xml_path(str(path))
        except ValueError as e:
            raise ModelError(f"MuJoCo cannot compile MJCF {str(path)!r}: {e}") from e
        self.path = str(path)
        self._m = m
        self._d = mujoco.MjData(m)
        self.root_placements: dict[str, np.ndarray] = {
            m.body(b).name: _pose(m.body_pos[b], m.body_quat[b])
            for b in range(1, m.nbody)
            if m.body_parentid[b] == 0 and m.body_jntnum[b] == 0 and m.body(b).name
        }
        self.joint_names: tuple[str, ...] = tuple(
            m.joint(j).name for j in range(m.njnt) if int(m.jnt_type[j]) in _HINGE_SLIDE and m.joint(j).name)
        body_joints: dict[str, list[str]] = {}
        self.joint_body: dict[str, str] = {}
        for j in range(m.njnt):
            name, body = m.joint(j).name, m.body(int(m.jnt_bodyid[j])).name
            if name and body:
                body_joints.setdefault(body, []).append(name)
                self.joint_body[name] = body
        self.body_joints: dict[str, tuple[str, ...]] = {b: tuple(js) for b, js in body_joints.items()}
        roots = [b for b in range(1, m.nbody) if m.body_parentid[b] == 0]
        self.first_root: str = m.body(roots[0]).name if roots else ""
        self.joint_root: dict[str, str] = {
            m.joint(j).name: m.body(int(m.body_rootid[int(m.jnt_bodyid[j])])).name
            for j in range(m.njnt) if m.joint(j).name}
        self.framed_joints: frozenset[str] = _framed_joints(self.path)
        self.body_names: tuple[str, ...] = tuple(m.body(b).name for b in range(1, m.nbody) if m.body(b).name)
        self.site_names: tuple[str, ...] = tuple(m.site(s).name for s in range(m.nsite) if m.site(s).name)
        self._qposadr = {m.joint(j).name: int(m.jnt_qposadr[j]) for j in range(m.njnt)
                         if int(m.jnt_type[j]) in _HINGE_SLIDE and m.joint(j).name}
        self.keyframes: dict[str, dict[str, float]] = {
            m.key(k).name: {name: float(m.key_qpos[k, adr]) for name, adr in self._qposadr.items()}
            for k in range(m.nkey) if m.key(k).name}
        self.geoms: tuple[MjcfGeom, ...] = tuple(self._geom(g) for g in range(m.ngeom)
                                                 if m.body(int(m.geom_bodyid[g])).name)

    def _geom(self, g: int) -> MjcfGeom:
        """Geom g of the compiled model (named "<body>/geom<k>", k its rank in its body, when the file names none)."""
        m = self._m
        b = int(m.geom_bodyid[g])
        body = m.body(b).name
        name = m.geom(g).name or f"{body}/geom{g - int(m.body_geomadr[b])}"
        kind = mujoco.mjtGeom(int(m.geom_type[g])).name.removeprefix("mjGEOM_").lower()
        vertices = None
        if kind == "mesh" and int(m.geom_dataid[g]) >= 0:
            mesh = int(m.geom_dataid[g])
            adr, n = int(m.mesh_vertadr[mesh]), int(m.mesh_vertnum[mesh])
            vertices = np.array(m.mesh_vert[adr:adr + n], dtype=float)
        return MjcfGeom(name, body, kind, tuple(float(x) for x in m.geom_size[g]), _pose(m.geom_pos[g], m.geom_quat[g]),
                        int(m.geom_contype[g]), int(m.geom_conaffinity[g]), int(m.geom_group[g]), vertices)

    def poses(self, q: Mapping[str, float]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """World poses (4, 4) of the named bodies and of the named sites, ``({body: T_world_body}, {site: ...})``,
        with each hinge/slide joint named in ``q`` at that value [rad or m] and every other joint at MuJoCo's
        ``qpos0``. Raises :class:`wbc.ModelError` for a name that is not a hinge or slide joint of the file."""
        m, d = self._m, self._d
        d.qpos[:] = m.qpos0
        for name, value in q.items():
            adr = self._qposadr.get(name)
            if adr is None:
                raise ModelError(f"MJCF {self.path!r} has no hinge or slide joint {name!r}; it has "
                                 f"{', '.join(self.joint_names) or 'none'}")
            d.qpos[adr] = float(value)
        mujoco.mj_kinematics(m, d)
        bodies = {m.body(b).name: _pose(d.xpos[b], d.xquat[b]) for b in range(1, m.nbody) if m.body(b).name}
        sites = {}
        for s in range(m.nsite):
            if m.site(s).name:
                T = np.eye(4)
                T[:3, :3] = d.site_xmat[s].reshape(3, 3)
                T[:3, 3] = d.site_xpos[s]
                sites[m.site(s).name] = T
        return bodies, sites
