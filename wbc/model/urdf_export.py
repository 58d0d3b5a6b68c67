"""URDF text of a Pinocchio model, so that URDF-only tools (placo) load exactly the kinematics a RobotModel uses.

The export walks the *model* (for a :class:`wbc.RobotModel`, ``robot.model``: already reduced to the controlled
joints, with the locked joints folded into fixed frames), not the file it came from:

* every joint j > 0 becomes a URDF joint of the same name whose child link is the joint's body: its origin is
  ``model.jointPlacements[j]`` (xyz and roll-pitch-yaw with R = Rz(yaw) Ry(pitch) Rx(roll)) in its parent joint's
  link, its axis the joint's (x, y, z for RX/RY/RZ and PX/PY/PZ, the model's ``axis`` for the unaligned kinds);
* a link carries the joint's inertia ``model.inertias[j]`` (mass [kg], centre of mass [m] and the rotational inertia
  about it [kg m^2], in the joint's axes), so bodies merged into a joint (fixed children, locked joints) are kept;
* limits: ``lower``/``upper`` from ``model.lowerPositionLimit``/``upperPositionLimit``, ``velocity`` and ``effort``
  from ``model.velocityLimit``/``effortLimit``. URDF readers reject infinite numbers, so an infinite limit is
  written as +-``unbounded`` (1e6 [m, rad, m/s, rad/s, N, N m] by default). With ``continuous=True`` a revolute
  joint without finite position limits is written as a URDF ``continuous`` joint instead; note that Pinocchio (and
  so placo) reads a continuous joint as a two-coordinate (cos, sin) joint, which changes the layout of q;
* every other frame (bodies, sites, operational frames, fixed joints, locked joints) becomes a massless link of the
  frame's name, hanging from its joint's link by a ``fixed`` joint whose origin is the frame's placement. A fixed
  joint frame and the body frame attached to it at the same placement are written as one URDF fixed joint (the
  first's name) with one child link (the second's), which is how Pinocchio reads such a pair back.

Every frame of the model thus exists, by name and at the same pose, in the model read back from the URDF; links and
joints the export has to invent (a root link, a joint's link when the model has no body frame at the joint, a fixed
joint's name) get names no frame of the model uses. No meshes, no visual or collision geometry. Numbers are written
with 17 significant digits, so a read-back model agrees with the source to rounding (about 1e-15).
"""

from __future__ import annotations

import math
import pathlib
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from wbc.errors import ConfigError, ModelError

UNBOUNDED = 1.0e6  # [m, rad, m/s, rad/s, N, N m] written for an infinite limit (URDF has no unbounded number)
_IDENTITY_TOL = 1e-12

# Pinocchio joint kind -> (URDF type, fixed axis or None to read the model's ``axis``)
_KINDS = {
    "JointModelRX": ("revolute", (1.0, 0.0, 0.0)),
    "JointModelRY": ("revolute", (0.0, 1.0, 0.0)),
    "JointModelRZ": ("revolute", (0.0, 0.0, 1.0)),
    "JointModelRevoluteUnaligned": ("revolute", None),
    "JointModelPX": ("prismatic", (1.0, 0.0, 0.0)),
    "JointModelPY": ("prismatic", (0.0, 1.0, 0.0)),
    "JointModelPZ": ("prismatic", (0.0, 0.0, 1.0)),
    "JointModelPrismaticUnaligned": ("prismatic", None),
    "JointModelRUBX": ("continuous", (1.0, 0.0, 0.0)),
    "JointModelRUBY": ("continuous", (0.0, 1.0, 0.0)),
    "JointModelRUBZ": ("continuous", (0.0, 0.0, 1.0)),
    "JointModelRevoluteUnboundedUnaligned": ("continuous", None),
}


def _num(x: float) -> str:
    return "0" if x == 0.0 else f"{float(x):.17g}"


def _vec(v) -> str:
    return " ".join(_num(x) for x in v)


def _finite(x: float, unbounded: float) -> float:
    """x, or +-``unbounded`` for an infinite x (and for a finite one beyond it)."""
    return float(np.clip(x, -unbounded, unbounded))


def _origin(parent: ET.Element, placement: pin.SE3) -> None:
    rpy = pin.rpy.matrixToRpy(np.asarray(placement.rotation))
    ET.SubElement(parent, "origin", xyz=_vec(placement.translation), rpy=_vec(rpy))


def _is_identity(placement: pin.SE3) -> bool:
    return bool(np.abs(placement.homogeneous - np.eye(4)).max() <= _IDENTITY_TOL)


def _same(a: pin.SE3, b: pin.SE3) -> bool:
    return bool(np.abs(a.homogeneous - b.homogeneous).max() <= _IDENTITY_TOL)


class _Names:
    """Allocates names that no frame or joint of the model uses, nor any name allocated before."""

    def __init__(self, taken) -> None:
        self.taken = set(taken)

    def fresh(self, stem: str) -> str:
        name, k = stem, 1
        while name in self.taken:
            name, k = f"{stem}_{k}", k + 1
        self.taken.add(name)
        return name


