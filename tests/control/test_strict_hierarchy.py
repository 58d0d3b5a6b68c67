"""QPController(hierarchy="strict"): the top level keeps its own optimum in a conflict (against an independent
active-set solve), lower levels improve inside it, inequality rows at a level hold or are relaxed minimally, the hard
rows always hold, reaches converge on a small arm and on the mobile WAM, and bad input is refused."""

import numpy as np
import pytest
from collision_arm import write
from scipy.optimize import lsq_linear
from wbc.constraints import CartesianBound, JointLimitDamper, VelocityLimit
from wbc.tasks import DampingTask, FrameTask, ManipulabilityTask, PositionTask, PostureTask

import wbc

BACKENDS = wbc.available_backends()
HOME = np.array([0.0, 0.6, 0.0, 1.8, 0.0, 0.6, 0.0])


def home(robot):
    q = robot.neutral()
    q[robot.arm_idx] = HOME
    return q


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    return wbc.RobotModel.from_urdf(write(tmp_path_factory.mktemp("arm")), "ee")


@pytest.fixture(scope="module")
def fixed_wam():
    return wbc.sim.mobile_wam(None)


def slow_limits(scale):
    return [JointLimitDamper(), VelocityLimit(scale=scale)]


def test_the_top_level_keeps_its_own_optimum_in_a_conflict(robot):
    """A position target the velocity box cannot let the hand reach in one tick (level 1) against a posture pulling
    every joint 0.8 rad away (level 2): level 1's objective at the strict command equals its optimum under the hard
    rows alone (bounded least squares, scipy's active-set BVLS) to 1e-9, where the weighted sum gives up 1e-6 and
    more of it; level 2 is lower than at level 1's own minimiser (it improved inside level 1's optimal set)."""
    q = home(robot)
    T = robot.fk(q)
    T[:3, 3] += [0.3, 0.2, -0.1]
    q_ref = q.copy()
    q_ref[robot.arm_idx] += 0.8
    pos = PositionTask()
    ctrl = wbc.QPController(robot, hierarchy="strict", constraints=slow_limits(0.05),
                            levels=[[pos], [PostureTask(robot, q_ref=q_ref, cost=1.0), DampingTask(robot, 1e-3)]])
    v = ctrl.velocity(q, T)
    assert ctrl.status == "solved"
    qp = ctrl.last_qp
    kin = robot.kinematics(q)
    J, r = pos.jacobian(robot, kin).copy(), pos.rate(pos.error(robot, kin)).copy()
    ref = lsq_linear(J, r, bounds=(qp.lb, qp.ub), method="bvls", tol=1e-15)

    def f1(x):
        return 0.5 * float(np.sum((J @ x - r) ** 2))

    assert f1(ref.x) > 1e-3, "the box must keep level 1 from its unconstrained optimum (the case under test)"
    assert abs(f1(v) - f1(ref.x)) <= 1e-9
    assert abs(qp.levels[0].value(v) - (f1(ref.x) - 0.5 * r @ r)) <= 1e-9     # the same, as the level's own value
    weighted = wbc.QPController(robot, hierarchy="weighted", constraints=slow_limits(0.05),
                                tasks=[PositionTask(), PostureTask(robot, q_ref=q_ref, cost=1.0),
                                       DampingTask(robot, 1e-3)])
    assert f1(weighted.velocity(q, T)) - f1(ref.x) > 1e-6
    assert qp.levels[1].value(v) < qp.levels[1].value(ref.x) - 1e-3
    assert np.all(v >= qp.lb - 1e-12) and np.all(v <= qp.ub + 1e-12)


def test_a_level_two_task_moves_only_inside_the_optimal_set_of_level_one(arm):
    """On a 4-joint arm with one redundant joint for a position target, the posture at level 2 changes the command
    but not the hand's velocity that level 1 chose (no box active: J v equals J v1 to 1e-9)."""
    q = np.array([0.2, 0.5, 0.3, 0.8])
    T = arm.fk(q)
    T[:3, 3] += [0.02, -0.01, 0.015]
    alone = wbc.QPController(arm, hierarchy="strict", levels=[[PositionTask()], [DampingTask(arm, 1e-3)]])
    with_posture = wbc.QPController(arm, hierarchy="strict", levels=[
        [PositionTask()], [PostureTask(arm, q_ref=q + 1.0, cost=1.0), DampingTask(arm, 1e-3)]])
    v1, v2 = alone.velocity(q, T), with_posture.velocity(q, T)
    J = arm.kinematics(q).J[:3]
    assert np.linalg.norm(v1 - v2) > 1e-3
    np.testing.assert_allclose(J @ v2, J @ v1, atol=1e-9)


def test_an_infeasible_row_at_level_one_is_relaxed_by_its_least_violation(fixed_wam):
    """The hand 4 cm outside a Cartesian face (level 1): the row J_x v <= 20 (-0.04) m/s asks for more than the
    velocity box allows, so its slack is the least violation the box leaves, 0.8 - sum_i |J_x,i| vmax_i, with every
    input that moves x at its limit; the hard box still holds."""
    robot = fixed_wam
    q = home(robot)
    p = robot.fk(q)[:3, 3]
    bound = CartesianBound([-np.inf, -np.inf, -np.inf], [p[0] - 0.04, np.inf, np.inf], gain=20.0, activation=0.1)
    target = robot.fk(q)
    ctrl = wbc.QPController(robot, hierarchy="strict", constraints=slow_limits(0.05),
                            levels=[[bound], [FrameTask(), DampingTask(robot, 1e-3)]])
    v = ctrl.velocity(q, target)
    assert ctrl.status == "solved"
    g = robot.kinematics(q).J[0]
    vmax = 0.05 * robot.v_max
    least = 0.8 - np.abs(g) @ vmax
    assert least > 0.1, "the row must be infeasible under the box (the case under test)"
    w = ctrl.strict_solver.slacks[0]
    assert w.shape == (1,) and w[0] == pytest.approx(least, abs=1e-9)
    assert g @ v == pytest.approx(-np.abs(g) @ vmax, abs=1e-9)
    assert np.all(np.abs(v) <= vmax + 1e-12)


