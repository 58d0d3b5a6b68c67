"""Calibrate the simulated cameras' image degradation against the real sensor (SPEC 5), never against strategy outcomes.

SPEC 5's measured behaviour of the source's stereo vision (1024x768): estimate error generally under 2 cm; a spread
that grows sharply with distance, over 3 mm standard deviation at about 1.5 m; unreliable beyond 3 m; the tag covers
about 4e4 px at 0.5 m and 1e4 px at 1 m. This script sweeps the degradation of the rendered images (contrast about
mid-grey, Gaussian blur sigma [px], pixel noise sigma [grey levels]; :func:`wbc.sim.cameras.degrade`) with the seeded
calibration error kept on, measures the rendered pipeline (:func:`wbc.trials.vision_experiment.measure_vision`) and
picks the setting that reproduces those figures. Its choice is :data:`wbc.sim.cameras.DEFAULT_DEGRADATION`.

Two stages: a screen of a coarse grid (contrast 0.4 and 0.2, blur 0.8 and 1.5 px, noise/contrast 50 to 110, and
NOTES' setting) at 1.5 m and 3 m; then, for the candidates whose spread at 1.5 m lies near the target, the full set of
distances 0.5 to 3.5 m and a 40 deg oblique view at 1.5 m, checked against SPEC 5 (the checks are listed in
``CHECKS``). The chosen candidate passes every check and has the 1.5 m spread nearest to 3.5 mm. A second table shows
the bias the seeded calibration error alone leaves (exact corners, 50 calibrations), which the degradation cannot
change.

Usage: python examples/calibrate_vision_realism.py [--quick] [--out DIR] [--seed S]
(about 4 minutes on 2 cores; --quick: two candidates, two distances and the oblique view, 2 frames each: a smoke
test, not a calibration).
Writes DIR/vision_realism.json and DIR/vision_realism.md (default DIR: examples/results).
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
import time

import numpy as np
from tqdm import tqdm
from wbc.sim.cameras import DEFAULT_DEGRADATION
from wbc.sim.vision_rig import VisionRig

from wbc.perception import Fiducial, StereoCalibration, StereoTagPipeline
from wbc.trials.vision_experiment import measure_vision

RESULTS = pathlib.Path(__file__).resolve().parent / "results"

NOTES_SETTING = (0.4, 1.5, 5.0)   # NOTES' setting, tuned against a cornerSubPix pipeline
QUICK_CANDIDATES = (NOTES_SETTING, (0.2, 0.8, 18.0))
CONTRASTS = (0.4, 0.2)
BLURS = (0.8, 1.5)                # [px]
NOISE_PER_CONTRAST = (50.0, 75.0, 85.0, 95.0, 110.0)   # noise sigma / contrast [grey levels]
SCREEN = ((1.5, 20), (3.0, 10))   # (distance [m], frames)
SCREEN_SPREAD_MM = (2.5, 5.5)     # a candidate goes on to the full sweep with its 1.5 m spread in this band ...
SCREEN_MIN_DETECTION = 0.95       # ... every frame (but one in 20) detected at 1.5 m ...
SCREEN_MIN_DETECTION_FAR = 0.3    # ... and at least this detection rate at 3 m
DISTANCES = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5)   # [m]
OBLIQUE = (1.5, 40.0)             # (distance [m], angle [deg])
FRAMES = 15                       # per point of the full sweep
FRAMES_KEY = 60                   # at 1.5 m facing, the figure SPEC 5 quotes
TARGET_SPREAD_MM = 3.5            # "over 3 mm" at 1.5 m: aim at 3-4 mm
CHECKS = {
    "spread_1.5m": "position spread at 1.5 m in [3, 5] mm (SPEC 5: over 3 mm)",
    "mean_under_2cm": "mean position error under 2 cm at every point up to 2.5 m, the oblique view included",
    "spread_grows": "spread grows with distance: 0.5 m < 1.5 m < 2.5 m < 3 m",
    "reliable_to_2.5m": "detection rate >= 0.9 at every point up to 2.5 m, the oblique view included",
    "unreliable_past_3m": "at 3.5 m detection rate <= 0.5 or mean error over 2 cm",
    "pixel_area": "tag pixel area within 20 % of 4e4 at 0.5 m and of 1e4 at 1 m",
}
BIAS_SEEDS = 50
BIAS_DISTANCES = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
KEEP = ("distance_m", "angle_deg", "samples", "detected", "detection_rate", "pos_err_mean_m", "pos_err_std_m",
        "pos_bias_m", "rot_err_mean_deg", "pixel_area", "ms_per_frame")


def grid() -> list[tuple[float, float, float]]:
    """The screened candidates: NOTES' setting, then contrast x blur x noise/contrast."""
    out = [NOTES_SETTING]
    for c in CONTRASTS:
        for b in BLURS:
            out += [(c, b, round(r * c, 2)) for r in NOISE_PER_CONTRAST]
    return out


