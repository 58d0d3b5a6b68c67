"""Property tests of the QP controller (hypothesis): for any q within limits and any target, reachable or not, the
command is finite, within velocity limits, and never takes a joint past its limit in one tick; NaN targets raise."""

import numpy as np
import pytest
import wbc.sim
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import wbc

ROBOTS = {kind: wbc.sim.mobile_wam(kind) for kind in ("differential", "holonomic", None)}
CONTROLLERS = {(kind, solver): wbc.QPController(robot, solver=solver)
               for kind, robot in ROBOTS.items() for solver in wbc.available_backends()}
DT = 0.002

unit = st.floats(0.0, 1.0, allow_nan=False)


@st.composite
def cases(draw):
    kind = draw(st.sampled_from(list(ROBOTS)))
    solver = draw(st.sampled_from(wbc.available_backends()))
    robot = ROBOTS[kind]
    fr = np.array([draw(unit) for _ in range(robot.nq)])
    lo = np.where(np.isfinite(robot.q_min), robot.q_min, -2.0)
    hi = np.where(np.isfinite(robot.q_max), robot.q_max, 2.0)
    q = lo + fr * (hi - lo)                      # anywhere within limits, limits included
    offset = np.array([draw(st.floats(-3.0, 3.0)) for _ in range(3)])   # up to 3 m away: often unreachable
    axis = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(3)])
    angle = draw(st.floats(0.0, np.pi))
    return kind, solver, q, offset, axis, angle


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cases())
def test_command_is_finite_within_limits_and_keeps_joints_inside(case):
    kind, solver, q, offset, axis, angle = case
    robot = ROBOTS[kind]
    ctrl = CONTROLLERS[(kind, solver)]
    T = robot.fk(q)
    T[:3, 3] += offset
    n = np.linalg.norm(axis)
    if n > 1e-6:
        T[:3, :3] = wbc.geometry.rotations.exp_so3(axis / n * angle) @ T[:3, :3]
    v = ctrl.velocity(q, T)
    assert v.shape == (robot.nv,)
    assert np.all(np.isfinite(v))
    assert np.all(np.abs(v) <= robot.v_max * (1 + 1e-9) + 1e-12)
    q1 = robot.integrate(q, v, DT)
    arm = robot.arm_idx
    # never past a limit in one tick (a joint exactly at its limit may stay there)
    assert np.all(q1[arm] >= robot.q_min[arm] - 1e-12)
    assert np.all(q1[arm] <= robot.q_max[arm] + 1e-12)


@settings(max_examples=30, deadline=None)
@given(st.sampled_from(list(ROBOTS)), st.integers(0, 15))
def test_nan_targets_raise_a_clear_error(kind, index):
    robot = ROBOTS[kind]
    ctrl = wbc.QPController(robot)
    q = robot.neutral()
    T = robot.fk(q)
    T.flat[index] = np.nan
    with pytest.raises(wbc.TargetError, match="not finite"):
        ctrl.velocity(q, T)
