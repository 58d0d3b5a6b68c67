"""Per-tick cost and tracking error of wbc's controllers and of the peer IK libraries, on the mobile WAM, in one run.

Every controller tracks the same moving target (a slow figure-eight in front of the robot with a rocking orientation,
from the same start configuration) at dt = 2 ms. One tick is everything a control loop does: kinematics at the
current configuration, build, solve, integrate the command over dt. The script times each tick with
``time.perf_counter_ns`` (garbage collection paused while timing) after a warm-up, and records the position and
orientation error to the target at every tick so that speed cannot be bought by doing less.

Rows: ``wbc.RMRC``; ``wbc.QPController`` on every backend ``wbc.available_backends()`` lists (its proxsuite fast path
first); ``wbc.PlacoController``; pink (every installed qpsolvers backend) and mink (likewise). wbc's controllers drive
the differential base through (v, omega); pink and mink see the planar base as three independent joints (see
examples/peers.py for how each peer is set up).

    python examples/benchmark_controllers.py            # 3 rounds of 2000 timed ticks per controller
    python examples/benchmark_controllers.py --quick    # one round of a few hundred, for tests
Writes examples/results/benchmark_controllers.{json,md} (or under --out).
"""

from __future__ import annotations

import argparse
import gc
import importlib.metadata
import json
import math
import os
import pathlib
import platform
import sys
import time

import numpy as np
from wbc.sim.paths import MOBILE_WAM_XML
from wbc.sim.urdf import MOBILE_WAM_URDF

import wbc

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from peers import MinkAdapter, PinkAdapter, WbcAdapter, figure_eight  # noqa: E402

DT = 0.002
BASE_JOINTS = ("base_x", "base_y", "base_yaw")
ARM_NOMINAL = np.array([0.0, 0.5, 0.0, 1.7, 0.0, 0.6, 0.0])  # elbow bent, tool in front of the base
RMRC_TERMS = "damped pseudo-inverse pose law, null-space manipulability climb, uniform scaling into velocity limits"
PLACO_TERMS = ("frame task, arm-manipulability climb (JointsTask pull), joint limits, velocity limits, base rows "
               "(no-slip equality, forward-speed bound)")
TARGETS = {"qp_median_us": 30.0, "qp_speedup_vs_fastest_peer": 3.0, "rmrc_median_us": 15.0}


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def _qp_backends() -> list[str]:
    if hasattr(wbc, "available_backends"):
        return list(wbc.available_backends())
    return ["proxsuite"]


def _peer_backends() -> list[str]:
    try:
        import qpsolvers
    except ImportError:
        return []
    return list(qpsolvers.available_solvers)


def controller_specs(robot: wbc.RobotModel, q0: np.ndarray) -> list[tuple[str, str, object]]:
    """(controller, backend, factory) for every row; a factory returns an adapter or raises ImportError."""
    specs: list[tuple[str, str, object]] = [
        ("wbc.RMRC", "-", lambda: WbcAdapter(wbc.RMRC(robot, dt=DT), robot, q0, "wbc.RMRC", terms=RMRC_TERMS)),
    ]
    if hasattr(wbc, "QPController"):
        for b in _qp_backends():
            specs.append(("wbc.QPController", b, lambda b=b: WbcAdapter(wbc.QPController(robot, dt=DT, solver=b),
                                                                         robot, q0, "wbc.QPController", b)))
        # the same controller calling its solver on every tick (no interior shortcut), so that the solver's own
        # share of the tick shows
        specs.append(("wbc.QPController", "daqp, solver every tick",
                      lambda: WbcAdapter(wbc.QPController(robot, dt=DT, solver="daqp", interior_shortcut=False),
                                         robot, q0, "wbc.QPController", "daqp, solver every tick")))
    else:
        specs.append(("wbc.QPController", "-", None))

    def placo_row():
        from wbc.control.placo_controller import PlacoController
        return WbcAdapter(PlacoController(robot, dt=DT), robot, q0, "wbc.PlacoController", "placo (eiquadprog)",
                          terms=PLACO_TERMS)

    specs.append(("wbc.PlacoController", "placo (eiquadprog)", placo_row))
    backends = _peer_backends() or ["-"]
    for b in backends:
        specs.append(("pink", b, lambda b=b: PinkAdapter(MOBILE_WAM_URDF, q0, DT, b)))
    for b in backends:
        specs.append(("mink", b, lambda b=b: MinkAdapter(MOBILE_WAM_XML, robot.joint_names, q0, DT, b)))
    return specs


