"""``wbc teleop`` and ``wbc replay`` (the parser is in :mod:`wbc.cli`)."""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
import time

from wbc.errors import ConfigError
from wbc.teleop.server import check_port


def _serve(app, duration: float | None, banner: str) -> None:
    """Run ``app`` until Ctrl-C or ``duration`` [s]."""
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise ConfigError(f"--duration must be a positive number of seconds; got {duration}")
    app.start()
    print(f"{banner}: open {app.url} in a browser (Ctrl-C stops)", flush=True)
    done = threading.Event()
    try:
        done.wait(duration)
    except KeyboardInterrupt:
        print("stopping", flush=True)


def teleop_command(args: argparse.Namespace) -> int:
    from wbc.teleop.app import TeleopApp

    check_port(args.port)
    app = TeleopApp(host=args.host, port=args.port, start=tuple(args.start), seed=args.seed,
                    controller=args.controller, cameras=not args.no_cameras)
    try:
        _serve(app, args.duration, "wbc teleop")
        tick = app.session.clock.stats()
    finally:
        app.stop()
    print(f"loop: {tick.rate_hz:.1f} Hz (nominal {tick.nominal_hz:.0f}), late p99 {tick.late_p99_ms:.2f} ms, "
          f"max {tick.late_max_ms:.2f} ms over the last {tick.window_s:.1f} s; {tick.overruns} overrun(s)")
    if args.json:
        print(json.dumps({"url": app.url, "tick": tick.to_dict(), "steps": app.session.steps}, allow_nan=False))
    return 0


def replay_command(args: argparse.Namespace) -> int:
    from wbc.trials.replay import load_trial, resimulate

    check_port(args.port)
    stored, config = load_trial(args.results, args.trial, args.controller)
    print(f"re-simulating trial {args.trial} ({stored['strategy']}, {stored['controller']}, seed {stored['seed']}, "
          f"{stored.get('sim_time_s', 0.0):.1f} s of robot time) ...", flush=True)
    t0 = time.perf_counter()
    rec = resimulate(stored, config)
    wall = time.perf_counter() - t0
    verdict = "matches the record" if rec.matches else "does NOT match the record: " + "; ".join(rec.mismatches)
    print(f"replay {verdict} ({len(rec.times)} frames, {wall:.1f} s to simulate)", flush=True)
    summary = {"trial_id": args.trial, "matches": rec.matches, "mismatches": rec.mismatches,
               "frames": len(rec.times), "sim_time_s": rec.record["sim_time_s"], "success": rec.record["success"]}
    if not args.check:
        from wbc.teleop.replay_app import ReplayApp

        app = ReplayApp(rec, host=args.host, port=args.port)
        try:
            _serve(app, args.duration, "wbc replay")
        finally:
            app.stop()
        summary["url"] = app.url
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    sys.stdout.flush()
    return 0 if rec.matches or not args.check else 1


__all__ = ["replay_command", "teleop_command"]
