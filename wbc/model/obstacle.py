"""Obstacles the user places around the robot: spheres, boxes and capsules, fixed in the world or carried by a frame
of the robot (the mobile base, say), whose distances to the robot's collision geometry coal computes
(wbc.model.collision_geometry).

An obstacle is a value: its size, its pose relative to the frame it is attached to, and that frame's name. It is
checked once, when made: a size that is not positive and finite, or a pose that is not a finite rigid transform,
raises :class:`~wbc.errors.ConfigError` naming the argument and what it must be.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import coal
import numpy as np

from wbc.errors import ConfigError
from wbc.geometry.pose_error import pose_problem

#: the frame names an obstacle may be attached to besides any frame of the robot's model
WORLD, BASE = "world", "base"
_KINDS = ("sphere", "box", "capsule")


def _size(what: str, value) -> float:
    """A size [m] as a positive finite float, or ConfigError."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if isinstance(value, bool) or not (math.isfinite(v) and v > 0.0):
        raise ConfigError(f"{what} must be a positive finite length [m]; got {value!r}")
    return v


def _pose(what: str, value) -> tuple[tuple[float, ...], ...]:
    """A (4, 4) rigid transform as nested tuples (so that an Obstacle is hashable), or ConfigError."""
    try:
        T = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{what} must be a (4, 4) homogeneous transform; got {value!r}") from None
    if T.shape != (4, 4):
        raise ConfigError(f"{what} must be a (4, 4) homogeneous transform; got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise ConfigError(f"{what} must be finite; got\n{T}")
    if pose_problem(T):
        raise ConfigError(f"{what} must be a rigid transform (a rotation block with R^T R = I and det R = +1, last "
                          f"row 0 0 0 1); got\n{T}")
    return tuple(tuple(float(x) for x in row) for row in T)


def _frame(attached_to) -> str:
    if not isinstance(attached_to, str) or not attached_to:
        raise ConfigError(f"attached_to must be 'world', 'base' or the name of a frame of the robot; got "
                          f"{attached_to!r}")
    return attached_to


@dataclass(frozen=True)
class Obstacle:
    """A sphere, box or capsule, rigidly attached to the world or to a frame of the robot.

    Make one with :meth:`sphere`, :meth:`box` or :meth:`capsule`. ``pose`` is T_<frame>_obstacle, the obstacle's
    pose in the frame it is attached to (``attached_to``): "world" (the default: fixed in the world), "base" (the
    mobile base's frame, i.e. the frame the base's yaw joint moves, so the obstacle travels and turns with the
    base; on a fixed-base robot the base is the world) or the name of any frame of the robot's model (a tool the
    gripper holds, say). ``size`` is (radius,) for a sphere, the three half extents for a box and (radius, length)
    for a capsule, all [m]. ``name`` labels its QP rows and distances (default: its kind and its index in the list
    of obstacles it is given in, e.g. "sphere0").
    """

    kind: str
    size: tuple[float, ...]
    pose: tuple[tuple[float, ...], ...]
    attached_to: str = WORLD
    name: str = ""

    @classmethod
    def sphere(cls, radius: float, center, *, attached_to: str = WORLD, name: str = "") -> Obstacle:
        """A sphere of ``radius`` [m] centred at ``center`` (3,) [m] in the frame ``attached_to``."""
        r = _size("a sphere's radius", radius)
        try:
            c = np.array(center, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(f"a sphere's center must be 3 finite numbers [m]; got {center!r}") from None
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise ConfigError(f"a sphere's center must be 3 finite numbers [m]; got {center!r}")
        T = np.eye(4)
        T[:3, 3] = c
        return cls("sphere", (r,), _pose("a sphere's pose", T), _frame(attached_to), str(name))

    @classmethod
    def box(cls, half_extents, pose, *, attached_to: str = WORLD, name: str = "") -> Obstacle:
        """A box of half side lengths ``half_extents`` (3,) [m] along the axes of ``pose`` (4, 4), T_<frame>_box,
        centred at its origin."""
        try:
            h = list(half_extents)
        except TypeError:
            h = []
        if len(h) != 3:
            raise ConfigError(f"a box's half_extents must be 3 positive lengths [m]; got {half_extents!r}")
        size = tuple(_size(f"a box's half_extents[{i}]", x) for i, x in enumerate(h))
        return cls("box", size, _pose("a box's pose", pose), _frame(attached_to), str(name))

    @classmethod
    def capsule(cls, radius: float, length: float, pose, *, attached_to: str = WORLD, name: str = "") -> Obstacle:
        """A capsule: the points within ``radius`` [m] of a segment of full ``length`` [m] along the z axis of
        ``pose`` (4, 4), T_<frame>_capsule, centred at its origin (the whole capsule is length + 2 radius long)."""
        size = (_size("a capsule's radius", radius), _size("a capsule's length", length))
        return cls("capsule", size, _pose("a capsule's pose", pose), _frame(attached_to), str(name))

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise ConfigError(f"unknown obstacle kind {self.kind!r}; valid: {', '.join(_KINDS)} (make obstacles "
                              "with Obstacle.sphere, Obstacle.box or Obstacle.capsule)")
        want = {"sphere": 1, "box": 3, "capsule": 2}[self.kind]
        if len(self.size) != want:
            raise ConfigError(f"a {self.kind} takes {want} sizes [m]; got {self.size!r}")
        for i, s in enumerate(self.size):
            _size(f"the {self.kind}'s size[{i}]", s)
        _pose(f"the {self.kind}'s pose", self.pose)
        _frame(self.attached_to)

    @property
    def T(self) -> np.ndarray:
        """(4, 4) the obstacle's pose in the frame it is attached to, T_<frame>_obstacle (a new array)."""
        return np.array(self.pose, dtype=float)

    def shape(self) -> coal.ShapeBase:
        """A new coal shape of this obstacle, in its own frame (coal.Box takes full side lengths and
        coal.Capsule the full length of its segment)."""
        s = self.size
        if self.kind == "sphere":
            return coal.Sphere(s[0])
        if self.kind == "box":
            return coal.Box(2.0 * s[0], 2.0 * s[1], 2.0 * s[2])
        return coal.Capsule(s[0], s[1])

    def label(self, index: int) -> str:
        """The obstacle's name, or "<kind><index>" when it has none."""
        return self.name or f"{self.kind}{index}"
