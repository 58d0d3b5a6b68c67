"""Each example script runs (a short variant), so none rots silently."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import pytest

EXAMPLES = pathlib.Path(__file__).resolve().parents[2] / "examples"


def _run(script: str, *args: str, cwd: pathlib.Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, str(EXAMPLES / script), *args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=300)


@pytest.mark.subprocess
@pytest.mark.slow
def test_orientation_laws_quick(tmp_path):
    out = tmp_path / "laws.png"
    proc = _run("orientation_laws.py", "--quick", "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert out.is_file() and out.stat().st_size > 10_000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = [line for line in proc.stdout.splitlines() if "converge" in line and "deg pitch target" in line]
    assert len(rows) == 6
    verdict = {(row[:36].strip(), "quaternion" if "quaternion" in row else "euler"): "NOT" not in row for row in rows}
    assert all(ok for (_, law), ok in verdict.items() if law == "quaternion")
    assert not verdict[("90 deg pitch target, 87 deg away", "euler")]
    assert verdict[("30 deg pitch target (control)", "euler")]


@pytest.mark.slow
@pytest.mark.subprocess
def test_compare_rmrc_qp_quick(tmp_path):
    import json

    proc = _run("compare_rmrc_qp.py", "--quick", "--only", "joint_limits", "edge_reach", "far_reach_0", "--out",
                str(tmp_path), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = json.loads((tmp_path / "compare_rmrc_qp.json").read_text())
    res = out["results"]["mobile WAM"]
    assert set(out["results"]) == {"mobile WAM", "mobile Panda (held out)"}
    assert out["far_reach_summary"]["mobile Panda (held out)"]["reaches"] == 1
    limits = res["joint_limits"]
    assert limits["RMRC"]["limit_violation_ticks"] > 0, "the scenario must drive RMRC past a limit"
    assert limits["QP"]["limit_violation_ticks"] == 0
    assert res["edge_reach"]["QP"]["final_pos_mm"] < 1.0
    assert (tmp_path / "compare_rmrc_qp.png").read_bytes()[:4] == b"\x89PNG"
    assert "| joint_limits | QP |" in (tmp_path / "compare_rmrc_qp.md").read_text()


@pytest.mark.subprocess
@pytest.mark.slow
def test_strategy_trials_quick(tmp_path):
    out = tmp_path / "trials"
    proc = _run("strategy_trials.py", "--strategy", "vs-fi", "--trials", "1", "--seed", "3", "--out", str(out),
                cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    (rec,) = [json.loads(line) for line in out.with_suffix(".jsonl").read_text().splitlines()]
    assert rec["trial"] == 0 and rec["seed"] == 3 and rec["strategy"] == "vs-fi" and "events" not in rec
    x, y, h = rec["start"]["x_m"], rec["start"]["y_m"], rec["start"]["heading_deg"]
    assert 1.5 <= x <= 2.5 and -2.0 <= y <= 2.0 and -60.0 <= h <= 60.0
    assert "| 1 |" in out.with_suffix(".md").read_text()


@pytest.mark.subprocess
@pytest.mark.slow
def test_trial_figure_quick(tmp_path):
    out = tmp_path / "trial.png"
    proc = _run("trial_figure.py", "--start", "1.8", "0.2", "0", "--seed", "5", "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["success"] and summary["hole"] == "target" and out.stat().st_size > 20_000


@pytest.mark.subprocess
@pytest.mark.slow
def test_figures_quick(tmp_path):
    out = tmp_path / "figs"
    proc = _run("figures.py", "--quick", "--workers", "1", "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for name in ("vision_accuracy.png", "force_gain_study.png", "force_insertion.png", "vsfi_trial.png",
                 "grid_success_map.png", "strategy_comparison.png"):
        assert (out / name).stat().st_size > 10_000, name
    assert (out / "campaign_grid" / "report.md").exists() and (out / "campaign_compare" / "report.md").exists()


@pytest.mark.slow
@pytest.mark.subprocess
def test_compare_hierarchies_quick(tmp_path):
    proc = _run("compare_hierarchies.py", "--quick", "--out", str(tmp_path), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = json.loads((tmp_path / "compare_hierarchies.json").read_text())
    assert set(out["results"]) == {"conflict_posture", "near_limit", "obstacle"}
    for res in out["results"].values():
        assert set(res) == {"projected", "weighted", "strict"}
        assert all(r["fallbacks"] == 0 and r["median_us"] > 0 for r in res.values())
    assert "| near_limit | strict |" in (tmp_path / "compare_hierarchies.md").read_text()


def test_compare_saturation_quick(tmp_path):
    # run from the repository (the outputs go to --out), so that the subprocess imports this checkout's wbc
    proc = _run("compare_saturation.py", "--quick", "--out", str(tmp_path), cwd=EXAMPLES.parent)
    assert proc.returncode == 0, proc.stderr
    res = json.loads((tmp_path / "compare_saturation.json").read_text())["results"]
    slow = res["slow joint (lift 0.01 m/s)"]
    default, rmrc = slow["QP null-space (default)"], slow["RMRC"]
    assert default["reached"] == default["targets"] == 3
    assert default["t_reach_p90_s"] * 3.0 <= rmrc["t_reach_median_s"]
    assert default["saturated_ticks"] > 0 and default["deviation_max_deg"] < 1.0
    assert "| mobile WAM drive-up, 1 m/s cap | QP null-space (default) |" in (
        tmp_path / "compare_saturation.md").read_text()
