"""Seeded campaigns (wbc.campaign.runner): one JSON line per trial, flushed as it ends, resumed from the file; the force
insertion campaign's trial, summary and example script; the committed 100-seed results meet the issue's bar."""

from __future__ import annotations

import json
import math
import os
import pathlib
import subprocess
import sys

import pytest

import wbc
from wbc.campaign.runner import load_records, markdown_table, run_campaign

ROOT = pathlib.Path(__file__).resolve().parents[2]
RESULTS = ROOT / "examples" / "results"


class _Fake:
    """A cheap trial: records its seed, and what the results file held when it started (to show earlier trials were
    already flushed)."""

    def __init__(self, path: pathlib.Path | None = None) -> None:
        self.path = path
        self.calls: list[int] = []

    def __call__(self, seed: int) -> dict:
        self.calls.append(seed)
        lines = len(self.path.read_text().splitlines()) if self.path and self.path.exists() else 0
        return {"success": seed % 3 != 0, "value": math.sqrt(seed), "lines_before": lines, "nan": float("nan")}


def test_each_trial_is_one_flushed_line_and_a_rerun_resumes(tmp_path):
    path = tmp_path / "c.jsonl"
    fake = _Fake(path)
    recs = run_campaign(fake, range(4), path, config={"k": 1}, progress=False)
    assert [r["seed"] for r in recs] == [0, 1, 2, 3] and fake.calls == [0, 1, 2, 3]
    lines = path.read_text().splitlines()
    assert len(lines) == 4
    # each trial saw every earlier trial's line on disk: written and flushed as each ended
    assert [json.loads(line)["lines_before"] for line in lines] == [0, 1, 2, 3]
    assert all(json.loads(line)["config"] == {"k": 1} for line in lines)
    assert json.loads(lines[0])["nan"] is None                      # NaN stored as null: valid JSON
    again = _Fake(path)
    recs2 = run_campaign(again, range(6), path, config={"k": 1}, progress=False)
    assert again.calls == [4, 5] and [r["seed"] for r in recs2] == list(range(6))
    assert recs2[:4] == recs
    assert len(path.read_text().splitlines()) == 6


def test_a_torn_last_line_is_run_again(tmp_path):
    path = tmp_path / "c.jsonl"
    run_campaign(_Fake(), range(2), path, progress=False)
    with open(path, "a") as f:
        f.write('{"seed": 2, "succ')                                 # a crash in mid-write
    fake = _Fake()
    recs = run_campaign(fake, range(3), path, progress=False)
    assert fake.calls == [2] and [r["seed"] for r in recs] == [0, 1, 2]
    assert set(load_records(path)) == {0, 1, 2}


def test_a_file_of_another_config_is_refused(tmp_path):
    path = tmp_path / "c.jsonl"
    run_campaign(_Fake(), range(2), path, config={"pitch": 3}, progress=False)
    with pytest.raises(wbc.ConfigError, match="another config"):
        run_campaign(_Fake(), range(2), path, config={"pitch": 4}, progress=False)
    with pytest.raises(wbc.ConfigError, match="distinct"):
        run_campaign(_Fake(), [1, 1], tmp_path / "d.jsonl", progress=False)
    with pytest.raises(wbc.ConfigError, match="workers"):
        run_campaign(_Fake(), [1], tmp_path / "d.jsonl", workers=0, progress=False)


def test_a_worker_pool_gives_the_same_records(tmp_path):
    serial = run_campaign(_Fake(), range(5), tmp_path / "a.jsonl", progress=False)
    pooled = run_campaign(_Fake(), range(5), tmp_path / "b.jsonl", workers=2, progress=False)
    strip = [{k: v for k, v in r.items() if k not in ("lines_before", "worker")} for r in serial]
    assert [{k: v for k, v in r.items() if k not in ("lines_before", "worker")} for r in pooled] == strip
    assert len((tmp_path / "b.jsonl").read_text().splitlines()) == 5
    # each record names the process that ran it: this one in process, the pool's workers (forked) otherwise
    assert {r["worker"]["pid"] for r in serial} == {os.getpid()}
    pool_pids = {r["worker"]["pid"] for r in pooled}
    assert os.getpid() not in pool_pids and 1 <= len(pool_pids) <= 2
    assert all(isinstance(r["worker"]["host"], str) and r["worker"]["host"] for r in serial + pooled)


def test_markdown_table():
    t = markdown_table(("a", "b"), [(1, 0.12345), ("x", 123456.0)])
    assert t.splitlines() == ["| a | b |", "| --- | --- |", "| 1 | 0.123 |", "| x | 123456 |"]


# ================================================================================ the force insertion campaign
from wbc.trials.insertion_trial import InsertionTrial, summarize, summary_markdown  # noqa: E402


class _Counting(InsertionTrial):
    calls: list[int] = []

    def __call__(self, seed: int) -> dict:
        type(self).calls.append(seed)
        return super().__call__(seed)


