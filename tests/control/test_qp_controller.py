"""Behavioural tests of wbc.QPController, run for every installed QP backend (DESIGN.md test style)."""

import numpy as np
import pytest
import wbc.sim
from wbc.constraints import (
    AccelerationLimit,
    CartesianBound,
    JointLimitDamper,
    LockedJoints,
    NonHolonomicBase,
    VelocityLimit,
)
from wbc.tasks import BaseTask, DampingTask, FrameTask, PostureTask

import wbc
from wbc.control.qp_controller import default_tasks
from wbc.geometry.rotations import rotation_angle

BACKENDS = wbc.available_backends()
HOME = np.array([0.0, 0.6, 0.0, 1.8, 0.0, 0.6, 0.0])


def home(robot):
    q = robot.neutral()
    q[robot.arm_idx] = HOME
    return q


@pytest.fixture(scope="module")
def robot():
    return wbc.sim.mobile_wam("differential")


def run(ctrl, q, T, ticks, dt=0.002):
    robot = ctrl.robot
    for _ in range(ticks):
        q = robot.integrate(q, ctrl.velocity(q, T), dt)
    return q


def errors(robot, q, T):
    Tq = robot.fk(q)
    return np.linalg.norm(Tq[:3, 3] - T[:3, 3]), np.degrees(rotation_angle(Tq[:3, :3], T[:3, :3]))


@pytest.mark.parametrize("solver", BACKENDS)
def test_satisfied_task_gives_zero_velocity(robot, solver):
    ctrl = wbc.QPController(robot, tasks=[FrameTask(), DampingTask(robot)], solver=solver)
    q = home(robot)
    v = ctrl.velocity(q, robot.fk(q))
    assert ctrl.status == "solved"
    assert np.abs(v).max() < 1e-6


@pytest.mark.parametrize("solver", BACKENDS)
def test_unsatisfied_task_gives_motion_that_reduces_the_error(robot, solver):
    ctrl = wbc.QPController(robot, solver=solver)
    q = home(robot)
    T = robot.fk(q)
    T[:3, 3] += [0.05, -0.03, 0.04]
    v = ctrl.velocity(q, T)
    assert np.abs(v).max() > 1e-3
    e0 = errors(robot, q, T)[0]
    e1 = errors(robot, robot.integrate(q, v, 0.002), T)[0]
    assert e0 > 0.05 and e1 < e0


@pytest.mark.parametrize("solver", BACKENDS)
def test_error_converges_within_n_ticks(robot, solver):
    ctrl = wbc.QPController(robot, solver=solver)
    q = home(robot)
    T = robot.fk(q)
    T[:3, 3] += [0.10, 0.05, -0.05]
    T[:3, :3] = wbc.geometry.rotations.exp_so3(np.array([0.0, 0.3, 0.2])) @ T[:3, :3]
    start = errors(robot, q, T)
    assert start[0] > 0.1 and start[1] > 15
    q = run(ctrl, q, T, 2000)
    ep, ea = errors(robot, q, T)
    assert ep < 1e-3 and ea < 0.5, (ep, ea, ctrl.status)


@pytest.mark.parametrize("solver", BACKENDS)
def test_joint_limits_are_never_crossed(robot, solver):
    """A target that pulls joint 4 through its lower limit: RMRC crosses it, the QP stops at the damper."""
    q = home(robot)
    q_bad = q.copy()
    q_bad[robot.arm_idx[3]] = robot.q_min[robot.arm_idx[3]] - 0.4   # 0.4 rad beyond the limit
    T = robot.fk(q_bad)
    ctrl = wbc.QPController(robot, solver=solver)
    rmrc = wbc.RMRC(robot, lock_base=True)
    qa, qb = q.copy(), q.copy()
    worst_qp, worst_rmrc = np.inf, np.inf
    for _ in range(1500):
        qa = robot.integrate(qa, ctrl.velocity(qa, T), 0.002)
        qb = robot.integrate(qb, rmrc.velocity(qb, T), 0.002)
        margin = lambda qq: min(np.min(qq[robot.arm_idx] - robot.q_min[robot.arm_idx]),  # noqa: E731
                                np.min(robot.q_max[robot.arm_idx] - qq[robot.arm_idx]))
        worst_qp, worst_rmrc = min(worst_qp, margin(qa)), min(worst_rmrc, margin(qb))
    assert worst_rmrc < 0, "the scenario must really drive RMRC past a limit"
    assert worst_qp >= 0.0


