"""The solve's checks (wbc.control.solve_checks): violation, activity and the clip, in one pass and box-only."""

import numpy as np

from wbc.control.solve_checks import any_active, finalize, finalize_box, violation


def test_finalize_reports_violation_activity_and_clips():
    rng = np.random.default_rng(3)
    for _ in range(200):
        n, m = 5, int(rng.integers(0, 3))
        G, h = rng.normal(size=(m, n)), rng.normal(size=m)
        A, b = np.zeros((0, n)), np.zeros(0)
        lb, ub = -rng.uniform(0.1, 1, n), rng.uniform(0.1, 1, n)
        v = rng.uniform(-1.2, 1.2, n)
        if rng.random() < 0.3:
            v[0] = ub[0]
        ref_worst = violation(G, h, A, b, lb, ub, v)
        ref_active = any_active(G, h, lb, ub, v, 1e-9)
        last = np.full(n, 7.0)
        w = v.copy()
        worst, active = finalize(G, h, A, b, lb, ub, w, last, 1e-9)
        assert worst == ref_worst and active == ref_active
        if m == 0:          # the box-only form the fast path uses agrees
            w2, last2 = v.copy(), np.full(n, 7.0)
            assert finalize_box(lb, ub, w2, last2, 1e-9) == (worst, active)
            assert np.array_equal(w2, w) and np.array_equal(last2, last)
        if worst <= 1e-5:
            assert np.array_equal(w, np.clip(v, lb, ub)) and np.array_equal(last, w)
        else:
            assert np.array_equal(w, v) and np.all(last == 7.0)
