"""Force insertion (SPEC 8 FI, issue 4 items 6-7) over the plant, through wbc.ForceInsertion
(wbc.executive.force_insertion): a seeded insertion succeeds end to end with each controller, the spiral finds the hole
from offsets up to 20 mm, failures are reported and retried from a shifted search, a spurious force reading is caught
by the check and the next attempt succeeds, a plug in a neighbouring hole is a failure; the trial's set-up pieces and
the example."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import wbc
from wbc.executive import ForceInsertion, InsertionConfig
from wbc.executive.records import PHASES
from wbc.geometry.tool_pose import tool_pose_at
from wbc.trials.insertion_trial import (  # noqa: E402
    default_model,
    default_scene,
    rough_alignment,
    run_insertion,
    sample_offset,
)


def _labels(attempt) -> list[tuple[str, str]]:
    """Each phase's verdict, without a guarded move's provisional stop, its confirmation's reading (and the insert's
    probe) and the hole search's contact step (tests/executive/test_guarded_move.py checks those)."""
    return [(p.name, p.label.split(" (confirmed")[0]) for p in attempt.phases
            if not p.label.endswith("holding still to confirm")
            and "ms: pushing on" not in p.label and not p.label.startswith(("contact made", "not confirmed"))]


SUCCESS_PHASES = [("approach", "at the stand-off"), ("touch", "board found"), ("find_hole", "hole found"),
                  ("insert", "plug inserted"), ("check", "plug held"), ("release", "gripper let go")]


@pytest.fixture(scope="module")
def seeded():
    return run_insertion(0)


def test_seeded_insertion_succeeds_end_to_end_with_the_qp_controller(seeded):
    res = seeded
    assert res.success and res.check_passed and res.verified and res.hole == "target"
    assert res.controller == "qp" and res.seed == 0 and res.attempts == 1
    assert 10.0 < res.offset_mm <= 20.0                      # seed 0 draws a 16 mm error
    (att,) = res.attempt_results
    assert _labels(att) == SUCCESS_PHASES and att.outcome == "plug held" and att.check_passed
    # each phase reports its times and the reading that ended it, against SPEC 8's thresholds
    cfg = InsertionConfig()
    touch, find, insert, check = (att.phase(n) for n in ("touch", "find_hole", "insert", "check"))
    assert touch.value <= cfg.touch_force and insert.value <= cfg.bottom_force
    assert find.value > cfg.hole_force and check.value > cfg.check_force
    for a, b in zip(att.phases, att.phases[1:], strict=False):
        assert a.t_end == pytest.approx(b.t_start) and a.duration > 0.0
    assert set(att.events) == {"board_found", "hole_found", "plug_inserted", "check"}
    assert [name for _, name, _ in res.events] == ["board_found", "hole_found", "plug_inserted", "check"]
    assert res.sim_time_s == pytest.approx(att.duration) and res.sim_time_s < 15.0
    assert res.released and res.release_time_s == pytest.approx(1.0, abs=0.05)
    assert res.deploy_time_s > 1.0
    # the ground truth: retained in the target, let go by the gripper, nothing penetrated or flew off
    assert res.extra["plug_held_at_end"] is False and res.extra["plug_dropped"] is False
    assert res.max_penetration_m < 1e-3 and res.max_plug_speed_m_s < 0.5


def test_force_trace_covers_the_insertion_with_the_truth_alongside(seeded):
    tr = seeded.trace
    n = len(tr)
    assert n > 1000 and tr.force.shape == (n, 3) and tr.true_force.shape == (n, 3)
    assert np.all(np.diff(tr.t) > 0) and np.all(np.diff(tr.phase) >= 0) and set(tr.attempt) == {1}
    assert sorted(set(tr.phase)) == list(range(len(PHASES) + 1))          # every phase and the release
    # the estimate follows the wrist sensor (in contact, within a few newtons)
    contact = np.abs(tr.true_force[:, 2]) > 5.0
    assert contact.sum() > 500 and np.median(np.abs(tr.force[contact, 2] - tr.true_force[contact, 2])) < 1.5
    # the contact hold during the spiral keeps about -14 N
    spiral = tr.phase == PHASES.index("find_hole")
    fz = tr.force[spiral, 2]
    assert abs(np.median(fz) + 14.0) < 1.5
    d = seeded.to_dict(trace=True)
    back = json.loads(json.dumps(d, allow_nan=False))
    assert back["success"] is True and len(back["trace"]["t"]) == n and back["attempts"] == 1


