"""The compiled fast path builds exactly the QP of the modular build, and steps aside when it does not apply."""

import numpy as np
import pytest
import wbc.sim
from wbc.constraints import LockedJoints

import wbc
from wbc.control.qp_controller import default_constraints
from wbc.geometry.rotations import exp_so3


@pytest.mark.slow
@pytest.mark.parametrize("kind,locked", [("differential", False), ("holonomic", False), (None, False),
                                         ("differential", True), ("holonomic", True)])
def test_fast_and_modular_builds_agree(kind, locked):
    robot = wbc.sim.mobile_wam(kind)
    cons = (lambda: default_constraints(robot) + [LockedJoints(["base", "wam_j3"])]) if locked else (lambda: None)
    fast = wbc.QPController(robot, constraints=cons())
    slow = wbc.QPController(robot, constraints=cons(), fast_path=False)
    assert fast._fast is not None and slow._fast is None
    rng = np.random.default_rng(4)
    q = robot.neutral()
    q[robot.arm_idx] = [0.0, 0.6, 0.0, 1.8, 0.0, 0.6, 0.0]
    damper_seen = False
    for k in range(200):
        T = robot.fk(q)
        T[:3, 3] += rng.uniform(-0.3, 0.3, 3)
        T[:3, :3] = exp_so3(rng.uniform(-0.5, 0.5, 3)) @ T[:3, :3]
        if k % 7 == 0:      # drive a joint into its damper zone now and then
            j = robot.arm_idx[k % 7]
            q[j] = robot.q_min[j] + rng.uniform(0.0, 0.1)
        fast.frame_task.set_target(T)
        slow.frame_task.set_target(T)
        a = fast.build(q).copy()
        b = slow.build(q).copy()
        assert np.abs(b.c).max() > 0
        assert np.allclose(a.H, b.H, atol=1e-12, rtol=1e-10)
        assert np.allclose(a.c, b.c, atol=1e-12, rtol=1e-10)
        assert np.allclose(a.lb, b.lb) and np.allclose(a.ub, b.ub)
        assert np.allclose(a.Hp, b.Hp, atol=1e-12, rtol=1e-10) and np.allclose(a.cp, b.cp, atol=1e-12, rtol=1e-10)
        assert a.rows == b.rows
        damper_seen |= any(r[0] == "joint_limit_damper" for r in a.rows)
        v_fast, v_slow = fast.solve(a), slow.solve(b)
        assert np.allclose(v_fast, v_slow, atol=1e-6)
        q = robot.integrate(q, v_fast, 0.002)
    assert damper_seen


@pytest.mark.parametrize("case", ["singular", "hold"])
def test_fast_and_modular_builds_agree_near_a_singularity_and_on_the_target(case):
    """The two builds also agree where the range space is damped (a fixed arm stretched straight up, M_J < M_0)
    and where the base hold is engaged (the target 0.1 mm from the tool)."""
    robot = wbc.sim.mobile_wam(None if case == "singular" else "differential")
    fast, slow = wbc.QPController(robot), wbc.QPController(robot, fast_path=False)
    q = robot.neutral()
    q[robot.arm_idx] = [0.0, 0.0, 0.0, 0.05, 0.0, 0.6, 0.0] if case == "singular" else \
        [0.0, 0.6, 0.0, 1.8, 0.0, 0.6, 0.0]
    T = robot.fk(q)
    T[:3, 3] += [0.0, 0.0, 0.02] if case == "singular" else [1e-4, 0.0, 0.0]
    for ctrl in (fast, slow):
        ctrl.frame_task.set_target(T)
    a, b = fast.build(q).copy(), slow.build(q).copy()
    if case == "singular":
        assert robot.manipulability(q) < fast.frame_task.singular_threshold
    else:
        base = next(t for t in fast.tasks if type(t).__name__ == "BaseTask")
        assert base.null_weight(robot, robot.kinematics(q)) > 0.3 * base.hold_cost
    for x, y in ((a.H, b.H), (a.c, b.c), (a.Hp, b.Hp), (a.cp, b.cp)):
        assert np.allclose(x, y, atol=1e-12, rtol=1e-10)
    assert np.allclose(fast.solve(a), slow.solve(b), atol=1e-9)


