"""Constrained moves (SPEC 7): the primitives' reference trajectories (kinematics only), then the runner on the
plant in front of the board: a touch stops within the tick its threshold is crossed, moves complete, time out,
halt; the -14 N regulator holds contact while sliding; the safety limit stops a collision; QP rows bound a move."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import HOME_ARM, home, mobile_wam

import wbc
from wbc.geometry.rotations import exp_so3, rotation_angle
from wbc.moves import (
    GoToPose,
    JointPose,
    MoveConstraint,
    MoveSample,
    MoveStart,
    MoveStatus,
    Spiral,
    Velocity,
    make_controller,
    run_move,
    takes_twist,
)


def _start(robot, q=None) -> MoveStart:
    q = home(robot) if q is None else q
    return MoveStart(0.0, robot.fk(q), q.copy(), robot)


def _sample_at(T, q=None) -> MoveSample:
    return MoveSample(0.0, T, np.zeros(6), q=q)


# ================================================================================ primitives (no physics)
def test_go_to_pose_reference_is_a_straight_line_at_the_speed_limit_and_reaches_the_goal():
    robot = mobile_wam("differential")
    st = _start(robot)
    T0 = st.T_world_ee
    goal = T0.copy()
    goal[:3, 3] += [0.06, -0.02, 0.03]
    goal[:3, :3] = exp_so3(np.array([0.0, 0.0, 0.3])) @ T0[:3, :3]
    prim = GoToPose(goal, max_lin_speed=0.05, max_ang_speed=0.5)
    prim.start(st)
    d = np.linalg.norm(goal[:3, 3] - T0[:3, 3])
    assert prim.duration == pytest.approx(max(d / 0.05, 0.3 / 0.5))
    T_a, tw = prim.reference(0.0)
    np.testing.assert_allclose(T_a, T0, atol=1e-12)
    dt = 1e-3
    for t in (0.1, 0.5, 1.0):
        Ta, tw = prim.reference(t)
        Tb, _ = prim.reference(t + dt)
        v = (Tb[:3, 3] - Ta[:3, 3]) / dt
        assert np.linalg.norm(v) == pytest.approx(0.05, rel=1e-6)
        np.testing.assert_allclose(v, tw[:3], rtol=1e-6)
        assert rotation_angle(Ta[:3, :3], Tb[:3, :3]) / dt == pytest.approx(np.linalg.norm(tw[3:]), rel=1e-3)
        # on the line from start to goal
        u = (goal[:3, 3] - T0[:3, 3]) / d
        off = Ta[:3, 3] - T0[:3, 3]
        assert np.linalg.norm(off - u * (off @ u)) < 1e-12
    T_end, tw_end = prim.reference(prim.duration + 0.5)
    np.testing.assert_allclose(T_end, goal, atol=1e-12)
    assert not tw_end.any()
    # completion and progress from measured poses
    assert prim.done(prim.duration, _sample_at(goal)) and prim.progress(prim.duration, _sample_at(goal)) == 1.0
    assert not prim.done(prim.duration - 0.01, _sample_at(goal))
    assert not prim.done(prim.duration, _sample_at(T0))
    half, _ = prim.reference(prim.duration / 2)
    assert prim.progress(1.0, _sample_at(half)) == pytest.approx(0.5, abs=1e-6)
    assert prim.progress(0.0, _sample_at(T0)) == 0.0


def test_go_to_pose_relative_goal_and_bad_arguments():
    robot = mobile_wam("differential")
    st = _start(robot)
    rel = np.eye(4)
    rel[2, 3] = -0.03
    prim = GoToPose(rel, frame="ee")
    prim.start(st)
    np.testing.assert_allclose(prim.goal_world[:3, 3], st.T_world_ee[:3, 3] - 0.03 * st.T_world_ee[:3, 2])
    with pytest.raises(wbc.TargetError):
        GoToPose(np.full((4, 4), np.nan))
    with pytest.raises(wbc.ConfigError, match="max_lin_speed"):
        GoToPose(rel, max_lin_speed=0.0)
    with pytest.raises(wbc.ConfigError, match="tolerance"):
        GoToPose(rel, tolerance=(0.001, 0.01, 3.0))
    with pytest.raises(wbc.ConfigError, match="not been started"):
        GoToPose(rel).reference(0.0)
    bad = GoToPose(rel, frame="no_such_frame")
    with pytest.raises(wbc.ConfigError, match="valid frames"):
        bad.start(st)


@pytest.mark.parametrize("frame", ["ee", "world"])
def test_velocity_reference_holds_its_twist(frame):
    robot = mobile_wam("differential")
    st = _start(robot)
    T0 = st.T_world_ee
    twist = np.array([0.01, -0.02, 0.005, 0.0, 0.0, 0.1])
    prim = Velocity(twist, frame=frame)
    prim.start(st)
    R_f = T0[:3, :3] if frame == "ee" else np.eye(3)
    for t in (0.0, 1.0, 7.5, 100.0):
        T, tw = prim.reference(t)
        np.testing.assert_allclose(T[:3, 3], T0[:3, 3] + R_f @ twist[:3] * t, atol=1e-12)
        np.testing.assert_allclose(T[:3, :3], exp_so3(R_f @ twist[3:] * t) @ T0[:3, :3], atol=1e-12)
        np.testing.assert_allclose(tw, np.r_[R_f @ twist[:3], R_f @ twist[3:]])
    assert math.isnan(prim.progress(5.0, _sample_at(T0))) and not prim.done(1e6, _sample_at(T0))


def test_velocity_with_a_distance_or_a_duration_ends():
    robot = mobile_wam("differential")
    st = _start(robot)
    T0 = st.T_world_ee
    prim = Velocity([0.0, 0.0, -0.02, 0, 0, 0], distance=0.03)
    prim.start(st)
    T_end, tw = prim.reference(5.0)
    np.testing.assert_allclose(T_end[:3, 3], T0[:3, 3] - 0.03 * T0[:3, 2], atol=1e-12)
    assert not tw.any()
    assert prim.done(1.5, _sample_at(T_end)) and prim.progress(1.5, _sample_at(T_end)) == pytest.approx(1.0)
    mid, _ = prim.reference(0.75)
    assert not prim.done(0.75, _sample_at(mid)) and prim.progress(0.75, _sample_at(mid)) == pytest.approx(0.5)
    dwell = Velocity(np.zeros(6), duration=0.5)
    dwell.start(st)
    assert dwell.progress(0.25, _sample_at(T0)) == 0.5 and dwell.done(0.5, _sample_at(T0))
    with pytest.raises(wbc.ConfigError, match="non-zero linear velocity"):
        Velocity(np.zeros(6), distance=0.1)
    with pytest.raises(wbc.ConfigError, match="not both"):
        Velocity(np.ones(6), distance=0.1, duration=1.0)
    with pytest.raises(wbc.TargetError):
        Velocity([0.0, np.inf, 0, 0, 0, 0])


def test_spiral_is_archimedean_with_its_pitch_and_speed_in_the_ee_plane():
    robot = mobile_wam("differential")
    st = _start(robot)
    T0 = st.T_world_ee
    pitch, speed, R = 0.001, 0.02, 0.02
    prim = Spiral(pitch=pitch, speed=speed, max_radius=R)
    prim.start(st)
    ts = np.arange(0.0, prim.duration, 0.001)
    P = np.array([prim.reference(t)[0][:3, 3] for t in ts]) - T0[:3, 3]
    x, y, z = P @ T0[:3, 0], P @ T0[:3, 1], P @ T0[:3, 2]
    assert np.abs(z).max() < 1e-12                                  # in the start pose's X-Y plane
    r = np.hypot(x, y)
    theta = np.unwrap(np.arctan2(y, x))
    assert theta[-1] > 2 * math.pi * 15                              # many turns, outwards
    assert np.all(np.diff(r) > -1e-12) and np.all(np.diff(theta) > 0)
    np.testing.assert_allclose(r[ts > 0.5], pitch * theta[ts > 0.5] / (2 * math.pi), rtol=1e-6)
    # successive turns at one angle are one pitch apart
    for k in range(3, 12):
        i = np.argmin(np.abs(theta - 2 * math.pi * k))
        j = np.argmin(np.abs(theta - 2 * math.pi * (k + 1)))
        assert r[j] - r[i] == pytest.approx(pitch, rel=5e-3)
    # constant speed along the curve, and the twist is the reference's derivative
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1) / np.diff(ts)
    assert np.abs(seg[ts[1:] > 0.2] / speed - 1.0).max() < 1e-3
    for t in (0.3, 4.0, 15.0):
        Ta, tw = prim.reference(t)
        Tb, _ = prim.reference(t + 1e-5)
        np.testing.assert_allclose((Tb[:3, 3] - Ta[:3, 3]) / 1e-5, tw[:3], atol=2e-5)
        np.testing.assert_allclose(Ta[:3, :3], T0[:3, :3])
    # coverage time ~ pi R^2 / (pitch speed), ends at the max radius
    assert prim.duration == pytest.approx(prim.coverage_time, rel=0.01)
    assert np.linalg.norm(prim.reference(prim.duration)[0][:3, 3] - T0[:3, 3]) == pytest.approx(R, rel=1e-9)
    assert prim.done(prim.duration, _sample_at(T0)) and not prim.done(prim.duration * 0.99, _sample_at(T0))
    assert prim.progress(prim.duration / 2, _sample_at(T0)) == pytest.approx(0.5)
    with pytest.raises(wbc.ConfigError, match="pitch"):
        Spiral(pitch=-0.001)


def test_joint_pose_quintic_reference_peaks_at_the_speed_limit():
    robot = mobile_wam("differential")
    st = _start(robot)
    goal = HOME_ARM + np.array([0.4, -0.2, 0.1, 0.3, -0.5, 0.2, 0.8])
    prim = JointPose(goal, max_speed=0.8)
    prim.start(st)
    assert prim.duration == pytest.approx(1.875 * 0.8 / 0.8)
    ts = np.linspace(0.0, prim.duration, 2001)
    Q = np.array([prim.joint_reference(t)[0] for t in ts])
    QD = np.array([prim.joint_reference(t)[1] for t in ts])
    np.testing.assert_allclose(Q[0], HOME_ARM, atol=1e-12)
    np.testing.assert_allclose(Q[-1], goal, atol=1e-12)
    assert np.abs(QD).max() == pytest.approx(0.8, rel=1e-4) and np.abs(QD[[0, -1]]).max() < 1e-9
    np.testing.assert_allclose(np.gradient(Q, ts, axis=0)[5:-5], QD[5:-5], atol=1e-4)
    q_goal = st.q.copy()
    q_goal[robot.arm_idx] = goal
    assert prim.done(prim.duration, _sample_at(robot.fk(q_goal), q_goal))
    assert prim.progress(0.0, _sample_at(st.T_world_ee, st.q)) == 0.0
    T, _ = prim.reference(prim.duration)
    np.testing.assert_allclose(T, robot.fk(q_goal), atol=1e-12)
    out = JointPose(np.r_[HOME_ARM[:3], 3.5, HOME_ARM[4:]])
    with pytest.raises(wbc.TargetError, match="outside the joint ranges"):
        out.start(st)
    with pytest.raises(wbc.TargetError, match="7 joint angles"):
        JointPose(np.zeros(6)).start(st)


# ================================================================================ the runner on the plant
from wbc.sim import GroundTruth, Plant, approach_pose, solve_arm  # noqa: E402

#: board (x, y) [m] of the contact point: between the target and the right hole, above the row (no hole under it)
CLEAR = (0.025, 0.02)


@pytest.fixture(scope="module")
def q_board(robot, scene):
    """Arm joints with the plug's tip 5 mm in front of the board, clear of the holes."""
    return solve_arm(robot, approach_pose(scene, standoff=0.005, offset=CLEAR))


