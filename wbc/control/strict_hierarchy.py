"""The strict hierarchy of QPController: a lexicographic sequence of QPs, each level kept at the optimum of those above.

Levels k = 1 .. K, highest priority first; level k holds an objective 1/2 v^T H_k v + c_k^T v (its tasks' sum) and
soft inequality rows G_k v <= h_k (its constraint terms'), both over the control inputs v [m/s, rad/s]. The
controller's hard rows (box lb <= v <= ub, rows G_0 v <= h_0, equalities A_0 v = b_0) hold above every level. Level k
solves, over the set S_{k-1} where every level above is at its optimum (S_0: the hard rows)::

    minimise over (v, w)   1/2 v^T H_k v + c_k^T v + 1/2 ||w||^2      (w [units of the rows]: the slacks)
    subject to             v in S_{k-1},   G_k v <= h_k + w,   w >= 0

and S_k is that level's optimal set. The method is the null-space form of the lexicographic QP (Kanoun, Lamiraux and
Wieber, IEEE T-RO 2011; Escande, Mansard and Wieber, IJRR 2014, solve the same hierarchy with one active set):
S_k = {v = v_k + Z_k u} intersected with the inequalities kept so far, where Z_k (n, p_k) is an orthonormal basis of
the directions no level above has fixed. The optimal set is exact, not a weighting:

* with H_k restricted to Z (H_r = Z^T H_k Z, its null space N from a Cholesky factor with diagonal pivoting, a
  pivot below rank_tol max_i (H_r)_ii ending the range: :func:`null_basis`) the objective is 1/2 ||A u - b||^2 +
  c_n^T u + const with A^T A = H_r and c_n = N^T c_r the linear term's part in N (a linear task such as the
  manipulability climb); it is strictly convex in (A u, w), so every optimum has the same A u, c_n^T u and w.
  Hence S_k is S_{k-1} with A u = A u*, c_n^T u = c_n^T u* (equalities: Z shrinks to the part of N orthogonal to
  c_n) and G_k v <= h_k + w* (inequalities kept with the optimal slacks w*:
  an infeasible row stays relaxed by exactly its minimal violation, a feasible one holds);
* a level whose H_r is singular has many minimisers, which a solver that needs a positive definite Hessian cannot
  pick: such a level is solved by proximal-point iterations on the null directions only (Rockafellar 1976):
  minimise the level plus mu/2 ||P_n (u - u_j)||^2, u_{j+1} its solution, mu = prox max(1, max_i (H_r)_ii), P_n = N N^T;
  at a fixed point the KKT conditions of the unregularised level hold, and the iteration stops when their residual
  mu ||P_n (u_{j+1} - u_j)||_inf is below ``kkt_tol`` (one solve when no row couples the null directions to the
  range, a few when one does). The range is never damped, so the level's optimum is exact to the solver's
  precision (a test checks 1e-9 against an independent active-set solve);
* only the last level is damped (``final_damping`` I, so that the command is unique and continuous).

The proximal iterations start from the previous tick's answer of the level, and stop once the KKT residual
r = mu P_n (u_{j+1} - u_j) is below ``kkt_tol``; by convexity the level's objective is then within
||r|| ||u - u*|| of its optimum (at most about 1e-10 for velocities of a few m/s or rad/s). When a level's
regularised minimiser -(H_r + R)^-1 (c_r - R u_j) meets every row and bound, it is the level's solution (its KKT
conditions hold with no multiplier), taken without calling the solver, as the one-QP forms' interior shortcut does.

The box becomes rows once Z is not the identity (2 n rows Z u <= ub - v_k, -Z u <= v_k - lb). Each level's QP
goes to the controller's backend (DAQP's or proxsuite's kept workspace per problem shape, warm-started). What it
costs against the projected and weighted forms, with the pose error and manipulability it reaches: README ("Strict
priorities") and examples/compare_hierarchies.py. QPController's side of it is here too: the options' checks
(:func:`strict_options`), the build of the levels (:func:`build_strict`) and their solve (:func:`solve_strict`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from wbc.constraints import Constraint, ConstraintTerm
from wbc.control.qp import QP
from wbc.control.qp_solvers import DaqpDirect
from wbc.control.solve_checks import finalize, verdict
from wbc.errors import ConfigError
from wbc.geometry.linalg import cho_solve_vec, cholesky, matmul
from wbc.tasks import Task

_BIG = 1e20       # the bound of a free variable (within every backend's own infinity)


@dataclass
class Level:
    """One level of a strict hierarchy, as built for one tick: objective 1/2 v^T H v + c^T v over the (n,) inputs,
    soft rows G v <= h (``labels``: one per row), and the names of the terms that made it."""

    H: np.ndarray
    c: np.ndarray
    G: np.ndarray
    h: np.ndarray
    names: tuple[str, ...] = ()
    labels: list[str] = field(default_factory=list)

    def value(self, v: np.ndarray) -> float:
        """The level's objective at v, slacks included: 1/2 v^T H v + c^T v + 1/2 ||max(0, G v - h)||^2."""
        w = np.maximum(0.0, self.G @ v - self.h) if len(self.h) else np.zeros(0)
        return float(0.5 * v @ self.H @ v + self.c @ v + 0.5 * w @ w)

    def copy(self) -> Level:
        return Level(self.H.copy(), self.c.copy(), self.G.copy(), self.h.copy(), self.names, list(self.labels))


