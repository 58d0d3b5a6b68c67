"""The computing cost in the campaigns' reports (issue 22): time per trial, real-time factor, per host and worker."""

from __future__ import annotations

import json
import types

import pytest

from wbc.campaign.cost import UNTAGGED, cost_lines, cost_summary, run_info
from wbc.campaign.line import write_line_report
from wbc.campaign.report import write_report


def _rec(k: int, host: str, pid: int, wall: float, sim: float, **extra) -> dict:
    return {"trial_id": k, "run_id": k, "wall_time_s": wall, "sim_time_s": sim,
            "worker": {"host": host, "pid": pid}, **extra}


RECORDS = [_rec(0, "a", 1, 2.0, 30.0), _rec(1, "a", 1, 4.0, 40.0), _rec(2, "a", 2, 3.0, 60.0),
           _rec(3, "b", 7, 10.0, 50.0)]


def test_the_cost_of_trials_per_host_and_worker():
    c = cost_summary(RECORDS, run_info("ray", 2, "auto"), planned=10)
    assert c["trials"] == c["timed"] == 4
    assert c["computing_total_s"] == pytest.approx(19.0)
    assert c["computing_median_s"] == pytest.approx(3.5) and c["computing_mean_s"] == pytest.approx(4.75)
    # real-time factors 15, 10, 20, 5
    assert c["real_time_factor_median"] == pytest.approx(12.5)
    assert (c["real_time_factor_min"], c["real_time_factor_max"]) == pytest.approx((5.0, 20.0))
    assert c["worker_processes"] == 3 and c["hosts"] == 2 and c["untagged"] == 0
    assert c["by_host"]["a"] == {"trials": 3, "computing_total_s": 9.0, "computing_median_s": 3.0,
                                 "real_time_factor_median": 15.0, "worker_processes": 2}
    assert c["by_host"]["b"]["real_time_factor_median"] == pytest.approx(5.0)
    assert set(c["by_worker"]) == {"a:1", "a:2", "b:7"} and c["by_worker"]["a:1"]["trials"] == 2
    assert c["remaining_trials"] == 6 and c["remaining_computing_s"] == pytest.approx(21.0)
    assert c["run"] == {"backend": "ray", "workers": 2, "address": "auto"}
    text = "\n".join(cost_lines(c))
    assert "computing time per trial median 3.50 s" in text and "19.0 s in all" in text
    assert "on 3 worker processes on 2 hosts" in text and "median 12.5x (from 5.0x to 20.0x)" in text
    assert "The 6 planned trials not yet done need about 21 s" in text
    assert "backend ray on the cluster at auto" in text
    assert "| a | 2 | 3 | 9.0 | 3.00 | 15.0 |" in text and "| b | 1 | 1 | 10.0 | 10.00 | 5.0 |" in text
    json.dumps(c, allow_nan=False)                                   # the summary stays valid JSON


def test_records_without_times_or_tags_are_counted_not_guessed():
    old = [{"trial_id": 0, "sim_time_s": 30.0, "wall_time_s": 3.0}, {"trial_id": 1, "sim_time_s": 30.0},
           {"trial_id": 2, "wall_time_s": 2.0, "worker": {"host": "h", "pid": 3}}]
    c = cost_summary(old, run_info("local", 1, None))
    assert c["timed"] == 2 and c["untagged"] == 2 and c["worker_processes"] == 1
    assert c["real_time_factor_median"] == pytest.approx(10.0)     # only the record with both times
    assert set(c["by_host"]) == {UNTAGGED, "h"}
    text = "\n".join(cost_lines(c))
    assert "(2 records without a worker tag)" in text and "backend local, 1 worker process." in text
    empty = cost_summary([], None)
    assert empty["timed"] == 0 and empty["computing_median_s"] is None and empty["computing_total_s"] == 0.0
    assert "No trial of the 0 done carries its computing time." in "\n".join(cost_lines(empty))


def _strategy_rec(k: int, **kw) -> dict:
    return _rec(k, "a", 1, 2.0 + k, 30.0, strategy="vs-fi", controller="qp", success=True, attempts=1,
                attempt_times_s=[4.0], start={"x_m": 2.0, "y_m": 0.5 * k, "heading_deg": 0.0}, **kw)


def test_the_strategy_and_line_reports_carry_the_cost_beside_their_fields(tmp_path):
    (tmp_path / "results.jsonl").write_text("".join(json.dumps(_strategy_rec(k)) + "\n" for k in range(2)))
    plan = types.SimpleNamespace(kind="grid", trials=[object()] * 3, excluded=[])
    s = write_report(tmp_path, plan, {"vision": "project", "seed": 0, "faults": None}, run=run_info("local", 2, None))
    assert s["groups"]["vs-fi/qp"]["wall_time_mean_s"] == pytest.approx(2.5)      # the existing field, unchanged
    assert s["cost"]["computing_total_s"] == pytest.approx(5.0) and s["cost"]["remaining_trials"] == 1
    assert json.loads((tmp_path / "summary.json").read_text())["cost"]["timed"] == 2
    assert "## Computing cost" in (tmp_path / "report.md").read_text()

    line = tmp_path / "line"
    line.mkdir()
    (line / "results.jsonl").write_text("".join(json.dumps(_strategy_rec(k, speed=0.1, reason=None)) + "\n"
                                                for k in range(2)))
    config = {"speeds": [0.1], "strategies": ["vs-fi"], "trials": 2, "world": "varied", "vision": "project",
              "stops": False, "seed": 0}
    s = write_line_report(line, config, run=run_info("ray", 2, "10.0.0.1:6379"))
    assert s["rows"][0]["wall_time_mean_s"] == pytest.approx(2.5)
    assert s["cost"]["real_time_factor_median"] == pytest.approx((15.0 + 10.0) / 2)
    assert "on the cluster at 10.0.0.1:6379" in (line / "report.md").read_text()


def test_the_ablation_sums_the_cost_of_its_rows(tmp_path, monkeypatch):
    import wbc.campaign.ablation as ablation

    def fake(kind, out, **kw):
        out.mkdir(parents=True, exist_ok=True)
        recs = [_strategy_rec(k) for k in range(2)]
        (out / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
        return {"planned": 3, "done": 2, "excluded": [], "config": {}, "groups": {},
                "cost": cost_summary(recs, run_info(kw["backend"], kw["workers"], kw["address"]), planned=3)}

    monkeypatch.setattr(ablation, "run_strategy_campaign", fake)
    s = ablation.run_ablation(tmp_path, rows=["nominal", "grasp"], progress=False)
    assert s["rows"]["grasp"]["cost"]["timed"] == 2
    assert s["cost"]["timed"] == 4 and s["cost"]["computing_total_s"] == pytest.approx(10.0)
    assert s["cost"]["remaining_trials"] == 2
    text = (tmp_path / "report.md").read_text()
    assert "## Computing cost, all rows" in text and "| grasp and fins | 2 | 2.50 | 5.0 | 12.5 | 1 | 1 |" in text
