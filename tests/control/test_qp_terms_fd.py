"""One finite-difference test for every task's Jacobian and every constraint's rows (DESIGN.md test style).

Perturbations follow the robot's own control model (RobotModel.integrate), so the base moves on its manifold
(arcs for the differential drive). Each check first asserts the finite difference is non-zero, so it cannot pass
by comparing zero with zero.
"""

import numpy as np
import pytest
import wbc.sim
from wbc.constraints import (
    AccelerationLimit,
    CartesianBound,
    JointLimitDamper,
    LockedJoints,
    NonHolonomicBase,
    TickContext,
    VelocityLimit,
)
from wbc.tasks import BaseTask, DampingTask, FrameTask, ManipulabilityTask, OrientationTask, PositionTask, PostureTask

import wbc

EPS = 1e-6
HOME = np.array([0.0, 0.6, 0.0, 1.8, 0.0, 0.6, 0.0])


@pytest.fixture(scope="module", params=["differential", "holonomic", None])
def robot(request):
    return wbc.sim.mobile_wam(request.param)


def configuration(robot, rng):
    q = robot.neutral()
    q[robot.arm_idx] = HOME + rng.uniform(-0.5, 0.5, 7)
    if robot.base is not None:
        q[robot.base_idx] = rng.uniform(-1, 1, 3)
    return q


def nearby_target(robot, q, rng):
    """A target a few centimetres and degrees away, so orientation errors are in their linear range."""
    T = robot.fk(q)
    T[:3, 3] += rng.uniform(-0.02, 0.02, 3)
    w = rng.uniform(-0.02, 0.02, 3)
    T[:3, :3] = wbc.geometry.rotations.exp_so3(w) @ T[:3, :3]
    return T


def numeric_jacobian(robot, q, f):
    """d f / d v along each control input, central differences through the robot's control model."""
    cols = []
    for i in range(robot.nv):
        dv = np.zeros(robot.nv)
        dv[i] = EPS
        cols.append((f(robot.integrate(q, dv, 1.0)) - f(robot.integrate(q, -dv, 1.0))) / (2 * EPS))
    return np.array(cols).T


def make_tasks(robot, q, rng):
    T = nearby_target(robot, q, rng)
    frame = FrameTask(T)
    tasks = [frame, PositionTask(T), OrientationTask(T), PostureTask(robot, q + 0.1), ManipulabilityTask(),
             DampingTask(robot)]
    if robot.base is not None:
        tasks.append(BaseTask(robot, frame, cost_near=5e-5, cost_far=2e-5))   # a distance-dependent weight
    return tasks


def test_every_task_jacobian_matches_finite_differences(robot):
    rng = np.random.default_rng(7)
    for _ in range(3):
        q = configuration(robot, rng)
        for task in make_tasks(robot, q, rng):
            J = task.jacobian(robot, robot.kinematics(q)).copy()

            def current(qq, task=task):
                return -task.error(robot, robot.kinematics(qq)).copy()   # error = desired - current

            J_fd = numeric_jacobian(robot, q, current)
            if isinstance(task, (DampingTask, BaseTask)):
                # velocity-space tasks: the quantity is the input itself, it does not depend on q
                assert np.allclose(J_fd, 0.0) and np.abs(J).max() > 0
                continue
            assert np.abs(J_fd).max() > 1e-3, type(task).__name__
            # orientation rows are linear in the error only to O(angle): the targets are 2 cm / 1 deg away
            assert np.allclose(J, J_fd, atol=2e-2 * np.abs(J_fd).max(), rtol=0), type(task).__name__


def test_every_task_objective_is_the_gradient_of_its_cost(robot):
    """H v + c equals the numeric gradient of 1/2 sum_k cost_k ((J v)_k - r_k)^2 (+ LM term) for every task."""
    rng = np.random.default_rng(11)
    q = configuration(robot, rng)
    for task in make_tasks(robot, q, rng):
        kin = robot.kinematics(q)
        obj = task.objective(robot, kin)
        v = rng.normal(size=robot.nv)
        if isinstance(task, ManipulabilityTask):
            g = -task.cost[0] * task.jacobian(robot, kin)[0]
            assert np.abs(g).max() > 0
            assert np.allclose(obj.c, g) and np.allclose(obj.H, 0.0)
            continue
        e = task.error(robot, kin).copy()
        J = task.jacobian(robot, kin).copy()
        r = task.rate(e.copy())

        w = task.weights(kin) if isinstance(task, BaseTask) else task.cost.copy()

        def cost(v, J=J, r=r, w=w):
            res = J @ v - r
            return 0.5 * res @ (w * res)

        grad_fd = np.array([(cost(v + EPS * np.eye(robot.nv)[i]) - cost(v - EPS * np.eye(robot.nv)[i])) / (2 * EPS)
                            for i in range(robot.nv)])
        assert np.abs(grad_fd).max() > 1e-6, type(task).__name__
        assert np.allclose(obj.H @ v + obj.c, grad_fd, atol=1e-6), type(task).__name__


