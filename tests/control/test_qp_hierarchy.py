"""The QP's hierarchy and terms on descriptions of their own: no pose bias while a damper is active, dampers in each
joint's own units, tasks independent of their evaluation order, settings changeable between ticks, uniform scaling
into the velocity limits."""

import numpy as np
import pytest
from wbc.constraints import JointLimitDamper, TickContext
from wbc.tasks import BaseTask, ManipulabilityTask

import wbc
from wbc.control.qp_controller import default_tasks

# a 7-joint arm (one prismatic lift) on a planar base, every joint in its own link
_JOINTS = [("lift", "prismatic", "0 0 1", "0.1 0 0.3", -0.2, 0.2), ("j1", "revolute", "0 0 1", "0 0 0.1", -2.5, 2.5),
           ("j2", "revolute", "0 1 0", "0 0 0.1", -1.8, 1.8), ("j3", "revolute", "0 0 1", "0 0 0.35", -2.5, 2.5),
           ("j4", "revolute", "0 1 0", "0 0 0.05", -0.4, 2.6), ("j5", "revolute", "0 0 1", "0 0 0.3", -2.5, 2.5),
           ("j6", "revolute", "0 1 0", "0 0 0.05", -1.8, 1.8)]


def _link(name: str) -> str:
    return (f'<link name="{name}"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" '
            'ixz="0" iyz="0"/></inertial></link>')


def _urdf(mobile: bool) -> str:
    s = ['<?xml version="1.0"?><robot name="lift_arm">', _link("root")]
    prev = "root"
    joints = [("base_x", "prismatic", "1 0 0", "0 0 0", -50, 50), ("base_y", "prismatic", "0 1 0", "0 0 0", -50, 50),
              ("base_yaw", "revolute", "0 0 1", "0 0 0", -1e3, 1e3)] if mobile else []
    for name, kind, axis, xyz, lo, hi in joints + _JOINTS:
        s.append(_link(name + "_link"))
        s.append(f'<joint name="{name}" type="{kind}"><parent link="{prev}"/><child link="{name}_link"/>'
                 f'<origin xyz="{xyz}"/><axis xyz="{axis}"/><limit lower="{lo}" upper="{hi}" effort="50" '
                 'velocity="1.5"/></joint>')
        prev = name + "_link"
    s.append(_link("tool"))
    s.append(f'<joint name="tool_fixed" type="fixed"><parent link="{prev}"/><child link="tool"/>'
             '<origin xyz="0 0 0.12"/></joint></robot>')
    return "".join(s)


def _robot(mobile: bool, folder):
    path = folder / "lift_arm.urdf"
    path.write_text(_urdf(mobile))
    if mobile:
        return wbc.RobotModel.from_urdf(path, "tool", base_joints=("base_x", "base_y", "base_yaw"),
                                        base="differential")
    return wbc.RobotModel.from_urdf(path, "tool")


@pytest.fixture(scope="module", params=[False, True], ids=["fixed", "mobile"])
def robot(request, tmp_path_factory):
    return _robot(request.param, tmp_path_factory.mktemp("desc"))


def _home(robot):
    q = robot.neutral()
    q[robot.arm_idx] = [0.0, 0.3, 0.5, 0.2, 1.2, 0.3, 0.6]
    return q


def _run(ctrl, q, T, ticks):
    robot = ctrl.robot
    stages = 0
    for _ in range(ticks):
        q = robot.integrate(q, ctrl.velocity(q, T), ctrl.dt)
        stages = max(stages, ctrl.last_stages)
    return q, stages


def test_a_reachable_target_near_a_limit_is_reached_with_the_secondary_tasks_on(robot):
    """The target's configuration has j4 0.05 rad from its lower limit (inside the damper's influence zone, outside
    its safety distance): the manipulability climb and the posture pull the arm elsewhere, the damper bounds j4,
    and the two-stage solve keeps them from biasing the pose."""
    q_goal = _home(robot)
    j4 = robot.arm_idx[4]
    q_goal[j4] = robot.q_min[j4] + 0.05
    T = robot.fk(q_goal)
    ctrl = wbc.QPController(robot)
    q, stages = _run(ctrl, _home(robot), T, 3000)
    err = np.linalg.norm(robot.fk(q)[:3, 3] - T[:3, 3])
    # 3: the two-stage solve; 2: the default's null-space step, whose one solve under J v = s xdot is its stage 2
    assert stages >= 2, "the damper must have been active with the secondary tasks pulling (the case under test)"
    assert err < 1e-4, f"{err * 1e3:.3f} mm short of a reachable target"
    assert np.all(q[robot.arm_idx] >= robot.q_min[robot.arm_idx])


def test_a_posture_pulling_past_a_limit_stalls_the_one_qp_form_but_not_the_two_stage_solve(robot, monkeypatch):
    """The same reach with a posture (cost 0.1) pulling j4 1 rad past the limit the damper holds it at: the two-stage
    solve reaches the target; with it switched off, the blocked pull leaks into the pose and the arm stops
    millimetres short (measured 8-24 mm), the stall this solve exists to prevent. The two-stage solve is the uniform
    saturation's; the default's null-space step (one solve under J v = s xdot, its stage 2) reaches it too."""
    q_goal = _home(robot)
    j4 = robot.arm_idx[4]
    q_goal[j4] = robot.q_min[j4] + 0.05
    T = robot.fk(q_goal)
    errors = {}
    for two_stage in (True, False, "null_space"):
        ctrl = wbc.QPController(robot, saturation="null_space" if two_stage == "null_space" else "uniform")
        q_ref = _home(robot)
        q_ref[j4] = robot.q_min[j4] - 1.0
        ctrl.tasks[2].set_reference(robot, q_ref)
        ctrl.tasks[2].cost = 0.1
        if not two_stage:
            monkeypatch.setattr(ctrl, "_two_stage", lambda qp, v: v)
        q, _ = _run(ctrl, _home(robot), T, 3000)
        errors[two_stage] = np.linalg.norm(robot.fk(q)[:3, 3] - T[:3, 3])
        assert np.all(q[robot.arm_idx] >= robot.q_min[robot.arm_idx])
    assert errors[True] < 1e-4 and errors[False] > 3e-3 and errors["null_space"] < 1e-4, errors


