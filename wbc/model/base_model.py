"""Control models of mobile bases: how base inputs map onto the planar joints (x, y, yaw) of the description.

A base model is S(yaw), the (3, m) matrix with (xdot, ydot, yawdot) = S(yaw) u for the base's m inputs u. The
whole-body Jacobian's base columns are J_planar S(yaw) (SPEC 4: the partial derivative of the base's control model
with respect to its inputs), so they depend on the base kind and, through J_planar, on the arm's configuration.

* ``differential``: u = (v, omega), forward speed [m/s] along the base's heading and turn rate [rad/s]; the
  non-holonomic constraint (no sideways slip) is built into S, so no command can violate it.
* ``holonomic``: u = (vx, vy, wz), a planar twist in the base's own frame [m/s, m/s, rad/s].

Integration uses the exact SE(2) exponential of the body twist held over dt (an arc for the differential base), so
integrating a constant command over several short steps equals one long step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wbc.errors import ModelError


@dataclass(frozen=True)
class BaseModel:
    """A planar base's control model. ``body_axes`` selects which body-frame twist components (vx, vy, wz) the inputs
    drive: (0, 2) for a differential drive, (0, 1, 2) for a holonomic base."""

    kind: str
    input_names: tuple[str, ...]
    body_axes: tuple[int, ...]

    @property
    def n_inputs(self) -> int:
        return len(self.body_axes)

    def S(self, yaw: float, out: np.ndarray | None = None) -> np.ndarray:
        """(3, m) map from inputs to planar joint rates (xdot, ydot, yawdot) at heading ``yaw`` [rad]."""
        c, s = math.cos(yaw), math.sin(yaw)
        full = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        if out is None:
            return full[:, self.body_axes]
        out[...] = full[:, self.body_axes]
        return out

    def dS_dyaw(self, yaw: float) -> np.ndarray:
        """Derivative of :meth:`S` with respect to yaw, (3, m)."""
        c, s = math.cos(yaw), math.sin(yaw)
        full = np.array([[-s, -c, 0.0], [c, -s, 0.0], [0.0, 0.0, 0.0]])
        return full[:, self.body_axes]

    def integrate(self, x: float, y: float, yaw: float, u: np.ndarray, dt: float) -> tuple[float, float, float]:
        """Pose after holding inputs ``u`` for ``dt`` [s]: exact SE(2) exponential of the body twist."""
        if len(self.body_axes) == 2:     # differential: (v, omega), no sideways component
            vx, vy, w = float(u[0]) * dt, 0.0, float(u[1]) * dt
        else:
            vx, vy, w = float(u[0]) * dt, float(u[1]) * dt, float(u[2]) * dt
        if abs(w) < 1e-9:  # second-order series of sin(w)/w and (1 - cos(w))/w
            a, b = 1.0 - w * w / 6.0, w / 2.0
        else:
            a, b = math.sin(w) / w, 2.0 * math.sin(0.5 * w) ** 2 / w   # (1 - cos w) / w without the cancellation
        dx_body, dy_body = a * vx - b * vy, b * vx + a * vy
        c, s = math.cos(yaw), math.sin(yaw)
        return x + c * dx_body - s * dy_body, y + s * dx_body + c * dy_body, yaw + w


BASE_MODELS: dict[str, BaseModel] = {
    "differential": BaseModel("differential", ("v", "omega"), (0, 2)),
    "holonomic": BaseModel("holonomic", ("vx", "vy", "wz"), (0, 1, 2)),
}


def base_model(kind: str | None) -> BaseModel | None:
    """The base model called ``kind``, or None for a fixed base; unknown kinds raise :class:`ModelError`."""
    if kind is None:
        return None
    try:
        return BASE_MODELS[kind]
    except (KeyError, TypeError):
        raise ModelError(f"unknown base kind {kind!r}; valid kinds: {', '.join(BASE_MODELS)}, or None for a fixed "
                         "base") from None
