"""The arm's nominal rigid-body dynamics (:class:`ArmDynamics`): what the robot believes about its own arm.

Built from the robot description (MJCF): the kinematic tree, joint armature and damping through Pinocchio's MJCF
reader, the links' masses, centres of mass and inertias from MuJoCo's compilation of the same file (its geoms'
masses: Pinocchio's reader takes only explicit ``<inertial>`` elements). Every joint but the arm's is locked at zero
(the base at the origin, the head forward), so the model's world axes are the robot base's axes; gravity is
(0, 0, -9.81) m/s^2 in them (a level floor).

The arm's equation of motion, with q, qd, qdd (n,) and the torques tau_m the motors apply, tau_ext = J^T F the
environment's:  M(q) qdd + C(q, qd) qd + g(q) = tau_m + tau_ext - tau_f(qd), with M including the rotors' armature,
C Pinocchio's Coriolis matrix (so that dM/dt = C + C^T) and tau_f the friction. :meth:`beta` gives
g(q) - C(q, qd)^T qd, the term of the generalized momentum p = M qd's rate dp/dt = tau_m + tau_ext - tau_f - beta.
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from wbc.errors import ModelError

__all__ = ["ArmDynamics"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class ArmDynamics:
    """Nominal arm dynamics over the reduced Pinocchio model ``model`` (module docstring): ``ee_frame`` the frame
    whose Jacobian maps wrenches. Build with :meth:`from_mjcf`. Attributes: ``n`` joints, ``armature`` (n,)
    [kg m^2] and ``viscous`` (n,) [Nm s/rad] of the description, ``joint_names``."""

    def __init__(self, model: pin.Model, ee_frame: str) -> None:
        self.model = model
        self.data = model.createData()
        if not model.existFrame(ee_frame):
            names = sorted({f.name for f in model.frames})
            raise ModelError(f"no frame {ee_frame!r} in the arm model; valid: {', '.join(names)}")
        self.ee_frame = ee_frame
        self._fid = model.getFrameId(ee_frame)
        self.n = model.nv
        self.joint_names = tuple(model.names[1:])
        self.armature = np.array(model.armature, dtype=float)
        self.viscous = np.array(model.damping, dtype=float)
        self._q = pin.neutral(model)

    @classmethod
    def from_mjcf(cls, path: str | pathlib.Path, arm_joints: Sequence[str], ee_frame: str = "ee") -> ArmDynamics:
        """The arm ``arm_joints`` of the MJCF description at ``path`` (every other joint locked at zero)."""
        import mujoco  # reading the description only (its compiled inertias)

        path = str(path)
        full = pin.buildModelFromMJCF(path)
        mj = mujoco.MjModel.from_xml_path(path)
        for i in range(full.njoints):
            full.inertias[i] = pin.Inertia.Zero()
        for b in range(1, mj.nbody):
            name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, b)
            mass = float(mj.body_mass[b])
            if mass <= 0.0 or name is None or not full.existBodyName(name):
                continue
            f = full.frames[full.getBodyId(name)]
            R = np.zeros(9)
            mujoco.mju_quat2Mat(R, mj.body_iquat[b])
            R = R.reshape(3, 3)
            I_body = R @ np.diag(mj.body_inertia[b]) @ R.T
            inertia = pin.Inertia(mass, np.array(mj.body_ipos[b]), I_body)
            full.inertias[f.parentJoint] += f.placement.act(inertia)
        missing = [j for j in arm_joints if not full.existJointName(j)]
        if missing:
            raise ModelError(f"arm joints {missing} are not in {path}; valid: {', '.join(list(full.names)[1:])}")
        lock = [full.getJointId(n) for n in list(full.names)[1:] if n not in arm_joints]
        reduced = pin.buildReducedModel(full, lock, pin.neutral(full))
        return cls(reduced, ee_frame)

    def _arm_q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n,) or not math.isfinite(float(np.add.reduce(q))):      # q.sum(), without its wrapper
            raise ModelError(f"q must be {self.n} finite joint angles [rad]; got {q!r}")
        return q

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """(n, n) M(q) [kg m^2], armature included, symmetric."""
        M = pin.crba(self.model, self.data, self._arm_q(q))
        return np.triu(M) + np.triu(M, 1).T

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """(n,) g(q) [Nm]."""
        return pin.computeGeneralizedGravity(self.model, self.data, self._arm_q(q)).copy()

    def coriolis(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """(n, n) C(q, qd) with dM/dt = C + C^T."""
        return pin.computeCoriolisMatrix(self.model, self.data, self._arm_q(q), np.asarray(qd, dtype=float)).copy()

    def beta(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """(n,) g(q) - C(q, qd)^T qd [Nm]."""
        qd = np.asarray(qd, dtype=float)
        return self.gravity(q) - self.coriolis(q, qd).T @ qd

    def momentum_terms(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The observer's terms at (q, qd) in one pass, without copies (valid until the next call on this model):
        (M(q) (n, n) with only its upper triangle filled, armature included; C(q, qd) (n, n); g(q) (n,))."""
        q = self._arm_q(q)
        model, data = self.model, self.data
        C = pin.computeCoriolisMatrix(model, data, q, np.asarray(qd, dtype=float))
        g = pin.computeGeneralizedGravity(model, data, q)
        M = pin.crba(model, data, q)
        return M, C, g

    def ee_jacobian_view(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(J (6, n), R_base_ee (3, 3)) as :meth:`ee_jacobian`, without copies (valid until the next call)."""
        J = pin.computeFrameJacobian(self.model, self.data, self._arm_q(q), self._fid, _LWA)
        return J, self.data.oMf[self._fid].rotation

    def ee_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J (6, n) [linear; angular] of the ee frame in base axes, R_base_ee (3, 3), p_base_ee (3,))."""
        J = pin.computeFrameJacobian(self.model, self.data, self._arm_q(q), self._fid, _LWA)
        oMf = self.data.oMf[self._fid]
        return J.copy(), np.array(oMf.rotation), np.array(oMf.translation)