def measure(adapter, targets: list[np.ndarray], warmup: int, robot: wbc.RobotModel) -> dict:
    """Time every tick and record the tracking error (measured before each tick, against that tick's target)."""
    times = np.zeros(len(targets) - warmup, dtype=np.int64)
    pos_err = np.zeros(len(targets) - warmup)
    ang_err = np.zeros(len(targets) - warmup)
    fallbacks = 0
    shortcuts = 0
    error = ""
    gc.collect()
    gc.disable()
    try:
        for k, T in enumerate(targets):
            if k >= warmup:
                e = wbc.pose_error(robot.fk(adapter.q_wbc()), T)
                pos_err[k - warmup] = np.linalg.norm(e[:3])
                ang_err[k - warmup] = math.asin(min(1.0, float(np.linalg.norm(e[3:]))))
            t0 = time.perf_counter_ns()
            adapter.tick(T)
            t1 = time.perf_counter_ns()
            if k >= warmup:
                times[k - warmup] = t1 - t0
            status = getattr(getattr(adapter, "ctrl", None), "status", "ok")
            if status not in ("ok", "solved"):
                fallbacks += 1
            if k >= warmup and getattr(getattr(adapter, "ctrl", None), "last_shortcut", False):
                shortcuts += 1
    except Exception as exc:  # a peer giving up (no solution, limits) ends its row, not the benchmark
        error = f"{type(exc).__name__}: {exc}".splitlines()[0][:200]
        n = max(k - warmup, 0)
        times, pos_err, ang_err = times[:n], pos_err[:n], ang_err[:n]
    finally:
        gc.enable()
    row = {"ticks_timed": int(len(times)), "fallback_ticks": fallbacks, "shortcut_ticks": shortcuts,
           "_us": times / 1e3}
    if len(times):
        row.update(mean_err_mm=float(pos_err.mean() * 1e3), max_err_mm=float(pos_err.max() * 1e3),
                   mean_err_deg=float(np.degrees(ang_err.mean())))
    if error:
        row["error"] = error
    return row


def pool(runs: list[dict]) -> dict:
    """One row from the repeats of a controller: timing statistics over all their ticks, the median of each repeat,
    the tracking figures of the first repeat (every repeat tracks the same trajectory from the same start)."""
    row = {k: v for k, v in runs[0].items() if k != "_us"}
    us = np.concatenate([r["_us"] for r in runs])
    row["ticks_timed"] = int(len(us))
    row["fallback_ticks"] = sum(r["fallback_ticks"] for r in runs)
    row["shortcut_ticks"] = sum(r["shortcut_ticks"] for r in runs)
    if len(us):
        row.update(median_us=float(np.median(us)), p99_us=float(np.percentile(us, 99)), mean_us=float(us.mean()),
                   repeat_medians_us=[float(np.median(r["_us"])) for r in runs if len(r["_us"])])
    errors = [r["error"] for r in runs if "error" in r]
    if errors:
        row["error"] = errors[0]
    return row


def _cell(row: dict, key: str, fmt: str) -> str:
    return format(row[key], fmt) if key in row else "-"


