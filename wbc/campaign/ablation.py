"""The ablation of issue 19: the reliability grid (VS-FI, SPEC 10) once per row of uncertainty, so that the cost of
each variation of the world and of the targeted faults shows beside the nominal world and beside the source's
figures (99 of 101 trials, 1.06 attempts per success, on the real robot).

Rows (:data:`ROWS`): the nominal world; each variation group alone (:data:`wbc.sim.world.VARIATIONS`: the board's
pose with the holes' drawing errors, the robot's calibration errors, the force model, the grasp with the fins'
friction); every variation; every variation plus the targeted faults (:class:`wbc.campaign.TargetedFaults`). Each
row is an ordinary grid campaign in its own sub-directory (``DIR/<row>/``: results.jsonl, report.md, resumable), run
with the same campaign seed, so that trial k of every row starts from the same pose with the same plant seed and, for
the rows that vary the world, the same draws of the groups they vary: a paired comparison. ``DIR/report.md`` and
``DIR/summary.json`` hold the table, and the computing cost of each row and of all rows together
(:mod:`wbc.campaign.cost`, from the rows' results).
"""

from __future__ import annotations

import json

from wbc.campaign.backends import check_backend
from wbc.campaign.cost import cost_lines, cost_summary, run_info
from wbc.campaign.out_dir import prepare_out_dir
from wbc.campaign.runner import load_records, markdown_table
from wbc.campaign.strategies import RESULTS, run_strategy_campaign
from wbc.errors import ConfigError

#: (key, label, world, faults) of each row, in the table's order
ROWS = (("nominal", "nominal world", "nominal", None),
        ("board_pose", "board pose and holes", "board_pose", None),
        ("calibration", "calibration errors", "calibration", None),
        ("force_model", "force model", "force_model", None),
        ("grasp", "grasp and fins", "grasp", None),
        ("all", "all variations", "varied", None),
        ("all_targeted", "all variations + targeted faults", "varied", "targeted"))
ROW_KEYS = tuple(r[0] for r in ROWS)
#: the source's figures on the real robot (SPEC 10's grid): successes, trials, attempts per success
SOURCE = (99, 101, 1.06)


def _rows(rows) -> list[tuple]:
    if rows is None:
        return list(ROWS)
    keys = list(rows)
    bad = [k for k in keys if k not in ROW_KEYS]
    if bad or not keys:
        raise ConfigError(f"unknown ablation rows {bad or keys!r}; valid: {', '.join(ROW_KEYS)}")
    return [r for r in ROWS if r[0] in keys]


def run_ablation(out_dir, *, rows=None, workers: int = 2, vision: str = "project", controller: str = "qp",
                 seed: int = 0, resume: bool = False, backend: str = "local", address: str | None = None,
                 max_trials: int | None = None, progress: bool = True) -> dict:
    """Run (or continue) the grid for each of ``rows`` (keys of :data:`ROWS`; None: all) into ``out_dir/<key>/``
    and write the ablation's ``report.md`` and ``summary.json`` in ``out_dir`` (with the rows run before into the
    same directory with the same vision, seed and world: ``rows`` can run them a few at a time); returns the
    summary. ``max_trials`` bounds the new trials of each row this time (a quick run; ``resume`` continues);
    ``backend``, ``address``: where the trials run (:func:`wbc.campaign.runner.run_campaign`)."""
    from wbc.campaign.faults import TargetedFaults

    chosen = {r[0] for r in _rows(rows)}
    check_backend(backend, address)
    out = prepare_out_dir(out_dir, "the ablation's results")
    results = {}
    for key, label, world, faults in ROWS:
        if key in chosen:
            f = TargetedFaults().to_dict() if faults == "targeted" else None
            summary = run_strategy_campaign("grid", out / key, workers=workers, vision=vision,
                                            controller=controller, seed=seed, faults=f, resume=resume,
                                            backend=backend, address=address, world=world, max_trials=max_trials,
                                            progress=progress)
        elif (out / key / "summary.json").exists():
            # a row run before into this directory (e.g. with --rows): its report's summary, if it is of this
            # campaign's settings
            summary = json.loads((out / key / "summary.json").read_text())
            cfg = summary.get("config", {})
            if (cfg.get("vision"), cfg.get("seed"), cfg.get("world")) != (vision, seed, world):
                continue
        else:
            continue
        results[key] = {"label": label, "world": world, "fault_mode": faults, "planned": summary["planned"],
                        "done": summary["done"], "excluded": len(summary["excluded"]),
                        **summary["groups"].get(f"vs-fi/{controller}", {}), "cost": summary.get("cost")}
    run = run_info(backend, workers, address)
    records = [r for key in results for r in load_records(out / key / RESULTS, "run_id").values()]
    summary = {"kind": "ablation", "vision": vision, "controller": controller, "seed": seed, "rows": results,
               "source": {"successes": SOURCE[0], "trials": SOURCE[1], "attempts_per_success": SOURCE[2]},
               "cost": cost_summary(records, run, planned=sum(r["planned"] for r in results.values()))}
    (out / "summary.json").write_text(json.dumps(summary, indent=1, allow_nan=False) + "\n")
    (out / "report.md").write_text(ablation_markdown(summary))
    return summary


