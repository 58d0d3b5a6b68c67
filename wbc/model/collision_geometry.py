"""The robot's collision geometry (a Pinocchio GeometryModel over the controller's model) and the signed distances
between its bodies and the user's obstacles, computed by coal.

Where the geometry comes from:

* a URDF: its ``<collision>`` elements (:func:`urdf_geometry`, Pinocchio's reader);
* an MJCF: the geoms of the robot's bodies that MuJoCo collides (``contype`` or ``conaffinity`` nonzero), or those of
  chosen geom groups (:func:`mjcf_geometry`), read from MuJoCo's compiled model and hung on the Pinocchio body frames
  of the same names (the load check holds those frames to MuJoCo's poses).

The geometry is built over the description's full model, then reduced with the joints the controller locks, so a
locked body's shapes ride on the body that carries it.

Self pairs (:attr:`CollisionGeometry.pairs`): every pair of the robot's shapes, less those that cannot tell the
controller anything:

1. both shapes on one rigid body (the same joint of the controller's model, locked bodies included);
2. shapes on adjacent bodies (one body's joint the parent of the other's in the kinematic tree): they share a
   joint, and their shapes touch or nearly touch by construction;
3. both shapes on the planar base (its x, y and yaw joints, or the world for a fixed-base arm): these cannot move
   relative to each other;
4. pairs that overlap (signed distance <= 0) at the neutral configuration and at every one of
   ``ALWAYS_TOUCH_SAMPLES`` seeded configurations within the joint limits: they always touch, so no motion can
   separate them and a row for them would only hold the robot still.

Obstacle pairs (:class:`PairDistances`): each robot shape with each obstacle, less a shape rigid with the obstacle
(on the obstacle's own body, or both on the base for an obstacle attached to the base).

Signs and directions: coal's signed distance d [m] of a pair (shape 1, shape 2) is positive when apart and negative
when they overlap, with witness points p1 on shape 1 and p2 on shape 2 (world frame) and the unit normal n from
shape 1 to shape 2, p2 - p1 = d n. Its rate is d_dot = n . (v2 - v1), v_i the world velocity of the body point at
p_i (the normal's own turning adds nothing to first order), which :meth:`PairDistances.rate_rows` writes over qdot.
"""

from __future__ import annotations

import math
import pathlib
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from wbc.errors import ConfigError, ModelError
from wbc.model.obstacle import BASE, WORLD, Obstacle
from wbc.model.pair_kernels import broad_phase, changed_into, place_centres, witness_rows

#: seeded configurations (besides the neutral one) at which a self pair must overlap to count as always touching
ALWAYS_TOUCH_SAMPLES = 50

#: GJK and EPA tolerance of the distance queries (coal's default is 1e-6)
GJK_TOLERANCE = 1e-9

GeometrySource = Callable[[pin.Model], "pin.GeometryModel | None"]


# ---------------------------------------------------------------- reading the descriptions


def urdf_geometry(path: str) -> GeometrySource:
    """A source of the URDF's ``<collision>`` geometry over a model of it (meshes resolved relative to the file's
    folder and its parent, for ``package://`` paths); ModelError when Pinocchio cannot read it."""

    def build(model: pin.Model) -> pin.GeometryModel | None:
        if not any(el.tag == "collision" for el in ET.parse(path).getroot().iter()):
            return None
        here = pathlib.Path(path).resolve().parent
        try:
            return pin.buildGeomFromUrdf(model, path, pin.GeometryType.COLLISION,
                                         package_dirs=[str(here), str(here.parent)])
        except (RuntimeError, ValueError, OSError) as e:
            raise ModelError(f"cannot read the collision geometry of URDF {path!r}: {e}. Check the <collision> "
                             "elements' mesh paths, or use primitive shapes (box, sphere, cylinder)") from e

    return build


@dataclass(frozen=True)
class MjcfGeom:
    """One geom of an MJCF file as MuJoCo compiled it: ``kind`` MuJoCo's type name ("box", "sphere", ...),
    ``size`` its three size numbers [m] (half extents, radius and half length, ...), ``T_body_geom`` (4, 4) its pose
    in its body, ``contype``/``conaffinity``/``group`` its collision bits and group, ``vertices`` (n, 3) a mesh's
    vertices in the geom frame [m] (None for a primitive)."""

    name: str
    body: str
    kind: str
    size: tuple[float, float, float]
    T_body_geom: np.ndarray
    contype: int
    conaffinity: int
    group: int
    vertices: np.ndarray | None = None