@pytest.mark.parametrize("solver", BACKENDS)
def test_velocity_limits_hold_on_a_far_target(robot, solver):
    ctrl = wbc.QPController(robot, solver=solver)
    q = home(robot)
    T = robot.fk(q)
    T[:3, 3] += [2.0, 1.0, 0.0]
    for _ in range(200):
        v = ctrl.velocity(q, T)
        assert np.all(np.abs(v) <= robot.v_max + 1e-9)
        q = robot.integrate(q, v, 0.002)


def _near_weighted(robot):
    """The default terms with the base weighted heavily near the target (BaseTask's distance weighting)."""
    from wbc.control.qp_controller import default_tasks

    tasks = default_tasks(robot)
    base = next(t for t in tasks if isinstance(t, BaseTask))
    base.cost_near = 0.5
    return wbc.QPController(robot, tasks=tasks)


def test_a_distance_weighted_base_carries_a_far_reach_and_the_arm_a_small_correction(robot):
    q = home(robot)
    far = robot.fk(q)
    far[:3, 3] += [1.5, 0.0, 0.0]
    v_far = _near_weighted(robot).velocity(q, far)
    near = robot.fk(q)
    near[:3, 3] += [0.005, 0.0, 0.0]
    v_near = _near_weighted(robot).velocity(q, near)
    share = lambda v: abs(v[0]) / np.abs(v).sum()  # noqa: E731
    assert share(v_far) > 5 * share(v_near)
    assert abs(v_near[0]) < 1e-3


def test_the_default_base_weight_shares_a_small_correction(robot):
    """Default: base and arm inputs weighed alike (RMRC's metric), so even a small correction uses the base; fine
    moves lock the base instead (LockedJoints), which leaves it exactly still."""
    q = home(robot)
    near = robot.fk(q)
    near[:3, 3] += [0.005, 0.0, 0.0]
    assert abs(wbc.QPController(robot).velocity(q, near)[0]) > 1e-3
    locked = wbc.QPController(robot, constraints=[JointLimitDamper(), VelocityLimit(), LockedJoints(["base"])])
    v = locked.velocity(q, near)
    assert np.all(v[:2] == 0.0) and np.abs(v[2:]).max() > 1e-3


def test_locked_joints_hold_the_base(robot):
    ctrl = wbc.QPController(robot, constraints=[JointLimitDamper(), VelocityLimit(), LockedJoints(["base"])])
    q = home(robot)
    T = robot.fk(q)
    T[:3, 3] += [0.1, 0.1, 0.0]
    for _ in range(50):
        v = ctrl.velocity(q, T)
        assert np.all(v[:2] == 0.0)
        q = robot.integrate(q, v, 0.002)


def test_non_holonomic_row_makes_a_holonomic_model_drive_like_a_differential():
    robot = wbc.sim.mobile_wam("holonomic")
    T = None
    q = home(robot)
    T = robot.fk(q)
    T[:3, 3] += [0.0, 1.0, 0.0]   # sideways: a holonomic base would slide
    free = wbc.QPController(robot)
    nh = wbc.QPController(robot, constraints=[JointLimitDamper(), VelocityLimit(), NonHolonomicBase()])
    assert abs(free.velocity(q, T)[1]) > 1e-2
    assert abs(nh.velocity(q, T)[1]) < 1e-7