@pytest.fixture(scope="module")
def rmrc(robot):
    return make_controller(robot, "rmrc")


@pytest.fixture(scope="module")
def qp(robot):
    return make_controller(robot, "qp")


def _plant(scene, q_arm, seed=0):
    return Plant.from_scene(scene, seed=seed, arm_q=q_arm)


def _touch():
    return MoveConstraint.until("force", "z", "<=", -12.0, name="touch")


@pytest.mark.parametrize("ctrl_name", ["qp", "rmrc"])
def test_touch_stops_in_the_tick_the_threshold_is_crossed(robot, scene, q_board, ctrl_name, request):
    ctrl = request.getfixturevalue(ctrl_name)
    plant = _plant(scene, q_board)
    touch = _touch()
    res = run_move(plant, ctrl, robot, Velocity([0.0, 0.0, 0.01, 0.0, 0.0, 0.0]), [touch], timeout=3.0)
    assert res.status is MoveStatus.STOPPED_BY_CONSTRAINT and res.stopped
    assert [e.name for e in res.ended_by] == ["touch"] and res.stopped_by(touch) and res.stopped_by("touch")
    ev = res.event("touch")
    tr = res.trace.arrays()
    fz = tr["wrench"][:, 2]
    assert fz[0] > -2.0                                      # it started in free space
    first = int(np.argmax(fz <= -12.0))
    assert fz[first] <= -12.0 and np.all(fz[:first] > -12.0)
    assert first == len(fz) - 1                              # the crossing sample is the last one: no extra tick
    assert ev.time == pytest.approx(tr["t"][first]) and ev.value == pytest.approx(fz[first]) and ev.value <= -12.0
    assert res.duration == pytest.approx(ev.time - res.start_time)
    assert 0.3 < res.duration < 1.0                          # 5 mm at 10 mm/s, plus the build-up
    assert math.isnan(res.progress) and res.distance > 0.004
    # the zero command went out with the stop: the servo reference no longer moves
    q_ref = GroundTruth(plant).arm_reference()
    for _ in range(25):
        plant.step()
    np.testing.assert_allclose(GroundTruth(plant).arm_reference(), q_ref, atol=1e-12)
    assert abs(plant.ee_wrench()[2]) < 30.0
    json.dumps(res.to_dict(trace=True))