def _mjcf_shape(g: MjcfGeom, source: str):
    a, b, c = g.size
    if g.kind == "sphere":
        return coal.Sphere(a)
    if g.kind == "box":
        return coal.Box(2.0 * a, 2.0 * b, 2.0 * c)
    if g.kind == "capsule":
        return coal.Capsule(a, 2.0 * b)
    if g.kind == "cylinder":
        return coal.Cylinder(a, 2.0 * b)
    if g.kind == "ellipsoid":
        return coal.Ellipsoid(a, b, c)
    if g.kind == "mesh" and g.vertices is not None and len(g.vertices) >= 4:
        pts = coal.StdVec_Vec3s()
        for v in np.asarray(g.vertices, dtype=float):
            pts.append(v)
        return coal.Convex.convexHull(pts, False, "")     # MuJoCo collides a mesh as its convex hull, too
    raise ModelError(f"geom {g.name!r} of body {g.body!r} in {source!r} is a {g.kind}, which the controller's "
                     "collision model cannot hold; give it contype=\"0\" conaffinity=\"0\" (or leave its group out "
                     "of collision_groups), or use a box, sphere, capsule, cylinder, ellipsoid or mesh")


def mjcf_geometry(geoms: Sequence[MjcfGeom], source: str,
                  groups: Sequence[int] | None = None) -> GeometrySource:
    """A source of an MJCF file's collision geometry over a model of it: the geoms MuJoCo collides (``contype`` or
    ``conaffinity`` nonzero) when ``groups`` is None, else the geoms whose ``group`` is in ``groups``; geoms of the
    world body (the environment) are left out. Each hangs on the Pinocchio BODY frame of its body's name."""
    if groups is not None:
        try:
            groups = {int(x) for x in groups}
        except (TypeError, ValueError):
            raise ConfigError(f"collision_groups must be MuJoCo geom group numbers (0-5); got {groups!r}") from None
    chosen = [g for g in geoms if g.body and g.body != "world"
              and ((g.contype != 0 or g.conaffinity != 0) if groups is None else g.group in groups)]

    def build(model: pin.Model) -> pin.GeometryModel | None:
        if not chosen:
            return None
        gm = pin.GeometryModel()
        for g in chosen:
            fid = next((i for i, f in enumerate(model.frames) if f.name == g.body and f.type == pin.FrameType.BODY),
                       None)
            if fid is None:
                raise ModelError(f"body {g.body!r} of geom {g.name!r} in {source!r} has no frame in Pinocchio's "
                                 "model of the file")
            f = model.frames[fid]
            T = np.asarray(g.T_body_geom, dtype=float)
            placement = f.placement * pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())
            gm.addGeometryObject(pin.GeometryObject(g.name, f.parentJoint, fid, placement, _mjcf_shape(g, source)))
        return gm

    return build


def _reduce(full: pin.Model, geom_full: pin.GeometryModel, model: pin.Model) -> pin.GeometryModel:
    """The geometry of the full model carried over to the controller's reduced ``model`` (same joint names)."""
    lock = [full.getJointId(n) for n in list(full.names)[1:] if not model.existJointName(n)]
    if not lock:
        return geom_full
    reduced, geom = pin.buildReducedModel(full, geom_full, lock, pin.neutral(full))
    if list(reduced.names) != list(model.names):
        raise ModelError("the collision geometry could not be carried over to the controller's model: its joints "
                         f"{list(reduced.names)[1:]} differ from {list(model.names)[1:]}")
    return geom


# ---------------------------------------------------------------- the robot's geometry and its self pairs


def _bounding(shape) -> tuple[np.ndarray, float]:
    """(centre in the shape's frame, radius) of a sphere holding the shape [m]: the broad phase's bound."""
    if isinstance(shape, coal.Sphere):
        return np.zeros(3), float(shape.radius)
    if isinstance(shape, coal.Capsule):
        return np.zeros(3), float(shape.radius + shape.halfLength)
    if isinstance(shape, coal.Cylinder):
        return np.zeros(3), float(math.hypot(shape.radius, shape.halfLength))
    shape.computeLocalAABB()
    return np.array(shape.aabb_center, dtype=float), float(shape.aabb_radius)


