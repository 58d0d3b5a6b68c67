"""Condition: what a constrained move watches and what "met" means (SPEC 7), shared by its three uses.

A :class:`Condition` names

* a **quantity**: ``"position"`` [m; rad], ``"velocity"`` [m/s; rad/s] or ``"force"`` [N; Nm] of the end-effector;
* its **axes**: one of x, y, z, roll, pitch, yaw (the signed component), or several of the same kind (all linear or
  all angular), which name their Euclidean norm: ``"xy"``, ``("x", "y")`` and ``"x y"`` all mean |.|_xy, ``"xyz"``
  the full magnitude. To bound components separately, give one condition per axis;
* a **frame** whose axes (and, for positions, origin) the components are expressed in: ``"ee"``, ``"world"`` or any
  named frame of the robot model (checked by :meth:`Condition.validate_frame`, which the move runner calls);
* a **relation** to a **bound**: ``"<"`` (value < bound), ``">"`` (value > bound) or ``"="`` (|value - bound| <=
  ``tolerance``). The relation states the envelope the move must stay in: :meth:`Condition.satisfied` is True
  inside it.

What each quantity measures, from a :class:`wbc.moves.MoveSample` (the runner builds one per control tick):

* position, frame ``"ee"``: the end-effector's displacement from its pose at the start of the move, in the start
  pose's axes (the ee's own position in its own frame is always zero); frame ``"world"`` or a named frame: the
  ee origin's coordinates in that frame. Angles: a single roll, pitch or yaw is that Z-Y-X Euler angle of the ee's
  orientation relative to the frame (R = Rz(yaw) Ry(pitch) Rx(roll)); several angular axes give the norm of those
  components of the rotation vector (all three: the rotation angle).
* velocity: the ee twist (linear velocity of its origin, angular velocity) in the frame's axes (for ``"ee"``, the
  current ee axes).
* force: the wrench the environment applies at the ee (force [N], torque about the ee origin [Nm]) in the frame's
  axes (for ``"ee"``, the current ee axes: the gripper frame of SPEC 8). Pushing the tool along its +z into a
  surface reads F_z < 0.

A condition is put to one of three uses, each a subclass that adds and validates only its own parameters:
:class:`wbc.moves.HardStop` (halt the move when the value leaves the envelope, and report it),
:class:`wbc.moves.Regulator` (adjust the commanded twist by the force law; ``gain``, ``max_speed``) and
:class:`wbc.moves.QpRow` (a QP row that keeps the value inside the envelope; ``row_gain``). A parameter of another
use raises :class:`wbc.ConstraintSpecError` naming the use it belongs to; so does an unknown quantity, axis, frame
or relation, a bound or tolerance that is not a finite number, or a tolerance on anything but ``"="``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

import numpy as np

from wbc.errors import ConstraintSpecError
from wbc.geometry.rotations import rpy_from_matrix
from wbc.geometry.validation import finite
from wbc.model.robot_model import RobotModel
from wbc.moves.sample import MoveSample

QUANTITIES = ("position", "velocity", "force")
LINEAR_AXES = ("x", "y", "z")
ANGULAR_AXES = ("roll", "pitch", "yaw")
AXES = LINEAR_AXES + ANGULAR_AXES
RELATIONS = ("<", ">", "=")
#: frames every robot has; any other name must be a frame of the robot model
BUILTIN_FRAMES = ("ee", "world")
_RELATION_ALIASES = {"<": "<", "<=": "<", ">": ">", ">=": ">", "=": "=", "==": "="}
_UNITS = {("position", True): "m", ("position", False): "rad", ("velocity", True): "m/s",
          ("velocity", False): "rad/s", ("force", True): "N", ("force", False): "Nm"}
#: the parameters that belong to one use only: name -> (the use's mode label, its class)
USE_PARAMETERS = {"gain": ("regulator", "Regulator"), "max_speed": ("regulator", "Regulator"),
                  "row_gain": ("row", "QpRow")}
#: why a use refuses a parameter of another, where a hint helps: (parameter, refusing class) -> hint
_REFUSAL_HINTS = {("gain", "HardStop"): " (a hard limit stops the move, it does not regulate)",
                  ("gain", "QpRow"): " (a row's convergence rate is row_gain [1/s])"}


def parse_axes(axes) -> tuple[str, ...]:
    """Canonical axis names (order x y z roll pitch yaw) from "z", "xy", "x y", ("x", "y"), ("roll",) etc."""
    valid = (f"valid axes: {', '.join(AXES)}, or several of one kind for a magnitude (e.g. 'xy', 'xyz', "
             "('roll', 'pitch'))")
    if isinstance(axes, str):
        tokens = [t for t in re.split(r"[\s,+|]+", axes.strip()) if t]
    elif isinstance(axes, Sequence) and all(isinstance(a, str) for a in axes):
        tokens = [t for a in axes for t in re.split(r"[\s,+|]+", a.strip()) if t]
    else:
        raise ConstraintSpecError(f"axes must be a string or a sequence of strings; got {axes!r}; {valid}")
    names: list[str] = []
    for tok in tokens:
        t = tok.lower()
        if t in AXES:
            names.append(t)
        elif t and all(c in "xyz" for c in t):
            names.extend(t)
        else:
            raise ConstraintSpecError(f"unknown axis {tok!r}; {valid}")
    if not names:
        raise ConstraintSpecError(f"no axis given; {valid}")
    if len(set(names)) != len(names):
        raise ConstraintSpecError(f"axis repeated in {axes!r}; {valid}")
    kinds = {n in LINEAR_AXES for n in names}
    if len(kinds) > 1:
        raise ConstraintSpecError(f"a magnitude mixes linear and angular axes in {axes!r} (different units); {valid}")
    return tuple(sorted(names, key=AXES.index))


def _finite(name: str, value) -> float:
    return finite(name, value, ConstraintSpecError)


def _rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis times angle [rad]) of R: vee(R) theta / |vee(R)|, theta = atan2(|vee(R)|, (tr R - 1)
    / 2); at a half turn the axis comes from the symmetric part (R + I) / 2."""
    vee = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = float(np.linalg.norm(vee))
    c = (R[0, 0] + R[1, 1] + R[2, 2] - 1.0) / 2.0
    th = math.atan2(s, c)
    if s < 1e-12:
        if c > 0.0:
            return vee
        # a half turn: the axis from the symmetric part
        B = 0.5 * (R + np.eye(3))
        k = int(np.argmax(np.diag(B)))
        a = B[:, k] / math.sqrt(max(B[k, k], 1e-300))
        return th * a
    return vee * (th / s)


