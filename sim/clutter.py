"""Clutter around the task: already-assembled parts standing out of the board near the target hole, and a pillar
beside the parking place (issue 21, item 3).

The layout is data (:class:`ClutterLayout`): each :class:`ClutterPart` is a box or a capsule with its size and its
place, the board's parts in the board frame (the target hole's frame: origin at the hole's centre on the front
surface, x along the row of holes, y up, z out of the surface), the pillar in the world. :func:`nominal_layout` is
the board's drawing (what the robot side is told); :meth:`ClutterLayout.draw` moves every part off the drawing by a
seeded error (the real parts: within :data:`PART_SHIFT` [m] per axis and :data:`PART_TURN_DEG` about the surface
normal; the pillar within :data:`PILLAR_SHIFT` [m]), from ``numpy.random.default_rng([seed, 9])``.

Nominal layout (board frame, [m]; the gripper's box at the target spans x +-0.02, y +-0.025, its wrist tag plate
reaches out on the -x side, the board tag's white border starts 5 cm below the hole):

* ``block_top``: a box 24 x 12 mm, 25 mm tall, centred at (0, 0.049): above the target hole.
* ``block_right``: a box 8 x 8 mm, 20 mm tall, centred at (0.0365, 0.035): up and right, between the target and the
  right neighbour.
* ``clip``: a capsule of radius 4 mm standing 26 mm out of the surface (its axis along the board's normal), at
  (0.036, -0.036): down and right.
* ``pillar``: a vertical capsule of radius 0.06 m, 2.0 m tall, standing on the floor 0.40 m in front of the nominal
  board's surface and 0.60 m to its right (board x): beside the arm's way from the parked base to the board.

Every board part lies wholly within :data:`NEAR_HOLE` (6 cm) of the target hole's centre, at least 1 cm clear of the
gripper's footprint at the target and at least :data:`RIM_CLEARANCE` from every hole's centre
(:meth:`ClutterLayout.check`). :func:`add_clutter` puts the parts into the scene's spec: the board's on the board's
body (they ride with it, on a moving line too), the pillar on the world body; their geoms collide with the arm's
(:data:`wbc.sim.scene.ARM_CONTACT_BIT`) and the pillar also with the base's chassis; the plug's geoms meet them
through explicit pairs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from wbc.sim.contact_pairs import add_pair

from wbc.errors import ConfigError

#: the seeded errors of the real parts off the drawing: per axis in the board's plane [m], about the normal [deg]
PART_SHIFT = 0.0015
PART_TURN_DEG = 3.0
#: the pillar's error off its nominal place, per horizontal axis [m]
PILLAR_SHIFT = 0.005
#: every board part lies within this of the target hole's centre [m]
NEAR_HOLE = 0.06
#: and at least this far from every hole's centre: the hole's tile (12 mm) plus the plug head's radius (8 mm) [m]
RIM_CLEARANCE = 0.02
#: the gripper's footprint at the target hole in board (x, y): half extents [m]
GRIPPER_FOOTPRINT = (0.02, 0.025)
KINDS = ("box", "capsule")
#: the random stream of the clutter's draw ([seed, CLUTTER_STREAM])
CLUTTER_STREAM = 9


@dataclass(frozen=True)
class ClutterPart:
    """One part: ``kind`` "box" (``size`` = half extents (hx, hy, hz) [m] in its own axes) or "capsule"
    (``size`` = (radius, half length of the segment) [m], the segment along its own z). ``place`` = (x [m], y [m],
    yaw [deg]): for a board part the centre of its footprint in the board's plane and its turn about the board's
    normal (it stands on the surface: its own z is the board's z, its base on the surface); for the pillar its axis
    on the floor in world (x, y) (it stands on the floor, its own z vertical)."""

    name: str
    kind: str
    size: tuple[float, ...]
    place: tuple[float, float, float]

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(f"unknown clutter part kind {self.kind!r}; valid: {', '.join(KINDS)}")
        want = 3 if self.kind == "box" else 2
        size = tuple(float(s) for s in self.size)
        if len(size) != want or not all(math.isfinite(s) and s > 0.0 for s in size):
            raise ConfigError(f"a {self.kind} part needs {want} positive finite sizes [m]; got {self.size!r}")
        place = tuple(float(v) for v in self.place)
        if len(place) != 3 or not all(math.isfinite(v) for v in place):
            raise ConfigError(f"a part's place must be (x [m], y [m], yaw [deg]); got {self.place!r}")
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "place", place)

    @property
    def height(self) -> float:
        """How far the part stands out of the surface (or up from the floor) [m]."""
        return 2.0 * self.size[2] if self.kind == "box" else 2.0 * (self.size[0] + self.size[1])

    @property
    def T(self) -> np.ndarray:
        """(4, 4) the part's frame (its centre, its own axes) in the frame it is placed in: the board's for a
        board part, a vertical frame on the floor for the pillar (z up)."""
        x, y, yaw = self.place
        c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
        T = np.eye(4)
        T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
        T[:3, 3] = (x, y, self.height / 2.0)
        return T

    def footprint(self) -> np.ndarray:
        """(k, 2) the corners of the part's footprint in its plane [m] (a capsule's: the square around its
        circle)."""
        x, y, yaw = self.place
        hx, hy = (self.size[0], self.size[1]) if self.kind == "box" else (self.size[0], self.size[0])
        c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        return local @ np.array([[c, s], [-s, c]]) + (x, y)

    def to_dict(self) -> dict:
        return {"name": self.name, "kind": self.kind, "size_m": list(self.size),
                "place": {"x_m": self.place[0], "y_m": self.place[1], "yaw_deg": self.place[2]}}


def _rect_gap(corners: np.ndarray, half: tuple[float, float]) -> float:
    """Distance [m] from the axis-aligned rectangle |x| <= half[0], |y| <= half[1] to the convex polygon
    ``corners`` (k, 2), or 0 when they overlap (separating axes over both shapes' edge normals)."""
    rect = np.array([[half[0], half[1]], [-half[0], half[1]], [-half[0], -half[1]], [half[0], -half[1]]])
    best = 0.0
    for poly in (rect, corners):
        for k in range(len(poly)):
            e = poly[(k + 1) % len(poly)] - poly[k]
            n = np.array([e[1], -e[0]]) / math.hypot(*e)
            a, b = rect @ n, corners @ n
            best = max(best, b.min() - a.max(), a.min() - b.max())
    return best


@dataclass(frozen=True)
class ClutterLayout:
    """The board's parts (``parts``, board frame) and the ``pillar`` (world), with ``seed`` the draw they came from
    (None: the drawing itself)."""

    parts: tuple[ClutterPart, ...]
    pillar: ClutterPart
    seed: int | None = None

    def __post_init__(self) -> None:
        parts = tuple(self.parts)
        if not all(isinstance(p, ClutterPart) for p in (*parts, self.pillar)):
            raise ConfigError("a clutter layout's parts and pillar must be wbc.sim.clutter.ClutterPart values")
        names = [p.name for p in (*parts, self.pillar)]
        if len(set(names)) != len(names) or not all(names):
            raise ConfigError(f"clutter part names must be non-empty and differ; got {names}")
        object.__setattr__(self, "parts", parts)

    @classmethod
    def draw(cls, seed: int) -> ClutterLayout:
        """The real parts of a trial: the drawing (:func:`nominal_layout`) with every part moved off it uniformly,
        within :data:`PART_SHIFT` per axis and :data:`PART_TURN_DEG` (the pillar within :data:`PILLAR_SHIFT`), from
        ``numpy.random.default_rng([seed, 9])``."""
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ConfigError(f"seed must be a non-negative integer; got {seed!r}")
        rng = np.random.default_rng([int(seed), CLUTTER_STREAM])
        nominal = nominal_layout()
        parts = []
        for p in nominal.parts:
            dx, dy = rng.uniform(-PART_SHIFT, PART_SHIFT, 2)
            dyaw = rng.uniform(-PART_TURN_DEG, PART_TURN_DEG)
            parts.append(replace(p, place=(p.place[0] + dx, p.place[1] + dy, p.place[2] + dyaw)))
        q = nominal.pillar
        dx, dy = rng.uniform(-PILLAR_SHIFT, PILLAR_SHIFT, 2)
        pillar = replace(q, place=(q.place[0] + dx, q.place[1] + dy, q.place[2]))
        return cls(tuple(parts), pillar, int(seed))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in (*self.parts, self.pillar))

    def check(self, hole_spacing: float = 0.05) -> None:
        """Raise :class:`wbc.ConfigError` unless every board part lies within :data:`NEAR_HOLE` of the target hole,
        at least 1 cm clear of the gripper's footprint there and :data:`RIM_CLEARANCE` from every hole's centre."""
        for p in self.parts:
            corners = p.footprint()
            far = float(np.max(np.hypot(corners[:, 0], corners[:, 1])))
            if far > NEAR_HOLE + 1e-9:
                raise ConfigError(f"clutter part {p.name!r} reaches {far:.4f} m from the target hole; at most "
                                  f"{NEAR_HOLE} m")
            gap = _rect_gap(corners, GRIPPER_FOOTPRINT)
            if gap < 0.01:
                raise ConfigError(f"clutter part {p.name!r} is {gap:.4f} m from the gripper's footprint at the "
                                  "target; at least 0.01 m")
            for x in (-hole_spacing, 0.0, hole_spacing):
                near = _rect_gap(corners - (x, 0.0), (1e-9, 1e-9))
                if near < RIM_CLEARANCE:
                    raise ConfigError(f"clutter part {p.name!r} is {near:.4f} m from the hole at x = {x} m; at "
                                      f"least {RIM_CLEARANCE} m")

    def to_dict(self) -> dict:
        return {"seed": self.seed, "parts": [p.to_dict() for p in self.parts], "pillar": self.pillar.to_dict()}