@pytest.mark.slow
@pytest.mark.parametrize("offset", [(0.0, 0.02), (-0.0173, -0.0087), (0.015, 0.0)],
                         ids=["20mm_up", "19mm_diag", "15mm_along_row"])
def test_the_spiral_finds_the_hole_from_large_offsets(offset):
    res = run_insertion(1, offset=offset, record=False)
    assert res.success and res.attempts == 1, [a.outcome for a in res.attempt_results]
    att = res.attempt_results[0]
    r = math.hypot(*offset)
    # the spiral ran out to about the offset (the nose catches within a pitch or so of the hole)
    assert abs(att.spiral["radius_end"] - r) < 0.004
    assert att.phase("find_hole").duration < 10.0 and res.sim_time_s < 15.0


def test_rmrc_controller_inserts_too():
    res = run_insertion(3, controller="rmrc", record=False)
    assert res.controller == "rmrc" and res.success and res.hole == "target"


def test_a_search_that_cannot_reach_fails_three_times_each_from_a_new_spiral():
    """A spiral radius limit of 6 mm against a 15 mm alignment error: three attempts, each a full sweep that finds
    nothing, each turned against the last (so their paths interleave); no plug in the board."""
    res = run_insertion(0, offset=(0.015, 0.0), config=InsertionConfig(spiral_radius=0.006), record=False)
    assert not res.success and not res.check_passed and res.hole is None and res.attempts == 3
    for a in res.attempt_results:
        assert a.outcome == "hole not found" and not a.check_passed
        assert _labels(a) == [("approach", "at the stand-off"), ("touch", "board found"),
                              ("find_hole", "the spiral ended without a find: back over its start, off the board"),
                              ("find_hole", "hole not found")]
        back = [p for p in a.phases if p.name == "find_hole"][-1]      # the move back, the skill's verdict
        assert back.ok is False and back.label == "hole not found" and back.status == "completed"
        # it went the spiral's way back and the stand-off up: nothing pushes on the tool at its end
        assert back.distance >= InsertionConfig().standoff - 1e-3 and abs(back.force[2]) < 2.0
        assert a.spiral["radius_reached"] > 0.005
    phases = [a.spiral["phase"] for a in res.attempt_results]
    assert phases[0] == 0.0 and phases[1] == pytest.approx(math.pi) and phases[2] == pytest.approx(1.5 * math.pi)
    assert "sweep again" in res.attempt_results[1].spiral["reason"]
    assert res.extra["plug_held_at_end"] and res.released is None


@pytest.mark.slow
def test_an_alignment_off_by_more_than_the_search_fails_and_reports_it():
    """40 mm off, across the row (the neighbours are 64 mm away): the 25 mm spiral cannot reach any hole."""
    res = run_insertion(0, offset=(0.0, 0.04), record=False)
    assert not res.success and res.attempts == 3 and res.hole is None
    assert all(a.outcome == "hole not found" for a in res.attempt_results)


class _Glitch:
    """The plant with one spurious force reading: for ``width`` [s] from ``start`` [s] the estimated wrench reads
    an extra ``extra`` (as in the source's runs where a force reading ended a move early). Everything else is the
    plant's (the moves use the robot interface only)."""

    def __init__(self, plant, start: float, width: float, extra) -> None:
        self._p = plant
        self._window = (start, start + width)
        self._extra = np.asarray(extra, dtype=float)

    def __getattr__(self, name):
        return getattr(self._p, name)

    def ee_wrench(self, frame: str = "ee"):
        w = self._p.ee_wrench(frame)
        if self._window[0] <= self._p.time() < self._window[1]:
            w = w + self._extra
        return w


def _deployed_plant(seed=0):
    from wbc.sim import Plant

    from wbc.moves import JointPose, make_controller, run_move

    model = default_model()
    plant = Plant.from_scene(default_scene(), seed=seed, arm_q=wbc.sim.arm_posture("stow"))
    ctrl = make_controller(model, "qp")
    deploy = JointPose(model.posture("deploy"), max_speed=1.0)
    assert run_move(plant, ctrl, model, deploy, timeout=10.0, record=False).completed
    return plant, model, ctrl


