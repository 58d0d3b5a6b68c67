"""The controller's robot model: Pinocchio kinematics of a serial arm on an optional planar base.

``q`` holds the controlled joints in the description's order (base x, y, yaw first when there is a base, then the arm).
``v`` holds the control inputs: the base's inputs first ((v, omega) for a differential drive, (vx, vy, wz) in the
base frame for a holonomic one), then the arm joint rates in the same order as in q. Joints of the description that
are neither base nor arm joints (a pan-tilt unit, say) are locked at zero in the controller's model.

Twists and Jacobians are [linear; angular] of the end-effector frame's origin in world-aligned axes (Pinocchio's
LOCAL_WORLD_ALIGNED), so ``J(q) v`` is the end-effector twist in the world frame.

A description is read right or refused with a :class:`~wbc.errors.ModelError` that says what to change: an MJCF
model is corrected and checked against MuJoCo's own reading of the file (:meth:`RobotModel.from_mjcf`,
:func:`set_mjcf_reference`); a URDF ``continuous`` joint is one angle in q with limits +-inf; several joints merged into
one composite joint, base joints that do not slide along world x and y and turn about world z, and an end-effector
frame no joint moves are refused; a missing velocity limit gets DEFAULT_REVOLUTE_VELOCITY or
DEFAULT_PRISMATIC_VELOCITY with a :class:`~wbc.errors.ModelWarning`.
"""

from __future__ import annotations

import itertools
import math
import pathlib
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import pinocchio as pin

from wbc.control import kernels
from wbc.errors import ConfigError, ModelError, ModelWarning, TargetError, unknown_name
from wbc.model.base_model import BaseModel, base_model
from wbc.model.manipulability import manipulability_of

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_PRISMATIC = ("PX", "PY", "PZ", "PrismaticUnaligned")
_REVOLUTE = ("RX", "RY", "RZ", "RevoluteUnaligned")
_UNBOUNDED_REVOLUTE = ("RUBX", "RUBY", "RUBZ", "RevoluteUnboundedUnaligned")
_KIND_WORDS = {
    "Composite": "a composite joint (several joints of one body merged into one)",
    "Planar": "a planar joint (x, y and yaw in one joint)",
    "FreeFlyer": "a floating joint (free in all 6 degrees of freedom)",
    "Spherical": "a ball joint (3 rotations)",
    "SphericalZYX": "a ball joint (3 rotations)",
    "Translation": "a translation joint (3 slides)",
    "Universal": "a universal joint (2 rotations)",
    "RUBX": "a continuous joint", "RUBY": "a continuous joint", "RUBZ": "a continuous joint",
    "RevoluteUnboundedUnaligned": "a continuous joint",
}
_FRAME_PREFERENCE = {pin.FrameType.BODY: 0, pin.FrameType.OP_FRAME: 1, pin.FrameType.FIXED_JOINT: 2,
                     pin.FrameType.JOINT: 3, pin.FrameType.SENSOR: 4}
_HUGE = 1e300               # a limit this large (URDF's and Pinocchio's "none") is held as infinite
_AGREE_M = 1e-6             # [m] the largest position gap from MuJoCo's kinematics an MJCF model may have
_AGREE_RAD = 1e-6           # [rad] the largest orientation gap

#: [rad/s] velocity limit given to a revolute joint whose description states none (with a ModelWarning).
DEFAULT_REVOLUTE_VELOCITY = 1.0
#: [m/s] velocity limit given to a prismatic joint whose description states none (with a ModelWarning).
DEFAULT_PRISMATIC_VELOCITY = 0.5


@dataclass
class Kinematics:
    """Everything one control tick needs from one kinematics pass at q (arrays owned by the model: copy to keep)."""

    q: np.ndarray
    T: np.ndarray        # (4, 4) world pose of the end-effector frame, T_world_ee
    Jq: np.ndarray       # (6, nq) joint Jacobian
    J: np.ndarray        # (6, nv) whole-body Jacobian over the control inputs
    B: np.ndarray        # (nq, nv) map from inputs to joint rates, qdot = B v


def _short(jmodel) -> str:
    """Pinocchio's joint kind without the "JointModel" prefix ("RZ", "PX", "RUBZ", "Composite", ...)."""
    return jmodel.shortname().replace("JointModel", "")


def _joint_kind(jmodel) -> str:
    short = _short(jmodel)
    if short in _PRISMATIC:
        return "prismatic"
    if short in _REVOLUTE:
        return "revolute"
    return short


def _describe_joint(jmodel) -> str:
    """The kind of a joint in the words of a robot description (no Pinocchio class names)."""
    short = _short(jmodel)
    if short in _KIND_WORDS:
        return _KIND_WORDS[short]
    return f"a joint with {jmodel.nq} position coordinates and {jmodel.nv} degrees of freedom"


def _mjcf_velocity_limits(path: str) -> dict[str, float]:
    """Velocity limits from <custom><numeric name="velocity_limit:<joint>" data="..."/> of an MJCF file."""
    limits = {}
    for el in ET.parse(path).getroot().iter("numeric"):
        name = el.get("name", "")
        if name.startswith("velocity_limit:"):
            try:
                limits[name.split(":", 1)[1]] = float(el.get("data", "nan").split()[0])
            except (ValueError, IndexError):
                limits[name.split(":", 1)[1]] = math.nan     # unreadable: treated as missing
    return limits


def _held(x: np.ndarray) -> np.ndarray:
    """Limits with every |value| >= 1e300 (Pinocchio's and URDF's stand-ins for "none") held as +-inf."""
    x = np.array(x, dtype=float)
    x[np.abs(x) >= _HUGE] = np.copysign(np.inf, x[np.abs(x) >= _HUGE])
    return x


# ---------------------------------------------------------------- the MuJoCo reference of an MJCF file


