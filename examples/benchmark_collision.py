"""Collision avoidance beside the peers: the tick's cost with 0, 5, 10 and 20 robot/obstacle pairs inside the
influence distance, and the clearance each controller keeps on seeded reaches past obstacles, in one run.

Controllers, all with the same distance law (the velocity damper d_dot >= -xi (d - d_safe) / (d_i - d_safe), with
d_safe 0.02 m, d_i 0.15 m, xi 1 m/s):

* **wbc**: ``wbc.QPController`` with its default terms plus ``wbc.constraints.CollisionAvoidance`` (obstacle pairs
  only, ``modulate=True``: the pose task's rate bent around obstacles near the hand, wbc.control.hand_modulation),
  rows from coal's distances over the Pinocchio model; **wbc, rows only** the same without the modulation;
* **mink**: ``mink.CollisionAvoidanceLimit`` on the MuJoCo model with the obstacles added as mocap geoms, its gain set
  to xi dt / (d_i - d_safe) so that its per-step bound is the same damper, its minimum distance d_safe and its
  detection distance d_i; plus the ``FrameTask``/``PostureTask``/limits of examples/peers.py;
* **pink**: ``pink.barriers.SelfCollisionBarrier`` over the same Pinocchio model and coal shapes as wbc, whose
  collision pairs are the robot/obstacle pairs: h = d - d_safe on the N closest pairs (ticks: N = the pairs wbc
  finds inside d_i, at least 1; reaches: N = 4), J v >= -gamma h with gamma = xi / (d_i - d_safe); its
  safe-displacement cost off (gain 0), so that the QP holds the same rows and nothing more. pink has no influence
  distance: its rows are there at any distance.

Robots: the mobile WAM (sim/assets/mobile_wam.xml, its group-1 collision geoms; wbc drives the differential base,
the peers see the planar base as three joints as in examples/benchmark_controllers.py) and a fixed Panda arm
(the Panda of examples/robots/mobile_panda.urdf, its published kinematics and limits, taken off the base and given
coarse cylinder and sphere collision shapes by this script; MuJoCo compiles the same URDF for mink).

Ticks: each case holds the robot at one configuration with exactly k pairs inside d_i (counted by the constraint's
own broad and narrow phase) while the target circles 2 cm around a point 5 cm off the hand, so every tick builds a
fresh problem with the same rows; a tick is kinematics + distances + build + solve + integrate, where the solve is the
solver's, or wbc's interior shortcut when the objective's minimiser meets the box and every row (then it is the QP's
solution; the tables say how often, and the "solver every tick" rows time wbc with the shortcut off).

Reaches: seeded reaches from a perturbed home posture to a target 0.3-0.4 m away with a sphere or a pillar (a
vertical capsule) across the straight path; every controller runs closed loop for a fixed time, and the distance is
measured every tick by wbc's coal model (``RobotModel.min_distance``) for all of them. A collision-free path is
taken to exist when a witness exists: the QP without collision rows, steered through a via point beside the obstacle
(either side, or above a sphere), reaches the target (< 1 mm) keeping every distance >= d_safe. The figure is the
first pillar reach of the mobile WAM that the QP completes.

    python examples/benchmark_collision.py            # 10 rounds of 200 timed ticks per case, 20 reaches per robot
    python examples/benchmark_collision.py --quick    # a short variant, for tests
Writes examples/results/benchmark_collision.{json,md} and collision_reach.png (or under --out).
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
import tempfile
import time
import xml.etree.ElementTree as ET

import numpy as np
from wbc.constraints import CollisionAvoidance
from wbc.sim.paths import MOBILE_WAM_XML
from wbc.sim.robots import MOBILE_WAM_BASE_JOINTS

import wbc
from wbc.control.qp_controller import default_constraints

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from peers import GAIN, POSTURE_COST, mjcf_velocity_limits  # noqa: E402

HERE = pathlib.Path(__file__).resolve().parent
PANDA_SOURCE = HERE / "robots" / "mobile_panda.urdf"
DT = 0.002
D_SAFE, D_INFLUENCE, XI = 0.02, 0.15, 1.0       # [m], [m], [m/s]
PAIR_COUNTS = (0, 5, 10, 20)
TOL_REACH = 1e-3                                  # [m]
TARGETS = {"qp_clearance_margin_m": 1e-3, "qp_reach_rate": 0.95, "qp_overhead_10_pairs": 3.0,
           "qp_speedup_vs_mink_10_pairs": 3.0}
WAM_HOME = np.array([0.0, 0.6, 0.0, 1.8, 0.0, 0.6, 0.0])
PANDA_HOME = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785])

# (link, start, end, radius): a cylinder from start to end in the link's frame [m] with a sphere at each end; the
# Panda's links follow its DH frames (examples/robots/mobile_panda.urdf), the radii are round figures of its casing
PANDA_SHAPES = (
    ("panda_link0", (0.0, 0.0, 0.0), (0.0, 0.0, 0.14), 0.08),
    ("panda_link1", (0.0, 0.0, -0.19), (0.0, 0.0, 0.0), 0.065),
    ("panda_link2", (0.0, 0.0, 0.0), (0.0, -0.20, 0.0), 0.06),
    ("panda_link3", (0.0, 0.0, -0.10), (0.0825, 0.0, 0.0), 0.06),
    ("panda_link4", (0.0, 0.0, 0.0), (-0.0825, 0.10, 0.0), 0.06),
    ("panda_link5", (0.0, 0.0, -0.28), (0.0, 0.0, -0.02), 0.05),
    ("panda_link6", (0.0, 0.0, 0.0), (0.088, 0.0, 0.0), 0.05),
    ("panda_link7", (0.0, 0.0, 0.0), (0.0, 0.0, 0.16), 0.04),
)


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


# ---------------------------------------------------------------- the robots


def _rpy_z_to(u: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw of a rotation taking z onto the unit vector u."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, u)
    s, c = np.linalg.norm(axis), float(z @ u)
    if s < 1e-12:
        R = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    else:
        R = wbc.geometry.rotations.exp_so3(axis / s * math.atan2(s, c))
    roll = math.atan2(R[2, 1], R[2, 2])
    pitch = math.atan2(-R[2, 0], math.hypot(R[2, 1], R[2, 2]))
    yaw = math.atan2(R[1, 0], R[0, 0])
    return roll, pitch, yaw


def panda_urdf(out_dir: pathlib.Path) -> pathlib.Path:
    """A fixed-base Panda URDF with collision shapes (PANDA_SHAPES), written into out_dir from the held-out
    description's arm (its base and the base's joints dropped, panda_link0 the root)."""
    root = ET.parse(PANDA_SOURCE).getroot()
    drop_links = {"world", "base_x_link", "base_y_link", "base"}
    drop_joints = {"base_x", "base_y", "base_yaw", "arm_mount"}
    for el in list(root):
        if (el.tag == "link" and el.get("name") in drop_links) or (el.tag == "joint" and el.get("name") in drop_joints):
            root.remove(el)
    links = {el.get("name"): el for el in root.iter("link")}
    for link, a, b, r in PANDA_SHAPES:
        a, b = np.array(a), np.array(b)
        u = b - a
        length = float(np.linalg.norm(u))
        el = links[link]
        for k, p in enumerate((a, b)):
            c = ET.SubElement(el, "collision", name=f"{link}_ball{k}")
            ET.SubElement(c, "origin", xyz=" ".join(f"{x:.6g}" for x in p), rpy="0 0 0")
            ET.SubElement(ET.SubElement(c, "geometry"), "sphere", radius=f"{r:g}")
        if length > 1e-9:
            c = ET.SubElement(el, "collision", name=f"{link}_tube")
            rpy = _rpy_z_to(u / length)
            ET.SubElement(c, "origin", xyz=" ".join(f"{x:.6g}" for x in (a + b) / 2),
                          rpy=" ".join(f"{x:.9g}" for x in rpy))
            ET.SubElement(ET.SubElement(c, "geometry"), "cylinder", radius=f"{r:g}", length=f"{length:.6g}")
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(mj, "compiler", fusestatic="false", discardvisual="true", balanceinertia="true")
    path = out_dir / "panda_collision.urdf"
    ET.ElementTree(root).write(path, xml_declaration=True, encoding="unicode")
    return path


class Case:
    """One robot as every controller sees it: wbc's model (``robot``), a holonomic wbc model for pink's Pinocchio
    model (same joints), the MuJoCo spec source for mink, the home posture and the joints mink must freeze."""

    def __init__(self, name: str, tmp: pathlib.Path) -> None:
        self.name = name
        if name == "mobile WAM":
            kw = dict(base_joints=MOBILE_WAM_BASE_JOINTS, collision_groups=(1,))
            self.robot = wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, "ee", base="differential", **kw)
            self.robot_h = wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, "ee", base="holonomic", **kw)
            self.mjcf = MOBILE_WAM_XML
            self.home = WAM_HOME
            self.mink_groups = (1,)
            self.vlim = mjcf_velocity_limits(MOBILE_WAM_XML)
            self.description = "sim/assets/mobile_wam.xml, group-1 collision geoms; wbc: differential base"
        else:
            path = panda_urdf(tmp)
            self.robot = wbc.RobotModel.from_urdf(path, "ee")
            self.robot_h = self.robot
            self.mjcf = str(path)
            self.home = PANDA_HOME
            self.mink_groups = None
            root = ET.parse(path).getroot()
            self.vlim = {j.get("name"): float(j.find("limit").get("velocity")) for j in root.iter("joint")
                         if j.find("limit") is not None}
            self.description = ("the Panda of examples/robots/mobile_panda.urdf on a fixed base, with cylinder and "
                                "sphere collision shapes added by this script")
        self.q_home = self.robot.neutral()
        self.q_home[self.robot.arm_idx] = self.home

    def mujoco_model(self, obstacles):
        """The MuJoCo model with the obstacles as mocap geoms, and (robot geom ids, obstacle geom ids, qpos
        addresses of wbc's joints, dof addresses to freeze)."""
        import mujoco

        spec = mujoco.MjSpec.from_file(self.mjcf)
        if self.name != "mobile WAM":
            ee = spec.body("ee")
            ee.add_site(name="ee", pos=[0.0, 0.0, 0.0])
        for k, ob in enumerate(obstacles):
            T = ob.T
            quat = wbc.geometry.rotations.quat_from_matrix(T[:3, :3])     # (w, x, y, z), as MuJoCo
            body = spec.worldbody.add_body(name=f"obstacle{k}", mocap=True, pos=T[:3, 3], quat=quat)
            if ob.kind == "sphere":
                body.add_geom(name=f"obstacle{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[ob.size[0], 0, 0],
                              contype=1, conaffinity=1, group=3)
            elif ob.kind == "capsule":
                body.add_geom(name=f"obstacle{k}", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                              size=[ob.size[0], ob.size[1] / 2, 0], contype=1, conaffinity=1, group=3)
            else:
                body.add_geom(name=f"obstacle{k}", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(ob.size), contype=1,
                              conaffinity=1, group=3)
        model = spec.compile()
        world = 0
        robot_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] != world
                       and not model.body(int(model.geom_bodyid[g])).name.startswith("obstacle")
                       and (self.mink_groups is None or model.geom_group[g] in self.mink_groups)]
        for g in robot_geoms:           # the robot's collision geoms collide with the obstacles (contype 1)
            model.geom_conaffinity[g] = 1
        ob_geoms = [model.geom(f"obstacle{k}").id for k in range(len(obstacles))]
        names = [model.joint(j).name for j in range(model.njnt)]
        qadr = np.array([model.jnt_qposadr[names.index(n)] for n in self.robot.joint_names], dtype=int)
        frozen = [int(model.jnt_dofadr[j]) for j, n in enumerate(names) if n not in self.robot.joint_names]
        if len(robot_geoms) != len(self.robot.collision.names):
            raise RuntimeError(f"{self.name}: mink sees {len(robot_geoms)} robot geoms, wbc "
                               f"{len(self.robot.collision.names)}")
        return model, robot_geoms, ob_geoms, qadr, frozen


