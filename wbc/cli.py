"""The ``wbc`` command.

``wbc run --strategy {vs,fi,vs-fi} --start X Y HEADING_DEG`` runs one whole trial
(:func:`wbc.trials.strategy_trial.run_trial`): the robot starts X m in front of the board, Y m to its side, turned
HEADING_DEG, and the py_trees executive runs the visual search, drive-up, deploy, visual servo, the strategy's insertion
attempts (up to 3), check, stow and back-away in simulated time. Each phase is printed as it happens; the verdict is
judged with the plant's ground truth (a plug in a neighbouring hole is a failure). ``--vision {render,project}``,
``--controller {qp,rmrc}``, ``--seed N``, ``--show-tree`` (print the tree first); with ``--json`` the last line is one
JSON object with ``success``, ``attempts``, ``sim_time_s``, ``attempt_times_s``, ``seed``, ``strategy``, ``start``,
``hole``, ``reason`` (null on success) and the attempts' phases. ``wbc demo`` is ``wbc run --strategy vs-fi --vision
render`` from the default start.

``wbc reach`` runs :func:`wbc.trials.demo.reach_demo` (an RMRC reach of the mobile WAM to the edge of the arm's reach,
the demo before the insertion existed), prints the tracking errors and manipulabilities about every 0.5 s and a summary,
and, unless the base is already locked, the same reach with the base locked (arm-only) for comparison; ``--json``
as above.

``wbc vision`` measures the stereo fiducial vision (SPEC 5, :func:`wbc.trials.vision_experiment.measure_vision`): the
board tag ``--distance`` m in front of the head's stereo pair (the pair aimed at its centre), turned ``--angle`` degrees
about its vertical axis, seen in ``--samples`` stereo frames, rendered and degraded (``--mode render``) or projected
with the fitted noise model (``--mode project``), each measured by the robot's perception with its (seeded, slightly
wrong) calibration. It prints a table of the estimate's errors against ground truth; ``--json`` makes the last line one
JSON object with the summary (``distance_m``, ``angle_deg``, ``mode``, ``samples``, ``detected``, ``pos_err_mean_m``,
``pos_err_std_m``, ``rot_err_mean_deg``, ``pixel_area``, ``ms_per_frame`` and more; null where undefined).

``wbc teleop [--host H] [--port P]`` serves the live plant in a browser page (:mod:`wbc.teleop`): the target gizmo,
RMRC or QP, a base lock, readouts, the stereo images with the detected tags and VS / FI / VS-FI / VF buttons; a taken
port is an error. ``wbc replay DIR/results.jsonl --trial ID`` re-simulates a campaign trial from its seed, checks it
against the record and plays it with a time slider (``--check``: compare only, exit status 1 on a mismatch).

Errors raised by the package print one line and exit with status 2.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
from collections.abc import Sequence

from wbc import __version__
from wbc.errors import ConfigError, WbcError
from wbc.trials.demo import BASES, ORIENTATION_TOL_DEG, POSITION_TOL_MM, reach_demo
from wbc.trials.insertion_trial import CONTROLLERS

# the trial's choices, kept here so that the parser does not import the executive (a test holds them equal)
STRATEGIES = ("vs", "fi", "vs-fi", "vf")
CAMPAIGNS = ("compare", "grid", "ablation", "line")
#: the ablation's rows (:data:`wbc.campaign.ablation.ROW_KEYS`; a test holds them equal)
ABLATION_ROWS = ("nominal", "board_pose", "calibration", "force_model", "grasp", "all", "all_targeted")
#: (flag, metavar, help) of the fault-rate options; each maps to the FaultRates field of the same name
FAULT_OPTIONS = (
    ("--heartbeat-loss-rate", "PER_S", "heartbeat drops (0.3 s each) per second of robot time (all: 1/60)"),
    ("--message-loss", "P", "probability that a request from the executive to a skill is lost (all: 0.02)"),
    ("--frame-drop", "P", "probability that a camera frame is dropped (all: 0.05)"),
    ("--occlusion-rate", "PER_S", "occlusions of the board tag (1 s each) per second (all: 1/60)"),
    ("--spike-rate", "PER_S", "spurious force readings (-45 N, 10 ms) per second (all: 1/120)"),
)
DEFAULT_START = (2.0, 0.5, 20.0)
FAULT_MODES = ("none", "all", "targeted")

# the vision experiment's constants, kept here so that the parser does not import it (it loads MuJoCo and OpenCV);
# a test holds them equal to wbc.trials.vision_experiment's
VISION_MODES = ("render", "project")
WORLDS = ("nominal", "varied")
MAX_DISTANCE_M = 10.0

_TABLE_PERIOD = 0.5  # [s] between printed rows


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wbc", description="Whole-body control of a mobile manipulator (the mobile WAM): force insertion demo, "
                                "RMRC reach, stereo vision accuracy.")
    parser.add_argument("--version", action="version", version=f"wbc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    run = sub.add_parser(
        "run", help="one whole trial: find the board, drive up, insert the plug (VS, FI, VS-FI or VF), stow, back away",
        description="Run one trial of an insertion strategy (SPEC 8-9) from a start pose relative to the board: "
                    "visual search, drive-up, deploy, visual servo, force insertion with retries, check, stow and "
                    "back-away, ticked by the py_trees executive in simulated time over the MuJoCo plant. Prints "
                    "the phases as they happen; the verdict is judged with the plant's ground truth.")
    _trial_options(run, default_vision="project")
    run.add_argument("--faults", choices=FAULT_MODES, default="none",
                     help="none (default); all: every fault at its stated rate; targeted: each fault once, inside the "
                          "phase it is meant to hit")
    run.add_argument("--strategy", choices=STRATEGIES, default="vs-fi", help="insertion strategy (default: vs-fi)")
    run.add_argument("--start", type=float, nargs=3, metavar=("X", "Y", "HEADING_DEG"), default=DEFAULT_START,
                     help="start pose: X m in front of the board, Y m to its side (+: the robot's left), heading "
                          f"in degrees (0: facing it); default {' '.join(f'{v:g}' for v in DEFAULT_START)}")
    demo = sub.add_parser(
        "demo", help="the VS-FI strategy with rendered vision from a default start pose (wbc run preset)",
        description="Run VS-FI (visual servo, then force insertion) with rendered stereo vision from the default "
                    f"start pose ({' '.join(f'{v:g}' for v in DEFAULT_START)}); the same as wbc run --strategy "
                    "vs-fi --vision render.")
    _trial_options(demo, default_vision="render")
    camp = sub.add_parser(
        "campaign", help="SPEC 10's experiments: the strategy comparison or the reliability grid, with faults",
        description="Run (or resume) a campaign of whole trials into --out DIR: results.jsonl (one JSON line per "
                    "trial, appended and flushed as it ends), report.md with SPEC 10's metrics, a success map and "
                    "the time distributions. compare: VS, FI, VS-FI and VF, --trials each, from the same seeded random "
                    "starts; grid: VS-FI from SPEC 10's start-pose grid (starts over 3 m away or with no tag in view "
                    "left out and listed); ablation: the grid once per uncertainty (nominal world, each variation "
                    "alone, all, all plus targeted faults) into DIR/<row>/, with the table in DIR/report.md "
                    "(--world and --faults are the rows' own there).")
    camp.add_argument("kind", choices=CAMPAIGNS, help="compare, grid, ablation or line")
    camp.add_argument("--out", required=True, metavar="DIR", help="campaign directory")
    camp.add_argument("--trials", type=int, default=30, help="trials per strategy (compare; default 30)")
    camp.add_argument("--max-trials", type=int, default=None, metavar="N",
                      help="stop after N more trials this run (quick runs; --resume continues)")
    camp.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    camp.add_argument("--vision", choices=VISION_MODES, default="project", help="default: project")
    camp.add_argument("--controller", choices=CONTROLLERS, default="qp", help="default: qp")
    camp.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    camp.add_argument("--world", choices=WORLDS, default="varied",
                      help="each trial's world drawn from its seed (varied) or today's (nominal); default: varied")
    camp.add_argument("--faults", choices=FAULT_MODES, default="none",
                      help="inject every fault at its stated rate (all; the rate options below override), each "
                           "fault once inside its phase (targeted), or none")
    for flag, meta, text in FAULT_OPTIONS:
        camp.add_argument(flag, type=float, default=None, metavar=meta, help=text)
    camp.add_argument("--rows", default=None, metavar="ROW,...",
                      help="ablation only: the rows to run, comma-separated, of " + ", ".join(ABLATION_ROWS)
                           + " (default: all)")
    camp.add_argument("--speeds", default=None, metavar="V,...",
                      help="line only: the line speeds [m/s], comma-separated (default 0,0.05,0.1,0.15,0.2)")
    camp.add_argument("--strategies", default=None, metavar="S,...",
                      help="line only: the strategies, comma-separated, of " + ", ".join(STRATEGIES)
                           + " (default vs-fi,vf)")
    camp.add_argument("--line-stops", action="store_true",
                      help="line only: the line stops and restarts at seeded times")
    camp.add_argument("--clutter", action="store_true",
                      help="compare and grid: every trial with assembled parts around the target hole and a pillar "
                           "beside the park, placed from its seed (qp only)")
    camp.add_argument("--resume", action="store_true", help="continue the campaign already in DIR")
    camp.add_argument("--backend", choices=("local", "ray"), default="local",
                      help="a local process pool (default) or Ray tasks (pip install '.[ray]')")
    camp.add_argument("--address", default=None, metavar="ADDR",
                      help="with --backend ray: join the running Ray cluster at ADDR (auto, the head's HOST:PORT, or "
                           "ray://HOST:PORT) instead of starting a local one; an address that does not answer is an "
                           "error within about 10 s, before any trial runs")
    camp.add_argument("--json", action="store_true", help="print the summary as one JSON object on the last line")
    reach = sub.add_parser(
        "reach", help="RMRC reach of the mobile WAM to a target at the edge of the arm's reach",
        description="Drive the mobile WAM's plug tip with RMRC to a seeded random target about 1 m from the shoulder, "
                    "printing tracking error and manipulability over time; compares with the base locked.")
    reach.add_argument("--seed", type=int, default=0, help="seed of the target's random direction (default: 0)")
    reach.add_argument("--base", choices=BASES, default="differential",
                       help="base model; 'locked' is the differential base held still (default: differential)")
    reach.add_argument("--duration", type=float, default=6.0, help="simulated time [s] (default: 6)")
    reach.add_argument("--no-compare", action="store_true", help="skip the comparison run with the base locked")
    reach.add_argument("--json", action="store_true",
                       help="print the run's figures as one JSON object on the last line")
    vision = sub.add_parser(
        "vision", help="stereo fiducial vision: the board tag's pose estimate against ground truth",
        description="Put the board tag D m in front of the stereo pair (aimed at its centre), turned DEG about its "
                    "vertical axis, take N stereo frames (each with a small seeded pose jitter) and print the errors "
                    "of the estimated tag pose against ground truth.")
    vision.add_argument("--distance", type=float, required=True, metavar="D",
                        help=f"camera-to-tag distance [m], in (0, {MAX_DISTANCE_M:g}]")
    vision.add_argument("--angle", type=float, default=0.0, metavar="DEG",
                        help="tag turned about its vertical axis [deg], within +-80 (default: 0)")
    vision.add_argument("--samples", type=int, default=20, metavar="N", help="stereo frames (default: 20)")
    vision.add_argument("--mode", choices=VISION_MODES, default="render",
                        help="render: rendered, degraded images through the full pipeline; project: projected "
                             "corners with the fitted noise model (default: render)")
    vision.add_argument("--seed", type=int, default=0,
                        help="seed of the image noise, the calibration error and the pose jitter (default: 0)")
    vision.add_argument("--json", action="store_true", help="print the summary as one JSON object on the last line")
    _viewer_parsers(sub)
    return parser


def _viewer_parsers(sub) -> None:
    tele = sub.add_parser(
        "teleop", help="the live simulation in a browser (viser): steer the arm, run VS, FI, VS-FI or VF",
        description="Serve the live MuJoCo plant in a browser page (viser) at http://HOST:PORT: a gizmo and inputs "
                    "for the end-effector target, RMRC or QP, a base lock, live readouts (manipulability, joint-limit "
                    "margin, force, controller status and tick time, loop rate), the stereo images with the detected "
                    "tags, and VS / FI / VS-FI / VF buttons that run a strategy from the current state. The simulation "
                    "runs in real time at 500 Hz; the scene is sent at 30 Hz, the camera images at 2 Hz. A taken "
                    "port is an error (never another port). Ctrl-C stops it.")
    _server_options(tele)
    tele.add_argument("--start", type=float, nargs=3, metavar=("X", "Y", "HEADING_DEG"), default=DEFAULT_START,
                      help=f"start pose as for wbc run (default {' '.join(f'{v:g}' for v in DEFAULT_START)})")
    tele.add_argument("--seed", type=int, default=0, help="plant and calibration seed (default 0)")
    tele.add_argument("--controller", choices=CONTROLLERS, default="qp", help="initial controller (default: qp)")
    tele.add_argument("--no-cameras", action="store_true", help="no camera images (e.g. without OpenGL)")
    rep = sub.add_parser(
        "replay", help="a campaign trial re-simulated from its seed and played with a time slider",
        description="Find trial ID in a campaign's results.jsonl, simulate it again from its seed (with the "
                    "campaign's faults), check that it matches the record (verdict, attempts, outcomes, hole, reason, "
                    "robot time) and play it in the browser with a time slider. --check: compare only, no server "
                    "(exit status 1 when it does not match).")
    rep.add_argument("results", metavar="DIR/results.jsonl", help="a campaign's results file")
    rep.add_argument("--trial", type=int, required=True, metavar="ID", help="the trial's trial_id")
    rep.add_argument("--controller", choices=CONTROLLERS, default=None,
                     help="which controller's run, where both ran into the directory")
    rep.add_argument("--check", action="store_true", help="re-simulate and compare only; do not serve")
    _server_options(rep)


def _server_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1; 0.0.0.0: all)")
    p.add_argument("--port", type=int, default=8080, help="port (default 8080)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="stop after S seconds of wall time (default: run until Ctrl-C)")
    p.add_argument("--json", action="store_true", help="print a summary as one JSON object on the last line")


def _fmt_time(t: float | None) -> str:
    return "not reached" if t is None else f"{t:.3f} s"


def _print_table(result: dict) -> None:
    print(f"{'t [s]':>6} {'pos err [mm]':>13} {'ori err [deg]':>14} {'M whole':>8} {'M arm':>7} "
          f"{'base x [m]':>10} {'base y [m]':>10} {'travel [m]':>10}")
    samples = result["samples"]
    every = max(1, int(round(_TABLE_PERIOD / result["dt_s"])))
    rows = samples[::every]
    if rows[-1] is not samples[-1]:
        rows.append(samples[-1])
    for s in rows:
        x, y, _ = s["base_pose"]
        print(f"{s['t']:6.2f} {s['position_error_mm']:13.3f} {s['orientation_error_deg']:14.3f} "
              f"{s['manipulability']:8.4f} {s['arm_manipulability']:7.4f} {x:10.3f} {y:10.3f} "
              f"{s['base_travel_m']:10.3f}")


def _trial_options(p: argparse.ArgumentParser, default_vision: str) -> None:
    p.add_argument("--seed", type=int, default=0, help="seed of the plant's noise and the calibration error "
                                                      "(default: 0)")
    p.add_argument("--vision", choices=VISION_MODES, default=default_vision,
                   help=f"rendered images through the tag detector, or projected corners (default: {default_vision})")
    p.add_argument("--controller", choices=CONTROLLERS, default="qp",
                   help="controller of the arm and whole-body moves (default: qp)")
    p.add_argument("--world", choices=WORLDS, default="varied",
                   help="the trial's world: drawn from the seed (varied: board pose, holes, grasp, fins, calibration "
                        "errors) or today's fixed one (nominal); default: varied")
    p.add_argument("--board", type=float, nargs=3, metavar=("DY", "DZ", "YAW_DEG"), default=None,
                   help="the board's offset from its nominal pose: DY m along the car (|DY| <= 0.3), DZ m up "
                        "(|DZ| <= 0.05), YAW_DEG about the vertical (|YAW| <= 10); the rest follows --world")
    p.add_argument("--line-speed", type=float, default=0.0, metavar="V",
                   help="the board rides a line moving along it at V m/s (0 to 0.25, with a seeded ripple of up to "
                        "10 %%; default 0: the still board); the robot is not told")
    p.add_argument("--line-stops", action="store_true",
                   help="the line stops and restarts at seeded times (needs --line-speed above 0)")
    p.add_argument("--clutter", action="store_true",
                   help="assembled parts on the board around the target hole and a pillar beside the park, placed "
                        "from the seed; the robot knows their drawing and its QP keeps the arm off them (qp only)")
    p.add_argument("--show-tree", action="store_true", help="print the behaviour tree before the run")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object on the last line")


def _print_summary(r: dict) -> None:
    p = r["target_position_m"]
    print(f"base {r['base']}, seed {r['seed']}: target at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m, "
          f"{r['reach_m']:.2f} m from the shoulder")
    print(f"  final error          {r['final_position_error_mm']:.4f} mm, {r['final_orientation_error_deg']:.4f} deg")
    print(f"  within {POSITION_TOL_MM:g} mm / {ORIENTATION_TOL_DEG:g} deg from {_fmt_time(r['time_to_converge_s'])}")
    print(f"  manipulability       whole body min {r['min_manipulability']:.4f}, final {r['final_manipulability']:.4f}")
    print(f"                       arm alone  min {r['min_arm_manipulability']:.4f}, final "
          f"{r['final_arm_manipulability']:.4f} (start {r['initial_arm_manipulability']:.4f})")
    print(f"  base                 travelled {r['base_travel_m']:.3f} m, ended {r['base_displacement_m']:.3f} m from "
          "its start")


def _figures(result: dict) -> dict:
    return {k: v for k, v in result.items() if k != "samples"}


def _reach(args: argparse.Namespace) -> int:
    result = reach_demo(seed=args.seed, base=args.base, duration=args.duration)
    print(f"RMRC reach, mobile WAM, {args.base} base, seed {args.seed}, dt {result['dt_s'] * 1e3:g} ms")
    _print_table(result)
    print()
    _print_summary(result)
    out = _figures(result)
    if args.base != "locked" and not args.no_compare:
        locked = reach_demo(seed=args.seed, base="locked", duration=args.duration)
        print()
        print("the same reach with the base locked (arm only):")
        _print_summary(locked)
        print()
        print(f"arm-alone manipulability, base unlocked vs locked: min {result['min_arm_manipulability']:.4f} vs "
              f"{locked['min_arm_manipulability']:.4f}, final {result['final_arm_manipulability']:.4f} vs "
              f"{locked['final_arm_manipulability']:.4f}")
        out["locked_base"] = _figures(locked)
    if args.json:
        print(json.dumps(out, allow_nan=False))
    return 0


def print_trial(r: dict) -> None:
    """The human summary of a trial: attempts and the verdict."""
    for a in r["attempt_results"]:
        print(f"attempt {a['index']}: {a['outcome']} ({a['duration']:.2f} s)")
    verdict = "SUCCESS" if r["success"] else "FAILURE"
    where = f"the plug is in the {r['hole']} hole" if r["hole"] else "no plug in the board"
    times = ", ".join(f"{t:.2f}" for t in r["attempt_times_s"]) or "-"
    print(f"{verdict}: {where} (ground truth); {r['attempts']} attempt{'s' if r['attempts'] != 1 else ''} "
          f"(times {times} s), {r['sim_time_s']:.2f} s simulated"
          + ("" if r["success"] else f"; reason: {r['reason']}"))


def _run(args: argparse.Namespace, strategy: str | None = None, start=None) -> int:
    from wbc.trials.strategy_trial import run_trial, trial_world

    world = args.world
    if args.board is not None:
        world = trial_world(world, args.seed).with_board(*args.board)
    rec = run_trial(strategy or args.strategy, start if start is not None else args.start, seed=args.seed,
                    vision=args.vision, controller=args.controller, say=lambda text: print(text, flush=True),
                    on_tree=print if args.show_tree else None, faults=getattr(args, "faults", "none"),
                    world=world, line_speed=args.line_speed, line_stops=args.line_stops, clutter=args.clutter)
    print_trial(rec)
    if rec["clutter"] is not None:
        print(f"arm-obstacle contacts: {rec['arm_obstacle_contacts']} control periods (ground truth)")
    if args.json:
        keep = {k: v for k, v in rec.items() if k not in ("phases", "events")}
        print(json.dumps(keep, allow_nan=False))
    return 0


def _demo(args: argparse.Namespace) -> int:
    return _run(args, "vs-fi", DEFAULT_START)


def _mm(v: float | None, fmt: str = ".2f") -> str:
    return "-" if v is None else format(1e3 * v, fmt)


def print_vision(s: dict) -> None:
    """The human table of a :meth:`wbc.trials.vision_experiment.VisionResult.summary`: one row per figure, with
    units."""
    deg = s["degradation"]
    how = (f"rendered, degraded (contrast {deg[0]:g}, blur {deg[1]:g} px, noise {deg[2]:g} grey)" if deg is not None
           else "rendered, clean" if s["mode"] == "render" else "projected corners, fitted noise")
    extras = "".join(t for t, on in ((", calibration error", s["calibration_error"]), (", pose jitter", s["jitter"]))
                     if on)
    print(f"Stereo vision, board tag at {s['distance_m']:g} m turned {s['angle_deg']:g} deg: {s['samples']} frames, "
          f"{how}, seed {s['seed']}{extras}")
    rows = [
        ("detected (board pose)", f"{s['detected']} / {s['samples']}", f"({100.0 * s['detection_rate']:.0f} %)"),
        ("position error, mean", _mm(s["pos_err_mean_m"]), "mm"),
        ("position error, max", _mm(s["pos_err_max_m"]), "mm"),
        ("position spread (std)", _mm(s["pos_err_std_m"]), "mm (largest axis)"),
        ("position bias |mean|", _mm(s["pos_bias_m"]), "mm"),
        ("depth error, mean", _mm(s["depth_err_mean_m"], "+.2f"), "mm"),
        ("rotation error, mean", "-" if s["rot_err_mean_deg"] is None else f"{s['rot_err_mean_deg']:.2f}", "deg"),
        ("tag pixel area (left)", "-" if s["pixel_area"] is None else f"{s['pixel_area']:.0f}", "px^2"),
        ("time per stereo frame", f"{s['ms_per_frame']:.1f}", "ms (median)"),
    ]
    for name, value, unit in rows:
        print(f"  {name:24s} {value:>10s} {unit}")


def _vision(args: argparse.Namespace) -> int:
    from wbc.trials.vision_experiment import measure_vision

    res = measure_vision(args.distance, args.angle, samples=args.samples, mode=args.mode, seed=args.seed,
                         progress=True)
    summary = res.summary()
    print_vision(summary)
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    return 0


def fault_rates(args: argparse.Namespace) -> dict | None:
    """The campaign's fault rates from --faults and the rate options (None: no faults)."""
    from wbc.campaign.faults import FaultRates, TargetedFaults

    if args.faults == "targeted":
        return TargetedFaults().to_dict()
    given = {flag.lstrip("-").replace("-", "_"): getattr(args, flag.lstrip("-").replace("-", "_"))
             for flag, _, _ in FAULT_OPTIONS}
    given = {k: v for k, v in given.items() if v is not None}
    rates = FaultRates.all_on(**given) if args.faults == "all" else FaultRates(**given)
    return rates.to_dict() if rates.any else None


