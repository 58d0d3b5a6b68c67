"""Ground truth of a :class:`wbc.sim.Plant`, for tests, verdicts and reports: never part of the robot interface, so a
controller, a move or a strategy must not read it (DESIGN: only the wiring does).

``GroundTruth(plant)`` reads the plant through its index alone (``plant.index``, a
:class:`wbc.sim.plant_index.PlantIndex`: the model and data, ids and addresses, and the plug's live status), so it is
cheap to make and stays valid across the plant's resets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from wbc.sim.cameras import camera_poses
from wbc.sim.frames import frame_rotation, pose, site_pose, wrench_in
from wbc.sim.plug import tip_in_board
from wbc.sim.scene import HOLES
from wbc.sim.tag_projection import TagProjector
from wbc.sim.tags import BOARD_TAG, tag_corners

from wbc.errors import ConfigError

#: which cameras must see the board tag in :meth:`GroundTruth.board_tag_view`
BOARD_VIEW_CAMERAS = ("both", "any")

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
    """Ground truth of a :class:`wbc.sim.Plant` for tests, verdicts and reports, read through ``plant.index``. Not
    part of the robot interface: a controller must not read it."""

    def __init__(self, plant: Plant) -> None:
        self._ix = plant.index

    def ee_pose(self) -> np.ndarray:
        """(4, 4) true T_world_ee."""
        ix = self._ix
        return pose(ix.data.site_xpos[ix.ee_site], ix.data.site_xmat[ix.ee_site])

    def site_pose(self, name: str) -> np.ndarray:
        """(4, 4) true world pose of any site (e.g. 'board_tag', 'wrist_tag', 'hole_target', 'ft')."""
        return site_pose(self._ix.model, self._ix.data, name)

    def camera_pose(self, camera: str = "left") -> np.ndarray:
        """(4, 4) true T_world_camera in OpenCV axes (x right, y down, z forward): MuJoCo's xmat @ diag(1, -1, -1)."""
        return camera_poses(self._ix.model, self._ix.data, camera)[0]

    def base_pose(self) -> np.ndarray:
        """(3,) true (x, y, yaw) of the base."""
        return np.array(self._ix.data.qpos[self._ix.base_q])

    def base_velocity_body(self) -> np.ndarray:
        """(3,) true (forward [m/s], lateral [m/s], yaw rate [rad/s]) of the base in its own frame: the world-frame
        velocity (xd, yd) rotated by -yaw."""
        d = self._ix.data
        yaw = d.qpos[self._ix.base_q[2]]
        xd, yd, wd = d.qvel[0:3]
        c, s = math.cos(yaw), math.sin(yaw)
        return np.array([c * xd + s * yd, -s * xd + c * yd, wd])

    def arm_positions(self) -> np.ndarray:
        """(7,) true arm joint angles [rad]."""
        return np.array(self._ix.data.qpos[self._ix.arm_q])

    def arm_velocities(self) -> np.ndarray:
        """(7,) true arm joint velocities [rad/s]."""
        return np.array(self._ix.data.qvel[self._ix.arm_v])

    def arm_reference(self) -> np.ndarray:
        """(7,) the servo's joint reference q_ref [rad]."""
        return self._ix.arm_reference.copy()

    def servo_torques(self) -> np.ndarray:
        """(7,) the joint servo's feedback torque [Nm], the part clamped to the torque limits (no gravity term)."""
        return np.array(self._ix.data.qfrc_actuator[self._ix.arm_v])

    def external_torques(self) -> np.ndarray:
        """(7,) noiseless, unfiltered external joint torques [Nm] (qfrc_constraint on the arm's joints)."""
        return np.array(self._ix.data.qfrc_constraint[self._ix.arm_v])

    def plug_velocity(self) -> np.ndarray:
        """(3,) true linear velocity of the plug [m/s] (its free joint's, world axes)."""
        ix = self._ix
        return np.array(ix.data.qvel[ix.plug_dof:ix.plug_dof + 3])

    def wrench(self, frame: str = "ee") -> np.ndarray:
        """(6,) true wrench [N, Nm] of the environment on the tool at the ee origin, from the wrist force/torque sensor
        (site 'ft', between flange and gripper) with the tool's weight (gripper, and plug while held) removed, in the
        axes of ``frame`` ('ee', 'world', 'base' or any site). Same sign convention as :meth:`Plant.ee_wrench`.

        The sensor gives the force f_s and torque t_s the gripper receives from the flange (ft site axes, rotated to
        world). The tool in static balance: f_env = -f_s - m_g g (- m_p g while held); about the ft origin o,
        t_env = -t_s - (c_g - o) x m_g g (- (c_p - o) x m_p g); about the ee origin e, t_env + (o - e) x f_env."""
        ix = self._ix
        d = ix.data
        R_ft = d.site_xmat[ix.ft_site].reshape(3, 3)
        # the sensor gives the force and torque the gripper receives from the flange, in the ft site's axes
        f_s = R_ft @ d.sensordata[ix.ft_force_adr:ix.ft_force_adr + 3]
        t_s = R_ft @ d.sensordata[ix.ft_torque_adr:ix.ft_torque_adr + 3]
        # tool in static balance: flange force + environment force + tool weight = 0
        w_g = ix.m_gripper * ix.gravity
        c_g = d.xipos[ix.gripper_body]
        o = d.site_xpos[ix.ft_site]
        f_env = -f_s - w_g
        t_env_o = -t_s - _cross(c_g - o, w_g)
        if ix.plug.held:
            w_p = ix.m_plug * ix.gravity
            f_env -= w_p
            t_env_o -= _cross(d.xipos[ix.plug_body] - o, w_p)
        # moment about the ee origin
        e = d.site_xpos[ix.ee_site]
        t_env_e = t_env_o + _cross(o - e, f_env)
        R = (d.site_xmat[ix.ee_site].reshape(3, 3) if frame == "ee"
             else frame_rotation(ix.model, d, frame, ix.base_site))
        return wrench_in(np.concatenate([f_env, t_env_e]), R)

    def plug_state(self) -> PlugState:
        """The plug's state now (see :class:`PlugState`)."""
        ix = self._ix
        st = ix.plug
        _, depth, k, lateral = tip_in_board(ix)
        inside = HOLES[k] if (lateral < ix.hole_radius and depth > 0.0) else None
        return PlugState(held=st.held, inserted=st.retained, dropped=not (st.held or st.retained),
                         inserted_hole=st.inserted_hole, hole=inside, depth=float(depth), lateral=float(lateral))

    @property
    def max_penetration(self) -> float:
        """Deepest penetration [m] of any contact other than with the floor (the plug on the board, the base on the
        board) seen at the end of any control period since the reset."""
        return self._ix.plug.max_penetration

    @property
    def max_floor_penetration(self) -> float:
        """Deepest penetration [m] of a contact with the floor (a dropped plug landing) since the reset."""
        return self._ix.plug.max_floor_penetration

    @property
    def max_plug_speed(self) -> float:
        """Fastest plug speed [m/s] seen at the end of any control period since the reset."""
        return self._ix.plug.max_plug_speed

    @property
    def contacts_after_retention(self) -> int:
        """Control periods since the plug was retained that ended with a robot geom (an arm link, the gripper, its
        wrist tag or bracket, or the base) touching the board (0 before the retention)."""
        return self._ix.plug.contacts_after_retention

    @property
    def arm_board_contacts(self) -> int:
        """Control periods since the reset that ended with an arm geom (a link, the gripper, its wrist tag or
        bracket) touching the board."""
        return self._ix.plug.arm_board_contacts

    @property
    def arm_obstacle_contacts(self) -> int:
        """Control periods since the reset that ended with an arm geom (a link, the gripper, its wrist tag or
        bracket) touching a clutter geom (a part on the board or the pillar, :mod:`wbc.sim.clutter`); 0 without
        clutter."""
        return self._ix.plug.arm_obstacle_contacts

    @property
    def plug_contacts_max(self) -> int:
        """The most contacts the retained plug had with the board at once since its retention."""
        return self._ix.plug.plug_contacts_max

    @property
    def retained_drift(self) -> float:
        """The largest distance [m] of the retained plug's tip from the place it was retained at (board
        coordinates) since its retention: its jitter or pull-out under the weld with contacts on."""
        return self._ix.plug.retained_drift

    def board_pose(self) -> np.ndarray:
        """(4, 4) T_world_board now (on a line, where the carrier has taken it)."""
        T = self._ix.scene.T_world_board.copy()
        T[:3, 3] = self._ix.p_board
        return T

    def board_velocity(self) -> np.ndarray:
        """(3,) the board's velocity [m/s] in the world (zero without a line): the carrier's speed along the board's
        x."""
        ix = self._ix
        if ix.carrier_v is None:
            return np.zeros(3)
        return float(ix.data.qvel[ix.carrier_v]) * ix.R_board[:, 0]

    def line_travel(self) -> float:
        """How far [m] the carrier has taken the board along its x since t = 0 (0 without a line)."""
        ix = self._ix
        return 0.0 if ix.carrier_q is None else float(ix.data.qpos[ix.carrier_q])

    def hole_pose(self, name: str = "target") -> np.ndarray:
        """(4, 4) T_world_hole now (board axes, on the front surface)."""
        scene = self._ix.scene
        T = scene.hole_pose(name)
        T[:3, 3] += self._ix.p_board - scene.T_world_board[:3, 3]
        return T

    def board_tag_view(self, pan_step: float = 0.05, cameras: str = "both") -> tuple[float, float] | None:
        """(pan, tilt) [rad] from which the cameras would see the whole board tag (in front of them, facing them,
        inside the images, no corner hidden by other geometry) with the robot as it stands now, or None if no head
        angle does; ``cameras`` "both" needs both cameras to see it, "any" one of them (the robot's one-camera
        glimpse turns the base towards it). A sweep of the pan range in ``pan_step`` with the tilt that levels the
        pair's axis on the tag, tilt = atan2(z_eye - z_tag, horizontal distance), clipped to the tilt range; of the
        pans that work, the one nearest 0. For choosing start poses ("the board tag is visible from here", SPEC
        10); the run's state is not touched (a scratch ``MjData``)."""
        return self.board_tag_sight(pan_step, cameras)[0]

    def board_tag_sight(self, pan_step: float = 0.05,
                        cameras: str = "both") -> tuple[tuple[float, float] | None, str | None]:
        """:meth:`board_tag_view` and, when it is None, why: "outside the cameras' view at every head angle" (no
        pan brings the tag whole into an image, facing the camera) or "hidden by the robot itself at every head angle
        that frames it" (the tag is inside an image at some pan, but geometry, e.g. the stowed arm, covers a
        corner); (view, None) when the tag can be seen."""
        if cameras not in BOARD_VIEW_CAMERAS:
            raise ConfigError(f"unknown cameras {cameras!r}; valid: {', '.join(BOARD_VIEW_CAMERAS)}")
        ix = self._ix
        m = ix.model
        d = mujoco.MjData(m)
        d.qpos[:] = ix.data.qpos
        proj = TagProjector(ix.camera_model, np.random.default_rng(0))
        corners_tag = np.c_[tag_corners(BOARD_TAG.black_size), np.ones(4)].T
        lo, hi = ix.ptu_lo, ix.ptu_hi
        pan_adr, tilt_adr = (int(a) for a in ix.ptu_q)
        cam = m.camera("left").id
        best, framed = None, False
        for pan in np.arange(lo[0], hi[0] + 1e-9, pan_step):
            d.qpos[pan_adr], d.qpos[tilt_adr] = pan, 0.0
            mujoco.mj_forward(m, d)
            tag = int(m.site(BOARD_TAG.name).id)
            p_tag = d.site_xpos[tag]
            eye = d.cam_xpos[cam]
            tilt = float(np.clip(math.atan2(eye[2] - p_tag[2], math.hypot(*(p_tag[:2] - eye[:2]))), lo[1], hi[1]))
            d.qpos[tilt_adr] = tilt
            mujoco.mj_forward(m, d)
            T_tag = pose(d.site_xpos[tag], d.site_xmat[tag])
            T_wl = camera_poses(m, d, "left")[0]
            left, right = proj.project({BOARD_TAG.tag_id: np.linalg.inv(T_wl) @ T_tag},
                                       {BOARD_TAG.tag_id: BOARD_TAG.black_size})
            world = (T_tag @ corners_tag)[:3].T
            geom = ix.tag_geoms[BOARD_TAG.tag_id]
            seen = [BOARD_TAG.tag_id in img and not ix.sightlines.hidden(d, np.array(d.cam_xpos[c]), world, geom)
                    for img, c in ((left, cam), (right, m.camera("right").id))]
            framed = framed or BOARD_TAG.tag_id in left or BOARD_TAG.tag_id in right
            if not (all(seen) if cameras == "both" else any(seen)):
                continue
            if best is None or abs(pan) < abs(best[0]):
                best = (float(pan), tilt)
        if best is not None:
            return best, None
        return None, ("hidden by the robot itself at every head angle that frames it" if framed
                      else "outside the cameras' view at every head angle")
