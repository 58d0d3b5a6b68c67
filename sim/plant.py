"""The simulated mobile WAM: :class:`Plant` implements :class:`wbc.robot_interface.RobotInterface` over MuJoCo.

Timing. Physics runs at the scene's timestep (1 ms); :meth:`Plant.step` advances one control period (2 ms, the WAM's
500 Hz) in ``control_period / timestep`` physics steps. Commands are applied at the start of a period; sensors are
sampled at its end, each at its own rate (arm joints and torques 500 Hz, pan-tilt 50 Hz, odometry 10 Hz, cameras
15 Hz rendered on demand).

Arm. Like the WAM's own controller: a velocity command qdot_cmd (clipped to the description's velocity limits) is
integrated into a joint reference, q_ref += qdot_cmd dt (clipped to the joint ranges), which a joint servo tracks,
tau = kp (q_ref - q) + kd (qdot_cmd - qdot), evaluated every physics step by MuJoCo position and velocity actuators
(the velocity term implicit in the integrator) and clamped to SPEC 2's torque limits (25, 20, 15, 15, 5, 5, 5 Nm).
Gravity compensation (MuJoCo's exact gravity term of the arm's own bodies) is added outside that clamp: with this
description's link masses the gravity load on j2 alone is 17-25 Nm at the poses that reach the board (20 Nm limit),
so a clamped total would leave an arm that cannot hold itself. The held plug's weight is not compensated (a payload).

Base. (v, omega) commands are clipped to the velocity limits and rate-limited (``base_accel``), then fed to velocity
actuators in the base's own frame: forward = v, turn = omega (about 5 ms time constants), and a lateral one fed 0
(the wheels' no-slip constraint as a damper ten times stiffer), so the base moves as a differential drive: measured
side slip under 0.3 mm/s (about 1 mm over a 3 s arc at 0.4 m/s and 0.5 rad/s). Odometry: the true planar pose plus a
bias that random-walks each sample (``odometry_drift``) plus white noise (``odometry_noise``), at 10 Hz, seeded.

Force estimate (:meth:`Plant.ee_wrench`). External joint torques are the constraint forces MuJoCo applies on the
arm's joints (``qfrc_constraint``: the gripper weld that carries every force on the plug, and joint limits), i.e.
what tau_motor - (M qdd + c) measures on the real arm when its model is exact. The plant adds Gaussian noise
(``torque_noise`` [Nm] per joint, per 2 ms sample) and a first-order low-pass filter (``force_cutoff`` 20 Hz, time
constant 8 ms), and removes the held plug's weight (a known payload, as the WAM's tool model does). The wrench is F
= pinv(J^T) tau_ext = (J J^T)^-1 J tau_ext with J the arm's 6x7 Jacobian at the ee site (MuJoCo's mj_jacSite, world
axes, at the plant's configuration; Cholesky pivots clamped at 1e-8 so that a singular arm cannot blow it up), then
rotated into the requested frame's axes (torque about the ee origin). Ground truth for comparison:
:meth:`GroundTruth.wrench`, from the wrist force/torque sensor. Measured: at rest the estimate's noise is 0.2-0.6 N
(std, per axis) and its mean within 0.15 N of zero; in a static push it agrees with the sensor to about 0.1 N; in
moving contact (100 seeded pushes) the error against the sensor passed through the same filter is 0.55 N on average
(p95 about 2 N, at impacts), while the filter's lag alone puts the raw estimate up to about 3 N behind a force
rising at 350 N/s.

Plug. Fins: a detent force law on the plug, along the hole's axis against insertion, while the tip is inside a hole
and its depth beyond the front surface is in the fin band: it ramps from 0 at ``fin_band[0]`` (8 mm) to
``fin_force`` (22 N) over ``fin_ramp`` (3 mm), holds to ``fin_band[1]`` (22 mm) and falls to 0 within 1 mm (the last
fin snaps through). 22 N lies between the -14 N contact-holding force and the -40 N bottom-out threshold of SPEC 8,
so holding contact does not push the plug through, and pushing through reads about -22 N, not a false bottom-out.
Retention (NOTES): at bottom-out (head touching the board, tip deeper than ``retention_depth`` 20 mm) the board-plug
weld is switched on with the current relative pose, and contact is switched off (the weld then carries every force
between plug and board, and the head's many ring contacts would only cost time; nothing else in the task touches).
Gripper: the gripper-plug weld is active at start; it lets go when the pull on the plug along the gripper axis (true
wrist force, +z of the ee) exceeds ``release_force`` (30 N: the check of SPEC 8 must read above +20 N through the
filtered estimate before it lets go), or on :meth:`Plant.release_gripper`.

Faults (:class:`Faults`, mutable at run time through ``plant.faults``): sensor samples dropped with a probability (a
dropped sample leaves the previous one, with its old stamp, in place); commands delayed by whole control periods or
lost with a probability (a lost command leaves the previous one in force); heartbeats lost in a time window. Once a
heartbeat has been received, a gap longer than ``heartbeat_timeout`` (100 ms) halts the arm (it holds the position it
had, ignores velocity commands) until :meth:`Plant.clear_halt`.

Cost (no rendering): the physics of one control period (two 1 ms steps) takes about 27 us in free space and 30-40 us
with the plug in contact; the plant's own bookkeeping adds about 6 us, most of it in compiled kernels
(:mod:`wbc.sim.plant_kernels`: the servo reference, the sensor samples with their noise drawn in blocks, the wrench
map). :meth:`Plant.ee_wrench` maps the torques at most once per control period and frame (about 2 us; later calls
in the same period return the cached wrench). examples/benchmark_plant.py measures the loop with a controller.

Determinism: every random draw comes from generators spawned from ``numpy.random.SeedSequence(seed)``, one per
stream (joints, torques, odometry, pan-tilt, cameras, sensor faults, command faults), so the same seed gives the same
run and switching one stream's faults on does not change another's noise; MuJoCo itself is deterministic.
"""

from __future__ import annotations