def _campaign(args: argparse.Namespace) -> int:
    from wbc.campaign.strategies import run_strategy_campaign

    if args.address is not None and args.backend != "ray":
        raise ConfigError(f"--address {args.address} joins a Ray cluster: it needs --backend ray (the local backend "
                          "runs on this machine)")
    if args.clutter and args.kind in ("ablation", "line"):
        raise ConfigError(f"--clutter is an option of the compare and grid campaigns; not of {args.kind}")
    if args.kind == "ablation":
        return _ablation(args)
    if args.kind == "line":
        return _line(args)
    if args.speeds is not None or args.strategies is not None or args.line_stops:
        raise ConfigError("--speeds, --strategies and --line-stops are options of the line campaign only")
    if args.rows is not None:
        raise ConfigError("--rows is an option of the ablation campaign only")
    summary = run_strategy_campaign(args.kind, args.out, trials=args.trials, max_trials=args.max_trials,
                                    workers=args.workers, vision=args.vision, controller=args.controller,
                                    seed=args.seed, faults=fault_rates(args), resume=args.resume, world=args.world,
                                    backend=args.backend, address=args.address, clutter=args.clutter)
    print(f"{summary['done']} of {summary['planned']} trials done; report: {pathlib.Path(args.out) / 'report.md'}")
    for name, m in summary["groups"].items():
        print(f"  {name}: {m['successes']} / {m['trials']} successes, {m['failed_attempts']} failed attempts, "
              f"{_fmt_s(m['attempt_time_mean_s'])} s per attempt")
    _print_cost(summary["cost"])
    if args.json:
        print(json.dumps({k: v for k, v in summary.items() if k != "config"}, allow_nan=False))
    return 0


