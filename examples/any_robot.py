"""Check a robot description and compare RMRC, the QP controller and placo on it, from one command.

    python examples/any_robot.py arm.urdf --ee tool0
    python examples/any_robot.py mobile.urdf --ee ee --base differential --base-joints base_x base_y base_yaw
    python examples/any_robot.py arm.xml --ee ee --targets 20 --seed 3 --json

The description (URDF or MJCF, by suffix) is loaded with ``wbc.RobotModel.from_urdf`` / ``from_mjcf``; without
``--base`` the arm is fixed (``base=None``), with it ``--base-joints`` names the planar joints (default base_x base_y
base_yaw). The model check prints the joints in q order (kind, limits), the control inputs with their velocity
limits, which limits the description does not declare (the value the model uses instead) and any warning the loader
issued.

Then wbc.RMRC, wbc.QPController and wbc.PlacoController (default settings, dt = 2 ms) each run closed loop, the
command integrated with ``robot.integrate``, from the same start configuration to the same N targets, a fresh
controller per target, until the end effector is within 1 mm and 1 deg of the target or ``--ticks`` ticks have
passed. Targets are reachable by construction: each is the forward kinematics of a configuration drawn uniformly
within the joint limits shrunk by ``--margin`` (at most a quarter of a joint's range) on each side, a base pose (when
there is a base) uniform within +-0.5 m and +-180 deg of the origin. The start is the model's neutral configuration
(every joint at zero, clipped into the limits) or, with ``--start random``, one drawn like the targets. Every random
draw comes from ``numpy.random.default_rng(seed)``: first the start (if random), then the targets in order.

The table, per controller: targets reached (1 mm and 1 deg), median and worst final position [mm] and orientation
[deg] error, the minimum over every tick of every run of the arm's own manipulability sqrt(det(J_arm J_arm^T)), ticks
with an arm joint past a position limit, the median over runs of the base's path length [m] (with a base), and the
median time [us] of one tick (``velocity`` plus ``integrate``). A controller that raises a ``wbc.WbcError`` when built
(or during a run) gets a row saying why. ``--json`` prints the whole report as one JSON object on the last line
(with each run's final errors, ticks and limit ticks under ``per_run``).

The controllers are local: a target whose joint-space way from the start leads through a position limit (a wrist
roll that would have to turn the other way round) can leave a controller that respects the limits (the QP's dampers,
placo's hard limits) stopped at that limit, short of the target; RMRC does not know the position limits, so it may
reach such a target by driving joints past them (the limit-ticks column).
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import statistics
import sys
import time
import warnings
import xml.etree.ElementTree as ET

import numpy as np
from tqdm import tqdm

import wbc
from wbc.geometry.rotations import rotation_angle

DT = 0.002
TOL_MM, TOL_DEG = 1.0, 1.0
BASE_RANGE = 0.5  # [m] half-width of the square the targets' base positions are drawn in
CONTROLLERS = {"RMRC": wbc.RMRC, "QP": wbc.QPController, "placo": wbc.PlacoController}
#: the description's joint whose velocity limit bounds each base input
BASE_INPUT_JOINT = {"v": 0, "omega": 2, "vx": 0, "vy": 1, "wz": 2}


# ---------------------------------------------------------------------------------------------- the model check
def declared_velocity_limits(path: pathlib.Path) -> dict[str, float]:
    """Velocity limits the description itself declares: URDF <limit velocity>, MJCF velocity_limit:<joint> numerics."""
    root = ET.parse(path).getroot()
    limits: dict[str, float] = {}
    if path.suffix.lower() == ".urdf":
        for joint in root.iter("joint"):
            limit = joint.find("limit")
            if limit is not None and limit.get("velocity") is not None:
                limits[joint.get("name", "")] = float(limit.get("velocity"))
    else:
        for el in root.iter("numeric"):
            name = el.get("name", "")
            if name.startswith("velocity_limit:"):
                limits[name.split(":", 1)[1]] = float(el.get("data", "nan").split()[0])
    return limits


def load(path: pathlib.Path, ee: str, base: str | None, base_joints) -> tuple[wbc.RobotModel, list[str]]:
    """The RobotModel of ``path`` and the warnings its loader issued."""
    loader = {".urdf": wbc.RobotModel.from_urdf, ".xml": wbc.RobotModel.from_mjcf, ".mjcf": wbc.RobotModel.from_mjcf}
    suffix = path.suffix.lower()
    if suffix not in loader:
        raise wbc.ModelError(f"cannot tell the format of {str(path)!r} from its suffix; valid: .urdf, .xml, .mjcf")
    kwargs = {"base_joints": tuple(base_joints), "base": base} if base else {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = loader[suffix](path, ee_frame=ee, **kwargs)
    return robot, [f"{w.category.__name__}: {w.message}" for w in caught]


def joint_table(robot: wbc.RobotModel) -> list[dict]:
    """One dict per joint of q: name, role (base / arm), kind (revolute / prismatic) and position limits."""
    rows = []
    for i, name in enumerate(robot.joint_names):
        short = robot.model.joints[robot.model.getJointId(name)].shortname()
        kind = "prismatic" if ("Prismatic" in short or short.startswith("JointModelP")) else "revolute"
        role = "base" if name in robot.base_joints else "arm"
        rows.append({"name": name, "role": role, "kind": kind,
                     "lower": float(robot.q_min[i]) if math.isfinite(robot.q_min[i]) else None,
                     "upper": float(robot.q_max[i]) if math.isfinite(robot.q_max[i]) else None})
    return rows


def input_table(robot: wbc.RobotModel, joints: list[dict], declared: dict[str, float]) -> list[dict]:
    """One dict per control input: name, unit, velocity limit, and whether the description declares that limit."""
    kinds = {j["name"]: j["kind"] for j in joints}
    rows = []
    for k, name in enumerate(robot.input_names):
        if k < robot.n_base:
            joint = robot.base_joints[BASE_INPUT_JOINT[name]]
            unit = "rad/s" if name in ("omega", "wz") else "m/s"
        else:
            joint = name
            unit = "m/s" if kinds[joint] == "prismatic" else "rad/s"
        lim = float(robot.v_max[k])
        rows.append({"name": name, "joint": joint, "unit": unit, "v_max": lim if math.isfinite(lim) else None,
                     "declared": joint in declared})
    return rows


def print_model_check(path: pathlib.Path, robot: wbc.RobotModel, joints: list[dict], inputs: list[dict],
                      load_warnings: list[str]) -> None:
    fmt = "URDF" if path.suffix.lower() == ".urdf" else "MJCF"
    base = robot.base.kind if robot.base else "none (fixed arm)"
    print(f"loaded {path.name} ({fmt}): {robot.nq} joints, {robot.nv} inputs, base {base}, end effector "
          f"{robot.ee_frame!r}")
    print(f"  {'joint':<16} {'role':<5} {'kind':<10} limits")
    for j in joints:
        if j["lower"] is None and j["upper"] is None:
            lim = "unbounded"
        else:
            unit, scale = ("m", 1.0) if j["kind"] == "prismatic" else ("deg", 180.0 / math.pi)
            lo = "-inf" if j["lower"] is None else f"{j['lower'] * scale:.1f}"
            hi = "+inf" if j["upper"] is None else f"{j['upper'] * scale:.1f}"
            lim = f"[{lo}, {hi}] {unit}"
        print(f"  {j['name']:<16} {j['role']:<5} {j['kind']:<10} {lim}")
    print("  inputs: " + ", ".join(f"{i['name']} <= {i['v_max'] if i['v_max'] is not None else 'inf'} {i['unit']}"
                                   for i in inputs))
    undeclared = [i for i in inputs if not i["declared"]]
    if undeclared:
        print("  velocity limits not in the description (the model's value used): " + ", ".join(
            (i["name"] if i["name"] == i["joint"] else f"{i['name']} ({i['joint']})")
            + f" = {i['v_max'] if i['v_max'] is not None else 'unbounded'}"
            for i in undeclared))
    else:
        print("  velocity limits: all declared by the description (no defaults applied)")
    unbounded = [i["name"] for i in inputs if i["v_max"] is None]
    if unbounded:
        print(f"  warning: inputs without a velocity limit (the controllers cannot bound them): {unbounded}")
    for w in load_warnings:
        print(f"  warning (loader): {w}")
    if not load_warnings:
        print("  loader warnings: none")


# ---------------------------------------------------------------------------------------------- targets and runs
def sample_configuration(robot: wbc.RobotModel, rng: np.random.Generator, margin: float) -> np.ndarray:
    """Arm joints uniform within their limits shrunk by min(margin, range / 4) on each side (joints without limits:
    +-pi); base x, y uniform in +-BASE_RANGE [m], yaw in +-pi."""
    lo, hi = robot.q_min[robot.arm_idx].copy(), robot.q_max[robot.arm_idx].copy()
    free = ~(np.isfinite(lo) & np.isfinite(hi))
    lo[free], hi[free] = -math.pi, math.pi
    m = np.minimum(margin, (hi - lo) / 4.0)
    q = robot.neutral()
    q[robot.arm_idx] = rng.uniform(lo + m, hi - m)
    if robot.base is not None:
        q[robot.base_idx] = rng.uniform([-BASE_RANGE, -BASE_RANGE, -math.pi], [BASE_RANGE, BASE_RANGE, math.pi])
    return q


def pose_errors(robot: wbc.RobotModel, q: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    """(position error [mm], orientation error [deg]) of the end effector at q to target."""
    T = robot.fk(q)
    return (1e3 * float(np.linalg.norm(target[:3, 3] - T[:3, 3])),
            math.degrees(rotation_angle(T[:3, :3], target[:3, :3])))


def run_one(robot: wbc.RobotModel, ctrl, q0: np.ndarray, target: np.ndarray, ticks: int) -> dict:
    """One closed-loop run to one target: final errors, reached, minimum arm manipulability, limit ticks, base path,
    and every tick's time [us]."""
    q = q0.copy()
    arm = robot.arm_idx
    lo, hi = robot.q_min[arm] - 1e-9, robot.q_max[arm] + 1e-9
    min_manip = robot.manipulability(q, arm_only=True)
    limit_ticks, travel, times = 0, 0.0, []
    err = pose_errors(robot, q, target)
    for _ in range(ticks):
        if err[0] < TOL_MM and err[1] < TOL_DEG:
            break
        t0 = time.perf_counter_ns()
        v = ctrl.velocity(q, target)
        q_next = robot.integrate(q, v, DT)
        times.append((time.perf_counter_ns() - t0) / 1e3)
        if robot.base is not None:
            travel += float(np.hypot(*(q_next[robot.base_idx[:2]] - q[robot.base_idx[:2]])))
        q = q_next
        if np.any(q[arm] < lo) or np.any(q[arm] > hi):
            limit_ticks += 1
        min_manip = min(min_manip, robot.manipulability(q, arm_only=True))
        err = pose_errors(robot, q, target)
    return {"pos_mm": err[0], "ang_deg": err[1], "reached": err[0] < TOL_MM and err[1] < TOL_DEG,
            "ticks": len(times), "min_arm_manipulability": min_manip, "limit_ticks": limit_ticks,
            "base_travel_m": travel, "tick_us": times}


