"""examples/benchmark_plant.py runs (short variants), so the speed figure and the campaign cannot rot."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import pytest

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "examples" / "benchmark_plant.py"


def _run(*args: str, cwd: pathlib.Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, cwd=cwd,
                          env=dict(os.environ), timeout=300)


@pytest.mark.subprocess
@pytest.mark.slow
def test_benchmark_quick_writes_its_json(tmp_path):
    out = tmp_path / "bench.json"
    proc = _run("--quick", "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    res = json.loads(out.read_text())
    assert res["kind"] == "benchmark" and res["controller"] == "qp"
    assert res["sim_time_s"] > 1.0 and res["real_time_factor"] > 0.0      # a figure, not a timed test
    assert res["tick_us"]["median"] > res["plant_step_us"]["median"] > 0.0
    assert all(c["inserted"] and c["hole"] == "target" for c in res["cycles"])
    assert max(c["max_penetration_m"] for c in res["cycles"]) < 1e-3
    assert "real-time factor" in proc.stdout


@pytest.mark.subprocess
@pytest.mark.slow
def test_campaign_short(tmp_path):
    out = tmp_path / "campaign.json"
    proc = _run("--campaign", "3", "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    res = json.loads(out.read_text())
    assert res["kind"] == "campaign" and res["n"] == 3 and len(res["runs"]) == 3
    assert res["max_penetration_um"] < 1000.0
    assert res["inserted_wrong_hole"] == 0


@pytest.mark.subprocess
@pytest.mark.slow
def test_whole_trial_mode_quick(tmp_path):
    out = tmp_path / "trials.json"
    proc = _run("--trials", "1", "--quick", "--strategy", "vs", "--start", "1.642916", "0.370044", "-38.780306",
                "--seed", "19", "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    res = json.loads(out.read_text())
    assert res["kind"] == "trials" and len(res["trials"]) == 1 and res["vision"] == "project"
    t = res["trials"][0]
    assert t["success"] and t["sim_time_s"] > 1.0 and t["bare_wall_s"] > 0.0
    assert res["ratio"]["median"] == pytest.approx(t["wall_time_s"] / t["bare_wall_s"])   # a figure, not timed
    shares = res["parts"]["share"]
    assert {"physics (mj_step)", "py_trees ticks", "controller", "vision", "moves"} <= set(shares)
    assert sum(shares.values()) == pytest.approx(1.0) and min(shares.values()) > -0.01
    assert "ratio median" in proc.stdout