def point(distance: float, angle: float, frames: int, degradation, seed: int) -> dict:
    s = measure_vision(distance, angle, samples=frames, seed=seed, degradation=degradation).summary()
    return {k: s[k] for k in KEEP}


def _mm(v: float | None) -> float:
    return math.nan if v is None else 1e3 * v


def checks(points: list[dict]) -> dict[str, bool]:
    """Each of :data:`CHECKS` on a candidate's full-sweep points."""
    facing = {p["distance_m"]: p for p in points if p["angle_deg"] == 0.0}
    near = [p for p in points if p["distance_m"] <= 2.5 + 1e-9]

    def spread(d: float) -> float:
        return _mm(facing[d]["pos_err_std_m"]) if d in facing else math.nan

    def within(d: float, ref: float) -> bool:
        a = facing[d]["pixel_area"] if d in facing else None
        return a is not None and abs(a / ref - 1.0) <= 0.2

    far = facing.get(3.5)
    grows = [spread(d) for d in (0.5, 1.5, 2.5, 3.0)]
    return {
        "spread_1.5m": 3.0 <= spread(1.5) <= 5.0,
        "mean_under_2cm": all(p["pos_err_mean_m"] is not None and p["pos_err_mean_m"] < 0.02 for p in near),
        "spread_grows": all(math.isfinite(v) for v in grows) and bool(np.all(np.diff(grows) > 0.0)),
        "reliable_to_2.5m": all(p["detection_rate"] >= 0.9 for p in near),
        "unreliable_past_3m": far is not None and (far["detection_rate"] <= 0.5 or far["pos_err_mean_m"] is None
                                                   or far["pos_err_mean_m"] > 0.02),
        "pixel_area": within(0.5, 4e4) and within(1.0, 1e4),
    }


def calibration_bias(seeds: int, distances) -> list[dict]:
    """What the seeded calibration error alone leaves: the position error of exact (noise-free) projected corners
    through ``seeds`` calibrations drawn by :meth:`StereoCalibration.with_error` (seeds [s, 1], as measure_vision
    draws them), per distance [m] facing the pair."""
    rig = VisionRig(seed=0, degradation=None)
    cm = rig.camera_model
    nominal = StereoCalibration.from_pinhole(cm.width, cm.height, cm.fovy_deg, cm.T_left_right)
    spec = rig.tag_spec("board")
    pipes = [StereoTagPipeline(nominal.with_error(np.random.default_rng([s, 1])),
                               [Fiducial("board", spec.tag_id, spec.black_size)], board="board", wrist=None)
             for s in range(seeds)]
    rows = []
    for d in distances:
        rig.place(d)
        corners = ({spec.tag_id: rig.projected_corners("board", "left")},
                   {spec.tag_id: rig.projected_corners("board", "right")})
        truth = rig.T_left_tag("board")[:3, 3]
        err = np.array([np.linalg.norm(p.process_corners(*corners, 0.0).pose("board")[:3, 3] - truth)
                        for p in pipes])
        rows.append({"distance_m": d, "seed0_m": float(err[0]), "median_m": float(np.median(err)),
                     "rms_m": float(np.sqrt(np.mean(err ** 2))), "p90_m": float(np.quantile(err, 0.9))})
    return rows


