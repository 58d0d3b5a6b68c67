"""Reading and checking a robot description for :class:`wbc.RobotModel`: joint kinds, frames, composite joints,
the planar base's joints, velocity limits (an MJCF file's agreement with MuJoCo: wbc.model.mjcf_check).

A description is read right or refused with a :class:`~wbc.errors.ModelError` that says what to change: a URDF
``continuous`` joint is one angle in q with limits +-inf; several joints merged into one composite joint, base
joints that do not slide along world x and y and turn about world z, and an end-effector frame no joint moves are
refused (:func:`select_joints`); a missing velocity limit gets DEFAULT_REVOLUTE_VELOCITY or
DEFAULT_PRISMATIC_VELOCITY with a :class:`~wbc.errors.ModelWarning` (:func:`velocity_limits`).
"""

from __future__ import annotations

import itertools
import math
import pathlib
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from wbc.errors import ModelError, ModelWarning, unknown_name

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
HUGE = 1e300               # a limit this large (URDF's and Pinocchio's "none") is held as infinite

#: [rad/s] velocity limit given to a revolute joint whose description states none (with a ModelWarning).
DEFAULT_REVOLUTE_VELOCITY = 1.0
#: [m/s] velocity limit given to a prismatic joint whose description states none (with a ModelWarning).
DEFAULT_PRISMATIC_VELOCITY = 0.5


def _short(jmodel) -> str:
    """Pinocchio's joint kind without the "JointModel" prefix ("RZ", "PX", "RUBZ", "Composite", ...)."""
    return jmodel.shortname().replace("JointModel", "")


def joint_kind(jmodel) -> str:
    """"prismatic", "revolute" or Pinocchio's short kind of any other joint ("RUBZ", "Composite", ...)."""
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


def held_limits(x: np.ndarray) -> np.ndarray:
    """Limits with every |value| >= 1e300 (Pinocchio's and URDF's stand-ins for "none") held as +-inf."""
    x = np.array(x, dtype=float)
    x[np.abs(x) >= HUGE] = np.copysign(np.inf, x[np.abs(x) >= HUGE])
    return x



def frame_index(model: pin.Model, name: str) -> int | None:
    """Index of the frame called ``name``; where several share it (URDF lets a link and a joint have one name), the
    link's (BODY), then an operational frame, a fixed joint, a joint, a sensor. None if there is none."""
    found = [i for i, f in enumerate(model.frames) if f.name == name]
    if len(found) <= 1:
        return found[0] if found else None
    return min(found, key=lambda i: _FRAME_PREFERENCE.get(model.frames[i].type, len(_FRAME_PREFERENCE)))


def composite_joints(model: pin.Model,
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


def angle_joints(model: pin.Model) -> pin.Model:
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



def fixed_frame_error(model: pin.Model, ee_frame: str, why: str) -> ModelError:
    """The ModelError for an end-effector frame no joint moves, naming frames that some joint does move."""
    moved = [f.name for f in model.frames if f.parentJoint != 0
             and f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)]
    return ModelError(f"ee_frame {ee_frame!r} cannot be controlled: {why}. Choose a frame a joint moves, e.g. "
                      f"{', '.join(moved[-8:]) or '(the description has none)'}")


@dataclass(frozen=True)
class JointSelection:
    """The joints :func:`select_joints` keeps: ``model`` the reduced Pinocchio model (base and arm joints; every
    other joint locked at zero), ``base_joints`` (x slide, y slide, yaw hinge, or ()), ``valid`` the joint names a
    user may name (a composite joint's members in place of Pinocchio's name for it)."""

    model: pin.Model
    base_joints: tuple[str, ...]
    valid: list[str]


def select_joints(full_model: pin.Model, ee_frame: str, base_joints: Sequence[str] | None, has_base: bool,
                  arm_joints: Sequence[str] | None, body_joints: Mapping[str, Sequence[str]] | None
                  ) -> JointSelection:
    """Check the joints a RobotModel is asked to control over ``full_model`` (see :class:`wbc.RobotModel`) and
    reduce the model to them; :class:`ModelError` for what cannot be used (an unknown or composite joint, a joint
    of more than one degree of freedom, base joints that do not mean x, y, yaw, a fixed end-effector frame)."""
    joint_names = list(full_model.names)[1:]
    composites = composite_joints(full_model, body_joints)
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

    fid = frame_index(full_model, ee_frame)
    if fid is None:
        raise unknown_name("frame", ee_frame, [f.name for f in full_model.frames])
    if full_model.frames[fid].parentJoint == 0:
        raise fixed_frame_error(full_model, ee_frame, "it is fixed to the world (the description's root), so no "
                                "joint moves it")
    if (not has_base) != (not base_joints):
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
    if model.frames[frame_index(model, ee_frame)].parentJoint == 0:
        raise fixed_frame_error(full_model, ee_frame, f"none of the joints kept ({', '.join(sorted(keep))}) moves it")
    return JointSelection(model, base_joints, valid)


def velocity_limits(model: pin.Model, joint_names: Sequence[str], revolute: np.ndarray, used: set[str],
                    valid: list[str], given: Mapping[str, float] | None, source: str = "") -> dict[str, float]:
    """{joint: velocity limit [rad/s or m/s]} of the model's joints: the user's (``given``), else the
    description's, else a stated default (with one ModelWarning naming the joints in ``used`` that get one). A
    description's limit that is missing, zero, negative, not finite or >= 1e300 counts as none; the user's must be
    positive (inf allowed). ``revolute``: per joint of ``joint_names``, whether it turns (else it slides)."""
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
    out, defaulted = {}, []
    for i, name in enumerate(joint_names):
        if name in given:
            out[name] = given[name]
            continue
        lim = float(model.velocityLimit[model.idx_vs[model.getJointId(name)]])
        if 0.0 < lim < HUGE:
            out[name] = lim
            continue
        out[name] = DEFAULT_REVOLUTE_VELOCITY if revolute[i] else DEFAULT_PRISMATIC_VELOCITY
        if name in used:
            defaulted.append(name)
    if defaulted:
        warnings.warn(ModelWarning(
            f"{source or 'the robot description'} states no velocity limit for joints "
            f"{', '.join(repr(n) for n in defaulted)}; using the defaults {DEFAULT_REVOLUTE_VELOCITY} rad/s for "
            f"a revolute joint (wbc.model.description.DEFAULT_REVOLUTE_VELOCITY) and "
            f"{DEFAULT_PRISMATIC_VELOCITY} m/s for a prismatic one (DEFAULT_PRISMATIC_VELOCITY). State them in "
            "the description (URDF <limit "
            "velocity=...>, MJCF <custom><numeric name=\"velocity_limit:<joint>\" data=...>) or pass "
            "velocity_limits={joint: limit}"), stacklevel=3)
    return out


# ---------------------------------------------------------------- reading the files


def read_urdf(path: str) -> pin.Model:
    """Pinocchio's model of a URDF file (joint limits from its <limit> tags), or :class:`ModelError`."""
    if not pathlib.Path(path).is_file():
        raise ModelError(f"no URDF file at {path!r}")
    try:
        return pin.buildModelFromUrdf(path)
    except (RuntimeError, ValueError) as e:
        raise ModelError(f"cannot read URDF {path!r}: {e}") from e