# ---------------------------------------------------------------- the controllers, one stepping interface


def _peer_solver() -> str:
    import qpsolvers

    default = "daqp"        # wbc.QPController's default backend, so that the peers solve with the same one
    return default if default in qpsolvers.available_solvers else qpsolvers.available_solvers[0]


class WbcRun:
    """wbc.QPController (default terms) with or without CollisionAvoidance over the obstacles."""

    family = "wbc"

    def __init__(self, case: Case, obstacles, q0: np.ndarray, collision: bool, interior_shortcut: bool = True,
                 modulate: bool = True):
        self.robot = case.robot
        cons = None
        self.term = None
        if collision:
            self.term = CollisionAvoidance(self.robot, obstacles, d_safe=D_SAFE, d_influence=D_INFLUENCE, gain=XI,
                                           self_collision=False, modulate=modulate)
            cons = default_constraints(self.robot) + [self.term]
        self.ctrl = wbc.QPController(self.robot, dt=DT, constraints=cons, interior_shortcut=interior_shortcut)
        self.q = np.array(q0, dtype=float)

    def tick_at(self, q: np.ndarray, target: np.ndarray) -> np.ndarray:
        return self.robot.integrate(q, self.ctrl.velocity(q, target), DT)

    def step(self, target: np.ndarray) -> np.ndarray:
        self.q = self.tick_at(self.q, target)
        return self.q

    def rows(self, q: np.ndarray) -> int:
        if self.term is None:
            return 0
        self.term.distances.update(np.array(q, dtype=float))
        return self.term.distances.near(D_INFLUENCE)