def test_a_feasible_row_at_level_one_holds_against_a_target_beyond_it(fixed_wam):
    """A target 10 cm beyond a Cartesian face: the hand stops at the face (level 1 holds: no slack on any tick),
    and level 2 brings the other coordinates to the target."""
    robot = fixed_wam
    q = home(robot)
    T = robot.fk(q)
    face = T[0, 3] + 0.05
    target = T.copy()
    target[:3, 3] += [0.15, 0.05, 0.0]
    bound = CartesianBound([-np.inf, -np.inf, -np.inf], [face, np.inf, np.inf])
    ctrl = wbc.QPController(robot, hierarchy="strict",
                            levels=[[bound], [PositionTask(), DampingTask(robot, 1e-4)]])
    worst = 0.0
    for _ in range(1500):
        v = ctrl.velocity(q, target)
        assert ctrl.status == "solved"
        worst = max(worst, float(np.max(ctrl.strict_solver.slacks[0], initial=0.0)))
        q = robot.integrate(q, v, ctrl.dt)
    p = robot.fk(q)[:3, 3]
    assert worst == 0.0
    assert p[0] <= face + 1e-3 and p[0] == pytest.approx(face, abs=2e-3)
    assert np.abs(p[1:] - target[1:3, 3]).max() < 1e-3


@pytest.mark.parametrize("solver", BACKENDS)
def test_a_reach_converges_on_the_mobile_wam_within_the_hard_rows(robot, solver):
    """Pose first, then the manipulability climb and a posture: the pose error shrinks below 0.1 mm within 2000
    ticks, every command is finite and inside the velocity box, no joint crosses a limit."""
    q = home(robot)
    T = robot.fk(q)
    T[:3, 3] += [0.25, -0.15, 0.1]
    ctrl = wbc.QPController(robot, hierarchy="strict", solver=solver, levels=[
        [FrameTask()], [ManipulabilityTask(), PostureTask(robot, cost=1e-3), DampingTask(robot, 1e-5)]])
    e0 = np.linalg.norm(robot.fk(q)[:3, 3] - T[:3, 3])
    assert e0 > 0.1
    for _ in range(2000):
        v = ctrl.velocity(q, T)
        assert np.all(np.isfinite(v)) and ctrl.status == "solved"
        assert np.all(np.abs(v) <= robot.v_max + 1e-9)
        q = robot.integrate(q, v, ctrl.dt)
        assert np.all(q[robot.arm_idx] >= robot.q_min[robot.arm_idx])
        assert np.all(q[robot.arm_idx] <= robot.q_max[robot.arm_idx])
    assert np.linalg.norm(robot.fk(q)[:3, 3] - T[:3, 3]) < 1e-4


def test_a_reach_converges_on_a_small_arm_with_slow_hard_limits(arm):
    q = np.array([0.2, 0.5, 0.3, 0.8])
    T = arm.fk(q + [0.3, -0.2, 0.2, 0.4])         # reachable: a configuration's own pose
    assert np.linalg.norm(arm.fk(q)[:3, 3] - T[:3, 3]) > 0.05
    ctrl = wbc.QPController(arm, hierarchy="strict", constraints=slow_limits(0.2),
                            levels=[[PositionTask()], [PostureTask(arm, cost=1e-2), DampingTask(arm, 1e-4)]])
    for _ in range(1500):
        v = ctrl.velocity(q, T)
        assert np.all(np.isfinite(v)) and np.all(np.abs(v) <= 0.2 * arm.v_max + 1e-9)
        q = arm.integrate(q, v, ctrl.dt)
    assert np.linalg.norm(arm.fk(q)[:3, 3] - T[:3, 3]) < 1e-4
    assert "level 2: PostureTask, DampingTask" in str(ctrl.last_qp)


def test_bad_input_is_refused(arm):
    frame = FrameTask()
    with pytest.raises(wbc.ConfigError, match="strict"):
        wbc.QPController(arm, levels=[[frame]])
    with pytest.raises(wbc.ConfigError, match="projected, weighted, strict"):
        wbc.QPController(arm, hierarchy="weighted", levels=[[frame]])
    with pytest.raises(wbc.ConfigError, match="needs levels"):
        wbc.QPController(arm, hierarchy="strict")
    with pytest.raises(wbc.ConfigError, match="tasks=None"):
        wbc.QPController(arm, hierarchy="strict", tasks=[frame], levels=[[FrameTask()]])
    for levels, match in [([], "non-empty list"), ([[]], r"levels\[0\]"), ([[frame], "posture"], r"levels\[1\]"),
                          ([[frame, 3.0]], "float"), ([[frame], [frame]], "repeats"), ("abc", "non-empty list")]:
        with pytest.raises(wbc.ConfigError, match=match):
            wbc.QPController(arm, hierarchy="strict", levels=levels)
