"""The moving-line campaign (issue 20): a short real sweep through the CLI (results, report, figure, resume), and
bad input refused before any trial with a message naming the valid choices."""

from __future__ import annotations

import json

import pytest

from wbc.campaign.line import break_sentences, line_plan, run_line_campaign
from wbc.cli import main
from wbc.errors import ConfigError


def test_the_plan_pairs_starts_and_seeds_across_speeds_and_strategies():
    p = line_plan((0.0, 0.1), ("vs-fi", "vf"), trials=3, seed=5)
    assert len(p) == 12 and sorted(t["trial_id"] for t in p) == list(range(12))
    by = {(t["speed"], t["strategy"], t["seed"]): t["start"] for t in p}
    for k in range(3):
        starts = {tuple(by[(v, s, 5 + k)]) for v in (0.0, 0.1) for s in ("vs-fi", "vf")}
        assert len(starts) == 1                                 # trial k: one start, one plant seed, every row


@pytest.mark.parametrize("kwargs,match", [
    ({"speeds": (0.0, 0.3)}, "speeds must be distinct speeds in \\[0, 0.25\\]"),
    ({"speeds": (0.1, 0.1)}, "distinct"),
    ({"strategies": ("vs-fi", "fast")}, "vs, fi, vs-fi, vf"),
    ({"trials": 0}, "trials"),
])
def test_bad_input_is_refused_before_any_trial(tmp_path, kwargs, match):
    with pytest.raises(ConfigError, match=match):
        run_line_campaign(tmp_path / "out", **kwargs)
    assert not (tmp_path / "out" / "results.jsonl").exists()


def test_the_cli_checks_the_line_options(capsys, tmp_path):
    assert main(["campaign", "line", "--out", str(tmp_path / "a"), "--speeds", "0,fast"]) == 2
    assert "--speeds must be comma-separated" in capsys.readouterr().err
    assert main(["campaign", "grid", "--out", str(tmp_path / "b"), "--speeds", "0.1"]) == 2
    assert "line campaign only" in capsys.readouterr().err
    assert main(["run", "--line-stops"]) == 2
    assert "line_stops needs a moving line" in capsys.readouterr().err
    assert main(["run", "--line-speed", "0.4"]) == 2
    assert "line_speed must be a speed in [0, 0.25]" in capsys.readouterr().err


def test_where_it_breaks_is_said_with_the_reason():
    rows = [{"speed": 0.0, "strategy": "vf", "trials": 10, "successes": 10, "success_pct": 100.0,
             "reasons": []},
            {"speed": 0.1, "strategy": "vf", "trials": 10, "successes": 6, "success_pct": 60.0,
             "reasons": [("the tracker lost the board", 3), ("hole not found", 1)]}]
    (s,) = break_sentences(rows, ["vf"])
    assert "fell under 80 % at 0.1 m/s (6 of 10)" in s and "(3 of 4 failures): the tracker lost the board" in s
    (s,) = break_sentences(rows[:1], ["vf"])
    assert "stayed at or above 80 % up to 0 m/s" in s


@pytest.mark.slow
def test_a_short_sweep_writes_results_report_and_figure(tmp_path, capsys):
    out = tmp_path / "line"
    argv = ["campaign", "line", "--out", str(out), "--speeds", "0,0.1", "--strategies", "vs-fi", "--trials", "1",
            "--workers", "2", "--json"]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["planned"] == 2 and summary["done"] == 2
    rows = {r["speed"]: r for r in summary["rows"]}
    assert set(rows) == {0.0, 0.1} and all(r["trials"] == 1 for r in rows.values())
    recs = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    line = {r["speed"]: r for r in recs}
    assert line[0.0]["line"] is None                            # the still board has no line
    assert line[0.1]["line"]["speed"] == pytest.approx(0.1) and line[0.1]["line"]["stops"] == []
    for r in recs:                                               # every failure says why; a success is the truth's
        assert (r["hole"] == "target" and r["reason"] is None) if r["success"] else bool(r["reason"])
    report = (out / "report.md").read_text()
    assert "## Where it breaks" in report and (out / "line.png").stat().st_size > 10_000
    # the same campaign again without --resume is refused; with it, nothing is rerun
    assert main(argv) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(argv + ["--resume"]) == 0
    assert len((out / "results.jsonl").read_text().splitlines()) == 2
