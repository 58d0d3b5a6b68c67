"""How the plant realises a :class:`wbc.sim.force_model.ForceModel` (:class:`PlantForce`).

* **Model edits** (:func:`apply_force_model`, on the plant's own model copy, before its index is built so that the
  ground truth knows the true payload): the arm dofs' ``dof_frictionloss`` = Coulomb friction, ``dof_damping`` =
  viscous friction, ``dof_armature`` = reflected rotor inertia; the arm bodies' ``gravcomp`` off (the arm's
  controller compensates gravity itself, below); the payload's error, the true plug (``payload_mass_factor`` times
  the nominal mass, its centre of mass moved by ``payload_com_shift``, plug axes) minus the nominal one, added to the
  gripper body (mass and centre of mass; the weight of the pair is then exactly the true payload's). The plug body
  itself keeps its mass: changing it by 10 % made the gripper weld and the fins' contact numerically unstable.
* **Gravity compensation from the robot's nominal model**: once per control period, at the measured joint
  positions, g_nom(q_meas) = the gravity torques of the description's arm bodies (MuJoCo's recursive Newton-Euler
  on the unedited scene model with zero velocity and acceleration; the held plug is a payload, not compensated, as
  without the force model), applied on the arm dofs through ``qfrc_applied`` during the period, outside the servo's
  torque clamp.
* **Measured torques**: tau_meas = servo feedback (clamped) + g_nom + b(t) + n, with b the drifting bias (random
  walk from ``bias0``, intensity ``bias_walk``: each period adds N(0, bias_walk^2 dt)) and n the plant's white torque
  noise (``torque_noise``).
* **Joint friction torque** (:meth:`PlantForce.friction_torque`): the frictionloss constraints' forces on the arm
  dofs, so that the plant's own external-torque estimate (a sim-side oracle) stays the environment's torque alone.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from wbc.sim.force_model import ForceModel

__all__ = ["PlantForce", "apply_force_model"]


def apply_force_model(m: mujoco.MjModel, fm: ForceModel, arm_dofs: list[int], arm_bodies: list[int],
                      plug_body: int, gripper_body: int) -> None:
    """Edit the plant's model ``m`` for the force model ``fm`` (module docstring); ``fm`` must be active."""
    m.dof_frictionloss[arm_dofs] = fm.coulomb
    m.dof_damping[arm_dofs] = fm.viscous
    m.dof_armature[arm_dofs] = fm.armature
    m.body_gravcomp[arm_bodies] = 0.0
    # the payload's error (true minus nominal plug: mass and centre of mass) carried by the gripper body, whose own
    # weight the nominal compensation knows: m_g' = m_g + dm, c_g' = (m_g c_g + m_t c_t - m_p c_p) / m_g', all in the
    # gripper's frame (the plug is held with its frame at the ee site, axes as the gripper's)
    m_p = float(m.body_mass[plug_body])
    c_p = m.site("ee").pos + m.body_ipos[plug_body]
    m_t = m_p * fm.payload_mass_factor
    c_t = c_p + np.asarray(fm.payload_com_shift)
    m_g = float(m.body_mass[gripper_body])
    c_g = np.array(m.body_ipos[gripper_body])
    m_new = m_g + m_t - m_p
    m.body_ipos[gripper_body] = (m_g * c_g + m_t * c_t - m_p * c_p) / m_new
    m.body_mass[gripper_body] = m_new
    m.body_inertia[gripper_body] *= m_new / m_g


#: control periods of the bias walk's draws taken at once
WALK_BLOCK = 256
_FRICTION_DOF = int(mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF)


