"""The board-pose averaging that settles for fewer readings when a far, oblique tag gives hardly any stereo pose
(:class:`wbc.executive.drive_up.AverageBoardPose`), with a stand-in robot context (no physics)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

import wbc
from wbc.executive import SimTimeout, StrategyParams
from wbc.executive.drive_up import AverageBoardPose, mean_pose


class FakeTracker:
    def __init__(self) -> None:
        self.rate = 5.0
        self.latest = None

    def show(self, stamp: float, T_base_board) -> None:
        self.latest = SimpleNamespace(stamp=stamp, T_base_board=T_base_board)


class FakeCtx:
    def __init__(self, params: StrategyParams) -> None:
        self.params, self.tracker, self.t, self.phase, self.events = params, FakeTracker(), 0.0, None, []

    def now(self) -> float:
        return self.t

    def T_odom_base(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, 3] = (0.5, -0.2, 0.0)
        return T

    def event(self, text: str) -> None:
        self.events.append(text)


def _pose(x: float, y: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, 0.9)
    return T


@pytest.fixture(autouse=True)
def _clean_blackboard():
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


def _run(ctx, skill, frames: dict[int, np.ndarray], ticks: int, dt: float = 0.1):
    """Tick ``skill`` ``ticks`` times at ``dt`` [s], showing the reading ``frames[k]`` (base frame) at tick k."""
    for k in range(ticks):
        if k in frames:
            ctx.tracker.show(ctx.t, frames[k])
        skill.tick_once()
        if skill.status != Status.RUNNING:
            return skill.status
        ctx.t += dt
    return skill.status


def _board_estimate():
    bb = py_trees.blackboard.Client(name="test reader")
    bb.register_key("/wbc/T_odom_board", access=py_trees.common.Access.WRITE)
    return bb


def test_enough_readings_give_their_mean_before_settling():
    ctx = FakeCtx(StrategyParams())
    skill = AverageBoardPose("average board readings", ctx)
    frames = {k: _pose(2.0 + 0.01 * (k % 2), 0.3) for k in range(5)}     # a spread, not a motion
    assert _run(ctx, skill, frames, 30) == Status.SUCCESS
    # the readings stopped coming: the watch for a line ends on time, with the mean of the five
    assert ctx.t == pytest.approx(StrategyParams().line_watch, abs=0.11) and "over 5 readings" in ctx.events[-1]
    want = mean_pose([ctx.T_odom_base() @ T for T in frames.values()])
    assert np.allclose(_board_estimate().get("/wbc/T_odom_board"), want)


def test_few_readings_are_settled_for_after_averaging_settle():
    p = StrategyParams()
    ctx = FakeCtx(p)
    skill = AverageBoardPose("average board readings", ctx)
    frames = {3: _pose(2.0, 0.3), 40: _pose(2.04, 0.3)}          # two stereo readings in the whole wait
    status = _run(ctx, skill, frames, 200)
    assert status == Status.SUCCESS
    assert ctx.t == pytest.approx(p.averaging_settle, abs=0.11)   # not before the settle time
    assert "only 2 of 5 readings" in ctx.events[-1]
    est = _board_estimate().get("/wbc/T_odom_board")
    assert est[0, 3] == pytest.approx(0.5 + 2.02) and est[1, 3] == pytest.approx(0.1)


def test_no_reading_falls_back_on_the_estimate_already_there():
    bb = _board_estimate()
    T_prior = _pose(3.0, 1.0)
    bb.set("/wbc/T_odom_board", T_prior, overwrite=True)
    ctx = FakeCtx(StrategyParams())
    skill = AverageBoardPose("average board readings", ctx)
    assert _run(ctx, skill, {}, 200) == Status.SUCCESS
    assert "last estimate" in ctx.events[-1]
    assert np.array_equal(bb.get("/wbc/T_odom_board"), T_prior)


def test_nothing_at_all_still_times_out():
    p = StrategyParams()
    ctx = FakeCtx(p)
    timed = SimTimeout(AverageBoardPose("average board readings", ctx), p.averaging_timeout, ctx.now)
    assert _run(ctx, timed, {}, 200) == Status.FAILURE
    assert "timed out after 10 s" in timed.feedback_message and not ctx.events


def test_settle_must_come_before_the_timeout():
    with pytest.raises(wbc.ConfigError, match="averaging_settle"):
        StrategyParams(averaging_settle=10.0).validate()
    with pytest.raises(wbc.ConfigError, match="averaging_settle"):
        StrategyParams(averaging_settle=-1.0).validate()


def _line_velocity():
    bb = py_trees.blackboard.Client(name="test line reader")
    bb.register_key("/wbc/line_velocity", access=py_trees.common.Access.READ)
    return bb.get("/wbc/line_velocity")


def test_a_board_moving_along_its_x_is_watched_and_written_as_moving():
    """Readings drifting along the board's own x axis at 0.1 m/s: the averaging watches ``line_watch`` [s] more and
    writes the fitted velocity (odometry frame) and the pose extrapolated to the end."""
    p = StrategyParams()
    ctx = FakeCtx(p)
    skill = AverageBoardPose("average board readings", ctx)
    frames = {k: _pose(2.0 + 0.1 * 0.1 * k, 0.3) for k in range(40)}        # 0.1 m/s along x, a reading a tick
    assert _run(ctx, skill, frames, 40) == Status.SUCCESS
    v = _line_velocity()
    assert v is not None and np.allclose(v, [0.1, 0.0, 0.0], atol=1e-9)
    assert any("seems to move" in e for e in ctx.events) and "moves at 100 mm/s" in ctx.events[-1]
    assert ctx.t >= p.line_watch - 1e-9                                    # it watched the line for line_watch
    T = _board_estimate().get("/wbc/T_odom_board")
    last = max(k for k in frames if k * 0.1 <= ctx.t + 1e-9)
    assert np.allclose(T[:3, 3], (ctx.T_odom_base() @ frames[last])[:3, 3], atol=1e-9)


def test_a_standing_board_writes_no_line_velocity():
    p = StrategyParams()
    ctx = FakeCtx(p)
    skill = AverageBoardPose("average board readings", ctx)
    frames = {k: _pose(2.0, 0.3 + 0.001 * k) for k in range(40)}           # drifting across x: not the line's axis
    assert _run(ctx, skill, frames, 40) == Status.SUCCESS
    assert _line_velocity() is None and not any("move" in e for e in ctx.events)
    assert ctx.t >= p.line_watch - 1e-9                 # a standing board is watched too: a few readings cannot tell
    assert "over 16 readings" in ctx.events[-1]


def test_the_near_averaging_does_not_look_for_a_line():
    """In front of a board already found standing, the near averaging takes its readings' mean, moving or not."""
    ctx = FakeCtx(StrategyParams())
    skill = AverageBoardPose("average near readings", ctx, detect_line=False)
    frames = {k: _pose(2.0 + 0.01 * k, 0.3) for k in range(5)}              # 0.1 m/s along the board's x
    assert _run(ctx, skill, frames, 10) == Status.SUCCESS
    assert "over 5 readings" in ctx.events[-1] and not any("move" in e for e in ctx.events)
    bb = py_trees.blackboard.Client(name="test line reader 2")
    bb.register_key("/wbc/line_velocity", access=py_trees.common.Access.READ)
    assert not bb.exists("/wbc/line_velocity")