@pytest.mark.slow
def test_a_two_trial_insertion_campaign_writes_two_lines_resumes_and_sums_up(tmp_path):
    path = tmp_path / "fi.jsonl"
    trial = _Counting()
    recs = run_campaign(trial, [0, 1], path, config=trial.describe(), progress=False)
    assert _Counting.calls == [0, 1]
    lines = path.read_text().splitlines()
    assert len(lines) == 2
    for line in lines:
        rec = json.loads(line)
        assert rec["config"]["strategy"] == "FI" and rec["config"]["insertion"]["spiral_pitch"] == 0.003
        assert rec["hole"] == "target" and rec["success"] is True
        names = [ph["name"] for ph in rec["attempt_results"][0]["phases"]]
        # the skills in order (a guarded move logs its stop, the confirmation and any resumption as phases of its name)
        assert list(dict.fromkeys(names))[:4] == ["approach", "touch", "find_hole", "insert"], names
        assert "trace" not in rec
    _Counting.calls = []
    again = run_campaign(_Counting(), [0, 1], path, config=trial.describe(), progress=False)
    assert _Counting.calls == [] and again == recs                      # nothing re-run
    s = summarize(recs)
    assert s["trials"] == 2 and s["successes"] == 2 and s["success_pct"] == 100.0
    assert s["successes_within_limit"] == 2 and s["attempts"]["histogram"] == {"1": 2}
    assert s["wrong_hole"] == 0 and s["failures"] == [] and s["failed_attempts"] == 0
    assert s["time_per_trial_s"]["max"] == pytest.approx(max(r["sim_time_s"] for r in recs))
    assert 0.0 < s["max_penetration_m"] < 1e-3
    md = summary_markdown(s)
    assert "| successes | 2 / 2 (100 %) |" in md and "No failures." in md


def test_summary_counts_failures_and_slow_trials():
    def rec(seed, success, t, hole="target", check=True, attempts=1, outcome="plug held"):
        att = [{"index": k + 1, "outcome": outcome, "check_passed": check and k == attempts - 1, "duration": t /
                attempts, "phases": [{"name": "touch", "duration": 0.5}]} for k in range(attempts)]
        return {"seed": seed, "success": success, "check_passed": check, "hole": hole, "target_hole": "target",
                "attempts": attempts, "sim_time_s": t, "attempt_results": att, "offset_mm": 10.0,
                "max_penetration_m": 1e-4, "max_plug_speed_m_s": 0.1, "plug_dropped": False}

    recs = [rec(0, True, 6.0), rec(1, True, 16.0, attempts=2), rec(2, False, 7.0, hole="left"),
            rec(3, False, 30.0, hole=None, check=False, attempts=3, outcome="hole not found")]
    s = summarize(recs)
    assert s["successes"] == 2 and s["successes_within_limit"] == 1 and s["wrong_hole"] == 1
    assert s["attempts"]["histogram"] == {"1": 2, "2": 1, "3": 1} and s["failed_attempts"] == 1 + 0 + 3
    reasons = {f["seed"]: f["reason"] for f in s["failures"]}
    assert reasons == {1: "over 15 s", 2: "wrong hole: left", 3: "3 attempts, last: hole not found"}


@pytest.mark.subprocess
@pytest.mark.slow
def test_campaign_example_writes_and_resumes(tmp_path):
    script = ROOT / "examples" / "campaign_force_insertion.py"

    def run(n):
        proc = subprocess.run([sys.executable, str(script), "--trials", str(n), "--workers", "1", "--out-dir",
                               str(tmp_path), "--no-progress"], capture_output=True, text=True, cwd=tmp_path,
                              env=dict(os.environ), timeout=300)
        assert proc.returncode == 0, proc.stderr
        return proc.stdout

    out = run(1)
    assert "| trials | 1 |" in out
    stem = tmp_path / "campaign_force_insertion"
    assert len(stem.with_suffix(".jsonl").read_text().splitlines()) == 1
    run(2)
    assert len(stem.with_suffix(".jsonl").read_text().splitlines()) == 2
    summary = json.loads(stem.with_suffix(".json").read_text())
    assert summary["trials"] == 2 and summary["config"]["controller"] == "qp"
    assert "| trials | 2 |" in stem.with_suffix(".md").read_text()


@pytest.mark.parametrize("stem", ["campaign_force_insertion", "campaign_force_insertion_rmrc"])
def test_the_committed_campaign_meets_the_bar_and_its_summary_is_its_own(stem):
    """The committed results: 100 seeds, the summary recomputed from the JSONL equals the committed one, >= 95
    successes in under 15 s, no wrong hole, no body penetrating (contact depth under 1 mm) or flung off (plug speed
    under 0.5 m/s, no plug dropped)."""
    recs = load_records(RESULTS / f"{stem}.jsonl")
    assert sorted(recs) == list(range(100))
    s = summarize([recs[k] for k in range(100)])
    committed = json.loads((RESULTS / f"{stem}.json").read_text())
    for key in ("trials", "successes", "successes_within_limit", "wrong_hole", "failed_attempts", "plugs_dropped",
                "time_per_trial_s", "max_penetration_m", "max_plug_speed_m_s"):
        assert committed[key] == s[key], key
    assert s["successes_within_limit"] >= 95 and s["wrong_hole"] == 0 and s["plugs_dropped"] == 0
    assert s["max_penetration_m"] < 1e-3 and s["max_plug_speed_m_s"] < 0.5
    assert s["max_offset_mm"] > 19.0                                   # the disc was sampled out to its edge
