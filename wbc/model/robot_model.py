"""The controller's robot model: Pinocchio kinematics of a serial arm on an optional planar base.

``q`` holds the controlled joints in the description's order (base x, y, yaw first when there is a base, then the arm).
``v`` holds the control inputs: the base's inputs first ((v, omega) for a differential drive, (vx, vy, wz) in the
base frame for a holonomic one), then the arm joint rates in the same order as in q. Joints of the description that
are neither base nor arm joints (a pan-tilt unit, say) are locked at zero in the controller's model.

Twists and Jacobians are [linear; angular] of the end-effector frame's origin in world-aligned axes (Pinocchio's
LOCAL_WORLD_ALIGNED), so ``J(q) v`` is the end-effector twist in the world frame.

Reading and checking the description (URDF, MJCF and its agreement with MuJoCo, composite joints, the base's
joints, velocity limits) is wbc.model.description's and wbc.model.mjcf_check's; this module holds the kinematics.
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from wbc.errors import ModelError, TargetError, unknown_name
from wbc.geometry.linalg import all_finite
from wbc.model import collision_geometry, description
from wbc.model.base_model import BaseModel, base_model
from wbc.model.kinematics import Kinematics, KinematicsBuffers, RobotInfo, integrate_checked, kin_offsets, whole_body
from wbc.model.manipulability import manipulability_gradient, manipulability_gradient_chain, manipulability_of
from wbc.model.mjcf_check import read_mjcf, set_mjcf_reference
from wbc.model.obstacle import Obstacle

__all__ = ["Kinematics", "RobotModel", "set_mjcf_reference"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class RobotModel:
    """Kinematics of a serial arm with an optional planar base, over a Pinocchio model (see the module docstring)."""

    def __init__(self, full_model: pin.Model, ee_frame: str, base_joints: Sequence[str] | None = None,
                 base: str | None = None, arm_joints: Sequence[str] | None = None,
                 velocity_limits: dict[str, float] | None = None, source: str = "", *,
                 body_joints: Mapping[str, Sequence[str]] | None = None,
                 keyframes: Mapping[str, Mapping[str, float]] | None = None,
                 collision: collision_geometry.GeometrySource | None = None) -> None:
        """The controller's model over ``full_model`` (every joint of the description).

        ``ee_frame``: the controlled frame; where a link and a joint share the name, the link's. ``base_joints``: the
        planar base as (slide along world +x, slide along world +y, hinge about world +z), checked by their motion at
        the neutral configuration and with the yaw turned; ``base`` its control model. ``arm_joints``: the arm
        (default: the joints carrying ``ee_frame`` that are not base joints); every other joint is locked at zero.
        ``velocity_limits``: {joint: limit [rad/s or m/s]} overriding the description's; a used joint with neither
        gets DEFAULT_REVOLUTE_VELOCITY or DEFAULT_PRISMATIC_VELOCITY and one :class:`ModelWarning` names them all.
        ``body_joints``: {body: its joints} from the description, to name the joints Pinocchio merged into a
        composite joint in errors. ``keyframes``: the description's named configurations, {name: {joint: value}}; those
        that give every arm joint become the arm's named postures (:attr:`postures`). ``collision``: builds the
        description's collision geometry over ``full_model`` (wbc.model.collision_geometry; read on first use of
        :attr:`collision`). URDF ``continuous`` joints become one-angle revolute joints with limits +-inf; limits of
        magnitude >= 1e300 are held as +-inf. Raises :class:`ModelError` for what cannot be used.
        """
        self.source = source
        self.base: BaseModel | None = base_model(base)
        full_model = description.angle_joints(full_model)
        chosen = description.select_joints(full_model, ee_frame, base_joints, self.base is not None, arm_joints,
                                           body_joints)
        model, base_joints = chosen.model, chosen.base_joints
        self.model = model
        self.data = model.createData()
        self.ee_frame = ee_frame
        self.ee_frame_id = description.frame_index(model, ee_frame)
        self._frame_ids: dict[str, int] = {ee_frame: self.ee_frame_id}
        self.joint_names: tuple[str, ...] = tuple(model.names[1:])
        self.nq = model.nq
        self.base_joints = base_joints
        self.base_idx = np.array([model.idx_qs[model.getJointId(n)] for n in base_joints], dtype=int)
        self.arm_joints = tuple(n for n in self.joint_names if n not in base_joints)
        self.arm_idx = np.array([model.idx_qs[model.getJointId(n)] for n in self.arm_joints], dtype=int)
        self.n_base = self.base.n_inputs if self.base else 0
        self.nv = self.n_base + len(self.arm_idx)
        self.input_names: tuple[str, ...] = (self.base.input_names if self.base else ()) + self.arm_joints
        #: the arm's named postures from the description (MJCF keyframes): {name: (n_arm,) joint positions}
        self.postures: dict[str, np.ndarray] = {
            name: np.array([values[j] for j in self.arm_joints], dtype=float)
            for name, values in (keyframes or {}).items() if all(j in values for j in self.arm_joints)}
        self._yaw_i = int(self.base_idx[2]) if self.base else -1
        # limits: base positions are unbounded; |limit| >= 1e300 means none; velocity limits per input
        self.q_min = description.held_limits(model.lowerPositionLimit)
        self.q_max = description.held_limits(model.upperPositionLimit)
        self.q_min[self.base_idx] = -np.inf
        self.q_max[self.base_idx] = np.inf
        self._revolute = np.array([description.joint_kind(model.joints[model.getJointId(n)]) != "prismatic"
                                   for n in self.joint_names], dtype=bool)
        self.tau_max = description.held_limits(model.effortLimit)[self.arm_idx]
        used = set(self.arm_joints)
        if self.base is not None:
            x, y, yaw = base_joints
            used |= {x, yaw} if self.base.kind == "differential" else {x, y, yaw}
        vlim = description.velocity_limits(model, self.joint_names, self._revolute, used, chosen.valid,
                                           velocity_limits, self.source)
        if self.base is not None:
            x, y, yaw = base_joints
            base_lim = {"differential": (vlim[x], vlim[yaw]), "holonomic": (vlim[x], vlim[y], vlim[yaw])}
            v_max = list(base_lim[self.base.kind])
        else:
            v_max = []
        v_max += [vlim[n] for n in self.arm_joints]
        self.v_max = np.array(v_max, dtype=float)
        # preallocated work arrays for the hot path: Jq, B, J, T and dB/dyaw are views of one kinematics buffer
        # (wbc.model.kinematics.kin_views), so that a compiled kernel takes them as one argument
        nq, nv = self.nq, self.nv
        self._kbuf = np.zeros(kin_offsets(nq, nv)[-1])
        o_Jq, o_B, o_J, o_T, o_dB, end = kin_offsets(nq, nv)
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
        self._rinfo = np.zeros(len(RobotInfo), dtype=np.int64)
        if self.base is not None:
            self._rinfo[[RobotInfo.IX, RobotInfo.IY, RobotInfo.IYAW]] = self.base_idx
        self._rinfo[RobotInfo.NBASE] = self.n_base
        self._rinfo[RobotInfo.NV] = nv
        self._rinfo[RobotInfo.YAW] = self._yaw_i if self.base is not None else 0
        # live views of the end-effector's placement in Pinocchio's data (updated by every Jacobian computation)
        ee_placement = self.data.oMf[self.ee_frame_id]
        self._ee_R, self._ee_t = ee_placement.rotation, ee_placement.translation
        self._grad = np.zeros(self.nq)
        self._arm_grad = np.zeros(len(self.arm_idx))
        ai = self.arm_idx
        contiguous = len(ai) > 0 and np.array_equal(ai, np.arange(ai[0], ai[0] + len(ai)))
        self._arm_slice = slice(int(ai[0]), int(ai[0]) + len(ai)) if contiguous else None
        self._buffers = KinematicsBuffers(self._kbuf, self._rinfo, self._ee_R, self._ee_t, self._kin)
        self._full_model, self._collision_source = full_model, collision
        self._collision: collision_geometry.CollisionGeometry | None = None
        self._distances: dict[tuple[tuple[Obstacle, ...], bool], collision_geometry.PairDistances] = {}

    # ---------------------------------------------------------------- layout
    @property
    def arm_slice(self) -> slice | None:
        """The arm joints' rows in q as a slice when they are contiguous there (they are in every description the
        package ships), else None."""
        return self._arm_slice

    @property
    def yaw_index(self) -> int:
        """Index of the base's yaw in q; -1 for a fixed base."""
        return self._yaw_i

    @property
    def revolute(self) -> np.ndarray:
        """(nq,) whether each joint of q turns [rad] (else it slides [m])."""
        return self._revolute

    @property
    def buffers(self) -> KinematicsBuffers:
        """The model's hot-path buffers (:class:`wbc.model.kinematics.KinematicsBuffers`): the kinematics buffer that
        :meth:`kinematics` rewrites on every call, the integer description, the live end-effector placement and the
        :class:`Kinematics` over them. Buffers reused per tick: copy what you keep."""
        return self._buffers

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_urdf(cls, path: str | pathlib.Path, ee_frame: str, base_joints: Sequence[str] | None = None,
                  base: str | None = None, arm_joints: Sequence[str] | None = None,
                  velocity_limits: dict[str, float] | None = None) -> RobotModel:
        """Model from a URDF file; joint limits (position, velocity, effort) come from its <limit> tags."""
        path = str(path)
        return cls(description.read_urdf(path), ee_frame, base_joints, base, arm_joints, velocity_limits,
                   source=path, collision=collision_geometry.urdf_geometry(path))

    @classmethod
    def from_mjcf(cls, path: str | pathlib.Path, ee_frame: str, base_joints: Sequence[str] | None = None,
                  base: str | None = None, arm_joints: Sequence[str] | None = None,
                  velocity_limits: dict[str, float] | None = None,
                 collision_groups: Sequence[int] | None = None) -> RobotModel:
        """Model from an MJCF file; velocity limits from its ``velocity_limit:<joint>`` custom numerics.

        Collision geometry (:attr:`collision`): the robot's geoms MuJoCo collides (``contype`` or ``conaffinity``
        nonzero), or with ``collision_groups`` (e.g. ``(1,)``) the geoms of those MuJoCo geom groups whatever
        their collision bits (a robot whose links the plant does not collide, such as the mobile WAM's arm).

        The Pinocchio model is corrected and checked against MuJoCo's reading of the same file
        (:func:`wbc.model.mjcf_check.read_mjcf`): jointless bodies under ``<worldbody>`` get back the placement
        Pinocchio 3.8 drops, then a :class:`ModelError` refuses a model that lacks joints MuJoCo has or whose bodies
        and sites are more than 1e-6 m or 1e-6 rad from MuJoCo's at the neutral and three seeded configurations.
        """
        path = str(path)
        model, body_joints, keyframes, geoms = read_mjcf(path)
        return cls(model, ee_frame, base_joints, base, arm_joints, velocity_limits, source=path,
                   body_joints=body_joints, keyframes=keyframes,
                   collision=collision_geometry.mjcf_geometry(geoms, path, collision_groups))

    def posture(self, name: str) -> np.ndarray:
        """The arm's named posture ``name`` from the description's keyframes, (n_arm,) joint positions [rad or m] in
        :attr:`arm_joints` order (a copy), or :class:`ModelError` naming the postures the description has."""
        if name not in self.postures:
            raise ModelError(f"the description has no arm posture {name!r}; it names "
                             f"{', '.join(sorted(self.postures)) or 'none (no MJCF keyframe gives every arm joint)'}")
        return self.postures[name].copy()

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
        if finite and not all_finite(q):
            raise TargetError(f"q is not finite: {q}")
        return q

    def frame_id(self, frame: str) -> int:
        """Index of the model's frame ``frame`` (the link's where a link and a joint share the name), or
        :class:`ModelError` naming the valid frames."""
        fid = self._frame_ids.get(frame)
        if fid is None:
            fid = description.frame_index(self.model, frame)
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
        whole_body(Jq, self._ee_R, self._ee_t, q, self._rinfo, self._kbuf)
        kin = self._kin
        kin.q = q
        return kin

    def ee_jacobian_pin(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's (6, nq) end-effector Jacobian at a checked q (world-aligned axes), which also updates the live
        placement views of :attr:`buffers`; a compiled build given those buffers (wbc.control.fast_kernel) does the
        rest of :meth:`kinematics` itself (:func:`wbc.model.kinematics.whole_body`). The hot path's form."""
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
        problem = integrate_checked(q, v, dt, self._rinfo, self.arm_idx, out)
        if problem:
            raise TargetError(f"q is not finite: {q}" if problem == 1 else f"v is not finite: {v}")
        return out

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
                M = manipulability_gradient_chain(np.ascontiguousarray(kin.Jq[:, self.arm_idx]),
                                                          self._arm_grad)
                g[:] = 0.0
                g[self.arm_idx] = self._arm_grad
                return M, g
            M = manipulability_gradient_chain(kin.Jq[:, a], self._arm_grad)
            g[a] = self._arm_grad
            return M, g
        # the kinematics pass wrote dB/dyaw beside B; a kinematics of another origin gets it computed here
        dB = self._dB_yaw if kin is self._kin or self.base is None else self.manipulability_dB(kin.q)
        M = manipulability_gradient(kin.Jq, kin.B, self._yaw_i, dB, g)
        return M, g

    def manipulability_dB(self, q: np.ndarray) -> np.ndarray:
        """dB/dyaw, (nq, nv), written into the model's buffer (zero for a fixed base)."""
        dB = self._dB_yaw
        if self.base is not None:
            dB[self.base_idx, : self.n_base] = self.base.dS_dyaw(q[self._yaw_i])
        return dB

    # ---------------------------------------------------------------- collision geometry
    @property
    def collision(self) -> collision_geometry.CollisionGeometry:
        """The description's collision shapes over this model and the self pairs checked, with the rule that picks
        them (:class:`wbc.model.collision_geometry.CollisionGeometry`); built on first use."""
        if self._collision is None:
            base = [self.model.getJointId(n) for n in self.base_joints]
            self._collision = collision_geometry.robot_geometry(self._full_model, self.model,
                                                                self._collision_source, base, self.source)
        return self._collision

    @property
    def collision_pairs(self) -> tuple[tuple[str, str], ...]:
        """The self pairs checked, (shape, shape), by wbc.model.collision_geometry's rule."""
        return self.collision.pairs

    def pair_distances(self, obstacles: Sequence[Obstacle] = (),
                       self_collision: bool = False, cached: bool = True) -> collision_geometry.PairDistances:
        """The distance machinery for the robot's shapes and ``obstacles`` (the self pairs too with
        ``self_collision``); the last eight sets asked for are kept (each holds its per-tick buffers). ``cached``
        False: a new one of the caller's own, not kept (for obstacles the caller moves)."""
        base = self.model.getJointId(self.base_joints[2]) if self.base is not None else 0
        if not cached:
            return collision_geometry.PairDistances(self.collision, tuple(obstacles), self_collision, base)
        return collision_geometry.cached_distances(self._distances, self.collision, obstacles, self_collision, base)

    def min_distance(self, q: np.ndarray, obstacles: Sequence[Obstacle] = (), self_collision: bool = False
                     ) -> float:
        """The least signed distance [m] between the robot's shapes and ``obstacles`` at q (and over the self pairs
        with ``self_collision``; every pair queried): negative when they overlap, +inf without pairs."""
        return self.pair_distances(obstacles, self_collision).min_distance(self.check_q(q))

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
