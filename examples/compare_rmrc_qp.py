"""RMRC, the weighted-QP controller and placo side by side on the mobile WAM, in six scenarios.

Scenarios (base at the origin facing +x, arm deployed; shoulder 0.846 m above the floor, 0.2 m ahead of the base):

* ``edge_reach``: a pose 0.98 m from the shoulder, at the edge of the arm's reach;
* ``near_singularity``: the target passes within 1.5 cm of the arm's full vertical stretch and comes back;
* ``joint_limits``: an arm-only move (base locked, as fine moves are) to a target whose nearest solution has the
  elbow 0.4 rad past its lower limit;
* ``pitch_90``: the plug pointing straight down (90 deg pitch: gimbal lock of roll-pitch-yaw);
* ``far_target``: a pose 2 m ahead, out of the arm's reach: the base must drive;
* ``figure_eight``: a 0.5 m x 0.3 m figure-eight in front of the robot, one loop per 8 s;
* ``far_reach_<k>``: seeded far reaches with the base free: a pose 0.9 m from the shoulder in a direction drawn
  uniformly within +-90 deg of azimuth and +-30 deg of elevation, the tool pointing along the azimuth; run on the
  mobile WAM and on a held-out robot the controllers were not tuned on (examples/robots/mobile_panda.urdf, a Franka
  Panda on a differential base, written from its published kinematics and limits).

The moving targets (near_singularity, figure_eight) come with their twist, which every controller feeds forward.
Per controller: tracking error over time, final error, minimum arm manipulability, joint-limit violations (ticks
outside the limits and the worst excess), base travel and time to converge (1 mm and 0.5 deg). Writes a markdown
table, a JSON file and one PNG of error curves into --out (examples/results by default).

A summary table counts, per robot, the far reaches where the QP keeps a minimum arm manipulability at least RMRC's
(equal within 1e-6 counts, and is shown apart as a tie: the QP's default command is RMRC's wherever no constraint is
active), moves the base no more than RMRC (over all reaches, and over those where RMRC's own path stays inside the
joint limits), ends under 0.1 mm and crosses no joint limit.

Run: python examples/compare_rmrc_qp.py [--quick] [--reaches N] [--seed S] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import time

import numpy as np
import wbc.sim

import wbc
from wbc.geometry.rotations import exp_so3, rotation_angle

DT = 0.002
HOME_ARM = wbc.sim.arm_posture("ready")    # the description's ready posture
FORWARD = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])   # plug axis (ee z) along world +x


def pose(R: np.ndarray, p) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def scenarios(robot: wbc.RobotModel, quick: bool) -> dict:
    q0 = robot.neutral()
    q0[robot.arm_idx] = HOME_ARM
    shoulder = robot.fk(q0, frame="wam_link1")[:3, 3]
    s = 0.75 if quick else 1.0
    d = np.array([0.9, 0.3, -0.3])
    edge = pose(FORWARD, shoulder + 0.98 * d / np.linalg.norm(d))
    up = exp_so3(np.array([0.0, -math.pi / 2, 0.0])) @ FORWARD        # plug pointing up

    def near_singular(t: float) -> np.ndarray:
        # from 0.3 m ahead of the top to the top, 1.5 cm short of full stretch, and back
        a = 0.5 - 0.5 * math.cos(2 * math.pi * t / (4.0 * s))
        p = shoulder + np.array([0.3 * (1 - a), 0.0, 0.75 + 0.235 * a])
        return pose(up, p)

    q_bad = q0.copy()
    j4 = robot.arm_idx[3]
    q_bad[j4] = robot.q_min[j4] - 0.4
    limits = robot.fk(q_bad)
    pitch90 = pose(exp_so3(np.array([0.0, math.pi / 2, 0.0])), shoulder + np.array([0.55, 0.1, -0.25]))
    far = pose(FORWARD, np.array([2.0 + shoulder[0], 0.3, shoulder[2] - 0.1]))
    centre = shoulder + np.array([0.65, 0.0, -0.1])

    def eight(t: float) -> np.ndarray:
        w = 2 * math.pi / 8.0
        return pose(FORWARD, centre + np.array([0.0, 0.25 * math.sin(w * t), 0.15 * math.sin(2 * w * t)]))

    return {
        "edge_reach": (q0, lambda t: edge, 4.0 * s, True, False),
        "near_singularity": (q0, near_singular, 8.0 * s, False, False),
        "joint_limits": (q0, lambda t: limits, 4.0 * s, True, True),
        "pitch_90": (q0, lambda t: pitch90, 4.0 * s, True, False),
        "far_target": (q0, lambda t: far, 12.0 * s, True, False),
        "figure_eight": (q0, eight, 16.0 * s, False, False),
    }


PANDA_URDF = pathlib.Path(__file__).resolve().parent / "robots" / "mobile_panda.urdf"
PANDA_HOME = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.7, math.pi / 4])


def robots() -> dict:
    """name -> (robot, arm home posture, shoulder frame) for the mobile WAM and the held-out mobile Panda."""
    from wbc.sim import mobile_wam

    panda = wbc.RobotModel.from_urdf(PANDA_URDF, ee_frame="ee", base_joints=("base_x", "base_y", "base_yaw"),
                                     base="differential")
    return {"mobile WAM": (mobile_wam("differential"), HOME_ARM, "wam_link1"),
            "mobile Panda (held out)": (panda, PANDA_HOME, "panda_link2")}


def far_reaches(robot: wbc.RobotModel, home: np.ndarray, shoulder_frame: str, n: int, seed: int,
                reach: float = 0.9) -> dict:
    """``n`` seeded far-reach scenarios (see the module docstring) from the home posture, base at the origin."""
    q0 = robot.neutral()
    q0[robot.arm_idx] = home
    shoulder = robot.fk(q0, frame=shoulder_frame)[:3, 3]
    rng = np.random.default_rng(seed)
    out = {}
    for k in range(n):
        az, el = rng.uniform(-math.pi / 2, math.pi / 2), rng.uniform(-math.pi / 6, math.pi / 6)
        d = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        T = pose(exp_so3(np.array([0.0, 0.0, az])) @ FORWARD, shoulder + reach * d)
        out[f"far_reach_{k}"] = (q0, lambda t, T=T: T, 4.0, True, False)
    return out


TIE = 1e-6     # relative: two minimum manipulabilities this close come from the same path (the QP's default command
               # is RMRC's wherever no constraint is active; they then differ by rounding and solver tolerance only)


def dominance(per_scenario: dict) -> dict:
    """Over the far reaches: counts where the QP's min arm M >= RMRC's (equal within TIE counts, and is counted
    apart as a tie), base travel <= RMRC's (over all reaches, and over those where RMRC's path stays inside the joint
    limits, the only paths the QP may follow), final error < 0.1 mm, no joint-limit crossing; and the worst ratios."""
    rows = [r for s, r in per_scenario.items() if s.startswith("far_reach_")]
    out = {"reaches": len(rows), "m_at_least_rmrc": 0, "m_ties": 0, "base_at_most_rmrc": 0, "rmrc_inside": 0,
           "base_at_most_rmrc_inside": 0, "error_under_0.1mm": 0, "no_crossing": 0, "worst_m_ratio": math.inf,
           "worst_base_ratio": 0.0, "worst_base_ratio_inside": 0.0}
    for r in rows:
        qp, rm = r["QP"], r["RMRC"]
        m_ratio = qp["min_arm_manipulability"] / rm["min_arm_manipulability"]
        b_ratio = qp["base_travel_m"] / max(rm["base_travel_m"], 1e-9)
        out["m_at_least_rmrc"] += m_ratio >= 1.0 - TIE
        out["m_ties"] += abs(m_ratio - 1.0) <= TIE
        out["base_at_most_rmrc"] += b_ratio <= 1.0
        out["error_under_0.1mm"] += qp["final_pos_mm"] < 0.1
        out["no_crossing"] += qp["limit_violation_ticks"] == 0
        out["worst_m_ratio"] = min(out["worst_m_ratio"], m_ratio)
        out["worst_base_ratio"] = max(out["worst_base_ratio"], b_ratio)
        if rm["limit_violation_ticks"] == 0:
            out["rmrc_inside"] += 1
            out["base_at_most_rmrc_inside"] += b_ratio <= 1.0
            out["worst_base_ratio_inside"] = max(out["worst_base_ratio_inside"], b_ratio)
    return out


def summary_table(summary: dict) -> str:
    """The far-reach summary (:func:`dominance` per robot) as a markdown table."""
    head = ("| robot | far reaches | QP min arm M >= RMRC's (of which ties within 1e-6) | QP base travel <= RMRC's | "
            "the same, where RMRC stays inside its limits | QP final error < 0.1 mm | QP crosses no limit | "
            "worst QP/RMRC min M | worst QP/RMRC base travel (RMRC inside its limits / all) |")
    lines = [head, "|" + "---|" * 9]
    for name, d in summary.items():
        if d["reaches"]:
            lines.append(f"| {name} | {d['reaches']} | {d['m_at_least_rmrc']} ({d['m_ties']}) | "
                         f"{d['base_at_most_rmrc']} | {d['base_at_most_rmrc_inside']} of {d['rmrc_inside']} | "
                         f"{d['error_under_0.1mm']} | {d['no_crossing']} | {d['worst_m_ratio']:.7f} | "
                         f"{d['worst_base_ratio_inside']:.3f} / {d['worst_base_ratio']:.3f} |")
    return "\n".join(lines)


def controllers(robot: wbc.RobotModel) -> dict:
    """Factories taking ``arm_only``: the base locked (RMRC and placo drop its columns, the QP adds a row)."""
    from wbc.constraints import LockedJoints

    from wbc.control.qp_controller import default_constraints

    return {
        "RMRC": lambda arm_only: wbc.RMRC(robot, dt=DT, lock_base=arm_only),
        # RMRC's own saturation (uniform), which the README's table was measured with; the default saturation in
        # the null space is compared in examples/compare_saturation.py
        "QP": lambda arm_only: wbc.QPController(
            robot, dt=DT, constraints=default_constraints(robot) + ([LockedJoints(["base"])] if arm_only else []),
            saturation="uniform"),
        "placo": lambda arm_only: wbc.PlacoController(robot, dt=DT, lock_base=arm_only),
    }


def target_twist(target_at, t: float, h: float = 1e-4) -> np.ndarray:
    """The target's world twist [v; w] by central differences (feed-forward for the moving scenarios)."""
    import pinocchio as pin

    a, b = target_at(max(0.0, t - h)), target_at(t + h)
    span = t + h - max(0.0, t - h)
    return np.concatenate([(b[:3, 3] - a[:3, 3]) / span, pin.log3(b[:3, :3] @ a[:3, :3].T) / span])


