"""The conditions of a constrained move (SPEC 7): what to watch, how to compare it, and what to do about it.

A :class:`MoveConstraint` names

* a **quantity**: ``"position"`` [m; rad], ``"velocity"`` [m/s; rad/s] or ``"force"`` [N; Nm] of the end-effector;
* its **axes**: one of x, y, z, roll, pitch, yaw (the signed component), or several of the same kind (all linear or
  all angular), which name their Euclidean norm: ``"xy"``, ``("x", "y")`` and ``"x y"`` all mean |.|_xy, ``"xyz"``
  the full magnitude. To bound components separately, give one constraint per axis;
* a **frame** whose axes (and, for positions, origin) the components are expressed in: ``"ee"``, ``"world"`` or any
  named frame of the robot model (checked by :meth:`MoveConstraint.validate_frame`, which the move runner calls);
* a **relation** to a **bound**: ``"<"`` (value < bound), ``">"`` (value > bound) or ``"="`` (|value - bound| <=
  tolerance). The relation states the envelope the move must stay in: :meth:`MoveConstraint.satisfied` is True
  inside it. SPEC 8 writes stop conditions ("move forward until F_z <= -12 N"); :meth:`MoveConstraint.until` builds
  the hard limit from such a condition (it is the envelope's complement);
* a **mode**: ``"hard"`` (a monitor: the move halts within the control tick in which the value leaves the envelope
  and the result names the constraint, its value and the time: a failure signal), ``"regulator"`` (the commanded
  motion is corrected by the proportional force law while the value is outside the envelope, and always for
  ``"="``; its ``gain`` [m/(N s)] travels with the constraint; see :mod:`wbc.moves.regulator`) or ``"row"``
  (compiled to a QP row that keeps the value inside the envelope: :meth:`MoveConstraint.row`).

What each quantity measures, from a :class:`MoveSample` (the runner builds one per control tick):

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

Validation happens at construction: an unknown quantity, axis, frame, relation or mode, a regulator without a gain,
a gain on a hard limit or a row, a bound that is not a finite number, a force row, a row over a magnitude or a
regulator on anything but a linear force raises :class:`wbc.ConstraintSpecError` naming the valid choices.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

import numpy as np

from wbc.errors import ConstraintSpecError
from wbc.model.robot_model import RobotModel
from wbc.moves.condition_row import MoveConstraintRow
from wbc.moves.sample import MoveSample

QUANTITIES = ("position", "velocity", "force")
LINEAR_AXES = ("x", "y", "z")
ANGULAR_AXES = ("roll", "pitch", "yaw")
AXES = LINEAR_AXES + ANGULAR_AXES
RELATIONS = ("<", ">", "=")
MODES = ("hard", "regulator", "row")
#: frames every robot has; any other name must be a frame of the robot model
BUILTIN_FRAMES = ("ee", "world")
_RELATION_ALIASES = {"<": "<", "<=": "<", ">": ">", ">=": ">", "=": "=", "==": "="}
_UNITS = {("position", True): "m", ("position", False): "rad", ("velocity", True): "m/s",
          ("velocity", False): "rad/s", ("force", True): "N", ("force", False): "Nm"}


def _parse_axes(axes) -> tuple[str, ...]:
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
    if isinstance(value, bool):
        raise ConstraintSpecError(f"{name} must be a finite number; got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConstraintSpecError(f"{name} must be a finite number; got {value!r}") from None
    if not math.isfinite(v):
        raise ConstraintSpecError(f"{name} must be a finite number; got {value!r}")
    return v


def _rpy(R: np.ndarray) -> np.ndarray:
    """Z-Y-X Euler angles (roll, pitch, yaw) of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return np.array([math.atan2(R[2, 1], R[2, 2]), math.asin(max(-1.0, min(1.0, -R[2, 0]))),
                     math.atan2(R[1, 0], R[0, 0])])