def test_go_to_pose_completes_with_progress_one(robot, scene, q_board, rmrc):
    plant = _plant(scene, q_board)
    back = np.eye(4)
    back[2, 3] = -0.03
    res = run_move(plant, rmrc, robot, GoToPose(back, max_lin_speed=0.03, frame="ee"), timeout=5.0)
    assert res.status is MoveStatus.COMPLETED and res.completed and res.progress == 1.0 and not res.ended_by
    assert res.distance == pytest.approx(0.03, abs=1e-3)
    assert res.displacement @ res.T_start[:3, 2] == pytest.approx(-0.03, abs=1e-3)
    assert res.duration == pytest.approx(1.0, abs=0.2)      # 30 mm at 30 mm/s with the feed-forward
    true_move = GroundTruth(plant).ee_pose()[:3, 3] - (approach_pose(scene, standoff=0.005, offset=CLEAR))[:3, 3]
    assert np.linalg.norm(true_move - res.displacement) < 1e-3


def test_timeout_reports_partial_progress(robot, scene, q_board, rmrc):
    plant = _plant(scene, q_board)
    back = np.eye(4)
    back[2, 3] = -0.1
    res = run_move(plant, rmrc, robot, GoToPose(back, max_lin_speed=0.02, frame="ee"), timeout=1.0)
    assert res.status is MoveStatus.TIMEOUT and not res.ended_by
    assert res.duration == pytest.approx(1.0, abs=0.003)
    assert 0.15 < res.progress < 0.25                       # 20 mm of 100 mm
    assert res.to_dict()["status"] == "timeout"