class MjcfReference(Protocol):
    """What :meth:`RobotModel.from_mjcf` asks of MuJoCo's reading of the same file (wbc.sim.mjcf_reference).

    ``root_placements``: {name: (4, 4) T_world_body} of each jointless body directly under ``<worldbody>``;
    ``joint_names``: the named hinge and slide joints; ``body_joints``: {body: its named joints, in file order};
    ``joint_root``: {joint: the body under ``<worldbody>`` whose tree holds it}; ``first_root``: the first such body;
    ``framed_joints``: joints written below a ``<frame>`` element; ``poses(q)``: ({body: T_world_body},
    {site: T_world_site}) with the hinge/slide joints named in ``q`` at those values [rad, m], the others at qpos0.
    """

    root_placements: Mapping[str, np.ndarray]
    joint_names: tuple[str, ...]
    body_joints: Mapping[str, tuple[str, ...]]
    joint_root: Mapping[str, str]
    first_root: str
    framed_joints: frozenset[str]

    def poses(self, q: Mapping[str, float]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]: ...


_MJCF_REFERENCE: Callable[[str], MjcfReference] | None = None


def set_mjcf_reference(factory: Callable[[str], MjcfReference] | None) -> None:
    """Register the factory ``path -> MjcfReference`` that :meth:`RobotModel.from_mjcf` corrects and checks its
    Pinocchio model with (``wbc`` registers MuJoCo's, from wbc.sim.mjcf_reference; None turns the check off, and
    from_mjcf then warns that the model is unchecked). The core never imports MuJoCo itself."""
    global _MJCF_REFERENCE
    if factory is not None and not callable(factory):
        raise ConfigError(f"the MJCF reference factory must be callable (path -> reference) or None; got {factory!r}")
    _MJCF_REFERENCE = factory


def _frame_index(model: pin.Model, name: str) -> int | None:
    """Index of the frame called ``name``; where several share it (URDF lets a link and a joint have one name), the
    link's (BODY), then an operational frame, a fixed joint, a joint, a sensor. None if there is none."""
    found = [i for i, f in enumerate(model.frames) if f.name == name]
    if len(found) <= 1:
        return found[0] if found else None
    return min(found, key=lambda i: _FRAME_PREFERENCE.get(model.frames[i].type, len(_FRAME_PREFERENCE)))


def _root_frame(model: pin.Model, k: int) -> int:
    """The frame hung directly from the world (parent frame 0) that frame ``k`` hangs below (0 for the world)."""
    while k != 0 and model.frames[k].parentFrame != 0:
        k = model.frames[k].parentFrame
    return k


def _joint_frame(model: pin.Model, j: int) -> int | None:
    """Index of the JOINT frame of joint ``j``, or None when the model has none."""
    for i, f in enumerate(model.frames):
        if f.type == pin.FrameType.JOINT and f.parentJoint == j:
            return i
    return None


def _place_root_bodies(model: pin.Model, placements: Mapping[str, np.ndarray]) -> list[str]:
    """Put back the world placement X of each jointless root body that the MJCF reader left at the identity.

    Pinocchio 3.8's buildModelFromMJCF drops the ``pos`` and orientation of a body directly under ``<worldbody>``
    that has no joint: everything below it comes out as if X were the identity. For each such body (its BODY frame
    hangs from the world at the identity while MuJoCo places it at X), this premultiplies by X the placement of every
    joint whose parent is the world and that hangs below the body, and the placement of every frame fixed to the
    world (joint 0) that belongs to it (the body's own frame included); whether a joint or frame belongs to the body
    is found by walking ``parentFrame`` up to the world. A reader that already placed the body is left alone.
    Returns the names of the bodies corrected.
    """
    roots: dict[int, pin.SE3] = {}
    for i, f in enumerate(model.frames):
        if (i == 0 or f.type != pin.FrameType.BODY or f.parentJoint != 0 or f.parentFrame != 0
                or f.name not in placements):
            continue
        X = np.asarray(placements[f.name], dtype=float)
        if np.allclose(f.placement.homogeneous, X, atol=1e-12, rtol=0.0):
            continue
        if np.allclose(f.placement.homogeneous, np.eye(4), atol=1e-12, rtol=0.0):
            roots[i] = pin.SE3(X[:3, :3].copy(), X[:3, 3].copy())
    if not roots:
        return []
    for j in range(1, model.njoints):
        if model.parents[j] != 0:
            continue
        jf = _joint_frame(model, j)
        if jf is None:
            continue
        r = _root_frame(model, model.frames[jf].parentFrame)
        if r in roots:
            model.jointPlacements[j] = roots[r] * model.jointPlacements[j]
    for i, f in enumerate(model.frames):
        if i != 0 and f.parentJoint == 0:
            r = _root_frame(model, i)
            if r in roots:
                f.placement = roots[r] * f.placement
    return [model.frames[i].name for i in roots]


def _composites(model: pin.Model,
                body_joints: Mapping[str, Sequence[str]] | None) -> dict[str, tuple[str, tuple[str, ...]]]:
    """{Pinocchio's name of the joint: (the body it moves, the description's joints merged into it)} for each
    composite joint, i.e. several MJCF joints of one body read as one. Members are () when not known."""
    out = {}
    for j in range(1, model.njoints):
        if _short(model.joints[j]) != "Composite":
            continue
        body = next((f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == j), "")
        out[model.names[j]] = (body, tuple((body_joints or {}).get(body, ())))
    return out


