"""Scripted arm-only pushes and pulls that exercise the plant's contact physics (tests, benchmarks, campaigns).

Not the insertion strategy (that is the executive's, with constrained moves): a straight push along the ee's +z at a
constant speed until the estimated force reaches a bound, a short dwell, then a straight pull back. Any controller with
``velocity(q, T_world_ee) -> v`` over a :class:`wbc.RobotModel` drives it (``wbc.RMRC(robot, lock_base=True)`` or the
QP controller with the base locked); the base stays parked at ``base_pose`` and only the arm's inputs are sent.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from wbc.sim.ground_truth import GroundTruth
from wbc.sim.plant import Plant

from wbc.model.robot_model import RobotModel


@dataclass
class PushTrace:
    """What one :func:`push_and_pull` recorded, one row per control period (SI units)."""

    t: list[float] = field(default_factory=list)
    phase: list[str] = field(default_factory=list)
    f_est: list[np.ndarray] = field(default_factory=list)      # ee_wrench(), ee axes
    f_true: list[np.ndarray] = field(default_factory=list)     # GroundTruth.wrench(), ee axes
    depth: list[float] = field(default_factory=list)           # plug tip depth beyond the board surface
    held: list[bool] = field(default_factory=list)
    inserted: list[bool] = field(default_factory=list)
    step_time: list[float] = field(default_factory=list)       # wall time of plant.step() [s] (if timed)
    tick_time: list[float] = field(default_factory=list)       # wall time of the whole control tick [s] (if timed)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


def push_and_pull(plant: Plant, robot: RobotModel, controller, *, base_pose=(0.0, 0.0, 0.0), push_speed: float = 0.02,
                  max_push: float = 0.06, stop_force: float = 40.0, dwell: float = 0.1, pull_speed: float = 0.02,
                  pull_distance: float = 0.03, timeout: float = 10.0, record: bool = True,
                  timed: bool = False) -> PushTrace:
    """Push the ee along its +z from where it is at ``push_speed`` [m/s] until the estimated F_z <= -``stop_force``
    [N] or the target is ``max_push`` [m] ahead; then hold where the ee is for ``dwell`` [s]; pull back along -z at
    ``pull_speed`` for ``pull_distance`` [m] (or until ``timeout`` [s] of simulated time). Sends a heartbeat every
    tick."""
    import time as _time

    trace = PushTrace()
    truth = GroundTruth(plant)
    q = robot.neutral()
    if robot.base is not None:
        q[robot.base_idx] = base_pose
    n0 = robot.n_base
    q[robot.arm_idx] = plant.arm_positions()
    T0 = robot.fk(q)
    z = T0[:3, 2].copy()
    target = T0.copy()
    phase, t_phase, s_phase = "push", plant.time(), 0.0
    t_end = plant.time() + timeout
    clock = _time.perf_counter
    while plant.time() < t_end:
        t_tick = clock() if timed else 0.0
        t = plant.time()
        q[robot.arm_idx] = plant.arm_positions()
        F = plant.ee_wrench()
        if phase == "push":
            s = push_speed * (t - t_phase)
            if F[2] <= -stop_force or s >= max_push:
                # a hard stop halts the motion where the arm is (not where the target had got to: the servo lags
                # behind it against the contact, and holding the target would keep pressing harder)
                phase, t_phase = "dwell", t
                s_phase = float((robot.fk(q)[:3, 3] - T0[:3, 3]) @ z)
                s = s_phase
            target[:3, 3] = T0[:3, 3] + z * min(s, max_push)
        elif phase == "dwell":
            if t - t_phase >= dwell:
                phase, t_phase = "pull", t
        else:
            s = s_phase - pull_speed * (t - t_phase)
            if s_phase - s >= pull_distance:
                break
            target[:3, 3] = T0[:3, 3] + z * s
        v = controller.velocity(q, target)
        plant.command_arm_velocity(v[n0:])
        plant.heartbeat()
        t_step = clock() if timed else 0.0
        plant.step()
        if timed:
            now = clock()
            trace.step_time.append(now - t_step)
            trace.tick_time.append(now - t_tick)
        if record:
            st = truth.plug_state()
            trace.t.append(t)
            trace.phase.append(phase)
            trace.f_est.append(F)
            trace.f_true.append(truth.wrench())
            trace.depth.append(st.depth)
            trace.held.append(st.held)
            trace.inserted.append(st.inserted)
    return trace
