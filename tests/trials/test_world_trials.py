"""The drawn world as the robot meets it: the board estimate moves with the board, each calibration error shifts what
the robot measures while its own values stay nominal, the deploy posture solved for the observed board, and whole
trials on varied worlds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from wbc.sim import GroundTruth, Plant, arm_posture, build_scene, nominal_mounts
from wbc.sim.world import World

from wbc.executive import RobotContext, StrategyParams
from wbc.executive.drive_up import deploy_posture, park_goal
from wbc.executive.geometry import TaskBoard
from wbc.trials.insertion_trial import default_model
from wbc.trials.strategy_trial import robot_side, run_trial, start_base_pose

START = (1.3, 0.0, 0.0)


def _board_estimate(world: World, seed: int = 0, frames: int = 8):
    """The robot's mean board-tag estimate T_base_board over ``frames`` readings from START (head aimed by the
    ground truth), the true T_base_tag, and the true T_base_left."""
    scene = build_scene(world=world)
    plant = Plant.from_scene(scene, seed=seed, base_pose=start_base_pose(scene, START), arm_q=arm_posture("stow"))
    try:
        truth = GroundTruth(plant)
        view = truth.board_tag_view()
        assert view is not None
        plant.command_pan_tilt(*view)
        plant.run(1.0)
        ctx = robot_side(plant, scene, seed, "project", "qp")
        poses = []
        while len(poses) < frames:
            plant.step()
            v = ctx.tracker.poll()
            if v is not None and v.T_base_board is not None:
                poses.append(v.T_base_board)
        base = truth.site_pose("base_center")
        T_inv = np.linalg.inv(base)
        return (np.mean([T[:3, 3] for T in poses], axis=0), T_inv @ truth.site_pose("board_tag"),
                T_inv @ truth.camera_pose("left"), ctx)
    finally:
        plant.close()


def test_the_board_estimate_moves_with_the_drawn_board_offset():
    p0, tag0, _, _ = _board_estimate(World())
    w = World().with_board(0.12, 0.03, 6.0)
    p1, tag1, _, _ = _board_estimate(w)
    true_shift = tag1[:3, 3] - tag0[:3, 3]
    assert np.linalg.norm(true_shift) > 0.1
    np.testing.assert_allclose(p1 - p0, true_shift, atol=0.005)


def test_a_camera_mount_error_shifts_the_estimate_by_what_the_nominal_mount_implies():
    w = World(camera_mount=(0.003, -0.003, 0.002, 0.4, -0.4, 0.3))
    p0, tag0, left0, ctx0 = _board_estimate(World())
    p1, tag1, left1, ctx1 = _board_estimate(w)
    np.testing.assert_allclose(tag1, tag0, atol=1e-9)                 # the board did not move
    # the robot reads the tag through the true camera but places that camera at its nominal mount
    T_left_tag = np.linalg.inv(left1) @ tag1
    predicted = (left0 @ T_left_tag)[:3, 3] - tag0[:3, 3]
    assert np.linalg.norm(predicted) > 0.005
    # (to within the stereo noise of the mean of a few readings: a few mm along the depth)
    np.testing.assert_allclose(p1 - p0, predicted, atol=0.003)
    np.testing.assert_array_equal(ctx1.geometry.T_tilt_left, ctx0.geometry.T_tilt_left)   # robot side: nominal


def test_pan_tilt_offsets_shift_the_estimate_about_the_head():
    w = World(pan_tilt_offsets=(0.3, 0.0))
    p0, tag0, _, _ = _board_estimate(World())
    p1, _, _, _ = _board_estimate(w)
    # a pan read 0.3 deg more than it is turns the estimate about the pan axis (vertical) by about 0.3 deg
    r = np.linalg.norm(tag0[:2, 3])
    assert np.linalg.norm(p1 - p0) == pytest.approx(r * math.radians(0.3), rel=0.35)


def test_the_board_tag_place_and_wrist_tag_mount_are_not_told_to_the_robot():
    w = World(board_tag_place=(0.0005, -0.0005, 0.3), wrist_tag_mount=(0.001, 0.0, -0.001, 0.5, 0.0, -0.5))
    scene = build_scene(world=w)
    m = nominal_mounts(scene)
    np.testing.assert_array_equal(m["T_tag_hole"], nominal_mounts(build_scene())["T_tag_hole"])
    plant = Plant.from_scene(scene, seed=0)
    try:
        truth = GroundTruth(plant)
        T_tag_hole = np.linalg.inv(truth.site_pose("board_tag")) @ truth.site_pose("hole_target")
        T_ee_wrist = np.linalg.inv(truth.ee_pose()) @ truth.site_pose("wrist_tag")
        assert np.linalg.norm(T_tag_hole[:3, 3] - m["T_tag_hole"][:3, 3]) > 2e-4
        assert np.linalg.norm(T_ee_wrist[:3, 3] - m["T_ee_wrist"][:3, 3]) > 1e-3
        for T, key, deg in ((T_tag_hole, "T_tag_hole", 0.3), (T_ee_wrist, "T_ee_wrist", 0.5)):
            cos = (np.trace(T[:3, :3].T @ m[key][:3, :3]) - 1.0) / 2.0
            assert math.degrees(math.acos(min(1.0, cos))) > 0.9 * deg
    finally:
        plant.close()


class _Odometry:
    control_period = 0.002

    def __init__(self, base) -> None:
        self.base = base

    def base_odometry(self):
        return (*self.base, 0.0)


class _Ctx:
    """The few things deploy_posture reads of a RobotContext."""

    def __init__(self, board: TaskBoard) -> None:
        self.model, self.board, self.params = default_model(), board, StrategyParams()
        self.robot = _Odometry((0.0, 0.0, 0.0))
        self.follower, self.tool_roll = None, 0.0

    tool_waypoint = RobotContext.tool_waypoint


@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.0, 0.0), (-0.3, -0.05, -10.0, -3.0), (0.3, 0.05, 10.0, 3.0),
                                    (0.3, -0.05, -10.0, 3.0), (-0.3, 0.05, 10.0, -3.0)])
def test_the_deploy_posture_puts_the_tool_in_front_of_the_observed_hole(offset):
    scene = build_scene(world=World(board_offset=offset))
    board = TaskBoard(nominal_mounts(scene)["T_tag_hole"], scene.config.hole_spacing)
    ctx = _Ctx(board)
    T_odom_tag = scene.hole_pose("target") @ np.linalg.inv(board.T_tag_hole)
    ctx.robot.base = tuple(park_goal(ctx, T_odom_tag))
    q, why = deploy_posture(ctx, T_odom_tag)
    assert why is None
    m = ctx.model
    lo, hi = m.q_min[m.arm_idx], m.q_max[m.arm_idx]
    assert np.all(q >= lo) and np.all(q <= hi)
    full = m.neutral()
    full[m.base_idx] = ctx.robot.base
    full[m.arm_idx] = q
    T = m.kinematics(full).T
    T_goal = T_odom_tag @ board.tool_waypoint(ctx.params.deploy_standoff)
    assert np.linalg.norm(T[:3, 3] - T_goal[:3, 3]) < 1e-3
    cos = (np.trace(T[:3, :3].T @ T_goal[:3, :3]) - 1.0) / 2.0
    assert math.degrees(math.acos(min(1.0, cos))) < 0.5
    assert q[3] > 1.0                                       # the elbow stays up (the keyframe's 1.91 rad)


def test_the_deploy_posture_falls_back_to_the_keyframe_out_of_reach():
    scene = build_scene()
    board = TaskBoard(nominal_mounts(scene)["T_tag_hole"], scene.config.hole_spacing)
    ctx = _Ctx(board)
    T_odom_tag = scene.hole_pose("target") @ np.linalg.inv(board.T_tag_hole)
    ctx.robot.base = (-2.0, 0.0, 0.0)                       # 3 m from the board
    q, why = deploy_posture(ctx, T_odom_tag)
    np.testing.assert_array_equal(q, ctx.model.posture("deploy"))
    assert "keyframe" in why


@pytest.mark.slow
def test_the_nominal_world_with_the_keyframe_deploy_reproduces_todays_trial():
    # this trial before the world and the deploy IK existed (seed 0, the CLI's default start): every event up to the
    # force moves as then (the touch, the insert and the check changed on purpose: their confirmations and the
    # check's slow start), the far averaging's and later ones by the watch for a line later (issue 20: the averaging
    # now always watches 1.5 s, where five readings took 0.3 s); the head's glimpses and lost-tag recoveries between
    # them are not compared
    before = [(0.96, "visual search: board tag found"), (2.78, "face the board"), (3.10, "board tag averaged"),
              (10.25, "drive up"), (10.46, "board tag averaged"), (10.46, "refine the park"),
              (14.40, "deploy arm: done"), (15.20, "move in: moved in"), (15.56, "VS far waypoint"),
              (15.56, "attempt 1 of 3"), (16.24, "VS near waypoint")]
    params = StrategyParams(deploy_arm=tuple(default_model().posture("deploy")))
    rec = run_trial("vs-fi", (2.0, 0.5, 20.0), seed=0, world="nominal", params=params)
    assert rec["success"] and rec["attempts"] == 1
    skip = ("visual search: board tag glimpsed", "lost the", "board tag back", "search for the board tag",
            "approach the far board")
    got = [(t, e) for t, e in rec["events"] if not e.startswith(skip)][:len(before)]
    assert all(e.startswith(eb) for (_, e), (_, eb) in zip(got, before, strict=True)), got
    assert [round(t, 2) for t, _ in got[:2]] == [0.96, 2.78], got
    later = [t - tb for (t, _), (tb, _) in zip(got[2:], before[2:], strict=True)]
    assert all(1.0 <= d <= 1.5 for d in later), (later, got)
    assert rec["world"] == World().to_dict()


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 4])
def test_vs_fi_succeeds_on_varied_worlds(seed):
    rec = run_trial("vs-fi", (2.0, 0.5, 20.0), seed=seed)
    assert rec["success"], rec["reason"]
    assert rec["world"]["groups"] == ["board_pose", "calibration", "force_model", "grasp"]


@pytest.mark.slow
@pytest.mark.parametrize("board", [(-0.3, -0.05, -10.0), (0.3, 0.05, 10.0)])
def test_vs_fi_succeeds_at_the_corners_of_the_board_ranges(board):
    rec = run_trial("vs-fi", (2.0, 0.5, 20.0), seed=0, world=World.draw(0).with_board(*board))
    assert rec["success"], rec["reason"]
