"""Force servo gain study (SPEC 6, issue 4 item 5): a -15 N step along the end-effector's z against the task board,
from free space with a few millimetres of gap, for gains in the source's ratios 0.03 : 0.1 : 0.3.

The regulator is the package's rate form of the proportional force law, v_z = k (f_m - f_d) (wbc.moves.regulator).
The source's gains carry no units; one scale turns them into rate gains:

    k = SCALE x source gain,  SCALE = 0.05 m/(N s)  ->  k = 0.0015, 0.005, 0.015 m/(N s)

chosen so that the middle gain sits near the best-tuned gain of the simulated arm: against the arm's Cartesian
stiffness along the ee's z (about 1.4e4 N/m through the joint servo at this pose), k = 0.005 m/(N s) is a loop
gain k K of about 70 1/s; a sweep (wbc.moves.regulator's docstring) measured the fastest settling after contact at
k = 0.005-0.006 (0.04 s) and a contact that bounces without settling from k = 0.0135, so the high gain 0.015 lies
just beyond the stability limit and the low one settles 3x slower. The low gain is then exactly SPEC 8's
contact-holding gain 0.0015 read as m/(N s). The study lifts the 60 N safety limit every move carries (the high gain
would trip it at its first impact).

Writes a PNG of the three estimated force responses and a JSON of their rise and settling times, overshoot and
oscillation figures (wbc.moves.force_servo.step_metrics). ``--quick`` runs shorter responses (for the tests).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

import numpy as np
from wbc.sim import GroundTruth, Plant, approach_pose, build_scene, mobile_wam, solve_arm

from wbc.moves import make_controller
from wbc.moves.force_servo import SOURCE_GAINS, force_step

HERE = pathlib.Path(__file__).resolve().parent
SCALE = 0.05            # [m/(N s)] per unit of the source's gain
TARGET = -15.0          # [N] along the ee's z (pushing into the board)
GAP = 0.004             # [m] plug tip to board surface at the start
OFFSET = (0.025, 0.02)  # [m] board (x, y) of the contact point: between two holes, clear of them


def run_study(scale: float = SCALE, duration: float = 2.0, seed: int = 0, controller: str = "qp",
              gap: float = GAP) -> dict:
    """The three step responses: {"results": [...], ...} with traces (t, f estimated, f true) per gain."""
    model = mobile_wam()
    scene = build_scene()
    q_arm = solve_arm(model, approach_pose(scene, standoff=gap, offset=OFFSET))
    results = []
    for g in SOURCE_GAINS:
        plant = Plant.from_scene(scene, seed=seed, arm_q=q_arm)
        ctrl = make_controller(model, controller, dt=plant.control_period)
        true_fz = []
        wall = time.perf_counter()
        res, m = force_step(plant, ctrl, model, gain=scale * g, target=TARGET, duration=duration,
                            on_tick=lambda s, p=plant, out=true_fz: out.append(GroundTruth(p).wrench()[2]))
        wall = time.perf_counter() - wall
        tr = res.trace.arrays()
        results.append({"source_gain": g, "gain": scale * g, "status": res.status.value, "metrics": m,
                        "t": tr["t"] - tr["t"][0], "f": tr["wrench"][:, 2], "f_true": np.asarray(true_fz),
                        "true_peak": float(np.min(true_fz)), "plug_held": GroundTruth(plant).plug_state().held,
                        "wall_s": wall})
    return {"scale": scale, "target": TARGET, "gap": gap, "seed": seed, "controller": controller,
            "duration": duration, "results": results}


def verdict(study: dict) -> dict:
    low, mid, high = (r["metrics"] for r in study["results"])
    return {"all_contacted": all(r["metrics"].contacted for r in study["results"]),
            "middle_settles_faster_than_low": bool(mid.settled and (not low.settled
                                                                   or mid.settling_time < low.settling_time)),
            "middle_oscillates_less_than_high": bool(mid.crossings < high.crossings
                                                     and mid.peak_to_peak < high.peak_to_peak)}


def plot(study: dict, out: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [2, 1]})
    colours = ("tab:blue", "tab:green", "tab:red")
    for ax, zoom in zip(axes, (False, True), strict=True):
        ax.axhspan(TARGET - 2, TARGET + 2, color="0.9", label="target +- 2 N")
        ax.axhline(TARGET, color="0.4", lw=0.8, ls="--")
        for r, c in zip(study["results"], colours, strict=True):
            m = r["metrics"]
            lab = (f"{r['source_gain']:g} -> k = {r['gain']:.4g} m/(N s): settle "
                   + (f"{m.settling_time:.2f} s" if m.settled else "never") + f", {m.crossings} crossings")
            t, f = r["t"], r["f"]
            if zoom:
                t0 = m.contact_time if m.contacted else 0.0
                sel = (t >= t0 - 0.02) & (t <= t0 + 0.4)
                ax.plot(t[sel] - t0, f[sel], color=c, lw=1.2)
            else:
                ax.plot(t, f, color=c, lw=1.0, label=lab)
        ax.set_xlabel("time since the command [s]" if not zoom else "time since contact (|F| >= 2 N) [s]")
        ax.set_ylabel("estimated F_z in the ee frame [N]")
        lowest = min(float(np.min(r["f"])) for r in study["results"])
        ax.set_ylim(min(-60.0, 1.05 * lowest), 5.0)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower right", fontsize=8)
    fig.suptitle(f"Force step to {TARGET:g} N along ee z from a {study['gap'] * 1e3:g} mm gap: source gains 0.03 : "
                 f"0.1 : 0.3 x scale {study['scale']:g} m/(N s) (rate law v = k (f_m - f_d), "
                 f"{study['controller'].upper()} controller)", fontsize=10)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=pathlib.Path, default=HERE / "results" / "force_gain_study.png",
                    help="PNG path (the JSON goes next to it with the .json suffix)")
    ap.add_argument("--quick", action="store_true", help="1 s responses instead of 2 s")
    ap.add_argument("--scale", type=float, default=SCALE, help="m/(N s) per unit of the source's gain")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--controller", choices=("qp", "rmrc"), default="qp")
    args = ap.parse_args(argv)
    if not (np.isfinite(args.scale) and args.scale > 0):
        print("error: --scale must be a positive number", file=sys.stderr)
        return 2
    study = run_study(scale=args.scale, duration=1.0 if args.quick else 2.0, seed=args.seed,
                      controller=args.controller)
    v = verdict(study)
    plot(study, args.out)
    doc = {"scale": study["scale"], "scale_units": "m/(N s) per unit of the source's gain",
           "law": "v_z = k (f_m - f_d), k = scale x source gain", "target_N": TARGET, "gap_m": study["gap"],
           "contact_offset_board_m": list(OFFSET), "seed": study["seed"], "controller": study["controller"],
           "duration_s": study["duration"], "settling_band_N": 2.0, "crossing_hysteresis_N": 1.0,
           "results": [{"source_gain": r["source_gain"], "gain_m_per_Ns": r["gain"], "status": r["status"],
                        "true_peak_N": r["true_peak"], "plug_held": r["plug_held"], **r["metrics"].to_dict()}
                       for r in study["results"]],
           "verdict": v}
    js = args.out.with_suffix(".json")
    js.write_text(json.dumps(doc, indent=2) + "\n")
    for r in study["results"]:
        m = r["metrics"]
        print(f"gain {r['source_gain']:>4g} (k = {r['gain']:.4f} m/(N s)): contact {m.contact_time:.3f} s, "
              f"rise {m.rise_time:.3f} s, settle {m.settling_time:.3f} s ({m.settling_after_contact:.3f} s after "
              f"contact), peak {m.peak:.1f} N (true {r['true_peak']:.1f} N), {m.crossings} crossings, "
              f"tail p2p {m.peak_to_peak:.2f} N")
    print("verdict:", json.dumps(v))
    print(f"wrote {args.out} and {js}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
