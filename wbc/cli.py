"""The ``wbc`` command.

``wbc demo`` runs :func:`wbc.demo.reach_demo` (an RMRC reach of the mobile WAM to the edge of the arm's reach), prints
the tracking errors and manipulabilities about every 0.5 s and a summary, and, unless the base is already locked,
the same reach with the base locked (arm-only) for comparison. ``--json`` makes the last line printed one JSON object
with the run's figures (no per-tick samples). Errors raised by the package print one line and exit with status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from . import __version__
from .demo import BASES, ORIENTATION_TOL_DEG, POSITION_TOL_MM, reach_demo
from .errors import WbcError

_TABLE_PERIOD = 0.5  # [s] between printed rows


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wbc", description="Whole-body control of a mobile manipulator (the mobile WAM): RMRC baseline demo.")
    parser.add_argument("--version", action="version", version=f"wbc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = sub.add_parser(
        "demo", help="RMRC reach of the mobile WAM to a target at the edge of the arm's reach",
        description="Drive the mobile WAM's plug tip with RMRC to a seeded random target about 1 m from the shoulder, "
                    "printing tracking error and manipulability over time; compares with the base locked.")
    demo.add_argument("--seed", type=int, default=0, help="seed of the target's random direction (default: 0)")
    demo.add_argument("--base", choices=BASES, default="differential",
                      help="base model; 'locked' is the differential base held still (default: differential)")
    demo.add_argument("--duration", type=float, default=6.0, help="simulated time [s] (default: 6)")
    demo.add_argument("--no-compare", action="store_true", help="skip the comparison run with the base locked")
    demo.add_argument("--json", action="store_true", help="print the run's figures as one JSON object on the last line")
    return parser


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


def _demo(args: argparse.Namespace) -> int:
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


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``wbc`` console script; returns the exit status."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return _demo(args)
    except WbcError as e:
        print(f"wbc: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
