"""The pose task's linear rate bent around the obstacles near the hand, for a
:class:`wbc.constraints.CollisionAvoidance` term made with ``modulate=True``: the dynamical-system modulation of
Khansari-Zadeh and Billard ("A dynamical system approach to realtime obstacle avoidance", Autonomous Robots 2012),
with the approach speed it removes handed to the tangent toward the arm's side of the obstacle.

Why: the term's velocity damper keeps the distance, but a greedy step toward a target straight behind an obstacle
stops where the task's direction meets the contact normal (a flat gripper face held against a pillar does not turn
as it slides, so that stop is stable: a local minimum of every one-step controller with such rows); and a hand that
slips past on the far side leaves the obstacle between itself and the links that carry it, where the forearm or the
elbow then stops against it. For each obstacle within ``d_influence`` of the hand's own shapes (those on the
end-effector frame's joint), with d the least hand-obstacle distance (coal), s = clip((d_influence - d) /
(d_influence - d_safe), 0, 1) (the damper's own ramp: 0 at d_influence, 1 at d_safe), c the obstacle's reference
point (a sphere's or box's centre, the closest point of a capsule's axis), r the unit vector from c to the hand and
b the arm's first joint, while v approaches (v . r < 0)::

    v' = (1 - s) (v . r) r  +  (1 + s) (v - (v . r) r)  +  s |v . r| (b - c)_t / |b - c|

v the proportional part of the pose rate (gain e, its linear part capped at max_lin_speed) and (b - c)_t the part
of b - c across r; a receding v is left as it is. Near the obstacle the approach is slowed, the tangential part
amplified (the modulation's eigenvalues 1 - 1/Gamma and 1 + 1/Gamma with 1/Gamma = s), and the slowed approach turned
toward the side where the arm is (in full when b - c lies across r, not at all when along it, so the field is
continuous), so the hand flows around the obstacle on the arm's side. The damper rows stay in the QP (the modulation
does not replace them); a target's own feed-forward twist passes unchanged. Obstacles are composed one after the other
in their order.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numba import njit


@njit(cache=True)
def hand_distances(m: int, index: np.ndarray, d: np.ndarray, pair_obstacle: np.ndarray, d_influence: float,
                   out: np.ndarray) -> int:
    """out[k] = the least distance of the pairs found (index[:m], d[:m]) between the hand and obstacle k
    (pair_obstacle[pair] = k for a hand/obstacle pair, -1 for any other), inf where none was found; returns how
    many obstacles are within d_influence of the hand."""
    for k in range(out.shape[0]):
        out[k] = math.inf
    for i in range(m):
        k = pair_obstacle[index[i]]
        if k >= 0 and d[i] < out[k]:
            out[k] = d[i]
    n = 0
    for k in range(out.shape[0]):
        n += out[k] < d_influence
    return n


@njit(cache=True)
def modulate(x: np.ndarray, v: np.ndarray, refs: np.ndarray, dmin: np.ndarray, d_safe: float, d_influence: float,
             shoulder: np.ndarray) -> None:
    """v (3,) modulated in place around each obstacle k with dmin[k] < d_influence (the law of the module
    docstring); refs[k] = (centre (3), axis (3), half length of the axis segment, 0 for a sphere or box) in the world,
    ``shoulder`` (3,) the world position of the arm's first joint."""
    span = d_influence - d_safe
    for k in range(refs.shape[0]):
        if not dmin[k] < d_influence:
            continue
        s = min(max((d_influence - dmin[k]) / span, 0.0), 1.0)
        t = 0.0
        for a in range(3):
            t += (x[a] - refs[k, a]) * refs[k, 3 + a]
        t = min(max(t, -refs[k, 6]), refs[k, 6])
        c0, c1, c2 = refs[k, 0] + t * refs[k, 3], refs[k, 1] + t * refs[k, 4], refs[k, 2] + t * refs[k, 5]
        r0, r1, r2 = x[0] - c0, x[1] - c1, x[2] - c2
        nr = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        if nr < 1e-9:
            continue
        r0, r1, r2 = r0 / nr, r1 / nr, r2 / nr
        vr = v[0] * r0 + v[1] * r1 + v[2] * r2
        if vr >= 0.0:
            continue        # moving away: unchanged
        t0, t1, t2 = (1.0 + s) * (v[0] - vr * r0), (1.0 + s) * (v[1] - vr * r1), (1.0 + s) * (v[2] - vr * r2)
        b0, b1, b2 = shoulder[0] - c0, shoulder[1] - c1, shoulder[2] - c2
        nb = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
        if nb > 1e-9:
            br = b0 * r0 + b1 * r1 + b2 * r2
            w = -s * vr / nb
            t0, t1, t2 = t0 + w * (b0 - br * r0), t1 + w * (b1 - br * r1), t2 + w * (b2 - br * r2)
        v[0] = (1.0 - s) * vr * r0 + t0
        v[1] = (1.0 - s) * vr * r1 + t1
        v[2] = (1.0 - s) * vr * r2 + t2


