"""Spiral: an Archimedean spiral outwards from the start point, in the end-effector's X-Y plane (the search for a
hole of SPEC 8's force insertion)."""

from __future__ import annotations

import math

import numpy as np

from wbc.errors import ConfigError
from wbc.geometry.validation import positive
from wbc.moves.primitive import MoveStart, Primitive, check_frame
from wbc.moves.sample import MoveSample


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
    turns), outwards in the X-Y plane of ``frame`` at the start of the move ("ee": the end-effector's own X-Y plane,
    SPEC 7; "world" or a named frame of the robot), at the constant ``speed`` [m/s] along the curve, up to
    ``max_radius`` [m]. The orientation and the frame-Z coordinate of the start are held (a regulator may take over
    Z, e.g. the -14 N contact hold of SPEC 8).

    By default the spiral starts at its centre, where the ee is. With ``start_radius`` r_0 [m] (0 <= r_0 <
    ``max_radius``) the ee starts on the spiral at r_0 instead (theta_0 = r_0 / b), so the centre lies r_0 behind
    it (:meth:`start_offset`): a search resumed part-way, sweeping only the annulus beyond r_0. ``phase`` [rad]
    turns the whole spiral about its centre (a spiral turned by pi lays its turns half a pitch from the unturned
    one's: a second search between the first one's turns).

    Reference: path length s = s_0 + speed t (s_0 the length up to theta_0); theta solves s = (b/2)(theta sqrt(1 +
    theta^2) + asinh(theta)); the point is c + R_f (r cos(theta + phase), r sin(theta + phase), 0) with r = b theta
    and c the centre, and its twist is speed along the unit tangent R_f (cos a - theta sin a, sin a + theta cos a,
    0) / sqrt(1 + theta^2), a = theta + phase. Complete when r reaches ``max_radius``, after :attr:`duration` =
    (s(R / b) - s_0) / speed [s], about pi (R^2 - r_0^2) / (pitch speed) (the area swept at pitch x speed per
    second); progress = (s - s_0) / (s(R / b) - s_0).

    The pitch must keep every point of the disc close enough to the path for the nose to drop in as it slides past
    (the choice for the force insertion, and its measurements, are in the README: "The force insertion alone").
    """

    def __init__(self, pitch: float = 0.001, speed: float = 0.02, max_radius: float = 0.025,
                 frame: str = "ee", *, start_radius: float = 0.0, phase: float = 0.0) -> None:
        super().__init__()
        self.pitch = positive("pitch [m]", pitch)
        self.speed = positive("speed [m/s]", speed)
        self.max_radius = positive("max_radius [m]", max_radius)
        self.frame = check_frame(frame)
        try:
            r0 = float(start_radius)
            ph = float(phase)
        except (TypeError, ValueError):
            raise ConfigError(f"start_radius [m] and phase [rad] must be numbers; got {start_radius!r}, "
                              f"{phase!r}") from None
        if not (math.isfinite(r0) and 0.0 <= r0 < self.max_radius):
            raise ConfigError(f"start_radius [m] must be in [0, max_radius = {self.max_radius:g}); got "
                              f"{start_radius!r}")
        if not math.isfinite(ph):
            raise ConfigError(f"phase [rad] must be finite; got {phase!r}")
        self.start_radius = r0
        self.phase = ph
        self.b = self.pitch / (2.0 * math.pi)
        self.theta_max = self.max_radius / self.b
        self.theta_start = r0 / self.b
        self.length = arc_length(self.theta_max, self.b)
        self.s_start = arc_length(self.theta_start, self.b)
        self.duration = (self.length - self.s_start) / self.speed
        self._theta = self.theta_start

    @property
    def coverage_time(self) -> float:
        """pi (R^2 - r_0^2) / (pitch speed) [s]: the large-spiral approximation of :attr:`duration`."""
        return math.pi * (self.max_radius**2 - self.start_radius**2) / (self.pitch * self.speed)

    def start_offset(self) -> tuple[float, float]:
        """(x, y) [m] of the starting point relative to the spiral's centre, in the frame's X-Y plane."""
        a = self.theta_start + self.phase
        return self.start_radius * math.cos(a), self.start_radius * math.sin(a)

    def _start(self, start: MoveStart) -> None:
        self._R0 = start.T_world_ee[:3, :3].copy()
        R_f = start.frame_pose(self.frame)[:3, :3]
        self._ex = R_f[:, 0].copy()
        self._ey = R_f[:, 1].copy()
        ox, oy = self.start_offset()
        self._p0 = start.T_world_ee[:3, 3] - ox * self._ex - oy * self._ey      # the centre
        self._theta = self.theta_start
        self._ex_t, self._ey_t, self._p0_t = self._ex.tolist(), self._ey.tolist(), self._p0.tolist()
        self._T_template = np.eye(4)
        self._T_template[:3, :3] = self._R0

    @property
    def center_world(self) -> np.ndarray:
        """(3,) world position of the started spiral's centre [m]."""
        self._require_started()
        return self._p0.copy()

    def point(self, t: float) -> tuple[float, float]:
        """(r [m], theta [rad]) of the reference at ``t`` [s] (theta without the phase)."""
        s = min(self.s_start + max(t, 0.0) * self.speed, self.length)
        th = angle_at(s, self.b, self._theta if self._theta > 0.0 else None)
        self._theta = th
        return self.b * th, th

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        self._require_started()
        r, th = self.point(t)
        a = th + self.phase
        c, s = math.cos(a), math.sin(a)
        (ex, ey, ez), (fx, fy, fz) = self._ex_t, self._ey_t
        T = self._T_template.copy()
        T[0, 3] = self._p0_t[0] + r * (c * ex + s * fx)
        T[1, 3] = self._p0_t[1] + r * (c * ey + s * fy)
        T[2, 3] = self._p0_t[2] + r * (c * ez + s * fz)
        if self.s_start + t * self.speed < self.length:
            k = self.speed / math.sqrt(1.0 + th * th)
            u, w = c - th * s, s + th * c
            return T, np.array([k * (u * ex + w * fx), k * (u * ey + w * fy), k * (u * ez + w * fz), 0.0, 0.0, 0.0])
        return T, np.zeros(6)

    def progress(self, t: float, sample: MoveSample) -> float:
        span = self.length - self.s_start
        return min(1.0, max(0.0, t * self.speed / span)) if span > 0.0 else 1.0

    def done(self, t: float, sample: MoveSample) -> bool:
        return self.s_start + t * self.speed >= self.length

    def describe(self) -> dict:
        return {"primitive": self.name, "pitch": self.pitch, "speed": self.speed, "max_radius": self.max_radius,
                "frame": self.frame, "start_radius": self.start_radius, "phase": self.phase,
                "duration": self.duration}
