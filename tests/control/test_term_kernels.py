"""Each term's compiled arithmetic (the one home both the modular build and the compiled default build call)
against a NumPy statement of the same formula."""

import math

import numpy as np
import pytest
import wbc.sim
from wbc.tasks.base_task import hold_keeps_manipulability, hold_weight, metric_weight
from wbc.tasks.damping_task import add_damping
from wbc.tasks.frame_task import pose_rate
from wbc.tasks.posture_task import accumulate_selection

import wbc


def _rate_reference(e, k_lin, k_ang, max_lin, ff, first):
    gains = np.array([k_lin] * 3 + [k_ang] * 3)[first:first + len(e)]
    r = gains * e
    if first == 0 and len(e) >= 3 and np.linalg.norm(r[:3]) > max_lin:
        r[:3] *= max_lin / np.linalg.norm(r[:3])
    return r + ff


@pytest.mark.parametrize("first,m", [(0, 6), (0, 3), (3, 3)])
def test_pose_rate_is_the_capped_gain_plus_the_twist(first, m):
    rng = np.random.default_rng(first + m)
    for scale in (1e-3, 1.0):       # under and over the cap
        e, ff = scale * rng.normal(size=m), rng.normal(size=m) * 0.01
        r = np.zeros(m)
        pose_rate(e, 4.0, 2.0, 0.5, ff, first, r)
        assert np.allclose(r, _rate_reference(e, 4.0, 2.0, 0.5, ff, first), atol=1e-15)
    assert np.linalg.norm(r[:3] - ff[:3]) == pytest.approx(0.5) if first == 0 else True


def test_base_weights_are_the_documented_blends():
    d2 = 0.1 ** 2
    assert metric_weight(d2, 0.5, 0.1, 0.15) == pytest.approx(0.1 + 0.4 * math.exp(-(0.1 / 0.15) ** 2), rel=1e-15)
    assert hold_weight(d2, np.zeros(6), 0.0, 1e-2, 0.2) == pytest.approx(1e-2 * math.exp(-0.25), rel=1e-15)
    assert hold_weight(d2, np.array([0, 0, 1e-9, 0, 0, 0.0]), 0.0, 1e-2, 0.2) == 0.0    # a moving target


def test_diagonal_terms_write_a_matrix_and_its_diagonal_alike():
    rng = np.random.default_rng(2)
    n, cost, e = 9, rng.uniform(0, 1, 7), rng.normal(size=7)
    H, h, c1, c2 = np.zeros((n, n)), np.zeros(n), np.zeros(n), np.zeros(n)
    accumulate_selection(2, cost, 1.5, e, H, c1)
    accumulate_selection(2, cost, 1.5, e, h, c2)
    assert np.array_equal(np.diag(H), h) and np.array_equal(c1, c2) and np.count_nonzero(H - np.diag(h)) == 0
    assert np.array_equal(c1[2:], -cost * 1.5 * e)
    d = rng.uniform(0, 1, n)
    add_damping(d, H)
    add_damping(d, h)
    assert np.array_equal(np.diag(H), h)


def test_the_hold_rule_is_the_sign_of_the_held_commands_climb():
    """hold_keeps_manipulability against the rule written with dense NumPy solves: g . B (v_r + u) >= 0, for random
    metrics, secondary terms and rates on the mobile WAM."""
    robot = wbc.sim.mobile_wam("differential")
    rng = np.random.default_rng(7)
    n = robot.nv
    seen = set()
    for _ in range(60):
        q = robot.random_configuration(rng, 0.1)
        kin = robot.kinematics(q)
        J = np.ascontiguousarray(kin.J)
        _, g = robot.manipulability_and_gradient(kin, True)
        w = rng.uniform(1e-6, 1e-2, n)
        d = w + rng.uniform(0, 1e-2, n) * (rng.random(n) < 0.5)
        c2, r = rng.normal(size=n) * 1e-4, rng.normal(size=6) * 1e-3
        W, D = np.diag(w), np.diag(d)
        X = np.linalg.solve(W, J.T)
        v_r = X @ np.linalg.solve(J @ X, r)
        Dc, DJ = np.linalg.solve(D, c2), np.linalg.solve(D, J.T)
        u = -(Dc - DJ @ np.linalg.solve(J @ DJ, J @ Dc))
        rate = float(g @ (kin.B @ (v_r + u)))
        if abs(rate) < 1e-9 * np.abs(g).max():
            continue
        keeps = hold_keeps_manipulability(kin.B, g, J, X, np.linalg.cholesky(J @ X), r, c2, DJ, Dc,
                                          np.zeros((6, 6)), np.zeros((6, 6)), np.zeros(n), np.zeros(6), np.zeros(n))
        assert keeps == (rate >= 0.0)
        seen.add(keeps)
    assert seen == {True, False}


def test_the_fast_path_packs_the_boxes_the_terms_return():
    from wbc.constraints import LockedJoints

    from wbc.control.fast_layout import Lim, Param
    from wbc.control.qp_controller import default_constraints

    robot = wbc.sim.mobile_wam("differential")
    locked = LockedJoints(["base", "wam_j3"])
    ctrl = wbc.QPController(robot, constraints=default_constraints(robot) + [locked])
    q = robot.neutral()
    q[robot.arm_idx] = [0.0, 0.6, 0.0, 1.8, 0.0, 0.6, 0.0]
    ctrl.frame_task.set_target(robot.fk(q))
    ctrl.build(q)
    fast = ctrl.fast_path
    vbox = ctrl.constraints[1].box(robot)
    n = int(fast.p[Param.N_VEL])
    assert n == len(vbox.lb_idx) and np.array_equal(fast.lim[Lim.VEL_HI, :n], vbox.ub_val)
    assert int(fast.p[Param.N_LOCKED]) == len(locked.box(robot).lb_idx) == 3
    assert np.all(fast.cbox[1][locked.indices(robot)] == 0.0) and np.all(fast.cbox[2][locked.indices(robot)] == 0.0)
