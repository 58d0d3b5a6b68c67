"""Shared fixtures and helpers: the mobile WAM models (built once per session), its deployed pose, SO(3) log.

Also the skip policy (tests/skip_policy.py): a skip fails the run unless its reason starts with "optional hardware:".
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
import wbc.sim
from skip_policy import (  # noqa: F401  (pytest hooks, re-exported so that pytest finds them here)
    pytest_collectreport,
    pytest_runtest_logreport,
    pytest_sessionfinish,
    pytest_sessionstart,
    pytest_terminal_summary,
)

import wbc

# Offscreen rendering through EGL, set before any test module imports mujoco (wbc.sim.plant and wbc.sim.scene set the
# same default when imported, but a test module may import mujoco first).
os.environ.setdefault("MUJOCO_GL", "egl")

#: Arm joints wam_j1..wam_j7 [rad] of the pose used as "home" by the tests: the description's ``ready`` posture.
HOME_ARM = wbc.sim.arm_posture("ready")
BASE_JOINTS = ("base_x", "base_y", "base_yaw")
ARM_JOINTS = tuple(f"wam_j{i}" for i in range(1, 8))


def log_so3(R: np.ndarray) -> np.ndarray:
    """Rotation vector w with exp([w]x) = R (angle below pi), computed independently of the package."""
    c = max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))
    th = math.acos(c)
    vee = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-8:
        return 0.5 * vee
    return th / (2.0 * math.sin(th)) * vee


def home(robot: wbc.RobotModel) -> np.ndarray:
    """The home pose: base at the origin, arm at HOME_ARM (the ``ready`` posture)."""
    q = robot.neutral()
    q[robot.arm_idx] = HOME_ARM
    return q


_ROBOTS: dict = {}


def mobile_wam(kind: str | None) -> wbc.RobotModel:
    """One RobotModel per base kind for the whole session (building one parses the MJCF)."""
    if kind not in _ROBOTS:
        _ROBOTS[kind] = wbc.sim.mobile_wam(kind)
    return _ROBOTS[kind]


@pytest.fixture(params=["differential", "holonomic", None], ids=["differential", "holonomic", "fixed"])
def any_robot(request) -> wbc.RobotModel:
    return mobile_wam(request.param)


@pytest.fixture(params=["differential", "holonomic"])
def mobile_robot(request) -> wbc.RobotModel:
    return mobile_wam(request.param)


@pytest.fixture(scope="module")
def robot() -> wbc.RobotModel:
    """The mobile WAM with its differential base (test modules may override this fixture)."""
    return mobile_wam("differential")


@pytest.fixture(scope="module")
def scene():
    """The default MuJoCo scene (board in front of the robot), built once per module."""
    from wbc.sim import build_scene

    return build_scene()
