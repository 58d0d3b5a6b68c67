"""The board tracker on the plant's line (issue 20): the robot's own tag readings (projection mode, the nominal
calibration, the stereo calibration error of every trial, the camera's latency) into wbc.perception.BoardTracker,
against the plant's truth, with the base parked beside a line that stops and restarts."""

from __future__ import annotations

import numpy as np
import pytest
from wbc.sim import GroundTruth, Plant, PlantConfig, arm_posture, build_scene
from wbc.sim.line import LINE_ACCEL, LineMotion
from wbc.sim.scene import SceneConfig

from wbc.moves.drive_path import planar_pose
from wbc.perception.board_tracker import BoardTracker, reading_covariance
from wbc.trials.strategy_trial import robot_side

LATENCY = 0.08
SPEED = 0.1
STOP = (3.0, 2.0)          # the line stops at 3 s for 2 s (the board leaves the parked cameras after about 8 s)



@pytest.fixture(scope="module")
def run():
    scene = build_scene(SceneConfig(line=True))
    line = LineMotion(speed=SPEED, ripple=0.08, ripple_period=3.0, stops=(STOP,))
    plant = Plant.from_scene(scene, seed=0, arm_q=arm_posture("stow"), line=line, base_pose=(-0.8, 0.0, 0.0),
                             config=PlantConfig(camera_latency=LATENCY))
    gt = GroundTruth(plant)
    plant.command_pan_tilt(*gt.board_tag_view())           # the test's set-up: the head on the passing board
    ctx = robot_side(plant, scene, 0, "project", "qp")
    vision = ctx.tracker
    vision.rate = 15.0
    tracker = BoardTracker()
    rows = []
    for _ in range(int(round(10.0 / plant.control_period))):
        plant.step()
        view = vision.poll()
        if view is None or view.T_base_board is None:
            continue
        T_left_tag = view.reading.tags["board"].T_left_tag
        cov = reading_covariance(T_left_tag, view.T_base_board[:3, :3] @ T_left_tag[:3, :3].T)
        tracker.update(view.stamp, view.T_base_board, cov)
        now = plant.time()
        T_base_world = np.linalg.inv(planar_pose(*gt.base_pose()))
        est = tracker.estimate(now)
        rows.append({"t": now, "age": now - view.stamp, "est": est.T[:3, 3].copy(),
                     "raw": view.T_base_board[:3, 3].copy(),
                     "truth": (T_base_world @ gt.site_pose("board_tag"))[:3, 3],
                     "v_est": est.twist[:3].copy(), "v_true": T_base_world[:3, :3] @ gt.board_velocity(),
                     "changing": est.changing})
    return rows, line


def _window(rows, lo, hi):
    return [r for r in rows if lo <= r["t"] < hi]


def test_the_tracker_follows_the_line_and_compensates_the_image_age(run):
    rows, line = run
    # a free-running pair at 15 Hz with an 80 ms latency, read at 15 Hz: each reading is 80-147 ms old
    ages = np.array([r["age"] for r in rows])
    assert len(rows) > 100 and LATENCY - 1e-9 <= ages.min() and ages.max() <= LATENCY + 1.0 / 15.0 + 0.003
    # while the head still turns onto the board (the first half second), each reading is placed by the head angles
    # of its capture, not of its arrival: 80-140 ms of a 1.5 rad/s tilt would put the tag centimetres off vertically
    early = _window(rows, 0.0, 0.6)
    assert early and max(abs(r["raw"][2] - r["truth"][2]) for r in early) < 0.01
    moving = _window(rows, 1.0, STOP[0]) + _window(rows, STOP[0] + 2 * SPEED / LINE_ACCEL + STOP[1] + 1.5, 10.0)
    direction = np.array(moving[0]["v_true"]) / np.linalg.norm(moving[0]["v_true"])
    # the estimate stands ahead of the stale reading by what the board moved since the image was taken
    ahead = np.array([(r["est"] - r["raw"]) @ direction for r in moving])
    moved = np.array([np.linalg.norm(r["v_true"]) * r["age"] for r in moving])
    assert np.median(ahead) == pytest.approx(np.median(moved), rel=0.35), (np.median(ahead), np.median(moved))
    # against the truth now: within the stereo calibration's bias (about 1 cm at 1.9 m) and the readings' noise
    err = np.array([np.linalg.norm(r["est"] - r["truth"]) for r in moving])
    assert np.percentile(err, 95) < 0.025, np.percentile(err, 95)
    speed_err = np.array([np.linalg.norm(r["v_est"] - r["v_true"]) for r in moving])
    assert np.median(speed_err) < 0.012 and np.percentile(speed_err, 95) < 0.03, (np.median(speed_err),
                                                                                  np.percentile(speed_err, 95))


def test_after_a_stop_and_a_restart_the_speed_is_followed_again(run):
    rows, _ = run
    ramp = SPEED / LINE_ACCEL
    standing = _window(rows, STOP[0] + ramp + 1.0, STOP[0] + ramp + STOP[1])
    assert standing and max(np.linalg.norm(r["v_est"]) for r in standing) < 0.035
    restarted = _window(rows, STOP[0] + 2 * ramp + STOP[1] + 1.5, 10.0)
    assert restarted and max(np.linalg.norm(r["v_est"] - r["v_true"]) for r in restarted) < 0.03
    # the stop was seen as a change of speed: the changing model's weight rose
    assert max(r["changing"] for r in _window(rows, STOP[0], STOP[0] + ramp + 1.0)) > 0.5
