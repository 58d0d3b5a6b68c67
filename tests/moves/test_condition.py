"""What a condition measures from a sample (wbc.moves.condition): forces, positions and velocities in the ee, world
and named frames, magnitudes, Euler angles and rotation angles, and the direction of a regulated axis."""

from __future__ import annotations

import math

import numpy as np
import pytest
from move_samples import pose as _pose
from move_samples import sample as _sample

import wbc
from wbc.geometry.rotations import exp_so3, matrix_from_rpy
from wbc.moves import MoveConstraint


# ---------------------------------------------------------------------------------------------- measurement
def test_force_in_ee_world_and_named_frames():
    R = matrix_from_rpy(0.3, -0.5, 1.1)
    F = np.array([1.0, 2.0, -12.0, 0.1, -0.2, 0.3])
    Tf = _pose(matrix_from_rpy(0.0, 0.0, 0.7), (1.0, 2.0, 0.5))
    s = _sample(_pose(R, (0.4, 0.1, 1.0)), wrench=F, frames={"base": Tf})
    assert MoveConstraint("force", "z", "<", 0.0).measure(s) == pytest.approx(-12.0)
    world = R @ F[:3]
    for k, ax in enumerate("xyz"):
        assert MoveConstraint("force", ax, "<", 0.0, frame="world").measure(s) == pytest.approx(world[k])
        assert MoveConstraint("force", ax, "<", 0.0, frame="base").measure(s) == pytest.approx(
            (Tf[:3, :3].T @ world)[k])
    assert MoveConstraint("force", "xyz", "<", 0.0, frame="world").measure(s) == pytest.approx(np.linalg.norm(F[:3]))
    assert MoveConstraint("force", "roll", "<", 0.0).measure(s) == pytest.approx(0.1)
    assert MoveConstraint("force", "yaw", "<", 0.0, frame="world").measure(s) == pytest.approx((R @ F[3:])[2])
    with pytest.raises(wbc.ConstraintSpecError, match="no pose of frame 'tilt'"):
        MoveConstraint("force", "z", "<", 0.0, frame="tilt").measure(s)


def test_position_in_ee_frame_is_the_displacement_from_the_start_pose():
    R0 = matrix_from_rpy(0.2, 0.4, -0.6)
    T0 = _pose(R0, (1.0, 0.5, 0.8))
    d = np.array([0.01, -0.02, 0.03])           # start-frame displacement
    T = _pose(R0 @ exp_so3(np.array([0.0, 0.0, 0.1])), T0[:3, 3] + R0 @ d)
    s = _sample(T, T0=T0)
    for k, ax in enumerate("xyz"):
        assert MoveConstraint("position", ax, "<", 1.0).measure(s) == pytest.approx(d[k])
        assert MoveConstraint("position", ax, "<", 9.0, frame="world").measure(s) == pytest.approx(T[k, 3])
    assert MoveConstraint("position", "xyz", "<", 1.0).measure(s) == pytest.approx(np.linalg.norm(d))
    assert MoveConstraint("position", "yaw", "<", 1.0).measure(s) == pytest.approx(0.1)
    assert MoveConstraint("position", "roll", "<", 1.0).measure(s) == pytest.approx(0.0, abs=1e-12)
    # a magnitude of angles is the rotation angle
    s2 = _sample(_pose(R0 @ exp_so3(np.array([0.3, -0.2, 0.1]))), T0=_pose(R0))
    assert MoveConstraint("position", ("roll", "pitch", "yaw"), "<", 1.0).measure(s2) == pytest.approx(
        math.sqrt(0.14))
    # world Euler angles follow R = Rz(yaw) Ry(pitch) Rx(roll)
    s3 = _sample(_pose(matrix_from_rpy(0.3, -0.4, 1.2)))
    got = [MoveConstraint("position", a, "<", 9.0, frame="world").measure(s3) for a in ("roll", "pitch", "yaw")]
    assert got == pytest.approx([0.3, -0.4, 1.2])


def test_velocity_components():
    R = matrix_from_rpy(0.0, 0.5, 0.0)
    tw = np.array([0.1, 0.0, -0.2, 0.0, 0.3, 0.0])
    s = _sample(_pose(R), twist=tw)
    assert MoveConstraint("velocity", "z", "<", 1.0, frame="world").measure(s) == pytest.approx(-0.2)
    assert MoveConstraint("velocity", "x", "<", 1.0).measure(s) == pytest.approx((R.T @ tw[:3])[0])
    assert MoveConstraint("velocity", "xyz", "<", 1.0).measure(s) == pytest.approx(math.hypot(0.1, 0.2))
    assert MoveConstraint("velocity", "pitch", "<", 1.0).measure(s) == pytest.approx(0.3)
    with pytest.raises(wbc.ConstraintSpecError, match="no twist"):
        MoveConstraint("velocity", "x", "<", 1.0).measure(_sample())


def test_direction_of_a_regulated_axis_and_of_a_magnitude():
    R = matrix_from_rpy(0.1, 0.2, 0.3)
    s = _sample(_pose(R), wrench=(3.0, 4.0, -9.0, 0, 0, 0))
    reg_z = MoveConstraint("force", "z", "=", -14.0, mode="regulator", gain=0.001, tolerance=1.0)
    assert reg_z.direction(s) == pytest.approx(R[:, 2])
    reg_xy = MoveConstraint("force", "xy", "<", 2.0, mode="regulator", gain=0.001)
    assert reg_xy.direction(s) == pytest.approx(R @ np.array([0.6, 0.8, 0.0]))
    assert not reg_xy.direction(_sample(_pose(R))).any()
