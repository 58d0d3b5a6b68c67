"""CollisionAvoidance: its rows against finite differences of the distances, a reach that it keeps off a sphere,
its place in both builds of the QP controller, and its refusals."""

import numpy as np
import pytest
import wbc.sim
from collision_arm import write
from wbc.constraints import CollisionAvoidance, TickContext
from wbc.sim.paths import MOBILE_WAM_XML
from wbc.sim.robots import MOBILE_WAM_ARM_JOINTS, MOBILE_WAM_BASE_JOINTS

import wbc
from wbc.control.qp_controller import default_constraints

HOME = np.array([0.0, 0.6, 0.0, 1.8, 0.0, 0.6, 0.0])
EPS = 1e-5


def wam(base):
    if base is None:
        return wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, "ee", arm_joints=MOBILE_WAM_ARM_JOINTS, collision_groups=(1,))
    return wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, "ee", base_joints=MOBILE_WAM_BASE_JOINTS, base=base,
                                    collision_groups=(1,))


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    return wbc.RobotModel.from_urdf(write(tmp_path_factory.mktemp("arm")), "ee")


def pair_distance(term, q, k):
    pd = term.distances
    pd.update(q)
    return wbc.model.collision_geometry.pin.computeDistance(pd.geom_model, pd.geom_data, int(k)).min_distance


def check_rows_against_finite_differences(robot, term, q, rng, n_dirs=4):
    """G v = -(d(q + eps v) - d(q - eps v)) / (2 eps) for each row, along random inputs through the control model;
    returns how many of the checks had a distance that moved (so that the callers can insist on enough of them)."""
    con = term.compute(robot, robot.kinematics(q), TickContext(0.002, np.zeros(robot.nv)))
    G = con.G.copy()
    pairs = [term.pair_names.index(label) for label in con.labels]
    assert len(pairs) >= 1
    checked = 0
    for _ in range(n_dirs):
        v = rng.normal(size=robot.nv)
        for row, k in enumerate(pairs):
            fd = (pair_distance(term, robot.integrate(q, v, EPS), k)
                  - pair_distance(term, robot.integrate(q, -v, EPS), k)) / (2 * EPS)
            assert -G[row] @ v == pytest.approx(fd, rel=1e-4, abs=2e-5)   # GJK on cylinders: ~1e-5
            checked += abs(fd) > 1e-3        # rows where the distance moves (a ball turning about its centre does not)
    return checked


def test_rows_match_finite_differences_on_the_fixed_arm_with_itself_and_obstacles(arm):
    rng = np.random.default_rng(1)
    obstacles = [wbc.Obstacle.sphere(0.08, [0.35, 0.1, 0.5]), wbc.Obstacle.box([0.1, 0.2, 0.05], np.eye(4))]
    T = np.eye(4)
    T[:3, :3] = wbc.geometry.rotations.exp_so3([0.3, -0.2, 0.5])
    T[:3, 3] = [0.2, 0.3, 0.3]
    obstacles.append(wbc.Obstacle.capsule(0.03, 0.3, T))
    term = CollisionAvoidance(arm, obstacles, d_influence=2.0)      # wide, so that every pair gives a row
    total = 0
    for _ in range(3):
        q = arm.random_configuration(rng, margin=0.3)
        total += check_rows_against_finite_differences(arm, term, q, rng)
    assert total >= 3 * 4 * 6


@pytest.mark.parametrize("base", ["differential", "holonomic", None])
def test_rows_match_finite_differences_on_the_mobile_wam(base):
    robot = wam(base)
    rng = np.random.default_rng(2)
    q = robot.neutral()
    q[robot.arm_idx] = HOME + rng.uniform(-0.3, 0.3, 7)
    if robot.base is not None:
        q[robot.base_idx] = [0.3, -0.2, 0.4]
    p = robot.fk(q)[:3, 3]
    obstacles = [wbc.Obstacle.sphere(0.05, p + [0.1, 0.05, 0.0])]
    T = np.eye(4)
    T[:3, 3] = [0.9, 0.0, 1.0]
    obstacles.append(wbc.Obstacle.box([0.05, 0.2, 0.2], T, attached_to="base"))
    term = CollisionAvoidance(robot, obstacles, d_influence=0.6, self_collision=False)
    assert check_rows_against_finite_differences(robot, term, q, rng) >= 4


