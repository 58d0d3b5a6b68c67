"""The arm's named postures as MuJoCo reads them from the robot description: the MJCF keyframes of
``assets/mobile_wam.xml`` (DESIGN: the description is the one source of truth).

:data:`ARM_POSTURES` names them: ``deploy`` (the arm raised in front, the plug towards the board), ``stow`` (folded
over the base for driving) and ``ready``. A keyframe holds the file's full qpos; a posture is its 7 WAM joints
wam_j1..wam_j7 [rad], read at those joints' qpos addresses.
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np
from wbc.sim.paths import MOBILE_WAM_XML
from wbc.sim.scene import ARM_JOINTS

from wbc.errors import ConfigError

#: the named postures every robot description of the package defines as keyframes
ARM_POSTURES = ("deploy", "stow", "ready")


def keyframe_arm(model: mujoco.MjModel, name: str) -> np.ndarray:
    """(7,) the arm joints [rad] of keyframe ``name`` of a compiled ``model`` (the robot's or a scene's that includes
    it); an unknown name raises :class:`wbc.ConfigError` naming the model's keyframes."""
    try:
        key = model.key(name)
    except KeyError:
        names = [model.key(i).name for i in range(model.nkey)]
        raise ConfigError(f"unknown posture {name!r}; the description's keyframes: {', '.join(names) or 'none'}") \
            from None
    adr = [int(model.joint(j).qposadr[0]) for j in ARM_JOINTS]
    return np.array(key.qpos[adr], dtype=float)


@functools.cache
def _postures(path: str) -> dict[str, tuple[float, ...]]:
    model = mujoco.MjModel.from_xml_path(path)
    return {model.key(i).name: tuple(keyframe_arm(model, model.key(i).name)) for i in range(model.nkey)}


def arm_posture(name: str, path: str = MOBILE_WAM_XML) -> np.ndarray:
    """(7,) a new array of the arm joints [rad] of posture ``name`` (one of :data:`ARM_POSTURES`) in the robot
    description at ``path`` (default: the mobile WAM's); read once per file."""
    postures = _postures(str(path))
    if name not in postures:
        raise ConfigError(f"unknown posture {name!r}; the description's keyframes: {', '.join(postures) or 'none'}")
    return np.array(postures[name])
