"""Fit the projection mode's noise and dropout model (wbc.sim.tag_projection) to the rendered mode.

Renders the board tag (12.7 cm) at 0.5 ... 3.5 m turned 0, 20, 35, 50 and 60 deg (and face-on out to 4.5 m, where
detection fades), and the wrist tag (5 cm) at 0.3 ... 1.5 m turned 0 ... 50 deg, with :class:`wbc.sim.VisionRig` and
its default image degradation (read from the rig when the script runs and recorded in the output), each frame
jittered a little (distance +-2 %, turn +-2 deg, shift in the view +-2 % of the distance); finds the corners with
:class:`wbc.perception.TagDetector` (its default refinement) in each image; compares them with the rig's true
projected corners; and fits, against the tag's apparent width w [px] along each axis of its quadrilateral (see
:mod:`wbc.sim.tag_projection`):

* p_detect(w_n): the fraction of near-face-on images (wide / narrow width <= 1.1) that found the tag, per bin of
  the narrow width, made non-decreasing (weighted pool-adjacent-violators); q(r): how much less often a turned tag
  (r = wide / narrow width) is found than that table says, made non-increasing;
* sigma(w), sigma_centre(w): each corner's and the four corners' mean noise standard deviation per axis, from the
  deviations of each frame's error from its group's mean error (group = tag, distance, turn, camera; scaled by
  sqrt(n / (n - 1))), from the near-face-on samples (aspect within 0.95 ... 1.06), made monotone (the better, in
  weighted least squares, of non-decreasing and non-increasing: the data choose);
* g(r), g_centre(r): the factors by which those grow or shrink at aspect ratio r (the other axis's width / this
  axis's width) against the face-on curves (robust: from medians);
* bias(w): per tag id, each corner's mean error along each axis.

Tables per tag id and a pooled default. Writes ``sim/assets/projection_noise.json`` (``--out``) and a summary,
``examples/results/projection_noise.md`` (``--md``). ``--quick``: a few poses and frames, for the test.

Run: python examples/fit_projection_noise.py [--quick] [--frames N] [--seed S] [--out PATH] [--md PATH]
                                            [--records PATH.npy]
"""

from __future__ import annotations

import argparse
import inspect
import json
import math
import pathlib
import sys
import time

import cv2
import numpy as np
from wbc.sim.tag_projection import DEFAULT_NOISE_PATH, NOISE_FORMAT, ProjectionNoise, quad_axes
from wbc.sim.tags import BOARD_TAG, WRIST_TAG
from wbc.sim.vision_rig import VisionRig

from wbc.perception import REFINEMENTS, TagDetector

RESULTS = pathlib.Path(__file__).resolve().parent / "results"

#: (tag, distances [m], turns [deg]) of the full fit
PLAN = (("board", (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 2.75, 3.0, 3.25, 3.5), (0, 20, 35, 50, 60)),
        ("board", (3.75, 4.0, 4.5), (0, 20)),                 # small and face-on: where detection fades
        ("wrist", (0.3, 0.45, 0.6, 0.75, 0.9, 1.05, 1.2, 1.35), (0, 20, 35, 50)),
        ("wrist", (1.5,), (0, 20)))
QUICK_PLAN = (("board", (1.0, 3.0), (0, 50)), ("wrist", (0.6,), (0,)))
#: bin edges of the width w [px]; the table nodes are the bins' geometric centres
EDGES = (14.0, 18.0, 21.0, 24.0, 26.0, 28.0, 30.0, 32.0, 34.0, 37.0, 40.0, 45.0, 50.0, 57.0, 65.0, 75.0, 90.0,
         110.0, 140.0, 180.0, 240.0)
#: bin edges and nodes of the aspect ratio r [-] (r = 1: face-on)
ASPECT_EDGES = (0.0, 0.7, 0.85, 0.95, 1.06, 1.2, 1.4, 1.7, 10.0)
ASPECT_NODES = (0.6, 0.78, 0.9, 1.0, 1.13, 1.3, 1.55, 1.9)
#: aspect range of the samples the face-on noise tables come from
FACE_ON = (ASPECT_EDGES[3], ASPECT_EDGES[4])
#: largest wide / narrow width ratio of the samples the face-on detection table comes from (a 20 deg turn: 1.064)
FACE_ON_DETECT = 1.1
#: a sample counts towards the detection's aspect factor where the face-on table gives it at least this probability
MIN_P_FOR_ASPECT = 0.3
#: fewest samples a bin needs to give a table value
MIN_SAMPLES = 8
#: medians of chi2(4) / 4 and of chi2(1) (for the robust aspect factors)
CHI2_4_MEDIAN_OVER_4 = 0.8392
CHI2_1_MEDIAN = 0.4549
#: jitter per frame: relative distance, turn [deg], shift in the view relative to the distance
JITTER = (0.02, 2.0, 0.02)
#: where the wrist tag is held out of view while the board tag is measured, as (distance [m], turn, offset [m])
WRIST_AWAY = (0.3, 0.0, (0.6, 0.4))