import collections
import copy
import math
import os
from dataclasses import dataclass

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402
from wbc.sim import plant_kernels as _k  # noqa: E402
from wbc.sim.cameras import (  # noqa: E402
    CAMERA_GEOM_GROUPS,
    DEFAULT_DEGRADATION,
    StereoCameraModel,
    StereoCameras,
    camera_intrinsics,
)
from wbc.sim.ground_truth import GroundTruth, PlugState  # noqa: E402, F401  (PlugState: part of the plant's API)
from wbc.sim.scene import (  # noqa: E402
    ARM_JOINTS,
    ARM_POS_ACT,
    ARM_VEL_ACT,
    BASE_ACT,
    BASE_JOINTS,
    HOLES,
    PLUG_COLLISION_GEOMS,
    PTU_ACT,
    PTU_JOINTS,
    Scene,
    SceneConfig,
    build_scene,
)
from wbc.sim.tag_projection import TagProjector  # noqa: E402
from wbc.sim.tags import BOARD_TAG, WRIST_TAG, tag_corners  # noqa: E402

from wbc.errors import ConfigError, TargetError  # noqa: E402
from wbc.robot_interface import RobotInterface  # noqa: E402

SENSORS = ("joints", "torques", "odometry", "pan_tilt", "camera")
#: ticks of joint and torque noise drawn at once
_NOISE_BLOCK = 256


@dataclass
class Faults:
    """Fault injection (see the module docstring). Mutable: change fields between steps."""

    sensor_drop_prob: float = 0.0
    drop_sensors: tuple[str, ...] = SENSORS
    command_delay_ticks: int = 0
    command_loss_prob: float = 0.0
    heartbeat_loss: tuple[float, float] | None = None     # (start, end) [s]: heartbeats sent in it are lost
    heartbeat_losses: tuple[tuple[float, float], ...] = ()   # more such windows [s]
    tag_occlusions: tuple[tuple[float, float], ...] = ()     # (start, end) [s]: the board tag hidden from both cameras
    force_spikes: tuple[tuple[float, float, float, float, float], ...] = ()  # (start, end [s], F_x, F_y, F_z [N]):
    #                                                         a spurious reading added to the wrench estimate (ee axes)

    def windows(self, name: str) -> tuple[tuple[float, ...], ...]:
        """The fault windows of ``name`` ("heartbeat", "occlusion", "spike") in robot time."""
        if name == "heartbeat":
            return ((self.heartbeat_loss,) if self.heartbeat_loss is not None else ()) + tuple(self.heartbeat_losses)
        return {"occlusion": self.tag_occlusions, "spike": self.force_spikes}[name]

    def validate(self) -> None:
        for name in ("sensor_drop_prob", "command_loss_prob"):
            p = getattr(self, name)
            if not (0.0 <= p <= 1.0):
                raise ConfigError(f"{name} must be a probability in [0, 1]; got {p}")
        bad = set(self.drop_sensors) - set(SENSORS)
        if bad:
            raise ConfigError(f"unknown sensors {sorted(bad)} in drop_sensors; valid: {', '.join(SENSORS)}")
        if int(self.command_delay_ticks) != self.command_delay_ticks or self.command_delay_ticks < 0:
            raise ConfigError(f"command_delay_ticks must be a non-negative integer; got {self.command_delay_ticks}")
        for name, size in (("heartbeat", 2), ("occlusion", 2), ("spike", 5)):
            for w in self.windows(name):
                if len(w) != size or not all(np.isfinite(w)) or not w[0] <= w[1]:
                    fields = "start, end, F_x, F_y, F_z" if size == 5 else "start, end"
                    raise ConfigError(f"{name} fault windows must be ({fields}) with start <= end; got {w!r}")


@dataclass(frozen=True)
class PlantConfig:
    """Rates [Hz], noise (standard deviations, SI), thresholds and limits of the plant (see the module docstring)."""

    control_period: float = 0.002
    odometry_rate: float = 10.0
    odometry_noise: tuple[float, float, float] = (0.01, 0.01, 0.005)         # white [m, m, rad]
    odometry_drift: tuple[float, float, float] = (0.002, 0.002, 0.001)       # bias random-walk step per sample
    joint_position_noise: float = 2e-5                                       # [rad]
    joint_velocity_noise: float = 2e-3                                       # [rad/s]
    torque_noise: tuple[float, ...] = (0.4, 0.4, 0.2, 0.2, 0.05, 0.05, 0.05)  # [Nm] per 2 ms sample
    force_cutoff: float = 20.0                                               # [Hz] first-order low-pass
    pan_tilt_rate: float = 50.0
    pan_tilt_noise: float = 1e-4                                             # [rad]
    pan_tilt_speed: float = 1.5                                              # [rad/s]
    camera_rate: float = 15.0
    camera_degradation: tuple[float, float, float] | None = DEFAULT_DEGRADATION  # contrast, blur [px], noise [grey]
    base_accel: tuple[float, float] = (1.0, 2.0)                             # [m/s^2], [rad/s^2]
    heartbeat_timeout: float = 0.1                                           # [s]
    release_force: float = 30.0                                              # [N] pull that opens the gripper
    fin_force: float = 22.0                                                  # [N]
    fin_band: tuple[float, float] = (0.008, 0.022)                           # tip depth [m]
    fin_ramp: float = 0.003                                                  # [m]
    retention_depth: float = 0.020                                           # [m]

    def validate(self, timestep: float) -> None:
        n = self.control_period / timestep
        if not (self.control_period > 0 and abs(n - round(n)) < 1e-9 and round(n) >= 1):
            raise ConfigError(f"control_period {self.control_period} s must be a whole number of physics steps of "
                              f"{timestep} s")
        for name in ("odometry_rate", "pan_tilt_rate", "camera_rate", "force_cutoff", "heartbeat_timeout",
                     "release_force", "pan_tilt_speed"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ConfigError(f"{name} must be a positive number; got {v}")
        if len(self.torque_noise) != 7:
            raise ConfigError("torque_noise needs one standard deviation per arm joint (7)")
        if not (0.0 < self.fin_band[0] < self.fin_band[1]):
            raise ConfigError(f"fin_band must be (start, end) with 0 < start < end; got {self.fin_band}")


def _rng_streams(seed: int, n: int) -> list[np.random.Generator]:
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]


