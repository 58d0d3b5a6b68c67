"""Saturation when a velocity bound would slow the task: RMRC, the QP with uniform scaling, the unscaled QP and the
QP's default saturation in the null space, side by side.

Two cases:

* ``slow joint``: a 7-joint arm on a torso lift limited to 0.01 m/s (the arm joints at 2-3.6 rad/s), fixed base,
  written here; seeded local pose targets 5-15 cm from the start (position along a random direction, the tool
  turned by up to 0.2 rad);
* ``mobile WAM drive-up``: the mobile WAM (wbc.sim.MOBILE_WAM_XML) with its arm deployed, end-effector targets
  1-2.5 m ahead within +-30 deg of the heading: the base drives at its speed limits.

Per controller and case: time to reach (1 mm and 0.5 deg; median and p90 over the targets), the end-effector's
deviation from the task's direction on the ticks where some input is saturated (the angle between the commanded
twist J v and the task's rate xdot, linear part; median and max [deg]), the minimum arm manipulability and the base's
travel. Writes examples/results/compare_saturation.{md,json} (or --out DIR).

Run: python examples/compare_saturation.py [--quick] [--targets N] [--seed S] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import tempfile
import time

import numpy as np
import wbc.sim
from wbc.tasks.frame_task import pose_rate

import wbc
from wbc.geometry.pose_error import pose_error
from wbc.geometry.rotations import exp_so3, rotation_angle

DT = 0.002
#: the slow joint's arm: (name, axis, origin, limit [rad], speed [rad/s]), alternating z / y axes
ARM = [("a1", "0 0 1", "0.1 0 0.3", 2.8, 3.6), ("a2", "0 1 0", "0 0 0.1", 1.9, 3.6),
       ("a3", "0 0 1", "0 0 0.2", 2.8, 3.0), ("a4", "0 1 0", "0 0 0.2", 2.6, 3.0),
       ("a5", "0 0 1", "0 0 0.2", 2.8, 2.0), ("a6", "0 1 0", "0 0 0.18", 1.9, 2.0),
       ("a7", "0 0 1", "0 0 0.08", 2.8, 2.0)]
ARM_HOME = np.array([0.0, 0.5, 0.0, 1.6, 0.0, 0.7, 0.0])
LIFT_SPEED = 0.01     # [m/s]


def _link(name: str) -> str:
    return (f'<link name="{name}"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" '
            'ixz="0" iyz="0"/></inertial></link>')


def slow_joint_urdf(lift_speed: float = LIFT_SPEED) -> str:
    """A fixed base, a torso lift (prismatic z, 0-0.4 m at ``lift_speed`` [m/s]) and a 7-joint arm on it."""
    s = ['<?xml version="1.0"?><robot name="lift_arm">', _link("root"), _link("torso"),
         '<joint name="lift" type="prismatic"><parent link="root"/><child link="torso"/><origin xyz="0 0 0.5"/>'
         f'<axis xyz="0 0 1"/><limit lower="0" upper="0.4" effort="500" velocity="{lift_speed}"/></joint>']
    prev = "torso"
    for name, axis, xyz, lim, speed in ARM:
        s.append(_link(name + "_link"))
        s.append(f'<joint name="{name}" type="revolute"><parent link="{prev}"/><child link="{name}_link"/>'
                 f'<origin xyz="{xyz}"/><axis xyz="{axis}"/><limit lower="{-lim}" upper="{lim}" effort="50" '
                 f'velocity="{speed}"/></joint>')
        prev = name + "_link"
    s.append(_link("tool") + f'<joint name="tool_fixed" type="fixed"><parent link="{prev}"/><child link="tool"/>'
             '<origin xyz="0 0 0.1"/></joint></robot>')
    return "".join(s)


def slow_joint_robot(lift_speed: float = LIFT_SPEED) -> tuple[wbc.RobotModel, np.ndarray]:
    """(robot, start configuration) of :func:`slow_joint_urdf`: the lift at mid travel, the arm at ARM_HOME."""
    with tempfile.TemporaryDirectory() as d:
        path = pathlib.Path(d) / "lift_arm.urdf"
        path.write_text(slow_joint_urdf(lift_speed))
        robot = wbc.RobotModel.from_urdf(str(path), ee_frame="tool")
    q0 = robot.neutral()
    q0[robot.arm_idx] = np.concatenate([[0.2], ARM_HOME])
    return robot, q0


def local_targets(robot: wbc.RobotModel, q0: np.ndarray, n: int, seed: int) -> list[np.ndarray]:
    """n poses 5-15 cm from the start's end-effector along uniform random directions, turned by up to 0.2 rad."""
    rng = np.random.default_rng(seed)
    T0 = robot.fk(q0)
    out = []
    for _ in range(n):
        d = rng.normal(size=3)
        T = T0.copy()
        T[:3, 3] += rng.uniform(0.05, 0.15) * d / np.linalg.norm(d)
        T[:3, :3] = exp_so3(rng.uniform(-0.2, 0.2, 3) / math.sqrt(3)) @ T0[:3, :3]
        out.append(T)
    return out


