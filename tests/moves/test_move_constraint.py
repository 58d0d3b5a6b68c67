"""The constrained-move constraint spec (wbc.moves.conditions): validation at construction, what each
quantity measures from a sample, the envelope and regulator-error semantics, and the QP row it compiles to."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import home, mobile_wam
from wbc.constraints import JointLimitDamper, LockedJoints, TickContext, VelocityLimit

import wbc
from wbc.geometry.rotations import exp_so3, matrix_from_rpy
from wbc.moves.conditions import MoveConstraint, MoveConstraintRow, MoveSample


def _pose(R=None, p=(0.0, 0.0, 0.0)) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = p
    return T


def _sample(T=None, wrench=(0, 0, 0, 0, 0, 0), twist=None, T0=None, frames=None) -> MoveSample:
    T = _pose() if T is None else T
    return MoveSample(0.0, T, np.asarray(wrench, dtype=float),
                      None if twist is None else np.asarray(twist, dtype=float), T0, frames or {})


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


# ---------------------------------------------------------------------------------------------- rows
def test_row_term_is_cached_and_only_for_row_mode():
    c = MoveConstraint("position", "x", "<", 0.01, mode="row")
    assert isinstance(c.row(), MoveConstraintRow) and c.row() is c.row()
    with pytest.raises(wbc.ConstraintSpecError, match="only mode 'row'"):
        MoveConstraint("force", "z", "<", 1.0).row()


@pytest.mark.parametrize("frame", ["ee", "world", "wam_link2"])
@pytest.mark.parametrize("relation", ["<", ">", "="])
def test_position_row_is_the_damper_of_its_value(frame, relation):
    """Rows are g v <= h (or = b) with g the value's rate along the inputs: checked by finite differences through
    the robot's control model (the value's change must be non-zero first)."""
    robot = mobile_wam("differential")
    q = home(robot)
    T0 = robot.fk(q)
    kw = dict(tolerance=0.001) if relation == "=" else {}
    c = MoveConstraint("position", "y", relation, 0.02, mode="row", frame=frame, row_gain=5.0, **kw)
    term = c.row()
    ctx = TickContext(0.002, np.zeros(robot.nv))
    assert term.compute(robot, robot.kinematics(q), ctx).inactive            # disarmed: no rows
    term.arm(T0)
    q1 = robot.integrate(q, np.r_[0.0, 0.0, 0.05 * np.ones(7)], 1.0)

    def value(qq):
        Tf = T0 if frame == "ee" else (np.eye(4) if frame == "world" else robot.fk(q1, frame))
        return float(Tf[:3, 1] @ (robot.fk(qq)[:3, 3] - Tf[:3, 3]))

    kin = robot.kinematics(q1)
    con = term.compute(robot, kin, ctx)
    G, h = (con.A, con.b) if relation == "=" else (con.G, con.h)
    sign = -1.0 if relation == ">" else 1.0
    eps = 1e-6
    fd = np.array([(value(robot.integrate(q1, eps * e, 1.0)) - value(robot.integrate(q1, -eps * e, 1.0))) / (2 * eps)
                   for e in np.eye(robot.nv)])
    assert np.abs(fd).max() > 1e-2
    if frame != "wam_link2":        # a moving frame's own motion is not differentiated (documented)
        np.testing.assert_allclose(sign * G[0], fd, atol=1e-6)
    assert h[0] == pytest.approx(5.0 * sign * (0.02 - value(q1)))
    term.disarm()
    assert term.compute(robot, kin, ctx).inactive


def test_velocity_row_caps_the_qp_command():
    """A QP with a velocity row "ee speed along world x < 0.02 m/s" chasing a target 10 cm ahead along x."""
    robot = mobile_wam("differential")
    q = home(robot)
    cap = MoveConstraint("velocity", "x", "<", 0.02, mode="row", frame="world")
    ctrl = wbc.QPController(robot, constraints=[JointLimitDamper(), VelocityLimit(), LockedJoints(["base"]),
                                                cap.row()])
    T = robot.fk(q)
    target = T.copy()
    target[0, 3] += 0.1
    free = wbc.QPController(robot, constraints=[JointLimitDamper(), VelocityLimit(), LockedJoints(["base"])])
    v_free = free.velocity(q, target)
    J = robot.jacobian(q)
    assert (J @ v_free)[0] > 0.1                 # unconstrained it would go much faster
    v = ctrl.velocity(q, target)                 # disarmed: same as free
    assert (J @ v)[0] == pytest.approx((J @ v_free)[0], rel=1e-3)
    cap.row().arm(T)
    v = ctrl.velocity(q, target)
    assert (J @ v)[0] == pytest.approx(0.02, abs=1e-5)
    cap.row().disarm()
