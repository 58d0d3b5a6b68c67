"""The three uses of a condition (wbc.moves.HardStop, Regulator, QpRow): each takes and validates only its own
parameters and refuses another use's with a ConstraintSpecError naming the use it belongs to; MoveConstraint builds
the use its mode names; the move runner takes the uses and refuses a bare condition."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import mobile_wam

import wbc
from wbc.moves import (
    Condition,
    HardStop,
    MoveConstraint,
    MoveExecution,
    QpRow,
    Regulator,
    Velocity,
    make_controller,
    safety_constraint,
)

FORCE_Z = ("force", "z", "<", 20.0)
POSITION_X = ("position", "x", "<", 0.01)


@pytest.mark.parametrize("use, args, kwargs", [
    (HardStop, FORCE_Z, {}),
    (Regulator, FORCE_Z, {"gain": 0.001, "max_speed": 0.05}),
    (QpRow, POSITION_X, {"row_gain": 5.0}),
])
def test_each_use_is_a_condition_and_a_move_constraint(use, args, kwargs):
    c = use(*args, **kwargs)
    assert isinstance(c, Condition) and isinstance(c, MoveConstraint) and type(c) is use
    assert issubclass(use, MoveConstraint)
    assert c.mode == {HardStop: "hard", Regulator: "regulator", QpRow: "row"}[use]
    d = c.to_dict()
    json.dumps(d)
    assert list(d) == ["name", "quantity", "axes", "frame", "relation", "bound", "tolerance", "mode", "gain", "unit"]
    assert d["mode"] == c.mode and d["gain"] == kwargs.get("gain")
    assert type(c).__name__ in repr(c)


def test_move_constraint_builds_the_use_its_mode_names():
    assert type(MoveConstraint(*FORCE_Z)) is HardStop
    assert type(MoveConstraint(*FORCE_Z, mode="hard")) is HardStop
    reg = MoveConstraint("force", "z", "=", -14.0, mode="regulator", gain=0.0015, tolerance=2.0)
    assert type(reg) is Regulator and reg.gain == 0.0015 and reg.tolerance == 2.0
    row = MoveConstraint(*POSITION_X, mode="row", row_gain=4.0)
    assert type(row) is QpRow and row.row_gain == 4.0
    stop = MoveConstraint.until("force", "z", "<=", -12.0, name="touch")
    same = HardStop.until("force", "z", "<=", -12.0, name="touch")
    assert type(stop) is HardStop and stop.describe() == same.describe() and stop.name == same.name == "touch"
    assert HardStop.until("force", "z", "<=", -12.0).name == "force z <= -12 (ee)"
    assert not isinstance(Condition(*FORCE_Z), MoveConstraint)      # a bare condition is no use


@pytest.mark.parametrize("use, args, param, value, owner", [
    (HardStop, FORCE_Z, "gain", 0.001, "Regulator"),
    (HardStop, FORCE_Z, "max_speed", 0.1, "Regulator"),
    (HardStop, FORCE_Z, "row_gain", 5.0, "QpRow"),
    (Regulator, FORCE_Z, "row_gain", 5.0, "QpRow"),
    (QpRow, POSITION_X, "gain", 0.001, "Regulator"),
    (QpRow, POSITION_X, "max_speed", 0.1, "Regulator"),
    (Condition, FORCE_Z, "gain", 0.001, "Regulator"),
    (Condition, POSITION_X, "row_gain", 5.0, "QpRow"),
])
def test_each_use_refuses_the_parameters_of_the_others(use, args, param, value, owner):
    kwargs = {"gain": 0.001} if use is Regulator else {}
    kwargs[param] = value
    with pytest.raises(wbc.ConstraintSpecError) as info:
        use(*args, **kwargs)
    msg = str(info.value)
    assert f"{param} applies only to" in msg and f"wbc.moves.{owner}" in msg and f"a {use.__name__} takes none" in msg


def test_an_explicit_none_is_the_absence_of_a_parameter():
    assert HardStop(*FORCE_Z, gain=None, max_speed=None, row_gain=None).mode == "hard"
    assert QpRow(*POSITION_X, gain=None).row_gain == 10.0


@pytest.mark.parametrize("use, args", [(HardStop, FORCE_Z), (Regulator, FORCE_Z), (QpRow, POSITION_X)])
def test_an_unknown_parameter_is_a_spec_error_naming_the_valid_ones(use, args):
    kwargs = {"gain": 0.001} if use is Regulator else {}
    with pytest.raises(wbc.ConstraintSpecError, match="unknown parameter 'gian'.*quantity, axes, relation, bound"):
        use(*args, gian=0.001, **kwargs)


def test_each_use_validates_its_own_parameters():
    with pytest.raises(wbc.ConstraintSpecError, match="regulator needs a gain"):
        Regulator(*FORCE_Z)
    with pytest.raises(wbc.ConstraintSpecError, match="gain must be positive"):
        Regulator(*FORCE_Z, gain=-1.0)
    with pytest.raises(wbc.ConstraintSpecError, match="max_speed must be positive"):
        Regulator(*FORCE_Z, gain=0.001, max_speed=0.0)
    with pytest.raises(wbc.ConstraintSpecError, match="quantity 'force'"):
        Regulator(*POSITION_X, gain=0.001)
    with pytest.raises(wbc.ConstraintSpecError, match="force cannot be a QP row"):
        QpRow(*FORCE_Z)
    with pytest.raises(wbc.ConstraintSpecError, match="row_gain must be positive"):
        QpRow(*POSITION_X, row_gain=0.0)
    with pytest.raises(wbc.ConstraintSpecError, match="row_gain applies only to position rows"):
        QpRow("velocity", "x", "<", 0.1, row_gain=5.0)
    with pytest.raises(wbc.ConstraintSpecError, match="stop relation"):
        HardStop.until("force", "z", "=", 1.0)
    # the shared fields are the condition's, whatever the use
    for use, kwargs in ((HardStop, {}), (Regulator, {"gain": 0.001}), (QpRow, {})):
        with pytest.raises(wbc.ConstraintSpecError, match="needs a tolerance"):
            use("position" if use is QpRow else "force", "x", "=", 0.0, **kwargs)


def test_only_a_qp_row_is_a_row_term():
    row = QpRow(*POSITION_X)
    assert row.row() is row and isinstance(row, wbc.constraints.ConstraintTerm) and not row.armed
    row.arm(np.eye(4))
    assert row.armed
    row.disarm()
    for c in (HardStop(*FORCE_Z), Regulator(*FORCE_Z, gain=0.001)):
        with pytest.raises(wbc.ConstraintSpecError, match="only mode 'row'"):
            c.row()
    ctrl = make_controller(mobile_wam("differential"), rows=[row])
    assert any(t is row for t in ctrl.constraints)


def test_the_runner_takes_the_uses_and_refuses_a_bare_condition():
    model = mobile_wam("differential")
    with pytest.raises(wbc.ConfigError, match="constraints must be wbc.moves.HardStop, Regulator or QpRow"):
        MoveExecution(None, None, model, Velocity(np.zeros(6)), [Condition(*FORCE_Z)])
    safety = safety_constraint(30.0)
    assert type(safety) is HardStop and safety.name == "safety_force" and safety.bound == 30.0
    assert safety.axes == ("x", "y", "z") and safety.relation == "<"
