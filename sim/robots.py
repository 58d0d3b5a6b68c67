"""Controller models (wbc.RobotModel) of the robots described in ``wbc.sim``'s assets; importing this needs no MuJoCo.

The plant and the controller read the same description (DESIGN.md, boundary 2); these factories name its joints and
frames once, so that examples and tests do not repeat them.
"""

from __future__ import annotations

from wbc.sim.paths import MOBILE_WAM_XML

from wbc.model.robot_model import RobotModel

#: The mobile WAM's planar base joints: slide x [m], slide y [m], hinge yaw [rad].
MOBILE_WAM_BASE_JOINTS = ("base_x", "base_y", "base_yaw")
#: The WAM's arm joints, shoulder to wrist.
MOBILE_WAM_ARM_JOINTS = tuple(f"wam_j{i}" for i in range(1, 8))


def mobile_wam(base: str | None = "differential", ee_frame: str = "ee", collision_groups=None) -> RobotModel:
    """The controller's model of the mobile WAM of ``sim/assets/mobile_wam.xml``.

    ``base``: "differential" or "holonomic" (the base's control model over joints base_x, base_y, base_yaw), or None
    for a fixed WAM: the base joints (and the pan-tilt unit) are locked at zero and q, v are the arm joints
    wam_j1..wam_j7. ``ee_frame``: the controlled frame ("ee", the plug tip, or e.g. "flange").
    ``collision_groups``: with e.g. ``(1,)`` the model carries the geoms of those MuJoCo geom groups as its collision
    geometry (for :class:`wbc.constraints.CollisionAvoidance`; None: the description's colliding geoms).
    An unknown base kind raises :class:`wbc.ModelError` naming the valid ones.
    """
    if base is None:
        return RobotModel.from_mjcf(MOBILE_WAM_XML, ee_frame, arm_joints=MOBILE_WAM_ARM_JOINTS,
                                    collision_groups=collision_groups)
    return RobotModel.from_mjcf(MOBILE_WAM_XML, ee_frame, base_joints=MOBILE_WAM_BASE_JOINTS, base=base,
                                collision_groups=collision_groups)