def test_a_base_attached_obstacle_is_blind_to_the_base_inputs():
    robot = wam("differential")
    q = robot.neutral()
    q[robot.arm_idx] = HOME
    q[robot.base_idx] = [0.5, 0.5, 1.0]
    p_base = robot.fk(q)[:3, 3]
    T = np.eye(4)
    T[:3, 3] = [0.85, 0.0, 0.95]         # in front of the base, near the hand
    term = CollisionAvoidance(robot, [wbc.Obstacle.box([0.05, 0.3, 0.3], T, attached_to="base")], d_influence=0.5,
                              self_collision=False)
    con = term.compute(robot, robot.kinematics(q), TickContext(0.002, np.zeros(robot.nv)))
    assert len(con.h) >= 1 and np.abs(con.G[:, robot.n_base:]).max() > 1e-3
    assert np.allclose(con.G[:, :robot.n_base], 0.0, atol=1e-9)
    assert np.all(np.isfinite(p_base))


def reach_past_a_sphere(robot, constraints, ticks=1500, dt=0.002, fast_path=True):
    """Drive the hand 0.4 m along world +y from HOME with a sphere of radius 0.05 m in the way; the least distance
    between the robot and the sphere over the run, and the controller."""
    q = robot.neutral()
    q[robot.arm_idx] = HOME
    T = robot.fk(q)
    p0 = T[:3, 3].copy()
    target = T.copy()
    target[:3, 3] = p0 + [0.0, 0.4, 0.0]
    sphere = wbc.Obstacle.sphere(0.05, p0 + [0.0, 0.2, 0.0])
    cons = constraints(sphere)
    ctrl = wbc.QPController(robot, dt=dt, constraints=cons, fast_path=fast_path)
    least = np.inf
    for _ in range(ticks):
        v = ctrl.velocity(q, target)
        q = robot.integrate(q, v, dt)
        least = min(least, robot.min_distance(q, [sphere]))
    return least, ctrl, q, target


@pytest.mark.parametrize("fast_path", [True, False])
def test_a_reach_toward_a_target_behind_a_sphere_keeps_its_distance(fast_path):
    robot = wam(None)
    d_safe = 0.02
    free, _, _, _ = reach_past_a_sphere(robot, lambda s: None, ticks=600)
    assert free < d_safe - 0.001           # without the rows the hand runs into the sphere

    def guarded(sphere):
        return default_constraints(robot) + [CollisionAvoidance(robot, [sphere], d_safe=d_safe,
                                                                self_collision=False)]

    least, ctrl, q, target = reach_past_a_sphere(robot, guarded, fast_path=fast_path)
    assert (ctrl.fast_path is not None) == fast_path
    assert least >= d_safe - 0.001
    assert ctrl.status == "solved"


@pytest.mark.parametrize("fast_path", [True, False])
def test_rows_that_do_not_bind_leave_the_solvers_solution_and_skip_it(fast_path):
    """With collision rows present, a tick whose unconstrained minimiser lies in the box and meets every row takes it
    without the solver (the QP's solution: no constraint active); it equals the solver's command to 1e-9, and on
    ticks where a row binds the solver runs."""
    robot = wam(None)
    q = robot.neutral()
    q[robot.arm_idx] = HOME
    p0 = robot.fk(q)[:3, 3].copy()
    sphere = wbc.Obstacle.sphere(0.05, p0 + [0.0, 0.2, 0.0])
    ctrls = [wbc.QPController(robot, constraints=default_constraints(robot)
                              + [CollisionAvoidance(robot, [sphere], self_collision=False)],
                              fast_path=fast_path, interior_shortcut=short) for short in (True, False)]
    target = robot.fk(q)
    target[:3, 3] = p0 + [0.0, 0.4, 0.0]
    used, binding = [], []
    for _ in range(700):
        v_short, v_full = (c.velocity(q, target) for c in ctrls)
        qp = ctrls[1].last_qp
        assert not ctrls[1].last_shortcut
        assert ctrls[0].status == ctrls[1].status == "solved"
        assert np.allclose(v_short, v_full, atol=1e-9, rtol=1e-9)
        if len(qp.h):
            used.append(ctrls[0].last_shortcut)
            binding.append(bool(np.any(qp.G @ v_full >= qp.h - 1e-9)))
        q = robot.integrate(q, v_short, 0.002)
    used, binding = np.array(used), np.array(binding)
    assert used.sum() >= 10 and binding.sum() >= 10     # both kinds of tick with rows present
    assert not np.any(used & binding)


