"""The approach to a far or oblique board before the averaging (:func:`wbc.executive.drive_up.approach_goal`): pure
geometry, no physics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from wbc.executive import StrategyParams
from wbc.executive.drive_up import approach_goal, park_goal


def _hole(x: float, y: float, facing: float, z: float = 0.9) -> np.ndarray:
    """A hole at (x, y, z) whose normal (z axis) points along the floor at yaw ``facing`` [rad], its x axis
    horizontal."""
    n = np.array([math.cos(facing), math.sin(facing), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    T = np.eye(4)
    T[:3, :3] = np.column_stack([np.cross(up, n), up, n])
    T[:3, 3] = (x, y, z)
    return T


P = StrategyParams()


def test_a_near_board_in_front_needs_no_approach():
    """1.5 m in front, and 2.3 m (beyond the approach's goal, within approach_far: readings still come)."""
    for bx in (-0.5, -1.3):
        goal, r, off = approach_goal(_hole(1.0, 0.0, math.pi), (bx, 0.1), P.approach_range, P.approach_far,
                                     P.approach_oblique)
        assert goal is None and r == pytest.approx(math.hypot(1.0 - bx, 0.1)) and off < P.approach_oblique


def test_a_far_board_is_approached_on_its_normal_facing_it():
    goal, r, off = approach_goal(_hole(1.0, 0.0, math.pi), (-1.8, 0.3), P.approach_range, P.approach_far,
                                 P.approach_oblique)
    assert r > P.approach_far and goal is not None
    assert goal == pytest.approx([1.0 - P.approach_range, 0.0, 0.0], abs=1e-12)


def test_an_oblique_board_is_approached_even_when_near():
    """1.5 m away but 60 deg off the board's normal: the tag looks thin; the goal is in front of it."""
    a = math.radians(60.0)
    base = (1.0 - 1.5 * math.cos(a), 1.5 * math.sin(a))
    goal, r, off = approach_goal(_hole(1.0, 0.0, math.pi), base, P.approach_range, P.approach_far, P.approach_oblique)
    assert r == pytest.approx(1.5) and off == pytest.approx(a) and goal is not None
    assert goal[1] == pytest.approx(0.0, abs=1e-12) and goal[2] == pytest.approx(0.0, abs=1e-12)


@given(st.floats(-math.pi, math.pi), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))
def test_the_goal_faces_the_hole_approach_range_out_like_the_park(facing, bx, by):
    T = _hole(0.5, -0.2, facing)
    goal, r, off = approach_goal(T, (bx, by), P.approach_range, P.approach_far, P.approach_oblique)
    if goal is None:
        assert r <= P.approach_far and off <= P.approach_oblique
        return
    assert math.hypot(goal[0] - 0.5, goal[1] + 0.2) == pytest.approx(P.approach_range)
    # the same heading as the park goal, which lies on the same normal nearer the board
    class Ctx:
        board = type("B", (), {"T_tag_hole": np.eye(4)})()
        params = P
    park = park_goal(Ctx(), T)
    assert math.cos(goal[2] - park[2]) == pytest.approx(1.0)
    assert math.hypot(goal[0] - park[0], goal[1] - park[1]) == pytest.approx(P.approach_range - P.park_distance)