def _add_inertial(link: ET.Element, inertia: pin.Inertia) -> None:
    mass = float(inertia.mass)
    if not mass > 0.0:
        return
    I = np.asarray(inertia.inertia)
    el = ET.SubElement(link, "inertial")
    ET.SubElement(el, "origin", xyz=_vec(inertia.lever), rpy="0 0 0")
    ET.SubElement(el, "mass", value=_num(mass))
    ET.SubElement(el, "inertia", ixx=_num(I[0, 0]), ixy=_num(I[0, 1]), ixz=_num(I[0, 2]),
                  iyy=_num(I[1, 1]), iyz=_num(I[1, 2]), izz=_num(I[2, 2]))


def _joint_element(robot: ET.Element, name: str, kind: str, parent: str, child: str,
                   placement: pin.SE3) -> ET.Element:
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    _origin(joint, placement)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    return joint


def urdf_from_model(model: pin.Model, name: str = "robot", continuous: bool = False,
                    unbounded: float = UNBOUNDED) -> str:
    """URDF text of the Pinocchio ``model`` (see the module docstring for what maps to what).

    ``continuous``: write revolute joints without finite position limits as URDF ``continuous`` joints (two
    coordinates in Pinocchio) rather than as revolute joints limited to +-``unbounded`` [rad] (one coordinate, so q
    keeps the model's layout). Raises :class:`wbc.ModelError` for a joint kind URDF cannot express (free-flyer,
    spherical, planar, composite, mimic, ...), naming the kinds it can.
    """
    if not isinstance(model, pin.Model):
        raise ConfigError(f"model must be a pinocchio.Model; got {type(model).__name__}")
    if not (math.isfinite(unbounded) and unbounded > 0.0):
        raise ConfigError(f"unbounded must be a finite positive number; got {unbounded!r}")
    frames = list(model.frames)
    names = _Names([f.name for f in frames] + list(model.names))

    # one link per joint: the body frame at the joint (what Pinocchio's URDF reader makes of a child link), else a
    # new name
    joint_frame = {}
    for i, f in enumerate(frames):
        if f.type == pin.FrameType.JOINT and f.parentJoint not in joint_frame:
            joint_frame[f.parentJoint] = i
    used: set[int] = {0} | set(joint_frame.values())
    link = {}
    for j in range(model.njoints):
        for i, f in enumerate(frames):
            if (i not in used and f.type == pin.FrameType.BODY and f.parentJoint == j and _is_identity(f.placement)
                    and (j == 0 or f.parentFrame == joint_frame.get(j))):
                link[j] = f.name
                used.add(i)
                break
        else:
            link[j] = names.fresh("world" if j == 0 else f"{model.names[j]}_link")

    robot = ET.Element("robot", name=name)
    for j in range(model.njoints):
        el = ET.SubElement(robot, "link", name=link[j])
        _add_inertial(el, model.inertias[j])

    for j in range(1, model.njoints):
        jm = model.joints[j]
        short = jm.shortname()
        if short not in _KINDS:
            raise ModelError(f"joint {model.names[j]!r} is a {short}, which a URDF cannot express; exportable kinds: "
                             f"{', '.join(sorted(_KINDS))}")
        kind, axis = _KINDS[short]
        if axis is None:
            axis = np.asarray(jm.extract().axis, dtype=float)
        iq, iv = jm.idx_q, jm.idx_v
        lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
        if kind == "revolute" and continuous and not (math.isfinite(lo) and math.isfinite(hi)):
            kind = "continuous"
        joint = _joint_element(robot, model.names[j], kind, link[model.parents[j]], link[j], model.jointPlacements[j])
        ET.SubElement(joint, "axis", xyz=_vec(axis))
        limits = {"effort": _num(_finite(model.effortLimit[iv], unbounded)),
                  "velocity": _num(_finite(model.velocityLimit[iv], unbounded))}
        if kind != "continuous":
            limits = {"lower": _num(_finite(lo, unbounded)), "upper": _num(_finite(hi, unbounded)), **limits}
        ET.SubElement(joint, "limit", **limits)

    # every other frame: a massless link on a fixed joint from its joint's link
    for i, f in enumerate(frames):
        if i in used:
            continue
        used.add(i)
        joint_name = None
        if f.type == pin.FrameType.FIXED_JOINT:
            body = next((k for k, b in enumerate(frames) if k not in used and b.type == pin.FrameType.BODY
                         and b.parentFrame == i and b.parentJoint == f.parentJoint and _same(b.placement, f.placement)),
                        None)
            if body is not None:    # a fixed joint and its child link: write them as such
                used.add(body)
                joint_name, child = f.name, frames[body].name
        if joint_name is None:
            joint_name, child = names.fresh(f"{f.name}_fixed"), f.name
        ET.SubElement(robot, "link", name=child)
        _joint_element(robot, joint_name, "fixed", link[f.parentJoint], child, f.placement)

    ET.indent(robot)
    return ET.tostring(robot, encoding="unicode") + "\n"


def write_urdf(model: pin.Model, path: str | pathlib.Path, name: str = "robot", continuous: bool = False,
               unbounded: float = UNBOUNDED) -> pathlib.Path:
    """Write :func:`urdf_from_model` of ``model`` to ``path``; returns the path."""
    path = pathlib.Path(path)
    path.write_text(urdf_from_model(model, name, continuous, unbounded))
    return path