class MinkRun:
    """mink on the MuJoCo model with the obstacles as mocap geoms: FrameTask + PostureTask, configuration and velocity
    limits (examples/peers.py) and, with ``collision``, CollisionAvoidanceLimit on every robot/obstacle geom pair."""

    family = "mink"

    def __init__(self, case: Case, obstacles, q0: np.ndarray, collision: bool):
        import mink

        self._mink = mink
        model, robot_geoms, ob_geoms, self.qadr, frozen = case.mujoco_model(obstacles)
        self.model = model
        qpos = model.qpos0.copy()
        qpos[self.qadr] = q0
        self.configuration = mink.Configuration(model, qpos)
        self.frame_task = mink.FrameTask("ee", "site", position_cost=1.0, orientation_cost=1.0, gain=GAIN * DT)
        posture = mink.PostureTask(model, cost=POSTURE_COST, gain=GAIN * DT)
        posture.set_target(qpos.copy())
        self.tasks = [self.frame_task, posture]
        names = [model.joint(j).name for j in range(model.njnt)]
        self.limits = [mink.ConfigurationLimit(model),
                       mink.VelocityLimit(model, {n: v for n, v in case.vlim.items() if n in names})]
        self.collision = None
        if collision and ob_geoms:
            self.collision = mink.CollisionAvoidanceLimit(
                model, [(robot_geoms, ob_geoms)], gain=XI * DT / (D_INFLUENCE - D_SAFE),
                minimum_distance_from_collisions=D_SAFE, collision_detection_distance=D_INFLUENCE)
            self.limits.append(self.collision)
        self.constraints = [mink.DofFreezingTask(model, dof_indices=frozen)] if frozen else []
        self.solver = _peer_solver()
        self._qpos = qpos

    def _solve(self, target: np.ndarray) -> np.ndarray:
        self.frame_task.set_target(self._mink.SE3.from_matrix(target))
        return self._mink.solve_ik(self.configuration, self.tasks, DT, self.solver, limits=self.limits,
                                   constraints=self.constraints)

    def tick_at(self, q: np.ndarray, target: np.ndarray) -> np.ndarray:
        self._qpos[self.qadr] = q
        self.configuration.update(self._qpos)
        return self.configuration.integrate(self._solve(target), DT)[self.qadr]

    def step(self, target: np.ndarray) -> np.ndarray:
        self.configuration.integrate_inplace(self._solve(target), DT)
        return self.configuration.q[self.qadr].copy()

    def rows(self, q: np.ndarray) -> int:
        if self.collision is None:
            return 0
        self._qpos[self.qadr] = q
        self.configuration.update(self._qpos)
        return int(np.isfinite(self.collision.compute_qp_inequalities(self.configuration, DT).h).sum())


class PinkRun:
    """pink over the holonomic wbc model's Pinocchio model: FrameTask + PostureTask, configuration and velocity
    limits (examples/peers.py) and, with ``collision``, SelfCollisionBarrier over the robot/obstacle pairs."""

    family = "pink"

    def __init__(self, case: Case, obstacles, q0: np.ndarray, collision: bool, n_pairs: int = 1):
        import pink
        import pinocchio as pin
        from pink.barriers import SelfCollisionBarrier
        from pink.limits import ConfigurationLimit, VelocityLimit
        from pink.tasks import FrameTask, PostureTask

        self._pin, self._solve_ik = pin, pink.solve_ik
        robot = case.robot_h
        model = pin.Model(robot.model)
        names = list(model.names)
        for n, v in case.vlim.items():
            if n in names:
                j = model.joints[model.getJointId(n)]
                model.velocityLimit[j.idx_v] = v
        lo, hi = model.lowerPositionLimit, model.upperPositionLimit
        free = ~(np.isfinite(lo) & np.isfinite(hi) & (np.abs(lo) < 1e10) & (np.abs(hi) < 1e10))
        model.lowerPositionLimit = np.where(free, -1e3, lo)     # the planar base: no position limit in effect
        model.upperPositionLimit = np.where(free, 1e3, hi)
        self.model = model
        gm = None
        if collision and obstacles:
            gm = robot.pair_distances(obstacles, False).geom_model.copy()      # wbc's coal shapes and pairs
        self.configuration = pink.Configuration(model, model.createData(), np.array(q0, dtype=float),
                                                collision_model=gm)
        self.frame_task = FrameTask("ee", position_cost=1.0, orientation_cost=1.0, gain=GAIN * DT)
        posture = PostureTask(cost=POSTURE_COST, gain=GAIN * DT)
        posture.set_target(np.array(q0, dtype=float))
        self.tasks = [self.frame_task, posture]
        self.limits = [ConfigurationLimit(model), VelocityLimit(model)]
        self.barriers = []
        if gm is not None:
            n = max(1, min(n_pairs, len(gm.collisionPairs)))
            self.barriers = [SelfCollisionBarrier(n, gain=XI / (D_INFLUENCE - D_SAFE), safe_displacement_gain=0.0,
                                                  d_min=D_SAFE)]
        self.solver = _peer_solver()

    def _solve(self, target: np.ndarray) -> np.ndarray:
        self.frame_task.set_target(self._pin.SE3(target[:3, :3].copy(), target[:3, 3].copy()))
        return self._solve_ik(self.configuration, self.tasks, DT, solver=self.solver, limits=self.limits,
                              barriers=self.barriers)

    def tick_at(self, q: np.ndarray, target: np.ndarray) -> np.ndarray:
        self.configuration.update(q)
        return self.configuration.integrate(self._solve(target), DT)

    def step(self, target: np.ndarray) -> np.ndarray:
        self.configuration.integrate_inplace(self._solve(target), DT)
        return np.array(self.configuration.q)

    def rows(self, q: np.ndarray) -> int:
        return self.barriers[0].dim if self.barriers else 0


