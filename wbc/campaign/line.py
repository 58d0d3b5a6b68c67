"""The moving-line campaign (issue 20): strategies against line speed.

``run_line_campaign(out, speeds=(0, 0.05, 0.1, 0.15, 0.2), strategies=("vs-fi", "vf"), trials=N)`` runs, for every
speed and strategy, ``trials`` trials from the same seeded random starts in the grid area (trial k starts from
:func:`wbc.trials.strategy_trial.sample_start` with ``numpy.random.default_rng([seed, k])`` and runs the plant with
seed ``seed + k`` at every speed and for every strategy: a paired sweep), each in the varied world drawn from its
seed unless ``world`` says otherwise, the line's ripple (and with ``stops`` its stops) drawn from the seed too.
Trial ids: ``(speed index * len(strategies) + strategy index) * trials + k``. Results go to ``results.jsonl`` (one
line per trial, flushed as it ends; ``resume`` continues), and the report (``report.md``, ``line.png``,
``summary.json``) gives per speed and strategy the successes, attempts per success, time per attempt, the plug's
offset from the hole across its axis while at the board's surface (ground truth, :class:`ContactTracking`), the
failures' reasons, and where success falls under 80 % with the reason most often given there.
"""

from __future__ import annotations

import json
import pathlib
from collections import Counter

import numpy as np

from wbc.campaign.backends import check_backend
from wbc.campaign.cost import cost_lines, cost_summary, run_info
from wbc.campaign.out_dir import prepare_out_dir
from wbc.campaign.report import summarize
from wbc.campaign.runner import load_records, markdown_table, run_campaign
from wbc.campaign.strategies import CONFIG, KEEP, RESULTS, check_campaign_dir
from wbc.errors import ConfigError
from wbc.executive import STRATEGIES
from wbc.geometry.validation import positive_int
from wbc.sim.line import MAX_LINE_SPEED
from wbc.trials.strategy_trial import run_trial, sample_start, trial_world

DEFAULT_SPEEDS = (0.0, 0.05, 0.1, 0.15, 0.2)
DEFAULT_STRATEGIES = ("vs-fi", "vf")
#: the success rate [%] under which the report says the line breaks the strategy
BREAK_PCT = 80.0


def line_plan(speeds, strategies, trials: int, seed: int) -> list[dict]:
    """The planned trials: dicts with ``trial_id``, ``speed``, ``strategy``, ``start``, ``seed``."""
    out = []
    starts = [sample_start(np.random.default_rng([seed, k])) for k in range(trials)]
    for i, v in enumerate(speeds):
        for j, s in enumerate(strategies):
            for k in range(trials):
                out.append({"trial_id": (i * len(strategies) + j) * trials + k, "speed": float(v), "strategy": s,
                            "start": list(starts[k]), "seed": seed + k})
    return out


class LineTrial:
    """Picklable ``trial_id -> record`` over a line plan."""

    def __init__(self, planned: list[dict], vision: str, controller: str, world: str, stops: bool) -> None:
        self.trials = {t["trial_id"]: t for t in planned}
        self.vision, self.controller, self.world, self.stops = vision, controller, world, stops

    def __call__(self, trial_id: int) -> dict:
        t = self.trials[int(trial_id)]
        rec = run_trial(t["strategy"], tuple(t["start"]), seed=t["seed"], vision=self.vision,
                        controller=self.controller, world=self.world, line_speed=t["speed"],
                        line_stops=self.stops and t["speed"] > 0.0)
        out = {"trial_id": t["trial_id"], "seed": t["seed"], "strategy": t["strategy"], "speed": t["speed"],
               "controller": self.controller, "vision": self.vision,
               "start": {"x_m": t["start"][0], "y_m": t["start"][1], "heading_deg": t["start"][2]}}
        out.update({k: rec[k] for k in KEEP if k in rec})
        out["line"] = rec.get("line")
        out["contact_tracking"] = rec.get("contact_tracking")
        out["attempt_outcomes"] = [a["outcome"] for a in rec["attempt_results"]]
        return out


def _speeds(speeds) -> tuple[float, ...]:
    try:
        vs = tuple(float(v) for v in speeds)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"speeds must be numbers [m/s]; got {speeds!r}") from e
    if not vs or any(not (0.0 <= v <= MAX_LINE_SPEED) for v in vs) or len(set(vs)) != len(vs):
        raise ConfigError(f"speeds must be distinct speeds in [0, {MAX_LINE_SPEED:g}] m/s; got {speeds!r}")
    return vs