class PlantForce:
    """The run-time side of an active force model over the plant's ``data``: the nominal gravity compensation from
    the unedited ``nominal_model`` (the scene's), the bias, the friction torques (module docstring). ``arm_q`` /
    ``arm_v``: the arm's qpos and dof slices; ``dt`` the control period [s]."""

    def __init__(self, fm: ForceModel, model: mujoco.MjModel, nominal_model: mujoco.MjModel, data: mujoco.MjData,
                 arm_q: slice, arm_v: slice, arm_dofs: list[int], dt: float) -> None:
        self.fm = fm
        self._m0 = nominal_model
        self._d0 = mujoco.MjData(nominal_model)
        self._d = data
        self._arm_q, self._arm_v = arm_q, arm_v
        self._arm_dofs = np.asarray(arm_dofs)
        #: per dof: its arm joint's index, -1 off the arm
        self._dof_to_arm = np.full(nominal_model.nv, -1, dtype=np.intp)
        self._dof_to_arm[np.asarray(arm_dofs, dtype=np.intp)] = np.arange(len(arm_dofs))
        # MuJoCo orders the constraint rows equality, friction (dofs, then tendons), limits, contacts: the dof
        # friction rows are rows ne .. ne + nf, one per dof with friction loss, in dof order (checked per call)
        fric_dofs = np.flatnonzero(model.dof_frictionloss > 0)
        on_arm = self._dof_to_arm[fric_dofs] >= 0
        self._fric_rows = np.flatnonzero(on_arm)
        self._fric_arm = self._dof_to_arm[fric_dofs[on_arm]]
        self._n_fric = len(fric_dofs)
        self._dt = float(dt)
        self._walk = np.asarray(fm.bias_walk) * math.sqrt(dt)
        self._rne = np.zeros(nominal_model.nv)
        self.g_applied = np.zeros(7)
        self.bias = np.asarray(fm.bias0, dtype=float).copy()
        self._rng: np.random.Generator | None = None
        # the walk's standard normal draws, a block of periods drawn ahead (the same numbers, in the same order, as
        # one draw of 7 per period: the stream is the walk's alone)
        self._walk_block = np.zeros((WALK_BLOCK, 7))
        self._walk_row = WALK_BLOCK
        self._fric = np.zeros(7)

    def reset(self, rng: np.random.Generator) -> None:
        """A fresh run: bias back to ``bias0``, its walk from ``rng``; no compensation applied yet."""
        self._rng = rng
        self._walk_row = WALK_BLOCK
        self.bias[:] = self.fm.bias0
        self.g_applied[:] = 0.0
        self._d.qfrc_applied[self._arm_v] = 0.0

    def nominal_gravity(self, q_arm: np.ndarray) -> np.ndarray:
        """(7,) g_nom(q) [Nm]: the description's arm gravity torques at arm joints ``q_arm``, the rest of the robot
        where it is."""
        d0 = self._d0
        d0.qpos[:] = self._d.qpos
        d0.qpos[self._arm_q] = q_arm
        d0.qvel[:] = 0.0
        mujoco.mj_kinematics(self._m0, d0)
        mujoco.mj_comPos(self._m0, d0)
        mujoco.mj_rne(self._m0, d0, 0, self._rne)
        return self._rne[self._arm_v].copy()

    def compensate(self, q_meas: np.ndarray) -> None:
        """Set this period's gravity compensation at the measured joints ``q_meas``."""
        self.nominal_gravity(q_meas)
        self.g_applied[:] = self._rne[self._arm_v]
        self._d.qfrc_applied[self._arm_v] = self.g_applied

    def advance_bias(self) -> None:
        """One control period of the bias's random walk."""
        k = self._walk_row
        if k == WALK_BLOCK:
            self._rng.standard_normal(out=self._walk_block)
            k = 0
        self._walk_row = k + 1
        self.bias += self._walk * self._walk_block[k]

    def friction_torque(self, m: mujoco.MjModel) -> np.ndarray:
        """(7,) [Nm] the joint friction constraints' torques on the arm dofs now."""
        d = self._d
        f = self._fric
        rows = self._fric_rows
        if d.nf == self._n_fric:
            f[self._fric_arm] = d.efc_force[d.ne + rows]
            return f
        f[:] = 0.0
        n = d.nefc
        rows = np.flatnonzero(d.efc_type[:n] == _FRICTION_DOF)
        arm = self._dof_to_arm[d.efc_id[rows]]
        on_arm = arm >= 0
        # one friction row per dof: the indices are unique
        f[arm[on_arm]] += d.efc_force[rows[on_arm]]
        return f