def first_line(e: Exception) -> str:
    text = str(e).strip().splitlines()
    return f"{type(e).__name__}: {text[0] if text else ''}"


def run_controller(name: str, robot: wbc.RobotModel, q0: np.ndarray, targets: list[np.ndarray], ticks: int,
                   bar) -> dict:
    """Every run of one controller, summarised; on a wbc.WbcError the row carries the error instead."""
    runs = []
    try:
        for target in targets:
            ctrl = CONTROLLERS[name](robot, dt=DT)
            runs.append(run_one(robot, ctrl, q0, target, ticks))
            bar.update(1)
    except wbc.WbcError as e:
        bar.update(len(targets) - len(runs))
        stage = "construction" if not runs else f"run {len(runs) + 1}"
        return {"ok": False, "error": f"{stage}: {first_line(e)}", "runs": len(runs)}
    pos = [r["pos_mm"] for r in runs]
    ang = [r["ang_deg"] for r in runs]
    times = [t for r in runs for t in r["tick_us"]]
    return {
        "ok": True, "error": None, "runs": len(runs), "reached": sum(r["reached"] for r in runs),
        "median_pos_mm": statistics.median(pos), "median_ang_deg": statistics.median(ang),
        "worst_pos_mm": max(pos), "worst_ang_deg": max(ang),
        "min_arm_manipulability": min(r["min_arm_manipulability"] for r in runs),
        "limit_crossing_ticks": sum(r["limit_ticks"] for r in runs),
        "base_travel_m": statistics.median(r["base_travel_m"] for r in runs) if robot.base is not None else None,
        "median_ticks": statistics.median(r["ticks"] for r in runs),
        "per_run": [{k: r[k] for k in ("pos_mm", "ang_deg", "reached", "ticks", "limit_ticks")} for r in runs],
        "median_tick_us": statistics.median(times) if times else None,
    }


