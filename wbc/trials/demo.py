"""The reach demo (``wbc reach``): an RMRC reach of the mobile WAM to the edge of the arm's reach.

The robot starts with its base at the origin and its arm in the description's ``ready`` posture. The target is a point
:data:`REACH` [m] from the shoulder (the origin of body ``wam_link1``) in a seeded random direction forward of the
base (azimuth uniform in +-:data:`AZIMUTH` [rad] about the base's heading, elevation uniform in :data:`ELEVATION`
[rad]), with a fixed orientation that a vertical task board asks for: the tool's z axis (the plug's insertion
direction) along the base's forward axis, the tool's x axis pointing down. The arm alone can reach every such
target (a test checks it for the locked base), but only nearly stretched, which is what makes the run informative:
with the base unlocked the base drives closer and the arm ends far better conditioned.

:func:`reach_demo` runs :class:`wbc.RMRC` at ``dt`` on the controller's own model (pure kinematics, integrated with
:meth:`wbc.RobotModel.integrate`, no plant) and records, every tick, the tracking errors and two manipulabilities:
of the whole-body Jacobian (``robot.manipulability(q)``: base inputs and arm joints, a property of the configuration,
reported the same way for the locked base) and of the arm's Jacobian alone (``arm_only=True``), the one that says
whether the arm itself is near a singularity.
"""

from __future__ import annotations

import math

import numpy as np

from wbc.control.rmrc import RMRC
from wbc.errors import ConfigError
from wbc.geometry.rotations import matrix_from_rpy, rotation_angle
from wbc.geometry.validation import positive
from wbc.model.robot_model import RobotModel

#: Base kinds the demo runs: the two base models, and "locked" (the differential model with the base locked).
BASES = ("differential", "holonomic", "locked")
#: Distance [m] of the target from the shoulder; the arm's straight-line reach (shoulder to plug tip) is about 1.1 m.
REACH = 1.0
#: Half-width [rad] of the target's azimuth about the base's heading.
AZIMUTH = 0.5
#: Range [rad] of the target's elevation above the shoulder's horizontal plane.
ELEVATION = (-0.3, 0.2)
#: Target orientation relative to the base frame, as roll, pitch, yaw [rad]: tool z forward, tool x down.
TARGET_RPY = (0.0, math.pi / 2, 0.0)
#: Tolerances [mm], [deg] for "converged".
POSITION_TOL_MM = 1.0
ORIENTATION_TOL_DEG = 0.5


def _check_positive(name: str, value: float) -> float:
    return positive(name, value)


def deployed_configuration(robot: RobotModel) -> np.ndarray:
    """q with the base at the origin (heading +x) and the arm in the description's ``ready`` posture."""
    q = robot.neutral()
    q[robot.arm_idx] = robot.posture("ready")
    return q


def edge_of_reach_target(robot: RobotModel, q: np.ndarray, rng: np.random.Generator,
                         reach: float = REACH) -> np.ndarray:
    """T_world_target: ``reach`` [m] from the shoulder at q, in a random direction forward of the base (see module)."""
    T_world_shoulder = robot.fk(q, frame="wam_link1")   # its axes are the base's (yaw only)
    az = rng.uniform(-AZIMUTH, AZIMUTH)
    el = rng.uniform(*ELEVATION)
    d_base = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    R_world_base = T_world_shoulder[:3, :3]
    T = np.eye(4)
    T[:3, :3] = R_world_base @ matrix_from_rpy(*TARGET_RPY)
    T[:3, 3] = T_world_shoulder[:3, 3] + reach * (R_world_base @ d_base)
    return T


def _time_to_converge(samples: list[dict]) -> float | None:
    """First time after which every sample stays within both tolerances; None if the last one is outside."""
    t = None
    for s in reversed(samples):
        if s["position_error_mm"] < POSITION_TOL_MM and s["orientation_error_deg"] < ORIENTATION_TOL_DEG:
            t = s["t"]
        else:
            break
    return t


def reach_demo(seed: int = 0, base: str = "differential", duration: float = 6.0, dt: float = 0.002) -> dict:
    """Run the reach (module docstring) for ``duration`` [s] at control period ``dt`` [s] and return its figures.

    ``base``: "differential" or "holonomic" (whole-body RMRC), or "locked" (the differential model with
    ``RMRC(..., lock_base=True)``: arm-only). The returned dict holds plain JSON-able values: the seed, the base,
    the target, final errors [mm], [deg], min and final manipulabilities (whole-body and arm-only), the base's travel
    [m] (path length of its origin) and displacement [m], ``time_to_converge_s`` (first time after which the errors
    stay within 1 mm and 0.5 deg, or None) and ``samples``, one dict per tick (t = 0 is the start; ``base_pose`` is
    x [m], y [m], yaw [rad]).
    """
    if base not in BASES:
        raise ConfigError(f"unknown base {base!r}; valid choices: {', '.join(BASES)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer; got {seed!r}")
    duration = _check_positive("duration", duration)
    dt = _check_positive("dt", dt)
    locked = base == "locked"
    from wbc.sim import mobile_wam

    robot = mobile_wam("differential" if locked else base)
    ctrl = RMRC(robot, dt, lock_base=locked)
    rng = np.random.default_rng(int(seed))
    q = deployed_configuration(robot)
    target = edge_of_reach_target(robot, q, rng)
    p_d, R_d = target[:3, 3], target[:3, :3]
    bx, by, byaw = robot.base_idx

    samples: list[dict] = []
    travel = 0.0
    n_ticks = int(round(duration / dt))

    def record(k: int) -> None:
        T = robot.fk(q)
        samples.append({
            "t": round(k * dt, 9),
            "position_error_mm": 1e3 * float(np.linalg.norm(p_d - T[:3, 3])),
            "orientation_error_deg": math.degrees(rotation_angle(T[:3, :3], R_d)),
            "manipulability": robot.manipulability(q),
            "arm_manipulability": robot.manipulability(q, arm_only=True),
            "base_travel_m": travel,
            "base_pose": [float(q[bx]), float(q[by]), float(q[byaw])],
        })

    record(0)
    for k in range(1, n_ticks + 1):
        v = ctrl.velocity(q, target)
        q_next = robot.integrate(q, v, dt)
        travel += math.hypot(q_next[bx] - q[bx], q_next[by] - q[by])
        q = q_next
        record(k)

    last = samples[-1]
    return {
        "seed": int(seed),
        "base": base,
        "duration_s": n_ticks * dt,
        "dt_s": dt,
        "reach_m": REACH,
        "target_position_m": [float(x) for x in p_d],
        "final_position_error_mm": last["position_error_mm"],
        "final_orientation_error_deg": last["orientation_error_deg"],
        "initial_arm_manipulability": samples[0]["arm_manipulability"],
        "min_manipulability": min(s["manipulability"] for s in samples),
        "min_arm_manipulability": min(s["arm_manipulability"] for s in samples),
        "final_manipulability": last["manipulability"],
        "final_arm_manipulability": last["arm_manipulability"],
        "base_travel_m": travel,
        "base_displacement_m": float(math.hypot(q[bx], q[by])),
        "time_to_converge_s": _time_to_converge(samples),
        "final_q": [float(x) for x in q],
        "samples": samples,
    }
