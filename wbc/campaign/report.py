"""A strategy campaign's report: SPEC 10's metrics per strategy and controller, the faults injected and recovered, a
map of success by start pose and the time distributions, written to ``report.md`` beside the results.

Metrics (per strategy and controller): trials, successes, success %, failed attempts (attempts that did not end in
a passed check, plus one for a trial that failed with none), time per attempt, per trial and per successful trial
(mean and standard deviation, robot time [s]; attempts timed from the end of the rough base move and the arm's
deployment), mean attempts per successful trial. Standard deviations are population ones (numpy's default).

The robot's own verdict (:func:`verdict_counts`): how often the hole the robot named by vision (``robot_hole``)
agrees with the ground truth's ``hole``, how often it could not tell, and the silent failures: trials whose
executive claimed success (``robot_claimed_success``) while the plug is not in the target hole.

The computing cost (:mod:`wbc.campaign.cost`, the summary's ``cost``): computing time per trial, real-time factor,
per host and worker process, and how this run ran its trials.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np

from wbc.campaign.cost import cost_lines, cost_summary
from wbc.campaign.faults import FAULTS
from wbc.campaign.runner import load_records, markdown_table

#: the per-kind fault counts of a record's ``faults`` that the report sums
FAULT_COUNTS = ("injected", "hits", "recovered", "missed", "failed", "extra_attempts", "lost_s")


def _ms(xs) -> tuple[float | None, float | None]:
    a = np.asarray(list(xs), dtype=float)
    return (float(a.mean()), float(a.std())) if a.size else (None, None)


def verdict_counts(records: list[dict]) -> dict:
    """The robot's verdict against the truth over ``records``: ``judged`` (records carrying ``robot_hole``),
    ``agree`` (robot_hole == hole, both named), ``disagree`` (both named, different), ``robot_unsure`` (robot_hole
    None, the plug in a hole), ``no_hole`` (neither names a hole), ``robot_only`` (the robot names a hole, the truth
    none), ``silent_failures`` (the robot claimed success, the plug not in the target hole) and their
    ``silent`` list (trial id, hole, robot_hole)."""
    out = {"judged": 0, "agree": 0, "disagree": 0, "robot_unsure": 0, "no_hole": 0, "robot_only": 0,
           "silent_failures": 0, "silent": []}
    for r in records:
        if "robot_hole" in r:
            out["judged"] += 1
            rh, h = r.get("robot_hole"), r.get("hole")
            key = ("agree" if rh == h else "disagree") if rh and h else (
                "robot_unsure" if h else ("robot_only" if rh else "no_hole"))
            out[key] += 1
        if r.get("robot_claimed_success") and r.get("hole") != "target":
            out["silent_failures"] += 1
            out["silent"].append({"trial_id": r.get("trial_id"), "hole": r.get("hole"),
                                  "robot_hole": r.get("robot_hole")})
    return out


def summarize(records: list[dict]) -> dict:
    """SPEC 10's metrics of ``records`` (one group), with the robot's verdict (:func:`verdict_counts`)."""
    ok = [r for r in records if r.get("success")]
    attempt_times = [t for r in records for t in r.get("attempt_times_s", [])]
    failed_attempts = sum(max(r.get("attempts", 0) - (1 if r.get("success") else 0), 0 if r.get("success") else 1)
                          for r in records)
    counts = {k: {f: 0 for f in FAULTS} for k in FAULT_COUNTS}
    for r in records:
        fl = r.get("faults") or {}
        for k in FAULT_COUNTS:
            for f in FAULTS:
                counts[k][f] += (fl.get(k) or {}).get(f, 0)
    injected, recovered = counts["injected"], counts["recovered"]
    m_att, s_att = _ms(attempt_times)
    m_tr, s_tr = _ms(r["sim_time_s"] for r in records)
    m_ok, s_ok = _ms(r["sim_time_s"] for r in ok)
    return {"trials": len(records), "successes": len(ok),
            "success_pct": 100.0 * len(ok) / len(records) if records else None,
            "failed_attempts": failed_attempts,
            "attempts_per_success": float(np.mean([r["attempts"] for r in ok])) if ok else None,
            "attempt_time_mean_s": m_att, "attempt_time_std_s": s_att,
            "trial_time_mean_s": m_tr, "trial_time_std_s": s_tr,
            "success_time_mean_s": m_ok, "success_time_std_s": s_ok,
            "wall_time_mean_s": float(np.mean([r.get("wall_time_s", 0.0) for r in records])) if records else None,
            "faults_injected": injected, "faults_recovered": recovered, "verdict": verdict_counts(records),
            "faults": {f: {k: counts[k][f] for k in FAULT_COUNTS} for f in FAULTS},
            "arm_board_contact_trials": sum(1 for r in records if (r.get("arm_board_contacts") or 0) > 0),
            "arm_obstacle_contact_trials": sum(1 for r in records if (r.get("arm_obstacle_contacts") or 0) > 0),
            "arm_obstacle_contacts": sum(int(r.get("arm_obstacle_contacts") or 0) for r in records),
            "contact_after_retention_trials": sum(1 for r in records
                                                  if (r.get("contacts_after_retention") or 0) > 0),
            "failures": [{"trial_id": r["trial_id"], "start": r["start"], "reason": r.get("reason")}
                         for r in records if not r.get("success")]}


def _f(v, fmt=".2f") -> str:
    return "-" if v is None else format(v, fmt)


def groups(records: list[dict]) -> dict[tuple[str, str], list[dict]]:
    out: dict[tuple[str, str], list[dict]] = {}
    for r in sorted(records, key=lambda r: (r["strategy"], r["controller"], r["trial_id"])):
        out.setdefault((r["strategy"], r["controller"]), []).append(r)
    return out


def _spread(heading_deg: float) -> float:
    return 0.07 * heading_deg / 30.0


def _map(path: pathlib.Path, records: list[dict], excluded: list[dict], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = sorted({(r["strategy"], r["controller"]) for r in records})
    fig, axes = plt.subplots(1, max(1, len(keys)), figsize=(5.2 * max(1, len(keys)), 5.2), squeeze=False,
                             constrained_layout=True)
    for ax, key in zip(axes[0], keys or [("", "")], strict=False):
        for r in records:
            if (r["strategy"], r["controller"]) != key:
                continue
            s = r["start"]
            h = np.radians(s["heading_deg"])
            # the robot faces the board (up the plot) at heading 0; y to the robot's left is plotted leftwards
            dx, dy = -0.16 * np.sin(h), 0.16 * np.cos(h)
            color = "tab:green" if r.get("success") else "tab:red"
            # the five headings of a grid position side by side (0.07 m per 30 deg), so that each shows
            ax.arrow(-s["y_m"] + _spread(s["heading_deg"]), -s["x_m"], dx, dy, width=0.012, head_width=0.05,
                     color=color, alpha=0.85, length_includes_head=True)
        for e in excluded:
            x, y, h = e["start"]
            ax.plot(-y + _spread(h), -x, "x", color="0.55", ms=4)
        ax.plot([-0.4, 0.4], [0.0, 0.0], color="k", lw=4)
        ax.text(0.0, 0.08, "board", ha="center", fontsize=8)
        ax.set_aspect("equal")
        ax.set_xlim(-2.6, 2.6)
        ax.set_ylim(-2.9, 0.3)
        ax.set_xlabel("to the side [m] (the robot's left is left)")
        ax.set_ylabel("in front of the board [m]")
        ok = sum(1 for r in records if (r["strategy"], r["controller"]) == key and r.get("success"))
        n = sum(1 for r in records if (r["strategy"], r["controller"]) == key)
        ax.set_title(f"{key[0].upper()} ({key[1]}): {ok} / {n}; green success, red failure, x left out;\n"
                     "arrows: the start heading (the five headings of a position side by side)", fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _times(path: pathlib.Path, records: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a0, a1) = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for key, rs in groups(records).items():
        label = f"{key[0].upper()} ({key[1]})"
        att = [t for r in rs for t in r.get("attempt_times_s", [])]
        if att:
            a0.hist(att, bins=np.arange(0.0, max(att) + 1.0, 0.5), alpha=0.5, label=label)
        a1.hist([r["sim_time_s"] for r in rs], bins=20, alpha=0.5, label=label)
    a0.set_xlabel("time per attempt [s] (robot time, from the end of the deployment)")
    a1.set_xlabel("time per trial [s] (robot time, search to back-away)")
    for a in (a0, a1):
        a.set_ylabel("count")
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_report(out: pathlib.Path, plan, config: dict, run: dict | None = None) -> dict:
    """Write ``report.md``, ``success_map.png``, ``times.png`` and ``summary.json`` for the campaign in ``out``;
    returns the summary ({"groups": {"strategy/controller": metrics}, "excluded": [...], "done": n, "planned": n,
    "cost": the computing cost, :func:`wbc.campaign.cost.cost_summary`}); ``run``: how this run ran its trials
    (:func:`wbc.campaign.cost.run_info`)."""
    records = list(load_records(out / "results.jsonl", "run_id").values())
    excluded = list(plan.excluded)
    # the planned trials of every controller that ran into the directory
    controllers = max(len({r.get("controller") for r in records}), 1)
    summary = {"kind": plan.kind, "config": config, "planned": len(plan.trials), "done": len(records),
               "groups": {f"{k[0]}/{k[1]}": summarize(v) for k, v in groups(records).items()},
               "excluded": excluded,
               "cost": cost_summary(records, run, planned=controllers * len(plan.trials))}
    (out / "summary.json").write_text(json.dumps(summary, indent=1, allow_nan=False) + "\n")
    title = ("Strategy comparison (SPEC 10)" if plan.kind == "compare" else "Reliability grid, VS-FI (SPEC 10)")
    if records:
        _map(out / "success_map.png", records, excluded, title)
        _times(out / "times.png", records)
    faults = config.get("faults")
    lines = [f"# {title}", "",
             f"{len(records)} of {len(plan.trials)} planned trials done; vision: {config['vision']}; seed "
             f"{config['seed']}; faults: {'none' if not faults else json.dumps(faults)}.", ""]
    header = ["strategy", "controller", "trials", "successes", "success %", "failed attempts",
              "attempts per success", "time per attempt [s] mean / std", "time per trial [s] mean / std",
              "time per successful trial [s] mean / std"]
    rows = []
    for name, m in summary["groups"].items():
        s, c = name.split("/")
        rows.append([s.upper(), c, m["trials"], m["successes"], _f(m["success_pct"], ".1f"), m["failed_attempts"],
                     _f(m["attempts_per_success"]), f"{_f(m['attempt_time_mean_s'])} / {_f(m['attempt_time_std_s'])}",
                     f"{_f(m['trial_time_mean_s'], '.1f')} / {_f(m['trial_time_std_s'], '.1f')}",
                     f"{_f(m['success_time_mean_s'], '.1f')} / {_f(m['success_time_std_s'], '.1f')}"])
    lines += [markdown_table(header, rows), ""]
    if records:
        lines += ["![success by start pose](success_map.png)", "", "![time distributions](times.png)", ""]
    if faults:
        lines += ["## Faults", ""] + fault_table_lines(summary["groups"]) + [
            "Counted from what happened (`wbc.campaign.fault_outcome`): a fault *hit* when its window overlapped a "
            "skill that reads the faulted input, else it *missed*; a hit was *recovered* when the robot's log shows "
            "the skill held, retried or resumed and the trial went on, *failed* when it cost the trial (or the robot "
            "claimed a success the truth denies). Cost of the recovered hits: extra attempts, and robot time lost "
            "(from the fault to the skill's resumption, or a failed attempt's time).", ""]
    vh = ["strategy", "controller", "judged", "robot_hole = hole", "robot_hole != hole", "robot cannot tell",
          "no hole (both)", "silent failures"]
    vrows = [[n.split("/")[0].upper(), n.split("/")[1]] +
             [m["verdict"][k] for k in ("judged", "agree", "disagree", "robot_unsure", "no_hole", "silent_failures")]
             for n, m in summary["groups"].items()]
    lines += ["## The robot's own verdict", "", markdown_table(vh, vrows), "",
              "The robot names the hole by vision after a passed check (the wrist tag against the board tag and the "
              "board's drawing); a silent failure is a trial whose executive claimed success while the plug is not in "
              "the target hole (ground truth).", ""]
    silent = [(n, s_) for n, m in summary["groups"].items() for s_ in m["verdict"]["silent"]]
    if silent:
        lines += [f"- silent failure, {n}: trial {s_['trial_id']}: plug in the {s_['hole']} hole, the robot saw "
                  f"{s_['robot_hole']}" for n, s_ in silent] + [""]
    fails = [(n, f) for n, m in summary["groups"].items() for f in m["failures"]]
    lines += ["## Contacts", ""]
    lines += [f"- {n.split('/')[0].upper()} ({n.split('/')[1]}): {m['arm_board_contact_trials']} of {m['trials']} "
              f"trials with the arm or gripper touching the board; {m['contact_after_retention_trials']} with the "
              "robot touching the board after the plug was retained" for n, m in summary["groups"].items()]
    if config.get("clutter"):
        lines += [f"- {n.split('/')[0].upper()} ({n.split('/')[1]}): {m['arm_obstacle_contact_trials']} of "
                  f"{m['trials']} trials with the arm or gripper touching an obstacle (the board's parts or the "
                  f"pillar; {m['arm_obstacle_contacts']} control periods in all)" for n, m in summary["groups"].items()]
    lines += ["", "The verdict is taken with the board's contacts on throughout (the retained plug stays in contact "
              "with its hole; the arm's later moves could still knock it).", ""]
    lines += ["## Failures", ""]
    lines += [f"- {n}: trial {f['trial_id']} from ({f['start']['x_m']:.2f} m, {f['start']['y_m']:.2f} m, "
              f"{f['start']['heading_deg']:.0f} deg): {f['reason']}" for n, f in fails] or ["None."]
    lines.append("")
    lines += cost_lines(summary["cost"])
    if excluded:
        lines += ["## Starts left out", ""]
        lines += [f"- ({e['start'][0]:g} m, {e['start'][1]:g} m, {e['start'][2]:g} deg): {e['reason']}"
                  for e in excluded]
        lines.append("")
    (out / "report.md").write_text("\n".join(lines))
    return summary


def fault_table_lines(groups_: dict) -> list[str]:
    """The per-kind fault table of each group (markdown lines): injected, hits, recovered, missed, failed, extra
    attempts, robot time lost [s]."""
    header = ["strategy", "controller", "fault", "injected", "hits", "recovered", "missed", "failed",
              "extra attempts", "time lost [s]"]
    rows = []
    for name, m in groups_.items():
        s, c = name.split("/")
        for f in FAULTS:
            k = m["faults"][f]
            if k["injected"]:
                rows.append([s.upper(), c, f, k["injected"], k["hits"], k["recovered"], k["missed"], k["failed"],
                             k["extra_attempts"], f"{k['lost_s']:.2f}"])
    return [markdown_table(header, rows) if rows else "No fault was injected.", ""]


__all__ = ["FAULT_COUNTS", "fault_table_lines", "groups", "summarize", "verdict_counts", "write_report"]
