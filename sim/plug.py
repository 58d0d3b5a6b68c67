"""The plug in the plant: the fins' detent force, the gripper's hold and release, and the board's retention.

Fins. While the tip is inside a hole (lateral distance to its axis under the hole radius) at a depth d beyond the
board's front surface in the fin band (b0, b1) = ``fin_band``, a force along the board's +z (against insertion)
acts on the plug's body: F = ``fin_force`` min(1, (d - b0) / ``fin_ramp``) for b0 < d < b1, then
F = ``fin_force`` (b1 + 1 mm - d) / 1 mm to b1 + 1 mm (the last fin snaps through). It is set once per control
period (``xfrc_applied``). ``fin_force`` lies between the contact-holding force and the bottom-out threshold of the
insertion (SPEC 8), so holding contact does not push the plug through and pushing through does not read as a
bottom-out.

Retention (NOTES). At bottom-out (the head touching a hole's ring, the tip deeper than ``retention_depth``) the
board-plug weld ``retention`` is switched on with the current relative pose. Contact stays on: the seated plug keeps
touching its hole, and whatever the robot does after the retention (the check's and the release's pulls, the stow,
the back-away) meets the board as it would. From then on every control period counts the contacts between the board
and anything but the plug (``contacts_after_retention``: control periods ending with a contact between a board geom
and a robot geom: an arm link, the gripper, its wrist tag or bracket, or the base), the most contacts the
plug has with the board at once (``plug_contacts_max``), and how far the plug moves from the pose it was retained
at (``retained_drift``: the largest distance of its tip from the retained place in board coordinates [m]): a retained
plug that jitters or is pulled out shows there. Over the whole run, ``arm_board_contacts`` counts the control periods
ending with a contact between an arm geom (a link of :data:`wbc.sim.scene.ARM_BODIES`, the gripper, its tag or
bracket) and the board (the arm's geoms collide with nothing else, :mod:`wbc.sim.scene`); in a cluttered scene
(:mod:`wbc.sim.clutter`) the periods ending with an arm geom touching a clutter geom (a part on the board or the
pillar) count in ``arm_obstacle_contacts`` instead, and ``arm_board_contacts`` keeps the arm's other contacts.

Grasp. The plug sits in the gripper where the gripper weld's relative pose puts it: its tip on the ee site and its
axis the ee's z in the nominal world, off by the world's grasp error otherwise (:mod:`wbc.sim.world`).

Gripper. The gripper-plug weld ``gripper_hold`` is on at the start. It lets go when the true pull on the plug along
the gripper axis (the wrist sensor's force along the ee's +z with the tool's weight removed) exceeds
``release_force``, or on command (:meth:`Plug.release`).

:class:`PlugStatus` is the live record of what happened (held, retained, the hole, the worst penetrations and the
plug's fastest speed), which the ground truth reads.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from wbc.sim.scene import ARM_BODIES, HOLES

if TYPE_CHECKING:
    from wbc.sim.plant_config import PlantConfig
    from wbc.sim.plant_index import PlantIndex


@dataclass
class PlugStatus:
    """The plug's live state, updated in place by :class:`Plug` every control period: ``held`` by the gripper,
    ``retained`` by the board (in hole ``inserted_hole``), the deepest penetration [m] of any contact other than with
    the floor and of a floor contact, and the fastest plug speed [m/s], each seen at the end of a control period
    since the reset."""

    held: bool = True
    retained: bool = False
    inserted_hole: str | None = None
    #: after the retention: control periods with a board contact other than the plug's, the plug's most board
    #: contacts at once, the plug tip's largest distance from its retained place [m]; over the whole run: control
    #: periods with an arm-board contact
    max_penetration: float = 0.0
    max_floor_penetration: float = 0.0
    max_plug_speed: float = 0.0
    contacts_after_retention: int = 0
    plug_contacts_max: int = 0
    retained_drift: float = 0.0
    arm_board_contacts: int = 0
    #: over the whole run: control periods with a contact between an arm geom and a clutter geom (sim.clutter)
    arm_obstacle_contacts: int = 0

    def reset(self) -> None:
        self.held, self.retained, self.inserted_hole = True, False, None
        self.max_penetration = self.max_floor_penetration = self.max_plug_speed = 0.0
        self.contacts_after_retention = self.plug_contacts_max = self.arm_board_contacts = 0
        self.arm_obstacle_contacts = 0
        self.retained_drift = 0.0


def tip_in_board(ix: PlantIndex) -> tuple[np.ndarray, float, int, float]:
    """The plug tip's position in board coordinates p_board = R_board^T (p - o_board) [m], its depth -z [m], the
    nearest hole's index (order :data:`wbc.sim.HOLES`) and the tip's lateral distance from that hole's axis [m]."""
    p = (ix.data.xpos[ix.plug_body] - ix.p_board) @ ix.R_board
    k = int(np.argmin(np.abs(ix.holes_x - p[0])))
    lateral = math.hypot(p[0] - ix.holes_x[k], p[1] - ix.holes_y[k])
    return p, -p[2], k, lateral