def _strategies(strategies) -> tuple[str, ...]:
    ss = tuple(strategies)
    bad = [s for s in ss if s not in STRATEGIES]
    if not ss or bad or len(set(ss)) != len(ss):
        raise ConfigError(f"strategies must be distinct names of {', '.join(STRATEGIES)}; got {strategies!r}")
    return ss


def run_line_campaign(out_dir, *, speeds=DEFAULT_SPEEDS, strategies=DEFAULT_STRATEGIES, trials: int = 10,
                      stops: bool = False, world: str = "varied", vision: str = "project", controller: str = "qp",
                      seed: int = 0, workers: int = 2, resume: bool = False, backend: str = "local",
                      address: str | None = None, max_trials: int | None = None, progress: bool = True) -> dict:
    """Run (or continue) the line campaign into ``out_dir`` (module docstring); returns the report's summary.
    ``backend``, ``address``: where the trials run (:func:`wbc.campaign.runner.run_campaign`; an address is probed
    before anything is written)."""
    speeds, strategies = _speeds(speeds), _strategies(strategies)
    trials = positive_int("trials", trials)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer; got {seed!r}")
    trial_world(world, 0)
    check_backend(backend, address)
    out = prepare_out_dir(out_dir)
    config = {"kind": "line", "speeds": list(speeds), "strategies": list(strategies), "trials": trials,
              "stops": bool(stops), "world": world, "vision": vision, "seed": seed}
    check_campaign_dir(out, config, resume, controller)
    planned = line_plan(speeds, strategies, trials, seed)
    (out / CONFIG).write_text(json.dumps(config, indent=1) + "\n")
    run_campaign(LineTrial(planned, vision, controller, world, stops), [t["trial_id"] for t in planned],
                 out / RESULTS, config=config, workers=workers, progress=progress, key="trial_id",
                 max_trials=max_trials, backend=backend, address=address, desc=f"line ({controller})")
    return write_line_report(out, config, run=run_info(backend, workers, address))


def _median(xs) -> float | None:
    xs = [x for x in xs if x is not None]
    return float(np.median(xs)) if xs else None


def line_rows(records: list[dict], speeds, strategies) -> list[dict]:
    """One row per (speed, strategy) with records: SPEC 10's metrics plus the contact tracking and the reasons."""
    rows = []
    for v in speeds:
        for s in strategies:
            recs = [r for r in records if r["speed"] == v and r["strategy"] == s]
            if not recs:
                continue
            m = summarize(recs)
            track = [r.get("contact_tracking") or {} for r in recs]
            reasons = Counter(r.get("reason") for r in recs if not r.get("success"))
            rows.append({"speed": v, "strategy": s, "trials": m["trials"], "successes": m["successes"],
                         "success_pct": m["success_pct"], "attempts_per_success": m["attempts_per_success"],
                         "attempt_time_mean_s": m["attempt_time_mean_s"],
                         "tracking_median_mm": _median(t.get("median_mm") for t in track),
                         "tracking_p95_mm": _median(t.get("p95_mm") for t in track),
                         "wall_time_mean_s": m["wall_time_mean_s"],
                         "sim_time_mean_s": m["trial_time_mean_s"],
                         "reasons": reasons.most_common()})
    return rows


def break_sentences(rows: list[dict], strategies) -> list[str]:
    """Per strategy: the lowest speed where success fell under :data:`BREAK_PCT`, with the reason given most there."""
    out = []
    for s in strategies:
        rs = [r for r in rows if r["strategy"] == s]
        low = next((r for r in rs if r["success_pct"] is not None and r["success_pct"] < BREAK_PCT), None)
        if low is None:
            top = max((r["speed"] for r in rs), default=None)
            out.append(f"{s.upper()}: success stayed at or above {BREAK_PCT:g} % up to {top:g} m/s (the fastest run)."
                       if top is not None else f"{s.upper()}: no trials.")
            continue
        reason, n = low["reasons"][0] if low["reasons"] else ("-", 0)
        out.append(f"{s.upper()}: success fell under {BREAK_PCT:g} % at {low['speed']:g} m/s "
                   f"({low['successes']} of {low['trials']}); the reason given most there ({n} of "
                   f"{low['trials'] - low['successes']} failures): {reason}.")
    return out


