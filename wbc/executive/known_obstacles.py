"""KnownObstacles: the obstacles the robot knows of from drawings, kept out of the arm's way by a
:class:`wbc.constraints.CollisionAvoidance` term in each of the executive's QP controllers.

Two kinds: parts fixed to the task board (``board_parts``: :class:`wbc.Obstacle` values posed in the target hole's
frame, from the board's drawing), placed where the robot's board estimate puts them; and obstacles fixed in the
world (``fixed``: posed in the world frame the odometry reports in, at their nominal places).

Each controller role gets its own term (:meth:`term`): the arm-only moves' ("arm", the base locked) carry every
obstacle in the base frame, so that the odometry's noise does not shake them about the arm; the whole-body and
base moves' carry them in the odometry's frame, where they stay while the base moves. :meth:`place` poses a role's
term when a move starts: the board parts from the newest board reading (:meth:`see`: T_base_tag, with the odometry
at that moment), straight in the base frame when the reading is at most :data:`FRESH` old (the base has not moved
since, or hardly), else carried over through the odometry; until the first reading the board parts are parked far
below the floor (they give no rows).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from wbc.constraints import CollisionAvoidance
from wbc.errors import ConfigError
from wbc.geometry.validation import positive
from wbc.model.obstacle import BASE, WORLD, Obstacle
from wbc.model.robot_model import RobotModel

#: a board reading at most this old [s] is used in the base frame as it is
FRESH = 0.5
#: where the board parts wait before the first board reading (T_frame_obstacle translation) [m]
PARKED = (0.0, 0.0, -100.0)


class KnownObstacles:
    """The known obstacles and their collision terms (module docstring). ``T_tag_hole`` (4, 4): the target hole in
    the board tag's frame (the robot's drawing, :class:`wbc.executive.TaskBoard`); ``d_safe``, ``d_influence`` [m]
    and ``gain`` [m/s]: the terms' damper (:class:`wbc.constraints.CollisionAvoidance`)."""

    def __init__(self, board_parts: Sequence[Obstacle], fixed: Sequence[Obstacle], T_tag_hole: np.ndarray, *,
                 d_safe: float = 0.005, d_influence: float = 0.05, gain: float = 0.5) -> None:
        self.board_parts = tuple(board_parts)
        self.fixed = tuple(fixed)
        for ob in (*self.board_parts, *self.fixed):
            if not isinstance(ob, Obstacle) or ob.attached_to != WORLD:
                raise ConfigError(f"known obstacles must be wbc.Obstacle values posed in their frame (attached to "
                                  f"'world': the hole's frame for a board part, the world for a fixed one); got {ob!r}")
        if not self.board_parts and not self.fixed:
            raise ConfigError("KnownObstacles needs at least one board part or fixed obstacle")
        self.T_tag_hole = np.asarray(T_tag_hole, dtype=float)
        self.d_safe = positive("d_safe [m]", d_safe, allow_zero=True)
        self.d_influence = positive("d_influence [m]", d_influence)
        self.gain = positive("gain [m/s]", gain)
        self.terms: dict[str, CollisionAvoidance] = {}
        #: the newest board reading: (stamp [s], T_base_tag, T_odom_base at that moment) or None
        self.reading: tuple[float, np.ndarray, np.ndarray] | None = None

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        return (*self.board_parts, *self.fixed)

    def term(self, model: RobotModel, role: str) -> CollisionAvoidance:
        """The collision term of controller role ``role`` ("arm": its obstacles carried by the base; any other:
        fixed in the odometry's frame), made on the first call."""
        if role not in self.terms:
            frame = BASE if role == "arm" else WORLD
            parked = np.eye(4)
            parked[:3, 3] = PARKED
            obs = [replace(ob, pose=tuple(map(tuple, parked)), attached_to=frame, name=f"{role}:{ob.label(k)}")
                   for k, ob in enumerate(self.obstacles)]
            self.terms[role] = CollisionAvoidance(model, obs, d_safe=self.d_safe, d_influence=self.d_influence,
                                                  gain=self.gain, self_collision=False)
        return self.terms[role]

    def see(self, stamp: float, T_base_tag: np.ndarray, T_odom_base: np.ndarray) -> None:
        """A new board reading: the tag in the base frame at ``stamp`` [s], the odometry's base pose then."""
        if self.reading is None or stamp > self.reading[0]:
            self.reading = (float(stamp), np.array(T_base_tag, dtype=float), np.array(T_odom_base, dtype=float))

    def poses(self, role: str, now: float, T_odom_base: np.ndarray) -> list[np.ndarray]:
        """The obstacles' poses for role ``role``'s term at robot time ``now`` [s] with the odometry's base pose
        ``T_odom_base`` (module docstring): in the base frame for "arm", else in the odometry's."""
        T_base_odom = np.linalg.inv(T_odom_base)
        T_base_hole = None
        if self.reading is not None:
            stamp, T_bt, T_ob_then = self.reading
            T_base_tag = T_bt if now - stamp <= FRESH else T_base_odom @ T_ob_then @ T_bt
            T_base_hole = T_base_tag @ self.T_tag_hole
        out = []
        for ob in self.board_parts:
            if T_base_hole is None:
                T = np.eye(4)
                T[:3, 3] = PARKED
                out.append(T)
                continue
            T_base = T_base_hole @ ob.T
            out.append(T_base if role == "arm" else T_odom_base @ T_base)
        for ob in self.fixed:
            out.append(T_base_odom @ ob.T if role == "arm" else ob.T)
        return out

    def place(self, role: str, now: float, T_odom_base: np.ndarray) -> None:
        """Pose role ``role``'s term (if it has one) for a move starting now."""
        term = self.terms.get(role)
        if term is not None:
            term.place_obstacles(self.poses(role, now, T_odom_base))

    def describe(self) -> str:
        names = ", ".join(ob.label(k) for k, ob in enumerate(self.obstacles))
        return (f"{len(self.board_parts)} board parts and {len(self.fixed)} fixed obstacles ({names}); held "
                f"{1e3 * self.d_safe:.0f} mm off, from {1e3 * self.d_influence:.0f} mm")


__all__ = ["FRESH", "KnownObstacles"]