def _sample_configurations(model: pin.Model, n: int, seed: int) -> list[np.ndarray]:
    """The neutral configuration and n seeded ones, uniform within the joint limits (a coordinate without finite
    limits drawn in [-pi, pi])."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array(model.lowerPositionLimit, dtype=float), np.array(model.upperPositionLimit, dtype=float)
    free = ~(np.isfinite(lo) & np.isfinite(hi) & (np.abs(lo) < 1e300) & (np.abs(hi) < 1e300))
    lo, hi = np.where(free, -math.pi, lo), np.where(free, math.pi, hi)
    q0 = np.clip(pin.neutral(model), lo, hi)
    return [q0] + [rng.uniform(lo, hi) for _ in range(n)]


class CollisionGeometry:
    """The robot's collision shapes over the controller's Pinocchio ``model`` and the self pairs it checks (rule in
    the module docstring). ``base_joints``: the joint indices of the planar base (empty for a fixed base).

    ``names`` the shapes' names; ``pairs`` the self pairs checked as (name, name); ``excluded`` {(name, name):
    reason} for every other pair. ``geom_model`` is the robot's GeometryModel (no collision pairs in it;
    :class:`PairDistances` builds its own).
    """

    def __init__(self, model: pin.Model, geom_model: pin.GeometryModel | None, base_joints: Sequence[int] = (),
                 source: str = "") -> None:
        self.model = model
        self.source = source
        self.geom_model = pin.GeometryModel() if geom_model is None else geom_model
        self.geom_model.removeAllCollisionPairs()
        objs = list(self.geom_model.geometryObjects)
        self.names: tuple[str, ...] = tuple(o.name for o in objs)
        self.joints = np.array([o.parentJoint for o in objs], dtype=int)
        #: the joints of the planar base (the world's, 0, for a fixed-base arm): shapes on them are rigid together
        self.base_group = frozenset(base_joints) if len(base_joints) else frozenset({0})
        self._pair_idx, self.excluded = self._self_pairs()
        self.pairs: tuple[tuple[str, str], ...] = tuple((self.names[i], self.names[j]) for i, j in self._pair_idx)

    @property
    def empty(self) -> bool:
        """Whether the robot has no collision shape at all."""
        return len(self.names) == 0

    def pair_indices(self) -> list[tuple[int, int]]:
        """The self pairs as indices into the shapes (a copy)."""
        return list(self._pair_idx)

    def _self_pairs(self) -> tuple[list[tuple[int, int]], dict[tuple[str, str], str]]:
        model, names, joints = self.model, self.names, self.joints
        kept, excluded = [], {}
        for i in range(len(names)):
            for j in range(i + 1, len(names)):
                a, b = int(joints[i]), int(joints[j])
                if a == b:
                    excluded[(names[i], names[j])] = "same body"
                elif model.parents[a] == b or model.parents[b] == a:
                    excluded[(names[i], names[j])] = "adjacent bodies"
                elif a in self.base_group and b in self.base_group:
                    excluded[(names[i], names[j])] = "both on the base"
                else:
                    kept.append((i, j))
        if not kept:
            return kept, excluded
        gm = self.geom_model.copy()
        for i, j in kept:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        gd = gm.createData()
        data = model.createData()
        touching = np.ones(len(kept), dtype=bool)
        for q in _sample_configurations(model, ALWAYS_TOUCH_SAMPLES, seed=0):
            pin.updateGeometryPlacements(model, data, gm, gd, q)
            for k in np.flatnonzero(touching):
                if pin.computeDistance(gm, gd, int(k)).min_distance > 0.0:
                    touching[k] = False
            if not touching.any():
                break
        for k in np.flatnonzero(touching):
            i, j = kept[k]
            excluded[(names[i], names[j])] = "always touch"
        return [p for p, t in zip(kept, touching, strict=True) if not t], excluded


def robot_geometry(full_model: pin.Model, model: pin.Model, source_fn: GeometrySource | None,
                   base_joints: Sequence[int], source: str) -> CollisionGeometry:
    """The CollisionGeometry of the description over the controller's ``model`` (reduced from ``full_model``)."""
    geom_full = source_fn(full_model) if source_fn is not None else None
    geom = _reduce(full_model, geom_full, model) if geom_full is not None else None
    return CollisionGeometry(model, geom, base_joints, source)