def pillar_place(T_world_board: np.ndarray, right: float = 0.60, out: float = 0.40) -> tuple[float, float, float]:
    """World (x, y, 0) of a point ``right`` [m] along the board's x and ``out`` [m] along its normal (levelled)
    from the board frame's origin."""
    T = np.asarray(T_world_board, dtype=float)
    x_b = T[:3, 0] * np.array([1.0, 1.0, 0.0])
    n = T[:3, 2] * np.array([1.0, 1.0, 0.0])
    p = T[:3, 3] + right * x_b / np.linalg.norm(x_b) + out * n / np.linalg.norm(n)
    return float(p[0]), float(p[1]), 0.0


#: the pillar's nominal place, world (x [m], y [m], 0): :func:`pillar_place` of the nominal board pose
#: (:func:`wbc.sim.scene.default_board_pose`: the target hole at (1.05, 0, 1.0) m, the surface facing -x)
NOMINAL_PILLAR_PLACE = (0.65, -0.60, 0.0)


def nominal_layout() -> ClutterLayout:
    """The board's drawing of the clutter and the pillar's nominal place (module docstring)."""
    parts = (ClutterPart("block_top", "box", (0.012, 0.006, 0.0125), (0.0, 0.049, 0.0)),
             ClutterPart("block_right", "box", (0.004, 0.004, 0.010), (0.0365, 0.035, 0.0)),
             ClutterPart("clip", "capsule", (0.004, 0.009), (0.036, -0.036, 0.0)))
    pillar = ClutterPart("pillar", "capsule", (0.06, 0.94), NOMINAL_PILLAR_PLACE)
    return ClutterLayout(parts, pillar)