def test_the_damper_speaks_each_joints_units(robot):
    """A prismatic joint's influence and safety distances are metres (0.03 / 0.004 by default), not 0.15 rad read as
    metres: 0.1 m from its limit the lift is free, 0.02 m from it it is bounded; a revolute joint 0.1 rad away is
    bounded."""
    damper = JointLimitDamper()
    kinds = dict(zip(robot.arm_joints, damper.per_joint(robot)[0], strict=True))
    assert kinds["lift"] == pytest.approx(0.03) and kinds["j1"] == pytest.approx(0.15)
    ctx = TickContext(0.002, np.zeros(robot.nv))
    q = _home(robot)
    lift = robot.arm_idx[0]
    q[lift] = robot.q_max[lift] - 0.1
    con = damper.compute(robot, robot.kinematics(q), ctx)
    assert robot.n_base not in con.ub_idx.tolist()
    q[lift] = robot.q_max[lift] - 0.02
    con = damper.compute(robot, robot.kinematics(q), ctx)
    k = con.ub_idx.tolist().index(robot.n_base)
    assert con.ub_val[k] == pytest.approx(0.2 * (0.02 - 0.004) / (0.03 - 0.004))
    q[robot.arm_idx[1]] = robot.q_max[robot.arm_idx[1]] - 0.1
    con = damper.compute(robot, robot.kinematics(q), ctx)
    assert robot.n_base + 1 in con.ub_idx.tolist()


def test_the_qp_does_not_depend_on_the_order_of_its_tasks(robot):
    T = robot.fk(_home(robot))
    T[:3, 3] += [0.05, -0.03, 0.02]
    q = _home(robot)
    built = []
    for order in (lambda ts: ts, lambda ts: ts[::-1]):
        tasks = order(default_tasks(robot))
        ctrl = wbc.QPController(robot, tasks=tasks, fast_path=False)
        ctrl.frame_task.set_target(T)
        built.append(ctrl.build(q).copy())
    assert np.abs(built[0].c).max() > 0
    np.testing.assert_allclose(built[0].H, built[1].H, atol=1e-14)
    np.testing.assert_allclose(built[0].c, built[1].c, atol=1e-14)


def test_base_task_cost_is_a_pure_function_of_the_tick(tmp_path):
    robot = _robot(True, tmp_path)
    tasks = default_tasks(robot)
    base = next(t for t in tasks if isinstance(t, BaseTask))
    base.cost_near, base.cost_far, base.distance = 0.5, 2e-5, 0.1
    T = robot.fk(_home(robot))
    T[:3, 3] += [0.05, 0.0, 0.0]
    tasks[0].set_target(T)
    kin = robot.kinematics(_home(robot))
    before = base.objective(robot, kin).H.copy()
    next(t for t in tasks if isinstance(t, ManipulabilityTask)).objective(robot, kin)
    after = base.objective(robot, kin).H
    np.testing.assert_array_equal(before, after)
    assert before[0, 0] == pytest.approx(2e-5 + (0.5 - 2e-5) * np.exp(-0.25), rel=1e-9)


def test_settings_changed_between_ticks_take_effect_on_both_builds(robot):
    T = robot.fk(_home(robot))
    T[:3, 3] += [0.03, 0.0, 0.0]
    for fast in (True, False):
        ctrl = wbc.QPController(robot, fast_path=fast)
        v1 = ctrl.velocity(_home(robot), T)
        ctrl.tasks[1].cost = 5e-3                      # a plain float on the manipulability task
        ctrl.tasks[2].cost = np.full(len(robot.arm_idx), 1e-3)
        v2 = ctrl.velocity(_home(robot), T)
        assert np.all(np.isfinite(v2)) and not np.allclose(v1, v2)
        with pytest.raises(wbc.ConfigError):
            ctrl.tasks[2].cost = [1.0, 2.0]


def test_a_saturating_command_is_scaled_uniformly_into_the_limits(robot):
    """A target far away asks for more than the velocity limits: the command is the unconstrained minimiser scaled
    down uniformly (direction kept, as RMRC scales), not clipped input by input: saturation="uniform" (the former
    default)."""
    q = _home(robot)
    T = robot.fk(q)
    T[:3, 3] += [0.0, 0.3, 0.1]
    ctrl = wbc.QPController(robot, saturation="uniform")
    ctrl.frame_task.gain = 40.0
    ctrl.frame_task.max_lin_speed = 5.0
    ctrl.frame_task.set_target(T)
    qp = ctrl.build(q)
    ratio = ctrl.last_ratio
    assert ratio > 1.0, "the scenario must saturate"
    v = ctrl.solve(qp)
    v_free = -np.linalg.solve(qp.H, qp.c)          # the scaled objective's minimiser
    assert np.max(np.abs(v) / robot.v_max) == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(v, v_free, atol=1e-6)
    unscaled = wbc.QPController(robot, scale_to_limits=False)
    unscaled.frame_task.gain, unscaled.frame_task.max_lin_speed = 40.0, 5.0
    unscaled.frame_task.set_target(T)
    qp_u = unscaled.build(q)
    np.testing.assert_allclose(-np.linalg.solve(qp_u.H, qp_u.c) / ratio, v, atol=1e-6)