def test_cartesian_bound_keeps_the_end_effector_in_its_box(robot):
    q = home(robot)
    p = robot.fk(q)[:3, 3]
    box = CartesianBound(p - [1, 1, 0.02], p + [1, 1, 1])
    ctrl = wbc.QPController(robot, constraints=[JointLimitDamper(), VelocityLimit(), box])
    T = robot.fk(q)
    T[2, 3] -= 0.2
    lowest = np.inf
    for _ in range(1000):
        q = robot.integrate(q, ctrl.velocity(q, T), 0.002)
        lowest = min(lowest, robot.fk(q)[2, 3])
    assert lowest >= p[2] - 0.02 - 1e-4
    assert lowest < p[2] - 0.019   # it did go down to the face


def test_acceleration_limit_bounds_the_change_per_tick(robot):
    ctrl = wbc.QPController(robot, constraints=[JointLimitDamper(), VelocityLimit(), AccelerationLimit(5.0)])
    q = home(robot)
    T = robot.fk(q)
    T[:3, 3] += [0.2, 0.0, 0.1]
    prev = np.zeros(robot.nv)
    for _ in range(100):
        v = ctrl.velocity(q, T)
        assert np.all(np.abs(v - prev) <= 5.0 * 0.002 + 1e-9)
        prev = v
        q = robot.integrate(q, v, 0.002)


def test_build_is_inspectable_and_separate_from_solve(robot, tmp_path):
    ctrl = wbc.QPController(robot)
    q = home(robot)
    T = robot.fk(q)
    T[:3, 3] += 0.05
    ctrl.frame_task.set_target(T)
    qp = ctrl.build(q).copy()
    assert qp.n == robot.nv and "velocity_limit" in str(qp)
    qp.save(tmp_path / "qp.npz")
    again = wbc.QP.load(tmp_path / "qp.npz")
    assert np.allclose(again.H, qp.H) and again.rows == qp.rows
    v = ctrl.solve(qp)
    assert qp.violation(v) < 1e-6


def test_infeasible_problem_falls_back_safely_and_strict_raises(robot):
    q = home(robot)
    T = robot.fk(q)
    T[:3, 3] += 0.05

    class Impossible(wbc.constraints.ConstraintTerm):
        def compute(self, robot, kin, ctx):
            G = np.zeros((2, robot.nv))
            G[0, 2], G[1, 2] = 1.0, -1.0
            return wbc.constraints.Constraint("impossible", robot.nv, G=G, h=np.array([-1.0, -1.0]))

    ctrl = wbc.QPController(robot, constraints=[VelocityLimit(), Impossible()])
    v = ctrl.velocity(q, T)
    assert ctrl.status.startswith("fallback")
    assert np.all(np.isfinite(v)) and np.all(np.abs(v) <= robot.v_max + 1e-12)
    strict = wbc.QPController(robot, constraints=[VelocityLimit(), Impossible()], strict=True)
    with pytest.raises(wbc.SolverError) as info:
        strict.velocity(q, T)
    assert info.value.problem is not None and info.value.problem.rows[-1][0] == "impossible"


def test_bad_configuration_raises_clear_errors(robot):
    with pytest.raises(wbc.ConfigError, match="installed"):
        wbc.QPController(robot, solver="nope")
    with pytest.raises(wbc.ConfigError):
        wbc.QPController(robot, dt=-1)
    with pytest.raises(wbc.ConfigError):
        FrameTask(position_cost=-1)
    with pytest.raises(wbc.ConfigError):
        JointLimitDamper(rho_i=0.01, rho_s=0.02)
    with pytest.raises(wbc.ModelError, match="valid inputs"):
        wbc.QPController(robot, constraints=[LockedJoints(["elbow"])]).velocity(home(robot), robot.fk(home(robot)))
    with pytest.raises(wbc.TargetError):
        wbc.QPController(robot).velocity(home(robot), np.full((4, 4), np.nan))
    with pytest.raises(wbc.ConfigError):
        PostureTask(robot, q_ref=np.zeros(3))


def test_refresh_keeps_the_manipulability_climb_but_computes_it_less_often(robot):
    from wbc.tasks import ManipulabilityTask
    m = ManipulabilityTask(refresh=5)
    calls = []
    orig = robot.manipulability_and_gradient
    robot.manipulability_and_gradient = lambda kin, arm_only=False: (calls.append(1), orig(kin, arm_only))[1]
    try:
        ctrl = wbc.QPController(robot, tasks=[FrameTask(), m, DampingTask(robot)])
        q = home(robot)
        for _ in range(10):
            ctrl.velocity(q, robot.fk(q))
    finally:
        del robot.manipulability_and_gradient
    assert len(calls) == 2