def _small_reach(**kwargs):
    """The mobile WAM, a default QP controller, an elbow-bent configuration and a target 1 cm from its tool."""
    robot = wbc.sim.mobile_wam("differential")
    ctrl = wbc.QPController(robot, **kwargs)
    q = robot.neutral()
    q[robot.arm_idx] = [0.0, 0.6, 0.0, 1.8, 0.0, 0.6, 0.0]
    T = robot.fk(q)
    T[:3, 3] += 0.01
    return robot, ctrl, q, T


def test_parameters_changed_on_the_tasks_take_effect_on_the_fast_path():
    robot, ctrl, q, T = _small_reach()
    J = robot.jacobian(q)
    v1 = ctrl.velocity(q, T)
    ctrl.frame_task.gain *= 2
    v2 = ctrl.velocity(q, T)
    assert np.linalg.norm(J @ v2) > 1.5 * np.linalg.norm(J @ v1)     # the pose rate follows the gain
    ctrl.tasks[1].cost = 1e-3          # a scalar set between ticks: validated, read by the next tick
    v3 = ctrl.velocity(q, T)
    assert np.all(np.isfinite(v3)) and not np.allclose(v3, v2)
    with pytest.raises(wbc.ConfigError, match="cost"):
        ctrl.tasks[1].cost = -1.0


def test_other_terms_use_the_modular_build():
    from wbc.constraints import AccelerationLimit

    robot = wbc.sim.mobile_wam("differential")
    ctrl = wbc.QPController(robot, constraints=default_constraints(robot) + [AccelerationLimit(5.0)])
    assert ctrl._fast is None
    assert wbc.QPController(robot, hierarchy="weighted")._fast is None


def test_interior_shortcut_returns_the_solvers_solution():
    """When the build's unconstrained minimiser lies in the box the solver is skipped; the command is the one the
    solver returns (on ticks with a damper or a bound active the solver runs)."""
    robot = wbc.sim.mobile_wam("differential")
    short = wbc.QPController(robot)
    full = wbc.QPController(robot, interior_shortcut=False)
    rng = np.random.default_rng(11)
    q = robot.neutral()
    q[robot.arm_idx] = [0.0, 0.6, 0.0, 1.8, 0.0, 0.6, 0.0]
    used = []
    for k in range(300):
        T = robot.fk(q)
        T[:3, 3] += rng.uniform(-0.3, 0.3, 3) * (0.05 if k % 3 else 1.0)
        T[:3, :3] = exp_so3(rng.uniform(-0.3, 0.3, 3)) @ T[:3, :3]
        if k % 11 == 0:
            j = robot.arm_idx[k % 7]
            q[j] = robot.q_max[j] - rng.uniform(0.0, 0.1)
        v_short = short.velocity(q, T)
        v_full = full.velocity(q, T)
        assert not full.last_shortcut
        used.append(short.last_shortcut)
        assert short.status == full.status == "solved"
        assert np.allclose(v_short, v_full, atol=1e-9, rtol=1e-9), k
        q = robot.integrate(q, v_short, 0.002)
    assert 0.05 < np.mean(used) < 0.95      # both branches were exercised


def test_a_changed_qp_copy_goes_to_the_solver():
    robot, ctrl, q, T = _small_reach()
    ctrl.frame_task.set_target(T)
    qp = ctrl.build(q)
    v = ctrl.solve(qp)
    assert ctrl.last_shortcut
    tight = qp.copy()
    tight.ub[:] = 0.5 * np.abs(v) + 1e-6
    tight.lb[:] = -tight.ub
    w = ctrl.solve(tight)
    assert not ctrl.last_shortcut and np.all(np.abs(w) <= tight.ub + 1e-9)


