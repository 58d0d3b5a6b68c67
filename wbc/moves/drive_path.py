"""DrivePath: drive a differential base to a planar goal pose, the arm held in its posture (drive-up, back-away).

The base is taken along a turn-drive-turn path, the one a differential drive can follow exactly: turn on the spot to
face the goal (or to put it straight behind, whichever turns less in all), drive straight to it (forwards or
backwards), turn on the spot to the goal heading (a goal less than ``min_drive`` [m] away is reached by the straight
segment alone, along the current heading). Each segment follows a smooth speed
profile s(x) = 10 x^3 - 15 x^4 + 6 x^5 (zero speed and acceleration at both ends), its duration set by the peak speed:
T = 1.875 L / v_peak for a length (or angle) L.

The reference a whole-body controller tracks is the end-effector's pose riding on that base trajectory,
T_world_ref(t) = T_world_base(t) T_base_ee, with T_base_ee the arm's pose on the base at the move's start (the arm's
joints are to be locked in the controller: :func:`wbc.moves.make_controller` with ``lock_arm=True``), and its twist
[v; w] (world) from the base's speed and turn rate. Because the reference is feasible for the base, the controller's
pose error stays small and its correction steers the base back onto the path.

Complete when the path's time is over and the ee is within ``tolerance`` (distance [m], angle [rad]) of its final
reference; progress is the path's elapsed fraction of its length plus turns.
"""

from __future__ import annotations

import math

import numpy as np

from wbc.errors import ConfigError
from wbc.geometry.rotations import rotation_angle
from wbc.geometry.validation import positive
from wbc.moves.primitive import QUINTIC_PEAK, MoveStart, Primitive
from wbc.moves.sample import MoveSample


def _blend(x: float) -> tuple[float, float]:
    """(s, ds/dx) of the quintic blend at x in [0, 1]."""
    x = min(max(x, 0.0), 1.0)
    return x ** 3 * (10.0 - 15.0 * x + 6.0 * x * x), 30.0 * x * x * (1.0 - x) ** 2


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def planar_pose(x: float, y: float, yaw: float) -> np.ndarray:
    """(4, 4) T_world_base of a planar base pose (x [m], y [m], yaw [rad])."""
    c, s = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = ((c, -s), (s, c))
    T[:2, 3] = (x, y)
    return T


def path_segments(start, goal, speed: float, turn_rate: float, min_drive: float = 0.05):
    """The turn-drive-turn path from ``start`` to ``goal`` (x [m], y [m], yaw [rad]) at peak ``speed`` [m/s] and
    ``turn_rate`` [rad/s] (module docstring): (segments as (kind, start pose, length or angle, start time, duration),
    the end pose, the total time [s], the length plus turns)."""
    x0, y0, h0 = (float(v) for v in start)
    gx, gy, gh = (float(v) for v in goal)
    dx, dy = gx - x0, gy - y0
    d = math.hypot(dx, dy)
    if d >= min_drive:                      # forwards or backwards, whichever turns less
        fwd = math.atan2(dy, dx)
        turns = [abs(_wrap(hd - h0)) + abs(_wrap(gh - hd)) for hd in (fwd, fwd + math.pi)]
        heading, sign = (fwd, 1.0) if turns[0] <= turns[1] else (_wrap(fwd + math.pi), -1.0)
    else:                                   # short: drive straight along the current heading, either way
        heading, sign = h0, 1.0 if (dx * math.cos(h0) + dy * math.sin(h0)) >= 0.0 else -1.0
        d = abs(dx * math.cos(h0) + dy * math.sin(h0))
    turn1 = _wrap(heading - h0)
    turn2 = _wrap(gh - heading)
    segments = []
    t = 0.0
    pose = (x0, y0, h0)
    for kind, amount in (("turn", turn1), ("drive", sign * d), ("turn", turn2)):
        if abs(amount) < 1e-9:
            continue
        rate = turn_rate if kind == "turn" else speed
        T = QUINTIC_PEAK * abs(amount) / rate
        segments.append((kind, pose, amount, t, T))
        t += T
        if kind == "turn":
            pose = (pose[0], pose[1], pose[2] + amount)
        else:
            pose = (pose[0] + amount * math.cos(pose[2]), pose[1] + amount * math.sin(pose[2]), pose[2])
    return segments, pose, t, abs(turn1) + d + abs(turn2)