def _line(args: argparse.Namespace) -> int:
    from wbc.campaign.line import DEFAULT_SPEEDS, DEFAULT_STRATEGIES, run_line_campaign

    if args.rows is not None or args.faults != "none":
        raise ConfigError("the line campaign takes no --rows or --faults (its options: --speeds, --strategies, "
                          "--line-stops, --trials, --world)")
    try:
        speeds = (DEFAULT_SPEEDS if args.speeds is None
                  else tuple(float(v) for v in args.speeds.split(",") if v.strip()))
    except ValueError as e:
        raise ConfigError(f"--speeds must be comma-separated speeds [m/s]; got {args.speeds!r}") from e
    strategies = (DEFAULT_STRATEGIES if args.strategies is None
                  else tuple(s.strip() for s in args.strategies.split(",") if s.strip()))
    summary = run_line_campaign(args.out, speeds=speeds, strategies=strategies, trials=args.trials,
                                stops=args.line_stops, world=args.world, vision=args.vision,
                                controller=args.controller, seed=args.seed, workers=args.workers,
                                resume=args.resume, backend=args.backend, address=args.address,
                                max_trials=args.max_trials)
    print(f"line: {summary['done']} of {summary['planned']} trials done; report: "
          f"{pathlib.Path(args.out) / 'report.md'}")
    for r in summary["rows"]:
        print(f"  {r['speed']:g} m/s {r['strategy'].upper()}: {r['successes']} / {r['trials']} successes, "
              f"{_fmt_s(r['attempts_per_success'])} attempts per success, {_fmt_s(r['attempt_time_mean_s'])} s per "
              "attempt")
    for t in summary["breaks"]:
        print(f"  {t}")
    _print_cost(summary["cost"])
    if args.json:
        print(json.dumps({k: v for k, v in summary.items() if k != "config"}, allow_nan=False))
    return 0


