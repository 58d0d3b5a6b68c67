"""Projected, weighted and strict priorities side by side on the mobile WAM: pose error at convergence, arm
manipulability, tick cost.

The same terms for all three forms: a pose task (FrameTask), the manipulability climb, a posture, the base weights
and damping; velocity limits and joint-limit dampers as hard rows (plus a collision row where the scenario has an
obstacle). "projected" and "weighted" get them as one list (QPController(hierarchy=...); projected runs the compiled
default build); "strict" gets levels=[[pose], [climb, posture, base, damping]]. Scenarios:

* conflict_posture: a 0.25 m reach with a posture (cost 1e-2) pulling every arm joint 0.6 rad away;
* near_limit: a target whose configuration has wam_j6 0.05 rad from its upper limit, a posture pulling it 1 rad
  past the limit (the damper holds the joint, the posture cannot have it);
* obstacle: a 0.4 m reach along +y with a 5 cm sphere half way (a CollisionAvoidance row, hard in every form).

Tick cost is build + solve [us], measured in the same run, the three forms interleaved tick by tick so that the
host's drift falls on all alike. Results: examples/results/compare_hierarchies.{md,json} (README, "Strict
priorities"). ``--quick`` runs 400 ticks per scenario (the test's variant).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import numpy as np
from wbc.constraints import CollisionAvoidance, JointLimitDamper, VelocityLimit
from wbc.sim.paths import MOBILE_WAM_XML
from wbc.sim.robots import MOBILE_WAM_BASE_JOINTS
from wbc.tasks import BaseTask, DampingTask, FrameTask, ManipulabilityTask, PostureTask

import wbc
from wbc.geometry.rotations import rotation_angle

HOME = np.array([0.0, 0.6, 0.0, 1.8, 0.0, 0.6, 0.0])
FORMS = ("projected", "weighted", "strict")


def robot_model() -> wbc.RobotModel:
    return wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, "ee", base_joints=MOBILE_WAM_BASE_JOINTS, base="differential",
                                    collision_groups=(1,))


def home(robot):
    q = robot.neutral()
    q[robot.arm_idx] = HOME
    return q


def scenarios(robot):
    """name -> (start q, target, posture reference, posture cost, obstacles)."""
    q = home(robot)
    out = {}
    T = robot.fk(q)
    T[:3, 3] += [0.25, -0.15, 0.1]
    q_ref = q.copy()
    q_ref[robot.arm_idx] += 0.6
    out["conflict_posture"] = (q, T, q_ref, 1e-2, [])
    goal = q.copy()
    j6 = robot.arm_idx[5]
    goal[j6] = robot.q_max[j6] - 0.05
    goal[robot.arm_idx[0]] += 0.3
    q_ref = q.copy()
    q_ref[j6] = robot.q_max[j6] + 1.0
    out["near_limit"] = (q, robot.fk(goal), q_ref, 1e-2, [])
    T = robot.fk(q)
    p0 = T[:3, 3].copy()
    T[:3, 3] = p0 + [0.0, 0.4, 0.0]
    out["obstacle"] = (q, T, q.copy(), 1e-3, [wbc.Obstacle.sphere(0.05, p0 + [0.0, 0.2, 0.0])])
    return out


def controller(robot, form, q_ref, posture_cost, obstacles):
    frame = FrameTask()
    manip = ManipulabilityTask(cost=2e-5)
    posture = PostureTask(robot, q_ref=q_ref, cost=posture_cost)
    base = BaseTask(robot, frame)
    damping = DampingTask(robot, cost=1e-5)
    cons = [JointLimitDamper(), VelocityLimit()]
    if obstacles:
        cons.append(CollisionAvoidance(robot, obstacles, self_collision=False))
    if form == "strict":
        return wbc.QPController(robot, hierarchy="strict", constraints=cons,
                                levels=[[frame], [manip, posture, base, damping]])
    return wbc.QPController(robot, tasks=[frame, manip, posture, base, damping], constraints=cons, hierarchy=form)


def run(robot, scenario, ticks):
    q0, T, q_ref, cost, obstacles = scenario
    ctrls = {f: controller(robot, f, q_ref, cost, obstacles) for f in FORMS}
    qs = {f: q0.copy() for f in FORMS}
    times = {f: [] for f in FORMS}
    min_m = {f: np.inf for f in FORMS}
    solves = {f: 0 for f in FORMS}
    fallbacks = {f: 0 for f in FORMS}
    for c in ctrls.values():
        c.frame_task.set_target(T)
    for _ in range(ticks):
        for f in FORMS:
            c = ctrls[f]
            t0 = time.perf_counter()
            v = c.solve(c.build(qs[f]))
            times[f].append(time.perf_counter() - t0)
            qs[f] = robot.integrate(qs[f], v, c.dt)
            min_m[f] = min(min_m[f], robot.manipulability(qs[f], arm_only=True))
            solves[f] += c.last_stages if not c.last_shortcut else 0
            fallbacks[f] += c.status != "solved"
    out = {}
    for f in FORMS:
        Tq = robot.fk(qs[f])
        us = np.array(times[f][min(50, ticks // 4):]) * 1e6
        out[f] = {"final_pos_mm": float(np.linalg.norm(Tq[:3, 3] - T[:3, 3]) * 1e3),
                  "final_rot_deg": float(np.degrees(rotation_angle(Tq[:3, :3], T[:3, :3]))),
                  "final_arm_M": float(robot.manipulability(qs[f], arm_only=True)),
                  "min_arm_M": float(min_m[f]), "median_us": float(np.median(us)),
                  "p99_us": float(np.percentile(us, 99)), "solves_per_tick": solves[f] / ticks,
                  "fallbacks": fallbacks[f]}
    for f in FORMS:
        out[f]["tick_vs_projected"] = out[f]["median_us"] / out["projected"]["median_us"]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="400 ticks per scenario (the test's variant)")
    ap.add_argument("--ticks", type=int, default=2500, help="ticks per scenario (2 ms each)")
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path(__file__).parent / "results")
    args = ap.parse_args()
    ticks = 400 if args.quick else args.ticks
    robot = robot_model()
    results = {name: run(robot, sc, ticks) for name, sc in scenarios(robot).items()}
    lines = [f"# Projected, weighted and strict priorities ({ticks} ticks of 2 ms per scenario, mobile WAM)", "",
             "| scenario | form | final error [mm / deg] | final arm M | min arm M | median tick [us] | p99 [us] | "
             "x projected | QP solves per tick |", "|---|---|---|---:|---:|---:|---:|---:|---:|"]
    for name, res in results.items():
        for f in FORMS:
            r = res[f]
            lines.append(f"| {name} | {f} | {r['final_pos_mm']:.3f} / {r['final_rot_deg']:.3f} | "
                         f"{r['final_arm_M']:.4f} | {r['min_arm_M']:.4f} | {r['median_us']:.1f} | {r['p99_us']:.1f} |"
                         f" {r['tick_vs_projected']:.2f} | {r['solves_per_tick']:.2f} |")
    text = "\n".join(lines) + "\n"
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "compare_hierarchies.md").write_text(text)
    (args.out / "compare_hierarchies.json").write_text(json.dumps({"ticks": ticks, "results": results}, indent=1))


if __name__ == "__main__":
    main()