def print_table(rows: dict[str, dict], n_targets: int, has_base: bool) -> None:
    head = (f"{'controller':<10} {'reached':>8} {'median [mm, deg]':>18} {'worst [mm, deg]':>18} {'min arm M':>10} "
            f"{'limit ticks':>11} " + (f"{'base travel [m]':>15} " if has_base else "") + f"{'tick [us]':>9}")
    print(head)
    for name, r in rows.items():
        if not r["ok"]:
            print(f"{name:<10} failed: {r['error']}")
            continue
        base = f"{r['base_travel_m']:>15.3f} " if has_base else ""
        tick = "-" if r["median_tick_us"] is None else f"{r['median_tick_us']:.1f}"
        print(f"{name:<10} {r['reached']:>4d} / {n_targets:<2d} {r['median_pos_mm']:>9.3f}, "
              f"{r['median_ang_deg']:>6.3f} {r['worst_pos_mm']:>9.3f}, {r['worst_ang_deg']:>6.3f} "
              f"{r['min_arm_manipulability']:>10.2e} {r['limit_crossing_ticks']:>11d} {base}{tick:>9}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("path", type=pathlib.Path, help="robot description: .urdf, or MJCF (.xml / .mjcf)")
    parser.add_argument("--ee", required=True, help="end-effector frame (a link, body or site name)")
    parser.add_argument("--base", choices=("differential", "holonomic"), default=None,
                        help="the planar base's control model (default: none, a fixed arm)")
    parser.add_argument("--base-joints", nargs=3, metavar=("X", "Y", "YAW"), default=("base_x", "base_y", "base_yaw"),
                        help="the base's planar joints: slide x, slide y, hinge yaw (default: base_x base_y base_yaw)")
    parser.add_argument("--targets", type=int, default=10, help="number of seeded targets (default 10)")
    parser.add_argument("--seed", type=int, default=0, help="seed of numpy.random.default_rng (default 0)")
    parser.add_argument("--ticks", type=int, default=3000, help="at most this many 2 ms ticks per run (default 3000)")
    parser.add_argument("--start", choices=("neutral", "random"), default="neutral",
                        help="start configuration: neutral (zero, clipped into limits) or seeded random")
    parser.add_argument("--margin", type=float, default=0.2,
                        help="keep sampled joints this far [rad or m] inside their limits (default 0.2)")
    parser.add_argument("--json", action="store_true", help="print the report as one JSON object on the last line")
    args = parser.parse_args(argv)
    if args.targets < 1 or args.ticks < 1 or args.margin < 0:
        parser.error("--targets and --ticks must be positive, --margin non-negative")

    try:
        robot, load_warnings = load(args.path, args.ee, args.base, args.base_joints)
    except wbc.WbcError as e:
        print(f"cannot load {args.path}: {e}", file=sys.stderr)
        return 2
    joints = joint_table(robot)
    inputs = input_table(robot, joints, declared_velocity_limits(args.path))
    print_model_check(args.path, robot, joints, inputs, load_warnings)

    rng = np.random.default_rng(args.seed)
    q0 = sample_configuration(robot, rng, args.margin) if args.start == "random" else robot.neutral()
    targets = [robot.fk(sample_configuration(robot, rng, args.margin)) for _ in range(args.targets)]
    start_err = [pose_errors(robot, q0, T) for T in targets]
    print(f"\nstart: {args.start} configuration q0 = {np.array2string(q0, precision=3, separator=', ')}")
    d_mm, d_deg = (statistics.median(e[i] for e in start_err) for i in (0, 1))
    print(f"{args.targets} targets (seed {args.seed}), start to target median {d_mm:.0f} mm, {d_deg:.0f} deg; up to "
          f"{args.ticks} ticks of {DT * 1e3:.0f} ms; reached = within {TOL_MM:g} mm and {TOL_DEG:g} deg\n")

    rows = {}
    with tqdm(total=len(CONTROLLERS) * args.targets, desc="runs", unit="run", file=sys.stderr, disable=None,
              dynamic_ncols=True) as bar:
        for name in CONTROLLERS:
            rows[name] = run_controller(name, robot, q0, targets, args.ticks, bar)
    print_table(rows, args.targets, robot.base is not None)

    if args.json:
        print(json.dumps({
            "description": str(args.path), "format": "urdf" if args.path.suffix.lower() == ".urdf" else "mjcf",
            "ee_frame": robot.ee_frame, "base": robot.base.kind if robot.base else None,
            "base_joints": list(robot.base_joints), "joints": joints, "inputs": inputs, "warnings": load_warnings,
            "seed": args.seed, "start": args.start, "q0": q0.tolist(), "targets": args.targets, "ticks": args.ticks,
            "dt": DT, "margin": args.margin, "tolerance": {"mm": TOL_MM, "deg": TOL_DEG}, "controllers": rows,
        }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
