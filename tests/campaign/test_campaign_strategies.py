"""The strategy campaigns (wbc campaign): planning, the results file (append, flush, resume after SIGKILL, a torn
line, a refused directory), the report, the faults with their recoveries, and the Ray backend's identical file."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time

import pytest
import ray

import wbc
from wbc.campaign.backends import start_ray
from wbc.campaign.faults import FaultRates
from wbc.campaign.plan import GRID_HEADINGS, GRID_X, GRID_Y, plan_compare, plan_grid
from wbc.campaign.strategies import run_strategy_campaign
from wbc.trials.strategy_trial import run_trial

FIELDS = ("trial_id", "seed", "start", "strategy", "controller", "success", "attempts", "attempt_outcomes",
          "attempt_times_s", "faults", "reason", "sim_time_s")


def _lines(path):
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def test_compare_plans_paired_starts():
    p = plan_compare(trials=3, seed=5)
    assert [t.trial_id for t in p.trials] == list(range(12))
    by = {(t.strategy, t.trial_id % 3): t for t in p.trials}
    for k in range(3):
        a, b, c, d = by[("vs", k)], by[("fi", k)], by[("vs-fi", k)], by[("vf", k)]
        assert a.start == b.start == c.start == d.start and a.seed == b.seed == c.seed == d.seed == 5 + k
        x, y, h = a.start
        assert 1.5 <= x <= 2.5 and -2 <= y <= 2 and -60 <= h <= 60


@pytest.mark.slow
def test_grid_plans_spec_10s_starts_and_lists_what_it_left_out():
    p = plan_grid(seed=0)
    assert len(p.trials) + len(p.excluded) == len(GRID_X) * len(GRID_Y) * len(GRID_HEADINGS) == 135
    far = [e for e in p.excluded if "over 3 m" in e["reason"]]
    assert len(far) == 10 and all(math.hypot(*e["start"][:2]) > 3.0 for e in far)
    assert all(math.hypot(t.start[0], t.start[1]) <= 3.0 for t in p.trials)
    hidden = [e for e in p.excluded if e["reason"].startswith("no camera sees the board tag")]
    assert hidden and all(e["start"][2] != 0.0 for e in hidden)      # facing the board, the tag is always in view
    assert len(far) + len(hidden) == len(p.excluded)                 # nothing else is left out
    # a start one camera sees is kept (the robot's glimpse recovery turns towards it)
    assert (1.5, 0.5, 60.0) in [t.start for t in p.trials]
    assert [t.trial_id for t in p.trials] == list(range(len(p.trials)))


@pytest.mark.slow
def test_a_campaign_writes_records_a_report_and_refuses_to_mix(tmp_path):
    out = tmp_path / "c"
    s = run_strategy_campaign("compare", out, trials=1, workers=1, progress=False)
    recs = _lines(out / "results.jsonl")
    assert len(recs) == 4 and sorted(r["strategy"] for r in recs) == ["fi", "vf", "vs", "vs-fi"]
    for r in recs:
        assert all(k in r for k in FIELDS), set(FIELDS) - set(r)
        assert len(r["attempt_outcomes"]) == r["attempts"] == len(r["attempt_times_s"])
        # each strategy ran its own skills to the check: VS pushes by vision alone, FI and VS-FI search by force
        phases = {p["name"] for a in r["attempt_results"] for p in a["phases"]}
        assert "check" in phases, (r["strategy"], phases)
        if r["strategy"] == "vs":
            assert "push_through" in phases and "find_hole" not in phases, phases
        elif r["strategy"] == "vf":
            assert "VF servo" in phases, phases                 # the spiral only as its fallback
        else:
            assert "find_hole" in phases, phases
    assert s["done"] == s["planned"] == 4 and set(s["groups"]) == {"vs/qp", "fi/qp", "vs-fi/qp", "vf/qp"}
    text = (out / "report.md").read_text()
    for needle in ("| strategy | controller | trials | successes | success % | failed attempts",
                   "time per successful trial", "success_map.png", "times.png"):
        assert needle in text
    assert (out / "success_map.png").stat().st_size > 10_000 and (out / "times.png").stat().st_size > 10_000
    # the same configuration again needs --resume; another configuration is refused, naming what differs
    with pytest.raises(wbc.ConfigError, match="--resume"):
        run_strategy_campaign("compare", out, trials=1, workers=1, progress=False)
    with pytest.raises(wbc.ConfigError, match="another configuration.*vision"):
        run_strategy_campaign("compare", out, trials=1, workers=1, vision="render", progress=False)
    # the other controller may run the same campaign into the directory: the report then compares the two
    s2 = run_strategy_campaign("compare", out, trials=1, workers=1, controller="rmrc", max_trials=1, progress=False)
    assert {"vs/qp", "vs/rmrc"} <= set(s2["groups"]) and s2["done"] == 5


@pytest.mark.subprocess
@pytest.mark.slow
def test_resume_after_sigkill_loses_and_repeats_nothing(tmp_path):
    out = tmp_path / "k"
    # the campaign's machinery in the nominal world (cheaper trials; the varied world's records: the test above)
    cmd = [sys.executable, "-m", "wbc.cli", "campaign", "compare", "--out", str(out), "--trials", "1",
           "--workers", "1", "--world", "nominal"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    results = out / "results.jsonl"
    t0 = time.time()
    while time.time() - t0 < 120:
        if results.exists() and len(results.read_text().splitlines()) >= 1:
            break
        time.sleep(0.2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = _lines(results)
    assert 1 <= len(before) < 4
    with open(results, "a") as f:                       # a torn last line, as a kill in mid-write leaves
        f.write('{"run_id": 3, "trial_id": 3, "succ')
    again = subprocess.run([*cmd, "--resume", "--json"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    good = []
    for line in results.read_text().splitlines():
        try:
            good.append(json.loads(line))
        except json.JSONDecodeError:
            assert line.startswith('{"run_id": 3')          # only the torn line is unreadable
    ids = [r["trial_id"] for r in good]
    assert sorted(ids) == list(range(4))                 # every trial once: none lost, none repeated
    assert [r["trial_id"] for r in good[:len(before)]] == [r["trial_id"] for r in before]
    assert json.loads(again.stdout.strip().splitlines()[-1])["done"] == 4


@pytest.fixture(scope="module")
def ray_instance():
    start_ray(2)          # from a neutral working directory (Ray puts it on the workers' sys.path)
    yield
    ray.shutdown()


@pytest.mark.slow
def test_the_ray_backend_writes_the_same_results(tmp_path, ray_instance):
    local, remote = tmp_path / "local", tmp_path / "ray"
    # the backends' equality in the nominal world (cheaper trials)
    run_strategy_campaign("compare", local, trials=1, workers=1, progress=False, max_trials=2, world="nominal")
    run_strategy_campaign("compare", remote, trials=1, workers=2, progress=False, max_trials=2, backend="ray",
                          world="nominal")

    def key(path):
        recs = _lines(path / "results.jsonl")
        return {r["trial_id"]: {k: v for k, v in r.items() if k not in ("wall_time_s", "worker")} for r in recs}

    assert key(local) == key(remote) and len(key(local)) == 2


# ================================================================================ faults
def test_fault_rates_validate_and_schedule_from_the_seed():
    with pytest.raises(wbc.ConfigError, match="probability"):
        FaultRates(message_loss=1.5)
    with pytest.raises(wbc.ConfigError, match="rate"):
        FaultRates(spike_rate=-1.0)
    r = FaultRates.all_on()
    a, la = r.draw(3)
    b, lb = r.draw(3)
    c, _ = r.draw(4)
    assert a.heartbeat_losses == b.heartbeat_losses and a.force_spikes == b.force_spikes and la == lb == 0.02
    assert a.heartbeat_losses != c.heartbeat_losses
    assert not FaultRates().any and FaultRates.all_on().any


@pytest.mark.slow
@pytest.mark.parametrize("fault,rates", [
    ("heartbeat_loss", {"heartbeat_loss_rate": 0.2}),
    ("lost_message", {"message_loss": 0.3}),
    ("occlusion", {"occlusion_rate": 0.2}),
    ("frame_drop", {"frame_drop": 0.3}),
    ("force_spike", {"spike_rate": 0.3}),
])
def test_each_fault_is_injected_and_recovered(fault, rates):
    # the faults' machinery in the nominal world (cheaper trials) where this start meets them; a force spike meets the
    # robot's own force estimate, which only the varied world's force model exercises, and in the nominal world this
    # start's six occlusions all land where no skill is exposed (missed), so those two run in the varied world (every
    # fault in the varied world, each inside its phase: tests/campaign/test_fault_outcome.py)
    world = "varied" if fault in ("force_spike", "occlusion") else "nominal"
    # since issue 20's changes and the saturation default shifted its path, seed 2's six occlusions all land where
    # no skill is exposed (missed) in the varied world too; seed 4's four meet one exposed skill
    seed = 4 if fault == "occlusion" else 2
    r = run_trial("vs-fi", (2.0, 0.5, 20.0), seed=seed, faults=rates, world=world)
    f = r["faults"]
    inj, rec = f["injected"], f["recovered"]
    # counted from what happened: each fault either hit an exposed skill, which recovered, or missed (met none)
    assert inj[fault] > 0 and rec[fault] > 0 and f["failed"][fault] == 0, f
    assert rec[fault] == f["hits"][fault] and rec[fault] + f["missed"][fault] == inj[fault], f
    others = [k for k in inj if k != fault]
    assert all(inj[k] == 0 for k in others)
    assert r["success"], r["reason"]
    texts = " ".join(e for _, e in r["events"])
    if fault == "heartbeat_loss":
        assert "the arm's safety halted it" in texts and "halt cleared" in texts
    if fault == "lost_message":
        assert "no acknowledgement" in texts and "asking again" in texts


def test_cli_fault_options(capsys):
    from wbc.cli import _build_parser, fault_rates

    args = _build_parser().parse_args(["campaign", "grid", "--out", "x", "--faults", "all", "--spike-rate", "0"])
    f = fault_rates(args)
    assert f["spike_rate"] == 0.0 and f["message_loss"] == 0.02
    args = _build_parser().parse_args(["campaign", "grid", "--out", "x"])
    assert fault_rates(args) is None
    args = _build_parser().parse_args(["campaign", "grid", "--out", "x", "--frame-drop", "0.1"])
    assert fault_rates(args)["frame_drop"] == 0.1 and fault_rates(args)["spike_rate"] == 0.0


def test_the_report_counts_silent_failures_and_verdict_agreement():
    from wbc.campaign.report import summarize, verdict_counts

    recs = [
        {"trial_id": 0, "success": True, "attempts": 1, "sim_time_s": 30.0, "hole": "target", "robot_hole": "target",
         "robot_claimed_success": True, "start": {}},
        {"trial_id": 1, "success": False, "attempts": 1, "sim_time_s": 30.0, "hole": "right", "robot_hole": "right",
         "robot_claimed_success": False, "start": {}},
        {"trial_id": 2, "success": False, "attempts": 1, "sim_time_s": 30.0, "hole": "left", "robot_hole": None,
         "robot_claimed_success": True, "start": {}},
        {"trial_id": 3, "success": False, "attempts": 3, "sim_time_s": 60.0, "hole": None, "robot_hole": None,
         "robot_claimed_success": False, "start": {}},
    ]
    v = verdict_counts(recs)
    assert (v["judged"], v["agree"], v["disagree"], v["robot_unsure"], v["no_hole"]) == (4, 2, 0, 1, 1)
    assert v["silent_failures"] == 1 and v["silent"] == [{"trial_id": 2, "hole": "left", "robot_hole": None}]
    assert summarize(recs)["verdict"]["silent_failures"] == 1