def _composite_error(why: str, pin_name: str, body: str, members: tuple[str, ...]) -> ModelError:
    """The ModelError for a composite joint: what happened and how to write the joints instead."""
    if members:
        held = f"joints {', '.join(repr(m) for m in members)}"
        nested = "".join(f'<body name="{m}_link"><joint name="{m}" .../>' for m in members[:-1])
        nested += f'<body name="{body}"><joint name="{members[-1]}" .../> ...' + "</body>" * len(members)
    else:
        held = "several joints"
        nested = '<body name="a"><joint name="x" .../><body name="b"><joint name="y" .../> ...</body></body>'
    return ModelError(
        f"{why}: body {body!r} holds {held}, which Pinocchio's MJCF reader merges into one composite joint (it calls "
        f"it {pin_name!r}) with several coordinates; RobotModel needs one coordinate per joint. Write each joint in "
        f"a body of its own, nested one inside the next: {nested} (sim/assets/mobile_wam.xml writes its planar base "
        "this way)")


def _angle_joints(model: pin.Model) -> pin.Model:
    """``model`` with each unbounded revolute joint replaced by a one-angle revolute joint with limits +-inf.

    Pinocchio reads a URDF ``continuous`` joint as an unbounded revolute joint with two coordinates (cos, sin) and one
    velocity; this rebuilds the model with a revolute joint about the same axis in its place (one angle [rad] per
    joint in q, as for an MJCF hinge without a range), copying joint placements, inertias, effort, velocity,
    friction, damping and armature, and every frame (frame indices are kept). Returns ``model`` itself when it has
    no such joint.
    """
    kinds = [_short(jm) for jm in model.joints]
    if not any(k in _UNBOUNDED_REVOLUTE for k in kinds):
        return model
    q0 = pin.neutral(model)
    new = pin.Model()
    new.name = model.name
    new.gravity = model.gravity
    new.inertias[0] = model.inertias[0]
    for j in range(1, model.njoints):
        jm = model.joints[j]
        iq, iv, nq, nv = jm.idx_q, jm.idx_v, jm.nq, jm.nv
        if kinds[j] in _UNBOUNDED_REVOLUTE:
            jd = jm.createData()
            jm.calc(jd, q0)
            axis = np.asarray(jd.S, dtype=float).reshape(6)[3:]
            aligned = {"RUBX": pin.JointModelRX, "RUBY": pin.JointModelRY, "RUBZ": pin.JointModelRZ}
            joint = aligned[kinds[j]]() if kinds[j] in aligned else pin.JointModelRevoluteUnaligned(axis)
            lo, hi = np.array([-np.inf]), np.array([np.inf])
        else:
            joint = jm
            lo, hi = model.lowerPositionLimit[iq:iq + nq].copy(), model.upperPositionLimit[iq:iq + nq].copy()
        jid = new.addJoint(model.parents[j], joint, model.jointPlacements[j], model.names[j],
                           model.effortLimit[iv:iv + nv].copy(), model.velocityLimit[iv:iv + nv].copy(), lo, hi,
                           model.friction[iv:iv + nv].copy(), model.damping[iv:iv + nv].copy())
        new.inertias[jid] = model.inertias[j]
    new.armature[:] = model.armature
    new.rotorInertia[:] = model.rotorInertia
    new.rotorGearRatio[:] = model.rotorGearRatio
    for f in list(model.frames)[1:]:
        new.addFrame(pin.Frame(f), False)
    return new


def _check_against_reference(model: pin.Model, ref: MjcfReference, path: str) -> float:
    """Refuse (ModelError) a Pinocchio model of an MJCF file that MuJoCo reads differently; returns the worst gap [m].

    Two checks: every named hinge/slide joint MuJoCo has is in the model (alone or inside a composite joint); and the
    world poses of every body and site both name agree within 1e-6 m and 1e-6 rad at the neutral configuration and
    at three seeded configurations within the joint limits (a joint without limits drawn in [-pi, pi] rad or
    [-1, 1] m). Joints the MJCF leaves unnamed stay at zero on both sides.
    """
    composites = _composites(model, ref.body_joints)
    have = set(model.names[1:]) | {m for _, members in composites.values() for m in members}
    dropped = [n for n in ref.joint_names if n not in have]
    if dropped:
        causes = []
        for n in dropped:
            if n in ref.framed_joints:
                causes.append(f"{n!r} (below a <frame> element)")
            elif ref.joint_root.get(n, ref.first_root) != ref.first_root:
                causes.append(f"{n!r} (in the body tree {ref.joint_root[n]!r}, not the first under <worldbody>)")
            else:
                causes.append(repr(n))
        raise ModelError(
            f"Pinocchio's reading of MJCF {path!r} lacks joints that MuJoCo has: {', '.join(causes)}. Pinocchio 3.8's "
            f"MJCF reader silently drops everything below a <frame> element and every body tree after the first one "
            f"under <worldbody> ({ref.first_root!r}); write the robot as one body tree without <frame> elements, or "
            "load a URDF of it with RobotModel.from_urdf")
    mj_joints = set(ref.joint_names)
    coords: list[tuple[int, str, bool, float, float]] = []     # (q index, MJCF joint, revolute, lower, upper)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        name = model.names[j]
        if name in composites:
            members = composites[name][1]
            if not (len(members) == jm.nq == jm.nv and all(m in mj_joints for m in members)):
                continue
            names = members
        elif jm.nq == 1 and jm.nv == 1 and name in mj_joints:
            names = (name,)
        else:
            continue
        data = jm.createData()
        jm.calc(data, pin.neutral(model))
        S = np.asarray(data.S, dtype=float).reshape(6, -1)
        for k, member in enumerate(names):
            iq = jm.idx_q + k
            coords.append((iq, member, bool(np.linalg.norm(S[3:, k]) > 0.5), float(model.lowerPositionLimit[iq]),
                           float(model.upperPositionLimit[iq])))
    configs = [("the neutral configuration (every joint at 0)", {})]
    for seed in (1, 2, 3):
        rng = np.random.default_rng(seed)
        values = {}
        for _, member, revolute, lo, hi in coords:
            free = math.pi if revolute else 1.0
            lo = lo if -_HUGE < lo < _HUGE else -free
            hi = hi if -_HUGE < hi < _HUGE else free
            values[member] = float(rng.uniform(lo, hi)) if hi > lo else lo
        configs.append((f"seeded configuration {seed} ({_join_values(values)})", values))
    data = model.createData()
    worst = 0.0
    for label, values in configs:
        q = pin.neutral(model)
        for iq, member, _, _, _ in coords:
            q[iq] = values.get(member, 0.0)
        pin.framesForwardKinematics(model, data, q)
        bodies, sites = ref.poses({member: values.get(member, 0.0) for _, member, _, _, _ in coords})
        gaps = []
        for i, f in enumerate(model.frames):
            if f.type == pin.FrameType.BODY and f.name in bodies:
                T_ref, what = bodies[f.name], f"body {f.name!r}"
            elif f.type == pin.FrameType.OP_FRAME and f.name in sites:
                T_ref, what = sites[f.name], f"site {f.name!r}"
            else:
                continue
            T = data.oMf[i]
            dp = float(np.linalg.norm(T.translation - T_ref[:3, 3]))
            da = float(np.linalg.norm(pin.log3(T.rotation.T @ T_ref[:3, :3])))
            worst = max(worst, dp)
            if dp > _AGREE_M or da > _AGREE_RAD:
                gaps.append((max(dp, da), what, dp, da))
        if gaps:
            gaps.sort(reverse=True)
            shown = "; ".join(f"{what} is {dp:.3g} m and {math.degrees(da):.3g} deg away"
                              for _, what, dp, da in gaps[:3])
            more = f" (and {len(gaps) - 3} more)" if len(gaps) > 3 else ""
            raise ModelError(
                f"Pinocchio's kinematics of MJCF {path!r} disagree with MuJoCo's at {label}: {shown}{more}. The "
                "controller would steer a different robot from the one simulated. Pinocchio 3.8's MJCF reader "
                "misreads some files; simplify the file (each joint in its own body, no <frame> "
                "elements) or load a URDF of it with RobotModel.from_urdf")
    return worst