# ---------------------------------------------------------------- the tick: k pairs inside the influence distance


def pair_count(robot: wbc.RobotModel, obstacles, q: np.ndarray) -> tuple[int, np.ndarray]:
    """(pairs inside d_influence at q as CollisionAvoidance's own broad and narrow phase finds them, their
    distances [m])."""
    term = CollisionAvoidance(robot, obstacles, d_safe=D_SAFE, d_influence=D_INFLUENCE, gain=XI,
                              self_collision=False)
    pd = term.distances
    pd.update(q)
    m = pd.near(D_INFLUENCE)
    return m, pd.d[:m].copy()


def place_obstacles(robot: wbc.RobotModel, q: np.ndarray, k: int, rng: np.random.Generator,
                    radius: float = 0.03, n_candidates: int = 400) -> list[wbc.Obstacle]:
    """Spheres around the robot at q whose pairs inside d_influence number exactly k, each pair at least 0.05 m and
    no pair within 5 mm of d_influence (so that the count is not on a knife's edge), greedily from seeded candidates
    placed 0.05-0.14 m off the moving shapes' bounding spheres."""
    if k == 0:
        return []
    pd0 = robot.pair_distances([wbc.Obstacle.sphere(radius, [50.0, 50.0, 50.0])], False)
    pd0.update(q)
    moving = sorted({int(i) for i in pd0.first})                        # robot shapes that pair with obstacles
    centres, radii = pd0._centre[moving], pd0._radius[moving]
    cands = []
    for _ in range(n_candidates):
        s = int(rng.integers(len(moving)))
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        cands.append(wbc.Obstacle.sphere(radius, centres[s] + u * (radii[s] + radius + rng.uniform(0.05, 0.14)),
                                         name=f"c{len(cands)}"))
    pd = robot.pair_distances(cands, False)
    pd.update(q)
    m = pd.near(D_INFLUENCE + 0.005)
    n_robot = len(robot.collision.names)
    counts = np.zeros(len(cands), dtype=int)
    bad = np.zeros(len(cands), dtype=bool)
    for r in range(m):
        ob = int(pd.second[pd.index[r]]) - n_robot
        d = pd.d[r]
        if d < 0.05 or d > D_INFLUENCE - 0.005:
            bad[ob] = True
        counts[ob] += 1
    chosen, need = [], k
    for i in rng.permutation(len(cands)):
        if bad[i] or counts[i] == 0 or counts[i] > need:
            continue
        chosen.append(wbc.Obstacle.sphere(radius, cands[i].T[:3, 3], name=f"ball{len(chosen)}"))
        need -= int(counts[i])
        if need == 0:
            break
    got, _ = pair_count(robot, chosen, q)
    if got != k:
        raise RuntimeError(f"could place {got} pairs, not {k}; more candidates needed")
    return chosen


def time_ticks(run, q: np.ndarray, targets: list[np.ndarray], jitter: np.ndarray, warmup: int
               ) -> tuple[np.ndarray, int, int]:
    """Per-tick times [us] of run.tick_at at q (plus the tick's jitter) toward each target, after warm-up, and for
    wbc how many timed ticks solved the hierarchy in two more stages (a constraint moved the solution: 3 solves) and
    how many took the interior shortcut (no solver call: the objective's minimiser met the box and every row)."""
    out = np.zeros(len(targets) - warmup)
    ctrl = getattr(run, "ctrl", None)
    staged = shortcut = 0
    gc.collect()
    gc.disable()
    try:
        for i, T in enumerate(targets):
            qi = q + jitter[i]
            t0 = time.perf_counter_ns()
            run.tick_at(qi, T)
            t1 = time.perf_counter_ns()
            if i >= warmup:
                out[i - warmup] = (t1 - t0) / 1e3
                staged += ctrl is not None and ctrl.last_stages > 1
                shortcut += ctrl is not None and ctrl.last_shortcut
    finally:
        gc.enable()
    return out, staged, shortcut