def markdown(rows: list[dict], meta: dict) -> str:
    lines = [
        f"Per-tick cost on the mobile WAM ({meta['nq']} joints: planar base x, y, yaw + 7-DOF arm), dt = "
        f"{meta['dt'] * 1e3:g} ms, {meta['ticks']} timed ticks after {meta['warmup']} warm-up ticks in each of "
        f"{meta['repeats']} rounds over all controllers (order reversed every other round), tracking a "
        f"figure-eight (+-{meta['trajectory']['amplitude_m'] * 100:g} cm, period {meta['trajectory']['period_s']:g} s, "
        f"orientation rocking +-{meta['trajectory']['yaw_amplitude_deg']:g} deg), seed {meta['seed']}. A tick is "
        "kinematics + build + solve + integrate; error is measured before each tick against that tick's target.",
        "",
        "| controller | backend | base model | median [us] | p99 [us] | mean [us] | median per round [us] | "
        "mean error [mm] | max error [mm] | mean error [deg] | terms per tick | note |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---|---|",
    ]
    for r in rows:
        note = r.get("error", "")
        if r.get("fallback_ticks"):
            note = (note + "; " if note else "") + f"{r['fallback_ticks']} fallback ticks"
        if r.get("shortcut_ticks"):
            share = 100.0 * r["shortcut_ticks"] / max(r["ticks_timed"], 1)
            note = (note + "; " if note else "") + f"solver skipped on {share:.0f}% of ticks (interior minimiser)"
        lines.append(f"| {r['controller']} | {r['backend']} | {r.get('base', '-')} | {_cell(r, 'median_us', '.1f')} | "
                     f"{_cell(r, 'p99_us', '.1f')} | {_cell(r, 'mean_us', '.1f')} | "
                     f"{' / '.join(f'{m:.1f}' for m in r.get('repeat_medians_us', [])) or '-'} | "
                     f"{_cell(r, 'mean_err_mm', '.2f')} | "
                     f"{_cell(r, 'max_err_mm', '.2f')} | {_cell(r, 'mean_err_deg', '.3f')} | {r.get('terms', '-')} | "
                     f"{note} |")
    lines += ["", meta["verdict"], ""]
    return "\n".join(lines)


