"""The search plan of the force insertion's retries (wbc.executive.search_plan): resume inside a find that did not
hold, sweep again between a full sweep's turns, repeat when no spiral ran."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc.executive import AttemptResult, InsertionConfig, PhaseOutcome, SearchPlan, next_search


def _attempt(index, find_ok, phase_list=("approach", "touch", "find_hole")):
    phases = [PhaseOutcome(n, "completed", n != "find_hole" or find_ok, "", 0.0, 1.0, None, [0, 0, 0], 0.0, "")
              for n in phase_list]
    return AttemptResult(index, phases, "", False, 0.0, 1.0)


def test_next_search_resumes_inside_a_find_that_did_not_hold_and_interleaves_a_full_sweep():
    cfg = InsertionConfig()
    axes = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    center = np.zeros(3)
    path = np.array([[0.0, 0.0, 0.0], [0.004, 0.0, 0.0], [0.0, 0.009, 0.0]])
    plan = next_search(SearchPlan(), _attempt(1, True), path, center, axes, cfg)
    assert plan.start_radius == pytest.approx(0.006) and plan.phase == pytest.approx(math.pi)
    full = np.array([[0.0, 0.0, 0.0], [0.0, -0.0249, 0.0]])
    plan2 = next_search(plan, _attempt(2, False), full, center, axes, cfg)
    assert plan2.start_radius == 0.0 and plan2.phase == pytest.approx(1.5 * math.pi)
    # the board not found: nothing learned, the same spiral again
    plan3 = next_search(plan2, _attempt(3, False, ("approach", "touch")), None, None, None, cfg)
    assert (plan3.start_radius, plan3.phase) == (plan2.start_radius, plan2.phase)
