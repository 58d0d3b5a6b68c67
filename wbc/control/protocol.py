"""The controller protocol: what a move, an executive or a benchmark may ask of any controller.

:class:`wbc.RMRC`, :class:`wbc.QPController` and :class:`wbc.PlacoController` implement it; code above the
controllers reads these attributes and nothing else (no signature or attribute probing).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from wbc.model.robot_model import RobotModel


@runtime_checkable
class Controller(Protocol):
    """A whole-body controller over a :class:`wbc.RobotModel`'s control inputs.

    ``velocity(q, T_world_target, twist=None)``: the command v (nv,) [m/s, rad/s] at configuration q (nq,) that
    drives the end-effector to the world pose ``T_world_target`` (4, 4), finite and within the robot's velocity
    limits; ``twist`` is the target's own world twist [v; w] (6,) [m/s; rad/s] when it moves (fed forward), None
    for a still target. ``tracking_gain`` [1/s]: the pose task's rate gain (the linear one), so that a caller can
    lead a reference by v / gain where it cannot feed a twist forward. ``status``: the last call's outcome in words
    ("solved", "ok", "fallback: ..."). ``robot``: the model whose inputs v are; ``dt`` [s] the control period.
    """

    robot: RobotModel
    dt: float

    @property
    def tracking_gain(self) -> float: ...

    @property
    def status(self) -> str: ...

    def velocity(self, q: np.ndarray, T_world_target: np.ndarray, /,
                 twist: np.ndarray | None = None) -> np.ndarray: ...


def takes_twist(controller: object) -> bool:
    """Whether ``controller`` implements :class:`Controller` (and so takes a feed-forward twist)."""
    return isinstance(controller, Controller)


def tracking_gain_of(controller: object) -> float | None:
    """The :class:`Controller`'s ``tracking_gain`` [1/s], or None for an object that does not implement it."""
    return float(controller.tracking_gain) if isinstance(controller, Controller) else None
