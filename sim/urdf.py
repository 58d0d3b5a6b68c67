"""URDF export of an MJCF robot description, so URDF-only tools (placo, pink) see the same robot as MuJoCo.

The export walks MuJoCo's *compiled* model (defaults resolved, quaternions normalised, masses and inertias computed
from the geoms), not the XML text:

* every body becomes a link of the same name (the world body becomes the root link ``world``), with its mass, centre
  of mass and full inertia tensor;
* every hinge joint becomes a ``revolute`` joint and every slide a ``prismatic`` one, with the body's pose relative to
  its parent as the joint origin, the joint axis, the position range (``range``), the effort limit
  (``actuatorfrcrange``), the velocity limit (the ``velocity_limit:<joint>`` custom numeric) and the damping and
  friction loss; a body with no joint hangs from its parent by a ``fixed`` joint called ``<body>_fixed``;
* every site becomes a massless link of the same name on a ``fixed`` joint called ``<site>_fixed`` (``ee``,
  ``flange``, ``stereo_center``, ... become frames of the URDF model);
* box, sphere, cylinder and capsule geoms become ``<visual>`` elements (a capsule as a cylinder of its full length:
  URDF has no capsule); collision geometry is not exported.

URDF has no "unbounded" limit: a joint without a range gets +-1e6 [m or rad], one without an actuator force range an
effort limit of 1e6 [N or Nm], one without a velocity numeric a velocity limit of 1e6 (``UNBOUNDED``). Readers that
treat the planar base joints as unbounded (``wbc.RobotModel``) override these anyway.

Numbers are written with 12 significant digits (sub-picometre, sub-picoradian on this robot) so that the output is
the same on every platform; values below 1e-12 in magnitude are written as 0.

Regenerate the committed asset with ``python -m wbc.sim.urdf`` (writes ``sim/assets/mobile_wam.urdf``).
"""

from __future__ import annotations

import argparse
import math
import pathlib
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
from wbc.sim.frames import mj_matrix_from_quat, pose
from wbc.sim.paths import ASSETS_DIR, MOBILE_WAM_XML

from wbc.errors import ModelError

UNBOUNDED = 1.0e6
_JOINT_TYPES = {int(mujoco.mjtJoint.mjJNT_HINGE): "revolute", int(mujoco.mjtJoint.mjJNT_SLIDE): "prismatic"}


def _num(x: float) -> str:
    x = float(x)
    if abs(x) < 1e-12:
        return "0"
    return f"{x:.12g}"


def _vec(v) -> str:
    return " ".join(_num(x) for x in v)


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    sp = -R[2, 0]
    if abs(sp) < 1.0 - 1e-12:
        return math.atan2(R[2, 1], R[2, 2]), math.asin(sp), math.atan2(R[1, 0], R[0, 0])
    # gimbal lock: pitch = +-pi/2, only roll -+ yaw is defined; put it all in yaw
    pitch = math.copysign(math.pi / 2, sp)
    return 0.0, pitch, math.atan2(-R[0, 1], R[1, 1])


def _origin(parent: ET.Element, T: np.ndarray) -> None:
    ET.SubElement(parent, "origin", xyz=_vec(T[:3, 3]), rpy=_vec(_rpy(T[:3, :3])))


def _velocity_limits(m: mujoco.MjModel) -> dict[str, float]:
    limits = {}
    for i in range(m.nnumeric):
        name = m.numeric(i).name
        if name.startswith("velocity_limit:"):
            limits[name.split(":", 1)[1]] = float(m.numeric_data[m.numeric_adr[i]])
    return limits


def _add_inertial(link: ET.Element, m: mujoco.MjModel, b: int, T_link_body: np.ndarray) -> None:
    mass = float(m.body_mass[b])
    if mass <= 0.0:
        return
    R_i = mj_matrix_from_quat(m.body_iquat[b])
    R_lb = T_link_body[:3, :3]
    inertia = R_lb @ R_i @ np.diag(m.body_inertia[b]) @ R_i.T @ R_lb.T
    com = T_link_body[:3, :3] @ m.body_ipos[b] + T_link_body[:3, 3]
    el = ET.SubElement(link, "inertial")
    ET.SubElement(el, "origin", xyz=_vec(com), rpy="0 0 0")
    ET.SubElement(el, "mass", value=_num(mass))
    ET.SubElement(el, "inertia", ixx=_num(inertia[0, 0]), ixy=_num(inertia[0, 1]), ixz=_num(inertia[0, 2]),
                  iyy=_num(inertia[1, 1]), iyz=_num(inertia[1, 2]), izz=_num(inertia[2, 2]))


def _add_visuals(link: ET.Element, m: mujoco.MjModel, b: int, T_link_body: np.ndarray) -> None:
    for g in range(m.body_geomadr[b], m.body_geomadr[b] + m.body_geomnum[b]):
        kind = int(m.geom_type[g])
        size = m.geom_size[g]
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            shape, attrs = "box", {"size": _vec(2.0 * size)}
        elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            shape, attrs = "sphere", {"radius": _num(size[0])}
        elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            shape, attrs = "cylinder", {"radius": _num(size[0]), "length": _num(2.0 * size[1])}
        elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            shape, attrs = "cylinder", {"radius": _num(size[0]), "length": _num(2.0 * (size[1] + size[0]))}
        else:
            continue
        vis = ET.SubElement(link, "visual")
        if m.geom(g).name:
            vis.set("name", m.geom(g).name)
        _origin(vis, T_link_body @ pose(m.geom_pos[g], mj_matrix_from_quat(m.geom_quat[g])))
        geometry = ET.SubElement(vis, "geometry")
        ET.SubElement(geometry, shape, **attrs)


