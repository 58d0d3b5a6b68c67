"""The executive's parameters (wbc.executive.params): InsertionConfig and StrategyParams validate every field, and
the force safety limit is the moves' own."""

from __future__ import annotations

import math

import pytest

import wbc
from wbc.executive import InsertionConfig, StrategyParams


@pytest.mark.parametrize("field,value", [("touch_force", 12.0), ("spiral_pitch", 0.0), ("contact_gain", math.nan),
                                         ("max_attempts", 0), ("bottom_force", -70.0), ("alignment_frame", "")])
def test_bad_config_is_a_config_error(field, value):
    with pytest.raises(wbc.ConfigError, match=field if field != "bottom_force" else "safety_force"):
        InsertionConfig(**{field: value}).validate()


def test_the_safety_limit_is_defined_once():
    assert InsertionConfig().safety_force == wbc.moves.SAFETY_FORCE == wbc.moves.safety_constraint().bound == 60.0


@pytest.mark.parametrize("field,value,words", [
    ("search_timeout", 0.0, "positive number"), ("drive_timeout_margin", -1.0, "positive number"),
    ("halt_patience", math.inf, "positive number"), ("move_in_speed", True, "positive number"),
    ("move_in_tries", 0, "positive integer"), ("release_tries", 1.5, "positive integer"),
    ("drive_tolerance", (0.03,), "distance"), ("servo_step_tolerance", (5e-4, 0.0), "both positive"),
])
def test_bad_strategy_params_are_config_errors(field, value, words):
    StrategyParams().validate()
    with pytest.raises(wbc.ConfigError, match=f"StrategyParams.{field} must .*{words}"):
        StrategyParams(**{field: value}).validate()


def test_the_postures_are_read_from_the_params():
    """The executive's trees deploy and stow the arm to StrategyParams' postures (no other copy in the executive)."""
    import wbc.executive.strategies as strategies

    text = open(strategies.__file__).read()
    assert "p.deploy_arm" in text and "p.stow_arm" in text
    p = StrategyParams()
    assert len(p.deploy_arm) == len(p.stow_arm) == 7
