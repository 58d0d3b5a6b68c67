"""The vision experiment (wbc.trials.vision_experiment), ``wbc vision`` and the two vision example scripts.

Rendering tests skip only when no OpenGL backend can make a context (reason "optional hardware: ...").
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import wbc
from wbc import cli
from wbc.trials.vision_experiment import MAX_DISTANCE_M, MODES, VisionResult, measure_vision, spread_m

NO_GL = "no OpenGL backend works"
EXAMPLES = pathlib.Path(__file__).resolve().parents[2] / "examples"
REQUIRED = ("distance_m", "angle_deg", "mode", "samples", "detected", "pos_err_mean_m", "pos_err_std_m",
            "rot_err_mean_deg", "pixel_area", "ms_per_frame")
HAS_PROJECTION = importlib.util.find_spec("wbc.sim.tag_projection") is not None


def _no_gl(message: str) -> None:
    pytest.skip(f"optional hardware: no OpenGL for offscreen rendering ({message.strip()[-300:]})")


def _measure(*args, **kwargs) -> VisionResult:
    try:
        return measure_vision(*args, **kwargs)
    except wbc.ConfigError as e:
        if NO_GL not in str(e):
            raise
        _no_gl(str(e))


def _run(cmd: list[str], cwd: pathlib.Path, timeout: float = 240.0) -> subprocess.CompletedProcess:
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=timeout,
                          env=dict(os.environ, MPLBACKEND="Agg"))
    if proc.returncode != 0 and NO_GL in proc.stderr:
        _no_gl(proc.stderr)
    return proc


def _last_json(stdout: str) -> dict:
    return json.loads(stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def at_1m() -> VisionResult:
    return _measure(1.0, samples=3, seed=4)


def test_render_at_one_metre_is_detected_and_accurate(at_1m):
    s = at_1m.summary()
    assert set(REQUIRED) <= s.keys()
    assert (s["distance_m"], s["angle_deg"], s["mode"], s["samples"], s["seed"]) == (1.0, 0.0, "render", 3, 4)
    assert s["detected"] == 3 and s["detection_rate"] == 1.0 and at_1m.detected.all()
    assert at_1m.pos_err.shape == (3, 3) and np.all(np.isfinite(at_1m.pos_err))
    assert np.any(at_1m.pos_err != 0.0)                    # a real estimate, not the truth handed back
    assert 0.0 < s["pos_err_mean_m"] < 0.02 and 0.0 < s["pos_err_std_m"] < 0.01
    assert 0.0 <= s["rot_err_mean_deg"] < 10.0              # facing the pair, PnP tilt is degrees off
    assert s["pixel_area"] == pytest.approx(1e4, rel=0.2)  # SPEC 5: about 1e4 px at 1 m
    assert s["ms_per_frame"] > 0.0 and np.all(at_1m.frame_s > 0.0)
    assert all(v is not None for v in s.values())
    json.dumps(s, allow_nan=False)


def test_same_seed_same_measurement(at_1m):
    again = _measure(1.0, samples=3, seed=4)
    np.testing.assert_array_equal(again.pos_err, at_1m.pos_err)
    np.testing.assert_array_equal(again.pixel_area, at_1m.pixel_area)
    other = _measure(1.0, samples=1, seed=5, jitter=False, calibration_error=False)
    assert not np.array_equal(other.pos_err[0], at_1m.pos_err[0])


def test_far_tag_is_not_detected_and_reports_null():
    s = _measure(MAX_DISTANCE_M, samples=2).summary()
    assert s["detected"] == 0 and s["detection_rate"] == 0.0
    for key in ("pos_err_mean_m", "pos_err_std_m", "pos_bias_m", "rot_err_mean_deg"):
        assert s[key] is None, key
    text = json.dumps(s, allow_nan=False)
    assert "NaN" not in text and math.isfinite(s["ms_per_frame"])


def test_spread_is_the_std_along_the_largest_axis():
    rng = np.random.default_rng(0)
    e = np.column_stack([1e-4 * rng.standard_normal(400), 2e-4 * rng.standard_normal(400),
                         3e-3 * rng.standard_normal(400)]) + [0.01, 0.0, -0.02]   # a bias is no spread
    R = np.linalg.qr(rng.standard_normal((3, 3)))[0]                                 # whatever the view's axes
    assert spread_m(e @ R.T) == pytest.approx(np.std(e[:, 2], ddof=1), rel=0.02)
    assert math.isnan(spread_m(e[:1]))


@pytest.mark.parametrize("kwargs, match", [
    ({"distance": 0.0}, "distance"), ({"distance": 10.5}, "distance"), ({"distance": float("nan")}, "distance"),
    ({"distance": 1.0, "angle_deg": 81.0}, "angle"), ({"distance": 1.0, "samples": 0}, "samples"),
    ({"distance": 1.0, "samples": 2.5}, "samples"), ({"distance": 1.0, "mode": "trace"}, "render, project"),
    ({"distance": 1.0, "seed": -1}, "seed"), ({"distance": 1.0, "degradation": (0.4, -1.0, 5.0)}, "blur"),
])
def test_bad_arguments_raise_config_errors(kwargs, match):
    with pytest.raises(wbc.ConfigError, match=match):
        measure_vision(**kwargs)


def test_cli_constants_match_the_experiment():
    assert cli.VISION_MODES == MODES and cli.MAX_DISTANCE_M == MAX_DISTANCE_M


@pytest.mark.subprocess
@pytest.mark.slow
def test_cli_vision_json_in_a_subprocess(tmp_path):
    proc = _run([sys.executable, "-m", "wbc.cli", "vision", "--distance", "1", "--samples", "3", "--json"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    s = _last_json(proc.stdout)
    assert set(REQUIRED) <= s.keys()
    assert (s["distance_m"], s["angle_deg"], s["mode"], s["samples"]) == (1.0, 0.0, "render", 3)
    assert s["detected"] == 3 and s["pos_err_mean_m"] < 0.02
    assert "position spread (std)" in proc.stdout and "mm" in proc.stdout


@pytest.mark.parametrize("argv", [["--distance", "0"], ["--distance", "-1"], ["--distance", "12"],
                                  ["--distance", "1", "--angle", "85"], ["--distance", "1", "--samples", "0"],
                                  ["--distance", "1", "--seed", "-3"]])
def test_cli_bad_input_is_one_line_and_exit_2(capsys, argv):
    assert cli.main(["vision", *argv]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("wbc: error: ")
    assert "Traceback" not in captured.err + captured.out


@pytest.mark.subprocess
def test_cli_project_mode(tmp_path):
    proc = _run([sys.executable, "-m", "wbc.cli", "vision", "--distance", "1", "--samples", "3", "--mode", "project",
                 "--json"], tmp_path)
    if not HAS_PROJECTION:
        # until the projection mode lands the command says so, in one line, with the package's exit status
        assert proc.returncode == 2 and "projection mode" in proc.stderr, proc.stderr
        return
    assert proc.returncode == 0, proc.stderr
    s = _last_json(proc.stdout)
    assert s["mode"] == "project" and s["samples"] == 3 and s["detected"] == 3
    assert s["pos_err_mean_m"] < 0.02 and s["pixel_area"] == pytest.approx(1e4, rel=0.2)
    assert s["degradation"] is None


@pytest.mark.subprocess
@pytest.mark.slow
def test_vision_accuracy_quick(tmp_path):
    proc = _run([sys.executable, str(EXAMPLES / "vision_accuracy.py"), "--quick", "--out", str(tmp_path)], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "vision_accuracy.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = json.loads((tmp_path / "vision_accuracy.json").read_text())
    assert out["quick"] and [p["distance_m"] for p in out["points"]] == [0.5, 1.5, 3.0]
    near = out["points"][0]
    assert near["detected"] == near["samples"] and near["pixel_area"] == pytest.approx(4e4, rel=0.2)
    assert "| 1.5 |" in (tmp_path / "vision_accuracy.md").read_text()


@pytest.mark.subprocess
@pytest.mark.slow
def test_calibrate_vision_realism_quick(tmp_path):
    proc = _run([sys.executable, str(EXAMPLES / "calibrate_vision_realism.py"), "--quick", "--out", str(tmp_path)],
                tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = json.loads((tmp_path / "vision_realism.json").read_text())
    assert out["quick"] and len(out["screen"]) == 2 and len(out["full"]) == 2
    assert out["chosen"]["degradation"] in [c["degradation"] for c in out["full"]]
    assert set(out["chosen"]["checks"]) == set(out["spec5"])
    assert out["calibration_bias"][0]["median_m"] > 0.0
    md = (tmp_path / "vision_realism.md").read_text()
    assert "**Chosen:" in md and "(chosen)" in md


def test_every_exported_name_exists():
    import wbc.trials.vision_experiment as experiments

    for name in experiments.__all__:
        assert hasattr(experiments, name), name
