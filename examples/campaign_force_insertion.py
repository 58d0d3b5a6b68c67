"""Campaign of the force insertion (issue 4, "Done when"): N seeded trials of wbc.ForceInsertion over the MuJoCo
plant, each from a rough alignment with an error drawn uniformly in a 20 mm disc in the board's plane (seeds 0..N-1).

Each trial's result is appended to a JSONL file as one line and flushed as the trial ends (seed, config, every
attempt's phases with their outcomes and times, success, the hole the plug went into, penetration); a run resumes from
that file, skipping the seeds already in it (wbc.campaign.runner.run_campaign). The summary (successes / N, success %,
successes in under 15 s of simulated time, attempts, time per attempt and per trial, wrong-hole count, deepest contact
penetration, the failures with their reasons) is printed as a markdown table and written next to the JSONL as .md and
.json. The bar of the issue: at least 95 of 100 trials succeed, each in under 15 s of simulated time.

Usage: python examples/campaign_force_insertion.py [--trials 100] [--workers 2] [--controller qp|rmrc]
                                                   [--max-offset-mm 20] [--out-dir examples/results] [--name NAME]
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import time

from wbc.campaign.runner import run_campaign
from wbc.trials.insertion_trial import InsertionTrial, summarize, summary_markdown

HERE = pathlib.Path(__file__).resolve().parent
TIME_LIMIT = 15.0       # [s] of simulated time per trial (the bar)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=100, help="seeds 0..N-1 (default 100)")
    ap.add_argument("--workers", type=int, default=min(2, len(os.sched_getaffinity(0))
                                                           if hasattr(os, "sched_getaffinity") else 1),
                    help="processes (default: 2, or the cores available)")
    ap.add_argument("--controller", choices=("qp", "rmrc"), default="qp")
    ap.add_argument("--max-offset-mm", type=float, default=20.0)
    ap.add_argument("--out-dir", type=pathlib.Path, default=HERE / "results")
    ap.add_argument("--name", default=None, help="file stem (default: campaign_force_insertion[_rmrc])")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    stem = args.name or ("campaign_force_insertion" + ("" if args.controller == "qp" else f"_{args.controller}"))
    jsonl = args.out_dir / f"{stem}.jsonl"
    trial = InsertionTrial(controller=args.controller, max_offset=args.max_offset_mm * 1e-3)
    wall = time.perf_counter()
    records = run_campaign(trial, range(args.trials), jsonl, config=trial.describe(), workers=args.workers,
                           progress=not args.no_progress, desc=f"FI {args.controller}")
    wall = time.perf_counter() - wall
    summary = summarize(records, time_limit=TIME_LIMIT)
    summary["config"] = trial.describe()
    summary["results_file"] = jsonl.name
    md = summary_markdown(summary, title=f"Force insertion campaign: {args.trials} seeded trials, "
                                         f"{args.controller.upper()} controller, alignment error up to "
                                         f"{args.max_offset_mm:g} mm")
    bar = summary["successes_within_limit"] >= 0.95 * summary["trials"]
    md += (f"\nThe issue's bar (at least 95 % of the trials succeed, each in under {TIME_LIMIT:g} s of simulated "
           f"time): {'met' if bar else 'NOT met'} ({summary['successes_within_limit']} / {summary['trials']}).\n")
    print(md)
    (args.out_dir / f"{stem}.md").write_text(md)
    (args.out_dir / f"{stem}.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(f"{len(records)} trials in {jsonl} ({wall:.1f} s of wall time this run); wrote {stem}.md and {stem}.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
