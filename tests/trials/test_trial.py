"""Whole trials (wbc.trials.strategy_trial.run_trial) on the real scene with seeds: the strategies end to end, the JSON
record, bad starts, lost tags, and the honesty of the robot side (ground truth only in the verdict)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import wbc
from wbc.executive import StrategyParams
from wbc.trials.strategy_trial import START_LIMITS, run_trial

REQUIRED = ("success", "attempts", "sim_time_s", "attempt_times_s", "seed", "strategy", "start", "hole", "reason")


@pytest.fixture(scope="module")
def vsfi():
    return run_trial("vs-fi", (1.9, -0.6, 25.0), seed=3, vision="project")


@pytest.mark.slow
def test_vs_fi_from_a_start_to_the_side_succeeds_and_reports_every_field(vsfi):
    r = vsfi
    assert all(k in r for k in REQUIRED)
    assert r["success"] and r["hole"] == "target" and r["reason"] is None and r["attempts"] >= 1
    assert r["strategy"] == "vs-fi" and r["seed"] == 3
    assert r["start"] == {"x_m": 1.9, "y_m": -0.6, "heading_deg": 25.0}
    assert len(r["attempt_times_s"]) == r["attempts"] and all(0.0 < t <= 10.0 for t in r["attempt_times_s"])
    json.dumps(r, allow_nan=False)
    names = [p["name"] for p in r["phases"]]
    for phase in ("drive up", "deploy arm", "move in", "VS far waypoint", "VS near waypoint", "touch", "find_hole",
                  "insert", "check", "release", "stow arm", "back away"):
        assert phase in names, (phase, names)
    # the phases ran in the tree's order and the check passed on the last attempt
    assert names.index("drive up") < names.index("deploy arm") < names.index("VS far waypoint") < names.index("check")
    assert r["attempt_results"][-1]["check_passed"] and r["plug_held_by_gripper"] is False   # let go
    # ground truth sits in the record's "truth" (the verdict's side), where the base really parked
    assert abs(r["truth"]["park"]["y_m"]) < 0.05 and abs(r["truth"]["park"]["heading_deg"]) < 3.0


@pytest.mark.slow
def test_a_start_from_which_the_tag_is_never_seen_ends_with_that_reason():
    from wbc.trials.strategy_trial import board_tag_visible

    start = (2.3, 1.9, 60.0)                 # turned away to the left: the stowed arm hides the board from both
    assert not board_tag_visible(start)
    r = run_trial("vs-fi", start, seed=13, vision="project")
    assert not r["success"] and r["attempts"] == 0 and "not seen" in r["reason"]
    assert r["sim_time_s"] < 90.0


@pytest.mark.slow
def test_a_tag_glimpsed_by_one_camera_turns_the_base_and_is_found():
    """Facing away to the right, the right camera sees the board only behind the stowed arm: the first search
    glimpses it with one camera, holds the head there and gives up search_glimpse_patience later; the glimpses'
    one-camera poses put the board near and in front (2 m, a few degrees off its normal), so the base only turns
    towards it, and the search ahead finds it."""
    # the geometry of the nominal world (a moved board changes what each camera sees from this start)
    r = run_trial("vs-fi", (2.0, 0.0, 90.0), seed=13, vision="project", world="nominal")
    ev = [(t, e) for t, e in r["events"]]
    texts = [e for _, e in ev]
    assert texts[0].startswith("visual search: board tag glimpsed by the")
    assert texts[1] == "visual search: board tag seen by one camera only"
    assert ev[1][0] - ev[0][0] == pytest.approx(StrategyParams().search_glimpse_patience, abs=0.05)
    assert texts[2].startswith("approach the glimpse: one-camera poses") and texts[2].endswith("turning towards it")
    assert texts[3] == "approach the glimpse: facing the glimpsed board"
    assert any(e.startswith("search ahead: board tag found") for e in texts[4:6])
    assert r["success"], r["reason"]


@pytest.mark.slow
def test_a_far_glimpse_of_a_board_moving_away_is_driven_to():
    """A line at 0.1 m/s, the robot facing away: one camera glimpses the tag 2.2 m off and 58 deg from its normal,
    and the board, moving away, turns edge-on (traced: 7 s later neither camera could detect it). The glimpses'
    one-camera poses and speed send the base to 2 m in front of where the board will be, where the search ahead finds
    it with both cameras (cut off there: the rest is the line trial's)."""
    r = run_trial("vs-fi", (1.539, 1.109, 35.9), seed=7, vision="project", line_speed=0.1, max_sim_time=30.0)
    texts = [e for _, e in r["events"]]
    assert texts[0].startswith("visual search: board tag glimpsed by the left camera only")
    drive = [e for e in texts if e.startswith("approach the glimpse: one-camera poses")]
    assert len(drive) == 1 and "driving to 2 m in front of where it will be" in drive[0], texts
    k = texts.index("approach the glimpse: facing the glimpsed board")
    assert any(e.startswith("search ahead: board tag found") for e in texts[k + 1:k + 3]), texts


@pytest.mark.parametrize("start,match", [((0.3, 0.0, 0.0), "inside or against the board"),
                                         ((2.0, 5.0, 0.0), "y = 5.0 is out of range"),
                                         ((2.0, 0.0, 120.0), "heading_deg = 120.0 is out of range"),
                                         ((2.0, math.nan, 0.0), "out of range"),
                                         ((2.0, 0.0), "three numbers")])
def test_bad_starts_are_refused(start, match):
    with pytest.raises(wbc.ConfigError, match=match):
        run_trial("vs-fi", start)


@pytest.mark.parametrize("kw,match", [({"strategy": "vsfi"}, "vs, fi, vs-fi"), ({"vision": "x"}, "render, project"),
                                      ({"controller": "placo"}, "qp, rmrc"), ({"seed": -1}, "non-negative")])
def test_bad_choices_name_the_valid_ones(kw, match):
    with pytest.raises(wbc.ConfigError, match=match):
        run_trial(**kw)


def test_start_limits_are_stated():
    assert START_LIMITS["x"][0] > 0.5 and START_LIMITS["heading_deg"] == (-90.0, 90.0)


class _HideWrist:
    """The plant with the wrist tag hidden from both cameras for ``width`` [s] once ``armed`` is set (a hand over
    the tag): the visual servo must hold and then resume, never servo on a reading without it."""

    def __init__(self, plant, width: float) -> None:
        self._p, self.width, self.start = plant, width, None

    def __getattr__(self, name):
        return getattr(self._p, name)

    def camera_tag_corners(self):
        left, right = self._p.camera_tag_corners()
        t = self._p.time()
        if self.start is not None and self.start <= t < self.start + self.width:
            left = {k: v for k, v in left.items() if k != 1}
            right = {k: v for k, v in right.items() if k != 1}
        return left, right


@pytest.mark.slow
def test_the_servo_holds_while_a_tag_is_missing_and_resumes(monkeypatch):
    import wbc.trials.strategy_trial as trial

    made = {}
    real = trial.robot_side

    def robot_side(plant, scene, seed, vision, controller, say=None, **kw):
        robot = _HideWrist(plant, 1.5)
        made["robot"] = robot

        def watch(text):
            if "VS far waypoint: at the waypoint" in text and robot.start is None:
                robot.start = plant.time()
            if say is not None:
                say(text)

        return real(robot, scene, seed, vision, controller, say=watch, **kw)

    monkeypatch.setattr(trial, "robot_side", robot_side)
    r = trial.run_trial("vs-fi", (1.8, 0.2, 0.0), seed=5, vision="project")
    texts = [e for _, e in r["events"]]
    hold = [k for k, e in enumerate(texts) if "VS near waypoint: holding" in e]
    back = [k for k, e in enumerate(texts) if "VS near waypoint: both tags back" in e]
    assert hold and back and hold[0] < back[0], texts
    # the keep-in-view monitor noticed the lost tag, searched, and saw it come back
    lost = [k for k, e in enumerate(texts) if e == "lost the wrist tag"]
    assert lost and "board and wrist tag back in view" in texts[lost[-1]:]
    assert r["success"] and r["attempts"] == 1


@pytest.mark.slow
def test_a_trial_reruns_from_its_seed_and_the_blackboard_starts_clean(vsfi):
    again = run_trial("vs-fi", (1.9, -0.6, 25.0), seed=3, vision="project")
    assert again["sim_time_s"] == pytest.approx(vsfi["sim_time_s"]) and again["attempts"] == vsfi["attempts"]
    assert np.allclose(again["attempt_times_s"], vsfi["attempt_times_s"])
    assert "first attempt" in again["attempt_results"][0]["spiral"]["reason"]


class _InterfaceOnly:
    """The plant seen strictly through wbc.RobotInterface: any other attribute (ground truth, the MuJoCo model, the
    cameras' renderers) raises."""

    _ALLOWED = {n for n in dir(wbc.RobotInterface) if not n.startswith("_")}

    def __init__(self, plant) -> None:
        object.__setattr__(self, "_p", plant)

    def __getattr__(self, name):
        if name not in self._ALLOWED:
            raise AssertionError(f"the robot side read {name!r}, which is not part of the robot interface")
        return getattr(self._p, name)


@pytest.mark.slow
def test_the_robot_side_needs_nothing_but_the_robot_interface(monkeypatch):
    import wbc.trials.strategy_trial as trial

    real = trial.robot_side
    monkeypatch.setattr(trial, "robot_side", lambda plant, *a, **k: real(_InterfaceOnly(plant), *a, **k)
                        if not isinstance(plant, _InterfaceOnly) else real(plant, *a, **k))
    # robot_side itself reads the nominal camera model from the plant (the robot's calibration data): give it that
    monkeypatch.setattr(_InterfaceOnly, "_ALLOWED", _InterfaceOnly._ALLOWED | {"camera_model"})
    r = trial.run_trial("vs-fi", (2.1, 0.4, -20.0), seed=7, vision="project")
    assert r["success"], r["reason"]


class _Glitch:
    """The plant with one stuck force reading (-45 N along the tool's z for 0.3 s) armed by the test: as in the
    source's runs where a force reading ended a move early with the plug not in. It outlasts the insert's
    confirmation (the dwell and the probe's push on both read it), so the robot takes the stop as real and only the
    check can catch it (a 10 ms spike is found spurious within the insert: tests/executive/test_guarded_move.py)."""

    def __init__(self, plant) -> None:
        self._p, self.start = plant, None

    def __getattr__(self, name):
        return getattr(self._p, name)

    def ee_wrench(self, frame: str = "ee"):
        w = self._p.ee_wrench(frame)
        t = self._p.time()
        if self.start is not None and self.start <= t < self.start + 0.3:
            w = w + np.array([0.0, 0.0, -45.0, 0.0, 0.0, 0.0])
        return w


@pytest.mark.slow
def test_an_early_bottom_out_fails_the_check_and_the_retry_shifts_the_waypoint(monkeypatch):
    import wbc.trials.strategy_trial as trial

    real = trial.robot_side

    def robot_side(plant, scene, seed, vision, controller, say=None, **kw):
        robot = _Glitch(plant)

        def watch(text):
            if "find_hole: hole found" in text and robot.start is None:
                robot.start = plant.time() + 0.05          # the push has just begun: the fins are not yet passed
            if say is not None:
                say(text)

        return real(robot, scene, seed, vision, controller, say=watch, **kw)

    monkeypatch.setattr(trial, "robot_side", robot_side)
    # the nominal world: the glitch wraps the plant's own force estimate (a varied world senses through the robot's
    # model instead)
    r = trial.run_trial("vs-fi", (1.8, 0.2, 0.0), seed=5, vision="project", world="nominal")
    first, second = r["attempt_results"][:2]
    phases = [(p["name"], p["label"]) for p in first["phases"]]
    skills = list(dict.fromkeys(n for n, _ in phases))
    assert skills[-3:] == ["find_hole", "insert", "check"], phases
    assert ("find_hole", "hole found") in phases
    inserts = [p for p in first["phases"] if p["name"] == "insert"]
    assert inserts[-1]["label"].startswith("plug inserted (confirmed"), phases
    assert [lab for n, lab in phases if n == "check"][-1] == "plug came back", phases
    assert sum(p["distance"] for p in inserts) < 0.01          # "bottomed out" long before the 26 mm of depth
    assert not first["check_passed"] and first["outcome"] == "plug came back"
    # the next search resumes one pitch inside the find that did not hold (here the find was within a pitch of the
    # start: from the centre), its spiral turned half a turn so that it crosses that neighbourhood on new chords
    r_end = first["spiral"]["radius_end"]
    assert "did not hold" in second["spiral"]["reason"] and second["spiral"]["phase"] == pytest.approx(math.pi)
    assert second["spiral"]["start_radius"] == pytest.approx(max(0.0, r_end - 0.003), abs=1e-9)
    assert r["success"] and r["attempts"] == 2 and r["hole"] == "target"


def test_the_executive_can_be_stepped_by_a_caller_loop():
    """begin / step / finish: what an interactive viewer's loop calls; the same run as run() gives."""
    from wbc.sim import Plant

    import wbc.trials.strategy_trial as trial
    from wbc.executive import Executive, SimWait
    from wbc.trials.insertion_trial import default_scene

    scene = default_scene()
    plant = Plant.from_scene(scene, seed=0, base_pose=trial.start_base_pose(scene, (2.0, 0.0, 0.0)))
    try:
        ctx = trial.robot_side(plant, scene, 0, "project", "qp")
        ex = Executive(ctx, SimWait("wait", 0.1, ctx.now))
        ex.begin()
        steps = 0
        while ex.step():
            steps += 1
        t_end = plant.time()
        assert not ex.step() and plant.time() == t_end          # an ended run does not step the robot
        res = ex.finish()
        assert res.success and steps == 50 and res.sim_time_s == pytest.approx(0.1)
        again = Executive(ctx, SimWait("wait", 0.1, ctx.now)).run()
        assert again.success and again.sim_time_s == pytest.approx(res.sim_time_s)
    finally:
        plant.close()
