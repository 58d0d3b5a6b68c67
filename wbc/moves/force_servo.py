"""The force servo's step response (SPEC 6): run a commanded contact force from free space, and measure it.

:func:`force_step` drives the end-effector of a robot standing in front of a surface with one regulator move: a
:class:`wbc.moves.Velocity` with zero twist (hold every other axis) and an "=" force regulator on ee z at the
commanded force, for a fixed duration. The regulator's rate law (v_z = k (f_m - f_d), :mod:`wbc.moves.regulator`)
first drives the tool through the gap at k |f_d| and then settles the contact force. :func:`step_metrics` turns the
measured force trace into rise and settling times, overshoot and oscillation figures. examples/force_gain_study.py
runs the SPEC's three gains with them.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from wbc.errors import ConfigError
from wbc.model.robot_model import RobotModel
from wbc.moves import MoveResult, Velocity, run_move
from wbc.moves.regulator import Regulator
from wbc.robot_interface import RobotInterface

#: SPEC 6's gains, kept in the source's ratios; multiplied by one scale [m/(N s)] (examples/force_gain_study.py)
SOURCE_GAINS = (0.03, 0.1, 0.3)
#: [N] the band about the commanded force within which a step counts as settled (and the regulator's tolerance)
STEP_BAND = 2.0
#: [N] the safety limit of a gain study's move: high, so that an unstable gain's oscillation is seen, not stopped
STUDY_SAFETY_FORCE = 1000.0


@dataclass
class StepMetrics:
    """Figures of one force step (times [s] from the start of the command unless named otherwise, forces [N]).

    ``contact_time``: first sample with |f| >= ``contact_force`` (NaN if never: then nothing else is meaningful);
    ``rise_time``: first sample at 90 % of the target; ``settling_time``: the start of the final stretch within
    +-``band`` of the target that lasts to the end, if it lasts at least ``hold`` (NaN if the trace never settles:
    an oscillation that happens to end inside the band has not settled), ``settling_after_contact`` the
    same counted from contact; ``peak``: the extreme force after contact in the target's direction, ``overshoot``
    how far it went beyond the target (>= 0); ``crossings``: crossings of the target after contact, counted with a
    hysteresis of +-``hysteresis`` (noise alone does not count); ``peak_to_peak`` and ``std`` of the force over the
    last ``tail`` seconds; ``final_mean`` its mean; ``max_abs``: the largest |f| seen.
    """

    target: float
    contact_time: float
    rise_time: float
    settling_time: float
    settling_after_contact: float
    peak: float
    overshoot: float
    crossings: int
    peak_to_peak: float
    std: float
    final_mean: float
    max_abs: float

    @property
    def contacted(self) -> bool:
        return math.isfinite(self.contact_time)

    @property
    def settled(self) -> bool:
        return math.isfinite(self.settling_time)

    def to_dict(self) -> dict:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(self).items()}


def step_metrics(t: np.ndarray, f: np.ndarray, target: float, *, band: float = STEP_BAND, contact_force: float = 2.0,
                 hysteresis: float = 1.0, tail: float = 0.3, hold: float = 0.1) -> StepMetrics:
    """:class:`StepMetrics` of the force trace ``f`` [N] at times ``t`` [s] (t[0] = start of the command) for the
    commanded ``target`` [N] (non-zero)."""
    t = np.asarray(t, dtype=float)
    f = np.asarray(f, dtype=float)
    if t.shape != f.shape or t.ndim != 1 or len(t) < 2:
        raise ConfigError("t and f must be 1-D arrays of the same length (at least 2 samples)")
    if target == 0.0:
        raise ConfigError("the target force must be non-zero")
    t = t - t[0]
    sgn = 1.0 if target > 0 else -1.0
    nan = math.nan
    touch = np.nonzero(np.abs(f) >= contact_force)[0]
    if len(touch) == 0:
        return StepMetrics(target, nan, nan, nan, nan, nan, nan, 0, nan, nan, float(f[-1]), float(np.max(np.abs(f))))
    c = int(touch[0])
    t_c = float(t[c])
    rise = np.nonzero(sgn * f >= 0.9 * abs(target))[0]
    t_rise = float(t[rise[0]]) if len(rise) else nan
    outside = np.nonzero(np.abs(f - target) > band)[0]
    if len(outside) == 0:
        t_settle = 0.0
    elif outside[-1] + 1 < len(t) and t[-1] - t[outside[-1] + 1] >= hold:
        t_settle = float(t[outside[-1] + 1])
    else:
        t_settle = nan
    after = f[c:]
    peak = float(after.max() if sgn > 0 else after.min())
    overshoot = max(0.0, sgn * (peak - target))
    state, n = 0, 0
    for x in after:
        s = 1 if x > target + hysteresis else (-1 if x < target - hysteresis else 0)
        if s and s != state:
            if state:
                n += 1
            state = s
    last = f[t >= t[-1] - tail]
    return StepMetrics(target, t_c, t_rise, t_settle, t_settle - t_c if math.isfinite(t_settle) else nan, peak,
                       overshoot, n, float(np.ptp(last)), float(np.std(last)), float(np.mean(last)),
                       float(np.max(np.abs(f))))


def force_step(robot: RobotInterface, controller, model: RobotModel, gain: float, target: float = -15.0,
               duration: float = 1.5, *, axis: str = "z", safety_force: float = STUDY_SAFETY_FORCE,
               on_tick=None) -> tuple[MoveResult, StepMetrics]:
    """Command ``target`` [N] along the ee's ``axis`` with the rate regulator of gain ``gain`` [m/(N s)] for
    ``duration`` [s], from wherever the ee is (arm only). Returns the move's result (status "completed" after the
    duration, unless a limit stopped it) and the :class:`StepMetrics` of the estimated force along the axis.

    ``safety_force`` [N] is set high by default (:data:`STUDY_SAFETY_FORCE`): a gain study must see the unstable
    gain's oscillation, which the default limit of every move (:data:`wbc.moves.SAFETY_FORCE`) would stop (on the
    robot, keep the limit). ``on_tick`` as for :func:`wbc.moves.run_move`.
    """
    reg = Regulator("force", axis, "=", target, gain=gain, tolerance=STEP_BAND, name="force_step")
    res = run_move(robot, controller, model, Velocity(np.zeros(6), duration=duration), [reg],
                   timeout=duration + 1.0, safety_force=safety_force, on_tick=on_tick)
    tr = res.trace.arrays()
    k = "xyz".index(axis)
    return res, step_metrics(tr["t"], tr["wrench"][:, k], target)