def tick_benchmark(case: Case, ticks: int, warmup: int, repeats: int, rng: np.random.Generator) -> dict:
    """Median and p99 tick [us] of every controller with k = 0, 5, 10, 20 pairs inside d_influence."""
    robot = case.robot
    q = case.q_home.copy()
    biggest = place_obstacles(robot, q, max(PAIR_COUNTS), rng)
    scenes = {}
    for k in PAIR_COUNTS:
        if k == 0:        # the largest set, lifted 2 m: obstacles present, none inside d_influence
            obs = [wbc.Obstacle.sphere(o.size[0], o.T[:3, 3] + [0.0, 0.0, 2.0], name=o.name) for o in biggest]
        elif k == max(PAIR_COUNTS):
            obs = biggest
        else:
            obs = place_obstacles(robot, q, k, rng)
        scenes[k] = obs
    T0 = robot.fk(q)
    n = warmup + ticks
    targets = []
    for i in range(n):
        a = 2.0 * math.pi * i / 500.0
        T = T0.copy()
        T[:3, 3] += np.array([0.0, 0.05, 0.0]) + 0.02 * np.array([math.cos(a), 0.0, math.sin(a)])
        targets.append(T)
    jitter = np.zeros((n, robot.nq))
    jitter[:, robot.arm_idx] = rng.uniform(-2e-4, 2e-4, (n, len(robot.arm_idx)))
    specs = [("wbc", "no collision rows", None, lambda: WbcRun(case, [], q, False)),
             ("wbc", "no collision rows, solver every tick", None,
              lambda: WbcRun(case, [], q, False, interior_shortcut=False))]
    for k in PAIR_COUNTS:
        specs.append(("wbc", "CollisionAvoidance", k, lambda k=k: WbcRun(case, scenes[k], q, True)))
    for k in PAIR_COUNTS:
        specs.append(("wbc", "CollisionAvoidance, rows only", k,
                      lambda k=k: WbcRun(case, scenes[k], q, True, modulate=False)))
    for k in PAIR_COUNTS:
        specs.append(("wbc", "CollisionAvoidance, solver every tick", k,
                      lambda k=k: WbcRun(case, scenes[k], q, True, interior_shortcut=False)))
    specs.append(("mink", "no collision limit", None, lambda: MinkRun(case, [], q, False)))
    for k in PAIR_COUNTS:
        specs.append(("mink", "CollisionAvoidanceLimit", k, lambda k=k: MinkRun(case, scenes[k], q, True)))
    specs.append(("pink", "no barrier", None, lambda: PinkRun(case, [], q, False)))
    for k in PAIR_COUNTS:
        specs.append(("pink", "SelfCollisionBarrier (robot/obstacle pairs)", k,
                      lambda k=k: PinkRun(case, scenes[k], q, True, n_pairs=k)))
    runs = [f() for *_, f in specs]
    times: list[list[np.ndarray]] = [[] for _ in specs]
    staged, shortcut = [0] * len(specs), [0] * len(specs)
    for rep in range(repeats):
        order = range(len(specs)) if rep % 2 == 0 else reversed(range(len(specs)))
        for i in order:
            t, n, m = time_ticks(runs[i], q, targets, jitter, warmup)
            times[i].append(t)
            staged[i] += n
            shortcut[i] += m
    rows = []
    for (family, terms, k, _), run, ts, n3, ns in zip(specs, runs, times, staged, shortcut, strict=True):
        us = np.concatenate(ts)
        rows.append({"controller": family, "terms": terms, "pairs_inside": k,
                     "obstacles": len(scenes[k]) if k is not None else 0, "rows_seen": run.rows(q),
                     "median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)),
                     "mean_us": float(us.mean()), "repeat_medians_us": [float(np.median(t)) for t in ts],
                     "ticks_timed": int(len(us)),
                     "three_stage_share": (n3 / len(us)) if family == "wbc" else None,
                     "shortcut_share": (ns / len(us)) if family == "wbc" else None})
    return {"rows": rows, "q": q.tolist(),
            "scenes": {str(k): [{"center": o.T[:3, 3].tolist(), "radius": o.size[0]} for o in v]
                       for k, v in scenes.items()}}


# ---------------------------------------------------------------- reaches past obstacles


def make_reach(case: Case, i: int, rng: np.random.Generator) -> dict:
    """Reach i: a perturbed home start, a target 0.3-0.4 m away (mostly sideways), and across the straight path a
    sphere (even i) or a pillar (odd i: a vertical capsule 0.4 m long) centred within 2 cm of the path's middle."""
    robot = case.robot
    for _ in range(50):
        q0 = case.q_home.copy()
        q0[robot.arm_idx] += rng.uniform(-0.15, 0.15, len(robot.arm_idx))
        T0 = robot.fk(q0)
        p0 = T0[:3, 3]
        side = 1.0 if i % 4 < 2 else -1.0
        ang = rng.uniform(-0.5, 0.5)
        u = np.array([math.sin(ang), side * math.cos(ang), rng.uniform(-0.2, 0.2)])
        u /= np.linalg.norm(u)
        length = rng.uniform(0.3, 0.4)
        w = np.cross(u, [0.0, 0.0, 1.0])
        w /= np.linalg.norm(w)
        mid = p0 + 0.5 * length * u + rng.uniform(-0.02, 0.02) * w
        if i % 2 == 0:
            r = rng.uniform(0.04, 0.06)
            ob = wbc.Obstacle.sphere(r, mid, name="sphere")
        else:
            r = rng.uniform(0.03, 0.04)
            T = np.eye(4)
            T[:3, 3] = mid
            ob = wbc.Obstacle.capsule(r, 0.4, T, name="pillar")
        target = T0.copy()
        target[:3, 3] = p0 + length * u
        if robot.min_distance(q0, [ob]) >= 0.06:
            return {"q0": q0, "target": target, "obstacle": ob, "mid": mid, "w": w, "radius": r,
                    "kind": "sphere" if i % 2 == 0 else "pillar", "length": length}
    raise RuntimeError("no start clear of the obstacle")


