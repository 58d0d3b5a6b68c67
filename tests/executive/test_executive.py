"""The executive's pieces without physics: simulated-time decorators, the attempt loop, the blackboard, the moves'
tick-by-tick execution, the drive path's reference, the head's aim, pose averaging; and its import boundary."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import py_trees
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from py_trees.common import Status

import wbc
from wbc.executive import Attempts, InsertionConfig, PhaseOutcome, SearchPlan, SimTimeout, SimWait
from wbc.executive.drive_up import mean_pose
from wbc.geometry.rotations import exp_so3
from wbc.moves import DrivePath, MoveStart


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


class Forever(py_trees.behaviour.Behaviour):
    def update(self) -> Status:
        return Status.RUNNING


def _tick(tree, clock, dt, n):
    for _ in range(n):
        tree.tick_once()
        clock.t += dt


def test_sim_timeout_counts_robot_time_not_wall_time():
    clock = Clock()
    child = Forever("forever")
    dec = SimTimeout(child, 1.0, clock)
    _tick(dec, clock, 0.125, 8)                     # t = 0 .. 0.875: still running
    assert dec.status == Status.RUNNING and child.status == Status.RUNNING
    dec.tick_once()                                 # t = 1.0
    assert clock.t == 1.0 and dec.status == Status.FAILURE and child.status == Status.INVALID
    assert "timed out after 1 s" in dec.feedback_message
    # no robot time passing: never times out, however long the wall clock runs
    clock2 = Clock()
    dec2 = SimTimeout(Forever("f2"), 0.001, clock2)
    _tick(dec2, clock2, 0.0, 200)
    assert dec2.status == Status.RUNNING


def test_sim_wait_and_bad_durations():
    clock = Clock()
    w = SimWait("wait", 0.5, clock)
    _tick(w, clock, 0.125, 4)
    assert w.status == Status.RUNNING
    w.tick_once()
    assert w.status == Status.SUCCESS
    for bad in (0.0, -1.0, math.nan, "1", True):
        with pytest.raises(wbc.ConfigError, match="positive number of seconds"):
            SimWait("w", bad, clock)


class _Ctx:
    """The little of a RobotContext the attempt loop uses."""

    def __init__(self) -> None:
        from wbc.executive.run_log import RunLog

        self.log = RunLog()
        self.attempt = 0
        self.insertion = InsertionConfig()
        self.events: list[str] = []
        self.clock = Clock()

    def now(self) -> float:
        return self.clock.t

    def event(self, text: str) -> None:
        self.events.append(text)


class Scripted(py_trees.behaviour.Behaviour):
    """Fails its first ``failures`` runs (logging a failed check), then succeeds."""

    def __init__(self, ctx, failures: int) -> None:
        super().__init__("scripted attempt")
        self.ctx, self.failures, self.runs = ctx, failures, 0

    def update(self) -> Status:
        self.runs += 1
        ok = self.runs > self.failures
        self.ctx.log.phases.append(PhaseOutcome("check", "completed", ok, "plug held" if ok else "plug came back",
                                                self.ctx.now(), self.ctx.now() + 1, None, [0, 0, 0], 0.0, ""))
        self.ctx.clock.t += 1.0
        return Status.SUCCESS if ok else Status.FAILURE


@pytest.fixture(autouse=True)
def _clean_blackboard():
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


@pytest.mark.parametrize("failures,status,attempts", [(0, Status.SUCCESS, 1), (2, Status.SUCCESS, 3),
                                                      (5, Status.FAILURE, 3)])
def test_attempts_retry_with_a_new_search_plan_and_give_up_after_three(failures, status, attempts):
    ctx = _Ctx()
    child = Scripted(ctx, failures)
    loop = Attempts(child, ctx, max_attempts=3)
    for _ in range(10):
        loop.tick_once()
        if loop.status != Status.RUNNING:
            break
    assert loop.status == status and len(ctx.log.attempts) == attempts == child.runs
    assert [a.index for a in ctx.log.attempts] == list(range(1, attempts + 1))
    assert [a.check_passed for a in ctx.log.attempts] == [False] * (attempts - 1) + [status == Status.SUCCESS]
    if attempts > 1:                                # a failed attempt without a spiral repeats its plan, with why
        assert "next" in ctx.log.attempts[0].spiral
    if status == Status.FAILURE:
        assert "3 attempts failed" in loop.feedback_message and "plug came back" in loop.feedback_message


def test_a_fatal_move_ends_the_attempts_at_once():
    ctx = _Ctx()
    loop = Attempts(Scripted(ctx, 5), ctx, max_attempts=3)
    loop.tick_once()                                # initialises the plan and the fatal flag, runs attempt 1
    py_trees.blackboard.Blackboard.set("/wbc/fatal", "touch: the arm's safety halted it")
    for _ in range(5):
        loop.tick_once()
        if loop.status != Status.RUNNING:
            break
    assert loop.status == Status.FAILURE and "halted" in loop.feedback_message
    assert len(ctx.log.attempts) <= 2


def test_attempts_start_from_a_fresh_plan_when_the_blackboard_was_cleared():
    ctx = _Ctx()
    py_trees.blackboard.Blackboard.set("/wbc/search_plan", SearchPlan(0.01, 1.0, "stale"))
    py_trees.blackboard.Blackboard.clear()
    loop = Attempts(Scripted(ctx, 0), ctx)
    loop.tick_once()
    assert "first attempt" in ctx.events[0]


# ================================================================================ the drive path
def _drive(goal, q0=(0.0, 0.0, 0.0)):
    model = _model()
    q = model.neutral()
    q[model.base_idx] = q0
    q[model.arm_idx] = model.posture("stow")
    prim = DrivePath(goal)
    prim.start(MoveStart(0.0, model.fk(q), q, model))
    return prim, model, q


_MODEL: dict = {}


def _model():
    if "m" not in _MODEL:
        from wbc.sim import mobile_wam

        _MODEL["m"] = mobile_wam()
    return _MODEL["m"]


@settings(max_examples=25, deadline=None)
@given(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-3.0, 3.0), st.floats(0.05, 0.95))
def test_drive_path_twist_is_the_derivative_of_its_pose(gx, gy, gh, frac):
    prim, _, _ = _drive((gx, gy, gh), (0.1, -0.2, 0.3))
    t = frac * prim.duration
    h = 1e-5
    T0, tw = prim.reference(t)
    T1, _ = prim.reference(t + h)
    v_fd = (T1[:3, 3] - T0[:3, 3]) / h
    R_fd = (T1[:3, :3] @ T0[:3, :3].T - np.eye(3)) / h
    w_fd = np.array([R_fd[2, 1], R_fd[0, 2], R_fd[1, 0]])
    assert np.allclose(tw[:3], v_fd, atol=2e-4) and np.allclose(tw[3:], w_fd, atol=2e-4)


def test_drive_path_ends_at_the_goal_and_backs_up_rather_than_turning_round():
    prim, model, q = _drive((1.5, 0.8, -0.4))
    (x, y, h), v, w = prim.base_reference(prim.duration + 1.0)
    assert (x, y, h) == pytest.approx((1.5, 0.8, -0.4), abs=1e-9) and v == w == 0.0
    back, _, _ = _drive((-0.5, 0.0, 0.0))
    kinds = [s[0] for s in back._segments]
    assert kinds == ["drive"] and back._segments[0][2] == pytest.approx(-0.5)      # straight back, no turns
    with pytest.raises(wbc.ConfigError, match="three finite numbers"):
        DrivePath((1.0, math.nan, 0.0))


# ================================================================================ head and averaging
def test_aim_puts_the_point_on_the_optical_axis():
    from wbc.executive import RigGeometry
    from wbc.trials.strategy_trial import head_model

    T_mount = np.eye(4)
    T_mount[:3, :3] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=float)   # OpenCV z along the link's x
    T_mount[:3, 3] = (0.03, 0.06, 0.0)
    geo = RigGeometry(head_model(), T_mount, np.eye(4))
    rng = np.random.default_rng(0)
    for _ in range(20):
        p = np.array([rng.uniform(1.0, 3.0), rng.uniform(-2.0, 2.0), rng.uniform(0.5, 1.3)])
        pan, tilt = geo.aim(p)
        d = np.linalg.inv(geo.T_base_left(pan, tilt)) @ np.append(p, 1.0)
        assert d[2] > 0.0 and math.hypot(d[0], d[1]) / d[2] < 1e-4


def test_mean_pose_recovers_a_pose_from_noisy_copies():
    rng = np.random.default_rng(1)
    R = exp_so3(np.array([0.3, -0.2, 1.0]))
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, (1.0, 2.0, 0.5)
    noisy = []
    for _ in range(200):
        N = np.eye(4)
        N[:3, :3] = R @ exp_so3(rng.normal(0, 0.05, 3))
        N[:3, 3] = T[:3, 3] + rng.normal(0, 0.01, 3)
        noisy.append(N)
    M = mean_pose(noisy)
    assert np.allclose(M[:3, :3].T @ M[:3, :3], np.eye(3), atol=1e-12) and np.linalg.det(M[:3, :3]) > 0
    assert np.linalg.norm(M[:3, 3] - T[:3, 3]) < 0.003
    assert np.linalg.norm(M[:3, :3] - R) < 0.02


# ================================================================================ the boundary
@pytest.mark.subprocess
def test_the_robot_side_imports_neither_mujoco_nor_the_sim(tmp_path):
    """Skills and strategies (the executive, the moves, the perception, the force insertion) load in a fresh
    interpreter without MuJoCo or wbc.sim (started outside the checkout, as CI's installed package)."""
    code = ("import sys, wbc.executive, wbc.moves, wbc.perception, wbc.executive.force_insertion\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] == 'mujoco' or m == 'wbc.sim' "
            "or m.startswith('wbc.sim.'))\n"
            "print(repr(bad), 'py_trees' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120,
                         cwd=tmp_path)
    assert out.stdout.strip() == "[] True", out.stdout + out.stderr


def test_every_executive_export_exists():
    import wbc.executive as ex

    assert ex.__all__ and not [n for n in ex.__all__ if not hasattr(ex, n)]


@settings(max_examples=200, deadline=None)
@given(st.tuples(st.floats(-2, 2), st.floats(-0.8, 0.8)),
       st.lists(st.tuples(st.floats(-2, 2), st.floats(-0.8, 0.8)), min_size=1, max_size=3))
@example((0.0, -3.4e-210), [(0.0, 0.25)])       # in the zone only after rounding: no motion
def test_least_head_motion_moves_only_as_far_as_the_view_needs(current, wanted):
    from wbc.executive import least_head_motion

    zone = (0.35, 0.25)
    pan, tilt = least_head_motion(current, wanted, zone)
    for k, got in ((0, pan), (1, tilt)):
        lo, hi = min(w[k] for w in wanted), max(w[k] for w in wanted)
        if hi - lo <= 2 * zone[k]:
            assert max(abs(w[k] - got) for w in wanted) <= zone[k] + 1e-12        # all within the zone
            if max(abs(w[k] - current[k]) for w in wanted) <= zone[k]:
                assert got == current[k]                                        # no motion when none is needed
        else:
            assert got == pytest.approx(0.5 * (lo + hi))
