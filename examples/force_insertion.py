"""One force insertion (SPEC 8 "FI", issue 4 item 6) over the MuJoCo plant, and its force trace (SPEC 10's figure).

The base is parked in front of the task board, the arm deploys (a joint-pose move), and the rough alignment is the true
pose of the target hole plus a seeded error of up to 20 mm in the board's plane (the stand-alone force insertion; the
whole trials of `wbc run` align by vision). Then the constrained moves of wbc.ForceInsertion: approach a 10 mm
stand-off, touch the board (F_z <= -12 N), spiral for the hole while a regulator holds F_z at -14 N (stop when |F_xy| >
20 N), push until the plug bottoms out (F_z <= -40 N), and pull back: a stop at F_z > +20 N says the plug held. Retried
up to 3 times.

The figure plots the estimated force in the gripper frame (F_z, and |F_xy|), with the wrist force/torque sensor's
ground truth faint behind it, and marks the moments the board was found, the hole found, the plug inserted and the
check made. Writes a PNG and a JSON of the result (no trace).

Usage: python examples/force_insertion.py [--seed N] [--controller qp|rmrc] [--out PATH.png] [--quick]
(``--quick``: a 5 mm alignment error instead of the seeded one, for the test suite.)
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

from wbc.executive.records import PHASES, RELEASE
from wbc.trials.insertion_trial import run_insertion

HERE = pathlib.Path(__file__).resolve().parent
EVENT_LABELS = {"board_found": "board found", "hole_found": "hole found", "plug_inserted": "plug inserted",
                "check": "check"}
EVENT_COLORS = {"board_found": "tab:green", "hole_found": "tab:orange", "plug_inserted": "tab:red",
                "check": "tab:purple"}


def plot(res, out: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tr = res.trace
    t0 = float(tr.t[0])
    t = tr.t - t0
    fz, fxy = tr.force[:, 2], np.hypot(tr.force[:, 0], tr.force[:, 1])
    fig, ax = plt.subplots(figsize=(11, 5.2), constrained_layout=True)
    if tr.true_force is not None:
        ax.plot(t, tr.true_force[:, 2], color="tab:blue", alpha=0.25, lw=2.5, label="F_z, wrist sensor (truth)")
        ax.plot(t, np.hypot(tr.true_force[:, 0], tr.true_force[:, 1]), color="tab:gray", alpha=0.25, lw=2.5,
                label="|F_xy|, wrist sensor (truth)")
    ax.plot(t, fz, color="tab:blue", lw=1.0, label="F_z, estimated from joint torques")
    ax.plot(t, fxy, color="black", lw=0.8, label="|F_xy|, estimated")
    cfg = res.config
    for y, txt in ((cfg["touch_force"], "touch"), (cfg["contact_force"], "hold"), (cfg["bottom_force"], "bottom"),
                   (cfg["hole_force"], "hole / check")):
        ax.axhline(y, color="0.6", lw=0.6, ls=":")
        ax.text(t[-1], y, f" {y:g} N {txt}", va="center", ha="left", fontsize=7, color="0.4")
    # phases as bands along the bottom
    names = list(PHASES) + [RELEASE]
    ylo = min(float(fz.min()), -45.0) - 6.0
    edges = np.flatnonzero(np.diff(tr.phase) != 0) + 1
    starts = np.r_[0, edges]
    ends = np.r_[edges, len(t) - 1]
    for a, b in zip(starts, ends, strict=True):
        ph = names[int(tr.phase[a])]
        ax.axvspan(t[a], t[b], ymin=0.0, ymax=0.035, color=f"C{int(tr.phase[a]) + 2}", alpha=0.5, lw=0)
        if t[b] - t[a] > 0.35:
            ax.text((t[a] + t[b]) / 2, ylo + 1.0, ph.replace("_", " "), ha="center", va="bottom", fontsize=7)
    fmax = float(np.max(tr.true_force[:, 2])) if tr.true_force is not None else float(np.max(fz))
    top = max(30.0, fmax + 3.0)
    for time_s, name, attempt in res.events:
        x = time_s - t0
        ax.axvline(x, color=EVENT_COLORS[name], lw=1.2, ls="--")
        lab = EVENT_LABELS[name] + (f" ({attempt})" if res.attempts > 1 else "")
        # the check follows the bottom-out within a tenth of a second: its label goes on the other side of its line
        ax.text(x, top - 3.0, " " + lab, rotation=90, va="top", ha="left" if name == "check" else "right", fontsize=8,
                color=EVENT_COLORS[name])
    ax.set_ylim(ylo, top)
    ax.set_xlabel("time since the start of the insertion [s] (simulated)")
    ax.set_ylabel("force on the gripper, gripper frame [N]")
    verdict = "success" if res.success else "FAILED"
    ax.set_title(f"Force insertion, seed {res.seed}, {res.controller.upper()} controller: alignment error "
                 f"{res.offset_mm:.1f} mm, {verdict} (plug in the {res.hole or 'no'} hole), {res.attempts} "
                 f"attempt{'s' if res.attempts > 1 else ''}, {res.sim_time_s:.2f} s", fontsize=10)
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 0.06), fontsize=8, ncol=2)
    ax.grid(alpha=0.3)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--controller", choices=("qp", "rmrc"), default="qp")
    ap.add_argument("--out", type=pathlib.Path, default=HERE / "results" / "force_insertion.png")
    ap.add_argument("--quick", action="store_true", help="a 5 mm alignment error (a short run, for the tests)")
    args = ap.parse_args(argv)
    res = run_insertion(args.seed, controller=args.controller, offset=(0.0035, 0.0035) if args.quick else None)
    for a in res.attempt_results:
        print(f"attempt {a.index}: {a.outcome}")
        for p in a.phases:
            val = "" if p.value is None else f", stopped at {p.value:+.1f} N"
            print(f"  {p.name:10s} {p.label:22s} {p.t_start - res.attempt_results[0].t_start:6.2f} -> "
                  f"{p.t_end - res.attempt_results[0].t_start:6.2f} s{val}")
    print(f"seed {res.seed}, offset {res.offset_mm:.1f} mm: success {res.success}, hole {res.hole}, attempts "
          f"{res.attempts}, {res.sim_time_s:.2f} s simulated in {res.wall_time_s:.2f} s of wall time")
    plot(res, args.out)
    js = args.out.with_suffix(".json")
    js.write_text(json.dumps(res.to_dict(), indent=1) + "\n")
    print(f"wrote {args.out} and {js}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