def run_reach(robot: wbc.RobotModel, run, targets, obstacle, n_ticks: int, keep_trace: bool) -> dict:
    """Closed loop for n_ticks ticks (targets(k) the k-th tick's target); the least distance (wbc's coal model),
    whether and when the hand is within 1 mm of the final target for good."""
    dist = np.zeros(n_ticks + 1)
    err = np.zeros(n_ticks + 1)
    path = np.zeros((n_ticks + 1, 3))
    final = targets(n_ticks)
    error = ""
    q = np.array(run.q, dtype=float)

    def record(k, q):
        T = robot.fk(q)
        path[k] = T[:3, 3]
        err[k] = np.linalg.norm(T[:3, 3] - final[:3, 3])
        dist[k] = robot.min_distance(q, [obstacle])

    record(0, q)
    n = n_ticks
    t0 = time.perf_counter()
    for k in range(n_ticks):
        try:
            q = run.step(targets(k))
        except Exception as exc:     # a peer's solver giving up ends its reach, not the benchmark
            error = f"{type(exc).__name__}: {exc}".splitlines()[0][:200]
            n = k
            break
        record(k + 1, q)
    wall = time.perf_counter() - t0
    dist, err, path = dist[:n + 1], err[:n + 1], path[:n + 1]
    bad = np.flatnonzero(err >= TOL_REACH)
    reached = not error and err[-1] < TOL_REACH
    out = {"min_distance_m": float(dist.min()), "final_error_mm": float(err[-1] * 1e3), "reached": bool(reached),
           "time_to_reach_s": float((bad[-1] + 1) * DT) if reached and len(bad) else (0.0 if reached else None),
           "wall_s": wall}
    if error:
        out["error"] = error
    if keep_trace:
        out["_trace"] = {"t": (np.arange(n + 1) * DT).tolist(), "d": dist.tolist(), "xy": path[:, :2].tolist()}
    return out


def witness(case: Case, reach: dict, n_ticks: int) -> dict:
    """Whether a collision-free path is known to exist: the QP without collision rows, sent to a via point beside
    the obstacle (r + 0.25 m off the path's middle, either side; for a sphere also above) for the first 30 % of the
    run and then to the target, reaches it (< 1 mm) with every distance >= d_safe."""
    robot, ob = case.robot, reach["obstacle"]
    sides = [reach["w"], -reach["w"]] + ([np.array([0.0, 0.0, 1.0])] if reach["kind"] == "sphere" else [])
    tried = []
    for s in sides:
        via = reach["target"].copy()
        via[:3, 3] = reach["mid"] + (reach["radius"] + 0.25) * s
        run = WbcRun(case, [], reach["q0"], False)
        switch = int(0.3 * n_ticks)
        res = run_reach(robot, run, lambda k, via=via, switch=switch, T=reach["target"]: via if k < switch else T, ob,
                        n_ticks, False)
        ok = res["reached"] and res["min_distance_m"] >= D_SAFE
        tried.append({"via": via[:3, 3].tolist(), "min_distance_m": res["min_distance_m"],
                      "final_error_mm": res["final_error_mm"], "ok": ok})
        if ok:
            return {"exists": True, "tried": tried}
    return {"exists": False, "tried": tried}


def reach_benchmark(case: Case, n_reach: int, n_ticks: int, seed: int, trace_first_pillar: bool) -> dict:
    rng = np.random.default_rng([seed, 0 if case.name == "mobile WAM" else 1])
    out, traced = [], None
    for i in range(n_reach):
        reach = make_reach(case, i, rng)
        ob, q0, target = reach["obstacle"], reach["q0"], reach["target"]
        # the figure's reach: the first pillar reach the QP completes (else the last pillar reach tried)
        keep = trace_first_pillar and reach["kind"] == "pillar" and (traced is None or not traced["qp_reached"])
        row = {"reach": i, "kind": reach["kind"], "radius_m": reach["radius"], "length_m": reach["length"],
               "start": robot_point(case, q0), "target": target[:3, 3].tolist(),
               "obstacle_center": ob.T[:3, 3].tolist(), "witness": witness(case, reach, n_ticks), "controllers": {}}
        runs = {"wbc, no collision rows": WbcRun(case, [], q0, False), "wbc": WbcRun(case, [ob], q0, True),
                "wbc, rows only": WbcRun(case, [ob], q0, True, modulate=False),
                "mink": MinkRun(case, [ob], q0, True), "pink": PinkRun(case, [ob], q0, True, n_pairs=4)}
        for name, run in runs.items():
            if not hasattr(run, "q"):
                run.q = np.array(q0, dtype=float)
            row["controllers"][name] = run_reach(case.robot, run, lambda k, T=target: T, ob, n_ticks, keep)
        if keep:
            traced = {"reach": i, "qp_reached": row["controllers"]["wbc"]["reached"],
                      "obstacle_center": ob.T[:3, 3].tolist(), "radius_m": reach["radius"],
                      "start": robot_point(case, q0), "target": target[:3, 3].tolist(),
                      "traces": {k: v.pop("_trace") for k, v in row["controllers"].items()}}
        for v in row["controllers"].values():
            v.pop("_trace", None)
        c = row["controllers"]
        print(f"  {case.name} reach {i} ({reach['kind']}, path {'exists' if row['witness']['exists'] else 'unknown'}): "
              + "; ".join(f"{k} d_min {v['min_distance_m'] * 1e3:.1f} mm err {v['final_error_mm']:.2f} mm"
                          + (f" ({v['error'][:40]})" if "error" in v else "") for k, v in c.items()), flush=True)
        out.append(row)
    return {"reaches": out, "trace": traced}


def robot_point(case: Case, q: np.ndarray) -> list[float]:
    return case.robot.fk(q)[:3, 3].tolist()


# ---------------------------------------------------------------- summaries, report, figure


def _row(rows: list[dict], controller: str, k, terms: str | None = None) -> dict | None:
    """The row of ``controller`` with k pairs inside (None: the row without collision terms), its first such row
    unless ``terms`` names one."""
    for r in rows:
        if r["controller"] == controller and r["pairs_inside"] == k and (k is not None or "solver" not in r["terms"]) \
                and (terms is None or r["terms"] == terms):
            return r
    return None