def choose(full: list[dict]) -> tuple[dict, str]:
    """The candidate passing every check with the 1.5 m spread nearest :data:`TARGET_SPREAD_MM`, and why."""

    def gap(c: dict) -> float:
        s = c["spread_1.5m_mm"]
        return abs(s - TARGET_SPREAD_MM) if math.isfinite(s) else math.inf

    passing = [c for c in full if all(c["checks"].values())]
    if passing:
        best = min(passing, key=gap)
        return best, (f"passes all {len(CHECKS)} SPEC 5 checks ({len(passing)} of {len(full)} fully swept candidates "
                      f"do) with the 1.5 m spread nearest {TARGET_SPREAD_MM:g} mm: {best['spread_1.5m_mm']:.2f} mm")
    best = min(full, key=lambda c: (-sum(c["checks"].values()), gap(c)))
    failed = ", ".join(k for k, ok in best["checks"].items() if not ok)
    return best, (f"NO candidate passes every check; this one passes the most ({sum(best['checks'].values())} of "
                  f"{len(CHECKS)}; fails: {failed}) with the 1.5 m spread nearest {TARGET_SPREAD_MM:g} mm")


def _fmt(v: float | None, scale: float = 1.0, digits: int = 1) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{scale * v:.{digits}f}"


def conclusion(out: dict) -> list[str]:
    """A few sentences read off the numbers: the chosen setting against SPEC 5, NOTES' setting, what blur does."""

    def point_at(c: dict, d: float, a: float = 0.0) -> dict | None:
        return next((p for p in c["points"] if p["distance_m"] == d and p["angle_deg"] == a), None)

    chosen = next(c for c in out["full"] if c["degradation"] == out["chosen"]["degradation"])
    rows = []
    for p in chosen["points"]:
        where = f"{p['distance_m']:g} m" + ("" if p["angle_deg"] == 0.0 else f" turned {p['angle_deg']:g} deg")
        rows.append(f"{where}: {_fmt(p['pos_err_mean_m'], 1e3)} / {_fmt(p['pos_err_std_m'], 1e3)} mm, "
                    f"{100.0 * p['detection_rate']:.0f} %")
    text = ["## Conclusion", "",
            f"With the chosen setting (mean error / spread, detection): {'; '.join(rows)}."]
    notes = next((c for c in out["full"] if c["degradation"] == list(NOTES_SETTING)), None)
    if notes is not None and point_at(notes, 1.5) is not None:
        text.append(f"NOTES' setting {NOTES_SETTING} gives {_fmt(point_at(notes, 1.5)['pos_err_std_m'], 1e3, 2)} "
                    "mm at 1.5 m: the edge-line corner refinement averages pixel noise along whole edges, so it needs "
                    "several times NOTES' noise (tuned against cornerSubPix) to reach the real sensor's spread.")
    blurred = [r for r in out["screen"] if r["degradation"][1] == max(BLURS)
               and SCREEN_SPREAD_MM[0] <= _mm(r["points"][0]["pos_err_std_m"]) <= SCREEN_SPREAD_MM[1]]
    if blurred:
        worst = max(r["points"][1]["detection_rate"] for r in blurred)
        text.append(f"With {max(BLURS):g} px of blur, every setting noisy enough for a 2.5-5.5 mm spread at 1.5 m "
                    f"detects the tag at 3 m in at most {100.0 * worst:.0f} % of the frames (blur and noise erase "
                    f"its 4 px cells there), so the sharper {min(BLURS):g} px blur is needed.")
    facing, turned = point_at(chosen, OBLIQUE[0]), point_at(chosen, *OBLIQUE)
    if facing is not None and turned is not None:
        text.append(f"Rotation is not among SPEC 5's figures: at {OBLIQUE[0]:g} m the chosen setting's mean rotation "
                    f"error is {_fmt(facing['rot_err_mean_deg'], 1.0, 1)} deg facing the pair but "
                    f"{_fmt(turned['rot_err_mean_deg'], 1.0, 1)} deg turned {OBLIQUE[1]:g} deg (PnP of a planar square "
                    "is ill-conditioned near a frontal view).")
    return text + [""]