def test_a_spurious_force_reading_is_caught_by_the_check_and_the_next_attempt_succeeds():
    plant, model, ctrl = _deployed_plant()
    T = rough_alignment(plant, model, (0.012, 0.0))
    t_spiral = plant.time() + 0.72 + 0.5 + 1.0            # about a second into the first spiral
    robot = _Glitch(plant, t_spiral, 0.01, [25.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    res = ForceInsertion(model, ctrl).run(robot, T, record=False)
    first, second = res.attempt_results[:2]
    assert _labels(first)[2:] == [("find_hole", "hole found"), ("insert", "plug inserted"),
                                  ("check", "felt nothing yet: pulling on"), ("check", "plug came back")]
    assert first.phase("insert").distance < 0.005          # a "bottom-out" on the surface: the plug was not in
    assert first.spiral["radius_end"] < 0.009
    assert "did not hold" in second.spiral["reason"] and second.spiral["phase"] == pytest.approx(math.pi)
    assert second.spiral["start_radius"] == pytest.approx(first.spiral["radius_end"] - 0.003, abs=1e-6)
    assert res.attempts == 2 and res.check_passed and second.outcome == "plug held"
    from wbc.sim import GroundTruth

    assert GroundTruth(plant).plug_state().inserted_hole == "target"


def test_a_plug_in_the_neighbouring_hole_is_a_failure():
    """Aligned on the left hole: the robot inserts and its check passes, but the plug is not in the target."""
    res = run_insertion(0, offset=(0.0, 0.0), hole="left", record=False)
    assert res.check_passed and res.hole == "left" and not res.success and res.attempts == 1
    from wbc.trials.insertion_trial import failure_reason, summarize

    rec = res.to_dict()
    assert failure_reason(rec) == "wrong hole: left"
    s = summarize([rec])
    assert s["wrong_hole"] == 1 and s["successes"] == 0


def test_the_robot_alone_cannot_verify_the_hole():
    plant, model, ctrl = _deployed_plant(seed=4)
    res = ForceInsertion(model, ctrl).run(plant, rough_alignment(plant, model, (0.004, -0.002)), record=False)
    assert res.check_passed and res.success
    # the strategy's result holds what the robot knows: no ground truth, no simulator-only field
    assert type(res) is wbc.InsertionResult
    for sim_only in ("hole", "verified", "max_penetration_m", "seed", "offset", "wall_time_s"):
        assert not hasattr(res, sim_only) and sim_only not in res.to_dict()


# ================================================================================ pieces
def test_tool_pose_points_the_plug_into_the_hole():
    scene = default_scene()
    T_h = scene.hole_pose("target")
    T = tool_pose_at(T_h, 0.01, (0.002, -0.001))
    np.testing.assert_allclose(T[:3, 2], -T_h[:3, 2])
    np.testing.assert_allclose(T[:3, 3], T_h[:3, 3] + T_h[:3, :3] @ [0.002, -0.001, 0.01])
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
    from wbc.sim import approach_pose

    np.testing.assert_allclose(approach_pose(scene, standoff=0.01, offset=(0.002, -0.001)), T, atol=1e-12)


def test_offsets_are_uniform_in_the_disc():
    rng = np.random.default_rng(0)
    xy = np.array([sample_offset(rng, 0.02) for _ in range(4000)])
    r = np.hypot(xy[:, 0], xy[:, 1])
    assert r.max() <= 0.02 and r.max() > 0.0199
    assert abs(np.mean(r < 0.02 / math.sqrt(2.0)) - 0.5) < 0.03          # half the area inside r / sqrt(2)
    assert sample_offset(np.random.default_rng(7), 0.02) == sample_offset(np.random.default_rng(7), 0.02)


def test_bad_trial_arguments_name_the_choices():
    with pytest.raises(wbc.ConfigError, match="qp, rmrc"):
        run_insertion(0, controller="placo")
    with pytest.raises(wbc.ConfigError, match="left, target, right"):
        run_insertion(0, hole="middle")
    with pytest.raises(wbc.ConfigError, match="seed"):
        run_insertion(-1)
    with pytest.raises(wbc.ConfigError, match="offset"):
        run_insertion(0, offset=(0.0, math.inf))
    with pytest.raises(wbc.ModelError, match="frame"):
        ForceInsertion(default_model(), None, InsertionConfig(alignment_frame="nowhere"))


@pytest.mark.subprocess
@pytest.mark.slow
def test_the_example_plots_one_insertion(tmp_path):
    import os
    import pathlib
    import subprocess
    import sys

    script = pathlib.Path(__file__).resolve().parents[2] / "examples" / "force_insertion.py"
    out = tmp_path / "fi.png"
    proc = subprocess.run([sys.executable, str(script), "--quick", "--out", str(out)], capture_output=True, text=True,
                          cwd=tmp_path, env=dict(os.environ, MPLBACKEND="Agg"), timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 30_000
    res = json.loads(out.with_suffix(".json").read_text())
    assert res["success"] and res["offset_mm"] == pytest.approx(4.95, abs=0.01)
    assert "hole found" in proc.stdout and "plug held" in proc.stdout