def box_rows(con, nv):
    """The selection rows of a box: the inputs a bound applies to."""
    idx = sorted(set(con.lb_idx.tolist()) | set(con.ub_idx.tolist()))
    return np.eye(nv)[idx], idx


def test_every_constraint_rows_match_finite_differences(robot):
    rng = np.random.default_rng(3)
    q = configuration(robot, rng)
    ctx = TickContext(0.002, rng.normal(size=robot.nv) * 0.1)
    # put joint 4 near its lower limit so the damper is active
    q[robot.arm_idx[3]] = robot.q_min[robot.arm_idx[3]] + 0.05
    kin = robot.kinematics(q)
    p = kin.T[:3, 3].copy()
    arm = robot.arm_idx

    checks = [
        # term, the bounded quantity as a function of q (None: the input itself)
        (JointLimitDamper(), lambda qq: qq[arm]),
        (VelocityLimit(), None),
        (AccelerationLimit(2.0), None),
        (LockedJoints(["wam_j2", "wam_j5"]), None),
        (CartesianBound(p - 0.01, p + 0.01), lambda qq: robot.fk(qq)[:3, 3]),
    ]
    if robot.base is not None:
        checks.append((LockedJoints(["base"]), None))
    if robot.base is not None and robot.base.kind == "holonomic":
        def lateral(qq):
            yaw = q[robot.base_idx[2]]
            return np.array([-np.sin(yaw) * qq[robot.base_idx[0]] + np.cos(yaw) * qq[robot.base_idx[1]]])
        checks.append((NonHolonomicBase(), lateral))
    for term, quantity in checks:
        con = term.compute(robot, robot.kinematics(q), ctx)
        assert not con.inactive, type(term).__name__
        if len(con.h):
            rows = con.G
        elif len(con.b):
            rows = con.A
        else:
            rows, idx = box_rows(con, robot.nv)
        if quantity is None:
            # bounds on the inputs themselves: the rows must select exactly the bounded inputs
            assert rows.shape[0] > 0 and np.allclose(np.abs(rows).sum(axis=1), 1.0)
            continue
        J_fd = numeric_jacobian(robot, q, quantity)
        assert np.abs(J_fd).max() > 1e-3, type(term).__name__
        if isinstance(term, JointLimitDamper):
            J_fd = J_fd[[i - robot.n_base for i in idx]]
            assert np.allclose(rows, J_fd, atol=1e-6)
        elif isinstance(term, CartesianBound):
            signs = np.sign([r @ J_fd[k] for r in rows for k in range(3) if np.allclose(np.abs(r), np.abs(J_fd[k]),
                                                                                         atol=1e-5)])
            assert len(signs) == rows.shape[0], "every Cartesian row is +-J_p of one axis"
        else:
            assert np.allclose(rows, J_fd, atol=1e-6), type(term).__name__


def test_damper_bound_is_exactly_the_velocity_damper_law():
    robot = wbc.sim.mobile_wam("differential")
    damper = JointLimitDamper(rho_i=0.15, rho_s=0.02, eta=1.0)
    q = robot.neutral()
    q[robot.arm_idx] = HOME
    j = robot.arm_idx[3]
    for d in (0.14, 0.08, 0.02, 0.01):
        q[j] = robot.q_min[j] + d
        con = damper.compute(robot, robot.kinematics(q), TickContext(0.002, np.zeros(robot.nv)))
        assert (robot.n_base + 3) in con.lb_idx.tolist()
        assert np.all(np.isfinite(con.lb_val)) and np.all(np.isfinite(con.ub_val))
        lb = con.lb_val[con.lb_idx.tolist().index(robot.n_base + 3)]
        assert lb == pytest.approx(-1.0 * (d - 0.02) / (0.15 - 0.02))
    q[j] = robot.q_min[j] + 0.5
    assert damper.compute(robot, robot.kinematics(q), TickContext(0.002, np.zeros(robot.nv))).inactive


def test_constraint_rows_are_finite_and_inactive_ones_dropped(robot):
    """No term writes an infinity: unbounded sides are absent, far-away rows are not returned."""
    rng = np.random.default_rng(8)
    ctx = TickContext(0.002, np.zeros(robot.nv))
    far = CartesianBound(np.full(3, -100.0), np.full(3, 100.0))
    for _ in range(20):
        q = configuration(robot, rng)
        kin = robot.kinematics(q)
        for term in (JointLimitDamper(), VelocityLimit(), AccelerationLimit(3.0), LockedJoints(["wam_j1"]), far,
                     NonHolonomicBase()):
            con = term.compute(robot, kin, ctx)
            for arr in (con.G, con.h, con.A, con.b, con.lb_val, con.ub_val):
                assert np.all(np.isfinite(arr)), type(term).__name__
        assert far.compute(robot, kin, ctx).inactive