def run(robot, make, q0, target_at, duration, static, arm_only):
    ctrl = make(arm_only)
    q = q0.copy()
    n = int(round(duration / DT))
    arm = robot.arm_idx
    t_conv = None
    rows = {"t": [], "pos_mm": [], "ang_deg": [], "m_arm": []}
    violations, worst, travel = 0, 0.0, 0.0
    min_m = math.inf
    wall = time.perf_counter()
    for k in range(n + 1):
        t = k * DT
        T = target_at(t)
        Tq = robot.fk(q)
        ep = float(np.linalg.norm(Tq[:3, 3] - T[:3, 3])) * 1e3
        ea = math.degrees(rotation_angle(Tq[:3, :3], T[:3, :3]))
        m = robot.manipulability(q, arm_only=True)
        min_m = min(min_m, m)
        excess = max(float(np.max(robot.q_min[arm] - q[arm])), float(np.max(q[arm] - robot.q_max[arm])), 0.0)
        if excess > 0:
            violations += 1
            worst = max(worst, excess)
        if static and t_conv is None and ep < 1.0 and ea < 0.5:
            t_conv = t
        if k % 10 == 0:
            rows["t"].append(t)
            rows["pos_mm"].append(ep)
            rows["ang_deg"].append(ea)
            rows["m_arm"].append(m)
        if k == n:
            break
        # the command is held over [t, t + dt]: feed forward the target's mean velocity over that step, its twist at
        # the step's midpoint (the twist at t leaves a lag of about a dt / (2 gain) under an acceleration a)
        ff = None if static else target_twist(target_at, t + 0.5 * DT)
        q_next = robot.integrate(q, ctrl.velocity(q, T, ff), DT)
        if robot.base is not None:
            travel += float(np.linalg.norm(q_next[robot.base_idx[:2]] - q[robot.base_idx[:2]]))
        q = q_next
    pos = np.array(rows["pos_mm"])
    return {
        "final_pos_mm": float(pos[-1]),
        "final_ang_deg": float(rows["ang_deg"][-1]),
        "mean_pos_mm": float(np.mean(pos[len(pos) // 4:])),   # after the first quarter (tracking, not approach)
        "min_arm_manipulability": float(min_m),
        "limit_violation_ticks": violations,
        "worst_violation_rad": float(worst),
        "base_travel_m": float(travel),
        "converge_s": t_conv,
        "wall_s": time.perf_counter() - wall,
        "series": rows,
    }


def table(results: dict) -> str:
    head = ("| scenario | controller | final error [mm / deg] | mean error, last 3/4 [mm] | min arm M | "
            "limit violations [ticks / worst rad] | base travel [m] | converged [s] |")
    lines = [head, "|" + "---|" * 8]
    for scen, per in results.items():
        for name, r in per.items():
            conv = "-" if r["converge_s"] is None else f"{r['converge_s']:.2f}"
            lines.append(f"| {scen} | {name} | {r['final_pos_mm']:.2f} / {r['final_ang_deg']:.2f} | "
                         f"{r['mean_pos_mm']:.2f} | {r['min_arm_manipulability']:.4f} | "
                         f"{r['limit_violation_ticks']} / {r['worst_violation_rad']:.3f} | {r['base_travel_m']:.2f} | "
                         f"{conv} |")
    return "\n".join(lines)


def plot(results: dict, path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(results)
    cols = min(3, n)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 4 * rows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax, (scen, per) in zip(axes.flat, results.items(), strict=False):
        for name, r in per.items():
            s = r["series"]
            ax.semilogy(s["t"], np.maximum(s["pos_mm"], 1e-3), label=name)
        ax.axhline(1.0, color="grey", lw=0.6, ls="--")
        ax.set_title(scen)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("position error [mm]")
        ax.legend()
    fig.suptitle("RMRC vs QP vs placo on the mobile WAM: end-effector position error")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="three-quarter-length scenarios, 3 far reaches (for tests)")
    ap.add_argument("--reaches", type=int, default=8, help="seeded far reaches per robot (default 8)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the far-reach directions")
    ap.add_argument("--out", default=str(pathlib.Path(__file__).parent / "results"), help="output folder")
    ap.add_argument("--only", nargs="*", help="run only these scenarios")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from tqdm import tqdm

    n_reach = min(args.reaches, 3) if args.quick else args.reaches
    results: dict = {}
    todo = []
    for name, (robot, home, shoulder) in robots().items():
        scen = far_reaches(robot, home, shoulder, n_reach, args.seed)
        if name.startswith("mobile WAM"):
            scen = {**scenarios(robot, args.quick), **scen}
        makers = controllers(robot)
        todo += [(name, robot, s, spec, c, makers[c]) for s, spec in scen.items() for c in makers
                 if not args.only or s in args.only]
    for name, robot, s, (q0, target_at, duration, static, arm_only), c, make in tqdm(todo, desc="runs"):
        results.setdefault(name, {}).setdefault(s, {})[c] = run(robot, make, q0, target_at, duration, static,
                                                                arm_only)
    parts, summary = [], {}
    for name, per in results.items():
        summary[name] = dominance(per)
        parts.append(f"### {name}\n\n" + table(per))
    lines = [summary_table(summary)]
    md = "\n\n".join(parts + ["### Far reaches, QP against RMRC\n\n" + "\n".join(lines)])
    print(md)
    (out / "compare_rmrc_qp.md").write_text(md + "\n")
    slim = {n: {s: {c: {k: v for k, v in r.items() if k != "series"} for c, r in sc.items()} for s, sc in per.items()}
            for n, per in results.items()}
    (out / "compare_rmrc_qp.json").write_text(json.dumps({"quick": args.quick, "seed": args.seed, "results": slim,
                                                          "far_reach_summary": summary}, indent=1))
    wam = next(iter(results.values()))
    plot({s: r for s, r in wam.items() if not s.startswith("far_reach_")} or wam, out / "compare_rmrc_qp.png")
    print(f"wrote {out / 'compare_rmrc_qp.md'}, .json and .png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
