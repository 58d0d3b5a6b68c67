"""The controller's robot model: Pinocchio kinematics of a serial arm on an optional planar base.

``q`` holds the controlled joints in the description's order (base x, y, yaw first when there is a base, then the arm).
``v`` holds the control inputs: the base's inputs first ((v, omega) for a differential drive, (vx, vy, wz) in the
base frame for a holonomic one), then the arm joint rates in the same order as in q. Joints of the description that
are neither base nor arm joints (a pan-tilt unit, say) are locked at zero in the controller's model.

Twists and Jacobians are [linear; angular] of the end-effector frame's origin in world-aligned axes (Pinocchio's
LOCAL_WORLD_ALIGNED), so ``J(q) v`` is the end-effector twist in the world frame.
"""

from __future__ import annotations

import math
import pathlib
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from . import kernels
from .base_model import BaseModel, base_model
from .errors import ModelError, TargetError, unknown_name
from .manipulability import manipulability_of

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_PRISMATIC = ("PX", "PY", "PZ", "PrismaticUnaligned")
_REVOLUTE = ("RX", "RY", "RZ", "RevoluteUnaligned")


@dataclass
class Kinematics:
    """Everything one control tick needs from one kinematics pass at q (arrays owned by the model: copy to keep)."""

    q: np.ndarray
    T: np.ndarray        # (4, 4) world pose of the end-effector frame, T_world_ee
    Jq: np.ndarray       # (6, nq) joint Jacobian
    J: np.ndarray        # (6, nv) whole-body Jacobian over the control inputs
    B: np.ndarray        # (nq, nv) map from inputs to joint rates, qdot = B v


def _joint_kind(jmodel) -> str:
    short = jmodel.shortname().replace("JointModel", "")
    if short in _PRISMATIC:
        return "prismatic"
    if short in _REVOLUTE:
        return "revolute"
    return short


def _mjcf_velocity_limits(path: str) -> dict[str, float]:
    """Velocity limits from <custom><numeric name="velocity_limit:<joint>" data="..."/> of an MJCF file."""
    limits = {}
    for el in ET.parse(path).getroot().iter("numeric"):
        name = el.get("name", "")
        if name.startswith("velocity_limit:"):
            limits[name.split(":", 1)[1]] = float(el.get("data", "nan").split()[0])
    return limits


