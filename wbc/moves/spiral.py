"""Spiral: an Archimedean spiral outwards from the start point, in the end-effector's X-Y plane (the search for a
hole of SPEC 8's force insertion)."""

from __future__ import annotations

import math

import numpy as np

from wbc.constraints.move_constraint import MoveSample

from .primitive import MoveStart, Primitive, check_frame, check_positive


def arc_length(theta: float, b: float) -> float:
    """Path length [m] of the Archimedean spiral r = b theta from theta = 0 to ``theta`` [rad]:
    s = (b / 2) (theta sqrt(1 + theta^2) + asinh(theta))."""
    return 0.5 * b * (theta * math.sqrt(1.0 + theta * theta) + math.asinh(theta))


def angle_at(s: float, b: float, guess: float | None = None) -> float:
    """The angle theta [rad] at which the spiral r = b theta has path length ``s`` [m] (Newton on
    :func:`arc_length`, ds/dtheta = b sqrt(1 + theta^2), started from the upper bound sqrt(2 s / b) or ``guess``)."""
    if s <= 0.0:
        return 0.0
    th = math.sqrt(2.0 * s / b) if guess is None or guess <= 0.0 else guess
    for _ in range(30):
        f = arc_length(th, b) - s
        step = f / (b * math.sqrt(1.0 + th * th))
        th -= step
        if th < 0.0:
            th = 0.0
        if abs(step) < 1e-13 * max(1.0, th):
            break
    return th


class Spiral(Primitive):
    """Archimedean spiral r = b theta, b = ``pitch`` / (2 pi) (``pitch`` [m]: the distance between successive
    turns), outwards from the start position in the X-Y plane of ``frame`` at the start of the move ("ee": the
    end-effector's own X-Y plane, SPEC 7; "world" or a named frame of the robot), at the constant ``speed`` [m/s]
    along the curve, up to ``max_radius`` [m]. The orientation and the frame-Z coordinate of the start are held (a
    regulator may take over Z, e.g. the -14 N contact hold of SPEC 8).

    Reference: path length s = speed t; theta solves s = (b/2)(theta sqrt(1 + theta^2) + asinh(theta)); the point is
    p_0 + R_f (r cos theta, r sin theta, 0) with r = b theta, and its twist is speed along the unit tangent
    R_f (cos theta - theta sin theta, sin theta + theta cos theta, 0) / sqrt(1 + theta^2). Complete when r reaches
    ``max_radius``, after :attr:`duration` = s(R / b) / speed [s], about pi R^2 / (pitch speed) (the area swept at
    pitch x speed per second); progress = s / s(R / b).

    NOTES: pitch 1 mm at 20 mm/s found a 3 mm hole from up to 20 mm away in 13.5 s on average; slower spirals timed
    out. The pitch must stay below the width the plug's nose can drop into (hole diameter minus nose).
    """

    def __init__(self, pitch: float = 0.001, speed: float = 0.02, max_radius: float = 0.025,
                 frame: str = "ee") -> None:
        super().__init__()
        self.pitch = check_positive("pitch [m]", pitch)
        self.speed = check_positive("speed [m/s]", speed)
        self.max_radius = check_positive("max_radius [m]", max_radius)
        self.frame = check_frame(frame)
        self.b = self.pitch / (2.0 * math.pi)
        self.theta_max = self.max_radius / self.b
        self.length = arc_length(self.theta_max, self.b)
        self.duration = self.length / self.speed
        self._theta = 0.0

    @property
    def coverage_time(self) -> float:
        """pi R^2 / (pitch speed) [s]: the large-spiral approximation of :attr:`duration`."""
        return math.pi * self.max_radius**2 / (self.pitch * self.speed)

    def _start(self, start: MoveStart) -> None:
        self._p0 = start.T_world_ee[:3, 3].copy()
        self._R0 = start.T_world_ee[:3, :3].copy()
        R_f = start.frame_pose(self.frame)[:3, :3]
        self._ex = R_f[:, 0].copy()
        self._ey = R_f[:, 1].copy()
        self._theta = 0.0

    def point(self, t: float) -> tuple[float, float]:
        """(r [m], theta [rad]) of the reference at ``t`` [s]."""
        s = min(max(t, 0.0) * self.speed, self.length)
        th = angle_at(s, self.b, self._theta if self._theta > 0.0 else None)
        self._theta = th
        return self.b * th, th

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        self._require_started()
        r, th = self.point(t)
        c, s = math.cos(th), math.sin(th)
        T = np.eye(4)
        T[:3, :3] = self._R0
        T[:3, 3] = self._p0 + r * (c * self._ex + s * self._ey)
        tw = np.zeros(6)
        if t * self.speed < self.length:
            k = self.speed / math.sqrt(1.0 + th * th)
            tw[:3] = k * ((c - th * s) * self._ex + (s + th * c) * self._ey)
        return T, tw

    def progress(self, t: float, sample: MoveSample) -> float:
        return min(1.0, max(0.0, t * self.speed / self.length))

    def done(self, t: float, sample: MoveSample) -> bool:
        return t * self.speed >= self.length

    def describe(self) -> dict:
        return {"primitive": self.name, "pitch": self.pitch, "speed": self.speed, "max_radius": self.max_radius,
                "frame": self.frame, "duration": self.duration}
