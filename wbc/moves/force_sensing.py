"""The robot's own force estimate: external torques and the ee wrench from the measured motor torques and the robot's
nominal dynamics (:class:`MomentumObserver`, :class:`ModelForceSensing`).

**Observer** (De Luca and Mattone, "Sensorless robot collision detection and hybrid force/motion control", ICRA
2005): with p = M(q) qd the generalized momentum and beta = g(q) - C(q, qd)^T qd (:class:`wbc.model.ArmDynamics`),
the residual

    r_k = K [ p_k - p_0 - sum_{i<=k} (tau_m,i - tau_f,nom(qd_i) - beta_i + r_{i-1}) dt ]

follows dr/dt = K (tau_ext - r): a first-order lag of the external torque with no joint acceleration needed.
tau_m are the measured motor torques (:meth:`RobotInterface.arm_torques`), tau_f,nom = B_nom qd the nominal viscous
friction the robot is told (the description's damping), K = 2 pi ``cutoff`` [1/s]. The velocity noise enters r
multiplied by K M, so r passes one more first-order low-pass at ``cutoff`` (alpha = 1 - exp(-K dt)). What the model
does not know (the true friction beyond B_nom, rotor inertia beyond the description's armature, the payload's error,
the torque sensor's bias) stays in r.

**Zeroing** (:meth:`ModelForceSensing.tare`): the mean of the filtered residual over the last ``window`` [s] is
taken, less the nominal tool's weight J^T w_tool (what the residual should be at rest), as the offset and removed
from then on (external torques r - offset): with the arm still and nothing touching, that offset is the sensor's
bias, the static friction, and the payload's error at that pose.

**Wrench** (the conventions of :meth:`RobotInterface.ee_wrench`): F = (J J^T)^-1 J tau_ext with J the nominal ee
Jacobian in base axes at the measured joints (a 1e-8 ridge keeps a singular arm finite), minus the nominal tool's
weight m g at its centre of mass (about the ee origin) while the tool is held (until :meth:`release_gripper`), then
in the axes of ``frame``: 'ee' (R_base_ee from the model), 'base', 'world' (the base axes turned by the odometry's
yaw).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from wbc.errors import ConfigError
from wbc.model.arm_dynamics import ArmDynamics
from wbc.model.observer_kernels import observer_step, wrench_from_torques
from wbc.robot_interface import RobotInterface

__all__ = ["ModelForceSensing", "MomentumObserver", "ToolModel"]

FRAMES = ("ee", "base", "world")


@dataclass(frozen=True)
class ToolModel:
    """The robot's nominal tool (the held plug): ``mass`` [kg] and centre of mass ``com`` (3,) [m] in the ee frame."""

    mass: float = 0.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not (isinstance(self.mass, (int, float)) and math.isfinite(self.mass) and self.mass >= 0.0):
            raise ConfigError(f"tool mass must be a non-negative number [kg]; got {self.mass!r}")
        c = np.asarray(self.com, dtype=float)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise ConfigError(f"tool com must be 3 finite numbers [m]; got {self.com!r}")


class MomentumObserver:
    """The generalized-momentum residual of ``dynamics`` (module docstring), ``dt`` [s] per update, ``cutoff`` [Hz].
    :meth:`update` takes one sample and returns the filtered residual (n,) [Nm]."""

    def __init__(self, dynamics: ArmDynamics, dt: float, cutoff: float = 20.0) -> None:
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ConfigError(f"dt must be a positive time step [s]; got {dt!r}")
        if not (cutoff > 0.0 and math.isfinite(cutoff) and cutoff < 0.5 / dt):
            raise ConfigError(f"cutoff must be in (0, {0.5 / dt:g}) Hz; got {cutoff!r}")
        self.dynamics, self.dt = dynamics, float(dt)
        self.gain = 2.0 * math.pi * cutoff
        self.alpha = 1.0 - math.exp(-self.gain * self.dt)
        self._viscous = np.asarray(dynamics.viscous, dtype=float)
        self.reset()

    def reset(self) -> None:
        n = self.dynamics.n
        self._p0: np.ndarray | None = None
        self._sum = np.zeros(n)
        self.r = np.zeros(n)
        self.r_filtered = np.zeros(n)

    def update(self, q: np.ndarray, qd: np.ndarray, tau_m: np.ndarray) -> np.ndarray:
        dyn = self.dynamics
        M, C, g = dyn.momentum_terms(q, qd)
        first = self._p0 is None
        if first:
            self._p0 = np.zeros(dyn.n)
        observer_step(M, C, g, np.asarray(qd, dtype=float), np.asarray(tau_m, dtype=float), self._viscous, self.dt,
                      self.gain, self.alpha, first, self._p0, self._sum, self.r, self.r_filtered)
        return self.r_filtered


