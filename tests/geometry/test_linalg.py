"""The compiled small dense linear algebra (wbc.geometry.linalg) against NumPy."""

import numpy as np

from wbc.geometry.linalg import all_finite, cho_solve, cho_solve_vec, cholesky, gram, matmul, matmul_into, sym_product


def _spd(rng, n):
    A = rng.normal(size=(n, n))
    return A @ A.T + 0.1 * np.eye(n)


def test_cholesky_and_solves_match_numpy():
    rng = np.random.default_rng(1)
    for n in (1, 3, 6, 10):
        A = _spd(rng, n)
        L = np.full((n, n), 7.0)
        assert cholesky(A, L)
        assert np.allclose(L, np.linalg.cholesky(A), atol=1e-12)     # the upper part zeroed
        Bm = rng.normal(size=(n, 4))
        X = np.zeros((n, 4))
        cho_solve(L, Bm, X)
        assert np.allclose(X, np.linalg.solve(A, Bm), atol=1e-9)
        b = rng.normal(size=n)
        x = b.copy()
        cho_solve_vec(L, x, x)          # in place
        assert np.abs(b).max() > 0.1 and np.allclose(x, np.linalg.solve(A, b), atol=1e-9)


def test_cholesky_refuses_a_matrix_that_is_not_positive_definite():
    rng = np.random.default_rng(2)
    J = rng.normal(size=(3, 6))
    A = J.T @ J                          # rank 3 of 6
    assert not cholesky(A, np.zeros((6, 6)))
    assert not cholesky(-np.eye(2), np.zeros((2, 2)))


def test_products_match_numpy():
    rng = np.random.default_rng(3)
    X, Y = rng.normal(size=(6, 9)), rng.normal(size=(9, 4))
    out = np.zeros((6, 4))
    matmul_into(X, Y, out)
    assert np.allclose(out, X @ Y, atol=1e-12) and np.allclose(matmul(X, Y), X @ Y, atol=1e-12)
    S = np.zeros((6, 6))
    sym_product(X, X.T, S)
    assert np.allclose(S, X @ X.T, atol=1e-12) and np.array_equal(S, S.T)
    assert np.allclose(gram(X), X @ X.T, atol=1e-12)


def test_all_finite():
    assert all_finite(np.zeros(3)) and all_finite(np.zeros(0))
    assert not all_finite(np.array([0.0, np.nan])) and not all_finite(np.array([np.inf]))