def verdict(rows: list[dict]) -> tuple[str, dict]:
    """The issue's speed targets, checked against this run."""
    def best(name):
        vals = [r["median_us"] for r in rows if r["controller"] == name and "median_us" in r and "error" not in r]
        return min(vals) if vals else None

    import inspect

    default = inspect.signature(wbc.QPController).parameters["solver"].default

    def qp_row(backend):
        vals = [r["median_us"] for r in rows if r["controller"] == "wbc.QPController" and r.get("backend") == backend
                and "median_us" in r and "error" not in r]
        return vals[0] if vals else None

    qp, rmrc = qp_row(default), best("wbc.RMRC")
    others = [(r["backend"], r["median_us"]) for r in rows if r["controller"] == "wbc.QPController"
              and r.get("backend") != default and "median_us" in r and "error" not in r]
    peers = [v for v in (best("pink"), best("mink")) if v is not None]
    fastest_peer = min(peers) if peers else None
    out = {"qp_default_solver": default, "qp_median_us": qp, "rmrc_median_us": rmrc,
           "fastest_peer_median_us": fastest_peer,
           "qp_speedup_vs_fastest_peer": (fastest_peer / qp) if (qp and fastest_peer) else None}
    parts = []
    if qp is None:
        parts.append("wbc.QPController: missing")
    else:
        parts.append(f"QP median {qp:.1f} us with its default solver {default} (target <= "
                     f"{TARGETS['qp_median_us']:g}: {'met' if qp <= TARGETS['qp_median_us'] else 'NOT met'}; other "
                     f"backends: " + ", ".join(f"{b} {m:.1f} us" for b, m in others) + ")")
        if out["qp_speedup_vs_fastest_peer"] is not None:
            s = out["qp_speedup_vs_fastest_peer"]
            parts.append(f"{s:.1f}x faster than the fastest of pink and mink ({fastest_peer:.1f} us; target >= "
                         f"{TARGETS['qp_speedup_vs_fastest_peer']:g}x: "
                         f"{'met' if s >= TARGETS['qp_speedup_vs_fastest_peer'] else 'NOT met'})")
    if rmrc is not None:
        parts.append(f"RMRC median {rmrc:.1f} us (target <= {TARGETS['rmrc_median_us']:g}: "
                     f"{'met' if rmrc <= TARGETS['rmrc_median_us'] else 'NOT met'})")
    return "Targets (issue 3): " + "; ".join(parts) + ".", out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="a few hundred ticks per controller (for tests)")
    parser.add_argument("--ticks", type=int, default=None, help="timed ticks per controller (default 2000; quick 300)")
    parser.add_argument("--warmup", type=int, default=None, help="untimed ticks first (default 200; quick 50)")
    parser.add_argument("--seed", type=int, default=0, help="start configuration perturbation and trajectory phase")
    parser.add_argument("--repeats", type=int, default=3,
                        help="rounds over all controllers, order reversed every other round (default 3; quick 1)")
    parser.add_argument("--out", default=str(pathlib.Path(__file__).resolve().parent / "results"),
                        help="directory for benchmark_controllers.json and .md")
    args = parser.parse_args(argv)
    ticks = args.ticks or (300 if args.quick else 2000)
    warmup = args.warmup if args.warmup is not None else (50 if args.quick else 200)
    if ticks <= 0 or warmup < 0:
        parser.error("--ticks must be positive and --warmup non-negative")
    if args.quick and "--repeats" not in (argv if argv is not None else sys.argv):
        args.repeats = 1
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")

    rng = np.random.default_rng(args.seed)
    robot = wbc.RobotModel.from_urdf(MOBILE_WAM_URDF, "ee", base_joints=BASE_JOINTS, base="differential")
    q0 = np.zeros(robot.nq)
    q0[robot.arm_idx] = ARM_NOMINAL + rng.uniform(-0.1, 0.1, len(ARM_NOMINAL))
    phase = float(rng.uniform(-0.3, 0.3))
    traj = {"amplitude_m": 0.12, "period_s": 8.0, "yaw_amplitude_deg": 10.0, "phase_rad": phase}
    T0 = robot.fk(q0)
    targets = figure_eight(T0, warmup + ticks, DT, amplitude=traj["amplitude_m"], period=traj["period_s"],
                           yaw_amplitude=math.radians(traj["yaw_amplitude_deg"]), phase=phase)
    # start on the trajectory: move the first target onto the start pose so no controller begins with a jump
    offset = T0[:3, 3] - targets[0][:3, 3]
    for T in targets:
        T[:3, 3] += offset

    # every controller is timed in each of --repeats rounds, the order reversed every other round, so that a
    # host whose speed drifts during the run (this one varies by 1.5x over minutes) weighs on all rows alike
    specs = controller_specs(robot, q0)
    runs: dict[int, list[dict]] = {i: [] for i in range(len(specs))}
    rows: list[dict | None] = [None] * len(specs)
    for rep in range(args.repeats):
        order = range(len(specs)) if rep % 2 == 0 else reversed(range(len(specs)))
        for i in order:
            controller, backend, factory = specs[i]
            row = {"controller": controller, "backend": backend}
            if factory is None:
                row["error"] = "missing: this wbc has no QPController"
                rows[i] = row
                continue
            try:
                adapter = factory()
            except ImportError as exc:
                row["error"] = f"not installed: {exc}"
                rows[i] = row
                continue
            row["base"] = adapter.base
            row["terms"] = adapter.terms
            row.update(measure(adapter, targets, warmup, robot))
            runs[i].append(row)
    for i, (controller, backend, _) in enumerate(specs):
        if runs[i]:
            rows[i] = pool(runs[i])
        row = rows[i]
        print(f"{controller} [{backend}]: median {row.get('median_us', float('nan')):.1f} us, "
              f"p99 {row.get('p99_us', float('nan')):.1f} us, mean error {row.get('mean_err_mm', float('nan')):.2f} mm"
              + (f"  ({row['error']})" if "error" in row else ""))

    text, summary = verdict(rows)
    meta = {
        "dt": DT, "ticks": ticks, "warmup": warmup, "repeats": args.repeats, "seed": args.seed, "nq": robot.nq,
        "nv": robot.nv,
        "robot": "mobile_wam (sim/assets/mobile_wam.urdf generated from mobile_wam.xml)",
        "q0": q0.tolist(), "trajectory": traj, "targets": TARGETS, "summary": summary, "verdict": text,
        "machine": {"python": platform.python_version(), "machine": platform.machine(), "cpus": os.cpu_count(),
                    "system": platform.system()},
        "versions": {d: _version(d) for d in ("wbc", "numpy", "pin", "placo", "pin-pink", "mink", "mujoco",
                                              "qpsolvers", "proxsuite", "daqp")},
    }
    md = markdown(rows, meta)
    print()
    print(md)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "benchmark_controllers.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2) + "\n")
    (out / "benchmark_controllers.md").write_text(md)
    print(f"wrote {out / 'benchmark_controllers.json'} and {out / 'benchmark_controllers.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