def check_levels(levels) -> list[list[Task | ConstraintTerm]]:
    """The levels as lists, or :class:`ConfigError` naming what is wrong: a non-empty sequence of non-empty
    sequences, each item a wbc.tasks.Task or a wbc.constraints.ConstraintTerm, no object in two places."""
    if isinstance(levels, (str, bytes)) or not isinstance(levels, Sequence) or len(levels) == 0:
        raise ConfigError(f"levels must be a non-empty list of levels, each a list of wbc.tasks.Task and/or "
                          f"wbc.constraints.ConstraintTerm instances, highest priority first; got {levels!r}")
    out, seen = [], set()
    for k, level in enumerate(levels):
        if isinstance(level, (Task, ConstraintTerm)):
            level = [level]
        if isinstance(level, (str, bytes)) or not isinstance(level, Sequence) or len(level) == 0:
            raise ConfigError(f"levels[{k}] must be a non-empty list of wbc.tasks.Task and/or "
                              f"wbc.constraints.ConstraintTerm instances; got {level!r}")
        for item in level:
            if not isinstance(item, (Task, ConstraintTerm)):
                raise ConfigError(f"levels[{k}] holds a {type(item).__name__}; each item must be a wbc.tasks.Task "
                                  "(an objective) or a wbc.constraints.ConstraintTerm (rows soft by priority)")
            if id(item) in seen:
                raise ConfigError(f"levels[{k}] repeats {item!r}, already at a level above or at this one: give "
                                  "each level its own task and constraint objects")
            seen.add(id(item))
        out.append(list(level))
    return out


def strict_options(hierarchy: str, levels, tasks, hierarchies: Sequence[str]) -> tuple:
    """QPController's (levels, tasks) from its options: for hierarchy="strict" the checked levels
    (:func:`check_levels`) and the tasks they hold; else (None, tasks). :class:`ConfigError` when levels are
    missing for a strict hierarchy, given with tasks, or given for another hierarchy (``hierarchies``: the valid
    names)."""
    if hierarchy == "strict":
        if levels is None:
            raise ConfigError('hierarchy="strict" needs levels=[[...], [...], ...] (tasks and constraint terms, '
                              "highest priority first)")
        if tasks is not None:
            raise ConfigError('with hierarchy="strict" the tasks are given by levels; leave tasks=None')
        levels = check_levels(levels)
        return levels, [t for level in levels for t in level if isinstance(t, Task)]
    if levels is not None:
        raise ConfigError(f'levels= is for hierarchy="strict" only (got hierarchy={hierarchy!r}); valid '
                          f"hierarchies: {', '.join(hierarchies)}")
    return None, tasks