def _joint_element(robot: ET.Element, name: str, kind: str, parent: str, child: str, T: np.ndarray) -> ET.Element:
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    _origin(joint, T)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    return joint


def urdf_from_mjcf(mjcf_path: str | pathlib.Path, robot_name: str | None = None) -> str:
    """URDF text of the robot in the MJCF file ``mjcf_path`` (see the module docstring for what maps to what).

    Raises :class:`wbc.ModelError` if the file does not compile or holds joints URDF cannot express here (ball, free).
    """
    try:
        m = mujoco.MjModel.from_xml_path(str(mjcf_path))
    except (ValueError, FileNotFoundError) as e:
        raise ModelError(f"cannot compile MJCF {str(mjcf_path)!r}: {e}") from e
    vel = _velocity_limits(m)
    name = robot_name or m.names[: m.names.index(b"\x00")].decode() or "robot"
    robot = ET.Element("robot", name=name)
    link_names = {m.body(b).name or f"body{b}" for b in range(m.nbody)}
    link_names.discard("world")
    link_names.add("world")
    # T_link_body: pose of MuJoCo body b's frame in its URDF link's frame (a joint anchor moves the link frame)
    T_link_body: dict[int, np.ndarray] = {0: np.eye(4)}
    link_of: dict[int, str] = {0: "world"}
    ET.SubElement(robot, "link", name="world")
    for b in range(1, m.nbody):
        body = m.body(b).name or f"body{b}"
        parent_b = int(m.body_parentid[b])
        # pose of body b in its parent's URDF link frame
        T_parent = T_link_body[parent_b] @ pose(m.body_pos[b], mj_matrix_from_quat(m.body_quat[b]))
        parent_link = link_of[parent_b]
        joints = range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b])
        anchor_prev = np.zeros(3)
        T_prev = T_parent  # pose of the (not yet created) next link's reference in parent_link's frame
        n_j = len(joints)
        if n_j == 0:
            _joint_element(robot, f"{body}_fixed", "fixed", parent_link, body, T_parent)
            T_link_body[b] = np.eye(4)
        for k, j in enumerate(joints):
            jname = m.joint(j).name or f"joint{j}"
            kind = _JOINT_TYPES.get(int(m.jnt_type[j]))
            if kind is None:
                raise ModelError(f"joint {jname!r} of body {body!r} is a {mujoco.mjtJoint(m.jnt_type[j]).name}; only "
                                 "hinge and slide joints can be exported to URDF")
            child = body if k == n_j - 1 else f"{body}__{jname}"
            if child in link_names and child != body:
                raise ModelError(f"generated link name {child!r} collides with a body name")
            anchor = np.array(m.jnt_pos[j], dtype=float)
            # each link frame sits at its joint's anchor, axes aligned with the body frame
            T_joint = T_prev @ pose(anchor - anchor_prev, np.eye(3))
            joint = _joint_element(robot, jname, kind, parent_link, child, T_joint)
            ET.SubElement(joint, "axis", xyz=_vec(m.jnt_axis[j]))
            if m.jnt_limited[j]:
                lo, hi = (float(x) for x in m.jnt_range[j])
            else:
                lo, hi = -UNBOUNDED, UNBOUNDED
            effort = float(np.max(np.abs(m.jnt_actfrcrange[j]))) if m.jnt_actfrclimited[j] else UNBOUNDED
            ET.SubElement(joint, "limit", lower=_num(lo), upper=_num(hi), effort=_num(effort),
                          velocity=_num(vel.get(jname, UNBOUNDED)))
            dof = m.jnt_dofadr[j]
            ET.SubElement(joint, "dynamics", damping=_num(m.dof_damping[dof]), friction=_num(m.dof_frictionloss[dof]))
            if child != body:
                ET.SubElement(robot, "link", name=child)
            parent_link, anchor_prev, T_prev = child, anchor, np.eye(4)
            T_link_body[b] = pose(-anchor, np.eye(3))
        link = ET.SubElement(robot, "link", name=body)
        _add_inertial(link, m, b, T_link_body[b])
        _add_visuals(link, m, b, T_link_body[b])
        link_of[b] = body
    for s in range(m.nsite):
        site = m.site(s).name
        if not site:
            continue
        if site in link_names:
            raise ModelError(f"site {site!r} has the name of a body; rename one to export the site as a link")
        b = int(m.site_bodyid[s])
        T = T_link_body[b] @ pose(m.site_pos[s], mj_matrix_from_quat(m.site_quat[s]))
        _joint_element(robot, f"{site}_fixed", "fixed", link_of[b], site, T)
        ET.SubElement(robot, "link", name=site)
    ET.indent(robot, space="  ")
    header = ("<?xml version=\"1.0\"?>\n<!-- Generated by wbc.sim.urdf from the MJCF description; do not edit: "
              "regenerate with `python -m wbc.sim.urdf`. -->\n")
    return header + ET.tostring(robot, encoding="unicode") + "\n"


MOBILE_WAM_URDF = str(ASSETS_DIR / "mobile_wam.urdf")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m wbc.sim.urdf", description=__doc__.split("\n")[0])
    parser.add_argument("mjcf", nargs="?", default=MOBILE_WAM_XML, help="MJCF file (default: the mobile WAM)")
    parser.add_argument("-o", "--out", default=None, help="URDF file to write (default: the mobile WAM's asset)")
    args = parser.parse_args(argv)
    out = args.out or (MOBILE_WAM_URDF if args.mjcf == MOBILE_WAM_XML else str(pathlib.Path(args.mjcf).with_suffix(
        ".urdf")))
    pathlib.Path(out).write_text(urdf_from_mjcf(args.mjcf))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
