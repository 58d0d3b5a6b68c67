"""The source's sensor figure (SPEC 5), from the rendered pipeline: position error and tag pixel area against distance.

The board tag is put 0.5 to 3.5 m in front of the mobile WAM's stereo pair (facing it), rendered with the plant's
image degradation (:data:`wbc.sim.cameras.DEFAULT_DEGRADATION`), and measured by the robot's perception with its
seeded calibration error, frame by frame with a small pose jitter (:func:`wbc.trials.vision_experiment.measure_vision`).
Plotted: the mean position error with a +-1 spread band (spread = std of the error along its largest principal axis),
the spread alone, the tag's pixel area in the left image (log scale) and the detection rate, with SPEC 5's measured
points marked: pixel area 4e4 at 0.5 m, 1e4 at 1 m, 0.25e4 at 3 m; spread over 3 mm at 1.5 m; errors generally under
2 cm; unreliable beyond 3 m (shaded).

Usage: python examples/vision_accuracy.py [--quick] [--out DIR] [--samples N] [--seed S]
(about 1 minute on 2 cores; --quick: three distances, 3 frames each).
Writes DIR/vision_accuracy.png, .json (every point's summary) and .md (a table); default DIR: examples/results.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402
from wbc.sim.cameras import DEFAULT_DEGRADATION  # noqa: E402

from wbc.trials.vision_experiment import measure_vision  # noqa: E402

RESULTS = pathlib.Path(__file__).resolve().parent / "results"
DISTANCES = tuple(np.round(np.arange(0.5, 3.5 + 1e-9, 0.25), 2))   # [m]
QUICK_DISTANCES = (0.5, 1.5, 3.0)
SAMPLES = 20
#: SPEC 5's measured points
SOURCE_AREA = ((0.5, 4e4), (1.0, 1e4), (3.0, 0.25e4))     # (distance [m], tag pixel area [px^2])
SOURCE_SPREAD = (1.5, 3e-3)                               # "over 3 mm" std at about 1.5 m
SOURCE_ERROR_BOUND = 0.02                                 # "generally under 2 cm" [m]
SOURCE_RELIABLE_TO = 3.0                                  # "unreliable beyond 3 m" [m]


def _mm(v):
    return math.nan if v is None else 1e3 * v


def plot(rows: list[dict], path: pathlib.Path, title: str) -> None:
    d = np.array([r["distance_m"] for r in rows])
    mean = np.array([_mm(r["pos_err_mean_m"]) for r in rows])
    spread = np.array([_mm(r["pos_err_std_m"]) for r in rows])
    area = np.array([math.nan if r["pixel_area"] is None else r["pixel_area"] for r in rows])
    rate = np.array([r["detection_rate"] for r in rows])
    fig, (ax_e, ax_a, ax_d) = plt.subplots(3, 1, figsize=(7.5, 9.5), sharex=True,
                                           gridspec_kw={"height_ratios": [3, 2, 1.2]})
    lo, hi = d.min() - 0.15, max(d.max(), 3.5) + 0.15
    for ax in (ax_e, ax_a, ax_d):
        ax.axvspan(SOURCE_RELIABLE_TO, hi, color="0.85", zorder=0)
        ax.grid(True, alpha=0.3)
    ax_e.text(SOURCE_RELIABLE_TO + 0.03, 0.97, "source: unreliable\nbeyond 3 m", transform=ax_e.get_xaxis_transform(),
              va="top", fontsize=8, color="0.3")

    spread_band = np.nan_to_num(spread)
    ax_e.fill_between(d, np.maximum(mean - spread_band, 0.0), mean + spread_band, color="C0", alpha=0.25,
                      label="mean +- 1 spread")
    ax_e.plot(d, mean, "o-", color="C0", label="mean position error |e|")
    ax_e.plot(d, spread, "s--", color="C1", label="spread (std, largest axis)")
    ax_e.axhline(1e3 * SOURCE_ERROR_BOUND, color="C3", ls=":", label="source: generally under 2 cm")
    ax_e.plot([SOURCE_SPREAD[0]], [1e3 * SOURCE_SPREAD[1]], marker="^", ms=11, color="C3", ls="none",
              label="source: spread over 3 mm at 1.5 m")
    ax_e.set_ylabel("position error [mm]")
    top = np.nanmax(np.concatenate([mean + spread_band, [25.0]]))
    ax_e.set_ylim(0.0, min(top * 1.1, 60.0))
    ax_e.legend(loc="upper left", fontsize=8)
    ax_e.set_title(title, fontsize=10)

    ax_a.semilogy(d, area, "o-", color="C2", label="simulated (left image)")
    sd, sa = zip(*SOURCE_AREA, strict=True)
    ax_a.semilogy(sd, sa, "D", ms=9, mfc="none", mec="C3", mew=2, ls="none", label="source (SPEC 5)")
    ax_a.set_ylabel("tag pixel area [px$^2$]")
    ax_a.legend(loc="upper right", fontsize=8)

    ax_d.plot(d, 100.0 * rate, "o-", color="C4")
    ax_d.set_ylim(-5.0, 105.0)
    ax_d.set_ylabel("detected [%]")
    ax_d.set_xlabel("camera-to-tag distance [m]")
    ax_d.set_xlim(lo, hi)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fmt(v, scale: float = 1.0, digits: int = 1) -> str:
    return "-" if v is None else f"{scale * v:.{digits}f}"


def markdown(out: dict) -> str:
    lines = ["# Vision accuracy against distance (SPEC 5's sensor figure)", "",
             "Written by `examples/vision_accuracy.py`" + (" (`--quick`)" if out["quick"] else "") + f": rendered "
             f"pipeline, degradation {tuple(out['degradation'])} (contrast, blur sigma [px], noise sigma [grey]), "
             f"calibration error and pose jitter on, seed {out['seed']}, {out['samples']} frames per distance, tag "
             "facing the pair. Spread = std of the position error along its largest principal axis. Source: pixel "
             "area 4e4 at 0.5 m, 1e4 at 1 m, 0.25e4 at 3 m; spread over 3 mm at 1.5 m; errors generally under 2 cm; "
             "unreliable beyond 3 m.", "",
             "| distance [m] | detected | mean err [mm] | spread [mm] | bias [mm] | max err [mm] | rot err [deg] | "
             "pixel area [px^2] | ms/frame |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in out["points"]:
        lines.append(f"| {r['distance_m']:g} | {r['detected']}/{r['samples']} | {_fmt(r['pos_err_mean_m'], 1e3)} | "
                     f"{_fmt(r['pos_err_std_m'], 1e3, 2)} | {_fmt(r['pos_bias_m'], 1e3)} | "
                     f"{_fmt(r['pos_err_max_m'], 1e3)} | {_fmt(r['rot_err_mean_deg'], 1.0, 2)} | "
                     f"{_fmt(r['pixel_area'], 1.0, 0)} | {r['ms_per_frame']:.0f} |")
    at3 = next((r for r in out["points"] if r["distance_m"] == 3.0 and r["pixel_area"] is not None), None)
    if at3 is not None:
        lines += ["", f"At 3 m the tag covers {at3['pixel_area']:.0f} px^2 here, on the 1/d^2 law through the source's "
                  "4e4 at 0.5 m and 1e4 at 1 m (4e4 / 36 = 1.1e3); the source's 0.25e4 at 3 m is off that law (NOTES)."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="three distances, 3 frames each")
    ap.add_argument("--out", type=pathlib.Path, default=RESULTS, help="output directory (default: examples/results)")
    ap.add_argument("--samples", type=int, default=None, help=f"frames per distance (default: {SAMPLES}; quick 3)")
    ap.add_argument("--seed", type=int, default=0, help="seed of every measurement (default: 0)")
    args = ap.parse_args(argv)
    distances = QUICK_DISTANCES if args.quick else DISTANCES
    samples = args.samples or (3 if args.quick else SAMPLES)
    t0 = time.perf_counter()
    rows = [measure_vision(float(d), 0.0, samples=samples, seed=args.seed).summary()
            for d in tqdm(distances, desc="distances", unit="point", file=sys.stderr, disable=None)]
    out = {"quick": bool(args.quick), "seed": args.seed, "samples": samples,
           "degradation": list(DEFAULT_DEGRADATION), "source": {
               "pixel_area": [list(p) for p in SOURCE_AREA], "spread_over_m_at": list(SOURCE_SPREAD),
               "error_generally_under_m": SOURCE_ERROR_BOUND, "unreliable_beyond_m": SOURCE_RELIABLE_TO},
           "points": rows, "wall_time_s": time.perf_counter() - t0}
    args.out.mkdir(parents=True, exist_ok=True)
    title = (f"Rendered stereo vision vs the source sensor (degradation {tuple(DEFAULT_DEGRADATION)}, "
             f"{samples} frames per point)")
    plot(rows, args.out / "vision_accuracy.png", title)
    (args.out / "vision_accuracy.json").write_text(json.dumps(out, indent=1, allow_nan=False) + "\n")
    (args.out / "vision_accuracy.md").write_text(markdown(out))
    for r in rows:
        print(f"{r['distance_m']:5.2f} m: detected {r['detected']:2d}/{r['samples']}, mean error "
              f"{_fmt(r['pos_err_mean_m'], 1e3):>5s} mm, spread {_fmt(r['pos_err_std_m'], 1e3, 2):>5s} mm, "
              f"area {_fmt(r['pixel_area'], 1.0, 0):>6s} px^2, {r['ms_per_frame']:.0f} ms/frame")
    print(f"wrote {args.out / 'vision_accuracy.png'} (+ .json, .md) in {out['wall_time_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