class Condition:
    """What is measured and what "met" means (see the module docstring for every field).

    Parameters: ``quantity``, ``axes``, ``relation``, ``bound`` [SI units of the quantity and axes], ``tolerance``
    (required for "=", [same units as the bound]; refused otherwise), ``frame`` ("ee" by default), ``name`` (a label
    for results; default: a description such as ``"force z > -12 N (ee)"``), ``robot`` (optional: validate the frame
    now). A use's own parameters (``gain``, ``max_speed``, ``row_gain``) given to another raise
    :class:`wbc.ConstraintSpecError` naming the use they belong to.
    """

    #: the use's label in records ("hard", "regulator", "row"); None for a bare condition
    mode: str | None = None

    def __init__(self, quantity: str, axes, relation: str, bound: float, *, tolerance: float | None = None,
                 frame: str = "ee", name: str | None = None, robot: RobotModel | None = None, **others) -> None:
        if quantity not in QUANTITIES:
            raise ConstraintSpecError(f"unknown quantity {quantity!r}; valid quantities: {', '.join(QUANTITIES)}")
        self.quantity = quantity
        self.axes = parse_axes(axes)
        if not isinstance(relation, str) or relation not in _RELATION_ALIASES:
            raise ConstraintSpecError(f"unknown relation {relation!r}; valid relations: '<', '>', '=' "
                                      "(also accepted: '<=', '>=', '==')")
        self.relation = _RELATION_ALIASES[relation]
        self.bound = _finite("bound", bound)
        if not isinstance(frame, str) or not frame:
            raise ConstraintSpecError(f"frame must be 'ee', 'world' or the name of a frame of the robot model; got "
                                      f"{frame!r}")
        self.frame = frame
        # tolerance: only and always for "="
        if self.relation == "=":
            if tolerance is None:
                raise ConstraintSpecError("relation '=' needs a tolerance (|value - bound| <= tolerance is met)")
            self.tolerance = _finite("tolerance", tolerance)
            if self.tolerance < 0.0:
                raise ConstraintSpecError(f"tolerance must be non-negative; got {tolerance}")
        else:
            if tolerance is not None:
                raise ConstraintSpecError(f"a tolerance applies only to relation '='; relation {relation!r} takes "
                                          "none")
            self.tolerance = None
        self._refuse(others)
        self._idx = np.array([AXES.index(a) % 3 for a in self.axes])
        self._ee_wrench_idx = (tuple(AXES.index(a) for a in self.axes)
                               if quantity == "force" and frame == "ee" else None)
        self.name = str(name) if name is not None else self.describe()
        if robot is not None:
            self.validate_frame(robot)

    def _refuse(self, others: dict) -> None:
        """Raise :class:`wbc.ConstraintSpecError` for the first parameter this use does not take."""
        mine = type(self).__name__
        for key, value in others.items():
            if value is None:
                continue                    # an explicit None is the parameter's absence
            if key in USE_PARAMETERS:
                mode, owner = USE_PARAMETERS[key]
                article = "a " if key == "gain" else ""
                raise ConstraintSpecError(f"{article}{key} applies only to mode {mode!r} (wbc.moves.{owner}); a "
                                          f"{mine} takes none{_REFUSAL_HINTS.get((key, mine), '')}")
            raise ConstraintSpecError(f"unknown parameter {key!r} of a {mine}; valid: quantity, axes, relation, "
                                      "bound, tolerance, frame, name, robot"
                                      + "".join(f", {k}" for k, (_, o) in USE_PARAMETERS.items() if o == mine))

    def validate_frame(self, robot: RobotModel) -> None:
        """Raise :class:`wbc.ConstraintSpecError` unless the frame is "ee", "world" or a frame of ``robot``."""
        if self.frame in BUILTIN_FRAMES:
            return
        names = [f.name for f in robot.model.frames]
        if self.frame not in names:
            raise ConstraintSpecError(f"unknown frame {self.frame!r}; valid frames: ee, world, or a frame of the "
                                      f"robot: {', '.join(n for n in names if n != 'universe')}")

    # ------------------------------------------------------------------ properties
    @property
    def linear(self) -> bool:
        """True for linear axes (x, y, z), False for angular ones."""
        return self.axes[0] in LINEAR_AXES

    @property
    def magnitude(self) -> bool:
        """True when several axes name a norm."""
        return len(self.axes) > 1

    @property
    def unit(self) -> str:
        return _UNITS[(self.quantity, self.linear)]

    def describe(self) -> str:
        """e.g. ``"force |xy| < 20 N (ee)"``."""
        ax = "|" + "".join(self.axes) + "|" if self.magnitude and self.linear else \
            ("|" + ",".join(self.axes) + "|" if self.magnitude else self.axes[0])
        tol = f" +- {self.tolerance:g}" if self.relation == "=" else ""
        return f"{self.quantity} {ax} {self.relation} {self.bound:g}{tol} {self.unit} ({self.frame})"

    def _extra_repr(self) -> str:
        return ""

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.describe()!r}{self._extra_repr()})"

    def to_dict(self) -> dict:
        """JSON-ready description (results, logs): the condition, the use's ``mode`` label and its ``gain`` (None
        but for a regulator)."""
        return {"name": self.name, "quantity": self.quantity, "axes": list(self.axes), "frame": self.frame,
                "relation": self.relation, "bound": self.bound, "tolerance": self.tolerance, "mode": self.mode,
                "gain": getattr(self, "gain", None), "unit": self.unit}

    def row(self):
        """The QP row term of this condition: only a :class:`wbc.moves.QpRow` is one (it returns itself); any other
        use raises :class:`wbc.ConstraintSpecError`."""
        raise ConstraintSpecError(f"{self.name} is a {type(self).__name__} (mode {self.mode!r}); only mode 'row' "
                                  "(wbc.moves.QpRow) compiles to a QP row")

    # ------------------------------------------------------------------ evaluation
    def frame_rotation(self, sample: MoveSample) -> np.ndarray:
        """R_world_frame the components are expressed in (for "ee": the start pose for positions, the current ee
        axes otherwise)."""
        if self.frame == "world":
            return np.eye(3)
        if self.frame == "ee":
            if self.quantity == "position":
                T0 = sample.T_world_start if sample.T_world_start is not None else sample.T_world_ee
                return T0[:3, :3]
            return sample.T_world_ee[:3, :3]
        return sample.frame_pose(self.frame)[:3, :3]

    def components(self, sample: MoveSample) -> np.ndarray:
        """The (3,) linear or angular components of the quantity in the frame's axes (see the module docstring)."""
        q = self.quantity
        T = sample.T_world_ee
        if q == "force" and self.frame == "ee":
            return (sample.wrench_ee[:3] if self.linear else sample.wrench_ee[3:]).copy()
        R = self.frame_rotation(sample)
        if q == "position":
            if self.frame == "ee":
                T0 = sample.T_world_start if sample.T_world_start is not None else T
                o = T0[:3, 3]
            elif self.frame == "world":
                o = np.zeros(3)
            else:
                o = sample.frame_pose(self.frame)[:3, 3]
            if self.linear:
                return R.T @ (T[:3, 3] - o)
            R_rel = R.T @ T[:3, :3]
            return _rotvec(R_rel) if self.magnitude else rpy_from_matrix(R_rel)
        if q == "velocity":
            if sample.twist is None:
                raise ConstraintSpecError(f"{self.name}: the sample carries no twist (velocity constraints need one)")
            w = sample.twist[:3] if self.linear else sample.twist[3:]
            return R.T @ w
        w = sample.wrench_ee[:3] if self.linear else sample.wrench_ee[3:]
        if self.frame == "ee":
            return w.copy()
        return R.T @ (T[:3, :3] @ w)

    def measure(self, sample: MoveSample) -> float:
        """The scalar this condition watches: the signed component, or the norm for a magnitude."""
        if self._ee_wrench_idx is not None:
            # the common case (forces and torques in the ee's own axes): straight from the sample's wrench
            w = sample.wrench_ee.tolist()
            if len(self._ee_wrench_idx) == 1:
                return w[self._ee_wrench_idx[0]]
            return math.sqrt(sum(w[i] * w[i] for i in self._ee_wrench_idx))
        c = self.components(sample)[self._idx]
        return math.sqrt(float(c @ c)) if self.magnitude else float(c[0])

    def satisfied(self, value: float) -> bool:
        """Whether ``value`` is inside the envelope (value < bound, value > bound, or within the tolerance)."""
        if self.relation == "<":
            return value < self.bound
        if self.relation == ">":
            return value > self.bound
        return abs(value - self.bound) <= self.tolerance

    def direction(self, sample: MoveSample) -> np.ndarray:
        """(3,) world unit vector of the watched linear component: the frame's axis for a single axis; for a
        magnitude the direction of the measured vector within the selected axes (zero if that vector is zero)."""
        R = self.frame_rotation(sample)
        if not self.magnitude:
            return R[:, self._idx[0]].copy()
        c = self.components(sample)
        sel = np.zeros(3)
        sel[self._idx] = c[self._idx]
        n = math.sqrt(float(sel @ sel))
        return R @ (sel / n) if n > 0.0 else np.zeros(3)


__all__ = ["AXES", "BUILTIN_FRAMES", "QUANTITIES", "RELATIONS", "Condition", "parse_axes"]
