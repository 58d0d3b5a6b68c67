"""Ground truth of a :class:`wbc.sim.Plant` (``plant.truth``), for tests, verdicts and reports: never part of the
robot interface, so a controller, a move or a strategy must not read it."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from wbc.sim.scene import HOLES

from wbc.errors import ConfigError

if TYPE_CHECKING:
    from wbc.sim.plant import Plant


@dataclass
class PlugState:
    """Ground truth about the plug: ``held`` by the gripper, ``inserted`` (retention weld on; ``inserted_hole`` names
    the hole), ``dropped`` (neither), ``hole`` the tip is inside now (or None), ``depth`` of the tip beyond the board's
    front surface [m] (negative in front of it), ``lateral`` distance of the tip from the nearest hole's axis [m]."""

    held: bool
    inserted: bool
    dropped: bool
    inserted_hole: str | None
    hole: str | None
    depth: float
    lateral: float


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors (numpy.cross is slow on small arrays)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


class GroundTruth:
    """Ground truth of a :class:`Plant` for tests and reports (``plant.truth``). Not part of the robot interface: a
    controller must not read it."""

    def __init__(self, plant: Plant) -> None:
        self._p = plant

    def ee_pose(self) -> np.ndarray:
        """(4, 4) true T_world_ee."""
        d = self._p.data
        T = np.eye(4)
        T[:3, :3] = d.site_xmat[self._p._ee_site].reshape(3, 3)
        T[:3, 3] = d.site_xpos[self._p._ee_site]
        return T

    def site_pose(self, name: str) -> np.ndarray:
        """(4, 4) true world pose of any site (e.g. 'board_tag', 'wrist_tag', 'hole_target', 'ft')."""
        p = self._p
        try:
            sid = p.model.site(name).id
        except KeyError:
            raise ConfigError(f"unknown site {name!r}") from None
        T = np.eye(4)
        T[:3, :3] = p.data.site_xmat[sid].reshape(3, 3)
        T[:3, 3] = p.data.site_xpos[sid]
        return T

    def camera_pose(self, camera: str = "left") -> np.ndarray:
        """(4, 4) true T_world_camera in OpenCV axes (x right, y down, z forward): MuJoCo's xmat @ diag(1, -1, -1)."""
        p = self._p
        cid = p.model.camera(camera).id
        T = np.eye(4)
        T[:3, :3] = p.data.cam_xmat[cid].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
        T[:3, 3] = p.data.cam_xpos[cid]
        return T

    def base_pose(self) -> np.ndarray:
        """(3,) true (x, y, yaw) of the base."""
        return np.array(self._p.data.qpos[self._p._base_q])

    def base_velocity_body(self) -> np.ndarray:
        """(3,) true (forward [m/s], lateral [m/s], yaw rate [rad/s]) of the base in its own frame."""
        d = self._p.data
        yaw = d.qpos[self._p._base_q[2]]
        xd, yd, wd = d.qvel[0:3]
        c, s = math.cos(yaw), math.sin(yaw)
        return np.array([c * xd + s * yd, -s * xd + c * yd, wd])

    def arm_positions(self) -> np.ndarray:
        return np.array(self._p.data.qpos[self._p._arm_q])

    def arm_velocities(self) -> np.ndarray:
        return np.array(self._p.data.qvel[self._p._arm_v])

    def arm_reference(self) -> np.ndarray:
        """(7,) the servo's joint reference q_ref [rad]."""
        return self._p._q_ref.copy()

    def servo_torques(self) -> np.ndarray:
        """(7,) the joint servo's feedback torque [Nm], the part clamped to the torque limits (no gravity term)."""
        return np.array(self._p.data.qfrc_actuator[self._p._arm_v])

    def external_torques(self) -> np.ndarray:
        """(7,) noiseless, unfiltered external joint torques [Nm] (qfrc_constraint on the arm's joints)."""
        return np.array(self._p.data.qfrc_constraint[self._p._arm_v])

    def wrench(self, frame: str = "ee") -> np.ndarray:
        """(6,) true wrench [N, Nm] of the environment on the tool at the ee origin, from the wrist force/torque sensor
        (site 'ft', between flange and gripper) with the tool's weight (gripper, and plug while held) removed, in the
        axes of ``frame``. Same sign convention as :meth:`Plant.ee_wrench`."""
        p = self._p
        d = p.data
        R_ft = d.site_xmat[p._ft_site].reshape(3, 3)
        # the sensor gives the force and torque the gripper receives from the flange, in the ft site's axes
        f_s = R_ft @ d.sensordata[p._ft_force_adr:p._ft_force_adr + 3]
        t_s = R_ft @ d.sensordata[p._ft_torque_adr:p._ft_torque_adr + 3]
        # tool in static balance: flange force + environment force + tool weight = 0
        w_g = p._m_gripper * p._gravity
        c_g = d.xipos[p._gripper_body]
        o = d.site_xpos[p._ft_site]
        f_env = -f_s - w_g
        t_env_o = -t_s - _cross(c_g - o, w_g)
        if p._held:
            w_p = p._m_plug * p._gravity
            f_env -= w_p
            t_env_o -= _cross(d.xipos[p._plug_body] - o, w_p)
        # moment about the ee origin
        e = d.site_xpos[p._ee_site]
        t_env_e = t_env_o + _cross(o - e, f_env)
        return p._rotate_wrench(np.concatenate([f_env, t_env_e]), frame, estimated=False)

    def plug_state(self) -> PlugState:
        p = self._p
        _, depth, k, lateral = p._tip_in_board()
        inside = HOLES[k] if (lateral < p._hole_r and depth > 0.0) else None
        return PlugState(held=p._held, inserted=p._retained, dropped=not (p._held or p._retained),
                         inserted_hole=p._inserted_hole, hole=inside, depth=float(depth), lateral=float(lateral))

    @property
    def max_penetration(self) -> float:
        """Deepest penetration [m] of any contact other than with the floor (the plug on the board, the base on the
        board) seen at the end of any control period since the reset."""
        return self._p._max_penetration

    @property
    def max_floor_penetration(self) -> float:
        """Deepest penetration [m] of a contact with the floor (a dropped plug landing) since the reset."""
        return self._p._max_floor_penetration

    @property
    def max_plug_speed(self) -> float:
        """Fastest plug speed [m/s] seen at the end of any control period since the reset."""
        return self._p._max_plug_speed

    def board_pose(self) -> np.ndarray:
        """(4, 4) T_world_board."""
        return self._p.scene.T_world_board.copy()

    def hole_pose(self, name: str = "target") -> np.ndarray:
        """(4, 4) T_world_hole (board axes, on the front surface)."""
        return self._p.scene.hole_pose(name)

    def board_tag_view(self, pan_step: float = 0.05) -> tuple[float, float] | None:
        """(pan, tilt) [rad] from which both cameras would see the whole board tag (in front of them, facing them,
        inside the images, no corner hidden by other geometry) with the robot as it stands now, or None if no head
        angle does: a sweep of the pan range in ``pan_step`` with the tilt that levels the pair's axis on the tag.
        For choosing start poses ("the board tag is visible from here", SPEC 10); the run's state is not touched."""
        import mujoco
        from wbc.sim.tag_projection import TagProjector
        from wbc.sim.tags import BOARD_TAG, tag_corners

        p = self._p
        m = p.model
        d = mujoco.MjData(m)
        d.qpos[:] = p.data.qpos
        proj = TagProjector(p.camera_model, np.random.default_rng(0))
        corners_tag = np.c_[tag_corners(BOARD_TAG.black_size), np.ones(4)].T
        lo, hi = p._ptu_lo, p._ptu_hi
        pan_adr, tilt_adr = (int(a) for a in p._ptu_q)
        cam = m.camera("left").id
        best = None
        for pan in np.arange(lo[0], hi[0] + 1e-9, pan_step):
            d.qpos[pan_adr], d.qpos[tilt_adr] = pan, 0.0
            mujoco.mj_forward(m, d)
            tag = int(m.site(BOARD_TAG.name).id)
            p_tag = d.site_xpos[tag]
            eye = d.cam_xpos[cam]
            tilt = float(np.clip(math.atan2(eye[2] - p_tag[2], math.hypot(*(p_tag[:2] - eye[:2]))), lo[1], hi[1]))
            d.qpos[tilt_adr] = tilt
            mujoco.mj_forward(m, d)
            T_tag = np.eye(4)
            T_tag[:3, :3] = d.site_xmat[tag].reshape(3, 3)
            T_tag[:3, 3] = d.site_xpos[tag]
            T_wl = np.eye(4)
            T_wl[:3, :3] = d.cam_xmat[cam].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
            T_wl[:3, 3] = d.cam_xpos[cam]
            left, right = proj.project({BOARD_TAG.tag_id: np.linalg.inv(T_wl) @ T_tag},
                                       {BOARD_TAG.tag_id: BOARD_TAG.black_size})
            if BOARD_TAG.tag_id not in left or BOARD_TAG.tag_id not in right:
                continue
            world = (T_tag @ corners_tag)[:3].T
            geom = p._tag_geoms[BOARD_TAG.tag_id]
            eyes = (d.cam_xpos[cam], d.cam_xpos[m.camera("right").id])
            if any(p._hidden(np.array(e), world, geom, d) for e in eyes):
                continue
            if best is None or abs(pan) < abs(best[0]):
                best = (float(pan), tilt)
        return best

