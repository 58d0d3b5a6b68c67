"""An MJCF file's agreement with MuJoCo's own reading of it: :func:`read_mjcf` corrects and checks the Pinocchio
model of the file against the reference (:class:`wbc.model.mjcf_reference.MjcfReference` by default).

Pinocchio 3.8's MJCF reader gets some files wrong without a word: it drops the placement of a jointless body under
``<worldbody>``, everything below a ``<frame>`` element and every body tree after the first. The correction puts
the placements back; the check refuses (:class:`~wbc.errors.ModelError`) a model that lacks joints MuJoCo has or
whose bodies and sites are more than 1e-6 m or 1e-6 rad from MuJoCo's.
"""

from __future__ import annotations

import math
import pathlib
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from wbc.errors import ConfigError, ModelError, ModelWarning
from wbc.model.collision_geometry import MjcfGeom
from wbc.model.description import HUGE, angle_joints, composite_joints

if TYPE_CHECKING:
    from wbc.model.mjcf_reference import MjcfReference

_AGREE_M = 1e-6             # [m] the largest position gap from MuJoCo's kinematics an MJCF model may have
_AGREE_RAD = 1e-6           # [rad] the largest orientation gap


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


# ---------------------------------------------------------------- the MuJoCo reference of an MJCF file


def _mujoco_reference(path: str) -> MjcfReference:
    """MuJoCo's reading of an MJCF file (wbc.model.mjcf_reference; imports mujoco on the first MJCF load only, so
    that ``import wbc`` stays free of it)."""
    from wbc.model.mjcf_reference import MjcfReference

    return MjcfReference(path)


_MJCF_REFERENCE: Callable[[str], MjcfReference] | None = _mujoco_reference


def set_mjcf_reference(factory: Callable[[str], MjcfReference] | None) -> None:
    """Replace the factory ``path -> reference`` that :func:`read_mjcf` corrects and checks its Pinocchio model
    with (default: MuJoCo's reading, :class:`wbc.model.mjcf_reference.MjcfReference`; a replacement answers the
    same attributes). None turns the check off: read_mjcf then warns that the model is unchecked."""
    global _MJCF_REFERENCE
    if factory is not None and not callable(factory):
        raise ConfigError(f"the MJCF reference factory must be callable (path -> reference) or None; got {factory!r}")
    _MJCF_REFERENCE = factory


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


def _check_against_reference(model: pin.Model, ref: MjcfReference, path: str) -> float:
    """Refuse (ModelError) a Pinocchio model of an MJCF file that MuJoCo reads differently; returns the worst gap [m].

    Two checks: every named hinge/slide joint MuJoCo has is in the model (alone or inside a composite joint); and the
    world poses of every body and site both name agree within 1e-6 m and 1e-6 rad at the neutral configuration and
    at three seeded configurations within the joint limits (a joint without limits drawn in [-pi, pi] rad or
    [-1, 1] m). Joints the MJCF leaves unnamed stay at zero on both sides.
    """
    composites = composite_joints(model, ref.body_joints)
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
            lo = lo if -HUGE < lo < HUGE else -free
            hi = hi if -HUGE < hi < HUGE else free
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


def read_mjcf(path: str) -> tuple[pin.Model, Mapping[str, tuple[str, ...]] | None, dict[str, dict[str, float]],
                                   tuple[MjcfGeom, ...]]:
    """Pinocchio's model of an MJCF file, corrected and checked against the registered reference (MuJoCo's
    reading; :func:`set_mjcf_reference`), with the velocity limits of its ``velocity_limit:<joint>`` custom
    numerics; {body: its joints} from the reference (None when unchecked); the file's named keyframes,
    {name: {joint: value}} (empty when unchecked); and the geoms of its bodies as MuJoCo compiled them (the
    reference's ``geoms``; empty when unchecked or when a replacement reference has none).

    Continuous joints become one-angle joints; jointless bodies under ``<worldbody>`` get back the placement
    Pinocchio 3.8 drops; then a :class:`ModelError` refuses a model that lacks joints MuJoCo has or whose bodies and
    sites are more than 1e-6 m or 1e-6 rad from MuJoCo's at the neutral and three seeded configurations.
    """
    if not pathlib.Path(path).is_file():
        raise ModelError(f"no MJCF file at {path!r}")
    try:
        model = pin.buildModelFromMJCF(path)
    except (RuntimeError, ValueError) as e:
        raise ModelError(f"cannot read MJCF {path!r}: {e}") from e
    model = angle_joints(model)
    body_joints = None
    keyframes: dict[str, dict[str, float]] = {}
    geoms: tuple[MjcfGeom, ...] = ()
    if _MJCF_REFERENCE is None:
        warnings.warn(ModelWarning(f"MJCF {path!r} is loaded unchecked: no MuJoCo reference is registered "
                                   "(wbc.model.description.set_mjcf_reference)"), stacklevel=3)
    else:
        ref = _MJCF_REFERENCE(path)
        _place_root_bodies(model, ref.root_placements)
        _check_against_reference(model, ref, path)
        body_joints = ref.body_joints
        keyframes = dict(ref.keyframes)
        geoms = tuple(getattr(ref, "geoms", ()))
    for name, limit in _mjcf_velocity_limits(path).items():
        if model.existJointName(name) and model.joints[model.getJointId(name)].nv == 1:
            model.velocityLimit[model.idx_vs[model.getJointId(name)]] = limit
    return model, body_joints, keyframes, geoms
