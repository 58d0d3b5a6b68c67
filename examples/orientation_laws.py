"""Quaternion orientation error vs Euler-angle differences, side by side (SPEC section 4).

A free rigid body is turned toward a target orientation R_d by a proportional law on its angular velocity
(world frame), integrated exactly over each step: R <- exp([omega dt]x) R, with

* the quaternion law   omega = k * wbc.geometry.rotations.orientation_error(R, R_d)      (2 d_eta d_q, with d_eta >= 0)
* the Euler law        omega = k * wbc.geometry.rotations.euler_difference_error(R, R_d) (rpy(R_d) - rpy(R), wrapped)

Scenarios: a target at 90 deg pitch reached from a generic start about 87 deg away, the same target from 179 deg
away, and, as a control, a target at 30 deg pitch, far from gimbal lock.

What happens (run it): the quaternion law converges in every scenario, the Euler law converges at 30 deg pitch
but not at 90 deg. Two reasons:

1. A difference of roll-pitch-yaw angles is not an angular velocity. Rates of (roll, pitch, yaw) map to omega
   through a matrix E(rpy) that loses rank at pitch = +-90 deg: there roll and yaw turn about the same axis, so the
   law has no axis left to correct one direction of the error. Away from the singularity the law still works
   (slowly, along a curved path) because E is invertible and close enough to a rotation.
2. At pitch = +-90 deg roll and yaw are not defined one by one (only their sum or difference is), so
   ``rpy_from_matrix`` computes them from atan2 of two nearly zero numbers. As the body approaches the target, tiny
   changes of orientation flip roll and yaw by up to 180 deg, the "error" jumps, and the law throws the body far
   away again. It never settles: the error keeps falling to a few tenths of a degree, chattering, and swinging
   back out to nearly 180 deg, over and over (see the plot).

A start with zero roll and yaw (a pure pitch rotation from identity) hides the failure for a while, since roll and
yaw stay exactly zero until rounding noise reaches them; the generic start below shows it at once.

Usage: ``python examples/orientation_laws.py [--quick] [--out PATH]`` (writes a PNG, default
examples/results/orientation_laws.png).
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib

import numpy as np

from wbc.geometry.rotations import (
    euler_difference_error,
    exp_so3,
    matrix_from_rpy,
    orientation_error,
    rotation_angle,
)

GAIN = 2.0          # k [1/s]
DT = 0.01           # integration step [s]
DURATION = 30.0     # simulated time [s] (--quick: 15 s)
SETTLE_WINDOW = 5.0  # "converged" = the error stays under TOLERANCE_DEG over the last SETTLE_WINDOW [s]
TOLERANCE_DEG = 0.5

LAWS = {
    "quaternion": orientation_error,
    "euler difference": euler_difference_error,
}


def scenarios() -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(name, R_start, R_target) of the three scenarios."""
    R_pitch90 = matrix_from_rpy(0.0, math.pi / 2, 0.0)
    axis = np.array([1.0, 2.0, 3.0]) / math.sqrt(14.0)
    return [
        ("90 deg pitch target, 87 deg away", matrix_from_rpy(0.3, 0.2, -0.4), R_pitch90),
        ("90 deg pitch target, 179 deg away", exp_so3(math.radians(179.0) * axis) @ R_pitch90, R_pitch90),
        ("30 deg pitch target (control)", matrix_from_rpy(0.3, -0.4, 0.5), matrix_from_rpy(-0.2, math.pi / 6, 0.4)),
    ]


def simulate(law, R_start: np.ndarray, R_target: np.ndarray, duration: float, k: float = GAIN,
             dt: float = DT) -> tuple[np.ndarray, np.ndarray]:
    """Times [s] and angle errors [deg] of R under omega = k * law(R, R_target), R <- exp_so3(omega dt) R."""
    n = int(round(duration / dt))
    t = np.arange(n + 1) * dt
    err = np.empty(n + 1)
    R = R_start.copy()
    err[0] = math.degrees(rotation_angle(R, R_target))
    for i in range(1, n + 1):
        R = exp_so3(k * law(R, R_target) * dt) @ R
        err[i] = math.degrees(rotation_angle(R, R_target))
    return t, err


def converged(t: np.ndarray, err: np.ndarray) -> bool:
    """True when the error stays under TOLERANCE_DEG over the last SETTLE_WINDOW seconds."""
    return bool(np.all(err[t >= t[-1] - SETTLE_WINDOW] < TOLERANCE_DEG))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs (for the tests)")
    parser.add_argument("--out", type=pathlib.Path,
                        default=pathlib.Path(__file__).resolve().parent / "results" / "orientation_laws.png",
                        help="where to write the PNG")
    args = parser.parse_args(argv)
    duration = 15.0 if args.quick else DURATION

    os.environ.setdefault("MPLBACKEND", "Agg")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = []
    print(f"k = {GAIN} 1/s, dt = {DT} s, {duration:g} s; converged = under {TOLERANCE_DEG} deg for the last "
          f"{SETTLE_WINDOW:g} s")
    print(f"{'scenario':36} {'law':17} {'start [deg]':>11} {'final [deg]':>11} {'max last 5 s':>12}  verdict")
    for name, R0, Rd in scenarios():
        for law_name, law in LAWS.items():
            t, err = simulate(law, R0, Rd, duration)
            ok = converged(t, err)
            tail = err[t >= t[-1] - SETTLE_WINDOW]
            print(f"{name:36} {law_name:17} {err[0]:11.2f} {err[-1]:11.4f} {tail.max():12.4f}  "
                  f"{'converged' if ok else 'did NOT converge'}")
            runs.append((name, law_name, t, err))

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), sharey=True)
    for ax, (name, _, _) in zip(axes, scenarios(), strict=True):
        for run_name, law_name, t, err in runs:
            if run_name == name:
                ax.semilogy(t, np.maximum(err, 1e-6), label=law_name)
        ax.axhline(TOLERANCE_DEG, color="gray", lw=0.8, ls="--", label=f"{TOLERANCE_DEG} deg")
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("t [s]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("angle to target [deg]")
    axes[0].legend(loc="lower left")
    fig.suptitle("omega = k e: quaternion error vs Euler-angle difference")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    plt.close(fig)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