@njit(cache=True)
def modulated_twist(x: np.ndarray, target: np.ndarray, gain: float, max_lin: float, refs: np.ndarray,
                    dmin: np.ndarray, d_safe: float, d_influence: float, shoulder: np.ndarray, ff: np.ndarray,
                    out: np.ndarray) -> None:
    """out = ff + [v' - v; 0]: v = gain (p_target - x) capped at max_lin [m/s] (the pose law's proportional linear
    rate, tasks.frame_task.pose_rate), v' its modulated form (:func:`modulate`) at the hand's position x (3,)."""
    v = np.empty(3)
    for a in range(3):
        v[a] = gain * (target[a, 3] - x[a])
    speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if speed > max_lin:
        for a in range(3):
            v[a] *= max_lin / speed
    v0 = v.copy()
    modulate(x, v, refs, dmin, d_safe, d_influence, shoulder)
    for a in range(6):
        out[a] = ff[a]
    for a in range(3):
        out[a] += v[a] - v0[a]


class HandModulation:
    """The modulation of one CollisionAvoidance term for one controller: :meth:`bend` adds to the pose task's
    feed-forward twist what turns its proportional rate into the modulated form. Reads the term's distances at q (one
    update and narrow phase, which the term's rows then reuse)."""

    def __init__(self, robot, term) -> None:
        self.robot, self.term = robot, term
        self._fid = robot.ee_frame_id
        self._shoulder = robot.model.getJointId(robot.arm_joints[0])    # the arm's first joint
        self._bind(term.distances)

    def _bind(self, pd) -> None:
        """The tables over the term's distances ``pd`` (again when the term takes new ones: place_obstacles)."""
        robot, obstacles = self.robot, self.term.obstacles
        self._pd = pd
        ee_joint = robot.model.frames[self._fid].parentJoint
        n_robot = len(robot.collision.names)
        self._pair_obstacle = np.full(pd.n_pairs, -1, dtype=np.int64)
        for p in range(pd.n_pairs):
            if pd._joint[pd.first[p]] == ee_joint and pd.second[p] >= n_robot:
                self._pair_obstacle[p] = pd.second[p] - n_robot
        self._dmin = np.zeros(len(obstacles))
        self._refs = np.zeros((len(obstacles), 7))
        self._half = np.array([0.5 * ob.size[1] if ob.kind == "capsule" else 0.0 for ob in obstacles])
        # live views of each obstacle shape's world placement (the distances' updates rewrite them in place)
        oMg = pd.geom_data.oMg
        self._views = [(oMg[g].translation, oMg[g].rotation) for g, _ in pd._ob_frames]
        self._riding = [k for k, (g, _) in enumerate(pd._ob_frames) if pd._joint[g] != 0]
        self._placements = -1

    def _place(self, ks) -> None:
        for k in ks:
            t, R = self._views[k]
            self._refs[k, :3] = t
            self._refs[k, 3:6] = R[:, 2]
            self._refs[k, 6] = self._half[k]

    def bend(self, q: np.ndarray, frame_task) -> None:
        """Add (v' - v) to the linear part of ``frame_task.twist`` (the target's feed-forward twist, set and checked
        by its set_target), v the pose task's proportional rate at the checked configuration q toward its target
        and v' its modulated form; nothing when no obstacle is within d_influence of the hand."""
        term, pd = self.term, self.term.distances
        if pd is not self._pd:
            self._bind(pd)
        pd.update(q)
        m = pd.near(term.d_influence)
        if not hand_distances(m, pd.index, pd.d, self._pair_obstacle, term.d_influence, self._dmin):
            return
        x = pin.updateFramePlacement(pd.model, pd.data, self._fid).translation
        if pd.placements != self._placements:      # an obstacle moved (place_obstacle): every reference again
            self._placements = pd.placements
            self._place(range(len(self._refs)))
        elif self._riding:
            self._place(self._riding)               # obstacles on a moving frame follow it every tick
        tw = frame_task.twist
        modulated_twist(x, frame_task.target, frame_task.gain, frame_task.max_lin_speed, self._refs, self._dmin,
                        term.d_safe, term.d_influence, pd.data.oMi[self._shoulder].translation, tw, tw)