# ---------------------------------------------------------------- distances to obstacles, per tick


def _attach(model: pin.Model, ob: Obstacle, base_joint: int) -> tuple[int, int, pin.SE3]:
    """(parent joint, parent frame, placement in the joint's frame) of an obstacle's shape."""
    T = ob.T
    X = pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())
    if ob.attached_to == WORLD:
        return 0, 0, X
    if ob.attached_to == BASE:
        if base_joint == 0:
            return 0, 0, X
        fid = next((i for i, f in enumerate(model.frames) if f.type == pin.FrameType.JOINT
                    and f.parentJoint == base_joint), 0)
        return base_joint, fid, X
    fids = [i for i, f in enumerate(model.frames) if f.name == ob.attached_to]
    if not fids:
        raise ConfigError(f"obstacle {ob.name or ob.kind!r} is attached to {ob.attached_to!r}, which is neither "
                          f"'world', 'base' nor a frame of the robot; frames: "
                          f"{', '.join(sorted({f.name for f in model.frames}))}")
    f = model.frames[fids[0]]
    return f.parentJoint, fids[0], f.placement * X


class PairDistances:
    """Signed distances of chosen pairs of shapes (the robot's self pairs and/or each robot shape with each
    obstacle) with a bounding-sphere broad phase, over its own Pinocchio data (the robot's is left alone).

    Per tick: :meth:`update` (kinematics, Jacobians and shape placements once), then :meth:`near` (the pairs within
    a distance, each narrow-phase query counted in ``queries``), then :meth:`rate_rows` (their distance rates over
    qdot). Arrays returned are the object's own buffers, rewritten by the next call: copy what you keep.
    """

    def __init__(self, geometry: CollisionGeometry, obstacles: Sequence[Obstacle] = (), self_collision: bool = True,
                 base_joint: int = 0) -> None:
        for ob in obstacles:
            if not isinstance(ob, Obstacle):
                raise ConfigError(f"obstacles must be wbc.Obstacle values (Obstacle.sphere, .box, .capsule); got "
                                  f"{type(ob).__name__}")
        model = geometry.model
        self.model = model
        self.data = model.createData()
        gm = geometry.geom_model.copy()
        n_robot = gm.ngeoms
        labels = [ob.label(k) for k, ob in enumerate(obstacles)]
        if len(set(labels)) != len(labels):
            raise ConfigError(f"obstacle names must differ; got {labels}")
        ob_joints = []
        #: per obstacle: its geometry object's index and the placement of the frame it is attached to in its joint
        self._ob_frames: list[tuple[int, pin.SE3]] = []
        for ob, label in zip(obstacles, labels, strict=True):
            j, fid, X = _attach(model, ob, base_joint)
            self._ob_frames.append((gm.ngeoms, X * pin.SE3(ob.T[:3, :3].copy(), ob.T[:3, 3].copy()).inverse()))
            gm.addGeometryObject(pin.GeometryObject(f"obstacle:{label}", j, fid, X, ob.shape()))
            ob_joints.append(j)
        pairs = geometry.pair_indices() if self_collision else []
        for k, j in enumerate(ob_joints):
            for i in range(n_robot):
                a = int(geometry.joints[i])
                if a == j or (obstacles[k].attached_to == BASE and a in geometry.base_group):
                    continue        # rigid with the obstacle: a constant distance
                pairs.append((i, n_robot + k))
        for i, j in pairs:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        self.geom_model = gm
        self.geom_data = gm.createData()
        for request in self.geom_data.distanceRequests:
            # coal's default GJK tolerance (1e-6) leaves the witness points of curved shapes (cylinders) off by
            # enough to bend a distance's rate by ~0.1 %; 1e-9 costs a few more iterations on such pairs only
            request.gjk_tolerance = GJK_TOLERANCE
            request.epa_tolerance = GJK_TOLERANCE
            request.gjk_max_iterations = 256
        names = [o.name for o in gm.geometryObjects]
        self.pair_names: tuple[str, ...] = tuple(f"{names[i]}|{names[j]}" for i, j in pairs)
        self.first = np.array([i for i, _ in pairs], dtype=int)
        self.second = np.array([j for _, j in pairs], dtype=int)
        self._joint = np.array([o.parentJoint for o in gm.geometryObjects], dtype=int)
        bounds = [_bounding(o.geometry) for o in gm.geometryObjects]
        self._radius = np.array([r for _, r in bounds])
        self._centre = np.zeros((gm.ngeoms, 3))
        n = len(pairs)
        # the broad phase: each shape's bounding centre in its joint's frame; the joints that carry a shape of some
        # pair are placed once per update (the world's never move: their shapes' centres are set at construction)
        objs = list(gm.geometryObjects)
        used = sorted({int(x) for x in self.first} | {int(x) for x in self.second})
        self._moving = np.array([k for k in used if self._joint[k] != 0], dtype=int)
        for k in used:
            if self._joint[k] == 0:
                self._centre[k] = objs[k].placement.act(bounds[k][0])
        # live views of the moving shapes' world placements in the geometry data (updateGeometryPlacements rewrites
        # them in place), so that one numpy call gathers them per tick; a bounding centre off the shape's origin
        # (a mesh's) is turned by the shape's rotation
        oMg = self.geom_data.oMg
        self._t_views = [oMg[int(k)].translation for k in self._moving]
        off = [i for i, k in enumerate(self._moving) if np.any(bounds[k][0] != 0.0)]
        self._off = np.array(off, dtype=int)
        self._R_views = [oMg[int(self._moving[i])].rotation for i in off]
        self._c_off = np.array([bounds[int(self._moving[i])][0] for i in off]).reshape(-1, 3)
        self._reach2 = np.zeros(n)                      # (within + r_1 + r_2)^2 of the last near() call
        self._within = None
        self._rsum = self._radius[self.first] + self._radius[self.second]
        # the distance rate's column masks per pair: the inputs moving shape 2's joint less those moving shape 1's
        support = np.zeros((model.njoints, model.nv))
        for j in range(1, model.njoints):
            for a in model.supports[j]:
                if a > 0:
                    jm = model.joints[a]
                    support[j, jm.idx_v:jm.idx_v + jm.nv] = 1.0
        self._mask = support[self._joint[self.second]] - support[self._joint[self.first]]
        self.queries = 0                        # narrow-phase (coal) distance queries so far
        self.index = np.zeros(n, dtype=int)     # the pairs near() found, their distances, witness points, normals
        self.d = np.zeros(n)
        self.normal = np.zeros((n, 3))
        self.p1, self.p2 = np.zeros((n, 3)), np.zeros((n, 3))
        self._rows = np.zeros((n, model.nv))
        self._J = self.data.J       # a live view of Pinocchio's joint Jacobian (computeJointJacobians rewrites it)
        self._pn = np.zeros((2 * n, 3))         # the narrow phase's [p1; normal] per pair, interleaved
        self._candidates = np.zeros(n, dtype=np.int64)
        self._m = 0
        self._near_within = None
        self._q = np.full(model.nq, np.nan)     # the configuration of the last update
        self._placed = False
        self.placements = 0     # how many times an obstacle was moved (place_obstacle)

    @property
    def n_pairs(self) -> int:
        return len(self.first)

    def place_obstacle(self, k: int, T: np.ndarray) -> None:
        """Move obstacle ``k`` (its index in the obstacles given) to ``T`` (4, 4), its new pose in the frame it is
        attached to (T_<frame>_obstacle; its shape and frame stay). Takes effect at the next :meth:`update`."""
        if not 0 <= k < len(self._ob_frames):
            raise ConfigError(f"obstacle index {k} is out of range: {len(self._ob_frames)} obstacles")
        g, F = self._ob_frames[k]
        T = np.asarray(T, dtype=float)
        placement = F * pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())
        obj = self.geom_model.geometryObjects[g]
        obj.placement = placement
        self._placed = False        # the next update places the shapes again, and near() queries again
        self._near_within = None
        self.placements += 1
        if self._joint[g] == 0:         # a world shape: its bounding centre is set here, not per update
            self._centre[g] = placement.act(_bounding(obj.geometry)[0])

    def update(self, q: np.ndarray) -> None:
        """Kinematics, joint Jacobians and every shape's world placement at q (once per tick; nothing is redone
        when q equals the last update's, so that several readers of one tick share one pass and one narrow phase)."""
        q = np.asarray(q, dtype=float)
        if q.shape != self._q.shape:
            raise ConfigError(f"q must have shape {self._q.shape}; got {q.shape}")
        if not changed_into(q, self._q) and self._placed:
            return
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.geom_model, self.geom_data)
        if len(self._moving):
            c = np.array(self._t_views)
            if len(self._off):
                c[self._off] += np.einsum("kij,kj->ki", np.array(self._R_views), self._c_off)
            place_centres(self._centre, self._moving, c)
        self._placed = True
        self._near_within = None

    def lower_bounds(self) -> np.ndarray:
        """(n_pairs,) a lower bound on each pair's distance [m] from the bounding spheres (the broad phase)."""
        c = self._centre
        return np.linalg.norm(c[self.first] - c[self.second], axis=1) - self._rsum

    def near(self, within: float = math.inf) -> int:
        """The pairs closer than ``within`` [m] at the last :meth:`update`: their count m; ``index[:m]``,
        ``d[:m]``, ``p1[:m]``, ``p2[:m]`` (p1 + d n), ``normal[:m]`` hold them. A pair whose bounding spheres are
        farther apart than ``within`` gets no narrow-phase query (the test is on squared centre distances, compiled
        over all pairs at once: :func:`wbc.model.pair_kernels.broad_phase`); asked again with the same ``within``
        before the next update, it returns the same pairs without querying again."""
        if within == self._near_within:
            return self._m
        if math.isfinite(within):
            if within != self._within:
                self._reach2 = np.square(np.maximum(within + self._rsum, 0.0))
                self._reach2[within + self._rsum < 0.0] = -1.0
                self._within = within
            nc = broad_phase(self._centre, self.first, self.second, self._reach2, self._candidates)
            candidates = self._candidates[:nc].tolist()
        else:
            candidates = range(self.n_pairs)
        gm, gd, compute = self.geom_model, self.geom_data, pin.computeDistance
        ks, ds, pn = [], [], []
        for k in candidates:
            r = compute(gm, gd, k)
            d = r.min_distance
            if d < within:
                ks.append(k)
                ds.append(d)
                pn.append(r.getNearestPoint1())
                pn.append(r.normal)
        self.queries += len(candidates)
        m = len(ks)
        if m:
            self.index[:m], self.d[:m] = ks, ds
            self._pn[: 2 * m] = pn
            witness_rows(m, self.index, self.d, self._pn, self._J, self._mask, self.p1, self.normal, self.p2,
                         self._rows)
        self._m = m
        self._near_within = within
        return m

    def rate_rows(self, m: int) -> np.ndarray:
        """(m, nq) rows g with d_dot = g . qdot for the first m pairs :meth:`near` found: g = n^T (J_2 - J_1), J_i
        the (3, nq) world Jacobian of the body point of shape i at its witness point (zero for the world).

        From the world-frame joint Jacobian (Pinocchio's ``data.J``: each input's column (v_o, w), v_o the velocity
        of the body point at the world origin), a point p moves at v_o + w x p, so n . v_p = n . v_o + (p x n) . w.
        The witness points lie on one line along n (p2 = p1 + d n), so p x n is the same for both, and the row is
        (n . v_o + (p x n) . w) over the inputs that move shape 2's joint less those that move shape 1's; all m rows
        at once, written by :meth:`near` (:func:`wbc.model.pair_kernels.witness_rows`)."""
        if not 0 <= m <= self._m:
            raise ConfigError(f"rate_rows({m}): the last near() found {self._m} pairs")
        return self._rows[:m]

    def min_distance(self, q: np.ndarray) -> float:
        """The least signed distance [m] over every pair at q (+inf without pairs)."""
        self.update(q)
        m = self.near()
        return float(np.min(self.d[:m])) if m else math.inf


def cached_distances(cache: dict, geometry: CollisionGeometry, obstacles: Sequence[Obstacle], self_collision: bool,
                     base_joint: int, keep: int = 8) -> PairDistances:
    """The PairDistances of ``obstacles`` (and the self pairs with ``self_collision``) from ``cache``, made and put
    there when missing; the cache keeps the ``keep`` sets last asked for."""
    key = (tuple(obstacles), bool(self_collision))
    found = cache.pop(key, None)
    if found is None:
        found = PairDistances(geometry, key[0], key[1], base_joint)
        if len(cache) >= keep:
            del cache[next(iter(cache))]
    cache[key] = found
    return found