def _slice_of(addrs: list[int]):
    if addrs == list(range(addrs[0], addrs[0] + len(addrs))):
        return slice(addrs[0], addrs[0] + len(addrs))
    return np.array(addrs, dtype=int)


class Plant(RobotInterface):
    """The mobile WAM in the insertion scene (see the module docstring).

    Parameters: ``seed`` of every random draw; ``board_pose`` (4, 4) T_world_board (default
    :func:`wbc.sim.scene.default_board_pose`); ``scene_config`` for the rest of the scene; ``config`` rates, noise and
    thresholds; ``faults``; the initial state ``base_pose`` (x [m], y [m], yaw [rad]), ``arm_q`` (7,) [rad] (default
    all zeros: the arm upright) and ``pan_tilt`` [rad]. The plug starts in the gripper, its tip on the ee site.
    """

    def __init__(self, seed: int = 0, board_pose: np.ndarray | None = None, *, scene_config: SceneConfig | None = None,
                 config: PlantConfig | None = None, faults: Faults | None = None,
                 base_pose: tuple[float, float, float] = (0.0, 0.0, 0.0), arm_q: np.ndarray | None = None,
                 pan_tilt: tuple[float, float] = (0.0, 0.0), scene: Scene | None = None) -> None:
        if scene is None:
            cfg = scene_config or SceneConfig()
            if board_pose is not None:
                cfg = SceneConfig(**{**cfg.__dict__, "board_pose": np.asarray(board_pose, dtype=float)})
            scene = build_scene(cfg)
        elif board_pose is not None or scene_config is not None:
            raise ConfigError("give either a built scene or board_pose/scene_config, not both")
        self.scene = scene
        # a private copy: the plant edits its model at run time (retention pose, contact switch), and several plants
        # may share one scene
        self.model = m = copy.copy(scene.model)
        self._disableflags0 = int(m.opt.disableflags)
        self.data = mujoco.MjData(m)
        self.config = config or PlantConfig()
        self.config.validate(m.opt.timestep)
        self.faults = faults or Faults()
        self.faults.validate()
        self.seed = int(seed)
        self.truth = GroundTruth(self)
        self.control_period = self.config.control_period
        self._n_sub = int(round(self.control_period / m.opt.timestep))
        self._index_model()
        # the stereo pair: renderers made on the first frame, noise from self._rng_cam (a stream of reset())
        self._cameras = StereoCameras(m, degradation=self.config.camera_degradation)
        self.reset(base_pose=base_pose, arm_q=arm_q, pan_tilt=pan_tilt)

    @classmethod
    def from_scene(cls, scene: Scene, seed: int = 0, **kwargs) -> Plant:
        """A plant over an already built :class:`wbc.sim.scene.Scene` (``kwargs`` as for the constructor)."""
        return cls(seed=seed, scene=scene, **kwargs)

    # ------------------------------------------------------------------ set-up
    def _index_model(self) -> None:
        m = self.model
        self._tag_geoms = {tag.tag_id: int(m.geom(tag.name).id) for tag in (BOARD_TAG, WRIST_TAG)}
        g = self._tag_geoms[BOARD_TAG.tag_id]
        self._tag_pos0 = m.geom_pos[g].copy()
        q = m.geom_quat[g]
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, q)
        self._z_board_local = R.reshape(3, 3)[:, 2].copy()      # the tag's face normal in its body's frame
        self._occluded = False
        self._ray_groups = np.zeros(6, dtype=np.uint8)       # what the cameras draw is what can hide a tag
        self._ray_groups[list(CAMERA_GEOM_GROUPS)] = 1
        self._head_body = int(m.cam_bodyid[m.camera("left").id])
        jq = [int(m.joint(n).qposadr[0]) for n in ARM_JOINTS]
        jv = [int(m.joint(n).dofadr[0]) for n in ARM_JOINTS]
        self._arm_q = _slice_of(jq)
        self._arm_v = _slice_of(jv)
        self._arm_dofs = np.array(jv, dtype=int)
        self._base_q = np.array([int(m.joint(n).qposadr[0]) for n in BASE_JOINTS])
        self._ptu_q = np.array([int(m.joint(n).qposadr[0]) for n in PTU_JOINTS])
        self._act_p = _slice_of([int(m.actuator(n).id) for n in ARM_POS_ACT])
        self._act_v = _slice_of([int(m.actuator(n).id) for n in ARM_VEL_ACT])
        self._act_base = _slice_of([int(m.actuator(n).id) for n in BASE_ACT])
        self._act_ptu = _slice_of([int(m.actuator(n).id) for n in PTU_ACT])
        self._q_lo = np.array([m.jnt_range[m.joint(n).id][0] for n in ARM_JOINTS])
        self._q_hi = np.array([m.jnt_range[m.joint(n).id][1] for n in ARM_JOINTS])
        self._ptu_lo = np.array([m.jnt_range[m.joint(n).id][0] for n in PTU_JOINTS])
        self._ptu_hi = np.array([m.jnt_range[m.joint(n).id][1] for n in PTU_JOINTS])
        self.tau_max = np.array([m.jnt_actfrcrange[m.joint(n).id][1] for n in ARM_JOINTS])

        def numeric(name: str) -> float:
            return float(m.numeric(f"velocity_limit:{name}").data[0])

        self.qdot_max = np.array([numeric(n) for n in ARM_JOINTS])
        self._qdot_lo = -self.qdot_max
        self.base_limits = np.array([numeric("base_x"), numeric("base_yaw")])
        self._ee_site = int(m.site("ee").id)
        self._ft_site = int(m.site("ft").id)
        self._base_site = int(m.site("base_center").id)
        self._plug_body = int(m.body("plug").id)
        self._gripper_body = int(m.body("gripper").id)
        self._plug_qpos = int(m.joint("plug_free").qposadr[0])
        self._plug_dof = int(m.joint("plug_free").dofadr[0])
        self._eq_hold = int(m.equality("gripper_hold").id)
        self._eq_ret = int(m.equality("retention").id)
        self._head_geom = int(m.geom("plug_head").id)
        self._floor_geom = int(m.geom("floor").id)
        self._plug_geoms = np.array([int(m.geom(g).id) for g in PLUG_COLLISION_GEOMS])
        board_body = int(m.body("board").id)
        self._board_geoms = np.array([g for g in range(m.ngeom) if m.geom_bodyid[g] == board_body])
        self._board_body = board_body
        fs = m.sensor("ft_force")
        ts = m.sensor("ft_torque")
        self._ft_force_adr = int(m.sensor_adr[fs.id])
        self._ft_torque_adr = int(m.sensor_adr[ts.id])
        self._m_gripper = float(m.body_mass[self._gripper_body])
        self._m_plug = float(m.body_mass[self._plug_body])
        self._m_tool = self._m_gripper + self._m_plug
        self._gravity = np.array(m.opt.gravity)
        T = self.scene.T_world_board
        self._R_board = np.ascontiguousarray(T[:3, :3])
        self._p_board = np.ascontiguousarray(T[:3, 3])
        self._z_board = self._R_board[:, 2].copy()
        self._z_board_t = tuple(float(v) for v in self._z_board)
        self._depth0 = float(self._p_board @ self._z_board)
        self._holes_x = self.scene.hole_centers_board[:, 0].copy()
        self._hole_r = self.scene.config.hole_radius
        # views into the MjData buffers the hot path reads and writes (stable for the data's lifetime)
        d = self.data
        self._v_q = d.qpos[self._arm_q]
        self._v_qd = d.qvel[self._arm_v]
        self._v_tau_con = d.qfrc_constraint[self._arm_v]
        self._v_tau_act = d.qfrc_actuator[self._arm_v]
        self._v_tau_grav = d.qfrc_gravcomp[self._arm_v]
        self._v_ctrl_p = d.ctrl[self._act_p]
        self._v_ctrl_v = d.ctrl[self._act_v]
        self._v_plug_pos = d.xpos[self._plug_body]
        self._v_plug_vel = d.qvel[self._plug_dof:self._plug_dof + 3]
        self._v_plug_force = d.xfrc_applied[self._plug_body, :3]
        self._v_ft_z = d.site_xmat[self._ft_site][2::3]
        self._v_sensordata = d.sensordata
        self._v_plug_com = d.xipos[self._plug_body]
        self._v_ee_pos = d.site_xpos[self._ee_site]
        self._v_ee_R = d.site_xmat[self._ee_site].reshape(3, 3)
        self._w_plug = tuple(float(g) * self._m_plug for g in m.opt.gravity)
        self._g_tool = tuple(float(g) * self._m_tool for g in m.opt.gravity)
        self._w_plug_v = np.array(self._w_plug)
        self._arm_v0 = self._arm_v.start if isinstance(self._arm_v, slice) else None
        self._w = np.zeros(6)
        # preallocated work arrays
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))
        self._J = np.zeros((6, 7))
        self._L = np.zeros((6, 6))

    def reset(self, base_pose: tuple[float, float, float] = (0.0, 0.0, 0.0), arm_q: np.ndarray | None = None,
              pan_tilt: tuple[float, float] = (0.0, 0.0)) -> None:
        """Restart the run at t = 0 from the given state with fresh random streams (same seed: same run)."""
        m, d = self.model, self.data
        cfg = self.config
        m.opt.disableflags = self._disableflags0
        mujoco.mj_resetData(m, d)
        m.geom_pos[self._tag_geoms[BOARD_TAG.tag_id]] = self._tag_pos0
        self._occluded = False
        base = np.asarray(base_pose, dtype=float)
        if base.shape != (3,) or not np.all(np.isfinite(base)):
            raise TargetError(f"base_pose must be finite (x, y, yaw); got {base_pose}")
        q_arm = np.zeros(7) if arm_q is None else np.asarray(arm_q, dtype=float)
        if q_arm.shape != (7,) or not np.all(np.isfinite(q_arm)):
            raise TargetError(f"arm_q must be 7 finite joint angles; got {arm_q}")
        if np.any(q_arm < self._q_lo) or np.any(q_arm > self._q_hi):
            raise TargetError(f"arm_q {np.round(q_arm, 3)} is outside the joint ranges {self._q_lo} .. {self._q_hi}")
        d.qpos[self._base_q] = base
        d.qpos[self._arm_q] = q_arm
        pt = np.clip(np.asarray(pan_tilt, dtype=float), self._ptu_lo, self._ptu_hi)
        d.qpos[self._ptu_q] = pt
        mujoco.mj_kinematics(m, d)
        # the plug in the gripper, its tip (body origin) on the ee site
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, d.site_xmat[self._ee_site])
        d.qpos[self._plug_qpos:self._plug_qpos + 3] = d.site_xpos[self._ee_site]
        d.qpos[self._plug_qpos + 3:self._plug_qpos + 7] = quat
        d.eq_active[self._eq_hold] = 1
        d.eq_active[self._eq_ret] = 0
        # servo state
        self._q_ref = q_arm.copy()
        self._qd_cmd = np.zeros(7)
        self._base_cmd = [0.0, 0.0]       # requested (v, omega)
        self._base_vel = [0.0, 0.0]       # rate-limited (v, omega) fed to the actuators
        self._base_accel_step = (cfg.base_accel[0] * cfg.control_period, cfg.base_accel[1] * cfg.control_period)
        self._ptu_target = [float(pt[0]), float(pt[1])]
        self._ptu_ref = [float(pt[0]), float(pt[1])]
        d.ctrl[self._act_p] = q_arm
        d.ctrl[self._act_v] = 0.0
        d.ctrl[self._act_base] = 0.0
        d.ctrl[self._act_ptu] = pt
        mujoco.mj_forward(m, d)
        # random streams
        (self._rng_joints, self._rng_odom, self._rng_ptu, self._rng_cam, self._rng_drop,
         self._rng_cmd, self._rng_tags) = _rng_streams(self.seed, 7)    # one added last leaves the others as they were
        self._projector: TagProjector | None = None      # the projection mode, made on its first frame
        # timing and state
        self._tick = 0
        self._commands: collections.deque = collections.deque()
        self._halted = False
        self._hb_armed = False
        self._hb_last = 0.0
        self._held = True
        self._retained = False
        self._inserted_hole: str | None = None
        self.events: list[tuple[float, str, str]] = []
        self._max_penetration = 0.0
        self._max_floor_penetration = 0.0
        self._max_plug_speed = 0.0
        self._fin_active = False
        # sensors
        self.sample_counts = dict.fromkeys(SENSORS, 0)
        self.drop_counts = dict.fromkeys(SENSORS, 0)
        a = 1.0 - math.exp(-2.0 * math.pi * cfg.force_cutoff * cfg.control_period)
        self._lpf_alpha = a
        self._tau_noise = np.asarray(cfg.torque_noise, dtype=float)
        self._tau_f = np.array(d.qfrc_constraint[self._arm_v])
        self._odom_bias = np.zeros(3)
        self._odom_period_ticks = max(1, int(round(1.0 / (cfg.odometry_rate * cfg.control_period))))
        self._ptu_period_ticks = max(1, int(round(1.0 / (cfg.pan_tilt_rate * cfg.control_period))))
        self._cam_period = 1.0 / cfg.camera_rate
        # standard normal draws for joint positions, joint velocities and external torques, one row per tick
        self._noise_block = np.zeros((_NOISE_BLOCK, 21))
        self._noise_row = _NOISE_BLOCK
        self._noise_scale = np.concatenate([np.full(7, cfg.joint_position_noise),
                                            np.full(7, cfg.joint_velocity_noise), self._tau_noise])
        self._q_meas = q_arm.copy()
        self._qd_meas = np.zeros(7)
        self._tau_meas = self._servo_total_torque()
        self._tau_ext_meas = self._tau_f.copy()
        self._wrench_cache: tuple[int, str, np.ndarray] | None = None
        self._odom = (float(base[0]), float(base[1]), float(base[2]), 0.0)
        self._sample_odometry(force=True)
        self._ptu_meas = (float(pt[0]), float(pt[1]))
        self._images: tuple[np.ndarray, np.ndarray] | None = None
        self._image_stamp = -np.inf
        self._corners: tuple[dict[int, np.ndarray], dict[int, np.ndarray]] | None = None
        self._corners_stamp = -np.inf

    # ------------------------------------------------------------------ interface: reads
    def time(self) -> float:
        return float(self.data.time)

    def arm_positions(self) -> np.ndarray:
        return self._q_meas.copy()

    def arm_velocities(self) -> np.ndarray:
        return self._qd_meas.copy()

    def arm_torques(self) -> np.ndarray:
        return self._tau_meas.copy()

    def external_torques(self) -> np.ndarray:
        return self._tau_ext_meas.copy()

    def ee_wrench(self, frame: str = "ee") -> np.ndarray:
        c = self._wrench_cache
        if c is not None and c[0] == self._tick and c[1] == frame:
            return c[2].copy()
        w = self._wrench_from_torques(self._tau_ext_meas, frame)
        if self.faults.force_spikes:
            t = self.time()
            for t0, t1, fx, fy, fz in self.faults.force_spikes:
                if t0 <= t < t1:                    # a spurious reading, in the ee's axes
                    f = np.array([fx, fy, fz])
                    w[:3] += f if frame == "ee" else self._frame_rotation(frame, True).T @ \
                        self._frame_rotation("ee", True) @ f
        self._wrench_cache = (self._tick, frame, w)
        return w.copy()

    def base_odometry(self) -> tuple[float, float, float, float]:
        return self._odom

    def pan_tilt(self) -> tuple[float, float]:
        return self._ptu_meas

    def arm_halted(self) -> bool:
        return self._halted

    def camera_images(self) -> tuple[np.ndarray, np.ndarray]:
        """(left, right) uint8 (768, 1024, 3), rendered on demand at up to ``camera_rate``: a call within one frame
        period of the last frame returns that frame again (:attr:`camera_stamp` says when it was taken). Rendered by
        :class:`wbc.sim.cameras.StereoCameras` (one GL context per camera, kept) and degraded by
        ``config.camera_degradation`` with noise from the plant's camera stream."""
        t = self.time()
        if self._images is not None and t < self._image_stamp + self._cam_period - 1e-9:
            return self._images
        if self._images is not None and self._drop("camera"):
            return self._images
        self._images = self._cameras.capture(self.data, rng=self._rng_cam)
        self._image_stamp = t
        self.sample_counts["camera"] += 1
        return self._images

    def camera_tag_corners(self) -> tuple[dict[int, np.ndarray], dict[int, np.ndarray]]:
        """(left, right) {tag id: (4, 2) corners [px]} of the stereo pair's latest frame by the projection mode, the
        plant's stand-in for rendering plus detection (:class:`wbc.sim.TagProjector`: the true corners through the
        camera model, with the noise and dropout fitted to the rendered pipeline). Same rate and dropped frames as
        :meth:`camera_images` (:attr:`camera_corners_stamp` says when the frame was taken). A tag is not seen by a
        camera when any of its corners is hidden from it by other geometry (a ray from the camera to the corner,
        ``mj_ray``, hits something else first): the arm in front of the board tag, the board behind the wrist tag."""
        t = self.time()
        if self._corners is not None and t < self._corners_stamp + self._cam_period - 1e-9:
            return self._corners
        if self._corners is not None and self._drop("camera"):
            return self._corners
        if self._projector is None:
            self._projector = TagProjector(self.camera_model, self._rng_tags)
        truth = self.truth
        T_world_left = truth.camera_pose("left")
        T_left_world = np.linalg.inv(T_world_left)
        tags = (BOARD_TAG, WRIST_TAG)
        T_world_tag = {tag.tag_id: truth.site_pose(tag.name) for tag in tags}
        left, right = self._projector.observe({i: T_left_world @ T for i, T in T_world_tag.items()},
                                              {tag.tag_id: tag.black_size for tag in tags})
        T_world_right = truth.camera_pose("right")
        for tag in tags:
            corners_world = (T_world_tag[tag.tag_id] @ np.c_[tag_corners(tag.black_size), np.ones(4)].T)[:3].T
            for seen, T_wc in ((left, T_world_left), (right, T_world_right)):
                if tag.tag_id in seen and self._hidden(T_wc[:3, 3], corners_world, self._tag_geoms[tag.tag_id]):
                    del seen[tag.tag_id]
        if self._occluded:
            left.pop(BOARD_TAG.tag_id, None)
            right.pop(BOARD_TAG.tag_id, None)
        self._corners = (left, right)
        self._corners_stamp = t
        self.sample_counts["camera"] += 1
        return self._corners

    @property
    def camera_corners_stamp(self) -> float:
        """Time [s] of the latest projection-mode frame (-inf before the first)."""
        return self._corners_stamp

    def _hidden(self, eye: np.ndarray, points: np.ndarray, own_geom: int, data: mujoco.MjData | None = None) -> bool:
        """Whether any of ``points`` (world) is hidden from ``eye`` by a geom other than ``own_geom`` (the tag's), in
        ``data`` (default: the plant's own). A ray that meets the tag's own geom first goes on through it (the tag is
        a thin plate: what lies behind it still hides a point behind it)."""
        data = self.data if data is None else data
        geomid = np.zeros(1, dtype=np.int32)
        for p in points:
            ray = p - eye
            dist = float(np.linalg.norm(ray))
            u = ray / dist
            start, travelled = np.array(eye, dtype=float), 0.0
            for _ in range(4):
                hit = mujoco.mj_ray(self.model, data, start, u, self._ray_groups, 1, self._head_body, geomid)
                if hit < 0.0 or travelled + hit >= dist - 2e-3:
                    break
                if int(geomid[0]) != own_geom:
                    return True
                step = hit + 1e-3                   # through the plate (0.3 mm thick)
                start = start + step * u
                travelled += step
        return False

    @property
    def camera_stamp(self) -> float:
        """Time [s] the latest stereo frame was taken (-inf before the first)."""
        return self._image_stamp

    @property
    def camera_model(self) -> StereoCameraModel:
        """The stereo pair's nominal :class:`wbc.sim.cameras.StereoCameraModel` (intrinsics and T_left_right, from
        the description's cameras): what the robot side builds its calibration from, not ground truth
        (:meth:`GroundTruth.camera_pose` is)."""
        return self._cameras.camera_model

    @property
    def cameras(self) -> StereoCameras:
        """The simulation's stereo pair (renderers, degradation); sim side, not part of the robot interface."""
        return self._cameras

    def camera_intrinsics(self, camera: str = "left") -> np.ndarray:
        """(3, 3) OpenCV camera matrix of ``camera`` (principal point at (W/2 - 0.5, H/2 - 0.5), NOTES)."""
        return camera_intrinsics(self.model, camera)

    # ------------------------------------------------------------------ interface: writes
    def command_arm_velocity(self, qdot: np.ndarray) -> None:
        qdot = np.array(qdot, dtype=float)
        if qdot.shape != (7,) or not _k.clip_finite(qdot, self._qdot_lo, self.qdot_max):
            raise TargetError(f"qdot must be 7 finite joint velocities [rad/s]; got {qdot!r}")
        self._send("arm", qdot)

    def command_base(self, v: float, omega: float) -> None:
        cmd = np.array([v, omega], dtype=float)
        if not np.all(np.isfinite(cmd)):
            raise TargetError(f"base command must be finite (v, omega); got {(v, omega)}")
        self._send("base", np.clip(cmd, -self.base_limits, self.base_limits))

    def command_pan_tilt(self, pan: float, tilt: float) -> None:
        cmd = np.array([pan, tilt], dtype=float)
        if not np.all(np.isfinite(cmd)):
            raise TargetError(f"pan-tilt command must be finite; got {(pan, tilt)}")
        self._send("pan_tilt", np.clip(cmd, self._ptu_lo, self._ptu_hi))

    def release_gripper(self) -> None:
        self._send("release", None)

    def heartbeat(self) -> None:
        t = self.time()
        for window in self.faults.windows("heartbeat"):
            if window[0] <= t < window[1]:
                return
        self._hb_armed = True
        self._hb_last = t

    def clear_halt(self) -> None:
        if self._halted:
            self._halted = False
            self._hb_last = self.time()
            self._q_ref[:] = self.data.qpos[self._arm_q]
            self._qd_cmd[:] = 0.0
            self.events.append((self.time(), "halt_cleared", ""))

    # ------------------------------------------------------------------ stepping
    def step(self) -> None:
        m, d, cfg = self.model, self.data, self.config
        dt = cfg.control_period
        self._tick += 1
        if self._commands:
            self._deliver_commands()
        if self._hb_armed and not self._halted and d.time - self._hb_last > cfg.heartbeat_timeout:
            self._halted = True
            self._q_ref[:] = d.qpos[self._arm_q]
            self._qd_cmd[:] = 0.0
            self.events.append((self.time(), "arm_halted", f"no heartbeat for {d.time - self._hb_last:.3f} s"))
        # arm servo reference: q_ref += qdot_cmd dt within the joint ranges
        _k.servo_reference(self._q_ref, self._qd_cmd, dt, self._q_lo, self._q_hi, self._v_ctrl_p, self._v_ctrl_v)
        # base: (v, omega) rate-limited into the body-frame velocity actuators (forward, lateral = 0, turn)
        bv = self._base_vel
        if bv != self._base_cmd:
            a_v, a_w = self._base_accel_step
            v = bv[0] + min(a_v, max(-a_v, self._base_cmd[0] - bv[0]))
            w = bv[1] + min(a_w, max(-a_w, self._base_cmd[1] - bv[1]))
            self._base_vel = bv = [v, w]
            d.ctrl[self._act_base] = (v, 0.0, w)
        # pan-tilt reference at the unit's speed
        r = self._ptu_ref
        if r != self._ptu_target:
            lim = cfg.pan_tilt_speed * dt
            self._ptu_ref = r = [r[k] + min(lim, max(-lim, self._ptu_target[k] - r[k])) for k in (0, 1)]
            d.ctrl[self._act_ptu] = r
        # the fins' detent force is set once per period (its stiffness, 7 N/mm against the arm's reflected mass,
        # is slow next to the 500 Hz update)
        self._apply_fins()
        if self.faults.tag_occlusions:
            self._update_occlusion()
        mujoco.mj_step(m, d, self._n_sub)
        self._plug_events()
        self._sample_sensors()

    def run(self, seconds: float) -> None:
        """Step for ``seconds`` [s] of simulated time with the commands as they are (a convenience for scripts)."""
        for _ in range(int(round(seconds / self.control_period))):
            self.step()

    # ------------------------------------------------------------------ internals: commands and faults
    def _update_occlusion(self) -> None:
        """Hide the board tag while an occlusion window is on (an occluder in front of it): its geom moves 3 cm
        behind the printed face, into the panel, so that neither the renderer nor the projection mode's rays see
        it; restored when the window ends."""
        t = self.time()
        on = any(t0 <= t < t1 for t0, t1 in self.faults.tag_occlusions)
        if on != self._occluded:
            g = self._tag_geoms[BOARD_TAG.tag_id]
            self.model.geom_pos[g] = self._tag_pos0 - (0.03 * self._z_board_local if on else 0.0)
            self._occluded = on
            self.events.append((t, "tag_occluded" if on else "tag_visible", BOARD_TAG.name))

    def _send(self, kind: str, value) -> None:
        f = self.faults
        if f.command_loss_prob > 0.0 and self._rng_cmd.random() < f.command_loss_prob:
            self.events.append((self.time(), "command_lost", kind))
            return
        self._commands.append((self._tick + 1 + int(f.command_delay_ticks), kind, value))

    def _deliver_commands(self) -> None:
        q = self._commands
        while q and q[0][0] <= self._tick:
            _, kind, value = q.popleft()
            if kind == "arm":
                if not self._halted:
                    self._qd_cmd[:] = value
            elif kind == "base":
                self._base_cmd = [float(value[0]), float(value[1])]
            elif kind == "pan_tilt":
                self._ptu_target = [float(value[0]), float(value[1])]
            elif kind == "release":
                self._release("commanded")

    def _drop(self, sensor: str) -> bool:
        f = self.faults
        if f.sensor_drop_prob > 0.0 and sensor in f.drop_sensors and self._rng_drop.random() < f.sensor_drop_prob:
            self.drop_counts[sensor] += 1
            return True
        return False

    # ------------------------------------------------------------------ internals: plug
    def _tip_in_board(self) -> tuple[np.ndarray, float, int, float]:
        """Tip position in board coordinates, its depth [m], nearest hole index and lateral distance to it [m]."""
        p = (self.data.xpos[self._plug_body] - self._p_board) @ self._R_board
        k = int(np.argmin(np.abs(self._holes_x - p[0])))
        lateral = math.hypot(p[0] - self._holes_x[k], p[1])
        return p, -p[2], k, lateral

    def _tip_depth(self) -> float:
        """Depth of the plug's tip beyond the board's front surface [m] (negative in front of it)."""
        x, y, z = self._v_plug_pos.tolist()
        return self._depth0 - (x * self._z_board_t[0] + y * self._z_board_t[1] + z * self._z_board_t[2])

    def _apply_fins(self) -> None:
        cfg = self.config
        f = 0.0
        depth = self._tip_depth()
        if cfg.fin_band[0] < depth < cfg.fin_band[1] + 0.001:
            _, depth, _, lateral = self._tip_in_board()
            if lateral < self._hole_r:
                if depth < cfg.fin_band[1]:
                    f = cfg.fin_force * min(1.0, (depth - cfg.fin_band[0]) / cfg.fin_ramp)
                else:
                    f = cfg.fin_force * (cfg.fin_band[1] + 0.001 - depth) / 0.001
        if f > 0.0:
            np.multiply(self._z_board, f, out=self._v_plug_force)
            self._fin_active = True
        elif self._fin_active:
            self._v_plug_force[:] = 0.0
            self._fin_active = False

    def _release(self, why: str) -> None:
        if self._held:
            self._held = False
            self.data.eq_active[self._eq_hold] = 0
            self.events.append((self.time(), "gripper_released", why))

    def _plug_events(self) -> None:
        d = self.data
        ncon = d.ncon
        if ncon:
            con = d.contact
            dist = con.dist[:ncon]
            pen = -min(dist.tolist())
            if self._v_plug_pos[2] > 0.1:
                # only a plug lying about can touch the floor: every contact is a board contact
                if pen > self._max_penetration:
                    self._max_penetration = pen
            elif pen > self._max_penetration or pen > self._max_floor_penetration:
                # sort floor contacts (the dropped plug) from the others
                on_floor = (con.geom[:ncon] == self._floor_geom).any(axis=1)
                if not on_floor.all():
                    self._max_penetration = max(self._max_penetration, -float(dist[~on_floor].min()))
                if on_floor.any():
                    self._max_floor_penetration = max(self._max_floor_penetration, -float(dist[on_floor].min()))
        if ncon or not self._held:
            # the plug's speed only matters where something could fling it: in contact, or free
            speed = math.hypot(*self._v_plug_vel.tolist())
            if speed > self._max_plug_speed:
                self._max_plug_speed = speed
        if not self._retained and ncon and self._tip_depth() > self.config.retention_depth:
            _, depth, k, lateral = self._tip_in_board()
            if lateral < self._hole_r:
                geoms = d.contact.geom[:ncon]
                if np.any(geoms == self._head_geom):
                    self._switch_on_retention(HOLES[k])
        if self._held and (ncon or self._retained or self._fin_active):
            # (nothing but contact, the fins or the retention weld can pull on the held plug)
            pull = self._pull()
            if pull > self.config.release_force:
                self._release(f"pulled with {pull:.1f} N")

    def _pull(self) -> float:
        """True pull on the held plug along the gripper axis [N]: the wrist sensor's force along the ee's z (the ft
        site has the ee's axes) with the tool's weight removed (the z component of :meth:`GroundTruth.wrench`)."""
        gx, gy, gz = self._g_tool
        zx, zy, zz = self._v_ft_z.tolist()
        return -float(self._v_sensordata[self._ft_force_adr + 2]) - (gx * zx + gy * zy + gz * zz)

    def _switch_on_retention(self, hole: str) -> None:
        m, d = self.model, self.data
        # relative pose of the plug (body2) in the board (body1)
        R_b = self._R_board
        p_rel = R_b.T @ (d.xpos[self._plug_body] - self._p_board)
        R_rel = R_b.T @ d.xmat[self._plug_body].reshape(3, 3)
        q_rel = np.zeros(4)
        mujoco.mju_mat2Quat(q_rel, R_rel.ravel())
        data = m.eq_data[self._eq_ret]
        data[0:3] = 0.0
        data[3:6] = p_rel
        data[6:10] = q_rel
        data[10] = 1.0
        d.eq_active[self._eq_ret] = 1
        # from now on the weld carries every force between plug and board; the plug's contacts (up to 60 of them with
        # the head on the ring) would only cost time, and nothing else in the task touches anything, so contact is
        # switched off until the next reset
        m.opt.disableflags = self._disableflags0 | int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        self._retained = True
        self._inserted_hole = hole
        self.events.append((self.time(), "plug_retained", hole))

    # ------------------------------------------------------------------ internals: sensors
    def _servo_total_torque(self) -> np.ndarray:
        d = self.data
        return np.array(d.qfrc_actuator[self._arm_v] + d.qfrc_gravcomp[self._arm_v])

    def _sample_sensors(self) -> None:
        # one draw of this tick's joint and torque noise (the same whether or not samples get through), taken from
        # a block drawn ahead (the same numbers, in the same order, as one draw per tick)
        k = self._noise_row
        if k == _NOISE_BLOCK:
            self._rng_joints.standard_normal(out=self._noise_block)
            k = 0
        self._noise_row = k + 1
        # external torques: filtered every tick (the estimator runs at 500 Hz whether or not a sample is read)
        dropping = self.faults.sensor_drop_prob > 0.0
        take_torques = not (dropping and self._drop("torques"))
        take_joints = not (dropping and self._drop("joints"))
        _k.sample_arm(self._noise_block[k], self._noise_scale, self._v_q, self._v_qd, self._v_tau_con,
                      self._v_tau_act, self._v_tau_grav, self._tau_f, self._lpf_alpha, self._q_meas, self._qd_meas,
                      self._tau_meas, self._tau_ext_meas, take_torques, take_joints)
        counts = self.sample_counts
        if take_torques:
            counts["torques"] += 1
        if take_joints:
            counts["joints"] += 1
        tick = self._tick
        if tick % self._ptu_period_ticks == 0 and not (dropping and self._drop("pan_tilt")):
            e = self._rng_ptu.standard_normal(2) * self.config.pan_tilt_noise
            pt = self.data.qpos[self._ptu_q]
            self._ptu_meas = (float(pt[0] + e[0]), float(pt[1] + e[1]))
            counts["pan_tilt"] += 1
        if tick % self._odom_period_ticks == 0:
            self._sample_odometry()

    def _sample_odometry(self, force: bool = False) -> None:
        cfg = self.config
        # the bias walks whether or not the sample gets through
        self._odom_bias += np.asarray(cfg.odometry_drift) * self._rng_odom.standard_normal(3)
        noise = np.asarray(cfg.odometry_noise) * self._rng_odom.standard_normal(3)
        if not force and self._drop("odometry"):
            return
        x, y, yaw = self.data.qpos[self._base_q] + self._odom_bias + noise
        self._odom = (float(x), float(y), float(yaw), self.time())
        self.sample_counts["odometry"] += 1

    def _wrench_from_torques(self, tau_ext: np.ndarray, frame: str) -> np.ndarray:
        m, d = self.model, self.data
        mujoco.mj_jacSite(m, d, self._jacp, self._jacr, self._ee_site)
        if frame == "ee" and self._arm_v0 is not None:
            out = np.empty(6)
            _k.wrench_from_torques(self._jacp, self._jacr, self._arm_v0, tau_ext, self._held, self._w_plug_v,
                                   self._v_plug_com, self._v_ee_pos, self._v_ee_R, self._J, self._L, self._w, out)
            return out
        J = self._J
        J[:3] = self._jacp[:, self._arm_v]
        J[3:] = self._jacr[:, self._arm_v]
        L = self._L
        np.matmul(J, J.T, out=L)
        mujoco.mju_cholFactor(L, 1e-8)       # pivots clamped: no blow-up at a singularity
        w = self._w
        mujoco.mju_cholSolve(w, L, J @ tau_ext)
        if self._held:
            # the held plug's weight is a known payload: remove its wrench (m g at its centre of mass) about the ee
            gx, gy, gz = self._w_plug
            ax, ay, az = (self._v_plug_com - self._v_ee_pos).tolist()
            w -= (gx, gy, gz, ay * gz - az * gy, az * gx - ax * gz, ax * gy - ay * gx)
        return self._rotate_wrench(w, frame, estimated=True)

    def _frame_rotation(self, frame: str, estimated: bool) -> np.ndarray:
        """R_world_frame for a named frame: 'world', 'base', 'ee' or any site."""
        d = self.data
        if frame == "world":
            if not estimated:
                return np.eye(3)
            # the robot knows the world only through its odometry: rotate the base-frame wrench by its yaw
            R_wb = d.site_xmat[self._base_site].reshape(3, 3)
            yaw = self._odom[2]
            c, s = math.cos(yaw), math.sin(yaw)
            Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            # out = R^T w_world with R^T = Rz(yaw_odom) R_world_base^T: base-frame wrench rotated by the odometry yaw
            return R_wb @ Rz.T
        if frame == "base":
            return d.site_xmat[self._base_site].reshape(3, 3)
        try:
            sid = self.model.site(frame).id
        except KeyError:
            names = ["world", "base"] + [self.model.site(i).name for i in range(self.model.nsite)]
            raise ConfigError(f"unknown frame {frame!r}; valid frames: {', '.join(names)}") from None
        return d.site_xmat[sid].reshape(3, 3)

    def _rotate_wrench(self, w_world: np.ndarray, frame: str, estimated: bool) -> np.ndarray:
        R = self._v_ee_R if frame == "ee" else self._frame_rotation(frame, estimated)
        return (w_world.reshape(2, 3) @ R).ravel()

    # ------------------------------------------------------------------ cameras
    def close(self) -> None:
        """Free the cameras' GL contexts (if any were made; a later :meth:`camera_images` makes new ones)."""
        self._cameras.close()
