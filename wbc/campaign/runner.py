"""Seeded campaigns: run a trial function over many seeds, one JSON line per trial appended to a results file and
flushed as the trial ends, resuming from that file (DESIGN: results and campaigns).

:func:`run_campaign` takes any picklable ``trial(seed) -> dict`` (the dict is the trial's record; the runner adds
``"seed"`` and the campaign's ``"config"``), a list of seeds and a JSONL path. Seeds already in the file (with the
same config) are skipped, so an interrupted campaign resumes where it stopped; a file holding records of another
config is refused (:class:`wbc.ConfigError`) rather than mixed. A torn last line (a crash while writing) is ignored
and its seed run again. ``workers`` > 1 runs trials in a process pool, or as Ray tasks with ``backend="ray"``, on a
local Ray instance or on the existing cluster at ``address`` (:mod:`wbc.campaign.backends`; each worker process
builds its own models; records are written by the parent in the order trials finish, each trial once, so the file
is the same whichever backend ran it, but for each record's ``worker``: the ``host`` name and ``pid`` of the process
that ran it, which the reports group the computing cost by); a tqdm bar shows progress.

:func:`load_records` reads a results file (the last record of a seed wins); :func:`markdown_table` renders rows.
The force-insertion campaign's summary lives with its trial (:func:`wbc.trials.insertion_trial.summarize`).
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import socket
from collections.abc import Callable, Iterable, Sequence

from wbc.campaign.backends import check_backend, run_tasks
from wbc.campaign.out_dir import prepare_out_dir
from wbc.errors import ConfigError


def _jsonable(x):
    """A JSON-safe copy: NaN and infinities become None, tuples lists, numpy scalars floats."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, bool) or x is None or isinstance(x, str):
        return x
    if isinstance(x, int):
        return int(x)
    try:
        f = float(x)
    except (TypeError, ValueError):
        return str(x)
    if hasattr(x, "dtype") and x.dtype.kind in "iu":
        return int(x)
    return f if math.isfinite(f) else None


def load_records(path: str | os.PathLike, key: str = "seed") -> dict[int, dict]:
    """{record[key]: record} of a JSONL results file (missing file: empty); unparsable lines (a torn write) are
    skipped."""
    p = pathlib.Path(path)
    out: dict[int, dict] = {}
    if not p.exists():
        return out
    for line in p.read_text().splitlines():
        line = line.strip()
        if not line:
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(rec, dict) and isinstance(rec.get(key), int) and not isinstance(rec.get(key), bool):
            out[rec[key]] = rec
    return out


def worker_tag() -> dict:
    """``{"host": ..., "pid": ...}`` of this process: which worker ran a trial (kept in its record as ``worker``)."""
    return {"host": socket.gethostname(), "pid": os.getpid()}


class _Trial:
    """Picklable wrapper: runs the trial in the worker and returns (seed, record), the record tagged with the worker
    that ran it (:func:`worker_tag`) unless the trial set ``worker`` itself."""

    def __init__(self, trial: Callable[[int], dict]) -> None:
        self.trial = trial

    def __call__(self, seed: int) -> tuple[int, dict]:
        rec = dict(self.trial(seed))
        rec.setdefault("worker", worker_tag())
        return seed, rec


def run_campaign(trial: Callable[[int], dict], seeds: Iterable[int], path: str | os.PathLike, *,
                 config: dict | None = None, workers: int = 1, progress: bool = True,
                 desc: str = "trials", key: str = "seed", max_trials: int | None = None,
                 backend: str = "local", address: str | None = None) -> list[dict]:
    """Run ``trial`` for every seed not yet in ``path`` and return the records of all ``seeds`` that are done (in
    seed order) (see the module docstring). ``config``: JSON-able description stored in every record and compared on
    resume; ``workers``: processes (1: in this process); ``key``: the record field the seeds go in (e.g.
    "trial_id" when the trial function maps an id to its own seed); ``max_trials``: run at most that many new
    trials this time (a quick run; the rest stay to do); ``backend``: "local" (a process pool) or "ray"
    (:mod:`wbc.campaign.backends`); ``address``: with "ray", the existing cluster to join (``"auto"``,
    ``HOST:PORT`` or ``ray://HOST:PORT``; None: a local Ray instance). The progress bar counts trials done and
    successes so far (records whose ``success`` is true) and estimates the time left."""
    seeds = [int(s) for s in seeds]
    if len(set(seeds)) != len(seeds):
        raise ConfigError("campaign seeds must be distinct")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers must be a positive integer; got {workers!r}")
    if max_trials is not None and (isinstance(max_trials, bool) or not isinstance(max_trials, int)
                                   or max_trials < 1):
        raise ConfigError(f"max_trials must be a positive integer or None; got {max_trials!r}")
    check_backend(backend, address, probe=False)
    cfg = _jsonable(config or {})
    p = pathlib.Path(path)
    if p.is_dir():
        raise ConfigError(f"the results file {p} is a directory; give a file path (e.g. {p / 'results.jsonl'})")
    prepare_out_dir(p.parent, "the results file")
    done = load_records(p, key)
    for seed, rec in done.items():
        if seed in seeds and rec.get("config") != cfg:
            raise ConfigError(f"{p} holds {key} {seed} run with another config; use another results file (or delete "
                              f"it) to run this one. file: {rec.get('config')!r}; now: {cfg!r}")
    todo = [s for s in seeds if s not in done]
    if max_trials is not None:
        todo = todo[:max_trials]
    if p.exists() and p.stat().st_size > 0:
        with open(p, "rb") as f:
            f.seek(-1, os.SEEK_END)
            torn = f.read(1) != b"\n"
        if torn:
            with open(p, "a") as f:
                f.write("\n")
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(todo) + sum(1 for s in seeds if s in done), initial=sum(1 for s in seeds if s in done),
                   desc=desc, unit="trial", dynamic_ncols=True)
    successes = sum(1 for s in seeds if s in done and done[s].get("success") is True)
    if bar is not None:
        bar.set_postfix(successes=successes)
    runner = _Trial(trial)
    try:
        with open(p, "a") as f:
            def write(seed: int, rec: dict) -> None:
                nonlocal successes
                rec = _jsonable(dict(rec))
                rec[key] = seed
                rec["config"] = cfg
                f.write(json.dumps(rec, allow_nan=False) + "\n")
                f.flush()
                os.fsync(f.fileno())
                done[seed] = rec
                successes += rec.get("success") is True
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(successes=successes)

            for _, (seed, rec) in run_tasks(runner, todo, backend=backend, workers=workers, address=address):
                write(seed, rec)
    finally:
        if bar is not None:
            bar.close()
    return [done[s] for s in seeds if s in done]


def markdown_table(header: Sequence[str], rows: Sequence[Sequence]) -> str:
    """A GitHub markdown table."""
    def cell(v) -> str:
        if isinstance(v, float):
            return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.0f}"
        return str(v)

    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
    return "\n".join(lines)