class DrivePath(Primitive):
    """Drive the base to ``goal`` (x [m], y [m], yaw [rad]) in the robot's world (odometry) frame along a
    turn-drive-turn path at peak speeds ``speed`` [m/s] and ``turn_rate`` [rad/s] (see the module docstring).
   """

    def __init__(self, goal, speed: float = 0.4, turn_rate: float = 0.6, tolerance=(0.01, 0.035),  # 1 cm, 2 deg
                 min_drive: float = 0.05) -> None:
        super().__init__()
        g = np.asarray(goal, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ConfigError(f"goal must be three finite numbers (x [m], y [m], yaw [rad]); got {goal!r}")
        self.goal = g
        self.speed = positive("speed [m/s]", speed)
        self.turn_rate = positive("turn_rate [rad/s]", turn_rate)
        tol = tuple(float(t) for t in np.atleast_1d(tolerance))
        if len(tol) != 2:
            raise ConfigError(f"tolerance must be (distance [m], angle [rad]); got {tolerance!r}")
        self.tolerance = (positive("tolerance (distance) [m]", tol[0]), positive("tolerance (angle) [rad]", tol[1]))
        self.min_drive = positive("min_drive [m]", min_drive)

    def _start(self, s: MoveStart) -> None:
        model = s.model
        if model.base is None:
            raise ConfigError("DrivePath needs a model with a base")
        x0, y0, h0 = (float(v) for v in s.q[model.base_idx])
        self._T_base_ee = np.linalg.inv(planar_pose(x0, y0, h0)) @ s.T_world_ee
        self._segments, pose, t, self._length = path_segments((x0, y0, h0), self.goal, self.speed, self.turn_rate,
                                                              self.min_drive)
        self._end_pose = pose
        self._total = t

    @property
    def duration(self) -> float:
        """The path's time [s] (after :meth:`start`)."""
        return self._total

    def base_reference(self, t: float) -> tuple[tuple[float, float, float], float, float]:
        """((x, y, yaw), v [m/s], omega [rad/s]) of the base's reference at ``t`` [s]."""
        for kind, (x, y, h), amount, t0, T in self._segments:
            if t < t0 + T:
                s, ds = _blend((t - t0) / T)
                rate = amount * ds / T
                if kind == "turn":
                    return (x, y, h + amount * s), 0.0, rate
                return (x + amount * s * math.cos(h), y + amount * s * math.sin(h), h), rate, 0.0
        return self._end_pose, 0.0, 0.0

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        (x, y, h), v, w = self.base_reference(t)
        T_wb = planar_pose(x, y, h)
        T = T_wb @ self._T_base_ee
        r = T[:3, 3] - T_wb[:3, 3]                  # ee relative to the base origin (world axes)
        return T, np.array([v * math.cos(h) - w * r[1], v * math.sin(h) + w * r[0], 0.0, 0.0, 0.0, w])

    def _error(self, sample: MoveSample) -> tuple[float, float]:
        T_end, _ = self.reference(self._total)
        return (float(np.linalg.norm(sample.T_world_ee[:3, 3] - T_end[:3, 3])),
                rotation_angle(sample.T_world_ee[:3, :3], T_end[:3, :3]))

    def done(self, t: float, sample: MoveSample) -> bool:
        if t < self._total:
            return False
        e, a = self._error(sample)
        return e <= self.tolerance[0] and a <= self.tolerance[1]

    def progress(self, t: float, sample: MoveSample) -> float:
        if self._total <= 0.0:
            return 1.0
        return min(max(t / self._total, 0.0), 1.0)

    def describe(self) -> dict:
        return {"primitive": self.name, "goal": [float(v) for v in self.goal], "speed": self.speed,
                "turn_rate": self.turn_rate}