def tick_summary(rows: list[dict]) -> dict:
    qp10, qp0 = _row(rows, "wbc", 10, "CollisionAvoidance"), _row(rows, "wbc", None)
    qp_solver = next(r for r in rows if r["controller"] == "wbc"
                     and r["terms"] == "no collision rows, solver every tick")
    rows_only10 = _row(rows, "wbc", 10, "CollisionAvoidance, rows only")
    mink10 = _row(rows, "mink", 10)
    return {"qp_10_pairs_median_us": qp10["median_us"], "qp_no_rows_median_us": qp0["median_us"],
            "qp_rows_only_10_pairs_median_us": rows_only10["median_us"],
            "qp_rows_only_overhead_10_pairs": rows_only10["median_us"] / qp0["median_us"],
            "qp_overhead_10_pairs": qp10["median_us"] / qp0["median_us"],
            "qp_overhead_10_pairs_vs_solver_every_tick": qp10["median_us"] / qp_solver["median_us"],
            "mink_10_pairs_median_us": mink10["median_us"],
            "qp_speedup_vs_mink_10_pairs": mink10["median_us"] / qp10["median_us"],
            "pink_10_pairs_median_us": _row(rows, "pink", 10)["median_us"]}


def clearance_summary(reaches: list[dict]) -> dict:
    out = {}
    names = list(reaches[0]["controllers"]) if reaches else []
    floor = D_SAFE - TARGETS["qp_clearance_margin_m"]
    exists = [r for r in reaches if r["witness"]["exists"]]
    for name in names:
        runs = [r["controllers"][name] for r in reaches]
        ok_path = [r["controllers"][name] for r in exists]
        kept = [x["min_distance_m"] >= floor for x in runs]
        both = [x["min_distance_m"] >= floor and x["reached"] for x in ok_path]
        times = [x["time_to_reach_s"] for x in runs if x["reached"]]
        out[name] = {"reaches": len(runs), "least_distance_mm": float(min(x["min_distance_m"] for x in runs) * 1e3),
                     "kept_clearance": int(sum(kept)), "reached": int(sum(x["reached"] for x in runs)),
                     "with_free_path": len(ok_path), "kept_and_reached_with_free_path": int(sum(both)),
                     "rate_with_free_path": (sum(both) / len(ok_path)) if ok_path else None,
                     "median_time_to_reach_s": float(np.median(times)) if times else None,
                     "solver_errors": int(sum("error" in x for x in runs))}
    return out


def verdict(cases: dict) -> tuple[str, dict]:
    parts, flags = [], {}
    for name, res in cases.items():
        t, c = res["tick_summary"], res["clearance_summary"]["wbc"]
        plain = res["clearance_summary"].get("wbc, rows only")
        kept_all = c["kept_clearance"] == c["reaches"]
        rate = c["rate_with_free_path"]
        f = {"clearance_held": kept_all, "reach_rate": rate,
             "reach_rate_met": rate is not None and rate >= TARGETS["qp_reach_rate"],
             "overhead_met": t["qp_overhead_10_pairs"] <= TARGETS["qp_overhead_10_pairs"],
             "speedup_met": t["qp_speedup_vs_mink_10_pairs"] >= TARGETS["qp_speedup_vs_mink_10_pairs"]}
        flags[name] = f
        parts.append(
            f"{name}: the QP kept d >= d_safe - 1 mm in {c['kept_clearance']}/{c['reaches']} reaches "
            f"({'met' if kept_all else 'NOT met'}); reached the target keeping it in "
            f"{c['kept_and_reached_with_free_path']}/{c['with_free_path']} reaches with a free path "
            f"({'-' if rate is None else f'{100 * rate:.0f} %'}; target >= 95 %: "
            f"{'met' if f['reach_rate_met'] else 'NOT met'}"
            + ("" if plain is None else f"; the rows alone, without the hand's modulation: "
               f"{plain['kept_and_reached_with_free_path']}/{plain['with_free_path']}")
            + f"); tick with 10 pairs {t['qp_10_pairs_median_us']:.0f} us "
            f"= {t['qp_overhead_10_pairs']:.1f}x the tick without obstacle rows ({t['qp_no_rows_median_us']:.0f} us; "
            f"target <= 3x: {'met' if f['overhead_met'] else 'NOT met'}; rows alone "
            f"{t['qp_rows_only_10_pairs_median_us']:.0f} us = {t['qp_rows_only_overhead_10_pairs']:.1f}x; "
            f"{t['qp_overhead_10_pairs_vs_solver_every_tick']:.1f}x the same controller calling its solver every "
            f"tick) and {t['qp_speedup_vs_mink_10_pairs']:.1f}x faster than mink's "
            f"({t['mink_10_pairs_median_us']:.0f} us; target >= 3x: {'met' if f['speedup_met'] else 'NOT met'})")
    return "Targets (issue 21): " + ". ".join(parts) + ".", flags