def markdown(out: dict) -> str:
    lines = ["# Vision realism: the image degradation calibrated against SPEC 5",
             "",
             "Written by `examples/calibrate_vision_realism.py`" + (" (`--quick`: a smoke test, NOT a calibration)"
                                                                   if out["quick"] else "") + ".",
             f"Rendered pipeline, seed {out['seed']} (image noise, calibration error and pose jitter; the same for "
             "every candidate), calibration error on, per-frame pose jitter on. Degradation = (contrast, blur sigma "
             "[px], noise sigma [grey levels]). Spread = std of the position error along its largest principal axis.",
             "",
             f"**Chosen: {tuple(out['chosen']['degradation'])}**: {out['chosen']['reason']}.",
             f"`wbc.sim.cameras.DEFAULT_DEGRADATION` is {tuple(out['default_degradation'])}"
             + (" (the same)." if out["chosen_is_default"] else " (DIFFERENT: update it)."),
             "", *conclusion(out),
             "## Screen (1.5 m and 3 m facing)",
             "",
             "| degradation | 1.5 m mean err [mm] | 1.5 m spread [mm] | 1.5 m detected | 3 m mean err [mm] | "
             "3 m spread [mm] | 3 m detected | full sweep |",
             "|---|---|---|---|---|---|---|---|"]
    for r in out["screen"]:
        a, b = r["points"]
        lines.append(f"| {tuple(r['degradation'])} | {_fmt(a['pos_err_mean_m'], 1e3)} | "
                     f"{_fmt(a['pos_err_std_m'], 1e3, 2)} | {a['detection_rate']:.2f} | "
                     f"{_fmt(b['pos_err_mean_m'], 1e3)} | {_fmt(b['pos_err_std_m'], 1e3, 2)} | "
                     f"{b['detection_rate']:.2f} | {'yes' if r['to_full'] else 'no'} |")
    lines += ["", "## Full sweep", "", "Checks: " + "; ".join(f"**{k}**: {v}" for k, v in CHECKS.items()) + ".", ""]
    for c in out["full"]:
        mark = " **(chosen)**" if c["degradation"] == out["chosen"]["degradation"] else ""
        verdict = ", ".join(f"{k} {'ok' if ok else 'FAIL'}" for k, ok in c["checks"].items())
        lines += [f"### {tuple(c['degradation'])}{mark}", "", verdict, "",
                  "| distance [m] | angle [deg] | detected | mean err [mm] | spread [mm] | bias [mm] | rot err [deg] | "
                  "pixel area [px^2] | ms/frame |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for p in c["points"]:
            lines.append(f"| {p['distance_m']:g} | {p['angle_deg']:g} | {p['detected']}/{p['samples']} | "
                         f"{_fmt(p['pos_err_mean_m'], 1e3)} | {_fmt(p['pos_err_std_m'], 1e3, 2)} | "
                         f"{_fmt(p['pos_bias_m'], 1e3)} | {_fmt(p['rot_err_mean_deg'], 1.0, 2)} | "
                         f"{_fmt(p['pixel_area'], 1.0, 0)} | {p['ms_per_frame']:.0f} |")
        lines.append("")
    lines += ["## Bias of the calibration error alone",
              "",
              f"Exact projected corners through {out['bias_seeds']} seeded calibrations (`StereoCalibration.with_error`"
              " defaults); position error [mm]. The degradation cannot change this; seed 0 (used above) is a lucky "
              "calibration.",
              "",
              "| distance [m] | seed 0 | median | RMS | 90th percentile |",
              "|---|---|---|---|---|"]
    for r in out["calibration_bias"]:
        lines.append(f"| {r['distance_m']:g} | {_fmt(r['seed0_m'], 1e3)} | {_fmt(r['median_m'], 1e3)} | "
                     f"{_fmt(r['rms_m'], 1e3)} | {_fmt(r['p90_m'], 1e3)} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a smoke test: two candidates, two distances, 2 frames")
    ap.add_argument("--out", type=pathlib.Path, default=RESULTS, help="output directory (default: examples/results)")
    ap.add_argument("--seed", type=int, default=0, help="seed of every measurement (default: 0)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    if args.quick:
        candidates, screen = list(QUICK_CANDIDATES), ((1.5, 2), (3.0, 1))
        distances, frames, frames_key, bias_seeds, bias_distances = (0.5, 1.0), 2, 2, 3, (1.0,)
    else:
        candidates, screen = grid(), SCREEN
        distances, frames, frames_key, bias_seeds, bias_distances = (DISTANCES, FRAMES, FRAMES_KEY, BIAS_SEEDS,
                                                                     BIAS_DISTANCES)
    bar = tqdm(total=len(candidates), desc="screen", unit="candidate", file=sys.stderr, disable=None)
    screened = []
    for deg in candidates:
        pts = [point(d, 0.0, n, deg, args.seed) for d, n in screen]
        spread = _mm(pts[0]["pos_err_std_m"])
        to_full = args.quick or deg == NOTES_SETTING or (
            SCREEN_SPREAD_MM[0] <= spread <= SCREEN_SPREAD_MM[1] and pts[0]["detection_rate"] >= SCREEN_MIN_DETECTION
            and pts[1]["detection_rate"] >= SCREEN_MIN_DETECTION_FAR)
        screened.append({"degradation": list(deg), "points": pts, "to_full": bool(to_full)})
        bar.update()
    bar.close()
    todo = [r["degradation"] for r in screened if r["to_full"]]
    plan = [(d, 0.0, frames_key if d == 1.5 else frames) for d in distances] + [(*OBLIQUE, frames)]
    bar = tqdm(total=len(todo) * len(plan), desc="full sweep", unit="point", file=sys.stderr, disable=None)
    full = []
    for deg in todo:
        pts = []
        for d, a, n in plan:
            pts.append(point(d, a, n, tuple(deg), args.seed))
            bar.update()
        at = [p for p in pts if p["distance_m"] == 1.5 and p["angle_deg"] == 0.0]
        full.append({"degradation": deg, "points": pts, "checks": checks(pts),
                     "spread_1.5m_mm": _mm(at[0]["pos_err_std_m"]) if at else math.nan})
    bar.close()
    best, reason = choose(full)
    for c in full:   # JSON: no NaN
        c["spread_1.5m_mm"] = c["spread_1.5m_mm"] if math.isfinite(c["spread_1.5m_mm"]) else None
    out = {"quick": bool(args.quick), "seed": args.seed, "spec5": CHECKS, "target_spread_1.5m_mm": TARGET_SPREAD_MM,
           "screen_distances": [list(s) for s in screen], "full_plan": [list(p) for p in plan],
           "screen": screened, "full": full,
           "chosen": {"degradation": best["degradation"], "reason": reason, "checks": best["checks"]},
           "default_degradation": list(DEFAULT_DEGRADATION),
           "chosen_is_default": [float(v) for v in best["degradation"]] == [float(v) for v in DEFAULT_DEGRADATION],
           "bias_seeds": bias_seeds, "calibration_bias": calibration_bias(bias_seeds, bias_distances),
           "wall_time_s": time.perf_counter() - t0}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "vision_realism.json").write_text(json.dumps(out, indent=1, allow_nan=False) + "\n")
    (args.out / "vision_realism.md").write_text(markdown(out))
    print(f"chosen degradation {tuple(best['degradation'])}: {reason}")
    if not out["chosen_is_default"]:
        print(f"note: wbc.sim.cameras.DEFAULT_DEGRADATION is {DEFAULT_DEGRADATION}; set it to the chosen setting")
    print(f"wrote {args.out / 'vision_realism.json'} and {args.out / 'vision_realism.md'} "
          f"({out['wall_time_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
