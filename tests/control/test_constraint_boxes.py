"""The box merges of the constraint terms (wbc.constraints.constraint): priority order, dense and sparse alike."""

import numpy as np
from wbc.constraints.constraint import merge_bounds, merge_box


def test_merge_box_gives_the_earlier_term_priority():
    lb, ub = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    merge_box(lb, ub, np.array([2.0, -0.5]), np.array([3.0, 0.5]))
    assert lb.tolist() == [1.0, -0.5] and ub.tolist() == [1.0, 0.5]


def test_sparse_merge_equals_the_dense_one_where_both_bound():
    rng = np.random.default_rng(6)
    for _ in range(200):
        n = 5
        lb0 = -rng.uniform(0.1, 2.0, n)
        ub0 = rng.uniform(0.1, 2.0, n)
        lo, hi = -rng.uniform(-0.5, 3.0, n), rng.uniform(-0.5, 3.0, n)
        a_lb, a_ub, b_lb, b_ub = lb0.copy(), ub0.copy(), lb0.copy(), ub0.copy()
        merge_box(a_lb, a_ub, lo, hi)
        idx = np.arange(n, dtype=np.int64)
        merge_bounds(b_lb, b_ub, idx, lo, idx, hi)
        assert np.array_equal(a_lb, b_lb)
        ok = a_ub >= a_lb       # the two differ only where the new bounds cross each other
        assert np.array_equal(a_ub[ok], b_ub[ok]) and np.all(b_ub >= b_lb)