class ModelForceSensing(RobotInterface):
    """A :class:`RobotInterface` over ``robot`` that answers :meth:`external_torques` and :meth:`ee_wrench` from its
    own estimate (module docstring) and delegates everything else. ``dynamics``: the nominal arm
    (:class:`wbc.model.ArmDynamics`); ``tool``: the nominal :class:`ToolModel` held from the start; ``cutoff`` [Hz]
    of the observer; ``history`` [s] of residuals kept for :meth:`tare`."""

    def __init__(self, robot: RobotInterface, dynamics: ArmDynamics, tool: ToolModel | None = None,
                 cutoff: float = 20.0, history: float = 1.0) -> None:
        self.robot = robot
        self.control_period = robot.control_period
        self.dynamics = dynamics
        self.tool = tool or ToolModel()
        self._com = np.asarray(self.tool.com, dtype=float)
        self.observer = MomentumObserver(dynamics, robot.control_period, cutoff)
        self.offset = np.zeros(dynamics.n)
        self.held = True
        n_hist = max(1, int(round(history / robot.control_period)))
        self._hist: deque[np.ndarray] = deque(maxlen=n_hist)
        self._qd_hist: deque[np.ndarray] = deque(maxlen=n_hist)       # the velocities, for tare's still check
        self._tau = np.zeros(dynamics.n)
        self._cache: tuple[float, str, np.ndarray] | None = None
        self._update()

    # ------------------------------------------------------------------ the estimate
    def _update(self) -> None:
        r = self.robot
        qd = r.arm_velocities()
        res = self.observer.update(r.arm_positions(), qd, r.arm_torques())
        self._hist.append(res.copy())
        self._qd_hist.append(qd.copy())                # (a robot may hand back its own buffer)
        self._tau = res - self.offset
        self._cache = None

    def tare(self, window: float = 0.2, still: float = 0.02) -> np.ndarray:
        """Zero the estimate: the offset becomes the residual's mean over the last ``window`` [s] (module
        docstring). Returns the offset (n,) [Nm]. Raises :class:`wbc.ConfigError` when fewer samples than the window
        are kept, or when a joint moved faster than ``still`` [rad/s] in it (the arm must be still)."""
        k = int(round(window / self.control_period))
        if not (1 <= k <= len(self._hist)):
            raise ConfigError(f"tare window {window} s needs {k} samples; {len(self._hist)} are kept "
                              f"(window in (0, {len(self._hist) * self.control_period:g}] s)")
        speed = max(float(np.max(np.abs(qd))) for qd in list(self._qd_hist)[-k:])
        if speed > still:
            raise ConfigError(f"the arm moved at {speed:.3f} rad/s during the tare window (still: {still} rad/s)")
        # at rest the residual should be the held tool's weight alone, J^T w_tool: the rest is the offset
        J, R, _ = self.dynamics.ee_jacobian(self.robot.arm_positions())
        self.offset = np.mean(np.array(list(self._hist)[-k:]), axis=0) - J.T @ self._tool_wrench(R)
        self._tau = self._hist[-1] - self.offset
        self._cache = None
        return self.offset.copy()

    def wrench_base(self) -> tuple[np.ndarray, np.ndarray]:
        """(the wrench (6,) in base axes about the ee origin, R_base_ee) at the latest sample."""
        J, R = self.dynamics.ee_jacobian_view(self.robot.arm_positions())
        w = np.empty(6)
        wrench_from_torques(J, self._tau, 1e-8, w)
        return w - self._tool_wrench(R), np.array(R)

    def _tool_wrench(self, R: np.ndarray) -> np.ndarray:
        """(6,) the nominal tool's weight as a wrench about the ee origin in base axes (zero once released):
        f = (0, 0, -m g), torque c x f = (c_y f_z, -c_x f_z, 0) with c = R_base_ee com."""
        if not self.held or self.tool.mass <= 0.0:
            return np.zeros(6)
        fz = -9.81 * self.tool.mass
        c = R @ self._com
        return np.array([0.0, 0.0, fz, c[1] * fz, -c[0] * fz, 0.0])

    # ------------------------------------------------------------------ interface: estimated reads
    def external_torques(self) -> np.ndarray:
        return self._tau.copy()

    def ee_wrench(self, frame: str = "ee") -> np.ndarray:
        if frame not in FRAMES:
            raise ConfigError(f"unknown wrench frame {frame!r}; valid: {', '.join(FRAMES)}")
        t = self.robot.time()
        c = self._cache
        if c is not None and c[0] == t and c[1] == frame:
            return c[2].copy()
        w, R = self.wrench_base()
        if frame == "ee":
            Rf = R
        elif frame == "base":
            Rf = np.eye(3)
        else:
            yaw = self.robot.base_odometry()[2]
            cy, sy = math.cos(yaw), math.sin(yaw)
            # out = R_world_base w: the base-axes wrench turned by the odometry's yaw
            Rf = np.array([[cy, sy, 0.0], [-sy, cy, 0.0], [0.0, 0.0, 1.0]])
        out = np.concatenate([Rf.T @ w[:3], Rf.T @ w[3:]])
        self._cache = (t, frame, out)
        return out.copy()

    # ------------------------------------------------------------------ interface: delegated
    def time(self) -> float:
        return self.robot.time()

    def arm_positions(self) -> np.ndarray:
        return self.robot.arm_positions()

    def arm_velocities(self) -> np.ndarray:
        return self.robot.arm_velocities()

    def arm_torques(self) -> np.ndarray:
        return self.robot.arm_torques()

    def base_odometry(self) -> tuple[float, float, float, float]:
        return self.robot.base_odometry()

    def camera_images(self) -> tuple[np.ndarray, np.ndarray]:
        return self.robot.camera_images()

    def camera_tag_corners(self) -> tuple[dict[int, np.ndarray], dict[int, np.ndarray]]:
        return self.robot.camera_tag_corners()

    def camera_capture_time(self) -> float:
        return self.robot.camera_capture_time()

    def pan_tilt(self) -> tuple[float, float]:
        return self.robot.pan_tilt()

    def arm_halted(self) -> bool:
        return self.robot.arm_halted()

    def command_arm_velocity(self, qdot: np.ndarray) -> None:
        self.robot.command_arm_velocity(qdot)

    def command_base(self, v: float, omega: float) -> None:
        self.robot.command_base(v, omega)

    def command_pan_tilt(self, pan: float, tilt: float) -> None:
        self.robot.command_pan_tilt(pan, tilt)

    def release_gripper(self) -> None:
        self.held = False
        self.robot.release_gripper()

    def heartbeat(self) -> None:
        self.robot.heartbeat()

    def clear_halt(self) -> None:
        self.robot.clear_halt()

    def step(self) -> None:
        self.robot.step()
        self._update()
