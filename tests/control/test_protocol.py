"""The controller protocol (wbc.control.protocol.Controller) and the factory: every controller implements it, and
callers read its attributes instead of probing."""

import numpy as np
import pytest
import wbc.sim

import wbc
import wbc.moves
from wbc.control import factory
from wbc.control.protocol import Controller, takes_twist, tracking_gain_of


@pytest.fixture(scope="module")
def robot():
    return wbc.sim.mobile_wam("differential")


@pytest.mark.parametrize("cls", ["RMRC", "QPController", "PlacoController"])
def test_every_controller_implements_the_protocol(robot, cls):
    ctrl = getattr(wbc, cls)(robot, dt=0.002)
    assert isinstance(ctrl, Controller) and takes_twist(ctrl)
    assert ctrl.robot is robot and ctrl.dt == 0.002
    assert ctrl.tracking_gain == tracking_gain_of(ctrl) == 4.0
    q = robot.neutral()
    q[robot.arm_idx] = [0.0, 0.6, 0.0, 1.8, 0.0, 0.6, 0.0]
    T = robot.fk(q)
    T[:3, 3] += 0.01
    v_still = ctrl.velocity(q, T)
    v_moving = ctrl.velocity(q, T, np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0]))     # the twist, positionally
    assert v_still.shape == (robot.nv,) and not np.allclose(v_still, v_moving)
    assert ctrl.status in ("solved", "ok")


def test_the_gain_is_the_pose_tasks(robot):
    assert wbc.RMRC(robot, k_lin=2.5).tracking_gain == 2.5
    qp = wbc.QPController(robot)
    qp.frame_task.gain = 3.0
    assert qp.tracking_gain == 3.0


def test_an_object_without_the_protocol_is_not_a_controller():
    class Bare:
        def velocity(self, q, target):
            return q

    assert not takes_twist(Bare()) and tracking_gain_of(Bare()) is None


def test_make_controller_is_one_function_from_control():
    assert wbc.make_controller is wbc.moves.make_controller is factory.make_controller
    assert wbc.control.make_controller is factory.make_controller and wbc.control.Controller is Controller


def test_make_controller_refuses_rows_that_are_not_row_conditions(robot):
    with pytest.raises(wbc.ConfigError, match="rows must be"):
        factory.make_controller(robot, "qp", rows=["force z < 3"])
    hard = wbc.moves.MoveConstraint("force", "z", "<", 3.0, mode="hard")
    with pytest.raises(wbc.ConfigError, match="rows must be"):
        factory.make_controller(robot, "qp", rows=[hard])
    row = wbc.moves.MoveConstraint("position", "z", ">", -0.01, mode="row", frame="ee", name="keep_near")
    ctrl = factory.make_controller(robot, "qp", rows=[row])
    assert any(t is row.row() for t in ctrl.constraints)