def _join_values(values: Mapping[str, float]) -> str:
    return ", ".join(f"{k}={v:.3f}" for k, v in values.items())


def _axis_words(a: np.ndarray) -> str:
    """'world +x' for a unit axis along a world axis, else the vector in world axes."""
    for i, name in enumerate("xyz"):
        for sign in (1.0, -1.0):
            e = np.zeros(3)
            e[i] = sign
            if np.allclose(a, e, atol=1e-6):
                return f"world {'+' if sign > 0 else '-'}{name}"
    return f"world ({', '.join(f'{x:.3g}' for x in a)})"


def _base_motions(model: pin.Model, base_joints: Sequence[str], q: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """(what, world axis) of each named joint at q: ("slides along", unit direction) for a joint whose motion has no
    rotation, else ("turns about", unit axis of the rotation), from the joint's column of the world Jacobian."""
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    out = []
    for name in base_joints:
        jid = model.getJointId(name)
        col = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.WORLD)[:, model.idx_vs[jid]]
        lin, ang = col[:3], col[3:]
        if np.linalg.norm(ang) < 1e-9:
            out.append(("slides along", lin / max(np.linalg.norm(lin), 1e-300)))
        else:
            out.append(("turns about", ang / np.linalg.norm(ang)))
    return out


def _check_base_joints(model: pin.Model, base_joints: tuple[str, ...]) -> None:
    """Refuse base_joints that do not mean (x slide, y slide, yaw hinge) in that order (see RobotModel)."""
    expected = [("slides along", np.array([1.0, 0.0, 0.0])), ("slides along", np.array([0.0, 1.0, 0.0])),
                ("turns about", np.array([0.0, 0.0, 1.0]))]
    roles = "base_joints must name, in this order, a joint that slides along world +x, one that slides along world " \
            "+y and one that turns about world +z"

    def fits(motion, role) -> bool:
        return motion[0] == role[0] and np.allclose(motion[1], role[1], atol=1e-6)

    def said(names, motions) -> str:
        return ", ".join(f"{n!r} {what} {_axis_words(a)}" for n, (what, a) in zip(names, motions, strict=True))

    q0 = pin.neutral(model)
    at_zero = _base_motions(model, base_joints, q0)
    dup = sorted({n for n in base_joints if base_joints.count(n) > 1})
    if dup:
        raise ModelError(f"base_joints {base_joints} names {', '.join(repr(n) for n in dup)} more than once; {roles}. "
                         f"At the neutral configuration {said(base_joints, at_zero)}")
    if not all(fits(m, r) for m, r in zip(at_zero, expected, strict=True)):
        hint = ""
        for perm in itertools.permutations(range(3)):
            if all(fits(at_zero[p], r) for p, r in zip(perm, expected, strict=True)):
                hint = f"; name them as base_joints={tuple(base_joints[p] for p in perm)}"
        raise ModelError(f"{roles}; at the neutral configuration {said(base_joints, at_zero)}{hint}")
    yaw = base_joints[2]
    q1 = q0.copy()
    q1[model.idx_qs[model.getJointId(yaw)]] = 1.0
    turned = _base_motions(model, base_joints, q1)
    bad = [(n, m) for n, m, r in zip(base_joints, turned, expected, strict=True) if not fits(m, r)]
    if bad:
        raise ModelError(f"{roles}, and the slides must not turn with the yaw; with {yaw!r} turned by 1 rad "
                         f"{said([n for n, _ in bad], [m for _, m in bad])}: put the slides' bodies outside (above) "
                         "the yaw joint's body in the description")


