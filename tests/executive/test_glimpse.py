"""The one-camera glimpses' estimate (:func:`wbc.executive.glimpse.glimpse_estimate`): the flip candidates chosen to
agree, the line's speed fitted only over enough glimpses, the prediction; and the shared line fit. Pure geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_approach import _hole

from wbc.executive.drive_up import floor_normal, line_fit
from wbc.executive.glimpse import MIN_GLIMPSES, MIN_SPAN, Glimpse, glimpse_estimate


def _tag(x: float, y: float, facing: float) -> np.ndarray:
    """A tag at (x, y, 1.0) whose normal (z) points along the floor at yaw ``facing`` [rad], its x axis horizontal."""
    return _hole(x, y, facing, 1.0)


def _flip(T: np.ndarray, angle: float) -> np.ndarray:
    """The other IPPE candidate's like: the tag turned by ``angle`` about its vertical, 2 cm off."""
    c, s = math.cos(angle), math.sin(angle)
    F = np.eye(4)
    F[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    out = T @ F
    out[:3, 3] += (0.02, 0.0, 0.0)
    return out


def _glimpses(facing: float, v: float, stamps, rng=None, wrong_first=()):
    """Glimpses of a tag facing ``facing`` moving at ``v`` [m/s] along its x axis; at the indices ``wrong_first``
    the flip candidate comes first."""
    out = []
    for k, t in enumerate(stamps):
        T = _tag(1.0, 0.0, facing)
        T[:3, 3] += v * t * T[:3, 0]
        if rng is not None:
            T[:3, 3] += rng.normal(0.0, 0.01, 3)
        cands = (T, _flip(T, 2.0))
        out.append(Glimpse(float(t), cands[::-1] if k in wrong_first else cands))
    return out


def test_the_flip_candidates_are_chosen_to_agree():
    """Two of seven glimpses give the wrong candidate first: the estimate's orientation is the truth's all the same."""
    est = glimpse_estimate(_glimpses(2.5, 0.0, np.linspace(0.0, 0.4, 7), wrong_first=(1, 4)))
    assert est is not None and not est.fitted
    assert float(floor_normal(est.T) @ floor_normal(_tag(0, 0, 2.5))) == pytest.approx(1.0, abs=1e-9)
    assert est.T[:3, 3] == pytest.approx([1.0, 0.0, 1.0], abs=1e-9)
    assert est.velocity == pytest.approx(np.zeros(3))
    assert est.at(10.0) == pytest.approx(est.T)


@settings(max_examples=25, deadline=None)
@given(facing=st.floats(-math.pi, math.pi), v=st.floats(-0.2, 0.2), seed=st.integers(0, 2**31 - 1))
def test_the_speed_is_fitted_over_enough_glimpses(facing, v, seed):
    """Twelve glimpses over 2 s with 1 cm noise: the speed along the board's x axis within 2 cm/s, the prediction
    10 s on within 0.25 m."""
    rng = np.random.default_rng(seed)
    stamps = np.sort(rng.uniform(0.0, 2.0, 12))
    stamps[0], stamps[-1] = 0.0, 2.0
    est = glimpse_estimate(_glimpses(facing, v, stamps, rng))
    assert est is not None and est.fitted and est.count == 12 and est.span == pytest.approx(2.0)
    x = _tag(0, 0, facing)[:3, 0]
    assert float(est.velocity @ x) == pytest.approx(v, abs=0.02)
    truth = _tag(1.0, 0.0, facing)[:3, 3] + v * 12.0 * x
    assert np.linalg.norm(est.at(12.0)[:3, 3] - truth) < 0.25


def test_too_few_or_too_short_glimpses_give_no_speed():
    short = glimpse_estimate(_glimpses(0.0, 0.1, np.linspace(0.0, 0.5 * MIN_SPAN, 10)))
    few = glimpse_estimate(_glimpses(0.0, 0.1, np.linspace(0.0, 2 * MIN_SPAN, MIN_GLIMPSES - 1)))
    for est in (short, few):
        assert est is not None and not est.fitted and not np.any(est.velocity)
    assert glimpse_estimate([]) is None
    assert glimpse_estimate([Glimpse(0.0, ())]) is None


def test_line_fit_gives_the_last_pose_and_the_speed_along_x():
    stamps = [0.0, 0.5, 1.0, 1.5]
    poses = []
    for t in stamps:
        T = _tag(0.0, 0.0, 1.0)
        T[:3, 3] += 0.1 * t * T[:3, 0] + np.array([0.0, 0.0, 0.01 * t])   # the vertical drift is not the line's
        poses.append(T)
    T, v = line_fit(stamps, poses)
    assert v == pytest.approx(0.1 * _tag(0, 0, 1.0)[:3, 0], abs=1e-12)
    assert T[:3, 3][:2] == pytest.approx(poses[-1][:3, 3][:2], abs=1e-12)
