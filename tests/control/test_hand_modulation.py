"""The hand's rate bent around nearby obstacles (CollisionAvoidance(modulate=True), wbc.control.hand_modulation):
the law on its own, and reaches whose targets sit straight behind a pillar, which the damper rows alone stop short
of (a local minimum) and the modulated controller completes."""

import numpy as np
import pytest
from wbc.constraints import CollisionAvoidance
from wbc.sim.paths import MOBILE_WAM_XML
from wbc.sim.robots import MOBILE_WAM_BASE_JOINTS

import wbc
from wbc.control.hand_modulation import modulate
from wbc.control.qp_controller import default_constraints

D_SAFE, D_I = 0.02, 0.15
SPHERE = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]])       # a sphere (or box) centred at the origin


def bent(x, v, d, shoulder=(0.0, -1.0, 0.0), refs=SPHERE):
    out = np.array(v, dtype=float)
    modulate(np.array(x, dtype=float), out, refs, np.array([d]), D_SAFE, D_I, np.array(shoulder, dtype=float))
    return out


def test_the_law_leaves_far_and_receding_motion_alone():
    x, v = [0.3, 0.0, 0.0], [-0.2, 0.1, 0.05]
    assert np.array_equal(bent(x, v, D_I), v) and np.array_equal(bent(x, v, 1.0), v)
    away = [0.2, 0.1, 0.05]
    assert np.array_equal(bent(x, away, D_SAFE), away)


def test_at_d_safe_the_approach_becomes_tangential_motion_toward_the_arms_side():
    x, v = [0.3, 0.0, 0.0], [-0.2, 0.1, 0.0]          # r = +x; approaching at 0.2 m/s, 0.1 m/s across
    w = bent(x, v, D_SAFE)
    assert w[0] == pytest.approx(0.0, abs=1e-15)        # no approach left
    # the tangential part doubled, plus the removed approach along the shoulder's side (-y here, |b - c| = 1 m)
    assert w[1] == pytest.approx(2 * 0.1 - 0.2) and w[2] == pytest.approx(0.0)
    half = bent(x, v, 0.5 * (D_SAFE + D_I))             # halfway up the ramp: s = 0.5
    assert half == pytest.approx([-0.1, 1.5 * 0.1 - 0.5 * 0.2, 0.0])


def test_a_target_straight_behind_gets_a_definite_side_and_the_field_is_continuous():
    x, v = [0.3, 0.0, 0.0], [-0.2, 0.0, 0.0]            # head on: no tangential part to amplify
    w = bent(x, v, D_SAFE, shoulder=(0.0, 0.6, 0.8))
    assert np.linalg.norm(w[1:]) == pytest.approx(0.2) and w[1] > 0 and w[2] > 0
    # with the shoulder along r (no side to prefer) the redirect fades out continuously
    a = bent(x, v, 0.05, shoulder=(2.0, 0.0, 0.0))
    b = bent(x, v, 0.05, shoulder=(2.0, 1e-6, 0.0))
    assert np.allclose(a, b, atol=1e-6)


def test_a_capsules_reference_is_the_closest_point_of_its_axis():
    refs = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.2]])    # a vertical axis segment of half length 0.2 m
    w = bent([0.3, 0.0, 0.15], [-0.2, 0.0, 0.0], D_SAFE, shoulder=(0.0, -1.0, 0.15), refs=refs)
    assert w == pytest.approx([0.0, -0.2, 0.0])         # r is +x at the hand's height, not toward the centre


# reaches of the mobile WAM's hand past a pillar (a vertical capsule 0.4 m long) to a target straight behind it,
# from examples/benchmark_collision.py's seed-0 draw (reaches 1 and 17): (arm start, target position, pillar centre,
# pillar radius) [rad, m]
REACHES = [
    ([0.107221, 0.460076, 0.068897, 1.702697, 0.108954, 0.612438, -0.060086], [0.793081, 0.418199, 0.954872],
     [0.811742, 0.265679, 0.983835], 0.036472),
    ([0.023306, 0.630672, 0.138727, 1.67168, -8e-06, 0.673229, -0.096832], [0.798888, 0.446567, 0.847922],
     [0.802999, 0.262363, 0.880007], 0.033951),
]


@pytest.fixture(scope="module")
def mobile_wam():
    return wbc.RobotModel.from_mjcf(MOBILE_WAM_XML, "ee", base_joints=MOBILE_WAM_BASE_JOINTS, base="differential",
                                    collision_groups=(1,))


def reach(robot, arm, p_target, centre, radius, modulate, ticks=2000, fast_path=True, placed=False):
    q = robot.neutral()
    q[robot.arm_idx] = arm
    target = robot.fk(q)
    target[:3, 3] = p_target
    T = np.eye(4)
    T[:3, 3] = centre
    pillar = wbc.Obstacle.capsule(radius, 0.4, T, name="pillar")
    far = wbc.Obstacle.capsule(radius, 0.4, np.diag([1.0, 1.0, 1.0, 1.0]) + np.eye(4, k=3) * 9.0, name="pillar")
    term = CollisionAvoidance(robot, [far if placed else pillar], d_safe=D_SAFE, d_influence=D_I,
                              self_collision=False, modulate=modulate)
    ctrl = wbc.QPController(robot, constraints=default_constraints(robot) + [term], fast_path=fast_path)
    if placed:      # the pillar's place known only now: the term takes distances of its own, the modulation follows
        ctrl.velocity(q, target)
        term.place_obstacles([T])
    least = np.inf
    for _ in range(ticks):
        q = robot.integrate(q, ctrl.velocity(q, target), 0.002)
        least = min(least, robot.min_distance(q, [pillar]))
    return float(np.linalg.norm(robot.fk(q)[:3, 3] - target[:3, 3])), least, ctrl


@pytest.mark.parametrize("k", range(len(REACHES)))
def test_the_rows_alone_stop_at_the_pillar_and_the_modulated_hand_goes_round(mobile_wam, k):
    err, least, _ = reach(mobile_wam, *REACHES[k], modulate=False)
    assert err > 0.1 and least >= D_SAFE - 1e-3        # held off the pillar, stuck in front of it
    err, least, ctrl = reach(mobile_wam, *REACHES[k], modulate=True)
    assert err < 1e-3 and least >= D_SAFE - 1e-3
    assert ctrl.status == "solved"


def test_the_modular_build_modulates_too(mobile_wam):
    err, least, ctrl = reach(mobile_wam, *REACHES[0], modulate=True, fast_path=False)
    assert ctrl.fast_path is None
    assert err < 1e-3 and least >= D_SAFE - 1e-3


def test_the_modulation_follows_obstacles_placed_at_run_time(mobile_wam):
    err, least, _ = reach(mobile_wam, *REACHES[0], modulate=True, placed=True)
    assert err < 1e-3 and least >= D_SAFE - 1e-3


def test_modulation_is_off_by_default_and_shown_in_the_terms_repr(mobile_wam):
    term = CollisionAvoidance(mobile_wam, [wbc.Obstacle.sphere(0.05, [9.0, 9.0, 9.0])], self_collision=False)
    assert not term.modulate and "modulate=False" in repr(term)
    ctrl = wbc.QPController(mobile_wam, constraints=default_constraints(mobile_wam) + [term])
    assert ctrl._modulations == []