def _ablation(args: argparse.Namespace) -> int:
    from wbc.campaign.ablation import run_ablation

    if args.world != "varied" or args.faults != "none":
        raise ConfigError("the ablation sets each row's world and faults itself: leave out --world and --faults "
                          "(choose rows with --rows)")
    rows = None if args.rows is None else [r.strip() for r in args.rows.split(",") if r.strip()]
    summary = run_ablation(args.out, rows=rows, workers=args.workers, vision=args.vision, controller=args.controller,
                           seed=args.seed, resume=args.resume, backend=args.backend, address=args.address,
                           max_trials=args.max_trials)
    print(f"ablation: report {pathlib.Path(args.out) / 'report.md'}")
    for key, r in summary["rows"].items():
        print(f"  {key}: {r.get('successes', 0)} / {r.get('trials', 0)} successes, "
              f"{_fmt_s(r.get('attempts_per_success'))} attempts per success")
    _print_cost(summary["cost"])
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    return 0


def _fmt_s(v) -> str:
    return "-" if v is None else f"{v:.2f}"


def _print_cost(cost: dict) -> None:
    """One line of a campaign's computing cost (:func:`wbc.campaign.cost.cost_summary`)."""
    if cost["timed"]:
        print(f"  computing: {_fmt_s(cost['computing_median_s'])} s per trial (median), "
              f"{cost['computing_total_s']:.0f} s in all; real-time factor {_fmt_s(cost['real_time_factor_median'])}x "
              f"(median); worker processes: {cost['worker_processes']}, hosts: {cost['hosts']}")


def _teleop(args: argparse.Namespace) -> int:
    from wbc.teleop.commands import teleop_command

    return teleop_command(args)


def _replay(args: argparse.Namespace) -> int:
    from wbc.teleop.commands import replay_command

    return replay_command(args)


_COMMANDS = {"run": _run, "demo": _demo, "campaign": _campaign, "reach": _reach, "vision": _vision,
             "teleop": _teleop, "replay": _replay}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``wbc`` console script; returns the exit status."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return _COMMANDS[args.command](args)
    except WbcError as e:
        print(f"wbc: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