def test_projected_hierarchy_leaves_no_pose_bias_where_the_weighted_sum_does(robot):
    """At the edge of the reach the manipulability climb keeps the robot moving in the null space: summed with plain
    weights it pulls the pose off target; projected with the regularisation metric it cannot."""
    q = home(robot)
    shoulder = robot.fk(q, frame="wam_link1")[:3, 3]
    d = np.array([0.9, 0.3, -0.3])
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    T[:3, 3] = shoulder + 0.98 * d / np.linalg.norm(d)
    final = {}
    for hierarchy in ("projected", "weighted"):
        tasks = default_tasks(robot)
        tasks[1].cost, tasks[2].cost = 4e-3, 1e-3      # strong secondaries, the same in both: the bias shows
        ctrl = wbc.QPController(robot, tasks=tasks, hierarchy=hierarchy)
        qq = run(ctrl, q.copy(), T, 2000)
        final[hierarchy] = errors(robot, qq, T)[0]
        assert np.linalg.norm(ctrl.last_v) > 1e-3, "the null-space motion must still be going on"
    assert final["weighted"] > 5e-5
    assert final["projected"] < 1e-5


def test_unknown_hierarchy_is_rejected(robot):
    with pytest.raises(wbc.ConfigError, match="projected, weighted, strict"):
        wbc.QPController(robot, hierarchy="lexicographic")


@pytest.mark.parametrize("solver", BACKENDS)
def test_returned_commands_are_not_overwritten_by_later_ticks(robot, solver):
    ctrl = wbc.QPController(robot, solver=solver)
    q = home(robot)
    T = robot.fk(q)
    T[:3, 3] += 0.05
    v1 = ctrl.velocity(q, T)
    kept = v1.copy()
    T[:3, 3] -= 0.1
    v2 = ctrl.velocity(q, T)
    assert np.array_equal(v1, kept) and not np.allclose(v1, v2)


@pytest.mark.parametrize("make", [wbc.QPController, wbc.RMRC, wbc.PlacoController], ids=["QP", "RMRC", "placo"])
def test_feed_forward_twist_removes_the_tracking_lag(robot, make):
    """A target circling at 0.15 m/s: the proportional law alone lags by |twist| / gain; with the twist fed forward
    the error shrinks by more than an order of magnitude."""
    q0 = home(robot)
    c0 = robot.fk(q0)
    w, r = 1.0, 0.15

    def target(t):
        T = c0.copy()
        T[1, 3] += r * np.sin(w * t)
        T[2, 3] += r * (np.cos(w * t) - 1.0)
        return T

    def twist(t):
        return np.array([0.0, r * w * np.cos(w * t), -r * w * np.sin(w * t), 0.0, 0.0, 0.0])

    lag = {}
    for ff in (False, True):
        ctrl = make(robot)
        q = q0.copy()
        errs = []
        for k in range(1500):
            t = k * 0.002
            q = robot.integrate(q, ctrl.velocity(q, target(t), twist(t) if ff else None), 0.002)
            if k > 750:
                errs.append(np.linalg.norm(robot.fk(q)[:3, 3] - target(t + 0.002)[:3, 3]))
        lag[ff] = float(np.mean(errs))
    assert lag[False] > 0.02          # about r w / gain = 37 mm
    assert lag[True] < lag[False] / 20


def test_malformed_twist_raises(robot):
    ctrl = wbc.QPController(robot)
    q = home(robot)
    with pytest.raises(wbc.TargetError, match="twist"):
        ctrl.velocity(q, robot.fk(q), np.zeros(3))
    with pytest.raises(wbc.TargetError, match="not finite"):
        wbc.RMRC(robot).velocity(q, robot.fk(q), np.full(6, np.nan))
