"""The plant's compiled kernels (wbc.sim.plant_kernels) against NumPy and MuJoCo references of the same math."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from wbc.sim import plant_kernels as k


def test_servo_reference_integrates_and_clips():
    rng = np.random.default_rng(0)
    q_ref, qd = rng.uniform(-1, 1, 7), rng.uniform(-50, 50, 7)
    lo, hi = np.full(7, -0.9), np.full(7, 0.9)
    expect = np.minimum(np.maximum(q_ref + qd * 0.002, lo), hi)
    cp, cv = np.zeros(7), np.zeros(7)
    k.servo_reference(q_ref, qd, 0.002, lo, hi, cp, cv)
    np.testing.assert_array_equal(q_ref, expect)
    np.testing.assert_array_equal(cp, expect)
    np.testing.assert_array_equal(cv, qd)
    assert np.any(expect == lo) or np.any(expect == hi)          # the clip was exercised


def test_clip_finite_refuses_non_finite_and_clips():
    lo, hi = -np.ones(3), np.ones(3)
    x = np.array([2.0, -3.0, 0.5])
    assert k.clip_finite(x, lo, hi) and x.tolist() == [1.0, -1.0, 0.5]
    y = np.array([0.1, np.nan, 5.0])
    assert not k.clip_finite(y, lo, hi) and y[2] == 5.0


def test_sample_arm_matches_the_numpy_model():
    rng = np.random.default_rng(1)
    noise, scale = rng.standard_normal(21), rng.uniform(0.01, 0.5, 21)
    q, qd, tc, ta, tg = (rng.standard_normal(7) for _ in range(5))
    tau_f = rng.standard_normal(7)
    alpha = 0.22
    n = noise * scale
    f_expect = tau_f + ((tc + n[14:]) - tau_f) * alpha
    outs = [np.zeros(7) for _ in range(4)]
    k.sample_arm(noise, scale, q, qd, tc, ta, tg, tau_f, alpha, *outs, True, True)
    np.testing.assert_allclose(tau_f, f_expect, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(outs[0], q + n[:7])
    np.testing.assert_array_equal(outs[1], qd + n[7:14])
    np.testing.assert_array_equal(outs[2], ta + tg)
    np.testing.assert_array_equal(outs[3], tau_f)
    before = [o.copy() for o in outs]
    k.sample_arm(noise, scale, q, qd, tc, ta, tg, tau_f, alpha, *outs, False, False)    # dropped samples
    for a, b in zip(outs, before, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("held", [True, False])
def test_wrench_kernel_matches_mujocos_cholesky_solve(held):
    rng = np.random.default_rng(2)
    nv, a0 = 18, 3
    jacp, jacr = rng.standard_normal((3, nv)), rng.standard_normal((3, nv))
    tau = rng.standard_normal(7)
    w_plug, com, ee = np.array([0.0, 0.0, -0.49]), rng.standard_normal(3), rng.standard_normal(3)
    R = np.linalg.qr(rng.standard_normal((3, 3)))[0]
    J = np.vstack([jacp[:, a0:a0 + 7], jacr[:, a0:a0 + 7]])
    L = J @ J.T
    mujoco.mju_cholFactor(L, 1e-8)
    w_ref = np.zeros(6)
    mujoco.mju_cholSolve(w_ref, L, J @ tau)
    if held:
        a = com - ee
        w_ref -= np.concatenate([w_plug, np.cross(a, w_plug)])
    expect = np.concatenate([R.T @ w_ref[:3], R.T @ w_ref[3:]])
    out, w = np.zeros(6), np.zeros(6)
    k.wrench_from_torques(jacp, jacr, a0, tau, held, w_plug, com, ee, R, np.zeros((6, 7)), np.zeros((6, 6)), w, out)
    np.testing.assert_allclose(w, w_ref, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(out, expect, rtol=1e-10, atol=1e-12)
    assert np.abs(out).max() > 0.1                               # not trivially zero


def test_wrench_kernel_clamps_a_singular_jacobian():
    jacp = np.zeros((3, 10))
    jacr = np.zeros((3, 10))
    jacp[0, 0] = 1.0                                              # rank 1
    out = np.zeros(6)
    k.wrench_from_torques(jacp, jacr, 0, np.ones(7), False, np.zeros(3), np.zeros(3), np.zeros(3), np.eye(3),
                          np.zeros((6, 7)), np.zeros((6, 6)), np.zeros(6), out)
    assert np.all(np.isfinite(out)) and out[0] == pytest.approx(1.0)
