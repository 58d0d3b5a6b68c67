"""One stepping interface over wbc's controllers and the peer IK libraries (pink, mink), for benchmarks and comparisons.

Every adapter holds its own configuration and exposes:

* ``tick(T_world_target)``: one control tick, everything a real loop would do: kinematics at the current
  configuration, build the problem, solve it, integrate the command over ``dt`` (this is what a benchmark times);
* ``q_wbc()``: the configuration in the reference :class:`wbc.RobotModel`'s joint order (planar base x, y, yaw, then
  the arm), for measuring the tracking error outside the timed section;
* ``name``, ``backend``, ``base``: what the row of a results table says.

The peers are set up to ask for what wbc's controllers ask for, as far as their APIs allow:

* **pink** (Pinocchio, on the URDF generated from the MJCF, pan-tilt locked): ``FrameTask`` on ``ee`` plus a
  low-cost ``PostureTask`` (the initial configuration), ``ConfigurationLimit`` and ``VelocityLimit``; one
  ``pink.solve_ik`` per tick through qpsolvers with the named backend.
* **mink** (MuJoCo, on the MJCF itself): ``FrameTask`` on the ``ee`` site plus the same ``PostureTask``,
  ``ConfigurationLimit`` and ``VelocityLimit`` (from the MJCF's ``velocity_limit:<joint>`` numerics), the pan-tilt
  joints frozen with a ``DofFreezingTask`` constraint; one ``mink.solve_ik`` per tick.

Both solve for a displacement that removes a fraction ``gain`` of the task error per step; a gain of k dt (k = 4 1/s,
RMRC's gain) makes them track with RMRC's closed-loop bandwidth. Neither has a manipulability task, a differential
drive, or a cap on the end-effector speed: they see the planar base as three independent joints (a holonomic base in
world axes) with each joint's own velocity limit.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

import wbc

POSTURE_COST = 1e-3  # per [rad] of the posture task, against 1 per [m] / [rad] of the frame task
GAIN = 4.0  # [1/s]: RMRC's k_lin = k_ang


def _terms_of(ctrl) -> str:
    """What a wbc controller puts in its problem, from its task and constraint objects where it has them."""
    parts = [type(t).__name__ for t in getattr(ctrl, "tasks", [])]
    parts += [type(c).__name__ for c in getattr(ctrl, "constraints", [])]
    return ", ".join(parts)


class WbcAdapter:
    """Any controller with wbc's ``velocity(q, target)`` contract, integrated with the robot's own control model."""

    def __init__(self, ctrl, robot: wbc.RobotModel, q0: np.ndarray, name: str, backend: str = "-",
                 terms: str = "") -> None:
        self.ctrl = ctrl
        self.terms = terms or _terms_of(ctrl)
        self.robot = robot
        self.q = np.array(q0, dtype=float)
        self.dt = ctrl.dt
        self.name = name
        self.backend = backend
        self.base = f"{robot.base.kind} ({', '.join(robot.base.input_names)})" if robot.base else "fixed"

    def tick(self, T_target: np.ndarray) -> None:
        v = self.ctrl.velocity(self.q, T_target)
        self.q = self.robot.integrate(self.q, v, self.dt)

    def q_wbc(self) -> np.ndarray:
        return self.q


class PinkAdapter:
    """pink's differential IK on a Pinocchio model of the robot (the planar base as three joints)."""

    def __init__(self, urdf_path: str, q0: np.ndarray, dt: float, solver: str, ee_frame: str = "ee") -> None:
        import pink
        import pinocchio as pin
        from pink.limits import ConfigurationLimit, VelocityLimit
        from pink.tasks import FrameTask, PostureTask

        self._pin = pin
        self._solve_ik = pink.solve_ik
        robot = wbc.RobotModel.from_urdf(urdf_path, ee_frame, base_joints=("base_x", "base_y", "base_yaw"),
                                         base="holonomic")  # only for its reduced model (pan-tilt locked)
        self.model = robot.model
        self.data = self.model.createData()
        self.dt = dt
        self.solver = solver
        self.configuration = pink.Configuration(self.model, self.data, np.array(q0, dtype=float))
        self.frame_task = FrameTask(ee_frame, position_cost=1.0, orientation_cost=1.0, gain=GAIN * dt)
        posture = PostureTask(cost=POSTURE_COST, gain=GAIN * dt)
        posture.set_target(np.array(q0, dtype=float))
        self.tasks = [self.frame_task, posture]
        self.limits = [ConfigurationLimit(self.model), VelocityLimit(self.model)]
        self.name = "pink"
        self.terms = "FrameTask, PostureTask, ConfigurationLimit, VelocityLimit"
        self.backend = solver
        self.base = "3 planar joints (x, y, yaw)"

    def tick(self, T_target: np.ndarray) -> None:
        pin = self._pin
        self.frame_task.set_target(pin.SE3(T_target[:3, :3], T_target[:3, 3]))
        v = self._solve_ik(self.configuration, self.tasks, self.dt, solver=self.solver, limits=self.limits)
        self.configuration.integrate_inplace(v, self.dt)

    def q_wbc(self) -> np.ndarray:
        return np.array(self.configuration.q)