# ---------------------------------------------------------------------------------------------------- data
def collect(plan, frames: int, seed: int, degradation, refinement: str, log=print) -> list[dict]:
    """Render and detect: one record per image (tag, group, camera, true corners (4, 2), detected corners or None)."""
    rng = np.random.default_rng([seed, 7])
    records = []
    with VisionRig(seed=seed, degradation=degradation, wrist_tag=True) as rig:
        detector = TagDetector([BOARD_TAG.tag_id, WRIST_TAG.tag_id], refinement=refinement)
        t0 = time.perf_counter()
        for tag, distances, angles in plan:
            spec = rig.tag_spec(tag)
            for d in distances:
                for a in angles:
                    for _ in range(frames):
                        dj = d * (1.0 + JITTER[0] * rng.uniform(-1.0, 1.0))
                        sign = rng.choice((-1.0, 1.0))
                        aj = sign * (a + JITTER[1] * rng.uniform(-1.0, 1.0)) if a else JITTER[1] * rng.uniform(-1, 1)
                        off = tuple(JITTER[2] * dj * rng.uniform(-1.0, 1.0, 2))
                        if tag == "board":
                            rig.place(dj, aj, off)
                            rig.place_wrist_tag(*WRIST_AWAY)
                        else:
                            rig.place(3.0)
                            rig.place_wrist_tag(dj, aj, (0.05 * dj + off[0], 0.05 * dj + off[1]))
                        left, right = rig.capture()
                        for camera, image in (("left", left), ("right", right)):
                            found = detector.detect(image).get(spec.tag_id)
                            records.append({"tag": tag, "tag_id": spec.tag_id, "group": (tag, d, a, camera),
                                            "camera": camera, "true": rig.projected_corners(tag, camera),
                                            "found": found})
                    log(f"  {tag} {d:4.2f} m {a:2d} deg: {frames} frames ({time.perf_counter() - t0:5.0f} s)")
    return records


# ---------------------------------------------------------------------------------------------------- fitting
def pava(y, weights, increasing: bool = True) -> np.ndarray:
    """Weighted least-squares monotone (non-decreasing, or non-increasing) fit of ``y`` (pool adjacent violators)."""
    sign = 1.0 if increasing else -1.0
    blocks: list[list[float]] = []          # [value, weight, count]
    for v, w in zip(sign * np.asarray(y, dtype=float), weights, strict=True):
        blocks.append([v, float(w), 1])
        while len(blocks) > 1 and blocks[-2][0] > blocks[-1][0]:
            (v1, w1, n1), (v2, w2, n2) = blocks[-2], blocks.pop()
            blocks[-1] = [(v1 * w1 + v2 * w2) / (w1 + w2), w1 + w2, n1 + n2]
    return sign * np.concatenate([[v] * n for v, _, n in blocks]) if blocks else np.zeros(0)


def gap_fill(x: np.ndarray, y: np.ndarray, fallback: float) -> np.ndarray:
    """``y`` with its NaNs replaced by linear interpolation over ``x`` between the finite values (clamped at the
    ends); all ``fallback`` if none is finite."""
    ok = np.isfinite(y)
    return np.interp(x, x[ok], y[ok]) if ok.any() else np.full_like(x, fallback)


def _monotone_best(x: np.ndarray, values: list, counts: list) -> np.ndarray:
    """The better (weighted least squares) of the non-decreasing and the non-increasing fit of ``values``."""
    v = np.array(values, dtype=float)
    n = np.array(counts, dtype=float)
    ok = np.isfinite(v) & (n > 0)
    fits = [_monotone(x, values, counts, inc, 0.0) for inc in (False, True)]
    sse = [float(np.sum(n[ok] * (f[ok] - v[ok]) ** 2)) for f in fits]
    return fits[int(sse[1] < sse[0])]