class RobotModel:
    """Kinematics of a serial arm with an optional planar base, over a Pinocchio model (see the module docstring)."""

    def __init__(self, full_model: pin.Model, ee_frame: str, base_joints: Sequence[str] | None = None,
                 base: str | None = None, arm_joints: Sequence[str] | None = None,
                 velocity_limits: dict[str, float] | None = None, source: str = "") -> None:
        self.source = source
        self.base: BaseModel | None = base_model(base)
        joint_names = list(full_model.names)[1:]
        if not full_model.existFrame(ee_frame):
            raise unknown_name("frame", ee_frame, [f.name for f in full_model.frames])
        if (self.base is None) != (not base_joints):
            raise ModelError("base_joints and base go together: give both (e.g. base_joints=('base_x', 'base_y', "
                             "'base_yaw'), base='differential') or neither for a fixed-base arm")
        base_joints = tuple(base_joints or ())
        for name in base_joints:
            if name not in joint_names:
                raise unknown_name("joint", name, joint_names)
        if base_joints:
            if len(base_joints) != 3:
                raise ModelError(f"base_joints names the planar joints (x slide, y slide, yaw hinge): got "
                                 f"{len(base_joints)} names {base_joints}")
            kinds = [_joint_kind(full_model.joints[full_model.getJointId(n)]) for n in base_joints]
            if kinds != ["prismatic", "prismatic", "revolute"]:
                raise ModelError(f"base_joints {base_joints} are {kinds}; expected prismatic, prismatic, revolute")
        fid = full_model.getFrameId(ee_frame)
        chain = [full_model.names[j] for j in full_model.supports[full_model.frames[fid].parentJoint]][1:]
        if arm_joints is None:
            arm_joints = [n for n in chain if n not in base_joints]
        else:
            for name in arm_joints:
                if name not in joint_names:
                    raise unknown_name("joint", name, joint_names)
        keep = set(base_joints) | set(arm_joints)
        for name in keep:
            jm = full_model.joints[full_model.getJointId(name)]
            if jm.nq != 1 or jm.nv != 1:
                raise ModelError(f"joint {name!r} ({jm.shortname()}) has nq={jm.nq}; only one-degree-of-freedom "
                                 "revolute and prismatic joints are supported")
        for name in base_joints:
            if name not in chain:
                raise ModelError(f"base joint {name!r} does not carry frame {ee_frame!r}")
        lock = [full_model.getJointId(n) for n in joint_names if n not in keep]
        model = pin.buildReducedModel(full_model, lock, pin.neutral(full_model)) if lock else full_model
        self.model = model
        self.data = model.createData()
        self.ee_frame = ee_frame
        self.ee_frame_id = model.getFrameId(ee_frame)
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
        # limits: base positions are unbounded; velocity limits per input
        self.q_min = np.array(model.lowerPositionLimit, dtype=float)
        self.q_max = np.array(model.upperPositionLimit, dtype=float)
        self.q_min[self.base_idx] = -np.inf
        self.q_max[self.base_idx] = np.inf
        self.tau_max = np.array(model.effortLimit, dtype=float)[self.arm_idx]
        vlim = {n: float(model.velocityLimit[model.idx_vs[model.getJointId(n)]]) for n in self.joint_names}
        vlim.update(velocity_limits or {})
        if self.base is not None:
            x, y, yaw = base_joints
            base_lim = {"differential": (vlim[x], vlim[yaw]), "holonomic": (vlim[x], vlim[y], vlim[yaw])}
            v_max = list(base_lim[self.base.kind])
        else:
            v_max = []
        v_max += [vlim[n] for n in self.arm_joints]
        self.v_max = np.array(v_max, dtype=float)
        bad = [n for n, lim in zip(self.input_names, self.v_max, strict=True) if not lim > 0.0]
        if bad:
            raise ModelError(f"velocity limits must be positive (inf allowed) for inputs {bad}")
        # preallocated work arrays for the hot path
        self._Jq = np.zeros((6, self.nq))
        self._B = np.zeros((self.nq, self.nv))
        if self.base is not None:
            for j, i in enumerate(self.arm_idx):
                self._B[i, self.n_base + j] = 1.0
        else:
            self._B[self.arm_idx, np.arange(self.nv)] = 1.0
        self._J = np.zeros((6, self.nv))
        self._T = np.eye(4)
        self._kin = Kinematics(np.zeros(self.nq), self._T, self._Jq, self._J, self._B)
        self._base_rows = tuple(int(i) for i in self.base_idx)
        self._base_rows_arr = np.array(self.base_idx if self.base is not None else [0, 0, 0], dtype=np.int64)
        self._dB_yaw = np.zeros((self.nq, self.nv))
        self._grad = np.zeros(self.nq)
        self._arm_grad = np.zeros(len(self.arm_idx))
        ai = self.arm_idx
        contiguous = len(ai) > 0 and np.array_equal(ai, np.arange(ai[0], ai[0] + len(ai)))
        self._arm_slice = slice(int(ai[0]), int(ai[0]) + len(ai)) if contiguous else None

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
        """Model from an MJCF file; velocity limits from its ``velocity_limit:<joint>`` custom numerics."""
        path = str(path)
        if not pathlib.Path(path).is_file():
            raise ModelError(f"no MJCF file at {path!r}")
        try:
            model = pin.buildModelFromMJCF(path)
        except (RuntimeError, ValueError) as e:
            raise ModelError(f"cannot read MJCF {path!r}: {e}") from e
        limits = _mjcf_velocity_limits(path)
        limits.update(velocity_limits or {})
        return cls(model, ee_frame, base_joints, base, arm_joints, limits, source=path)

    @classmethod
    def mobile_wam(cls, base: str | None = "differential", ee_frame: str = "ee") -> RobotModel:
        """The mobile WAM of sim/assets/mobile_wam.xml (base=None locks the base joints: a fixed WAM)."""
        from wbc.sim.paths import MOBILE_WAM_XML
        if base is None:
            return cls.from_mjcf(MOBILE_WAM_XML, ee_frame, arm_joints=[f"wam_j{i}" for i in range(1, 8)])
        return cls.from_mjcf(MOBILE_WAM_XML, ee_frame, base_joints=("base_x", "base_y", "base_yaw"), base=base)

    # ---------------------------------------------------------------- checks
    def check_q(self, q: np.ndarray) -> np.ndarray:
        """q as a float array of shape (nq,), or :class:`TargetError` if malformed or not finite."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,):
            raise TargetError(f"q must have shape ({self.nq},) for joints {self.joint_names}; got {q.shape}")
        if not kernels.all_finite(q):
            raise TargetError(f"q is not finite: {q}")
        return q

    def frame_id(self, frame: str) -> int:
        if not self.model.existFrame(frame):
            raise unknown_name("frame", frame, [f.name for f in self.model.frames])
        return self.model.getFrameId(frame)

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
        kin = self._kin
        kernels.whole_body(Jq, q[self._yaw_i] if self.base is not None else 0.0, self._base_rows_arr, self.n_base,
                           self._B, self._Jq, self._J)
        self._T[:] = self.data.oMf[fid].homogeneous
        kin.q = q
        return kin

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

        Pure kinematics: joint limits are not clipped here (a plant or a controller enforces them).
        """
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        if v.shape != (self.nv,) or q.shape != (self.nq,):
            raise TargetError(f"q and v must have shapes ({self.nq},) and ({self.nv},) for joints {self.joint_names} "
                              f"and inputs {self.input_names}; got {q.shape} and {v.shape}")
        if not kernels.all_finite(v):
            raise TargetError(f"v is not finite: {v}")
        out = np.empty(self.nq)
        kernels.integrate(q, v, float(dt), self._base_rows_arr, self.n_base, self.arm_idx, out)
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
        """dM/dq, shape (nq,), of :meth:`manipulability` (analytic, see wbc.manipulability)."""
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
        dB = self.manipulability_dB(kin.q) if self.base is not None else self._dB_yaw
        M = kernels.manipulability_gradient(kin.Jq, kin.B, self._yaw_i, dB, g)
        return M, g

    def manipulability_dB(self, q: np.ndarray) -> np.ndarray:
        """dB/dyaw, (nq, nv), written into the model's buffer (zero for a fixed base)."""
        dB = self._dB_yaw
        if self.base is not None:
            yaw = q[self._yaw_i]
            ix, iy, _ = self._base_rows
            c, s = math.cos(yaw), math.sin(yaw)
            dB[ix, 0], dB[iy, 0] = -s, c
            if self.n_base == 3:
                dB[ix, 1], dB[iy, 1] = -c, -s
        return dB

    # ---------------------------------------------------------------- configurations
    def neutral(self) -> np.ndarray:
        """A configuration with every joint at zero, clipped into its limits."""
        return np.clip(np.zeros(self.nq), self.q_min, self.q_max)

    def random_configuration(self, rng: np.random.Generator, margin: float = 0.0,
                             base_range: float = 1.0) -> np.ndarray:
        """Uniform arm joints within limits shrunk by ``margin`` [rad] on each side; base x, y uniform in
        +-``base_range`` [m] and yaw in +-pi."""
        q = np.zeros(self.nq)
        lo, hi = self.q_min[self.arm_idx] + margin, self.q_max[self.arm_idx] - margin
        q[self.arm_idx] = rng.uniform(lo, hi)
        if self.base is not None:
            q[self.base_idx] = rng.uniform([-base_range, -base_range, -math.pi], [base_range, base_range, math.pi])
        return q

    def __repr__(self) -> str:
        kind = self.base.kind if self.base else "fixed"
        return f"RobotModel({kind} base, nq={self.nq}, nv={self.nv}, ee={self.ee_frame!r}, inputs={self.input_names})"