def add_clutter(spec, board, layout: ClutterLayout, contact, arm_bit: int, plug_geoms) -> tuple[str, ...]:
    """Add ``layout``'s geoms to the MjSpec ``spec``: the board's parts to its body ``board``, the pillar to the
    world body; each collides with the arm's geoms (``arm_bit`` in its conaffinity; the pillar also with contype-1
    geoms such as the base's chassis), and each of ``plug_geoms`` is paired with each part with ``contact``
    (:class:`wbc.sim.scene.ContactParams`). Returns the geoms' names ("clutter_<name>")."""
    import mujoco
    from wbc.sim.frames import mj_quat_from_matrix

    names = []
    for part, body, aff, rgba in ([(p, board, arm_bit, [0.85, 0.6, 0.2, 1.0]) for p in layout.parts]
                                  + [(layout.pillar, spec.worldbody, arm_bit | 1, [0.5, 0.5, 0.55, 1.0])]):
        g = body.add_geom()
        g.name = f"clutter_{part.name}"
        g.type = mujoco.mjtGeom.mjGEOM_BOX if part.kind == "box" else mujoco.mjtGeom.mjGEOM_CAPSULE
        size = list(part.size) if part.kind == "box" else [part.size[0], part.size[1], 0.0]
        g.size = size
        T = part.T
        g.pos = list(T[:3, 3])
        g.quat = list(mj_quat_from_matrix(T[:3, :3]))
        g.contype, g.conaffinity = 0, aff
        g.rgba = rgba
        g.friction = [contact.friction, 0.005, 0.0001]
        names.append(g.name)
    for pg in plug_geoms:
        for name in names:
            add_pair(spec, pg, name, contact)
    return tuple(names)


__all__ = ["NEAR_HOLE", "NOMINAL_PILLAR_PLACE", "PART_SHIFT", "PART_TURN_DEG", "PILLAR_SHIFT", "ClutterLayout",
           "ClutterPart", "add_clutter", "nominal_layout", "pillar_place"]