def markdown(cases: dict, meta: dict) -> str:
    lines = [f"Collision avoidance beside mink and pink, one run (seed {meta['seed']}, dt {DT * 1e3:g} ms, "
             f"d_safe {D_SAFE * 1e3:g} mm, d_influence {D_INFLUENCE * 1e3:g} mm, damper gain {XI:g} m/s for all; "
             f"peers on qpsolvers' {meta['peer_solver']}).", ""]
    for name, res in cases.items():
        lines += [f"### {name}", "", f"Tick [us], robot held at one configuration with k pairs inside d_influence "
                  f"({meta['ticks']} timed ticks x {meta['repeats']} rounds per row, order reversed every other "
                  "round):", "",
                  "| controller | terms | pairs inside d_i | obstacles | rows | median [us] | p99 [us] | "
                  "ticks solving 3 QPs | ticks without a solver call |",
                  "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
        for r in res["ticks"]["rows"]:
            k = "-" if r["pairs_inside"] is None else r["pairs_inside"]
            share = r.get("three_stage_share")
            share = "-" if share is None else f"{100 * share:.0f} %"
            short = r.get("shortcut_share")
            short = "-" if short is None else f"{100 * short:.0f} %"
            lines.append(f"| {r['controller']} | {r['terms']} | {k} | {r['obstacles']} | {r['rows_seen']} | "
                         f"{r['median_us']:.0f} | {r['p99_us']:.0f} | {share} | {short} |")
        lines += ["", f"Reaches past an obstacle ({len(res['reaches'])} seeded; a reach counts as having a free path "
                  "when the via-point witness holds d >= d_safe and reaches the target):", "",
                  "| controller | least distance [mm] | kept d >= d_safe - 1 mm | reached (< 1 mm) | "
                  "kept and reached, free-path reaches | median time to reach [s] | solver errors |",
                  "|---|---:|---:|---:|---:|---:|---:|"]
        for ctl, c in res["clearance_summary"].items():
            rate = "-" if c["rate_with_free_path"] is None else f"{100 * c['rate_with_free_path']:.0f} %"
            tt = "-" if c["median_time_to_reach_s"] is None else f"{c['median_time_to_reach_s']:.2f}"
            least = c["least_distance_mm"]
            least = f"{least:.1f}" if least is not None and math.isfinite(least) else "deep overlap (no depth)"
            lines.append(f"| {ctl} | {least} | {c['kept_clearance']}/{c['reaches']} | "
                         f"{c['reached']}/{c['reaches']} | {c['kept_and_reached_with_free_path']}/"
                         f"{c['with_free_path']} ({rate}) | {tt} | {c['solver_errors']} |")
        lines.append("")
    lines += [meta["verdict"], ""]
    return "\n".join(lines)


def figure(trace: dict, robot_name: str, path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.6))
    c = trace["obstacle_center"]
    ax.add_patch(plt.Circle(c[:2], trace["radius_m"], color="0.5", alpha=0.6, label="pillar"))
    ax.add_patch(plt.Circle(c[:2], trace["radius_m"] + D_SAFE, fill=False, ls=":", color="0.3",
                            label="pillar + d_safe"))
    styles = {"wbc": ("C0", "-"), "wbc, rows only": ("C0", ":"), "mink": ("C1", "-"), "pink": ("C2", "-"),
              "wbc, no collision rows": ("0.4", "--")}
    for name, tr in trace["traces"].items():
        col, ls = styles.get(name, ("k", "-"))
        xy = np.array(tr["xy"])
        ax.plot(xy[:, 0], xy[:, 1], color=col, ls=ls)
        bx.plot(tr["t"], np.array(tr["d"]) * 1e3, color=col, ls=ls, label=name)
    ax.plot(*trace["start"][:2], "ko", ms=5)
    ax.plot(*trace["target"][:2], "k*", ms=10)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{robot_name}, reach {trace['reach']}: hand path, top view (o start, * target)", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    bx.axhline(D_SAFE * 1e3, color="r", lw=0.8, ls=":", label="d_safe")
    bx.set_ylim(-20, 200)
    bx.set_xlabel("t [s]")
    bx.set_ylabel("least robot-pillar distance [mm]")
    bx.set_title("distance over time (wbc's coal model)")
    bx.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _clean(x):
    """JSON-safe: non-finite floats as None."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    return x


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="a short variant (for tests)")
    parser.add_argument("--seed", type=int, default=0, help="obstacle placement, reach starts, targets, obstacles")
    parser.add_argument("--out", default=str(HERE / "results"),
                        help="directory for benchmark_collision.json/.md and collision_reach.png")
    parser.add_argument("--reaches", type=int, default=None, help="reaches per robot (default 20; quick 3)")
    args = parser.parse_args(argv)
    # many short rounds, every case in each, the order reversed every other round: a shared host's load drifts over
    # seconds, and each case then sees the same drift
    ticks, warmup, repeats = (100, 20, 1) if args.quick else (200, 50, 10)
    n_reach = args.reaches or (3 if args.quick else 20)
    n_ticks = 1500 if args.quick else 2000          # reach length: 3 s (quick) or 4 s
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cases = {}
    trace = None
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("mobile WAM", "Panda (fixed)"):
            case = Case(name, pathlib.Path(tmp))
            rng = np.random.default_rng([args.seed, len(cases)])
            print(f"{name}: ticks", flush=True)
            ticks_res = tick_benchmark(case, ticks, warmup, repeats, rng)
            for r in ticks_res["rows"]:
                print(f"  {r['controller']} [{r['terms']}] pairs {r['pairs_inside']}: median {r['median_us']:.0f} us,"
                      f" p99 {r['p99_us']:.0f} us", flush=True)
            print(f"{name}: reaches", flush=True)
            reach_res = reach_benchmark(case, n_reach, n_ticks, args.seed, trace is None)
            if trace is None and reach_res["trace"] is not None:
                trace = dict(reach_res["trace"], robot=name)
            cases[name] = {"description": case.description, "nq": case.robot.nq, "nv": case.robot.nv,
                           "shapes": len(case.robot.collision.names), "ticks": ticks_res,
                           "tick_summary": tick_summary(ticks_res["rows"]), "reaches": reach_res["reaches"],
                           "clearance_summary": clearance_summary(reach_res["reaches"])}
    text, flags = verdict(cases)
    meta = {"seed": args.seed, "quick": args.quick, "dt": DT, "d_safe": D_SAFE, "d_influence": D_INFLUENCE,
            "gain": XI, "ticks": ticks, "warmup": warmup, "repeats": repeats, "reach_ticks": n_ticks,
            "peer_solver": _peer_solver(), "targets": TARGETS, "verdict": text, "flags": flags,
            "figure_reach": None if trace is None else {"robot": trace["robot"], "reach": trace["reach"],
                                                        "qp_reached": trace["qp_reached"]},
            "machine": {"python": platform.python_version(), "machine": platform.machine(), "cpus": os.cpu_count()},
            "versions": {d: _version(d) for d in ("numpy", "pin", "coal", "mujoco", "mink", "pin-pink", "qpsolvers",
                                                  "daqp")}}
    md = markdown(cases, meta)
    print()
    print(md)
    (out / "benchmark_collision.json").write_text(json.dumps(_clean({"meta": meta, "cases": cases}), indent=1) + "\n")
    (out / "benchmark_collision.md").write_text(md)
    if trace is not None:
        figure(trace, trace["robot"], out / "collision_reach.png")
    print(f"wrote {out / 'benchmark_collision.json'}, .md and collision_reach.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
