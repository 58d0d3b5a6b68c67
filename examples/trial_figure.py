"""One whole VS-FI trial, drawn: the base's path from its start to the board (top view) and the force during the
insertion, with the phases the executive ran (SPEC 10's force trace, now inside a full trial).

The trial is :func:`wbc.trials.strategy_trial.run_trial`'s, wired here by hand so that every control tick can be
recorded: the base's true pose and its odometry, the estimated end-effector force (what the robot sees) and the skill
that was running.

Usage: python examples/trial_figure.py [--start X Y HEADING_DEG] [--seed N] [--vision project|render] [--out PATH.png]
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys

import numpy as np
from wbc.sim import GroundTruth, Plant, arm_posture

from wbc.executive import Executive, build_tree
from wbc.trials.insertion_trial import default_scene
from wbc.trials.strategy_trial import check_start, robot_side, start_base_pose

HERE = pathlib.Path(__file__).resolve().parent
FORCE_PHASES = ("VS near waypoint", "touch", "find_hole", "insert", "check", "release")
COLORS = {"VS near waypoint": "tab:cyan", "touch": "tab:green", "find_hole": "tab:orange", "insert": "tab:red",
          "check": "tab:purple", "release": "tab:gray"}


def record_trial(start, seed: int, vision: str) -> dict:
    scene = default_scene()
    plant = Plant.from_scene(scene, seed=seed, base_pose=start_base_pose(scene, check_start(start)),
                             arm_q=arm_posture("stow"))
    ctx = robot_side(plant, scene, seed, vision, "qp")
    rows: list[tuple] = []
    step = plant.step

    def recorded_step() -> None:
        step()
        x, y, yaw = GroundTruth(plant).base_pose()
        ox, oy, _, _ = plant.base_odometry()
        f = plant.ee_wrench("ee")
        rows.append((plant.time(), x, y, yaw, ox, oy, f[2], math.hypot(f[0], f[1]), ctx.phase))

    plant.step = recorded_step                      # the plant's own step, with a recorder behind it
    res = Executive(ctx, build_tree("vs-fi", ctx)).run()
    hole = GroundTruth(plant).plug_state().inserted_hole
    plant.close()
    return {"rows": rows, "result": res, "hole": hole, "scene": scene,
            "phases": [(p.name, p.t_start, p.t_end, p.label) for p in ctx.log.phases]}


def plot(rec: dict, out: pathlib.Path, start) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = rec["rows"]
    t = np.array([r[0] for r in rows])
    xy = np.array([(r[1], r[2]) for r in rows])
    odo = np.array([(r[4], r[5]) for r in rows])
    fz = np.array([r[6] for r in rows])
    fxy = np.array([r[7] for r in rows])
    phase = [r[8] for r in rows]
    scene = rec["scene"]
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(13, 5.2), gridspec_kw={"width_ratios": [1, 1.6]},
                                   constrained_layout=True)
    holes = scene.hole_centers_world
    T = scene.hole_pose("target")
    edge = T[:3, 3] + np.outer(np.array([-0.4, 0.4]), T[:3, 0])
    ax0.plot(edge[:, 0], edge[:, 1], color="k", lw=3, label="board")
    ax0.plot(holes[:, 0], holes[:, 1], "o", color="tab:red", ms=3)
    ax0.plot(odo[::25, 0], odo[::25, 1], ".", color="tab:orange", ms=2, label="odometry (10 Hz, noisy)")
    ax0.plot(xy[:, 0], xy[:, 1], color="tab:blue", lw=1.2, label="base, true path")
    for (x, y, yaw), mark in ((rows[0][1:4], "start"), (rows[-1][1:4], "end")):
        ax0.arrow(x, y, 0.25 * math.cos(yaw), 0.25 * math.sin(yaw), width=0.01, color="tab:blue")
        ax0.annotate(mark, (x, y), textcoords="offset points", xytext=(5, -12), fontsize=8)
    ax0.set_aspect("equal")
    ax0.set_xlabel("world x [m]")
    ax0.set_ylabel("world y [m]")
    ax0.set_title(f"start ({start[0]:g} m, {start[1]:g} m, {start[2]:g} deg) to the board")
    ax0.legend(fontsize=7, loc="best")
    ax0.grid(alpha=0.3)
    # the force over the insertion: from the near servo to the release
    idx = [k for k, p in enumerate(phase) if p in FORCE_PHASES]
    if idx:
        k0, k1 = idx[0], idx[-1] + 1
        tt = t[k0:k1] - t[k0]
        ax1.plot(tt, fz[k0:k1], color="tab:blue", lw=1.0, label="F_z, estimated from joint torques")
        ax1.plot(tt, fxy[k0:k1], color="black", lw=0.8, label="|F_xy|, estimated")
        for name, ts, te, _label in rec["phases"]:
            if name in FORCE_PHASES and te >= t[k0]:
                ax1.axvspan(ts - t[k0], te - t[k0], color=COLORS[name], alpha=0.12, lw=0)
                ax1.text(0.5 * (ts + te) - t[k0], 45, name.replace("VS near waypoint", "servo"), ha="center",
                         fontsize=7, rotation=90, va="top")
        for y in (-12, -14, -40, 20):
            ax1.axhline(y, color="0.6", lw=0.6, ls=":")
        ax1.set_ylim(-60, 50)
    res = rec["result"]
    verdict = "success" if res.success and rec["hole"] == "target" else f"failure ({res.reason})"
    ax1.set_title(f"the insertion: {verdict}, plug in the {rec['hole']} hole")
    ax1.set_xlabel("time from the near servo [s]")
    ax1.set_ylabel("force on the tool, gripper frame [N]")
    ax1.legend(fontsize=7, loc="lower left")
    ax1.grid(alpha=0.3)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--start", type=float, nargs=3, default=(2.0, -1.2, 30.0), metavar=("X", "Y", "HEADING_DEG"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--vision", choices=("project", "render"), default="project")
    ap.add_argument("--out", type=pathlib.Path, default=HERE / "results" / "vsfi_trial.png")
    args = ap.parse_args(argv)
    rec = record_trial(tuple(args.start), args.seed, args.vision)
    plot(rec, args.out, args.start)
    res = rec["result"]
    summary = {"success": bool(res.success and rec["hole"] == "target"), "hole": rec["hole"],
               "sim_time_s": res.sim_time_s, "reason": res.reason, "figure": args.out.name}
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