def test_the_fast_and_modular_builds_give_the_same_rows_and_labels():
    robot = wam("differential")
    q = robot.neutral()
    q[robot.arm_idx] = HOME
    p = robot.fk(q)[:3, 3]
    sphere = wbc.Obstacle.sphere(0.05, p + [0.0, 0.12, 0.0], name="ball")
    term = CollisionAvoidance(robot, [sphere], self_collision=False)
    fast = wbc.QPController(robot, constraints=default_constraints(robot) + [term])
    slow = wbc.QPController(robot, constraints=default_constraints(robot) + [term], fast_path=False)
    assert fast.fast_path is not None and slow.fast_path is None
    target = robot.fk(q)
    target[:3, 3] += [0.0, 0.3, 0.0]
    fast.frame_task.set_target(target)
    slow.frame_task.set_target(target)
    a, b = fast.build(q).copy(), slow.build(q).copy()
    assert len(a.h) >= 1
    assert np.allclose(a.G, b.G) and np.allclose(a.h, b.h) and a.labels == b.labels and a.rows == b.rows
    assert all(label.endswith("|obstacle:ball") for label in a.labels)
    assert "collision_avoidance" in str(a) and "obstacle:ball" in str(a)
    assert np.allclose(fast.solve(a), slow.solve(b), atol=1e-6)
    far = CollisionAvoidance(robot, [wbc.Obstacle.sphere(0.05, [9.0, 9.0, 9.0])], self_collision=False)
    ctrl = wbc.QPController(robot, constraints=default_constraints(robot) + [far])
    ctrl.frame_task.set_target(target)
    qp = ctrl.build(q)
    assert len(qp.h) == 0 and qp.labels == []


@pytest.mark.parametrize("kwargs,match", [
    ({"d_safe": 0.2, "d_influence": 0.15}, "d_safe < d_influence"),
    ({"d_safe": 0.15, "d_influence": 0.15}, "d_safe < d_influence"),
    ({"d_safe": -0.01}, "d_safe"),
    ({"d_influence": np.inf}, "d_influence"),
    ({"gain": 0.0}, "gain"),
])
def test_bad_parameters_are_refused(arm, kwargs, match):
    with pytest.raises(wbc.ConfigError, match=match):
        CollisionAvoidance(arm, [wbc.Obstacle.sphere(0.1, [1, 0, 0])], **kwargs)


def test_other_misuse_is_refused(arm):
    with pytest.raises(wbc.ConfigError, match="Obstacle"):
        CollisionAvoidance(arm, [("sphere", 0.1)])
    with pytest.raises(wbc.ConfigError, match="names must differ"):
        CollisionAvoidance(arm, [wbc.Obstacle.sphere(0.1, [1, 0, 0], name="a"),
                                 wbc.Obstacle.sphere(0.1, [2, 0, 0], name="a")])
    with pytest.raises(wbc.ConfigError, match="self_collision"):
        CollisionAvoidance(arm, [], self_collision=False)
    term = CollisionAvoidance(arm, [wbc.Obstacle.sphere(0.1, [0.4, 0.0, 0.5])], gain=10.0)
    with pytest.raises(wbc.ConfigError, match="dt"):
        term.compute(arm, arm.kinematics(np.zeros(4)), TickContext(0.05, np.zeros(4)))
    other = wbc.sim.mobile_wam(None)
    with pytest.raises(wbc.ConfigError, match="another RobotModel"):
        term.compute(other, other.kinematics(other.neutral()), TickContext(0.002, np.zeros(other.nv)))