class Plug:
    """The plug's force law, welds and events in the plant of index ``ix`` (see the module docstring). ``config``
    the plant's :class:`wbc.sim.PlantConfig` (fins, retention depth, release force); ``log(name, detail)`` records an
    event at the plant's time."""

    def __init__(self, ix: PlantIndex, config: PlantConfig, log: Callable[[str, str], None]) -> None:
        m, d = ix.model, ix.data
        self._ix = ix
        self.status = ix.plug
        self._cfg = config
        self._log = log
        self._disableflags0 = int(m.opt.disableflags)
        self._plug_qpos = int(m.joint("plug_free").qposadr[0])
        self._eq_hold = int(m.equality("gripper_hold").id)
        self._eq_ret = int(m.equality("retention").id)
        self._head_geom = int(m.geom("plug_head").id)
        board_body = int(m.body("board").id)
        #: per geom: whether it is one of the board's, one of the plug's (lookup tables for the contact counts)
        self._is_board_geom = m.geom_bodyid == board_body
        self._is_plug_geom = m.geom_bodyid == ix.plug_body
        #: per geom: whether it is an arm geom (those collide with the board alone)
        self._is_arm_geom = np.isin(m.geom_bodyid, [int(m.body(b).id) for b in ARM_BODIES])
        #: per geom: whether it is one of the clutter's (the arm's other contacts are with the board)
        clutter = [int(m.geom(n).id) for n in ix.scene.clutter_geoms]
        self._is_clutter_geom = np.isin(np.arange(m.ngeom), clutter) if clutter else None
        self._p_retained = np.zeros(3)
        self._floor_geom = int(m.geom("floor").id)
        self._z_board = ix.R_board[:, 2].copy()
        self._z_board_t = tuple(float(v) for v in self._z_board)
        m_tool = ix.m_gripper + ix.m_plug
        self._g_tool = tuple(float(g) * m_tool for g in m.opt.gravity)
        # views into the MjData buffers the hot path reads and writes (stable for the data's lifetime)
        self._v_plug_pos = d.xpos[ix.plug_body]
        self._v_plug_vel = d.qvel[ix.plug_dof:ix.plug_dof + 3]
        self._v_plug_force = d.xfrc_applied[ix.plug_body, :3]
        self._v_ft_z = d.site_xmat[ix.ft_site][2::3]
        self._v_sensordata = d.sensordata
        self._fin_active = False

    @property
    def held(self) -> bool:
        return self.status.held

    def restore_model(self) -> None:
        """Undo the run's model edits (contact switched off by the retention) before a reset."""
        self._ix.model.opt.disableflags = self._disableflags0

    def place_in_gripper(self) -> None:
        """Put the plug in the gripper, its tip (body origin) on the ee site, the gripper weld on and the retention
        weld off (kinematics must be current)."""
        d, ix = self._ix.data, self._ix
        quat = np.zeros(4)
        if any(ix.scene.world.grasp):
            # the grasp off the nominal: the plug where the gripper weld's relative pose puts it
            rel = ix.model.eq_data[self._eq_hold]
            g = ix.gripper_body
            R_g = d.xmat[g].reshape(3, 3)
            R_rel = np.zeros(9)
            mujoco.mju_quat2Mat(R_rel, rel[6:10])
            mujoco.mju_mat2Quat(quat, (R_g @ R_rel.reshape(3, 3)).ravel())
            d.qpos[self._plug_qpos:self._plug_qpos + 3] = d.xpos[g] + R_g @ rel[3:6]
        else:
            mujoco.mju_mat2Quat(quat, d.site_xmat[ix.ee_site])
            d.qpos[self._plug_qpos:self._plug_qpos + 3] = d.site_xpos[ix.ee_site]
        d.qpos[self._plug_qpos + 3:self._plug_qpos + 7] = quat
        d.eq_active[self._eq_hold] = 1
        d.eq_active[self._eq_ret] = 0

    def reset(self) -> None:
        """Fresh status after a reset: held, not retained, no records."""
        self.status.reset()
        self._fin_active = False

    def tip_depth(self) -> float:
        """Depth of the plug's tip beyond the board's front surface [m] (negative in front of it)."""
        x, y, z = self._v_plug_pos.tolist()
        # the surface's depth along its normal, from the board's position (live on a line)
        d0 = float(self._ix.p_board @ self._z_board)
        return d0 - (x * self._z_board_t[0] + y * self._z_board_t[1] + z * self._z_board_t[2])

    def apply_fins(self) -> None:
        """Set the fins' detent force on the plug for the coming control period."""
        cfg = self._cfg
        f = 0.0
        depth = self.tip_depth()
        if cfg.fin_band[0] < depth < cfg.fin_band[1] + 0.001:
            _, depth, _, lateral = tip_in_board(self._ix)
            if lateral < self._ix.hole_radius:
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

    def release(self, why: str) -> None:
        """Open the gripper (the gripper weld off), if it still holds the plug."""
        st = self.status
        if st.held:
            st.held = False
            self._ix.data.eq_active[self._eq_hold] = 0
            self._log("gripper_released", why)

    def after_step(self) -> None:
        """The end of a control period: record penetrations, arm-board contacts and the plug's speed, switch the
        retention on at bottom-out, open the gripper when the pull exceeds ``release_force``."""
        ix, st = self._ix, self.status
        d = ix.data
        ncon = d.ncon
        if ncon:
            con = d.contact
            if self._is_clutter_geom is None:
                if self._is_arm_geom[con.geom[:ncon]].any():
                    st.arm_board_contacts += 1
            else:
                self._count_arm_contacts(con.geom[:ncon])
            dist = con.dist[:ncon]
            pen = -min(dist.tolist())
            if self._v_plug_pos[2] > 0.1:
                # only a plug lying about can touch the floor: every contact is a board contact
                if pen > st.max_penetration:
                    st.max_penetration = pen
            elif pen > st.max_penetration or pen > st.max_floor_penetration:
                # sort floor contacts (the dropped plug) from the others
                on_floor = (con.geom[:ncon] == self._floor_geom).any(axis=1)
                if not on_floor.all():
                    st.max_penetration = max(st.max_penetration, -float(dist[~on_floor].min()))
                if on_floor.any():
                    st.max_floor_penetration = max(st.max_floor_penetration, -float(dist[on_floor].min()))
        if ncon or not st.held:
            # the plug's speed only matters where something could fling it: in contact, or free
            speed = math.hypot(*self._v_plug_vel.tolist())
            if speed > st.max_plug_speed:
                st.max_plug_speed = speed
        if st.retained:
            self._watch_retained(ncon)
        elif ncon and self.tip_depth() > self._cfg.retention_depth:
            _, depth, k, lateral = tip_in_board(ix)
            if lateral < ix.hole_radius:
                geoms = d.contact.geom[:ncon]
                if np.any(geoms == self._head_geom):
                    self._switch_on_retention(HOLES[k])
        if st.held and (ncon or st.retained or self._fin_active):
            # (nothing but contact, the fins or the retention weld can pull on the held plug)
            pull = self._pull()
            if pull > self._cfg.release_force:
                self.release(f"pulled with {pull:.1f} N")

    def _count_arm_contacts(self, geoms: np.ndarray) -> None:
        """With clutter: a period with an arm-clutter contact counts in ``arm_obstacle_contacts``, one with an arm
        contact with anything else (the board) in ``arm_board_contacts``."""
        arm = self._is_arm_geom[geoms].any(axis=1)
        if not arm.any():
            return
        clutter = self._is_clutter_geom[geoms].any(axis=1)
        st = self.status
        if np.any(arm & clutter):
            st.arm_obstacle_contacts += 1
        if np.any(arm & ~clutter):
            st.arm_board_contacts += 1

    def _watch_retained(self, ncon: int) -> None:
        """After the retention: count the board's contacts with anything but the plug, the plug's board contacts, and
        the plug's drift from its retained place (module docstring)."""
        ix, st = self._ix, self.status
        p = (self._v_plug_pos - ix.p_board) @ ix.R_board
        drift = math.dist(p.tolist(), self._p_retained.tolist())
        if drift > st.retained_drift:
            st.retained_drift = drift
        if not ncon:
            return
        geoms = ix.data.contact.geom[:ncon]
        on_board = self._is_board_geom[geoms]
        by_plug = self._is_plug_geom[geoms]
        board_pair = on_board.any(axis=1)
        plug_pair = by_plug.any(axis=1)
        n_plug = int(np.count_nonzero(board_pair & plug_pair))
        if n_plug > st.plug_contacts_max:
            st.plug_contacts_max = n_plug
        if np.any(board_pair & ~plug_pair):
            st.contacts_after_retention += 1

    def _pull(self) -> float:
        """True pull on the held plug along the gripper axis [N]: the wrist sensor's force along the ee's z (the ft
        site has the ee's axes) with the tool's weight removed (the z component of :meth:`GroundTruth.wrench`)."""
        gx, gy, gz = self._g_tool
        zx, zy, zz = self._v_ft_z.tolist()
        return -float(self._v_sensordata[self._ix.ft_force_adr + 2]) - (gx * zx + gy * zy + gz * zz)

    def _switch_on_retention(self, hole: str) -> None:
        ix = self._ix
        m, d = ix.model, ix.data
        # relative pose of the plug (body2) in the board (body1)
        R_b = ix.R_board
        p_rel = R_b.T @ (d.xpos[ix.plug_body] - ix.p_board)
        R_rel = R_b.T @ d.xmat[ix.plug_body].reshape(3, 3)
        q_rel = np.zeros(4)
        mujoco.mju_mat2Quat(q_rel, R_rel.ravel())
        data = m.eq_data[self._eq_ret]
        data[0:3] = 0.0
        data[3:6] = p_rel
        data[6:10] = q_rel
        data[10] = 1.0
        d.eq_active[self._eq_ret] = 1
        # contact stays on: the board still meets whatever touches it after the retention (counted in _watch_retained)
        self._p_retained[:] = p_rel
        st = self.status
        st.retained = True
        st.inserted_hole = hole
        self._log("plug_retained", hole)
