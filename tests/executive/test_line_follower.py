"""The line follower (issue 20) in closed loop with a stand-in base and board, no physics: a base that obeys its
(v, omega) commands exactly, a board riding a line at a steady speed, and noisy, late stereo readings of it at 15 Hz.
Checked against that truth: the base settles beside the board and holds the station, the hole's tracked pose and the
moving frame handed to the arm's moves follow the truth, a lateral offset is closed by steering, the aborts say why."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from wbc.executive import StrategyParams
from wbc.executive.line_follower import LineFollower, LineWatch
from wbc.moves.drive_path import planar_pose

DT = 0.002
LATENCY = 0.08
RATE = 15.0
STATION = (0.2, 0.93)
# the board's axes in the world: x along the line (world x), its normal z facing the base (world -y)
R_BOARD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
# a camera on the base looking at the board (its z along the base's +y)
T_BASE_LEFT = np.eye(4)
T_BASE_LEFT[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])



class World:
    """The truth: base pose (x, y, yaw) integrated from the commands, the board at ``x0 + speed t`` along world x."""

    def __init__(self, board_x0: float, board_y: float, speed: float, seed: int = 0) -> None:
        self.t = 0.0
        self.base = np.zeros(3)
        self.history = [(0.0, self.base.copy())]
        self.board_x0, self.board_y, self.speed = board_x0, board_y, speed
        self.rng = np.random.default_rng(seed)

    def T_world_board(self, t: float) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = R_BOARD
        T[:3, 3] = (self.board_x0 + self.speed * t, self.board_y, 1.0)
        return T

    def base_at(self, t: float) -> np.ndarray:
        return next((b for tb, b in reversed(self.history) if tb <= t + 1e-12), self.history[0][1])

    def hole_in_base(self, t: float) -> np.ndarray:
        return (np.linalg.inv(planar_pose(*self.base_at(t))) @ self.T_world_board(t))[:3, 3]

    def step(self, v: float, omega: float) -> None:
        x, y, yaw = self.base
        self.base = np.array([x + v * math.cos(yaw) * DT, y + v * math.sin(yaw) * DT, yaw + omega * DT])
        self.t += DT
        self.history.append((self.t, self.base.copy()))

    def reading(self):
        """A view of the board taken LATENCY ago, 1 mm and 0.3 deg of noise."""
        stamp = self.t - LATENCY
        T = np.linalg.inv(planar_pose(*self.base_at(stamp))) @ self.T_world_board(stamp)
        T[:3, 3] += self.rng.normal(0.0, 0.001, 3)
        w = self.rng.normal(0.0, math.radians(0.3), 3)
        th = np.linalg.norm(w)
        K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]) / max(th, 1e-12)
        T[:3, :3] = (np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * K @ K) @ T[:3, :3]
        tag = SimpleNamespace(T_left_tag=np.linalg.inv(T_BASE_LEFT) @ T)
        return SimpleNamespace(stamp=stamp, T_base_board=T, reading=SimpleNamespace(tags={"board": tag}))


def _ctx(world: World):
    return SimpleNamespace(now=lambda: world.t, board=SimpleNamespace(T_tag_hole=np.eye(4)),
                           tracker=SimpleNamespace(pipeline=SimpleNamespace(board="board")),
                           robot=SimpleNamespace(base_odometry=lambda: (*world.base, world.t)),
                           params=StrategyParams(), follower=None, event=lambda text: None)


def _run(world: World, f: LineFollower, seconds: float, readings: bool = True, each=None) -> None:
    next_frame = world.t
    for _ in range(int(round(seconds / DT))):
        if readings and world.t >= next_frame - 1e-12:
            f.feed(world.reading())
            next_frame += 1.0 / RATE
        world.step(*f.command())
        if each is not None:
            each()


def test_the_base_settles_beside_a_moving_board_and_holds_the_station():
    # the board 30 mm behind the station at 0.1 m/s, the base standing: the PID starts at the line's speed
    world = World(board_x0=STATION[0] - 0.03, board_y=STATION[1], speed=0.1)
    f = LineFollower(_ctx(world), STATION, 0.1, max_speed=0.45)
    _run(world, f, 8.0)
    true = world.hole_in_base(world.t)
    along, across = f.offset()
    assert abs(true[0] - STATION[0]) < 0.004 and abs(true[1] - STATION[1]) < 0.004
    assert abs(along - (true[0] - STATION[0])) < 0.003 and abs(across - (true[1] - STATION[1])) < 0.003
    assert f.v == pytest.approx(0.1, abs=0.005) and f.failure is None
    # the hole's relative velocity is about zero when following
    p, v = f.hole(world.t)
    assert np.linalg.norm(v[:2]) < 0.01


def test_the_moving_frame_follows_the_hole_relative_to_the_base():
    world = World(board_x0=STATION[0], board_y=STATION[1], speed=0.1)
    f = LineFollower(_ctx(world), STATION, 0.1, max_speed=0.45)
    _run(world, f, 5.0)
    motion = f.frame_motion()
    t0, p0 = world.t, world.hole_in_base(world.t)
    yaw0 = world.base_at(t0)[2]
    R0 = np.array([[math.cos(yaw0), -math.sin(yaw0), 0], [math.sin(yaw0), math.cos(yaw0), 0], [0, 0, 1]])
    errs: list[tuple[float, float]] = []

    def check():
        d, _ = motion(world.t)
        errs.append((world.t, float(np.linalg.norm(R0 @ (world.hole_in_base(world.t) - p0) - d))))

    _run(world, f, 3.0, each=check)                              # a steady line: the readings' noise only
    steady = np.array([e for _, e in errs])
    assert np.median(steady) < 0.002 and steady.max() < 0.004                 # the readings: 1 mm per axis
    # the line speeds up by 0.05 m/s at once: the base lags it, the hole moves relative to the base, and the frame
    # follows once the tracker has seen the change (a few readings: 0.05 m/s over them is the error's size)
    t_step = world.t
    world.board_x0 -= 0.05 * world.t
    world.speed = 0.15
    errs.clear()
    _run(world, f, 4.0, each=check)
    after = np.array([e for t, e in errs if t > t_step + 2.0])
    assert max(e for _, e in errs) < 0.015 and after.max() < 0.004


def test_a_lateral_offset_is_closed_by_steering_while_settling():
    world = World(board_x0=STATION[0], board_y=STATION[1] + 0.04, speed=0.1)
    f = LineFollower(_ctx(world), STATION, 0.1, max_speed=0.45)
    _run(world, f, 15.0)
    assert abs(world.hole_in_base(world.t)[1] - STATION[1]) < 0.01
    assert abs(world.base[2]) < math.radians(3.0)                 # and the heading is back along the line


def test_no_turn_while_steady_and_the_aborts_say_why():
    world = World(board_x0=STATION[0], board_y=STATION[1] + 0.03, speed=0.1)
    ctx = _ctx(world)
    f = LineFollower(ctx, STATION, 0.1, max_speed=0.45, lost_time=1.0)
    _run(world, f, 3.0)
    f.steady = True
    _run(world, f, 1.0)
    assert f.omega == 0.0                                          # the tool on the board: no turn at all
    f.steady, f.armed = False, True
    ctx.follower = f
    watch = LineWatch(ctx)
    watch.tick_once()
    assert watch.status.value == "RUNNING"
    _run(world, f, 1.5, readings=False)                           # no reading for longer than lost_time
    assert f.failure is not None and "lost the board" in f.failure
    watch.tick_once()
    assert watch.status.value == "FAILURE" and watch.feedback_message == f.failure


def test_a_line_faster_than_the_base_is_an_outrun():
    world = World(board_x0=STATION[0], board_y=STATION[1], speed=0.1)
    f = LineFollower(_ctx(world), STATION, 0.1, max_speed=0.2, outrun_time=1.0)
    _run(world, f, 3.0)
    f.armed = True
    world.board_x0 -= 0.2 * world.t
    world.speed = 0.3                                             # beyond the base's 0.2 m/s
    _run(world, f, 4.0)
    assert f.failure is not None and "outran the base" in f.failure