def level_rows(con: Constraint) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """A constraint term's rows at a level, as (G, h) inequalities (its bounds among them: v_i <= ub_i,
    -v_i <= -lb_i) and (A, b) equalities (the caller makes them least-squares terms), with a label per
    inequality row."""
    n = con.nv
    Gs, hs = [con.G], [con.h]
    labels = list(con.labels) if len(con.labels) == len(con.h) else [f"{con.name}[{i}]" for i in range(len(con.h))]
    if len(con.ub_idx):
        E = np.zeros((len(con.ub_idx), n))
        E[np.arange(len(con.ub_idx)), con.ub_idx] = 1.0
        Gs.append(E)
        hs.append(np.asarray(con.ub_val, dtype=float))
        labels += [f"{con.name}:ub[{i}]" for i in con.ub_idx]
    if len(con.lb_idx):
        E = np.zeros((len(con.lb_idx), n))
        E[np.arange(len(con.lb_idx)), con.lb_idx] = -1.0
        Gs.append(E)
        hs.append(-np.asarray(con.lb_val, dtype=float))
        labels += [f"{con.name}:lb[{i}]" for i in con.lb_idx]
    G = Gs[0] if len(Gs) == 1 else np.vstack(Gs)
    h = hs[0] if len(hs) == 1 else np.concatenate(hs)
    return G, h, con.A, con.b, labels