def test_regulator_holds_minus_14N_while_sliding(robot, scene, q_board, rmrc):
    plant = _plant(scene, q_board)
    touch = run_move(plant, rmrc, robot, Velocity([0.0, 0.0, 0.01, 0, 0, 0]), [_touch()], timeout=3.0)
    assert touch.stopped
    hold = MoveConstraint("force", "z", "=", -14.0, mode="regulator", gain=0.0015, tolerance=2.0, name="hold")
    res = run_move(plant, rmrc, robot, Velocity([0.02, 0.0, 0.0, 0, 0, 0], distance=0.03), [hold], timeout=4.0)
    assert res.status is MoveStatus.COMPLETED and res.progress == 1.0
    assert res.regulated_ticks == res.ticks                 # an "=" regulator always acts
    tr = res.trace.arrays()
    slide = res.displacement @ res.T_start[:3, 0]
    assert slide == pytest.approx(0.03, abs=1.5e-3)         # slid 30 mm along the ee x, in contact
    fz = tr["wrench"][:, 2]
    assert fz.max() < -8.0                                  # never lost contact
    steady = tr["t"] - tr["t"][0] > 0.2
    assert abs(fz[steady].mean() + 14.0) < 1.0 and fz[steady].std() < 1.0
    assert np.abs(fz[steady] + 14.0).max() < 3.5
    assert GroundTruth(plant).plug_state().held and not GroundTruth(plant).plug_state().inserted