def drive_up_targets(robot: wbc.RobotModel, q0: np.ndarray, n: int, seed: int) -> list[np.ndarray]:
    """n poses 1-2.5 m ahead of the deployed WAM's end-effector within +-30 deg of the heading, 10 cm up or down,
    the tool turned about the vertical by up to 45 deg (facing a board set at an angle)."""
    rng = np.random.default_rng(seed)
    T0 = robot.fk(q0)
    out = []
    for _ in range(n):
        az = rng.uniform(-math.pi / 6, math.pi / 6)
        T = T0.copy()
        T[:3, 3] += rng.uniform(1.0, 2.5) * np.array([math.cos(az), math.sin(az), 0.0])
        T[:3, 3] += [0.0, 0.0, rng.uniform(-0.1, 0.1)]
        T[:3, :3] = exp_so3(np.array([0.0, 0.0, rng.uniform(-math.pi / 4, math.pi / 4)])) @ T0[:3, :3]
        out.append(T)
    return out


def controllers(robot: wbc.RobotModel, max_lin: float) -> dict:
    """name -> factory of the controllers compared, the pose law's linear cap at ``max_lin`` [m/s] (with a base, also
    the null-space saturation holding base inputs too, ``saturate_base=True``)."""
    def qp(**kw):
        def make():
            ctrl = wbc.QPController(robot, dt=DT, **kw)
            ctrl.frame_task.max_lin_speed = max_lin
            return ctrl
        return make

    out = {"RMRC": lambda: wbc.RMRC(robot, dt=DT, max_lin_speed=max_lin),
           "QP uniform": qp(saturation="uniform"), "QP unscaled": qp(saturation="none"),
           "QP null-space (default)": qp()}
    if robot.base is not None:
        out["QP null-space, base held too"] = qp(saturate_base=True)
    return out


def task_rate(robot: wbc.RobotModel, q: np.ndarray, T: np.ndarray, max_lin: float) -> tuple[np.ndarray, np.ndarray]:
    """(xdot, J) at q: the pose law's rate (gain 4 1/s, RMRC's and the QP's default, the linear part capped at
    ``max_lin`` [m/s]) and the task Jacobian over the inputs."""
    kin = robot.kinematics(q)
    e = pose_error(kin.T, T)
    xdot = np.zeros(6)
    pose_rate(e, 4.0, 4.0, max_lin, np.zeros(6), 0, xdot)
    return xdot, kin.J.copy()


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """The angle between two vectors [deg] (0 when either is zero)."""
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na < 1e-12 or nb < 1e-12:
        return 0.0
    return math.degrees(math.acos(max(-1.0, min(1.0, float(a @ b) / (na * nb)))))


def reach(robot: wbc.RobotModel, make, q0: np.ndarray, T: np.ndarray, seconds: float, max_lin: float) -> dict:
    """One reach: time to 1 mm and 0.5 deg [s] (None if not reached), the deviation of J v's linear part from the
    task rate's on the saturated ticks (some input within 1e-9 of its speed limit) [deg], min arm manipulability, base
    travel [m]."""
    ctrl = make()
    q = q0.copy()
    dev, t_reach, min_m, travel = [], None, math.inf, 0.0
    v_max = robot.v_max
    for k in range(int(round(seconds / DT))):
        Tq = robot.fk(q)
        if (np.linalg.norm(Tq[:3, 3] - T[:3, 3]) < 1e-3
                and math.degrees(rotation_angle(Tq[:3, :3], T[:3, :3])) < 0.5):
            t_reach = k * DT
            break
        min_m = min(min_m, robot.manipulability(q, arm_only=True))
        v = ctrl.velocity(q, T)
        if np.any(np.abs(v) >= v_max * (1.0 - 1e-9)):
            xdot, J = task_rate(robot, q, T, max_lin)
            dev.append(angle_deg((J @ v)[:3], xdot[:3]))
        q_next = robot.integrate(q, v, DT)
        if robot.n_base:
            travel += float(np.linalg.norm(q_next[:2] - q[:2]))
        q = q_next
    return {"t_reach_s": t_reach, "deviation_deg": dev, "min_arm_m": min_m, "base_travel_m": travel}