def _monotone(x: np.ndarray, values: list, counts: list, increasing: bool, fallback: float) -> np.ndarray:
    v = np.array(values, dtype=float)
    n = np.array(counts, dtype=float)
    ok = np.isfinite(v) & (n > 0)
    out = np.full(v.shape, np.nan)
    if ok.any():
        out[ok] = pava(v[ok], n[ok], increasing)
    return gap_fill(x, out, fallback)


def samples(records: list[dict]) -> list[dict]:
    """Per detected image and axis: the corner errors along that axis (4,) [px], their deviation from the group's
    mean (scaled to unbiased), the axis's width w and aspect r; plus every image's narrow width and outcome."""
    by_group: dict[tuple, list[np.ndarray]] = {}
    rows = []
    for r in records:
        a, b, w_a, w_b = quad_axes(r["true"])
        row = {"tag_id": r["tag_id"], "group": r["group"], "w": (float(w_a), float(w_b)),
               "found": r["found"] is not None,
               "area_w": math.sqrt(abs(_area(r["true"])))}
        if r["found"] is not None:
            row["coef"] = np.linalg.solve(np.column_stack([a, b]), (r["found"] - r["true"]).T).T   # (4, 2)
            by_group.setdefault(r["group"], []).append(row["coef"])
        rows.append(row)
    means = {g: (np.mean(c, axis=0), len(c)) for g, c in by_group.items()}
    for row in rows:
        if row["found"]:
            mean, n = means[row["group"]]
            row["dev"] = (row["coef"] - mean) * math.sqrt(n / (n - 1)) if n > 1 else None
    return rows


