"""The control tick's compiled pose error (wbc.geometry.pose_error.pose_error_into) against the quaternion one."""

import numpy as np

from wbc.geometry.pose_error import pose_error, pose_error_into
from wbc.geometry.rotations import exp_so3


def test_pose_error_kernel_matches_quaternion_reference():
    rng = np.random.default_rng(2)
    for _ in range(50):
        T = np.eye(4)
        T[:3, :3] = exp_so3(rng.normal(size=3))
        T[:3, 3] = rng.normal(size=3)
        Td = np.eye(4)
        Td[:3, :3] = exp_so3(rng.normal(size=3))
        Td[:3, 3] = rng.normal(size=3)
        out = np.zeros(6)
        pose_error_into(T, Td, out)
        ref = pose_error(T, Td)
        assert np.abs(ref[3:]).max() > 1e-3
        assert np.allclose(out, ref, atol=1e-12)
