"""Replay of a campaign trial (issue 11): found in results.jsonl, re-simulated from its seed, checked against the
record, played with a time slider; clear errors for a missing file, an unknown or ambiguous trial."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from wbc.campaign.strategies import run_strategy_campaign
from wbc.errors import ConfigError
from wbc.teleop.replay_app import ReplayApp
from wbc.teleop.server import free_port
from wbc.trials.replay import compare, load_trial, resimulate

# every test shares a re-simulated campaign trial (15 s to set up)
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    out = tmp_path_factory.mktemp("campaign")
    run_strategy_campaign("compare", out, trials=1, max_trials=1, workers=1, progress=False)
    return out / "results.jsonl"


@pytest.fixture(scope="module")
def recording(campaign):
    stored, config = load_trial(campaign, 0)
    return resimulate(stored, config)


def test_a_replay_matches_its_record(recording):
    rec = recording
    assert rec.matches, rec.mismatches
    assert rec.record["success"] == rec.stored["success"] and rec.record["attempts"] == rec.stored["attempts"]
    n = len(rec.times)
    assert n == pytest.approx(rec.stored["sim_time_s"] * 30.0, rel=0.02)
    assert rec.poses.shape == (n, len(rec.meshes.dynamic_names), 7) and np.all(np.isfinite(rec.poses))
    assert np.all(np.diff(rec.times) > 0)
    assert any(t for t in rec.tasks) and rec.events
    # the base drove: its pose changes over the recording
    b = rec.meshes.dynamic_names.index("base")
    assert np.linalg.norm(rec.poses[-1, b, :2] - rec.poses[0, b, :2]) > 0.3


def test_a_record_that_differs_is_named(recording):
    stored = dict(recording.stored)
    stored["attempts"] += 1
    stored["sim_time_s"] += 0.5
    diff = compare(stored, recording.record)
    assert any(d.startswith("attempts:") for d in diff) and any(d.startswith("sim_time_s:") for d in diff)
    assert compare(recording.stored, recording.record) == []


def test_bad_replay_requests_are_clear(campaign, tmp_path):
    with pytest.raises(ConfigError, match="no results file"):
        load_trial(tmp_path / "nope.jsonl", 0)
    with pytest.raises(ConfigError, match="no trial 99 .*its trials: 0"):
        load_trial(campaign, 99)
    with pytest.raises(ConfigError, match="qp, rmrc"):
        load_trial(campaign, 0, controller="pid")
    rec = json.loads(campaign.read_text().splitlines()[0])
    both = tmp_path / "results.jsonl"
    both.write_text(json.dumps(rec) + "\n" + json.dumps(dict(rec, controller="rmrc")) + "\n{\"torn")
    with pytest.raises(ConfigError, match="both controllers .* --controller"):
        load_trial(both, 0)
    assert load_trial(both, 0, controller="rmrc")[0]["controller"] == "rmrc"


def test_the_slider_moves_the_scene(recording):
    with ReplayApp(recording, port=free_port()) as app:
        rec = recording
        assert app.slider.max == pytest.approx(rec.times[-1])
        t = float(rec.times[len(rec.times) // 2])
        app.seek(t)                           # as the slider's callback does; the playback thread shows it
        i = rec.index_at(t)
        handle = app.view.frames[rec.meshes.dynamic_names[0]]
        t_end = time.time() + 5.0
        while time.time() < t_end and not np.allclose(handle.position, rec.poses[i, 0, :3], atol=1e-6):
            time.sleep(0.02)
        assert np.allclose(handle.position, rec.poses[i, 0, :3], atol=1e-6)
        assert f"{rec.times[i]:.2f} s" in app.status.content and "matches the record:** yes" in app.status.content
        app.seek(1e9)
        assert app.time == pytest.approx(rec.times[-1])
        app.toggle()                          # play from the end starts again
        assert app.playing and app.time == 0.0


@pytest.mark.subprocess
def test_the_cli_checks_a_replay(campaign, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "wbc.cli", "replay", str(campaign), "--trial", "0", "--check",
                           "--json"], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["matches"] is True and out["frames"] > 100
    proc = subprocess.run([sys.executable, "-m", "wbc.cli", "replay", str(campaign), "--trial", "7", "--check"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert proc.returncode == 2 and "no trial 7" in proc.stderr