def _area(c: np.ndarray) -> float:
    x, y = c[:, 0], c[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def fit_tables(rows: list[dict], nodes: np.ndarray) -> dict:
    """p_detect (near-face-on images: wide / narrow width <= FACE_ON_DETECT), sigma and sigma_centre (face-on
    samples) and bias (all) tables from ``rows`` (one tag, or all)."""
    edges = np.array(EDGES)
    nb = nodes.size

    def bin_of(w: float) -> int:
        return int(np.clip(np.searchsorted(edges, w, side="right") - 1, 0, nb - 1))

    found = [[0, 0] for _ in range(nb)]
    total = [[] for _ in range(nb)]
    centre = [[] for _ in range(nb)]
    bias = [[[[] for _ in range(2)] for _ in range(4)] for _ in range(nb)]
    for row in rows:
        if max(row["w"]) / min(row["w"]) <= FACE_ON_DETECT:
            i = bin_of(min(row["w"]))
            found[i][0] += int(row["found"])
            found[i][1] += 1
        if not row["found"]:
            continue
        for axis in (0, 1):
            j = bin_of(row["w"][axis])
            for k in range(4):
                bias[j][k][axis].append(row["coef"][k, axis])
            dev = row.get("dev")
            aspect = row["w"][1 - axis] / row["w"][axis]
            if dev is not None and FACE_ON[0] <= aspect < FACE_ON[1]:
                total[j].extend(dev[:, axis] ** 2)
                centre[j].append(dev[:, axis].mean() ** 2)
    p = _monotone(nodes, [f / n if n else np.nan for f, n in found], [n for _, n in found], True, 1.0)
    sig = _monotone_best(nodes, [math.sqrt(np.mean(v)) if len(v) >= 4 * MIN_SAMPLES else np.nan for v in total],
                         [len(v) for v in total])
    sig_c = _monotone_best(nodes, [math.sqrt(np.mean(v)) if len(v) >= MIN_SAMPLES else np.nan for v in centre],
                           [len(v) for v in centre])
    sig_c = np.minimum(sig_c, sig)
    b = np.full((nb, 4, 2), np.nan)
    for i in range(nb):
        for k in range(4):
            for axis in (0, 1):
                if len(bias[i][k][axis]) >= MIN_SAMPLES:
                    b[i, k, axis] = np.mean(bias[i][k][axis])
    for k in range(4):
        for axis in (0, 1):
            b[:, k, axis] = gap_fill(nodes, b[:, k, axis], 0.0)
    return {"p_detect": p, "sigma_px": sig, "sigma_centre_px": sig_c, "bias_px": b,
            "counts": {"face_on_images": [n for _, n in found], "face_on_corner_samples": [len(v) for v in total]}}


def fit_detect_aspect(rows: list[dict], tables: dict) -> tuple[np.ndarray, list[int]]:
    """q(r) at the :data:`ASPECT_NODES` >= 1 (1 below and at r = 1): the detection probability of a turned tag
    (r = wide / narrow width) over what the face-on table gives at its narrow width, sum(found) / sum(p_face_on)
    per aspect bin over images with p_face_on >= MIN_P_FOR_ASPECT, made non-increasing and at most 1."""
    aedges = np.array(ASPECT_EDGES)
    na = len(ASPECT_NODES)
    hits, expected, cnt = np.zeros(na), np.zeros(na), np.zeros(na, dtype=int)
    for row in rows:
        t = tables.get(row["tag_id"], tables[None])
        p0 = float(np.interp(min(row["w"]), t["nodes"], t["p_detect"]))
        if p0 < MIN_P_FOR_ASPECT:
            continue
        j = int(np.clip(np.searchsorted(aedges, max(row["w"]) / min(row["w"]), side="right") - 1, 0, na - 1))
        hits[j] += row["found"]
        expected[j] += p0
        cnt[j] += 1
    one = ASPECT_NODES.index(1.0)
    q = np.ones(na)
    ok = [j for j in range(one, na) if cnt[j] >= MIN_SAMPLES]
    if ok:
        ratio = np.minimum(hits[ok] / expected[ok], 1.0)
        if ok[0] == one:
            ratio[0] = 1.0                         # face-on by definition
        fitted = pava(ratio, expected[ok], increasing=False)
        q[ok] = np.minimum(fitted, 1.0)
        x = np.array(ASPECT_NODES)
        q[one:] = np.interp(x[one:], x[ok], q[ok])
    q[one] = 1.0
    q[:one] = 1.0
    q[one:] = np.minimum.accumulate(q[one:])
    return q, cnt.tolist()


def fit_aspect(rows: list[dict], tables: dict, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """g(r), g_centre(r) at :data:`ASPECT_NODES` (1 at r = 1 by construction): per aspect bin, how much larger the
    observed deviations are than each sample's own tag's face-on tables say, from medians (robust: a few poses of a
    strongly turned tag have occasional corners off by a pixel, which an RMS ratio would spread over every pose of
    that turn). Per sample and axis, mean(dev_k^2) / sigma^2 ~ chi2_4 / 4 (median 0.839) and mean(dev)^2 /
    sigma_centre^2 ~ chi2_1 (median 0.455) if the face-on tables held, so g^2 = median / those medians."""
    aedges = np.array(ASPECT_EDGES)
    na = len(ASPECT_NODES)
    ratios_s: list[list[float]] = [[] for _ in range(na)]
    ratios_c: list[list[float]] = [[] for _ in range(na)]
    for row in rows:
        dev = row.get("dev")
        if dev is None:
            continue
        t = tables.get(row["tag_id"], tables[None])
        for axis in (0, 1):
            w = row["w"][axis]
            j = int(np.clip(np.searchsorted(aedges, row["w"][1 - axis] / w, side="right") - 1, 0, na - 1))
            s0, c0 = np.interp(w, nodes, t["sigma_px"]), np.interp(w, nodes, t["sigma_centre_px"])
            if s0 > 0.0 and c0 > 0.0:
                ratios_s[j].append(np.mean(dev[:, axis] ** 2) / s0 ** 2)
                ratios_c[j].append(dev[:, axis].mean() ** 2 / c0 ** 2)
    cnt = [len(v) for v in ratios_s]
    g_s = np.array([math.sqrt(np.median(v) / CHI2_4_MEDIAN_OVER_4) if len(v) >= MIN_SAMPLES else np.nan
                    for v in ratios_s])
    g_c = np.array([math.sqrt(np.median(v) / CHI2_1_MEDIAN) if len(v) >= MIN_SAMPLES else np.nan for v in ratios_c])
    one = ASPECT_NODES.index(1.0)
    g_s[one] = g_c[one] = 1.0
    x = np.array(ASPECT_NODES)
    return gap_fill(x, g_s, 1.0), gap_fill(x, g_c, 1.0), cnt


def fit(records: list[dict], meta: dict) -> tuple[ProjectionNoise, dict]:
    """The :class:`ProjectionNoise` of ``records`` and the fit's diagnostics."""
    nodes = np.sqrt(np.array(EDGES[:-1]) * np.array(EDGES[1:]))
    rows = samples(records)
    if not any(r["found"] for r in rows):
        raise SystemExit("no tag was detected in any image: nothing to fit")
    tables = {None: fit_tables(rows, nodes)}
    for tag_id in sorted({r["tag_id"] for r in rows}):
        tables[tag_id] = fit_tables([r for r in rows if r["tag_id"] == tag_id], nodes)
    for t in tables.values():
        t["nodes"] = nodes
    g_s, g_c, aspect_counts = fit_aspect(rows, tables, nodes)
    q, _ = fit_detect_aspect(rows, tables)
    d = {"format": NOISE_FORMAT, **meta, "size_px": nodes.round(3).tolist(),
         "default": {k: np.round(tables[None][k], 4).tolist() for k in ("sigma_px", "sigma_centre_px", "p_detect")},
         "tags": {str(i): {k: np.round(t[k], 4).tolist() for k in ("sigma_px", "sigma_centre_px", "p_detect",
                                                                    "bias_px")}
                  for i, t in tables.items() if i is not None},
         "aspect": {"nodes": list(ASPECT_NODES), "sigma": np.round(g_s, 4).tolist(),
                    "centre": np.round(g_c, 4).tolist(), "detect": np.round(q, 4).tolist()}}
    noise = ProjectionNoise.from_dict(d)
    return noise, {"rows": rows, "tables": tables, "aspect_counts": aspect_counts}


# ---------------------------------------------------------------------------------------------------- report
def group_table(records: list[dict], noise: ProjectionNoise) -> list[dict]:
    """Per group (tag, distance, turn; both cameras): the widths, the detection rate, the corner and centre noise
    along the narrow axis, against what the model says at the narrow width and at sqrt(area)."""
    rows = samples(records)
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault(r["group"][:3], []).append(r)
    out = []
    for (tag, d, a), rs in groups.items():
        tag_id = rs[0]["tag_id"]
        w = np.array([r["w"] for r in rs])
        narrow = int(np.mean(w[:, 0]) > np.mean(w[:, 1]))      # 0: axis a is the narrow one
        w_min, w_other = float(np.mean(w[:, narrow])), float(np.mean(w[:, 1 - narrow]))
        s_area = float(np.mean([r["area_w"] for r in rs]))
        devs = [r["dev"][:, narrow] for r in rs if r.get("dev") is not None]
        g_s, g_c = noise.aspect_factors(w_other / w_min)
        out.append({"tag": tag, "distance_m": d, "angle_deg": a, "w_narrow_px": w_min, "w_other_px": w_other,
                    "sqrt_area_px": s_area, "images": len(rs),
                    "detect": float(np.mean([r["found"] for r in rs])),
                    "p_model": float(noise.p(w_min, tag_id, w_other / w_min)),
                    "p_by_area": float(noise.p(s_area, tag_id)),
                    "sigma_px": float(np.sqrt(np.mean(np.square(devs)))) if devs else None,
                    "sigma_model_px": float(noise.sigma(w_min, tag_id)) * float(g_s),
                    "sigma_by_area_px": float(noise.sigma(s_area, tag_id)),
                    "centre_px": float(np.sqrt(np.mean([np.mean(v) ** 2 for v in devs]))) if devs else None,
                    "centre_model_px": float(noise.sigma_centre(w_min, tag_id)) * float(g_c)})
    return sorted(out, key=lambda g: (g["tag"], g["distance_m"], g["angle_deg"]))


def _f(v, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def markdown(noise: ProjectionNoise, groups: list[dict], meta: dict) -> str:
    lines = ["# Projection-mode noise model (fitted to the rendered mode)", "",
             f"Made by `examples/fit_projection_noise.py` ({meta['frames_per_pose']} frames per pose, seed "
             f"{meta['seed']}): degradation {meta['degradation']} (contrast, blur sigma [px], noise sigma [grey]), "
             f"refinement \"{meta['refinement']}\", {meta['images']} images. Model: `wbc.sim.tag_projection`.", "",
             "## Tables (per axis of the tag's quadrilateral, against that axis's width w [px])", "",
             "| w [px] | p_detect | sigma [px] | sigma_centre [px] | " + " | ".join(
                 f"tag {i}: p, sigma, centre" for i in sorted(noise.tags)) + " |",
             "|---|---|---|---|" + "---|" * len(noise.tags)]
    for n, w in enumerate(noise.size_px):
        cells = [f"{w:.1f}", f"{noise.p_detect[n]:.2f}", f"{noise.sigma_px[n]:.3f}", f"{noise.sigma_centre_px[n]:.3f}"]
        cells += [f"{t.p_detect[n]:.2f}, {t.sigma_px[n]:.3f}, {t.sigma_centre_px[n]:.3f}"
                  for _, t in sorted(noise.tags.items())]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Aspect factors (r = other axis's width / this axis's width; r > 1 on the narrow axis of a turned "
              "tag):", "", "| r | " + " | ".join(f"{r:g}" for r in noise.aspect) + " |",
              "|---|" + "---|" * len(noise.aspect),
              "| g (sigma) | " + " | ".join(f"{g:.2f}" for g in noise.aspect_sigma) + " |",
              "| g_centre | " + " | ".join(f"{g:.2f}" for g in noise.aspect_centre) + " |",
              "| q (detection, r = wide / narrow) | " + " | ".join(f"{g:.2f}" for g in noise.aspect_detect) + " |", "",
              "## Data per pose (narrow axis), with the model (at the narrow width and aspect) and a face-on model "
              "at sqrt(area)", "",
              "| tag | d [m] | turn [deg] | w narrow / other [px] | sqrt(area) [px] | detected | p(w) | p(sqrt A) | "
              "sigma [px] | model | sigma(sqrt A) face-on | centre [px] | model |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for g in groups:
        lines.append(f"| {g['tag']} | {g['distance_m']:.2f} | {g['angle_deg']} | {g['w_narrow_px']:.1f} / "
                     f"{g['w_other_px']:.1f} | {g['sqrt_area_px']:.1f} | {g['detect']:.2f} | {g['p_model']:.2f} | "
                     f"{g['p_by_area']:.2f} | {_f(g['sigma_px'], '.3f')} | {g['sigma_model_px']:.3f} | "
                     f"{g['sigma_by_area_px']:.3f} | {_f(g['centre_px'], '.3f')} | {g['centre_model_px']:.3f} |")
    err = {k: [(g["detect"] - g[k]) ** 2 for g in groups] for k in ("p_model", "p_by_area")}
    lines += ["", f"Detection rate RMS error over the poses: {math.sqrt(np.mean(err['p_model'])):.3f} against the "
              f"narrow width, {math.sqrt(np.mean(err['p_by_area'])):.3f} against sqrt(area).", ""]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="a few poses and frames (for the test)")
    parser.add_argument("--frames", type=int, default=None, help="frames per pose (default 20, quick 4)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=pathlib.Path, default=None, help=f"JSON model (default {DEFAULT_NOISE_PATH})")
    parser.add_argument("--md", type=pathlib.Path, default=None,
                        help="markdown summary (default examples/results/projection_noise.md; with --out: next to it)")
    parser.add_argument("--records", type=pathlib.Path, default=None,
                        help="also save the raw per-image records (true and detected corners) as a .npy file")
    args = parser.parse_args(argv)
    frames = args.frames or (4 if args.quick else 20)
    if frames < 2:
        parser.error("--frames must be at least 2 (the noise is measured about each pose's mean)")
    out = args.out or DEFAULT_NOISE_PATH
    md = args.md or (out.with_suffix(".md") if args.out else RESULTS / "projection_noise.md")
    degradation = inspect.signature(VisionRig.__init__).parameters["degradation"].default
    refinement = REFINEMENTS[0]
    plan = QUICK_PLAN if args.quick else PLAN
    print(f"fitting the projection noise: degradation {degradation}, refinement {refinement!r}, {frames} frames "
          "per pose")
    t0 = time.perf_counter()
    records = collect(plan, frames, args.seed, degradation, refinement)
    if args.records is not None:
        np.save(args.records, np.array(records, dtype=object), allow_pickle=True)
    meta = {"source": "examples/fit_projection_noise.py" + (" --quick" if args.quick else ""),
            "degradation": None if degradation is None else [float(v) for v in degradation],
            "refinement": refinement, "frames_per_pose": frames, "seed": args.seed, "images": len(records),
            "plan": [[tag, list(ds), list(angles)] for tag, ds, angles in plan],
            "opencv": cv2.__version__}
    noise, _ = fit(records, meta)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(noise.to_dict(), indent=1) + "\n")
    groups = group_table(records, noise)
    md.parent.mkdir(parents=True, exist_ok=True)
    md.write_text(markdown(noise, groups, meta))
    print(f"wrote {out} and {md} ({len(records)} images, {time.perf_counter() - t0:.0f} s)")
    for g in groups:
        print(f"  {g['tag']:5s} {g['distance_m']:4.2f} m {g['angle_deg']:2d} deg  w {g['w_narrow_px']:6.1f} px  "
              f"detected {g['detect']:.2f} (model {g['p_model']:.2f})  sigma {_f(g['sigma_px'], '.3f')} "
              f"(model {g['sigma_model_px']:.3f}) px")
    return 0


if __name__ == "__main__":
    sys.exit(main())
