"""Contact physics of the insertion (issue 4 item 7), driven by an arm-only Cartesian controller over the plant's
measured joints (wbc.RMRC with the base locked): aligned pushes insert, offset ones do not, the check pull reads the
retention, and seeded runs stay bounded."""

from __future__ import annotations

import math

import numpy as np
import pytest
from wbc.sim import GroundTruth, Plant, approach_pose, solve_arm
from wbc.sim.exercise import push_and_pull

import wbc


def _run(robot, scene, seed=0, hole="target", offset=(0.0, 0.0), tilt=(0.0, 0.0), stop_force=40.0,
         pull_distance=0.03):
    T0 = approach_pose(scene, hole=hole, standoff=0.01, offset=offset)
    if any(tilt):
        ax, ay = tilt
        Rx = np.array([[1, 0, 0], [0, math.cos(ax), -math.sin(ax)], [0, math.sin(ax), math.cos(ax)]])
        Ry = np.array([[math.cos(ay), 0, math.sin(ay)], [0, 1, 0], [-math.sin(ay), 0, math.cos(ay)]])
        T0[:3, :3] = T0[:3, :3] @ Rx @ Ry
    plant = Plant.from_scene(scene, seed=seed, arm_q=solve_arm(robot, T0))
    ctrl = wbc.RMRC(robot, dt=plant.control_period, lock_base=True, k_null=0.0)
    trace = push_and_pull(plant, robot, ctrl, stop_force=stop_force, pull_distance=pull_distance)
    return plant, trace.arrays()


def _push_rows(tr):
    return tr["phase"] != "pull"


def _pull_held_rows(tr):
    return (tr["phase"] == "pull") & tr["held"]


def test_aligned_push_inserts_through_the_fins_and_bottoms_out(robot, scene):
    plant, tr = _run(robot, scene)
    s = GroundTruth(plant).plug_state()
    assert s.inserted and s.inserted_hole == "target"
    assert s.depth > plant.config.fin_band[1]                         # past the fin band: bottomed out on its head
    assert s.depth == pytest.approx(scene.plug_head_depth, abs=5e-4)
    # the fins need force: while the tip is in the band the push reads at least 80 % of the fin force
    in_band = _push_rows(tr) & (tr["depth"] > 0.012) & (tr["depth"] < 0.020)
    assert in_band.sum() > 20
    assert np.median(tr["f_true"][in_band, 2]) < -0.8 * plant.config.fin_force
    # and no false bottom-out inside the band: the -40 N stop came at the head
    stop = np.argmax(tr["phase"] == "dwell")
    assert tr["depth"][stop] > 0.025
    assert GroundTruth(plant).max_penetration < 1e-3


@pytest.mark.parametrize("offset", [(0.004, 0.0), (0.0, -0.005), (0.0035, 0.0035)])
def test_push_offset_beyond_the_capture_range_does_not_insert(robot, scene, offset):
    """The rounded, tapered nose centres the plug from up to about the hole's radius (3 mm) off the axis (see the next
    test); from 4 mm or more it stops on the panel's surface at the -40 N bound."""
    plant, tr = _run(robot, scene, offset=offset)
    s = GroundTruth(plant).plug_state()
    assert not s.inserted and s.held
    push = _push_rows(tr)
    assert tr["depth"][push].max() < 0.001                             # the tip stays on the surface
    assert tr["f_est"][push, 2].min() <= -40.0                          # it pressed on the panel instead
    assert GroundTruth(plant).max_penetration < 1e-3


def test_tapered_nose_centres_a_2mm_offset(robot, scene):
    plant, _ = _run(robot, scene, offset=(0.0, 0.002))
    assert GroundTruth(plant).plug_state().inserted_hole == "target"


def test_the_plant_knows_which_hole(robot, scene):
    plant, _ = _run(robot, scene, hole="left")
    s = GroundTruth(plant).plug_state()
    assert s.inserted and s.inserted_hole == "left"


def test_pulling_an_inserted_plug_reads_above_20N_before_the_gripper_lets_go(robot, scene):
    plant, tr = _run(robot, scene)
    pulled = _pull_held_rows(tr)
    assert pulled.any()
    assert tr["f_est"][pulled, 2].max() > 20.0
    s = GroundTruth(plant).plug_state()
    assert not s.held and s.inserted and not s.dropped
    why = [w for _, name, w in plant.events if name == "gripper_released"]
    assert why and why[0].startswith("pulled")
    assert s.depth == pytest.approx(scene.plug_head_depth, abs=5e-4)   # the retention held it in place
    # after the gripper let go the estimate returns to about zero
    after = (tr["phase"] == "pull") & ~tr["held"]
    assert np.abs(tr["f_est"][after, 2][-100:]).mean() < 1.0


@pytest.mark.parametrize("case", ["on_surface", "in_fin_band"])
def test_pulling_a_loose_plug_reads_under_5N(robot, scene, case):
    if case == "on_surface":
        plant, tr = _run(robot, scene, offset=(0.0, 0.01))
    else:  # a push stopped at 18 N sticks in the fins' ramp: partly in, not retained
        plant, tr = _run(robot, scene, stop_force=18.0)
        assert tr["depth"][_push_rows(tr)].max() > 0.005
    pulled = _pull_held_rows(tr)
    assert pulled.sum() > 100
    assert tr["f_est"][pulled, 2].max() < 5.0
    s = GroundTruth(plant).plug_state()
    assert s.held and not s.inserted and s.depth < 0.0                  # the plug came back out with the gripper


@pytest.mark.slow
def test_seeded_runs_stay_bounded(robot, scene):
    """Ten seeded pushes from random offsets (0-6 mm) and tilts (up to 2 deg), pushed to -40 N and pulled back:
    contact penetration stays under 1 mm, nothing flies off, and the plug is either in the target or in the gripper.
    (examples/benchmark_plant.py --campaign runs the same over 100 seeds.)"""
    for seed in range(10):
        rng = np.random.default_rng(seed)
        r, a = 0.006 * math.sqrt(rng.random()), rng.uniform(0, 2 * math.pi)
        tilt = rng.uniform(-1, 1, 2) * math.radians(2.0)
        plant, tr = _run(robot, scene, seed=seed, offset=(r * math.cos(a), r * math.sin(a)), tilt=tuple(tilt))
        s = GroundTruth(plant).plug_state()
        assert GroundTruth(plant).max_penetration < 1e-3, seed
        assert GroundTruth(plant).max_plug_speed < 0.5, seed
        assert np.all(np.isfinite(tr["f_true"])), seed
        assert s.inserted_hole in (None, "target"), seed
        assert s.held or s.inserted, seed
        assert np.linalg.norm(GroundTruth(plant).ee_pose()[:3, 3] - GroundTruth(plant).hole_pose()[:3, 3]) < 0.1, seed
