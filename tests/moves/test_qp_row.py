"""A condition used as a QP row (wbc.moves.qp_row): the row term is the condition itself, disarmed between moves; its
rows are the damper of their value (checked by finite differences) and a velocity row caps the QP's command."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import home, mobile_wam
from wbc.constraints import JointLimitDamper, LockedJoints, TickContext, VelocityLimit

import wbc
from wbc.moves import MoveConstraint, MoveConstraintRow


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