@njit(cache=True)
def _mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A @ x by explicit loops (tiny arrays: cheaper than a BLAS call), into a new array."""
    out = np.zeros(A.shape[0])
    for i in range(A.shape[0]):
        s = 0.0
        for j in range(A.shape[1]):
            s += A[i, j] * x[j]
        out[i] = s
    return out


@njit(cache=True)
def reduce_level(Z: np.ndarray, v0: np.ndarray, H: np.ndarray, c: np.ndarray, Gk: np.ndarray, hk: np.ndarray,
                 G: np.ndarray, h: np.ndarray) -> tuple:
    """A level over v = v0 + Z u: H_r = Z^T H Z, c_r = Z^T (H v0 + c), the kept rows Gk Z u <= hk - Gk v0 and the
    soft rows G Z u <= h - G v0 + w."""
    Zt = np.ascontiguousarray(Z.T)
    Hr = matmul(Zt, matmul(H, Z))
    p = Hr.shape[0]
    for i in range(p):
        for j in range(i + 1, p):
            a = 0.5 * (Hr[i, j] + Hr[j, i])
            Hr[i, j] = a
            Hr[j, i] = a
    cr = _mv(Zt, _mv(H, v0) + c)
    return Hr, cr, matmul(Gk, Z), hk - _mv(Gk, v0), matmul(G, Z), h - _mv(G, v0)


@njit(cache=True)
def null_basis(Hr: np.ndarray, rank_tol: float) -> tuple:
    """An orthonormal basis N (p, p - r) of the null space of the symmetric positive semi-definite H_r, by Cholesky
    with diagonal pivoting (a pivot at or below rank_tol max_i (H_r)_ii ends the factor: rank r), and that largest
    diagonal entry (the scale of H_r). From P^T H_r P = L L^T with L = [L11; L21] (r columns), the null space is
    P [-L11^-T L21^T; I], orthonormalised (modified Gram-Schmidt, twice)."""
    p = Hr.shape[0]
    W = Hr.copy()
    perm = np.arange(p)
    scale = 0.0
    for i in range(p):
        scale = max(scale, Hr[i, i])
    r = 0
    if scale > 0.0:
        for j in range(p):
            best, piv = -1.0, j
            for i in range(j, p):
                if W[i, i] > best:
                    best, piv = W[i, i], i
            if best <= rank_tol * scale:
                break
            if piv != j:        # swap rows and columns j, piv
                for t in range(p):
                    W[j, t], W[piv, t] = W[piv, t], W[j, t]
                for t in range(p):
                    W[t, j], W[t, piv] = W[t, piv], W[t, j]
                perm[j], perm[piv] = perm[piv], perm[j]
            d = math.sqrt(W[j, j])
            W[j, j] = d
            for i in range(j + 1, p):
                W[i, j] /= d
            for i in range(j + 1, p):
                for t in range(j + 1, i + 1):
                    W[i, t] -= W[i, j] * W[t, j]
                    W[t, i] = W[i, t]
            r += 1
    nn = p - r
    X = np.zeros((p, nn))
    for col in range(nn):        # X[:r] = -L11^-T L21^T e_col, X[r + col] = 1 (permuted coordinates)
        y = np.zeros(r)
        for i in range(r):
            y[i] = W[r + col, i]         # L21[col, i]
        for i in range(r - 1, -1, -1):   # back substitution with L11^T
            t = y[i]
            for k in range(i + 1, r):
                t -= W[k, i] * y[k]
            y[i] = t / W[i, i]
        for i in range(r):
            X[perm[i], col] = -y[i]
        X[perm[r + col], col] = 1.0
    for _ in range(2):
        for col in range(nn):
            for prev in range(col):
                dot = 0.0
                for i in range(p):
                    dot += X[i, prev] * X[i, col]
                for i in range(p):
                    X[i, col] -= dot * X[i, prev]
            norm = 0.0
            for i in range(p):
                norm += X[i, col] * X[i, col]
            norm = math.sqrt(norm)
            for i in range(p):
                X[i, col] /= norm
    return X, scale


@njit(cache=True)
def meets_rows(u: np.ndarray, v0: np.ndarray, Z: np.ndarray, identity: bool, Ga: np.ndarray, ha: np.ndarray,
               Gs: np.ndarray, hs: np.ndarray, lb: np.ndarray, ub: np.ndarray, tol: float) -> bool:
    """Whether v = v0 + Z u meets the kept rows, the soft rows with no slack, and the box, within tol."""
    if Ga.shape[0] and np.max(_mv(Ga, u) - ha) > tol:
        return False
    if Gs.shape[0] and np.max(_mv(Gs, u) - hs) > tol:
        return False
    v = v0 + (u if identity else _mv(Z, u))
    for i in range(v.shape[0]):
        if v[i] < lb[i] - tol or v[i] > ub[i] + tol:
            return False
    return True


@njit(cache=True)
def level_qp(Hr: np.ndarray, reg_matrix: np.ndarray, ct: np.ndarray, Ga: np.ndarray, ha: np.ndarray,
             Gs: np.ndarray, hs: np.ndarray, Z: np.ndarray, v0: np.ndarray, lb: np.ndarray, ub: np.ndarray,
             identity: bool, big: float) -> tuple:
    """The level's QP over x = (u, w) in DAQP's form: Hx, fx, rows Ax with blower <= (x, Ax x) <= bupper (the first
    p + m entries bound x itself: the box on u when Z is the identity, w >= 0; then the kept rows, the soft rows
    G Z u - w <= h - G v0, and the box as two-sided rows lb - v0 <= Z u <= ub - v0 when Z is not the identity)."""
    p, m = Hr.shape[0], Gs.shape[0]
    nx = p + m
    Hx = np.zeros((nx, nx))
    Hx[:p, :p] = Hr + reg_matrix
    for i in range(m):
        Hx[p + i, p + i] = 1.0
    fx = np.zeros(nx)
    fx[:p] = ct
    nbox = 0 if identity else Z.shape[0]
    na = Ga.shape[0]
    nr = na + m + nbox
    Ax = np.zeros((nr, nx))
    bu = np.empty(nx + nr)
    bl = np.empty(nx + nr)
    for i in range(p):
        if identity:
            bl[i] = lb[i] - v0[i]
            bu[i] = ub[i] - v0[i]
        else:
            bl[i] = -big
            bu[i] = big
    for i in range(m):
        bl[p + i] = 0.0
        bu[p + i] = big
    Ax[:na, :p] = Ga
    for i in range(na):
        bl[nx + i] = -big
        bu[nx + i] = ha[i]
    Ax[na:na + m, :p] = Gs
    for i in range(m):
        Ax[na + i, p + i] = -1.0
        bl[nx + na + i] = -big
        bu[nx + na + i] = hs[i]
    if nbox:
        Ax[na + m:, :p] = Z
        for i in range(nbox):
            bl[nx + na + m + i] = lb[i] - v0[i]
            bu[nx + na + m + i] = ub[i] - v0[i]
    return Hx, fx, Ax, bu, bl


@njit(cache=True)
def _householder_basis(a: np.ndarray) -> np.ndarray:
    """An orthonormal basis (k, k - 1) of the complement of the vector a (k,): the last k - 1 columns of the
    Householder reflection that maps a to a multiple of e_1."""
    k = a.shape[0]
    x = a / np.linalg.norm(a)
    vh = x.copy()
    vh[0] += 1.0 if x[0] >= 0.0 else -1.0
    Hh = np.eye(k) - 2.0 * np.outer(vh, vh) / (vh @ vh)
    return np.ascontiguousarray(Hh[:, 1:])


@njit(cache=True)
def level_pass(Z: np.ndarray, identity: bool, v0: np.ndarray, H: np.ndarray, c: np.ndarray, Gk: np.ndarray,
               hk: np.ndarray, G: np.ndarray, h: np.ndarray, lb: np.ndarray, ub: np.ndarray, prev: np.ndarray,
               last: bool, rank_tol: float, prox: float, final_damping: float, kkt_tol: float,
               max_prox: int) -> tuple:
    """One level up to its QP: the reduction (:func:`reduce_level`), the null space (:func:`null_basis`), the
    regularisation R (final_damping I at the last level, mu N N^T above it) and the proximal iterations as long as
    the regularised minimiser -(H_r + R)^-1 ct meets every row (:func:`meets_rows`). Returns (done, u, residual,
    Hr, cr, Ga, ha, Gs, hs, N, R, mu, u_prev, ct): ``done`` when the level is solved without a QP (u its answer),
    else the data the QP needs (ct its linear term, u_prev the proximal centre)."""
    p = Z.shape[1]
    Hr, cr, Ga, ha, Gs, hs = reduce_level(Z, v0, H, c, Gk, hk, G, h)
    N, scale = null_basis(Hr, rank_tol)
    nn = N.shape[1]
    Nt = np.ascontiguousarray(N.T)
    u_prev = np.zeros(p)
    R = np.zeros((p, p))
    mu = 0.0
    if last:
        for i in range(p):
            R[i, i] = final_damping
    else:
        mu = prox * max(scale, 1.0)
        R = mu * matmul(N, Nt)
        if nn:
            Zt = np.ascontiguousarray(Z.T)
            u_prev = _mv(N, _mv(Nt, _mv(Zt, prev - v0)))     # the last tick's answer, in the null directions
    ct = cr - mu * u_prev
    L = np.zeros((p, p))
    if not cholesky(Hr + R, L):
        return False, np.zeros(p), 0.0, Hr, cr, Ga, ha, Gs, hs, N, R, mu, u_prev, ct
    residual = 0.0
    iterations = 0
    u = np.zeros(p)
    while True:
        cho_solve_vec(L, -ct, u)
        if not meets_rows(u, v0, Z, identity, Ga, ha, Gs, hs, lb, ub, 1e-12):
            return False, u, residual, Hr, cr, Ga, ha, Gs, hs, N, R, mu, u_prev, ct
        if last or nn == 0:
            break
        pu = _mv(N, _mv(Nt, u))
        residual = mu * np.max(np.abs(pu - u_prev))
        iterations += 1
        if residual <= kkt_tol or iterations >= max_prox:
            break
        u_prev = pu
        ct = cr - mu * u_prev
    return True, u, residual, Hr, cr, Ga, ha, Gs, hs, N, R, mu, u_prev, ct


@njit(cache=True)
def close_level(Z: np.ndarray, v0: np.ndarray, u: np.ndarray, N: np.ndarray, cr: np.ndarray,
                kkt_tol: float) -> tuple:
    """After a level: v0 + Z u*, and the basis of the directions its optimum leaves free (the null directions N of
    H_r orthogonal to c_n = N^T c_r, the linear term's part outside the range). Returns (v0, Z, shrunk)."""
    v = v0 + _mv(Z, u)
    Un = N
    if Un.shape[1]:
        cn = _mv(np.ascontiguousarray(Un.T), cr)
        if np.max(np.abs(cn)) > kkt_tol:
            Un = matmul(Un, _householder_basis(cn))
    if Un.shape[1] < Z.shape[1]:
        return v, matmul(Z, Un), True
    return v, Z, False


class StrictHierarchy:
    """The lexicographic solve of a strict hierarchy (see the module docstring) over one backend.

    ``solve(qp)`` takes the QP QPController builds for hierarchy="strict" (hard rows in G, h, A, b, lb, ub; the
    levels in ``qp.levels``) and returns (v, status). After a solve: ``slacks`` holds each level's optimal slacks w*
    [units of its rows], ``solves`` the number of QPs solved (0 when every level's regularised minimiser was
    feasible), ``prox_iterations`` the solves per level and ``residuals`` each level's last KKT residual
    mu ||P_n (u_{j+1} - u_j)||_inf. Each level's objective at the command: ``qp.levels[k].value(v)``.

    Parameters: ``prox`` (mu / max(1, max_i (H_r)_ii) of the proximal iterations, 1e-7), ``rank_tol`` (a pivot of
    H_r's factor below rank_tol max_i (H_r)_ii ends its range, 1e-9), ``kkt_tol`` (the stop of the proximal iterations,
    on the KKT residual [units of the objective's gradient], 1e-10), ``max_prox`` (at most this many solves per
    level, 30), ``final_damping`` (the last level's Tikhonov weight [objective / (m/s)^2 or / (rad/s)^2], 1e-6).
    DAQP's workspaces are kept per problem shape and warm-started; other backends get a :class:`QP` per solve.
    """

    def __init__(self, backend, prox: float = 1e-7, rank_tol: float = 1e-9, kkt_tol: float = 1e-10,
                 max_prox: int = 30, final_damping: float = 1e-6) -> None:
        for name, value in (("prox", prox), ("rank_tol", rank_tol), ("kkt_tol", kkt_tol),
                            ("final_damping", final_damping)):
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be a positive number; got {value!r}")
        if int(max_prox) != max_prox or max_prox < 1:
            raise ConfigError(f"max_prox must be a whole number >= 1; got {max_prox!r}")
        self.backend = backend
        self.prox, self.rank_tol, self.kkt_tol = float(prox), float(rank_tol), float(kkt_tol)
        self.max_prox, self.final_damping = int(max_prox), float(final_damping)
        self.slacks: list[np.ndarray] = []
        self.prox_iterations: list[int] = []
        self.residuals: list[float] = []
        self.solves = 0
        self._daqp = None
        if isinstance(backend, DaqpDirect):
            import daqp
            self._daqp = daqp
        self._models: dict[tuple[int, int, int], object] = {}
        self._prev: list[np.ndarray] = []        # each level's answer at the previous tick (the warm start)

    def _solve(self, Hx, fx, Ax, bu, bl, nx: int) -> tuple[np.ndarray, str]:
        """One level QP (the form of :func:`level_qp`) on DAQP's kept workspace, or as a QP on another backend."""
        self.solves += 1
        if self._daqp is not None:
            key = (nx, Ax.shape[0])
            model = self._models.get(key)
            if model is None:
                model = self._models[key] = self._daqp.Model()
                model.setup(Hx, fx, Ax, bu, bl, np.zeros(len(bu), dtype=np.int32))
            else:
                model.update(H=Hx, f=fx, A=Ax if Ax.shape[0] else None, bupper=bu, blower=bl)
            x, _, flag, _ = model.solve()
            if flag != 1:
                return x, f"daqp: exit flag {flag}"
            return x, "solved"
        G = np.vstack([Ax, -Ax])          # rows: Ax x <= bu, -Ax x <= -bl (the finite sides only)
        h = np.concatenate([bu[nx:], -bl[nx:]])
        keep = np.abs(h) < 1e19
        qp = QP(Hx, fx, G[keep], h[keep], np.zeros((0, nx)), np.zeros(0), bl[:nx], bu[:nx])
        try:
            return self.backend.solve(qp)
        except (ValueError, RuntimeError) as e:
            return np.zeros(nx), f"{getattr(self.backend, 'name', 'backend')}: {e}"

    def solve(self, qp: QP) -> tuple[np.ndarray, str]:
        """The strict hierarchy's command v (n,) and "solved", or a reason why not (v then is not to be used)."""
        levels: list[Level] = qp.levels
        n = qp.n
        self.slacks, self.prox_iterations, self.residuals, self.solves = [], [], [], 0
        lb, ub = qp.lb, qp.ub
        if np.any(lb > ub + 1e-12):
            return np.zeros(n), "the hard box is empty (lb > ub)"
        if len(self._prev) != len(levels):
            self._prev = [np.zeros(n) for _ in levels]
        # the hard equalities: v = v0 + Z u
        if len(qp.b):
            U, s, Vt = np.linalg.svd(qp.A)
            rank = int(np.sum(s > 1e-10 * max(s.max(initial=0.0), 1.0)))
            v0 = Vt[:rank].T @ ((U[:, :rank].T @ qp.b) / s[:rank])
            if np.abs(qp.A @ v0 - qp.b).max() > 1e-9:
                return np.zeros(n), "the hard equality rows are inconsistent"
            Z, identity = np.ascontiguousarray(Vt[rank:].T), False
        else:
            v0, Z, identity = np.zeros(n), np.eye(n), True
        Gk, hk = (qp.G, qp.h) if len(qp.h) else (np.zeros((0, n)), np.zeros(0))   # rows kept so far, in v
        K = len(levels)
        for k, lev in enumerate(levels):
            p, m = Z.shape[1], len(lev.h)
            last = k == K - 1
            if p == 0:          # nothing left to choose: the level is what the levels above left
                self.slacks.append(np.maximum(0.0, lev.G @ v0 - lev.h) if m else np.zeros(0))
                self.prox_iterations.append(0)
                self.residuals.append(0.0)
                continue
            done, u, residual, Hr, cr, Ga, ha, Gs, hs, N, R, mu, u_prev, ct = level_pass(
                Z, identity, v0, lev.H, lev.c, Gk, hk, lev.G, lev.h, lb, ub, self._prev[k], last, self.rank_tol,
                self.prox, self.final_damping, self.kkt_tol, self.max_prox)
            iterations = 0
            w = np.zeros(m)
            if not done:
                Un = N
                Pn = N @ N.T
                while True:
                    Hx, fx, Ax, bu, bl = level_qp(Hr, R, ct, Ga, ha, Gs, hs, Z, v0, lb, ub, identity, _BIG)
                    x, status = self._solve(Hx, fx, Ax, bu, bl, p + m)
                    iterations += 1
                    if status != "solved":
                        return v0, f"level {k + 1}: {status}"
                    u, w = x[:p], np.maximum(x[p:], 0.0)
                    if last or not Un.shape[1]:
                        break
                    pu = Pn @ u
                    residual = mu * float(np.abs(pu - u_prev).max())
                    if residual <= self.kkt_tol or iterations >= self.max_prox:
                        break
                    u_prev = pu
                    ct = cr - mu * u_prev
            self.slacks.append(w)
            self.prox_iterations.append(iterations)
            self.residuals.append(residual)
            if last:
                v0 = v0 + Z @ u
                self._prev[k] = v0
                break
            if m:       # the optimal set keeps G v <= h + w*
                Gk, hk = np.vstack([Gk, lev.G]), np.concatenate([hk, lev.h + w])
            v0, Z, shrunk = close_level(Z, v0, u, N, cr, self.kkt_tol)
            self._prev[k] = v0
            identity = identity and not shrunk
        return v0, "solved"


def level_buffers(ctrl) -> None:
    """A strict-hierarchy controller's own problem and per-level objective arrays, allocated once (``ctrl``: a
    wbc.QPController with its levels and empty rows set)."""
    nv = ctrl.robot.nv
    ctrl._qp_strict = QP(ctrl._H, ctrl._c, ctrl._no_rows, ctrl._no_vals, ctrl._no_rows, ctrl._no_vals, np.zeros(nv),
                         np.zeros(nv), ctrl.robot.input_names, [])
    ctrl._level_bufs = [(np.zeros((nv, nv)), np.zeros(nv)) for _ in ctrl.levels]
    ctrl._level_names = [tuple(type(t).__name__ for t in level) for level in ctrl.levels]


def build_strict(ctrl, q: np.ndarray) -> QP:
    """The strict hierarchy's problem of a wbc.QPController ``ctrl`` at q: its hard rows, and each level's objective
    (its tasks' sum, plus the least-squares form ||A v - b||^2 of its terms' equality rows) and soft inequality
    rows (its terms' rows and bounds, :func:`level_rows`)."""
    robot = ctrl.robot
    kin = robot.kinematics(robot.check_q(q))
    ctrl._kin = kin
    ctrl._metric_diag = None
    qp = ctrl._qp_strict
    ctrl._hard_rows(kin, qp)
    built = []
    for items, (H, c), names in zip(ctrl.levels, ctrl._level_bufs, ctrl._level_names, strict=True):
        H.fill(0.0)
        c.fill(0.0)
        Gs, hs, labels = [], [], []
        for item in items:
            if isinstance(item, Task):
                item.accumulate(robot, kin, H, c)
                continue
            con = item.compute(robot, kin, ctrl._ctx)
            if con.inactive:
                continue
            G, h, A, b, lab = level_rows(con)
            if len(b):
                H += A.T @ A
                c -= A.T @ b
            if len(h):
                Gs.append(G)
                hs.append(h)
                labels += lab
        G = np.vstack(Gs) if Gs else ctrl._no_rows
        h = np.concatenate(hs) if hs else ctrl._no_vals
        built.append(Level(H, c, G, h, names, labels))
    qp.H, qp.c = built[0].H, built[0].c
    qp.levels = built
    ctrl.last_ratio = 0.0
    ctrl._interior = False
    ctrl.last_qp = qp
    return qp


def solve_strict(ctrl, qp: QP) -> tuple[np.ndarray, str]:
    """A wbc.QPController's solve of a strict hierarchy's problem: the levels in turn (``ctrl.strict_solver``,
    made on first use), then the checks of the one-QP forms; returns (v, status), the caller's to fall back on.
    Sets ``last_stages`` to the QPs solved."""
    if ctrl.strict_solver is None:
        ctrl.strict_solver = StrictHierarchy(ctrl.backend)
    v, status = ctrl.strict_solver.solve(qp)
    ctrl.last_shortcut = False
    ctrl.last_stages = ctrl.strict_solver.solves
    if status == "solved":
        worst, _ = finalize(qp.G, qp.h, qp.A, qp.b, qp.lb, qp.ub, v, ctrl.last_v, 1e-9)
        status = verdict(worst)
    return v, status
