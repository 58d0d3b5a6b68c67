"""The compatibility constructor MoveConstraint (wbc.moves.move_constraint) over the three uses of a condition:
validation at construction with messages naming the choices, axis spellings, relation aliases and names, the envelope
and the stop conditions of MoveConstraint.until, and the regulator's error."""

from __future__ import annotations

import json

import pytest
from conftest import mobile_wam
from move_samples import sample as _sample

import wbc
from wbc.moves import MoveConstraint


# ---------------------------------------------------------------------------------------------- validation
@pytest.mark.parametrize("axes", ["xy", ("x", "y"), "x y", ["x", "y"], "y,x", ("xy",)])
def test_axis_spellings_of_one_magnitude_agree(axes):
    c = MoveConstraint("force", axes, "<", 20.0)
    assert c.axes == ("x", "y") and c.magnitude and c.linear
    assert c.measure(_sample(wrench=(3.0, -4.0, 7.0, 0, 0, 0))) == pytest.approx(5.0)


def test_single_axes_and_angular_axes():
    assert MoveConstraint("force", "z", "<", 1.0).axes == ("z",)
    assert MoveConstraint("force", ("Z",), "<", 1.0).axes == ("z",)
    c = MoveConstraint("velocity", ("yaw", "roll"), "<", 1.0)
    assert c.axes == ("roll", "yaw") and c.magnitude and not c.linear and c.unit == "rad/s"
    assert MoveConstraint("force", "xyz", "<", 60.0).axes == ("x", "y", "z")


@pytest.mark.parametrize("kwargs, words", [
    (dict(quantity="torque"), ["unknown quantity", "position, velocity, force"]),
    (dict(axes="w"), ["unknown axis", "x, y, z, roll, pitch, yaw"]),
    (dict(axes="xx"), ["repeated"]),
    (dict(axes=("x", "roll")), ["mixes linear and angular"]),
    (dict(axes=""), ["no axis"]),
    (dict(axes=3), ["axes must be"]),
    (dict(relation="~"), ["unknown relation", "'<', '>', '='"]),
    (dict(mode="soft"), ["unknown mode", "hard, regulator, row"]),
    (dict(mode="regulator"), ["regulator needs a gain"]),
    (dict(mode="regulator", gain=0.0), ["gain must be positive"]),
    (dict(mode="regulator", gain=float("nan")), ["gain must be a finite"]),
    (dict(gain=0.001), ["gain applies only to mode 'regulator'", "hard limit"]),
    (dict(mode="row", quantity="position", gain=0.001), ["gain applies only"]),
    (dict(bound=float("nan")), ["bound must be a finite number"]),
    (dict(bound=float("inf")), ["bound must be a finite number"]),
    (dict(bound="12"), []),
    (dict(bound="twelve"), ["bound must be a finite number"]),
    (dict(bound=True), ["bound must be a finite number"]),
    (dict(mode="row"), ["force cannot be a QP row"]),
    (dict(mode="row", quantity="position", axes="xy"), ["single axis"]),
    (dict(mode="row", quantity="position", axes="roll"), ["linear axes"]),
    (dict(mode="regulator", gain=0.001, quantity="position"), ["quantity 'force'"]),
    (dict(mode="regulator", gain=0.001, axes="yaw"), ["linear axes"]),
    (dict(relation="="), ["needs a tolerance"]),
    (dict(relation="=", tolerance=-1.0), ["non-negative"]),
    (dict(tolerance=1.0), ["only to relation '='"]),
    (dict(frame=""), ["frame must be"]),
    (dict(row_gain=5.0), ["row_gain applies only"]),
    (dict(max_speed=0.1), ["max_speed applies only"]),
])
def test_bad_specs_raise_at_construction_naming_the_choices(kwargs, words):
    args = dict(quantity="force", axes="z", relation="<", bound=-12.0)
    args.update(kwargs)
    if not words:       # a numeric string is a number
        assert MoveConstraint(**args).bound == 12.0
        return
    with pytest.raises(wbc.ConstraintSpecError) as info:
        MoveConstraint(**args)
    assert isinstance(info.value, wbc.WbcError)
    for w in words:
        assert w in str(info.value)


def test_frames_are_checked_against_the_robot():
    robot = mobile_wam("differential")
    for frame in ("ee", "world", "wam_link3", "base"):
        MoveConstraint("force", "z", "<", 1.0, frame=frame, robot=robot)
    c = MoveConstraint("force", "z", "<", 1.0, frame="gripper_tip")      # not checked until bound to a robot
    with pytest.raises(wbc.ConstraintSpecError, match="unknown frame 'gripper_tip'.*wam_link3"):
        c.validate_frame(robot)
    with pytest.raises(wbc.ConstraintSpecError, match="valid frames"):
        MoveConstraint("force", "z", "<", 1.0, frame="nowhere", robot=robot)


def test_relation_aliases_and_names():
    c = MoveConstraint("force", "z", "<=", -12.0)
    assert c.relation == "<" and c.name == "force z < -12 N (ee)"
    assert MoveConstraint("force", "xy", ">=", 1.0).relation == ">"
    e = MoveConstraint("force", "z", "==", -14.0, tolerance=2.0, name="hold")
    assert e.relation == "=" and e.name == "hold" and "+- 2" in e.describe()
    json.dumps(e.to_dict())


# ---------------------------------------------------------------------------------------------- semantics
def test_envelope_and_until():
    lt = MoveConstraint("force", "z", "<", 20.0)
    assert lt.satisfied(19.9) and not lt.satisfied(20.0) and not lt.satisfied(25.0)
    gt = MoveConstraint("force", "z", ">", -12.0)
    assert gt.satisfied(-11.0) and not gt.satisfied(-12.0)
    eq = MoveConstraint("force", "z", "=", -14.0, tolerance=2.0)
    assert eq.satisfied(-12.5) and eq.satisfied(-15.9) and not eq.satisfied(-16.5)
    touch = MoveConstraint.until("force", "z", "<=", -12.0)
    assert touch.mode == "hard" and touch.relation == ">" and touch.bound == -12.0
    assert touch.satisfied(-5.0) and not touch.satisfied(-12.0) and not touch.satisfied(-13.0)
    assert "<= -12" in touch.name
    pull = MoveConstraint.until("force", "z", ">", 20.0, name="check")
    assert pull.relation == "<" and pull.name == "check"
    with pytest.raises(wbc.ConstraintSpecError, match="stop relation"):
        MoveConstraint.until("force", "z", "=", 1.0)


def test_regulator_error_only_while_violated_except_for_equality():
    eq = MoveConstraint("force", "z", "=", -14.0, mode="regulator", gain=0.0015, tolerance=2.0)
    assert eq.error(-14.0) == 0.0 and eq.error(-20.0) == pytest.approx(-6.0) and eq.error(-13.0) == 1.0
    assert eq.error(-15.0) == pytest.approx(-1.0)      # inside the tolerance: still regulated
    lt = MoveConstraint("force", "z", "<", 20.0, mode="regulator", gain=0.001)
    assert lt.error(19.0) == 0.0 and lt.error(25.0) == pytest.approx(5.0)
    gt = MoveConstraint("force", "z", ">", -30.0, mode="regulator", gain=0.001)
    assert gt.error(-10.0) == 0.0 and gt.error(-35.0) == pytest.approx(-5.0)
