"""examples/benchmark_controllers.py runs (quick variant) and reports a row for every controller and backend."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import mink  # noqa: F401  (the benchmark runs the peers: a missing one must fail, not skip)
import pink  # noqa: F401
import placo  # noqa: F401
import pytest
import qpsolvers

import wbc

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "examples" / "benchmark_controllers.py"


def _expected_rows() -> set[tuple[str, str]]:
    rows = {("wbc.RMRC", "-"), ("wbc.PlacoController", "placo (eiquadprog)")}
    if hasattr(wbc, "QPController"):
        backends = wbc.available_backends() if hasattr(wbc, "available_backends") else ["proxsuite"]
        rows |= {("wbc.QPController", b) for b in backends} | {("wbc.QPController", "daqp, solver every tick")}
    for peer in ("pink", "mink"):
        rows |= {(peer, b) for b in qpsolvers.available_solvers}
    return rows


@pytest.mark.subprocess
@pytest.mark.slow
def test_benchmark_quick_writes_every_row(tmp_path):
    proc = subprocess.run([sys.executable, str(SCRIPT), "--quick", "--ticks", "120", "--warmup", "20", "--seed", "1",
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    data = json.loads((tmp_path / "benchmark_controllers.json").read_text())
    assert (tmp_path / "benchmark_controllers.md").read_text().count("\n| ") >= len(data["rows"])
    got = {(r["controller"], r["backend"]): r for r in data["rows"]}
    assert set(got) == _expected_rows()
    for key, row in got.items():
        assert "error" not in row, (key, row["error"])
        assert row["ticks_timed"] == 120
        assert 0.0 < row["median_us"] <= row["p99_us"]
        # every controller actually tracks the moving target (a do-nothing controller would trail by ~10 cm)
        assert row["mean_err_mm"] < 40.0, key
    # on this smooth trajectory the default QP's minimiser is interior on most ticks; the comparison row never skips
    assert got[("wbc.QPController", "daqp")]["shortcut_ticks"] > 60
    assert got[("wbc.QPController", "daqp, solver every tick")]["shortcut_ticks"] == 0
    assert data["meta"]["seed"] == 1
    assert "verdict" in data["meta"]
