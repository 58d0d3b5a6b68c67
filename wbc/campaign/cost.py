"""What a campaign's trials cost to compute, for its report: enough to size a machine or a cluster for the next one.

From the trial records (:func:`cost_summary`): the computing time per trial (``wall_time_s``, the trial's own wall
clock in its worker: median, mean and total), the real-time factor of each trial (robot time over computing time,
``sim_time_s / wall_time_s``: median, smallest and largest), and the same per host and per worker process (the
record's ``worker``: ``host`` and ``pid``, :func:`wbc.campaign.runner.worker_tag`), so that a slow machine shows.
Records without those fields (a campaign written before they existed) are counted as untimed or untagged. With the
planned number of trials, the computing time the rest of the campaign needs at the median. :func:`cost_lines` renders
it as the report's "Computing cost" section; ``run`` (:func:`run_info`) says how this run ran its trials.
"""

from __future__ import annotations

import numpy as np

from wbc.campaign.runner import markdown_table

#: the worker key of a record that carries no ``worker`` tag
UNTAGGED = "untagged"


def run_info(backend: str, workers: int, address: str | None) -> dict:
    """How a run of a campaign ran its trials: ``backend``, ``workers`` (processes, or the CPUs of the Ray instance
    the run started; unused on a joined cluster, whose CPUs decide) and ``address`` (the cluster joined, or None)."""
    return {"backend": backend, "workers": workers, "address": address}


def _num(v) -> float | None:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) else None


def _stats(xs: list[float]) -> dict:
    a = np.asarray(xs, dtype=float)
    if not a.size:
        return {"median": None, "mean": None, "min": None, "max": None, "total": 0.0}
    return {"median": float(np.median(a)), "mean": float(a.mean()), "min": float(a.min()), "max": float(a.max()),
            "total": float(a.sum())}


def _host_pid(rec: dict) -> tuple[str, str]:
    w = rec.get("worker")
    if not isinstance(w, dict) or "host" not in w:
        return UNTAGGED, UNTAGGED
    return str(w["host"]), f"{w['host']}:{w.get('pid')}"


def _group(timed: list[tuple[dict, float, float | None]]) -> dict:
    wall = _stats([w for _, w, _ in timed])
    rtf = _stats([r for _, _, r in timed if r is not None])
    return {"trials": len(timed), "computing_total_s": wall["total"], "computing_median_s": wall["median"],
            "real_time_factor_median": rtf["median"]}


def cost_summary(records: list[dict], run: dict | None = None, planned: int | None = None) -> dict:
    """The computing cost of ``records`` (module docstring): ``trials`` (all), ``timed`` (with a positive
    ``wall_time_s``), ``computing_median_s``, ``computing_mean_s``, ``computing_total_s`` [s],
    ``real_time_factor_median`` / ``_min`` / ``_max`` (robot time per unit of computing time, of the timed trials with a
    ``sim_time_s``), ``worker_processes`` and ``hosts`` (distinct, of the tagged records), ``untagged`` (records
    without a worker tag), ``by_host`` and ``by_worker`` ({name: trials, computing total and median, median real-time
    factor; by_host also its worker processes}), ``remaining_trials`` and ``remaining_computing_s`` (with ``planned``:
    the trials not yet done, at the median computing time) and ``run`` (how this run ran them, or None)."""
    timed = []
    for r in records:
        wall = _num(r.get("wall_time_s"))
        if wall is None or wall <= 0.0:
            continue
        sim = _num(r.get("sim_time_s"))
        timed.append((r, wall, None if sim is None else sim / wall))
    wall = _stats([w for _, w, _ in timed])
    rtf = _stats([x for _, _, x in timed if x is not None])
    by_host: dict[str, list] = {}
    by_worker: dict[str, list] = {}
    procs: dict[str, set] = {}
    for t in timed:
        host, proc = _host_pid(t[0])
        by_host.setdefault(host, []).append(t)
        by_worker.setdefault(proc, []).append(t)
        procs.setdefault(host, set()).add(proc)
    tagged = [_host_pid(r) for r in records if _host_pid(r)[0] != UNTAGGED]
    remaining = None if planned is None else max(int(planned) - len(records), 0)
    return {"trials": len(records), "timed": len(timed),
            "computing_median_s": wall["median"], "computing_mean_s": wall["mean"],
            "computing_total_s": wall["total"],
            "real_time_factor_median": rtf["median"], "real_time_factor_min": rtf["min"],
            "real_time_factor_max": rtf["max"],
            "worker_processes": len({p for _, p in tagged}), "hosts": len({h for h, _ in tagged}),
            "untagged": len(records) - len(tagged),
            "by_host": {h: {**_group(ts), "worker_processes": len(procs[h])} for h, ts in sorted(by_host.items())},
            "by_worker": {p: _group(ts) for p, ts in sorted(by_worker.items())},
            "remaining_trials": remaining,
            "remaining_computing_s": (None if remaining is None or wall["median"] is None
                                      else remaining * wall["median"]),
            "run": run}


def _f(v, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def _run_text(run: dict | None) -> str:
    if not run:
        return ""
    if run.get("address"):
        return f" This run: backend {run['backend']} on the cluster at {run['address']}."
    n = run.get("workers")
    what = (f"worker process{'es' if n != 1 else ''}" if run.get("backend") == "local"
            else f"CPU{'s' if n != 1 else ''} of a local Ray instance")
    return f" This run: backend {run.get('backend')}, {n} {what}."


def cost_lines(cost: dict, heading: str = "## Computing cost") -> list[str]:
    """The report's section on ``cost`` (:func:`cost_summary`): markdown lines."""
    lines = [heading, ""]
    if not cost["timed"]:
        return lines + [f"No trial of the {cost['trials']} done carries its computing time.{_run_text(cost['run'])}",
                        ""]
    procs, hosts = cost["worker_processes"], cost["hosts"]
    untagged = f" ({cost['untagged']} records without a worker tag)" if cost["untagged"] else ""
    text = (f"{cost['timed']} trials timed: computing time per trial median {_f(cost['computing_median_s'], '.2f')} "
            f"s (mean {_f(cost['computing_mean_s'], '.2f')} s), {cost['computing_total_s']:.1f} s in all "
            f"({cost['computing_total_s'] / 3600.0:.2f} h), on {procs} worker process{'es' if procs != 1 else ''} "
            f"on {hosts} host{'s' if hosts != 1 else ''}{untagged}. Real-time factor per trial (robot time / "
            f"computing time) median {_f(cost['real_time_factor_median'], '.1f')}x (from "
            f"{_f(cost['real_time_factor_min'], '.1f')}x to {_f(cost['real_time_factor_max'], '.1f')}x): a worker "
            "process runs about that many seconds of robot time per second.")
    if cost["remaining_trials"]:
        text += (f" The {cost['remaining_trials']} planned trials not yet done need about "
                 f"{_f(cost['remaining_computing_s'], '.0f')} s of computing at the median (divide by the worker "
                 "processes, one per CPU, to size a machine or cluster).")
    lines += [text + _run_text(cost["run"]), ""]
    header = ["host", "worker processes", "trials", "computing total [s]", "computing per trial, median [s]",
              "real-time factor, median"]
    rows = [[h, g["worker_processes"], g["trials"], _f(g["computing_total_s"], ".1f"),
             _f(g["computing_median_s"], ".2f"), _f(g["real_time_factor_median"], ".1f")]
            for h, g in cost["by_host"].items()]
    return lines + [markdown_table(header, rows), ""]


__all__ = ["UNTAGGED", "cost_lines", "cost_summary", "run_info"]
