"""The force servo (SPEC 6): step-response metrics on synthetic traces, then the gain study against the board
(examples/force_gain_study.py, quick): the middle gain settles faster than the low one and oscillates less than
the high one, once it is established that every run made contact."""

from __future__ import annotations

import json
import math
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import wbc
from wbc.moves.force_servo import SOURCE_GAINS, step_metrics

# the tests share the gain study's step responses
pytestmark = pytest.mark.slow

EXAMPLES = pathlib.Path(__file__).resolve().parents[2] / "examples"


def test_metrics_of_a_first_order_step():
    t = np.arange(0.0, 2.0, 0.002)
    t_c, tau = 0.2, 0.05
    f = np.where(t < t_c, 0.0, -15.0 * (1.0 - np.exp(-(t - t_c) / tau)))
    m = step_metrics(t, f, -15.0)
    assert m.contacted and m.contact_time == pytest.approx(t_c + tau * math.log(15 / 13), abs=0.003)
    assert m.rise_time == pytest.approx(t_c + tau * math.log(10), abs=0.003)
    assert m.settling_time == pytest.approx(t_c + tau * math.log(15 / 2), abs=0.003)
    assert m.settling_after_contact == pytest.approx(m.settling_time - m.contact_time)
    assert m.crossings == 0 and m.overshoot == pytest.approx(0.0, abs=1e-9)
    assert m.peak_to_peak < 1e-6 and m.final_mean == pytest.approx(-15.0)


def test_metrics_count_oscillation_not_noise():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 1.0, 0.002)
    noisy = -15.0 + 0.3 * rng.standard_normal(len(t))
    noisy[:10] = 0.0
    m = step_metrics(t, noisy, -15.0)
    assert m.crossings == 0 and m.settled                   # 0.3 N of noise crosses the target, not the band
    osc = -15.0 + 10.0 * np.sin(2 * math.pi * 10.0 * t)
    osc[:10] = 0.0
    mo = step_metrics(t, osc, -15.0)
    assert mo.crossings >= 17 and not mo.settled and mo.peak_to_peak == pytest.approx(20.0, abs=0.1)
    assert mo.overshoot == pytest.approx(10.0, abs=0.1)
    none = step_metrics(t, np.zeros_like(t), -15.0)
    assert not none.contacted and math.isnan(none.settling_time) and none.to_dict()["settling_time"] is None
    with pytest.raises(wbc.ConfigError):
        step_metrics(t, osc[:-1], -15.0)
    with pytest.raises(wbc.ConfigError):
        step_metrics(t, osc, 0.0)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("gain_study") / "force_gain_study.png"
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, str(EXAMPLES / "force_gain_study.py"), "--quick", "--out", str(out)],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
    return json.loads(out.with_suffix(".json").read_text()), proc.stdout


def test_gain_study_runs_the_source_ratios_with_one_stated_scale(study):
    doc, stdout = study
    scale = doc["scale"]
    assert doc["scale_units"].startswith("m/(N s)")
    assert [r["source_gain"] for r in doc["results"]] == list(SOURCE_GAINS)
    assert [r["gain_m_per_Ns"] for r in doc["results"]] == pytest.approx([scale * g for g in SOURCE_GAINS])
    assert doc["target_N"] == -15.0 and 0.002 <= doc["gap_m"] <= 0.006
    assert "verdict" in stdout


def test_middle_gain_settles_faster_than_the_low_one_and_oscillates_less_than_the_high_one(study):
    doc, _ = study
    low, mid, high = doc["results"]
    # the figures mean something only if every run started in free space and made contact
    for r in (low, mid, high):
        assert r["contact_time"] is not None and r["contact_time"] > 0.01, r
        assert r["max_abs"] > 12.0 and r["plug_held"]
    assert mid["settling_time"] is not None
    assert low["settling_time"] is None or mid["settling_time"] < low["settling_time"]
    assert mid["settling_after_contact"] < low["settling_after_contact"]
    assert mid["crossings"] < high["crossings"] and mid["peak_to_peak"] < high["peak_to_peak"]
    assert high["settling_time"] is None or high["settling_time"] > mid["settling_time"]
    # and the low gain is the slow, quiet one
    assert low["crossings"] <= mid["crossings"] and low["overshoot"] <= mid["overshoot"]
    assert abs(mid["final_mean"] + 15.0) < 1.0 and mid["std"] < 1.0
    assert all(doc["verdict"].values())
