"""The strategy campaigns (SPEC 10): plan the trials, run them on a local pool or Ray with one JSON line per trial
appended and flushed as it ends, resume from that file, and write the report.

A campaign lives in a directory: ``campaign.json`` (its configuration: kind, trials, vision, seed, faults),
``results.jsonl`` (one record per trial, keyed by ``run_id`` = controller index * 1e6 + ``trial_id``, so that the QP
and the RMRC controller can run the same campaign into one directory and the report compares them), ``report.md``
and its figures. Starting into a directory that holds another configuration is refused; starting into one that
holds this configuration's results needs ``resume=True`` (nothing a user ran is overwritten). A torn last line (a
process killed while writing) is detected and that trial run again (:func:`wbc.campaign.runner.run_campaign`).
"""

from __future__ import annotations

import json
import pathlib

from wbc.campaign.backends import check_backend
from wbc.campaign.cost import run_info
from wbc.campaign.out_dir import prepare_out_dir
from wbc.campaign.plan import KINDS, CampaignPlan, plan
from wbc.campaign.runner import run_campaign
from wbc.errors import ConfigError
from wbc.trials.insertion_trial import CONTROLLERS
from wbc.trials.strategy_trial import WORLDS, run_trial, trial_world

RESULTS = "results.jsonl"
CONFIG = "campaign.json"
RUN_ID_STRIDE = 1_000_000
#: what a campaign record keeps of a trial's record (the events' text and the search's internals are left out)
KEEP = ("success", "attempts", "sim_time_s", "attempt_times_s", "hole", "reason", "wall_time_s",
        "plug_held_by_gripper", "truth", "attempt_results", "faults", "robot_hole", "robot_claimed_success",
        "hole_judgement", "contacts_after_retention", "arm_board_contacts", "plug_contacts_max", "retained_drift_m",
        "world",
        "force_model", "clutter", "arm_obstacle_contacts")


def run_id(controller: str, trial_id: int) -> int:
    return CONTROLLERS.index(controller) * RUN_ID_STRIDE + int(trial_id)


class StrategyTrial:
    """Picklable ``run_id -> record`` over a :class:`CampaignPlan` (the worker processes rebuild their models)."""

    def __init__(self, plan_: CampaignPlan, vision: str, controller: str, faults: dict | None = None,
                 world: str = "varied", clutter: bool = False) -> None:
        self.trials = plan_.by_id()
        self.vision, self.controller, self.faults, self.world = vision, controller, faults, world
        self.clutter = bool(clutter)

    def __call__(self, rid: int) -> dict:
        t = self.trials[rid % RUN_ID_STRIDE]
        rec = run_trial(t.strategy, t.start, seed=t.seed, vision=self.vision, controller=self.controller,
                        faults=self.faults, world=self.world, clutter=self.clutter)
        out = {"trial_id": t.trial_id, "seed": t.seed, "strategy": t.strategy, "controller": self.controller,
               "vision": self.vision, "start": {"x_m": t.start[0], "y_m": t.start[1], "heading_deg": t.start[2]}}
        out.update({k: rec[k] for k in KEEP if k in rec})
        out["attempt_outcomes"] = [a["outcome"] for a in rec["attempt_results"]]
        return out


def check_campaign_dir(out: pathlib.Path, config: dict, resume: bool, controller: str) -> None:
    """Refuse a directory holding another campaign's configuration, or this one's results without ``resume``."""
    cfg_path = out / CONFIG
    results = out / RESULTS
    if cfg_path.exists():
        held = json.loads(cfg_path.read_text())
        if held != config:
            diff = sorted(k for k in set(held) | set(config) if held.get(k) != config.get(k))
            raise ConfigError(f"{out} holds a campaign with another configuration (differs in {', '.join(diff)}: "
                              f"{', '.join(f'{k}={held.get(k)!r}' for k in diff)}); choose another --out directory")
        if results.exists() and results.stat().st_size > 0 and not resume:
            ran = {json.loads(line).get("controller") for line in results.read_text().splitlines()
                   if line.strip().startswith("{") and line.strip().endswith("}")}
            if controller in ran:
                raise ConfigError(f"{out} already holds results of this campaign with the {controller} controller: "
                                  "pass --resume to continue it, or choose another --out directory")
    elif results.exists() and results.stat().st_size > 0:
        raise ConfigError(f"{out} holds {RESULTS} but no {CONFIG}: not a campaign directory this can resume")


def run_strategy_campaign(kind: str, out_dir, *, trials: int = 30, max_trials: int | None = None, workers: int = 2,
                          vision: str = "project", controller: str = "qp", seed: int = 0, faults: dict | None = None,
                          world: str = "varied",
                          resume: bool = False, backend: str = "local", address: str | None = None,
                          progress: bool = True, clutter: bool = False) -> dict:
    """Run (or continue) the ``kind`` campaign ("compare" or "grid") into ``out_dir`` and write its report;
    returns the report's summary (see the module docstring and :mod:`wbc.campaign.plan`). ``faults``: the fault
    rates (:class:`wbc.campaign.faults.FaultRates` as a dict; None: no faults). ``world``: "varied" (each trial's
    world drawn from its seed), "nominal", or variation groups (the ablation's rows;
    :func:`wbc.trials.strategy_trial.trial_world`), kept in the configuration. ``backend``, ``address``: where the
    trials run (:func:`wbc.campaign.runner.run_campaign`; an address is probed before anything is written), kept
    out of the configuration (a campaign may resume on another backend) and stated in the report's cost section."""
    from wbc.campaign.report import write_report

    if kind not in KINDS:
        raise ConfigError(f"unknown campaign {kind!r}; valid: {', '.join(KINDS)}")
    if controller not in CONTROLLERS:
        raise ConfigError(f"unknown controller {controller!r}; valid: {', '.join(CONTROLLERS)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer; got {seed!r}")
    if not isinstance(world, str):
        raise ConfigError(f"a campaign's world is a name ({', '.join(WORLDS)} or variation groups); got {world!r}")
    if not isinstance(clutter, bool):
        raise ConfigError(f"clutter must be True or False; got {clutter!r}")
    if clutter and controller != "qp":
        raise ConfigError(f"a cluttered campaign needs the QP controller (its collision rows); got {controller!r}")
    trial_world(world, 0)          # a clear error for a name that is neither, before anything is written
    check_backend(backend, address)
    out = prepare_out_dir(out_dir)
    config = {"kind": kind, "trials": int(trials) if kind == "compare" else None, "vision": vision, "seed": seed,
              "faults": faults or None, "world": world}
    if clutter:
        config["clutter"] = True
    check_campaign_dir(out, config, resume, controller)
    p = plan(kind, trials=trials, seed=seed)
    (out / CONFIG).write_text(json.dumps(config, indent=1) + "\n")
    (out / "plan.json").write_text(json.dumps({"trials": [t.to_dict() for t in p.trials],
                                               "excluded": list(p.excluded)}, indent=1) + "\n")
    fn = StrategyTrial(p, vision, controller, faults, world, clutter)
    ids = [run_id(controller, t.trial_id) for t in p.trials]
    run_campaign(fn, ids, out / RESULTS, config=config, workers=workers, progress=progress, key="run_id",
                 max_trials=max_trials, backend=backend, address=address, desc=f"{kind} ({controller})")
    return write_report(out, p, config, run=run_info(backend, workers, address))


__all__ = ["CONFIG", "RESULTS", "StrategyTrial", "check_campaign_dir", "run_id", "run_strategy_campaign"]