def _rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis times angle [rad]) of R."""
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


class MoveConstraint:
    """One constraint of a constrained move (see the module docstring for the meaning of every field).

    Parameters: ``quantity``, ``axes``, ``relation``, ``bound`` [SI units of the quantity and axes], ``mode``
    ("hard" by default), ``gain`` (regulators only: the force law's rate gain [m/(N s)]), ``tolerance`` (required
    for "=", [same units as the bound]), ``frame`` ("ee" by default), ``name`` (a label for results; default: a
    description such as ``"force z > -12 N (ee)"``), ``row_gain`` (rows on positions only: the rate [1/s] at which the
    allowed speed towards the bound shrinks, as in :class:`wbc.constraints.CartesianBound`), ``max_speed``
    (regulators only, optional: a cap [m/s] on the correction's speed), ``robot`` (optional: validate the frame now).
    """

    def __init__(self, quantity: str, axes, relation: str, bound: float, mode: str = "hard", *,
                 gain: float | None = None, tolerance: float | None = None, frame: str = "ee",
                 name: str | None = None, row_gain: float | None = None, max_speed: float | None = None,
                 robot: RobotModel | None = None) -> None:
        if quantity not in QUANTITIES:
            raise ConstraintSpecError(f"unknown quantity {quantity!r}; valid quantities: {', '.join(QUANTITIES)}")
        self.quantity = quantity
        self.axes = _parse_axes(axes)
        if not isinstance(relation, str) or relation not in _RELATION_ALIASES:
            raise ConstraintSpecError(f"unknown relation {relation!r}; valid relations: '<', '>', '=' "
                                      "(also accepted: '<=', '>=', '==')")
        self.relation = _RELATION_ALIASES[relation]
        self.bound = _finite("bound", bound)
        if mode not in MODES:
            raise ConstraintSpecError(f"unknown mode {mode!r}; valid modes: {', '.join(MODES)} (a regulator needs "
                                      "a gain)")
        self.mode = mode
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
        # mode-specific parameters
        self.gain: float | None = None
        self.row_gain: float | None = None
        self.max_speed: float | None = None
        linear = self.linear
        if mode == "regulator":
            if gain is None:
                raise ConstraintSpecError("a regulator needs a gain [m/(N s)] (the proportional force law's rate "
                                          "gain, e.g. 0.0015 for SPEC 8's contact hold)")
            self.gain = _finite("gain", gain)
            if self.gain <= 0.0:
                raise ConstraintSpecError(f"a regulator's gain must be positive [m/(N s)]; got {gain}")
            if quantity != "force" or not linear:
                raise ConstraintSpecError("a regulator adjusts the motion with the proportional force law: it needs "
                                          "quantity 'force' on linear axes (x, y, z or a magnitude such as 'xy'); "
                                          "keep positions and velocities with mode 'row', or stop on them with "
                                          "mode 'hard'")
            if max_speed is not None:
                self.max_speed = _finite("max_speed", max_speed)
                if self.max_speed <= 0.0:
                    raise ConstraintSpecError(f"max_speed must be positive [m/s]; got {max_speed}")
        else:
            if gain is not None:
                raise ConstraintSpecError(f"a gain applies only to mode 'regulator'; a {mode!r} constraint takes "
                                          "none" + (" (a row's convergence rate is row_gain [1/s])" if mode == "row"
                                                    else " (a hard limit stops the move, it does not regulate)"))
            if max_speed is not None:
                raise ConstraintSpecError("max_speed applies only to mode 'regulator'")
        if mode == "row":
            if quantity == "force":
                raise ConstraintSpecError("a force cannot be a QP row (the controller's QP is over velocities and "
                                          "has no force model); use mode 'hard' to stop on it or 'regulator' to "
                                          "adjust the motion")
            if self.magnitude:
                raise ConstraintSpecError(f"a row needs a single axis (a magnitude such as {''.join(self.axes)!r} is "
                                          "not linear in the velocities); give one row per axis")
            if quantity == "position" and not linear:
                raise ConstraintSpecError("position rows take linear axes (x, y, z) only: an orientation bound is "
                                          "not linear in the velocities; bound the angular velocity instead, or use "
                                          "mode 'hard'")
            self.row_gain = 10.0 if row_gain is None else _finite("row_gain", row_gain)
            if self.row_gain <= 0.0:
                raise ConstraintSpecError(f"row_gain must be positive [1/s]; got {row_gain}")
            if quantity != "position" and row_gain is not None:
                raise ConstraintSpecError("row_gain applies only to position rows")
        elif row_gain is not None:
            raise ConstraintSpecError("row_gain applies only to mode 'row'")
        self.name = str(name) if name is not None else self.describe()
        self._row: MoveConstraintRow | None = None
        self._idx = np.array([AXES.index(a) % 3 for a in self.axes])
        self._ee_wrench_idx = (tuple(AXES.index(a) for a in self.axes)
                               if quantity == "force" and frame == "ee" else None)
        if robot is not None:
            self.validate_frame(robot)

    # ------------------------------------------------------------------ construction helpers
    @classmethod
    def until(cls, quantity: str, axes, relation: str, bound: float, **kwargs) -> MoveConstraint:
        """The hard limit that stops a move when ``value <relation> bound`` becomes true, as SPEC 8 writes them
        ("move forward until F_z <= -12 N" is ``until("force", "z", "<=", -12)``): the envelope is the complement
        (here F_z > -12 N). ``relation`` is one of "<", "<=", ">", ">=" (on continuous values "<" and "<=" do the
        same)."""
        flip = {"<": ">", "<=": ">", ">": "<", ">=": "<"}
        if relation not in flip:
            raise ConstraintSpecError(f"unknown stop relation {relation!r}; valid: '<', '<=', '>', '>='")
        kwargs.setdefault("name", f"{quantity} {''.join(_parse_axes(axes))} {relation} {bound:g} "
                                  f"({kwargs.get('frame', 'ee')})")
        return cls(quantity, axes, flip[relation], bound, mode="hard", **kwargs)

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

    def __repr__(self) -> str:
        extra = f", gain={self.gain:g}" if self.gain is not None else ""
        return f"MoveConstraint({self.describe()!r}, mode={self.mode!r}{extra})"

    def to_dict(self) -> dict:
        """JSON-ready description (results, logs)."""
        return {"name": self.name, "quantity": self.quantity, "axes": list(self.axes), "frame": self.frame,
                "relation": self.relation, "bound": self.bound, "tolerance": self.tolerance, "mode": self.mode,
                "gain": self.gain, "unit": self.unit}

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
            return _rotvec(R_rel) if self.magnitude else _rpy(R_rel)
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
        """The scalar this constraint watches: the signed component, or the norm for a magnitude."""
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

    def error(self, value: float) -> float:
        """The regulator's force error f_m - f_d [N]: value - bound for "=" (always), and for "<" / ">" only while
        the value is outside the envelope (zero while it is met)."""
        if self.relation == "=":
            return value - self.bound
        if self.relation == "<":
            return value - self.bound if value >= self.bound else 0.0
        return value - self.bound if value <= self.bound else 0.0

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

    # ------------------------------------------------------------------ QP row
    def row(self) -> MoveConstraintRow:
        """The QP row term of a ``"row"`` constraint (the same object on every call): put it in the controller's
        constraints; the move runner arms it for the duration of the move."""
        if self.mode != "row":
            raise ConstraintSpecError(f"{self.name} has mode {self.mode!r}; only mode 'row' compiles to a QP row")
        if self._row is None:
            self._row = MoveConstraintRow(self)
        return self._row