def test_safety_force_limit_halts_a_collision(robot, scene, q_board, rmrc):
    plant = _plant(scene, q_board)
    into = np.eye(4)
    into[2, 3] = 0.03                                       # 3 cm through the board's surface
    res = run_move(plant, rmrc, robot, GoToPose(into, max_lin_speed=0.02, frame="ee"), timeout=5.0)
    assert res.status is MoveStatus.STOPPED_BY_CONSTRAINT
    assert [e.name for e in res.ended_by] == ["safety_force"]
    assert res.ended_by[0].value >= 60.0 and res.progress < 0.3
    tr = res.trace.arrays()
    assert np.linalg.norm(tr["wrench"][:-1, :3], axis=1).max() < 60.0      # it stopped at the first sample above
    res2 = run_move(_plant(scene, q_board), rmrc, robot, GoToPose(into, max_lin_speed=0.02, frame="ee"),
                    timeout=5.0, safety_force=30.0)
    assert res2.stopped_by("safety_force") and 30.0 <= res2.ended_by[0].value < 40.0
    assert res2.duration < res.duration


def test_a_move_starting_outside_a_hard_limit_ends_at_once(robot, scene, q_board, rmrc):
    plant = _plant(scene, q_board)
    away = MoveConstraint("position", "z", "<", 0.0, frame="ee", name="never")     # 0 < 0 is already violated
    res = run_move(plant, rmrc, robot, Velocity([0, 0, -0.01, 0, 0, 0]), [away], timeout=1.0)
    assert res.stopped_by("never") and res.ticks == 0 and res.duration == 0.0


def test_joint_pose_deploys_the_arm(robot, scene, q_board, rmrc):
    plant = _plant(scene, q_board)
    prim = JointPose(HOME_ARM, max_speed=1.0)
    res = run_move(plant, rmrc, robot, prim, timeout=5.0)
    assert res.status is MoveStatus.COMPLETED and res.progress == 1.0
    assert res.duration == pytest.approx(prim.duration, abs=0.3)
    assert np.abs(plant.arm_positions() - HOME_ARM).max() < prim.tolerance
    np.testing.assert_allclose(GroundTruth(plant).base_pose(), 0.0, atol=1e-4)            # the base held still


def test_lost_heartbeat_halts_the_move(robot, scene, q_board, rmrc):
    plant = _plant(scene, q_board)
    plant.faults.heartbeat_loss = (0.05, 100.0)
    res = run_move(plant, rmrc, robot, Velocity([0, 0, -0.01, 0, 0, 0]), timeout=2.0)
    assert res.status is MoveStatus.HALTED and "heartbeat" in res.message
    assert 0.1 < res.duration < 0.2


