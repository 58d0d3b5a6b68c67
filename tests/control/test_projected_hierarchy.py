"""The projected hierarchy's diagonal form (the compiled default build's) against the general one."""

import numpy as np
import pytest

from wbc.control.projected_hierarchy import add_projected, add_projected_diag


@pytest.mark.slow
def test_diagonal_projection_equals_the_general_one():
    rng = np.random.default_rng(9)
    for _ in range(50):
        n = int(rng.integers(7, 12))       # a null space to project into
        J = rng.normal(size=(6, n))
        w = rng.uniform(1e-6, 1e-2, n)
        h2 = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(1e-5, 1e-2, n))
        hp = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(1e-5, 1e-2, n))
        c2 = rng.normal(size=n)
        H0 = rng.normal(size=(n, n))
        H0 = H0 @ H0.T
        c0 = rng.normal(size=n)
        Ha, ca, Hb, cb = H0.copy(), c0.copy(), H0.copy(), c0.copy()
        Hpa, Hpb = 2 * H0, 2 * H0
        assert add_projected(J, np.diag(w), np.diag(h2), c2, Ha, ca)
        assert add_projected(J, np.diag(w), np.diag(hp), np.zeros(n), Hpa, np.zeros(n))
        work = (np.zeros((n, 6)), np.zeros((6, n)), np.zeros((6, 6)), np.zeros((6, 6)), np.zeros(n))
        assert add_projected_diag(J, w, h2, c2, Hb, cb, hp, Hpb, *work)
        assert np.abs(Ha - H0).max() > 1e-8 and np.abs(Hpa - 2 * H0).max() > 1e-8
        assert np.allclose(Ha, Hb, atol=1e-12 * np.abs(Ha).max()) and np.allclose(ca, cb, rtol=1e-9, atol=1e-12)
        assert np.allclose(Hpa, Hpb, atol=1e-12 * np.abs(Hpa).max())
    assert not add_projected_diag(J[:, :4], w[:4], h2[:4], c2[:4], Hb[:4, :4], cb[:4], hp[:4],
                                          Hpb[:4, :4], *work)
