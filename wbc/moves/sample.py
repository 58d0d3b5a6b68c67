"""MoveSample: what a constrained move's conditions see at one control tick (built by the move runner)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wbc.errors import ConstraintSpecError


@dataclass
class MoveSample:
    """What the constraints of a move see at one control tick (world = the robot's own world estimate, SI units).

    ``T_world_ee`` (4, 4) the ee pose; ``wrench_ee`` (6,) [F [N]; tau [Nm]] the estimated wrench of the environment
    on the ee in the ee's axes (:meth:`wbc.robot_interface.RobotInterface.ee_wrench`); ``twist`` (6,) [v [m/s];
    w [rad/s]] the ee twist in world axes (None when no constraint needs it); ``T_world_start`` the ee pose at the
    move's start (the "ee" frame of positions; defaults to ``T_world_ee``); ``frames`` the world poses of the named
    frames the constraints use; ``t`` [s] the robot's clock; ``q`` the model configuration it was computed at.
    """

    t: float
    T_world_ee: np.ndarray
    wrench_ee: np.ndarray
    twist: np.ndarray | None = None
    T_world_start: np.ndarray | None = None
    frames: dict[str, np.ndarray] = field(default_factory=dict)
    q: np.ndarray | None = None

    def frame_pose(self, name: str) -> np.ndarray:
        """T_world_<name> of a named frame in :attr:`frames` (``"world"`` is the identity)."""
        if name == "world":
            return np.eye(4)
        try:
            return self.frames[name]
        except KeyError:
            raise ConstraintSpecError(f"the sample carries no pose of frame {name!r}; it has: "
                                      f"{', '.join(sorted(self.frames)) or 'none'}") from None
