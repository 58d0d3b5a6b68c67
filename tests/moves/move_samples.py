"""Test helpers of the move-condition tests: a pose and a move sample built from a few fields."""

from __future__ import annotations

import numpy as np

from wbc.moves import MoveSample


def pose(R=None, p=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(4, 4) pose with rotation R (identity when None) and position p [m]."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = p
    return T


def sample(T=None, wrench=(0, 0, 0, 0, 0, 0), twist=None, T0=None, frames=None) -> MoveSample:
    """A MoveSample at time 0 with the ee at T (identity when None) and the given wrench, twist, start and frames."""
    T = pose() if T is None else T
    return MoveSample(0.0, T, np.asarray(wrench, dtype=float),
                      None if twist is None else np.asarray(twist, dtype=float), T0, frames or {})
