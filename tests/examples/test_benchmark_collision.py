"""examples/benchmark_collision.py runs (quick variant): every tick row is there with its pair count, and on the
seeded reaches the QP keeps its clearance where the QP without collision rows does not."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import mink  # noqa: F401  (the benchmark runs the peers: a missing one must fail, not skip)
import pink  # noqa: F401
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "examples" / "benchmark_collision.py"


@pytest.mark.subprocess
@pytest.mark.slow
def test_benchmark_collision_quick(tmp_path):
    proc = subprocess.run([sys.executable, str(SCRIPT), "--quick", "--reaches", "2", "--seed", "0", "--out",
                           str(tmp_path)], capture_output=True, text=True, timeout=600, cwd=ROOT,
                          env=dict(os.environ, MPLBACKEND="Agg"))
    assert proc.returncode == 0, proc.stderr[-3000:]
    data = json.loads((tmp_path / "benchmark_collision.json").read_text())
    assert (tmp_path / "collision_reach.png").read_bytes()[:4] == b"\x89PNG"
    md = (tmp_path / "benchmark_collision.md").read_text()
    assert "| wbc | CollisionAvoidance | 10 |" in md and "Targets (issue 21)" in md
    meta = data["meta"]
    assert meta["seed"] == 0 and meta["quick"] and set(meta["flags"]) == set(data["cases"])
    assert set(data["cases"]) == {"mobile WAM", "Panda (fixed)"}
    floor = meta["d_safe"] - 1e-3
    for name, case in data["cases"].items():
        rows = case["ticks"]["rows"]
        for family in ("wbc", "mink", "pink"):
            got = sorted(r["pairs_inside"] for r in rows if r["controller"] == family and r["pairs_inside"] is not None)
            want = sorted([0, 5, 10, 20] * (3 if family == "wbc" else 1))     # wbc: modulated, rows only, solver
            assert got == want, (name, family)                                 # every tick
        for r in rows:
            assert 0.0 < r["median_us"] <= r["p99_us"], (name, r)
            if r["controller"] in ("wbc", "mink") and r["pairs_inside"] is not None:
                assert r["rows_seen"] == r["pairs_inside"], (name, r)     # the scene has the pairs it claims
        summary = case["tick_summary"]
        for key in ("qp_overhead_10_pairs", "qp_speedup_vs_mink_10_pairs"):
            assert summary[key] > 0.0
        reaches = case["reaches"]
        assert len(reaches) == 2
        free = [r["controllers"]["wbc, no collision rows"]["min_distance_m"] for r in reaches]
        assert min(x if x is not None else -1.0 for x in free) < floor     # the obstacles are in the way
        for r in reaches:
            qp = r["controllers"]["wbc"]
            assert "error" not in qp and qp["min_distance_m"] >= floor, (name, r["reach"])
            assert set(r["controllers"]) == {"wbc, no collision rows", "wbc", "wbc, rows only", "mink", "pink"}
            assert isinstance(r["witness"]["exists"], bool)
        assert case["clearance_summary"]["wbc"]["kept_clearance"] == 2