def test_position_row_bounds_the_move(robot, scene, q_board):
    """Backing away at 20 mm/s with a QP row "ee displacement along z > -10 mm": the move stops at the bound."""
    row = MoveConstraint("position", "z", ">", -0.01, mode="row", frame="ee", name="keep_near")
    ctrl = make_controller(robot, "qp", rows=[row])
    plant = _plant(scene, q_board)
    res = run_move(plant, ctrl, robot, Velocity([0, 0, -0.02, 0, 0, 0]), [row], timeout=1.2)
    assert res.status is MoveStatus.TIMEOUT
    tr = res.trace.arrays()
    dz = (tr["position"] - tr["position"][0]) @ res.T_start[:3, 2]
    assert dz.min() > -0.0102 and dz[-1] == pytest.approx(-0.01, abs=3e-4)
    assert not row.row().armed                              # disarmed after the move
    with pytest.raises(wbc.ConfigError, match="not among the controller's constraints"):
        run_move(plant, make_controller(robot, "qp"), robot, Velocity(np.zeros(6)), [row], timeout=0.1)


def test_set_up_errors(robot, scene, q_board):
    plant = _plant(scene, q_board)
    moving_base = wbc.QPController(robot)
    with pytest.raises(wbc.ConfigError, match="moves the base in an arm-only move"):
        run_move(plant, moving_base, robot, GoToPose(np.eye(4), frame="ee"), timeout=0.5)
    rmrc = make_controller(robot, "rmrc")
    with pytest.raises(wbc.ConfigError, match="joint space"):
        run_move(plant, rmrc, robot, JointPose(HOME_ARM), [MoveConstraint(
            "force", "z", "=", -14.0, mode="regulator", gain=0.001, tolerance=1.0)])
    with pytest.raises(wbc.ConstraintSpecError, match="unknown frame"):
        run_move(plant, rmrc, robot, Velocity(np.zeros(6)), [MoveConstraint("force", "z", "<", 1.0, frame="nope")])
    with pytest.raises(wbc.ConfigError, match="timeout"):
        run_move(plant, rmrc, robot, Velocity(np.zeros(6)), timeout=0.0)
    with pytest.raises(wbc.ConfigError, match="safety_force"):
        run_move(plant, rmrc, robot, Velocity(np.zeros(6)), safety_force=float("nan"))
    with pytest.raises(wbc.ConfigError, match="constraints must be"):
        run_move(plant, rmrc, robot, Velocity(np.zeros(6)), ["force z < 3"])


class _NoTwist:
    """A controller without the feed-forward input (not a wbc.control Controller): the runner leads its reference
    instead, by the gain the caller gives."""

    def __init__(self, inner):
        self.inner = inner

    def velocity(self, q, target):
        return self.inner.velocity(q, target)


def test_regulator_over_a_controller_without_feed_forward(robot, scene, q_board):
    inner = make_controller(robot, "rmrc")
    ctrl = _NoTwist(inner)
    assert not takes_twist(ctrl) and takes_twist(inner)
    plant = _plant(scene, q_board)
    hold = MoveConstraint("force", "z", "=", -14.0, mode="regulator", gain=0.0015, tolerance=2.0)
    res = run_move(plant, ctrl, robot, Velocity(np.zeros(6), duration=1.0), [hold], timeout=2.0,
                   tracking_gain=inner.tracking_gain)
    assert res.completed
    tr = res.trace.arrays()
    fz = tr["wrench"][:, 2]
    late = tr["t"] - tr["t"][0] > 0.6
    assert fz.min() < -10.0 and abs(fz[late].mean() + 14.0) < 1.5


def test_whole_body_move_drives_base_and_arm(robot, scene, q_board):
    plant = _plant(scene, q_board)
    ctrl = make_controller(robot, "qp", arm_only=False)
    back = np.eye(4)
    back[2, 3] = -0.05
    res = run_move(plant, ctrl, robot, GoToPose(back, max_lin_speed=0.05, frame="ee"), timeout=3.0, arm_only=False)
    assert res.completed
    true_move = GroundTruth(plant).ee_pose()[:3, 3] - approach_pose(scene, standoff=0.005, offset=CLEAR)[:3, 3]
    assert np.linalg.norm(true_move - res.displacement) < 2e-3
    with pytest.raises(wbc.ConfigError, match="differential-drive"):
        run_move(plant, make_controller(mobile_wam(None), "rmrc"), mobile_wam(None), Velocity(np.zeros(6)),
                 arm_only=False)