class RobotModel:
    """Kinematics of a serial arm with an optional planar base, over a Pinocchio model (see the module docstring)."""

    def __init__(self, full_model: pin.Model, ee_frame: str, base_joints: Sequence[str] | None = None,
                 base: str | None = None, arm_joints: Sequence[str] | None = None,
                 velocity_limits: dict[str, float] | None = None, source: str = "", *,
                 body_joints: Mapping[str, Sequence[str]] | None = None) -> None:
        """The controller's model over ``full_model`` (every joint of the description).

        ``ee_frame``: the controlled frame; where a link and a joint share the name, the link's. ``base_joints``: the
        planar base as (slide along world +x, slide along world +y, hinge about world +z), checked by their motion at
        the neutral configuration and with the yaw turned; ``base`` its control model. ``arm_joints``: the arm
        (default: the joints carrying ``ee_frame`` that are not base joints); every other joint is locked at zero.
        ``velocity_limits``: {joint: limit [rad/s or m/s]} overriding the description's; a used joint with neither
        gets DEFAULT_REVOLUTE_VELOCITY or DEFAULT_PRISMATIC_VELOCITY and one :class:`ModelWarning` names them all.
        ``body_joints``: {body: its joints} from the description, to name the joints Pinocchio merged into a
        composite joint in errors. URDF ``continuous`` joints become one-angle revolute joints with limits +-inf;
        limits of magnitude >= 1e300 are held as +-inf. Raises :class:`ModelError` for what cannot be used.
        """
        self.source = source
        self.base: BaseModel | None = base_model(base)
        full_model = _angle_joints(full_model)
        joint_names = list(full_model.names)[1:]
        composites = _composites(full_model, body_joints)
        member_of = {m: pin_name for pin_name, (_, members) in composites.items() for m in members}
        valid = [n for n in joint_names if n not in composites] + list(member_of)

        def known_joint(name: str, role: str) -> None:
            pin_name = member_of.get(name, name if name in composites else None)
            if pin_name is not None:
                raise _composite_error(f"{role} {name!r} cannot be used", pin_name, *composites[pin_name])
            if name not in joint_names:
                raise unknown_name("joint", name, valid)

        def one_dof(name: str, role: str) -> None:
            jm = full_model.joints[full_model.getJointId(name)]
            if jm.nq != 1 or jm.nv != 1:
                planar = (" (write a planar base as three joints, slide x, slide y and hinge yaw, each in its own "
                          "link or body)") if jm.nv in (3, 6) else ""
                raise ModelError(f"{role} {name!r} is {_describe_joint(jm)}; only one-degree-of-freedom revolute and "
                                 f"prismatic joints are supported{planar}")

        fid = _frame_index(full_model, ee_frame)
        if fid is None:
            raise unknown_name("frame", ee_frame, [f.name for f in full_model.frames])
        if full_model.frames[fid].parentJoint == 0:
            raise self._fixed_frame_error(full_model, ee_frame, "it is fixed to the world (the description's root), "
                                          "so no joint moves it")
        if (self.base is None) != (not base_joints):
            raise ModelError("base_joints and base go together: give both (e.g. base_joints=('base_x', 'base_y', "
                             "'base_yaw'), base='differential') or neither for a fixed-base arm")
        base_joints = tuple(base_joints or ())
        if base_joints and len(base_joints) != 3:
            raise ModelError(f"base_joints names the planar joints (x slide, y slide, yaw hinge): got "
                             f"{len(base_joints)} names {base_joints}")
        for name in base_joints:
            known_joint(name, "base joint")
            one_dof(name, "base joint")
        chain = [full_model.names[j] for j in full_model.supports[full_model.frames[fid].parentJoint]][1:]
        for name in chain:
            if name in composites:
                raise _composite_error(f"a joint carrying ee_frame {ee_frame!r} cannot be used", name,
                                       *composites[name])
        if base_joints:
            _check_base_joints(full_model, base_joints)
        for name in base_joints:
            if name not in chain:
                raise ModelError(f"base joint {name!r} does not carry frame {ee_frame!r}")
        if arm_joints is None:
            arm_joints = [n for n in chain if n not in base_joints]
        else:
            for name in arm_joints:
                known_joint(name, "arm joint")
        for name in arm_joints:
            one_dof(name, "arm joint")
        keep = set(base_joints) | set(arm_joints)
        lock = [full_model.getJointId(n) for n in joint_names if n not in keep]
        model = pin.buildReducedModel(full_model, lock, pin.neutral(full_model)) if lock else full_model
        self.model = model
        self.data = model.createData()
        self.ee_frame = ee_frame
        self.ee_frame_id = _frame_index(model, ee_frame)
        self._frame_ids: dict[str, int] = {ee_frame: self.ee_frame_id}
        if model.frames[self.ee_frame_id].parentJoint == 0:
            raise self._fixed_frame_error(full_model, ee_frame, f"none of the joints kept ({', '.join(sorted(keep))}) "
                                          "moves it")
        self.joint_names: tuple[str, ...] = tuple(model.names[1:])
        self.nq = model.nq
        self.base_joints = base_joints
        self.base_idx = np.array([model.idx_qs[model.getJointId(n)] for n in base_joints], dtype=int)
        self.arm_joints = tuple(n for n in self.joint_names if n not in base_joints)
        self.arm_idx = np.array([model.idx_qs[model.getJointId(n)] for n in self.arm_joints], dtype=int)
        self.n_base = self.base.n_inputs if self.base else 0
        self.nv = self.n_base + len(self.arm_idx)
        self.input_names: tuple[str, ...] = (self.base.input_names if self.base else ()) + self.arm_joints
        self._yaw_i = int(self.base_idx[2]) if self.base else -1
        # limits: base positions are unbounded; |limit| >= 1e300 means none; velocity limits per input
        self.q_min = _held(model.lowerPositionLimit)
        self.q_max = _held(model.upperPositionLimit)
        self.q_min[self.base_idx] = -np.inf
        self.q_max[self.base_idx] = np.inf
        self._revolute = np.array([_joint_kind(model.joints[model.getJointId(n)]) != "prismatic"
                                   for n in self.joint_names], dtype=bool)
        self.tau_max = _held(model.effortLimit)[self.arm_idx]
        vlim = self._velocity_limits(model, valid, velocity_limits)
        if self.base is not None:
            x, y, yaw = base_joints
            base_lim = {"differential": (vlim[x], vlim[yaw]), "holonomic": (vlim[x], vlim[y], vlim[yaw])}
            v_max = list(base_lim[self.base.kind])
        else:
            v_max = []
        v_max += [vlim[n] for n in self.arm_joints]
        self.v_max = np.array(v_max, dtype=float)
        # preallocated work arrays for the hot path: Jq, B, J, T and dB/dyaw are views of one kinematics buffer
        # (kernels.kin_views), so that a compiled kernel takes them as one argument
        nq, nv = self.nq, self.nv
        self._kbuf = np.zeros(kernels.kin_offsets(nq, nv)[-1])
        o_Jq, o_B, o_J, o_T, o_dB, end = kernels.kin_offsets(nq, nv)
        kb = self._kbuf
        self._Jq = kb[o_Jq:o_B].reshape(6, nq)
        self._B = kb[o_B:o_J].reshape(nq, nv)
        self._J = kb[o_J:o_T].reshape(6, nv)
        self._T = kb[o_T:o_dB].reshape(4, 4)
        self._dB_yaw = kb[o_dB:end].reshape(nq, nv)
        self._T[:] = np.eye(4)
        if self.base is not None:
            for j, i in enumerate(self.arm_idx):
                self._B[i, self.n_base + j] = 1.0
        else:
            self._B[self.arm_idx, np.arange(self.nv)] = 1.0
        self._kin = Kinematics(np.zeros(self.nq), self._T, self._Jq, self._J, self._B)
        self._rinfo = np.zeros(kernels.N_RINFO, dtype=np.int64)
        if self.base is not None:
            self._rinfo[[kernels.R_IX, kernels.R_IY, kernels.R_IYAW]] = self.base_idx
        self._rinfo[kernels.R_NBASE] = self.n_base
        self._rinfo[kernels.R_NV] = nv
        self._rinfo[kernels.R_YAW] = self._yaw_i if self.base is not None else 0
        # live views of the end-effector's placement in Pinocchio's data (updated by every Jacobian computation)
        ee_placement = self.data.oMf[self.ee_frame_id]
        self._ee_R, self._ee_t = ee_placement.rotation, ee_placement.translation
        self._grad = np.zeros(self.nq)
        self._arm_grad = np.zeros(len(self.arm_idx))
        ai = self.arm_idx
        contiguous = len(ai) > 0 and np.array_equal(ai, np.arange(ai[0], ai[0] + len(ai)))
        self._arm_slice = slice(int(ai[0]), int(ai[0]) + len(ai)) if contiguous else None

    def _velocity_limits(self, model: pin.Model, valid: list[str],
                         given: Mapping[str, float] | None) -> dict[str, float]:
        """{joint: velocity limit [rad/s or m/s]} of the model's joints: the user's, else the description's, else a
        stated default (with one ModelWarning naming the joints that use one). A description's limit that is
        missing, zero, negative, not finite or >= 1e300 counts as none; the user's must be positive (inf allowed)."""
        given = dict(given or {})
        for name, value in given.items():
            if name not in valid:
                raise unknown_name("joint", name, valid)
            try:
                v = float(value)
            except (TypeError, ValueError):
                v = math.nan
            if not v > 0.0:
                raise ModelError(f"velocity_limits[{name!r}] must be a positive number [rad/s or m/s] (inf for no "
                                 f"limit); got {value!r}")
            given[name] = v
        used = set(self.arm_joints)
        if self.base is not None:
            x, y, yaw = self.base_joints
            used |= {x, yaw} if self.base.kind == "differential" else {x, y, yaw}
        out, defaulted = {}, []
        for i, name in enumerate(self.joint_names):
            if name in given:
                out[name] = given[name]
                continue
            lim = float(model.velocityLimit[model.idx_vs[model.getJointId(name)]])
            if 0.0 < lim < _HUGE:
                out[name] = lim
                continue
            out[name] = DEFAULT_REVOLUTE_VELOCITY if self._revolute[i] else DEFAULT_PRISMATIC_VELOCITY
            if name in used:
                defaulted.append(name)
        if defaulted:
            warnings.warn(ModelWarning(
                f"{self.source or 'the robot description'} states no velocity limit for joints "
                f"{', '.join(repr(n) for n in defaulted)}; using the defaults {DEFAULT_REVOLUTE_VELOCITY} rad/s for "
                f"a revolute joint (wbc.model.robot_model.DEFAULT_REVOLUTE_VELOCITY) and "
                f"{DEFAULT_PRISMATIC_VELOCITY} m/s for a prismatic one (DEFAULT_PRISMATIC_VELOCITY). State them in "
                "the description (URDF <limit "
                "velocity=...>, MJCF <custom><numeric name=\"velocity_limit:<joint>\" data=...>) or pass "
                "velocity_limits={joint: limit}"), stacklevel=3)
        return out

    @staticmethod
    def _fixed_frame_error(model: pin.Model, ee_frame: str, why: str) -> ModelError:
        moved = [f.name for f in model.frames if f.parentJoint != 0
                 and f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)]
        return ModelError(f"ee_frame {ee_frame!r} cannot be controlled: {why}. Choose a frame a joint moves, e.g. "
                          f"{', '.join(moved[-8:]) or '(the description has none)'}")

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_urdf(cls, path: str | pathlib.Path, ee_frame: str, base_joints: Sequence[str] | None = None,
                  base: str | None = None, arm_joints: Sequence[str] | None = None,
                  velocity_limits: dict[str, float] | None = None) -> RobotModel:
        """Model from a URDF file; joint limits (position, velocity, effort) come from its <limit> tags."""
        path = str(path)
        if not pathlib.Path(path).is_file():
            raise ModelError(f"no URDF file at {path!r}")
        try:
            model = pin.buildModelFromUrdf(path)
        except (RuntimeError, ValueError) as e:
            raise ModelError(f"cannot read URDF {path!r}: {e}") from e
        return cls(model, ee_frame, base_joints, base, arm_joints, velocity_limits, source=path)

    @classmethod
    def from_mjcf(cls, path: str | pathlib.Path, ee_frame: str, base_joints: Sequence[str] | None = None,
                  base: str | None = None, arm_joints: Sequence[str] | None = None,
                  velocity_limits: dict[str, float] | None = None) -> RobotModel:
        """Model from an MJCF file; velocity limits from its ``velocity_limit:<joint>`` custom numerics.

        The Pinocchio model is corrected and checked against MuJoCo's reading of the same file (the reference
        registered with :func:`set_mjcf_reference`): jointless bodies under ``<worldbody>`` get back the placement
        Pinocchio 3.8 drops, then a :class:`ModelError` refuses a model that lacks joints MuJoCo has or whose bodies
        and sites are more than 1e-6 m or 1e-6 rad from MuJoCo's at the neutral and three seeded configurations.
        """
        path = str(path)
        if not pathlib.Path(path).is_file():
            raise ModelError(f"no MJCF file at {path!r}")
        try:
            model = pin.buildModelFromMJCF(path)
        except (RuntimeError, ValueError) as e:
            raise ModelError(f"cannot read MJCF {path!r}: {e}") from e
        model = _angle_joints(model)
        body_joints = None
        if _MJCF_REFERENCE is None:
            warnings.warn(ModelWarning(f"MJCF {path!r} is loaded unchecked: no MuJoCo reference is registered "
                                       "(wbc.model.robot_model.set_mjcf_reference)"), stacklevel=2)
        else:
            ref = _MJCF_REFERENCE(path)
            _place_root_bodies(model, ref.root_placements)
            _check_against_reference(model, ref, path)
            body_joints = ref.body_joints
        for name, limit in _mjcf_velocity_limits(path).items():
            if model.existJointName(name) and model.joints[model.getJointId(name)].nv == 1:
                model.velocityLimit[model.idx_vs[model.getJointId(name)]] = limit
        return cls(model, ee_frame, base_joints, base, arm_joints, velocity_limits, source=path,
                   body_joints=body_joints)

    # ---------------------------------------------------------------- checks
    def check_q(self, q: np.ndarray, finite: bool = True) -> np.ndarray:
        """q as a float array of shape (nq,), or :class:`TargetError` if malformed or (with ``finite``, the default)
        not finite."""
        try:
            q = np.asarray(q, dtype=float)
        except (TypeError, ValueError):
            raise TargetError(f"q must be numbers, one per joint {self.joint_names}; got {q!r}") from None
        if q.shape != (self.nq,):
            raise TargetError(f"q must have shape ({self.nq},) for joints {self.joint_names}; got {q.shape}")
        if finite and not kernels.all_finite(q):
            raise TargetError(f"q is not finite: {q}")
        return q

    def frame_id(self, frame: str) -> int:
        """Index of the model's frame ``frame`` (the link's where a link and a joint share the name), or
        :class:`ModelError` naming the valid frames."""
        fid = self._frame_ids.get(frame)
        if fid is None:
            fid = _frame_index(self.model, frame)
            if fid is None:
                raise unknown_name("frame", frame, [f.name for f in self.model.frames])
            self._frame_ids[frame] = fid
        return fid

    # ---------------------------------------------------------------- kinematics
    def input_map(self, q: np.ndarray) -> np.ndarray:
        """B(q), (nq, nv): joint rates from control inputs, qdot = B v (the base's S(yaw) block, identity for the arm).

        The returned array is the model's own buffer, rewritten by the next call: copy it to keep it.
        """
        if self.base is not None:
            self._B[self.base_idx, : self.n_base] = self.base.S(q[self._yaw_i])
        return self._B

    def kinematics(self, q: np.ndarray, frame_id: int | None = None) -> Kinematics:
        """One kinematics pass: pose, joint Jacobian and whole-body Jacobian of the end-effector (or ``frame_id``).

        For the end-effector the arrays are the model's buffers, reused by the next call (the hot path allocates
        nothing it can keep); for another frame they are fresh copies.
        """
        fid = self.ee_frame_id if frame_id is None else frame_id
        Jq = pin.computeFrameJacobian(self.model, self.data, q, fid, _LWA)
        if fid != self.ee_frame_id:
            B = self.input_map(q).copy()
            return Kinematics(q, np.array(self.data.oMf[fid].homogeneous), Jq, Jq @ B, B)
        kernels.whole_body(Jq, self._ee_R, self._ee_t, q, self._rinfo, self._kbuf)
        kin = self._kin
        kin.q = q
        return kin

    def ee_jacobian_pin(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's (6, nq) end-effector Jacobian at a checked q (world-aligned axes), which also updates the
        placement views the fast path reads; the compiled build (wbc.control.fast_kernel) does the rest of
        :meth:`kinematics`. Internal to the hot path."""
        return pin.computeFrameJacobian(self.model, self.data, q, self.ee_frame_id, _LWA)

    def fk(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        """(4, 4) world pose T_world_<frame> (the end-effector frame by default)."""
        q = self.check_q(q)
        fid = self.ee_frame_id if frame is None else self.frame_id(frame)
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array(self.data.oMf[fid].homogeneous)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """(6, nv) whole-body Jacobian [J_base J_arm] over the inputs, world-aligned axes at the end-effector."""
        return self.kinematics(self.check_q(q)).J.copy()

    def arm_jacobian(self, q: np.ndarray) -> np.ndarray:
        """(6, n_arm) Jacobian of the arm joints alone."""
        return self.kinematics(self.check_q(q)).Jq[:, self.arm_idx].copy()

    def integrate(self, q: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
        """Configuration after holding inputs v for dt [s]: the base's control model (exact arc), then the arm joints.

        Pure kinematics: joint limits are not clipped here (a plant or a controller enforces them). Raises
        :class:`TargetError` for q or v of the wrong shape or not finite, or dt not positive and finite.
        """
        try:
            q = np.asarray(q, dtype=float)
            v = np.asarray(v, dtype=float)
            dt = float(dt)
        except (TypeError, ValueError):
            raise TargetError(f"q, v and dt must be numbers; got q={q!r}, v={v!r}, dt={dt!r}") from None
        if v.shape != (self.nv,) or q.shape != (self.nq,):
            raise TargetError(f"q and v must have shapes ({self.nq},) and ({self.nv},) for joints {self.joint_names} "
                              f"and inputs {self.input_names}; got {q.shape} and {v.shape}")
        if not (dt > 0.0 and math.isfinite(dt)):
            raise TargetError(f"dt [s] must be positive and finite; got {dt}")
        out = np.empty(self.nq)
        problem = kernels.integrate_checked(q, v, dt, self._rinfo, self.arm_idx, out)
        if problem:
            raise TargetError(f"q is not finite: {q}" if problem == 1 else f"v is not finite: {v}")
        return out

    def _dB(self, q: np.ndarray) -> dict[int, np.ndarray] | None:
        """{yaw index: dB/dyaw} for the NumPy reference gradient (None for a fixed base)."""
        if self.base is None:
            return None
        dB = np.zeros((self.nq, self.nv))
        dB[self.base_idx, : self.n_base] = self.base.dS_dyaw(q[self._yaw_i])
        return {self._yaw_i: dB}

    def manipulability(self, q: np.ndarray, arm_only: bool = False) -> float:
        """sqrt(det(J J^T)) of the whole-body Jacobian (or of the arm's alone with ``arm_only``)."""
        k = self.kinematics(self.check_q(q))
        return manipulability_of(k.Jq[:, self.arm_idx] if arm_only else k.J)

    def manipulability_gradient(self, q: np.ndarray, arm_only: bool = False) -> np.ndarray:
        """dM/dq, shape (nq,), of :meth:`manipulability` (analytic, see wbc.model.manipulability)."""
        return self.manipulability_and_gradient(self.kinematics(self.check_q(q)), arm_only)[1].copy()

    def manipulability_and_gradient(self, kin: Kinematics, arm_only: bool = False) -> tuple[float, np.ndarray]:
        """(M, dM/dq) from an existing kinematics pass (the hot-path form: compiled kernel, reused buffers).

        With ``arm_only`` the arm's columns form a serial chain of their own; a rigid motion of the whole arm by the
        base leaves its manipulability unchanged, so the base entries of the gradient are zero.
        """
        g = self._grad
        if arm_only:
            a = self._arm_slice
            if a is None:    # arm joints not contiguous in q: gather them
                M = kernels.manipulability_gradient_chain(np.ascontiguousarray(kin.Jq[:, self.arm_idx]),
                                                          self._arm_grad)
                g[:] = 0.0
                g[self.arm_idx] = self._arm_grad
                return M, g
            M = kernels.manipulability_gradient_chain(kin.Jq[:, a], self._arm_grad)
            g[a] = self._arm_grad
            return M, g
        # the kinematics pass wrote dB/dyaw beside B; a kinematics of another origin gets it computed here
        dB = self._dB_yaw if kin is self._kin or self.base is None else self.manipulability_dB(kin.q)
        M = kernels.manipulability_gradient(kin.Jq, kin.B, self._yaw_i, dB, g)
        return M, g

    def manipulability_dB(self, q: np.ndarray) -> np.ndarray:
        """dB/dyaw, (nq, nv), written into the model's buffer (zero for a fixed base)."""
        dB = self._dB_yaw
        if self.base is not None:
            dB[self.base_idx, : self.n_base] = self.base.dS_dyaw(q[self._yaw_i])
        return dB

    # ---------------------------------------------------------------- configurations
    def neutral(self) -> np.ndarray:
        """A configuration with every joint at zero, clipped into its limits."""
        return np.clip(np.zeros(self.nq), self.q_min, self.q_max)

    def random_configuration(self, rng: np.random.Generator | int, margin: float = 0.0,
                             base_range: float = 1.0) -> np.ndarray:
        """Uniform arm joints within limits shrunk by ``margin`` [rad or m] on each side; base x, y uniform in
        +-``base_range`` [m] and yaw in +-pi. An arm joint without limits is drawn in [-pi, pi] [rad] (revolute) or
        [-base_range, base_range] [m] (prismatic); one with a single limit over a span of that width from it.
        ``rng``: a numpy Generator or a seed."""
        rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        q = np.zeros(self.nq)
        a = self.arm_idx
        lo, hi = self.q_min[a] + margin, self.q_max[a] - margin
        span = np.where(self._revolute[a], 2.0 * math.pi, 2.0 * base_range)
        lo_free, hi_free = ~np.isfinite(lo), ~np.isfinite(hi)
        lo, hi = (np.where(lo_free, np.where(hi_free, -0.5 * span, hi - span), lo),
                  np.where(hi_free, np.where(lo_free, 0.5 * span, lo + span), hi))
        q[a] = rng.uniform(lo, hi)
        if self.base is not None:
            q[self.base_idx] = rng.uniform([-base_range, -base_range, -math.pi], [base_range, base_range, math.pi])
        return q

    def __repr__(self) -> str:
        kind = self.base.kind if self.base else "fixed"
        return f"RobotModel({kind} base, nq={self.nq}, nv={self.nv}, ee={self.ee_frame!r}, inputs={self.input_names})"