def _plot(path: pathlib.Path, rows: list[dict], strategies) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for s in strategies:
        rs = [r for r in rows if r["strategy"] == s]
        a.plot([r["speed"] for r in rs], [r["success_pct"] for r in rs], "o-", label=s.upper())
        b.plot([r["speed"] for r in rs], [r["tracking_median_mm"] if r["tracking_median_mm"] is not None
                                          else np.nan for r in rs], "o-", label=s.upper())
    a.axhline(BREAK_PCT, color="grey", lw=0.8, ls="--")
    a.set_xlabel("line speed [m/s]")
    a.set_ylabel("success [%]")
    a.set_ylim(0, 105)
    a.legend()
    a.grid(alpha=0.3)
    b.set_xlabel("line speed [m/s]")
    b.set_ylabel("plug to hole across its axis at the surface [mm]\n(median of the trials' medians)")
    b.legend()
    b.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_line_report(out: pathlib.Path, config: dict, run: dict | None = None) -> dict:
    """Write ``report.md``, ``line.png`` and ``summary.json`` for the line campaign in ``out``; returns the summary
    (with ``cost``, the computing cost: :func:`wbc.campaign.cost.cost_summary`; ``run``: how this run ran its trials,
    :func:`wbc.campaign.cost.run_info`)."""
    records = list(load_records(out / RESULTS, "trial_id").values())
    speeds, strategies = config["speeds"], config["strategies"]
    rows = line_rows(records, speeds, strategies)
    planned = len(speeds) * len(strategies) * config["trials"]
    summary = {"kind": "line", "config": config, "planned": planned, "done": len(records), "rows": rows,
               "breaks": break_sentences(rows, strategies), "cost": cost_summary(records, run, planned=planned)}
    (out / "summary.json").write_text(json.dumps(summary, indent=1, allow_nan=False) + "\n")
    if rows:
        _plot(out / "line.png", rows, strategies)
    header = ["speed [m/s]", "strategy", "trials", "successes", "success %", "attempts per success",
              "time per attempt [s]", "plug to hole at the surface [mm] median / p95", "robot time per trial [s]",
              "computing per trial [s]"]
    table = [[f"{r['speed']:g}", r["strategy"].upper(), r["trials"], r["successes"],
              f"{r['success_pct']:.0f}",
              "-" if r["attempts_per_success"] is None else f"{r['attempts_per_success']:.2f}",
              "-" if r["attempt_time_mean_s"] is None else f"{r['attempt_time_mean_s']:.2f}",
              "-" if r["tracking_median_mm"] is None else
              f"{r['tracking_median_mm']:.1f} / {r['tracking_p95_mm']:.1f}",
              f"{r['sim_time_mean_s']:.1f}", f"{r['wall_time_mean_s']:.1f}"] for r in rows]
    lines = [f"# Moving line: {', '.join(s.upper() for s in strategies)} against the line's speed", "",
             f"{len(records)} of {planned} planned trials done; world: {config['world']}; vision: "
             f"{config['vision']}; stops: {'yes' if config['stops'] else 'no'}; seed {config['seed']}; trial k of "
             "every row starts from the same pose with the same plant seed.", "",
             markdown_table(header, table), ""]
    if rows:
        lines += ["![success and tracking against speed](line.png)", ""]
    lines += ["The plug-to-hole figure is ground truth: the plug tip's distance from the target hole's axis while the "
              "tip is within 5 mm of the board's surface (touch, search, insertion), the median over a trial's "
              "samples, then over the row's trials; it includes the spiral's own search.", "",
              "## Where it breaks", ""] + [f"- {t}" for t in summary["breaks"]] + ["", "## Failures", ""]
    for r in rows:
        for reason, n in r["reasons"]:
            lines.append(f"- {r['speed']:g} m/s, {r['strategy'].upper()}: {n} x {reason}")
    if not any(r["reasons"] for r in rows):
        lines.append("None.")
    lines.append("")
    lines += cost_lines(summary["cost"])
    (out / "report.md").write_text("\n".join(lines))
    return summary


__all__ = ["BREAK_PCT", "DEFAULT_SPEEDS", "DEFAULT_STRATEGIES", "LineTrial", "break_sentences", "line_plan",
           "line_rows", "run_line_campaign", "write_line_report"]