@pytest.mark.parametrize("fast_path", [True, False])
def test_plain_settings_changed_between_ticks_take_effect(fast_path):
    """Settings that are plain attributes (not validated properties) are seen too: the velocity scale, the pose
    task's speed cap, the base weight."""
    robot, ctrl, q, T = _small_reach(fast_path=fast_path)
    T[:3, 3] += [0.4, 0.0, 0.0]
    v1 = ctrl.velocity(q, T)
    vlim = next(c for c in ctrl.constraints if type(c).__name__ == "VelocityLimit")
    vlim.scale = 0.1
    v2 = ctrl.velocity(q, T)
    assert np.all(np.abs(v2) <= 0.1 * robot.v_max + 1e-9) and np.abs(v1).max() > np.abs(v2).max()
    vlim.scale = 1.0
    ctrl.frame_task.max_lin_speed = 0.01
    J = robot.jacobian(q)
    v3 = ctrl.velocity(q, T)
    assert np.linalg.norm((J @ v3)[:3]) < 0.5 * np.linalg.norm((J @ v1)[:3])
    ctrl.frame_task.max_lin_speed = 0.5
    base = next(t for t in ctrl.tasks if type(t).__name__ == "BaseTask")
    base.cost = 1.0
    v4 = ctrl.velocity(q, T)
    assert abs(v4[0]) < 0.5 * abs(v1[0])


@pytest.mark.parametrize("fast_path", [True, False])
def test_a_configuration_that_is_not_finite_is_refused_by_both_builds(fast_path):
    robot, ctrl, q, T = _small_reach(fast_path=fast_path)
    ctrl.velocity(q, T)
    q[robot.arm_idx[2]] = np.nan
    with pytest.raises(wbc.TargetError, match="not finite"):
        ctrl.velocity(q, T)
    with pytest.raises(wbc.TargetError, match="not finite"):
        robot.integrate(robot.neutral(), np.full(robot.nv, np.inf), 0.002)


@pytest.mark.parametrize("fast_path", [True, False])
def test_the_hold_and_the_singular_damping_settings_take_effect(fast_path):
    """BaseTask.hold_cost / hold_distance and FrameTask.singular_damping / singular_threshold, assigned between
    ticks, change the next command (the fast path repacks them)."""
    robot, ctrl, q, T = _small_reach(fast_path=fast_path)
    T = robot.fk(q)
    T[:3, 3] += [1e-4, 0.0, 0.0]           # on the target: the hold applies where it keeps M from falling
    base = next(t for t in ctrl.tasks if type(t).__name__ == "BaseTask")
    held = ctrl.velocity(q, T)
    base.hold_cost = 0.0
    free = ctrl.velocity(q, T)
    base.hold_cost, base.hold_distance = 1e-2, 1e-6   # a hold distance far below the error: no hold either
    assert np.allclose(ctrl.velocity(q, T), free, atol=1e-12)
    assert not np.allclose(held, free, atol=1e-9)
    assert np.abs(held[:2]).max() < np.abs(free[:2]).max()
    ctrl.frame_task.singular_threshold = 10.0          # every configuration counts as near-singular now
    damped = ctrl.velocity(q, T)
    ctrl.frame_task.singular_damping = 0.0
    assert np.allclose(ctrl.velocity(q, T), free, atol=1e-12)
    assert not np.allclose(damped, free, atol=1e-9)


def test_the_modular_build_takes_the_shortcut_only_from_its_own_scaling():
    """The modular build returns its scaled minimiser when it lies in the box, and calls the solver once the scaling
    is switched off (no stale minimiser from an earlier tick)."""
    robot, ctrl, q, T = _small_reach(fast_path=False)
    v = ctrl.velocity(q, T)
    assert ctrl.last_shortcut and ctrl.status == "solved"
    ctrl.scale_to_limits = False
    v_solver = ctrl.velocity(q, T)
    assert not ctrl.last_shortcut and ctrl.status == "solved"
    assert np.allclose(v, v_solver, atol=1e-6)