def summarise(runs: list[dict], seconds: float) -> dict:
    times = [r["t_reach_s"] if r["t_reach_s"] is not None else math.inf for r in runs]
    dev = [d for r in runs for d in r["deviation_deg"]]
    return {"targets": len(runs), "reached": sum(r["t_reach_s"] is not None for r in runs),
            "t_reach_median_s": float(np.median(times)), "t_reach_p90_s": float(np.percentile(times, 90)),
            "saturated_ticks": len(dev), "deviation_median_deg": float(np.median(dev)) if dev else 0.0,
            "deviation_max_deg": float(np.max(dev)) if dev else 0.0,
            "min_arm_m": float(min(r["min_arm_m"] for r in runs)),
            "base_travel_median_m": float(np.median([r["base_travel_m"] for r in runs])),
            "times_s": [None if t == math.inf else t for t in times], "horizon_s": seconds}


def cases(quick: bool, n: int, seed: int) -> dict:
    """name -> (robot, q0, targets, horizon [s], the pose law's linear cap [m/s]): the drive-up at the default cap
    (0.5 m/s, the base's own speed limit: the arm shares the motion, so nothing saturates) and at 1 m/s (a faster
    approach: the base saturates)."""
    slow, q_slow = slow_joint_robot()
    wam = wbc.sim.mobile_wam("differential")
    q_wam = wam.neutral()
    q_wam[wam.arm_idx] = wbc.sim.arm_posture("ready")
    n_wam = max(2, n // 2) if quick else n
    drive = drive_up_targets(wam, q_wam, n_wam, seed)
    return {"slow joint (lift 0.01 m/s)": (slow, q_slow, local_targets(slow, q_slow, n, seed),
                                           12.0 if quick else 30.0, 0.5),
            "mobile WAM drive-up": (wam, q_wam, drive, 8.0 if quick else 12.0, 0.5),
            "mobile WAM drive-up, 1 m/s cap": (wam, q_wam, drive, 8.0 if quick else 12.0, 1.0)}


def fmt(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x:.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 targets per case, shorter horizons (a smoke test)")
    ap.add_argument("--targets", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(pathlib.Path(__file__).resolve().parent / "results"))
    args = ap.parse_args()
    n = 3 if args.quick else args.targets
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results = {}
    for case, (robot, q0, targets, seconds, max_lin) in cases(args.quick, n, args.seed).items():
        results[case] = {}
        for name, make in controllers(robot, max_lin).items():
            results[case][name] = summarise([reach(robot, make, q0, T, seconds, max_lin) for T in targets], seconds)
            r = results[case][name]
            print(f"{case:28s} {name:24s} reach median {fmt(r['t_reach_median_s'])} s, p90 "
                  f"{fmt(r['t_reach_p90_s'])} s, deviation median {r['deviation_median_deg']:.2e} max "
                  f"{r['deviation_max_deg']:.2e} deg over {r['saturated_ticks']} saturated ticks", flush=True)
    lines = ["| case | controller | reached | time to reach, median / p90 [s] | saturated ticks | "
             "direction deviation while saturated, median / max [deg] | min arm M | base travel, median [m] |",
             "|---|---|---|---|---|---|---|---|"]
    for case, per in results.items():
        for name, r in per.items():
            lines.append(f"| {case} | {name} | {r['reached']} of {r['targets']} | {fmt(r['t_reach_median_s'])} / "
                         f"{fmt(r['t_reach_p90_s'])} | {r['saturated_ticks']} | {r['deviation_median_deg']:.2g} / "
                         f"{r['deviation_max_deg']:.2g} | {r['min_arm_m']:.4f} | {r['base_travel_median_m']:.2f} |")
    (out / "compare_saturation.md").write_text(
        "# Saturation: RMRC vs the QP's uniform, unscaled and null-space saturation\n\n"
        f"`python examples/compare_saturation.py{' --quick' if args.quick else ''} --targets {n} --seed {args.seed}`"
        " (time to reach: 1 mm and 0.5 deg; '-' where a target was not reached within the horizon)\n\n"
        + "\n".join(lines) + "\n")
    (out / "compare_saturation.json").write_text(json.dumps(
        {"quick": args.quick, "targets": n, "seed": args.seed, "results": results,
         "seconds": time.perf_counter() - t0}, indent=1))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
