"""Speed of the stereo fiducial vision (issue 8 item 7, issue 22 item 2): median and 99th percentile per stage.

The campaign case: the board tag 1.5 m in front of the stereo pair (the docking distance) and the wrist tag held
0.6 m away in the lower right of the view, both in view, each frame jittered a little (as ``wbc vision`` does:
3 mm, 1 deg), through :class:`wbc.sim.VisionRig` and :class:`wbc.perception.StereoTagPipeline`.

Rendered mode, per stereo frame: ``render`` (both images read from GL, bottom-up, no degradation), ``degrade`` (both,
:class:`wbc.sim.cameras.ImageDegrader` from the GL buffers, as the plant does), ``detect_full``
(both images searched whole), ``detect_window`` (both, in windows around the previous reading's corners: tracking),
``triangulate`` and ``fit`` (both tags), and ``total`` (one stereo frame end to end as the robot runs it: capture,
then :meth:`StereoTagPipeline.process` hinted by the previous reading) and ``total_full`` (the same without a hint);
``total_cpu`` is ``total``'s processor time (this process, all its threads, GL's included), which a loaded machine
inflates less than the wall time. Projection mode: ``project`` (:meth:`wbc.sim.tag_projection.TagProjector.observe`:
projection, visibility, detection draws and noise for both tags), ``process_corners`` and ``total``.

Targets (issue 22): a rendered stereo frame with detection, triangulation and fit in at most 60 ms; the projection
mode in at most 0.3 ms per stereo frame. The machine is shared (2 cores) and its speed varies from run to run by up to
1.5x even when idle, so each mode runs ``--repeat`` times (3): the figures are over all runs' frames, and the target is
judged on the median of the runs' medians (listed as ``run_medians_ms``). The load average at the start and the end
is recorded. The tables set the figures of the pipeline before issue 22 (:data:`BEFORE`, committed at ba2babb on this
machine: a float round trip per degraded image, the floor in MuJoCo's 200 x 200 cells, a window searched with the
window's own smallest candidate) beside this run's; that code is gone, so they are not from this run.

Run: python examples/benchmark_vision.py [--quick] [--frames N] [--projection-frames N] [--repeat R] [--seed S]
                                         [--out DIR]
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import pathlib
import platform
import sys
import time

import cv2
import numpy as np
from wbc.sim.cameras import ImageDegrader, StereoCameras
from wbc.sim.tag_projection import TagProjector
from wbc.sim.vision_rig import VisionRig

from wbc.errors import ConfigError
from wbc.perception import Fiducial, StereoCalibration, StereoTagPipeline, fit_tag_pose, triangulate

RESULTS = pathlib.Path(__file__).resolve().parent / "results"
#: the scene: board tag distance [m], wrist tag (distance [m], turn [deg], offset (x right, y up) [m])
BOARD_DISTANCE = 1.5
WRIST_VIEW = (0.6, 0.0, (0.2, -0.15))
#: per-frame jitter (standard deviations): distance [m], shift in the view [m], turn [deg]
JITTER = (3e-3, 3e-3, 1.0)
TARGET_RENDERED_MS = 60.0
TARGET_PROJECTION_MS = 0.3
RENDERED_STAGES = ("render", "degrade", "detect_full", "detect_window", "triangulate", "fit", "total", "total_full",
                   "total_cpu")
PROJECTION_STAGES = ("project", "process_corners", "total")
#: the figures before issue 22 item 2 (examples/results/benchmark_vision.json at commit ba2babb): (median, p99) [ms]
BEFORE = {"commit": "ba2babb",
          "rendered": {"render": (40.279, 60.622), "degrade": (41.352, 67.062), "detect_full": (83.246, 141.590),
                       "detect_window": (28.671, 52.519), "triangulate": (0.187, 0.386), "fit": (0.267, 0.601),
                       "total": (116.531, 164.034), "total_full": (167.409, 233.889)},
          "projection": {"project": (0.180, 0.410), "process_corners": (0.238, 0.519), "total": (0.443, 0.858)}}


def _stats(runs: list[list[float]]) -> dict:
    """Median and 99th percentile over all runs' samples [s -> ms], and each run's median."""
    ms = 1e3 * np.concatenate([np.asarray(r) for r in runs])
    return {"median_ms": float(np.median(ms)), "p99_ms": float(np.percentile(ms, 99)), "n": int(ms.size),
            "run_medians_ms": [float(1e3 * np.median(r)) for r in runs]}


def _repeat(bench, repeat: int, *args) -> dict:
    """``bench(*args)`` (a dict of stage -> list of seconds, plus extras) ``repeat`` times, merged into stats."""
    runs = [bench(*args) for _ in range(repeat)]
    stages = [k for k in (*RENDERED_STAGES, *PROJECTION_STAGES) if k in runs[0]]
    out = {k: _stats([r[k] for r in runs]) for k in stages}
    out.update({k: v for k, v in runs[-1].items() if k not in stages})
    return out


def _pipeline(rig: VisionRig) -> tuple[StereoCalibration, StereoTagPipeline]:
    cm = rig.camera_model
    cal = StereoCalibration.from_pinhole(cm.width, cm.height, cm.fovy_deg, cm.T_left_right)
    fids = [Fiducial(name, rig.tag_spec(name).tag_id, rig.tag_spec(name).black_size) for name in ("board", "wrist")]
    return cal, StereoTagPipeline(cal, fids)


def _place(rig: VisionRig, rng: np.random.Generator) -> None:
    dd, dx, dy, da = rng.standard_normal(4)
    rig.place(BOARD_DISTANCE + JITTER[0] * dd, JITTER[2] * da, (JITTER[1] * dx, JITTER[1] * dy))


def bench_rendered(frames: int, seed: int) -> dict:
    """Per-stage wall times of ``frames`` rendered stereo frames (after one untimed warm-up frame)."""
    rng = np.random.default_rng([seed, 2])
    t = {k: [] for k in RENDERED_STAGES}
    degradation = inspect.signature(VisionRig.__init__).parameters["degradation"].default   # the rig's default
    with VisionRig(seed=seed, degradation=degradation, wrist_tag=True) as rig:
        rig.place_wrist_tag(*WRIST_VIEW)
        noise_rng = np.random.default_rng(seed)
        cal, pipe = _pipeline(rig)
        det = pipe.detector
        cams = ((cal.K_left, cal.dist_left), (cal.K_right, cal.dist_right))
        degraders = [ImageDegrader(*degradation) for _ in range(2)] if degradation is not None else None
        with StereoCameras(rig.model, degradation=None) as clean:
            clean.capture(rig.data)                                    # GL contexts
            renderers = clean.renderers
            rig.capture()
            hint = pipe.process(*rig.capture(), 0.0)
            if not hint.ok:
                raise SystemExit(f"the benchmark scene is not seen as expected: {hint.status}")
            for k in range(frames):
                _place(rig, rng)
                # render and degrade as the plant does: each camera's GL buffer degraded (and turned) straight away
                render_s = degrade_s = 0.0
                images = []
                for r, d in zip(renderers, degraders or (None, None), strict=True):
                    t0 = time.perf_counter()
                    raw = r.render_raw(rig.data)
                    t1 = time.perf_counter()
                    images.append(d(raw, noise_rng, flip=True) if d is not None else np.ascontiguousarray(raw[::-1]))
                    t2 = time.perf_counter()
                    render_s += t1 - t0
                    degrade_s += t2 - t1
                t["render"].append(render_s)
                t["degrade"].append(degrade_s)
                t0 = time.perf_counter()
                for img, cam in zip(images, cams, strict=True):
                    det.detect(img, None, cam)
                t1 = time.perf_counter()
                hints = [{o.tag_id: getattr(o, f"corners_{side}") for o in hint.tags.values()} for side in
                         ("left", "right")]
                windowed = [det.detect(img, h, cam) for img, h, cam in zip(images, hints, cams, strict=True)]
                t2 = time.perf_counter()
                t["detect_full"].append(t1 - t0)
                t["detect_window"].append(t2 - t1)
                cl, cr = windowed
                tri_s = fit_s = 0.0
                for f in pipe.fiducials:
                    if f.tag_id in cl and f.tag_id in cr:
                        t0 = time.perf_counter()
                        tri = triangulate(cal, cl[f.tag_id], cr[f.tag_id])
                        t1 = time.perf_counter()
                        fit_tag_pose(cal, f, tri.points, cl[f.tag_id], cr[f.tag_id])
                        t2 = time.perf_counter()
                        tri_s += t1 - t0
                        fit_s += t2 - t1
                t["triangulate"].append(tri_s)
                t["fit"].append(fit_s)
                # end to end, as the robot runs it: capture (render + degrade), then the hinted pipeline
                c0, t0 = time.process_time(), time.perf_counter()
                reading = pipe.process(*rig.capture(), float(k), hint=hint)
                t["total"].append(time.perf_counter() - t0)
                t["total_cpu"].append(time.process_time() - c0)
                t0 = time.perf_counter()
                pipe.process(*rig.capture(), float(k))
                t["total_full"].append(time.perf_counter() - t0)
                hint = reading if reading.ok else hint
    return t | {"degradation": None if degradation is None else tuple(degradation)}


def bench_projection(frames: int, seed: int) -> dict:
    """Per-stage wall times of ``frames`` projected stereo frames (both tags in view)."""
    rng = np.random.default_rng([seed, 2])
    t = {k: [] for k in PROJECTION_STAGES}
    seen = 0
    with VisionRig(seed=seed, degradation=None, wrist_tag=True) as rig:
        rig.place_wrist_tag(*WRIST_VIEW)
        cal, pipe = _pipeline(rig)
        projector = TagProjector(rig.camera_model, np.random.default_rng(seed))
        board, wrist = rig.tag_spec("board"), rig.tag_spec("wrist")
        sizes = {board.tag_id: board.black_size, wrist.tag_id: wrist.black_size}
        poses = []
        for _ in range(frames):
            _place(rig, rng)
            poses.append({board.tag_id: rig.T_left_tag("board"), wrist.tag_id: rig.T_left_tag("wrist")})
        for k in range(min(50, frames)):                              # warm-up, untimed
            pipe.process_corners(*projector.observe(poses[k], sizes), 0.0)
        for k, T in enumerate(poses):
            t0 = time.perf_counter()
            cl, cr = projector.observe(T, sizes)
            t1 = time.perf_counter()
            reading = pipe.process_corners(cl, cr, float(k))
            t2 = time.perf_counter()
            t["project"].append(t1 - t0)
            t["process_corners"].append(t2 - t1)
            t["total"].append(t2 - t0)
            seen += reading.ok
    return t | {"both_tags_posed": seen / frames, "noise": dict(projector.noise.meta).get("source", "?")}


def markdown(res: dict) -> str:
    r, p = res["rendered"], res["projection"]
    before = res["before"]
    lines = ["# Stereo vision speed (examples/benchmark_vision.py)", "",
             f"Board tag at {BOARD_DISTANCE} m and wrist tag at {WRIST_VIEW[0]} m, both in view; "
             f"{r['total']['n']} rendered and {p['total']['n']} projected stereo frames ({res['repeat']} runs); "
             "degradation "
             f"{r['degradation']}; {res['machine']['cpus']} CPUs, load average {res['machine']['load_avg']} at the "
             f"start and {res['machine']['load_avg_end']} at the end; OpenCV {res['machine']['opencv']}. Before: "
             f"the committed figures of {before['commit']} (the code before issue 22 item 2, not run here).", "",
             "| mode | stage | before median [ms] | before p99 [ms] | median [ms] | p99 [ms] |",
             "|---|---|---|---|---|---|"]
    for mode, stages in (("rendered", RENDERED_STAGES), ("projection", PROJECTION_STAGES)):
        for s in stages:
            b = before[mode].get(s)
            old = f"{b[0]:.3f} | {b[1]:.3f}" if b else "- | -"
            lines.append(f"| {mode} | {s} | {old} | {res[mode][s]['median_ms']:.3f} | {res[mode][s]['p99_ms']:.3f} |")
    m = res["meets"]
    runs_r = ", ".join(f"{v:.1f}" for v in r["total"]["run_medians_ms"])
    runs_c = ", ".join(f"{v:.1f}" for v in r["total_cpu"]["run_medians_ms"])
    runs_p = ", ".join(f"{v:.3f}" for v in p["total"]["run_medians_ms"])
    lines += ["", f"Rendered stereo frame (tracking), median per run: {runs_r} ms (processor time {runs_c} ms); "
              f"target <= {TARGET_RENDERED_MS:g} ms (median run): {'met' if m['rendered'] else 'NOT met'}. "
              f"Projection stereo frame, median per run: {runs_p} ms; target <= {TARGET_PROJECTION_MS:g} ms "
              f"(median run): {'met' if m['projection'] else 'NOT met'}.", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="a few frames (for the test)")
    parser.add_argument("--frames", type=int, default=None, help="rendered stereo frames (default 60, quick 4)")
    parser.add_argument("--projection-frames", type=int, default=None, help="default 3000, quick 200")
    parser.add_argument("--repeat", type=int, default=None, help="runs per mode (default 3, quick 1)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=pathlib.Path, default=RESULTS, help="directory for benchmark_vision.json/.md")
    args = parser.parse_args(argv)
    frames = args.frames or (4 if args.quick else 60)
    pframes = args.projection_frames or (200 if args.quick else 2000)
    repeat = args.repeat or (1 if args.quick else 3)
    machine = {"cpus": os.cpu_count(), "load_avg": [round(v, 2) for v in os.getloadavg()],
               "python": platform.python_version(), "opencv": cv2.__version__}
    projection = _repeat(bench_projection, repeat, pframes, args.seed)
    try:
        rendered = _repeat(bench_rendered, repeat, frames, args.seed)
    except ConfigError as e:
        print(f"cannot render: {e}", file=sys.stderr)
        return 2
    machine["load_avg_end"] = [round(v, 2) for v in os.getloadavg()]
    res = {"machine": machine, "frames": frames, "projection_frames": pframes, "repeat": repeat, "seed": args.seed,
           "targets_ms": {"rendered": TARGET_RENDERED_MS, "projection": TARGET_PROJECTION_MS}, "before": BEFORE,
           "rendered": rendered, "projection": projection,
           "meets": {"rendered": float(np.median(rendered["total"]["run_medians_ms"])) <= TARGET_RENDERED_MS,
                     "projection": float(np.median(projection["total"]["run_medians_ms"])) <= TARGET_PROJECTION_MS}}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "benchmark_vision.json").write_text(json.dumps(res, indent=1) + "\n")
    (args.out / "benchmark_vision.md").write_text(markdown(res))
    print(markdown(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