class _FailsAfter:
    """A controller whose solver fails after ``n`` ticks (as a strict QPController raises)."""

    def __init__(self, inner, n):
        self.inner, self.n = inner, n

    def velocity(self, q, target, twist=None):
        self.n -= 1
        if self.n < 0:
            raise wbc.SolverError("infeasible (test)")
        return self.inner.velocity(q, target, twist)


def test_a_failing_controller_faults_the_move_and_stops_the_arm(robot, scene, q_board, rmrc):
    plant = _plant(scene, q_board)
    res = run_move(plant, _FailsAfter(rmrc, 50), robot, Velocity([0, 0, -0.02, 0, 0, 0]), timeout=2.0)
    assert res.status is MoveStatus.FAULTED and "infeasible (test)" in res.message and res.ticks == 50
    q_ref = GroundTruth(plant).arm_reference()
    for _ in range(10):
        plant.step()
    np.testing.assert_allclose(GroundTruth(plant).arm_reference(), q_ref, atol=1e-12)


def test_hard_limits_on_a_named_frame_position_and_on_the_ee_speed(robot, scene, q_board, rmrc):
    # the ee's x in the base frame (the board is ahead along +x): stop 3 mm further on, before the board (5 mm away)
    q = home(robot)
    q[robot.arm_idx] = q_board
    x0 = (np.linalg.inv(robot.fk(q, "base")) @ robot.fk(q))[0, 3]
    ahead = MoveConstraint("position", "x", "<", x0 + 0.003, frame="base", name="ahead")
    res = run_move(_plant(scene, q_board), rmrc, robot, Velocity([0, 0, 0.01, 0, 0, 0]), [ahead], timeout=2.0)
    assert res.stopped_by("ahead") and res.event("ahead").value >= x0 + 0.003
    assert res.event("ahead").value < x0 + 0.003 + 0.0001             # one tick at 10 mm/s is 20 um
    assert abs(res.trace.arrays()["wrench"][:, 2]).max() < 2.0          # no contact yet
    # a speed limit below the commanded speed trips while the ee accelerates
    slow = MoveConstraint("velocity", "xyz", "<", 0.015, name="speed")
    res = run_move(_plant(scene, q_board), rmrc, robot, Velocity([0, 0, -0.02, 0, 0, 0]), [slow], timeout=2.0)
    assert res.stopped_by("speed") and 0.015 <= res.event("speed").value < 0.02
    assert res.duration < 0.3


def test_spiral_under_the_contact_hold_tracks_its_reference(robot, scene, q_board, qp):
    plant = _plant(scene, q_board)
    assert run_move(plant, qp, robot, Velocity([0.0, 0.0, 0.01, 0, 0, 0]), [_touch()], timeout=3.0).stopped
    hold = MoveConstraint("force", "z", "=", -14.0, mode="regulator", gain=0.0015, tolerance=2.0, name="hold")
    prim = Spiral(pitch=0.002, speed=0.02, max_radius=0.005)
    res = run_move(plant, qp, robot, prim, [hold], timeout=5.0)
    assert res.completed and res.duration == pytest.approx(prim.duration, abs=0.01)
    tr = res.trace.arrays()
    R0 = res.T_start[:3, :3]
    lag = np.linalg.norm((tr["position"] - tr["reference"]) @ R0[:, :2], axis=1)     # in-plane tracking error
    # sliding friction (about 0.3 x 14 N) against the servo's damping drags the tip about 1 mm behind
    assert lag.max() < 2e-3 and np.median(lag) < 1.5e-3
    assert res.distance == pytest.approx(0.005, abs=1e-3)
    fz = tr["wrench"][:, 2]
    assert abs(fz[len(fz) // 4:].mean() + 14.0) < 1.0 and fz.max() < -8.0


def test_every_name_in_all_exists():
    import wbc.moves

    assert len(set(wbc.moves.__all__)) == len(wbc.moves.__all__)
    assert [n for n in wbc.moves.__all__ if not hasattr(wbc.moves, n)] == []
