"""Speed of the plant with a controller in the loop (issue 4 item 8), and a seeded campaign of its contact physics.

Benchmark (default): the MuJoCo plant and a 500 Hz controller, no rendering, over about 20 s of simulated contact
work in cycles of: touch the board 10 mm beside the target hole; slide once around the hole at 20 mm/s while a
force regulator holds F_z at -14 N (rate form dz/dt = k (F_z - F_d), k = 2 mm/s per N, capped at 20 mm/s); slide
onto the hole until the plug drops in; push to -40 N (through the fins, bottoming out); pull back 30 mm (the
retention holds, the gripper lets go). Every tick reads the joints and the estimated wrench, runs the controller,
sends the arm command and a heartbeat, and steps the plant (2 physics steps of 1 ms).

The controller is the QP controller (``--controller qp``, default: wbc.QPController on the arm alone, the base
parked at the origin: the fine moves of SPEC 8 are arm-only) or RMRC (``--controller rmrc``, base locked). Reported:
real-time factor = simulated time / wall time of the loop, median and 99th-percentile wall time per tick and per
plant step, and the physics outcome of each cycle; the run is repeated (``--repeat``, 3) and the median run reported,
since the machine is shared. ``--quick`` runs one short cycle once (for the test suite).

Insertions (``--insertions N``, default 5; 1 with ``--quick``): the real job, N seeded force insertions
(wbc.trials.insertion_trial.run_insertion: arm deployment, approach, touch, spiral under the contact hold, insert,
check, release, each a wbc.moves.run_move over the plant with the same controller kind, base locked), timed whole:
simulated time over wall time, including each trial's set-up (plant and controller construction). Reported beside the
loop's figure as ``insertion``: it also pays for the constrained-move runner (reference, regulator, hard limits, forward
kinematics every tick).

Campaign (``--campaign N``): N seeded straight pushes (random offsets 0-6 mm from the target, tilts up to 2 deg,
push to -40 N, pull back 30 mm) with RMRC, reporting insertions against offset, the deepest contact penetration, the
fastest plug speed, the pull force read on inserted and loose plugs, and the force estimate's error against the
wrist sensor while in contact.

Whole trials (``--trials N``, issue 22 item 1): N seeded trials of one strategy (``--strategy``, default vs-fi) from
``--start`` (default the CLI's, as ``wbc run`` runs them: :func:`wbc.run_trial`, projection vision, the varied
world drawn from the seed), warm (a first trial, seed ``--seed`` + N, is run and discarded); each trial's cost is its
record's ``wall_time_s`` over ``sim_time_s``, set beside bare ``mujoco.mj_step`` on ``wbc.sim.build_scene().model``
stepped for the same robot time right after it (the plant's two 1 ms steps per control period, one call each), so
that the machine's load at that moment divides out of the ratio; the same ratio in CPU time (``time.process_time``)
is given beside it, less moved by other processes on a shared machine. Reported: median and p99 over the trials of the
trial's and the bare stepping's wall time per robot second and of their ratio, and the share of each part of one
more trial (seed ``--seed``) run under exclusive wall-clock timers (:class:`PartTimers`: each part's time less the
timed parts it calls): physics (``mj_step``), the plant's own step, the sensors and the force estimate, the moves,
the controller, the py_trees ticks (``BehaviourTree.tick``, or the executive's own tick of the root where it has one),
vision, the trial's set-up, and the rest (the executive's loop, the trial's hooks). ``--quick``: one trial, not
warmed, timed under the timers (a test's variant). ``--label``: a name for the code measured, kept in the JSON.

Usage: python examples/benchmark_plant.py [--quick] [--controller qp|rmrc] [--seconds 20] [--repeat 3]
                                         [--insertions 5] [--out PATH]
       python examples/benchmark_plant.py --campaign 100 [--out PATH]
       python examples/benchmark_plant.py --trials 10 [--strategy vs-fi] [--start X Y HEADING_DEG] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import platform
import sys
import time

import numpy as np
from wbc.sim import GroundTruth, Plant, approach_pose, build_scene, mobile_wam, solve_arm
from wbc.sim.exercise import push_and_pull

import wbc

RESULTS = pathlib.Path(__file__).resolve().parent / "results"


def make_controller(kind: str):
    """(robot model the controller uses, controller) for arm-only moves with the base parked at the origin."""
    if kind == "qp":
        robot = mobile_wam(base=None)
        return robot, wbc.QPController(robot, dt=0.002)
    if kind == "rmrc":
        robot = mobile_wam()
        return robot, wbc.RMRC(robot, dt=0.002, lock_base=True, k_null=0.0)
    raise SystemExit(f"unknown controller {kind!r}; choose qp or rmrc")


def run_cycle(plant: Plant, robot: wbc.RobotModel, ctrl, rng: np.random.Generator, turns: float) -> dict:
    """One touch-slide-insert-check cycle; returns timings and outcome."""
    scene = plant.scene
    ang0 = rng.uniform(0.0, 2.0 * math.pi)
    radius = 0.010
    T_hole = approach_pose(scene, standoff=0.0)
    # target position = hole + lx * board_x + ly * board_y + depth * ee_z, in plain floats (no small-array numpy)
    hx, hy, hz = T_hole[:3, 3].tolist()
    bx = scene.T_world_board[:3, 0].tolist()
    by = scene.T_world_board[:3, 1].tolist()
    ez = T_hole[:3, 2].tolist()
    q = robot.neutral()
    arm = slice(None) if robot.nq == 7 else robot.arm_idx      # the arm-only model: q is the arm
    n0 = robot.n_base
    target = T_hole.copy()
    depth = -0.008                    # commanded tip position along ee z relative to the surface (negative: in front)
    lx, ly = radius * math.cos(ang0), radius * math.sin(ang0)
    phase, t_phase = "touch", plant.time()
    k_f, f_d, v_cap, speed = 0.002, -14.0, 0.02, 0.02
    dt = plant.control_period
    tick_t, step_t, ctrl_t = [], [], []
    t_found = t_bottom = None
    clock = time.perf_counter
    t_end = plant.time() + 6.0 + turns * 2.0 * math.pi * radius / speed
    while plant.time() < t_end:
        t0 = clock()
        t = plant.time()
        q[arm] = plant.arm_positions()
        fz = float(plant.ee_wrench()[2])
        if phase == "touch":
            depth += speed * dt
            if fz <= -12.0:
                phase, t_phase = "slide", t
        elif phase == "slide" or phase == "centre":
            depth += max(-v_cap, min(v_cap, k_f * (fz - f_d))) * dt
            s = speed * (t - t_phase)
            if phase == "slide":
                a = ang0 + s / radius
                lx, ly = radius * math.cos(a), radius * math.sin(a)
                if s >= turns * 2.0 * math.pi * radius:
                    phase, t_phase, start = "centre", t, (lx, ly)
            else:
                frac = max(0.0, 1.0 - s / radius)
                lx, ly = start[0] * frac, start[1] * frac
                if s >= radius + 0.006:       # 0.3 s over the hole: the held contact force drops the nose in
                    phase, t_phase, t_found = "insert", t, t
        elif phase == "insert":
            depth += speed * dt
            if fz <= -40.0:
                phase, t_phase, t_bottom = "check", t, t
        else:
            depth -= speed * dt
            if speed * (t - t_phase) >= 0.03:
                break
        target[0, 3] = hx + lx * bx[0] + ly * by[0] + depth * ez[0]
        target[1, 3] = hy + lx * bx[1] + ly * by[1] + depth * ez[1]
        target[2, 3] = hz + lx * bx[2] + ly * by[2] + depth * ez[2]
        tc = clock()
        v = ctrl.velocity(q, target)
        ctrl_t.append(clock() - tc)
        plant.command_arm_velocity(v[n0:])
        plant.heartbeat()
        t1 = clock()
        plant.step()
        t2 = clock()
        tick_t.append(t2 - t0)
        step_t.append(t2 - t1)
    s = GroundTruth(plant).plug_state()
    return {"tick_s": tick_t, "step_s": step_t, "ctrl_s": ctrl_t, "sim_s": len(tick_t) * dt, "inserted": s.inserted,
            "hole": s.inserted_hole, "held_at_end": s.held, "hole_reached_at_s": t_found,
            "bottomed_out_at_s": t_bottom, "max_penetration_m": GroundTruth(plant).max_penetration,
            "max_plug_speed_m_s": GroundTruth(plant).max_plug_speed}


def benchmark(args) -> dict:
    robot, ctrl = make_controller(args.controller)
    model_for_ik = mobile_wam()
    scene = build_scene()
    q0 = solve_arm(model_for_ik, approach_pose(scene, standoff=0.008))
    plant = Plant.from_scene(scene, seed=0, arm_q=q0)
    rng = np.random.default_rng(args.seed)
    # warm up (compiled kernels, caches) outside the timing
    q = robot.neutral()
    q[robot.arm_idx] = q0
    for _ in range(200):
        ctrl.velocity(q, approach_pose(scene, standoff=0.008))
    cycles, sim = [], 0.0
    wall0 = time.perf_counter()
    while sim < args.seconds:
        plant.reset(arm_q=q0)
        c = run_cycle(plant, robot, ctrl, rng, turns=0.25 if args.quick else 1.0)
        cycles.append(c)
        sim += c["sim_s"]
    wall = time.perf_counter() - wall0
    tick = np.concatenate([c.pop("tick_s") for c in cycles]) * 1e6
    step = np.concatenate([c.pop("step_s") for c in cycles]) * 1e6
    ctl = np.concatenate([c.pop("ctrl_s") for c in cycles]) * 1e6
    loop_wall = float(tick.sum() / 1e6)
    return {
        "kind": "benchmark", "controller": args.controller, "quick": args.quick,
        "controller_detail": ("wbc.QPController over wbc.sim.mobile_wam(base=None) (arm only, default terms)"
                              if args.controller == "qp" else "wbc.RMRC(lock_base=True)"),
        "sim_time_s": sim, "loop_wall_s": loop_wall, "total_wall_s": wall,
        "real_time_factor": sim / loop_wall, "real_time_factor_including_resets": sim / wall,
        "tick_us": {"median": float(np.median(tick)), "p99": float(np.percentile(tick, 99)), "max": float(tick.max())},
        "plant_step_us": {"median": float(np.median(step)), "p99": float(np.percentile(step, 99))},
        "controller_us": {"median": float(np.median(ctl)), "p99": float(np.percentile(ctl, 99))},
        "load_average_1min": _load(),
        "ticks": int(tick.size), "cycles": cycles,
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine(),
                    "cpus": _cpus()},
    }


def insertions(kind: str, n: int) -> dict:
    """Real-time factor of ``n`` seeded force insertions with controller ``kind`` (see the module docstring)."""
    from wbc.trials.insertion_trial import run_insertion

    run_insertion(0, controller=kind, record=False)          # warm up (compiled kernels, caches, the scene)
    sim = wall = 0.0
    ok = 0
    for seed in range(n):
        t0 = time.perf_counter()
        r = run_insertion(seed, controller=kind, record=False)
        wall += time.perf_counter() - t0
        sim += r.deploy_time_s + r.sim_time_s + r.release_time_s
        ok += bool(r.success)
    return {"n": n, "controller": kind, "sim_time_s": sim, "wall_s": wall, "real_time_factor": sim / wall,
            "successes": ok}


def _load() -> float | None:
    import os
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else None


def _cpus() -> int:
    import os
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def campaign(args) -> dict:
    robot = mobile_wam()
    scene = build_scene()
    runs = []
    wall0 = time.perf_counter()
    for seed in range(args.campaign):
        rng = np.random.default_rng(seed)
        r, a = 0.006 * math.sqrt(rng.random()), rng.uniform(0.0, 2.0 * math.pi)
        tilt = rng.uniform(-1.0, 1.0, 2) * math.radians(2.0)
        T0 = approach_pose(scene, standoff=0.01, offset=(r * math.cos(a), r * math.sin(a)))
        cx, sx, cy, sy = math.cos(tilt[0]), math.sin(tilt[0]), math.cos(tilt[1]), math.sin(tilt[1])
        T0[:3, :3] = T0[:3, :3] @ np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]]) @ np.array(
            [[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        plant = Plant.from_scene(scene, seed=seed, arm_q=solve_arm(robot, T0))
        ctrl = wbc.RMRC(robot, dt=plant.control_period, lock_base=True, k_null=0.0)
        tr = push_and_pull(plant, robot, ctrl).arrays()
        s = GroundTruth(plant).plug_state()
        # estimation error against the truth passed through the estimator's own low-pass filter (what is left is the
        # estimate's error, not the filter's lag), and the raw difference (lag included)
        f_true = tr["f_true"][:, 2]
        alpha = 1.0 - math.exp(-2.0 * math.pi * plant.config.force_cutoff * plant.control_period)
        f_lp = np.empty_like(f_true)
        acc = 0.0
        for i, f in enumerate(f_true):
            acc += alpha * (f - acc)
            f_lp[i] = acc
        contact = np.abs(f_true) > 3.0
        err = np.abs(tr["f_est"][contact, 2] - f_lp[contact])
        err_raw = np.abs(tr["f_est"][contact, 2] - f_true[contact])
        pulled = (tr["phase"] == "pull") & tr["held"]
        runs.append({"seed": seed, "offset_mm": r * 1e3, "tilt_deg": np.degrees(tilt).tolist(),
                     "inserted": bool(s.inserted), "hole": s.inserted_hole, "held_at_end": bool(s.held),
                     "max_penetration_um": GroundTruth(plant).max_penetration * 1e6,
                     "max_plug_speed_m_s": GroundTruth(plant).max_plug_speed,
                     "max_pull_estimate_N": float(tr["f_est"][pulled, 2].max()) if pulled.any() else None,
                     "force_error_contact_N": {"mean": float(err.mean()), "p95": float(np.percentile(err, 95)),
                                               "max": float(err.max())} if err.size else None,
                     "force_error_contact_with_lag_N": {"mean": float(err_raw.mean()),
                                                        "p95": float(np.percentile(err_raw, 95))} if err.size else None,
                     "min_push_estimate_N": float(tr["f_est"][:, 2].min())})
        print(f"seed {seed:3d} offset {r * 1e3:4.1f} mm inserted {s.inserted!s:5} "
              f"pen {GroundTruth(plant).max_penetration * 1e6:5.1f} um", flush=True)
    ins = [r for r in runs if r["inserted"]]
    loose = [r for r in runs if not r["inserted"]]
    return {
        "kind": "campaign", "runs": runs, "n": len(runs), "wall_s": time.perf_counter() - wall0,
        "inserted": len(ins), "inserted_wrong_hole": sum(r["hole"] not in (None, "target") for r in runs),
        "max_penetration_um": max(r["max_penetration_um"] for r in runs),
        "max_plug_speed_m_s": max(r["max_plug_speed_m_s"] for r in runs),
        "largest_offset_inserted_mm": max((r["offset_mm"] for r in ins), default=None),
        "smallest_offset_not_inserted_mm": min((r["offset_mm"] for r in loose), default=None),
        "min_pull_estimate_inserted_N": min((r["max_pull_estimate_N"] for r in ins if r["max_pull_estimate_N"]),
                                            default=None),
        "max_pull_estimate_loose_N": max((r["max_pull_estimate_N"] for r in loose if r["max_pull_estimate_N"]),
                                         default=None),
        "force_error_contact_p95_N": float(np.percentile([r["force_error_contact_N"]["p95"] for r in runs
                                                          if r["force_error_contact_N"]], 95)),
        "force_error_contact_with_lag_p95_N": float(np.percentile(
            [r["force_error_contact_with_lag_N"]["p95"] for r in runs if r["force_error_contact_with_lag_N"]], 95)),
    }


# ---------------------------------------------------------------------------------------------------- whole trials
class PartTimers:
    """Exclusive wall-clock timers on named parts of a trial: each wrapped callable's time, less the time of the
    wrapped callables it calls, is added to its part. :meth:`install` patches the callables (class or module
    attributes), :meth:`remove` restores them."""

    def __init__(self) -> None:
        self.excl: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self._stack: list[list[float]] = []
        self._patched: list[tuple[object, str, object]] = []

    def _wrap(self, part: str, fn):
        clock, stack, excl, calls = time.perf_counter, self._stack, self.excl, self.calls
        excl.setdefault(part, 0.0)
        calls.setdefault(part, 0)

        def timed(*a, **k):
            frame = [0.0]
            stack.append(frame)
            t0 = clock()
            try:
                return fn(*a, **k)
            finally:
                dt = clock() - t0
                stack.pop()
                excl[part] += dt - frame[0]
                calls[part] += 1
                if stack:
                    stack[-1][0] += dt
        return timed

    def install(self, parts: dict[str, list[tuple[object, str]]]) -> None:
        for part, targets in parts.items():
            for owner, name in targets:
                fn = owner.__dict__[name] if isinstance(owner, type) else getattr(owner, name)
                self._patched.append((owner, name, fn))
                setattr(owner, name, self._wrap(part, fn))

    def remove(self) -> None:
        for owner, name, fn in reversed(self._patched):
            setattr(owner, name, fn)
        self._patched.clear()


def trial_parts() -> dict[str, list[tuple[object, str]]]:
    """The parts of a whole trial and the callables that make them up (module docstring)."""
    import mujoco
    import py_trees
    from wbc.sim.plant_sensors import PlantSensors

    from wbc.control.qp_controller import QPController
    from wbc.control.rmrc import RMRC
    from wbc.executive.executive import Executive
    from wbc.executive.vision_tracker import VisionTracker
    from wbc.moves import MoveExecution
    from wbc.moves.force_sensing import ModelForceSensing
    return {
        "physics (mj_step)": [(mujoco, "mj_step")],
        "plant step (the rest)": [(Plant, "step")],
        "sensors and force estimate": [(PlantSensors, "sample"), (Plant, "ee_wrench"),
                                       (ModelForceSensing, "_update"), (ModelForceSensing, "ee_wrench")],
        "moves": [(MoveExecution, "command"), (MoveExecution, "observe"), (MoveExecution, "__init__")],
        "controller": [(QPController, "velocity"), (RMRC, "velocity")],
        "py_trees ticks": [(py_trees.trees.BehaviourTree, "tick")]
        + ([(Executive, "_tick_tree")] if "_tick_tree" in Executive.__dict__ else []),
        "vision": [(VisionTracker, "poll")],
    }


def bare_stepping(sim_time: float) -> float:
    """Wall time [s] of bare ``mujoco.mj_step`` on ``build_scene().model`` for ``sim_time`` [s] of robot time, two
    1 ms steps per 2 ms control period (one call each), as the plant steps."""
    import mujoco

    m = _BARE.setdefault("model", build_scene().model)
    d = mujoco.MjData(m)
    n_sub = max(1, int(round(0.002 / m.opt.timestep)))
    periods = int(round(sim_time / (n_sub * m.opt.timestep)))
    step = mujoco.mj_step
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(periods):
        step(m, d, n_sub)
    return time.perf_counter() - t0, time.process_time() - c0


_BARE: dict = {}


def _stats(x) -> dict:
    x = np.asarray(x, dtype=float)
    return {"median": float(np.median(x)), "p99": float(np.percentile(x, 99)), "min": float(x.min()),
            "max": float(x.max())}


def _one_trial(args, seed: int) -> dict:
    from wbc.trials.strategy_trial import run_trial

    c0 = time.process_time()
    r = run_trial(args.strategy, tuple(args.start), seed=seed, vision="project", controller=args.controller)
    return {"seed": seed, "cpu_s": time.process_time() - c0, "success": r["success"], "attempts": r["attempts"],
            "sim_time_s": r["sim_time_s"],
            "wall_time_s": r["wall_time_s"], "hole": r["hole"], "reason": r["reason"]}


def part_shares(args, seed: int) -> dict:
    """One trial under :class:`PartTimers`: {part: share of the trial's wall time}, with the set-up (everything
    before the executive's first tick) and the rest."""
    from wbc.executive.executive import Executive

    timers = PartTimers()
    marks: dict[str, float] = {}
    begin = Executive.begin

    def marked_begin(self, *a, **k):
        marks["begin"] = time.perf_counter()
        marks["timed_before"] = sum(timers.excl.values())
        return begin(self, *a, **k)

    timers.install(trial_parts())
    Executive.begin = marked_begin
    try:
        t0 = time.perf_counter()
        rec = _one_trial(args, seed)
        wall = time.perf_counter() - t0
    finally:
        Executive.begin = begin
        timers.remove()
    setup = marks["begin"] - t0 - marks["timed_before"]
    parts = dict(timers.excl)
    parts["trial set-up"] = setup
    parts["rest (executive loop, hooks)"] = wall - sum(parts.values())
    return {"seed": seed, "wall_s": wall, "sim_time_s": rec["sim_time_s"], "record": rec,
            "share": {k: v / wall for k, v in parts.items()}, "seconds": parts, "calls": timers.calls,
            "note": "exclusive wall-clock timers (each part less the timed parts it calls); the timers' own cost "
                    "is in the parts"}


def trial_benchmark(args) -> dict:
    """Seeded whole trials beside bare stepping (module docstring)."""
    n = 1 if args.quick else args.trials
    seeds = [args.seed + k for k in range(n)]
    if not args.quick:
        _one_trial(args, args.seed + n)                      # warm-up: compiled kernels, caches, imports
        bare_stepping(1.0)
    trials, shares = [], None
    for s in seeds:
        if args.quick:                                     # one trial, timed and shared out at once
            shares = part_shares(args, s)
            r = shares["record"]
        else:
            r = _one_trial(args, s)
        r["bare_wall_s"], r["bare_cpu_s"] = bare_stepping(r["sim_time_s"])
        r["trial_s_per_s"] = r["wall_time_s"] / r["sim_time_s"]
        r["bare_s_per_s"] = r["bare_wall_s"] / r["sim_time_s"]
        r["ratio"] = r["wall_time_s"] / r["bare_wall_s"]
        r["cpu_ratio"] = r["cpu_s"] / r["bare_cpu_s"]
        trials.append(r)
        verdict = "success" if r["success"] else "failure"
        print(f"seed {s}: {args.strategy} {verdict}, {r['attempts']} attempts, {r['sim_time_s']:.2f} s robot time "
              f"in {r['wall_time_s']:.2f} s "
              f"(bare mj_step {r['bare_wall_s']:.2f} s): ratio {r['ratio']:.2f} (CPU time {r['cpu_ratio']:.2f})",
              flush=True)
    if shares is None:
        shares = part_shares(args, args.seed)
    return {"kind": "trials", "label": args.label, "strategy": args.strategy, "start": list(args.start),
            "vision": "project",
            "controller": args.controller, "quick": args.quick, "warm": not args.quick, "trials": trials,
            "trial_wall_per_robot_s": _stats([t["trial_s_per_s"] for t in trials]),
            "bare_wall_per_robot_s": _stats([t["bare_s_per_s"] for t in trials]),
            "ratio": _stats([t["ratio"] for t in trials]), "cpu_ratio": _stats([t["cpu_ratio"] for t in trials]),
            "parts": shares, "load_average_1min": _load(),
            "machine": {"python": platform.python_version(),
                        "processor": platform.processor() or platform.machine(), "cpus": _cpus()}}


def print_trials(res: dict) -> None:
    r, tw, bw = res["ratio"], res["trial_wall_per_robot_s"], res["bare_wall_per_robot_s"]
    print(f"{len(res['trials'])} {res['strategy']} trials: {tw['median']:.3f} s per robot second (p99 "
          f"{tw['p99']:.3f}); bare mj_step {bw['median']:.4f} (p99 {bw['p99']:.4f}); ratio median {r['median']:.2f}, "
          f"p99 {r['p99']:.2f}; in CPU time median {res['cpu_ratio']['median']:.2f}, p99 {res['cpu_ratio']['p99']:.2f} "
          f"(load average {res['load_average_1min']})")
    p = res["parts"]
    print(f"parts of seed {p['seed']}'s trial ({p['wall_s']:.2f} s for {p['sim_time_s']:.2f} s of robot time):")
    for k, v in sorted(p["share"].items(), key=lambda kv: -kv[1]):
        print(f"  {k:32s} {100 * v:5.1f} %  {p['seconds'][k]:6.2f} s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="one short cycle (about 4 s simulated)")
    ap.add_argument("--controller", default="qp", choices=("qp", "rmrc"))
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds to run (whole cycles)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3, help="benchmark runs; the median one is reported")
    ap.add_argument("--campaign", type=int, default=0, metavar="N", help="run the N-seed physics campaign instead")
    ap.add_argument("--insertions", type=int, default=5, metavar="N",
                    help="seeded force insertions timed as well (default 5; 0: none)")
    ap.add_argument("--out", type=pathlib.Path, default=None, help="JSON output (default: examples/results/...)")
    ap.add_argument("--trials", type=int, default=0, metavar="N",
                    help="time N seeded whole trials beside bare mj_step instead (issue 22 item 1)")
    ap.add_argument("--strategy", default="vs-fi", choices=("vs", "fi", "vs-fi", "vf"),
                    help="the whole trials' strategy (default vs-fi)")
    ap.add_argument("--label", default=None, help="the whole trials' name for the code measured (kept in the JSON)")
    ap.add_argument("--start", type=float, nargs=3, default=(2.0, 0.5, 20.0), metavar=("X", "Y", "HEADING_DEG"),
                    help="the whole trials' start (default: the CLI's)")
    args = ap.parse_args(argv)
    if args.quick:
        args.seconds = min(args.seconds, 1.0)
        args.repeat = 1
        args.insertions = min(args.insertions, 1)
    if args.trials:
        res = trial_benchmark(args)
        out = args.out or RESULTS / "benchmark_plant_trial.json"
        print_trials(res)
    elif args.campaign:
        res = campaign(args)
        out = args.out or RESULTS / "plant_campaign.json"
        print(f"\n{res['n']} runs: {res['inserted']} inserted (largest offset inserted "
              f"{res['largest_offset_inserted_mm']} mm, smallest not inserted {res['smallest_offset_not_inserted_mm']} "
              f"mm), wrong hole {res['inserted_wrong_hole']}")
        print(f"max penetration {res['max_penetration_um']:.1f} um; max plug speed {res['max_plug_speed_m_s']:.3f} m/s")
        print(f"pull read before the gripper let go: inserted >= {res['min_pull_estimate_inserted_N']} N, loose <= "
              f"{res['max_pull_estimate_loose_N']} N")
        print(f"force estimate error in contact (p95 of the runs' p95): {res['force_error_contact_p95_N']:.2f} N "
              f"against the equally filtered truth, {res['force_error_contact_with_lag_p95_N']:.2f} N with the "
              f"filter's lag")
    else:
        # repeated runs, the median one reported: the machine is shared, and a burst elsewhere shows up as a slow run
        runs = [benchmark(args) for _ in range(max(1, args.repeat))]
        runs.sort(key=lambda r: r["real_time_factor"])
        res = runs[len(runs) // 2]
        res["repeats_real_time_factor"] = [r["real_time_factor"] for r in runs]
        out = args.out or RESULTS / "benchmark_plant.json"
        ok = [c["inserted"] for c in res["cycles"]]
        print(f"controller {res['controller']}: {res['sim_time_s']:.1f} s simulated in {res['loop_wall_s']:.2f} s "
              f"-> real-time factor {res['real_time_factor']:.1f}x (median of "
              f"{', '.join(f'{x:.1f}' for x in res['repeats_real_time_factor'])})")
        print(f"tick median {res['tick_us']['median']:.0f} us, p99 {res['tick_us']['p99']:.0f} us; plant step median "
              f"{res['plant_step_us']['median']:.0f} us, p99 {res['plant_step_us']['p99']:.0f} us; controller median "
              f"{res['controller_us']['median']:.0f} us (load average {res['load_average_1min']})")
        print(f"cycles {len(ok)}, inserted {sum(ok)}, max penetration "
              f"{max(c['max_penetration_m'] for c in res['cycles']) * 1e6:.1f} um")
        if args.insertions > 0:
            ins = insertions(args.controller, args.insertions)
            res["insertion"] = ins
            print(f"force insertions ({ins['n']}, {ins['successes']} succeeded): {ins['sim_time_s']:.1f} s simulated "
                  f"in {ins['wall_s']:.2f} s -> real-time factor {ins['real_time_factor']:.1f}x (with set-up)")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