def _fmt(v, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def ablation_markdown(summary: dict) -> str:
    """The ablation's report (markdown): one row per uncertainty, the source's figures beside them, and what failed."""
    header = ["world", "trials", "successes", "success %", "attempts per success", "time per attempt [s]",
              "silent failures", "faults hit / recovered / failed"]
    rows = []
    for r in summary["rows"].values():
        n = r.get("trials", 0)
        v = r.get("verdict") or {}
        fk = r.get("faults") or {}
        fault_cell = "-"
        if r["fault_mode"]:
            hits = sum(int(k.get("hits", 0)) for k in fk.values())
            rec = sum(int(k.get("recovered", 0)) for k in fk.values())
            fail = sum(int(k.get("failed", 0)) for k in fk.values())
            fault_cell = f"{hits} / {rec} / {fail}"
        rows.append([r["label"] + ("" if r["done"] == r["planned"] else f" ({r['done']} of {r['planned']} done)"),
                     n, r.get("successes", 0), _fmt(r.get("success_pct"), ".1f"),
                     _fmt(r.get("attempts_per_success"), ".2f"), _fmt(r.get("attempt_time_mean_s"), ".2f"),
                     v.get("silent_failures", "-"), fault_cell])
    s = summary["source"]
    rows.append(["the source, on the real robot (SPEC 10)", s["trials"], s["successes"],
                 f"{100.0 * s['successes'] / s['trials']:.1f}", f"{s['attempts_per_success']:.2f}", "-", "-", "-"])
    lines = ["# Ablation: what each uncertainty costs (reliability grid, VS-FI)", "",
             f"Vision: {summary['vision']}; controller: {summary['controller']}; campaign seed {summary['seed']}. "
             "Each row is the grid run with only that uncertainty on (trial k of every row: the same start and plant "
             "seed); its own report is in the row's directory.", "", markdown_table(header, rows), ""]
    lines += ["## What failed", ""]
    any_fail = False
    for r in summary["rows"].values():
        for f in r.get("failures", []):
            any_fail = True
            st = f["start"]
            lines.append(f"- {r['label']}: trial {f['trial_id']} from ({st['x_m']:.2f} m, {st['y_m']:.2f} m, "
                         f"{st['heading_deg']:.0f} deg): {f['reason']}")
    if not any_fail:
        lines.append("Nothing.")
    lines.append("")
    if "cost" in summary:
        lines += cost_lines(summary["cost"], "## Computing cost, all rows")
        header = ["world", "trials timed", "computing per trial, median [s]", "computing total [s]",
                  "real-time factor, median", "worker processes", "hosts"]
        crow = [[r["label"], c["timed"], _fmt(c["computing_median_s"], ".2f"), f"{c['computing_total_s']:.1f}",
                 _fmt(c["real_time_factor_median"], ".1f"), c["worker_processes"], c["hosts"]]
                for r in summary["rows"].values() if (c := r.get("cost"))]
        if crow:
            lines += ["Per row:", "", markdown_table(header, crow), ""]
    return "\n".join(lines)


__all__ = ["ROWS", "ROW_KEYS", "SOURCE", "ablation_markdown", "run_ablation"]