def mjcf_velocity_limits(mjcf_path: str) -> dict[str, float]:
    """``velocity_limit:<joint>`` custom numerics of an MJCF file, by joint name."""
    out = {}
    for el in ET.parse(mjcf_path).getroot().iter("numeric"):
        name = el.get("name", "")
        if name.startswith("velocity_limit:"):
            out[name.split(":", 1)[1]] = float(el.get("data", "nan").split()[0])
    return out


class MinkAdapter:
    """mink's differential IK on the MuJoCo model of the MJCF (the planar base as three joints, pan-tilt frozen)."""

    def __init__(self, mjcf_path: str, joint_names: tuple[str, ...], q0: np.ndarray, dt: float, solver: str,
                 ee_site: str = "ee") -> None:
        import mink
        import mujoco

        self._mink = mink
        model = mujoco.MjModel.from_xml_path(mjcf_path)
        self.model = model
        self.dt = dt
        self.solver = solver
        names = [model.joint(j).name for j in range(model.njnt)]
        self._qadr = np.array([model.jnt_qposadr[names.index(n)] for n in joint_names], dtype=int)
        qpos = np.zeros(model.nq)
        qpos[self._qadr] = q0
        self.configuration = mink.Configuration(model, qpos)
        self.frame_task = mink.FrameTask(ee_site, "site", position_cost=1.0, orientation_cost=1.0, gain=GAIN * dt)
        posture = mink.PostureTask(model, cost=POSTURE_COST, gain=GAIN * dt)
        posture.set_target(qpos.copy())
        self.tasks = [self.frame_task, posture]
        vlim = {n: v for n, v in mjcf_velocity_limits(mjcf_path).items() if n in names}
        self.limits = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, vlim)]
        frozen = [int(model.jnt_dofadr[j]) for j, n in enumerate(names) if n not in joint_names]
        self.constraints = [mink.DofFreezingTask(model, dof_indices=frozen)] if frozen else []
        self.name = "mink"
        self.terms = "FrameTask, PostureTask, ConfigurationLimit, VelocityLimit" + (
            ", DofFreezingTask (pan-tilt)" if frozen else "")
        self.backend = solver
        self.base = "3 planar joints (x, y, yaw)"

    def tick(self, T_target: np.ndarray) -> None:
        mink = self._mink
        self.frame_task.set_target(mink.SE3.from_matrix(T_target))
        v = mink.solve_ik(self.configuration, self.tasks, self.dt, self.solver, limits=self.limits,
                          constraints=self.constraints)
        self.configuration.integrate_inplace(v, self.dt)

    def q_wbc(self) -> np.ndarray:
        return np.array(self.configuration.q[self._qadr])


def figure_eight(T0: np.ndarray, n: int, dt: float, amplitude: float = 0.12, period: float = 8.0,
                 yaw_amplitude: float = math.radians(10.0), phase: float = 0.0) -> list[np.ndarray]:
    """``n`` world target poses sampled every ``dt`` [s] along a figure-eight in the world y-z plane through T0's
    position (width 2 ``amplitude`` [m], height ``amplitude``), the orientation rocking +-``yaw_amplitude`` about the
    world z axis; it starts at T0 exactly when ``phase`` is 0."""
    w = 2.0 * math.pi / period
    out = []
    for k in range(n):
        t = k * dt
        s = math.sin(w * t + phase) - math.sin(phase)
        s2 = math.sin(2.0 * (w * t + phase)) - math.sin(2.0 * phase)
        a = yaw_amplitude * (math.sin(w * t + phase) - math.sin(phase))
        c, si = math.cos(a), math.sin(a)
        Rz = np.array([[c, -si, 0.0], [si, c, 0.0], [0.0, 0.0, 1.0]])
        T = np.array(T0, dtype=float)
        T[:3, 3] += [0.0, amplitude * s, 0.5 * amplitude * s2]
        T[:3, :3] = Rz @ T0[:3, :3]
        out.append(T)
    return out
