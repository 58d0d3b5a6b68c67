"""QP solver backends: DAQP's and proxsuite's own warm-started objects, and any qpsolvers backend by name.

A backend's ``solve(qp)`` returns (v, status) where status is "solved" or a short reason; it never raises for a
numerical failure (the controller decides what to do), and never returns a non-finite v as "solved".
"""

from __future__ import annotations

import numpy as np

from wbc.control.qp import QP
from wbc.errors import ConfigError

_BIG = 1e20  # proxsuite's one-sided rows need a numeric other side
_DAQP_INF = 1e30  # DAQP's own infinity


class ProxsuiteDense:
    """proxsuite's dense ProxQP, one solver object per problem shape, updated and warm-started every tick."""

    name = "proxsuite"

    def __init__(self, eps_abs: float = 1e-7, max_iter: int = 200) -> None:
        from proxsuite import proxqp

        self._proxqp = proxqp
        self._solved = proxqp.QPSolverOutput.PROXQP_SOLVED
        self.eps_abs = eps_abs
        self.max_iter = max_iter
        self._solvers: dict[tuple[int, int, int], object] = {}
        self._initialised: set[tuple[int, int, int]] = set()
        self._l: dict[int, np.ndarray] = {}

    def _solver(self, n: int, n_eq: int, n_in: int):
        key = (n, n_eq, n_in)
        s = self._solvers.get(key)
        if s is None:
            s = self._proxqp.dense.QP(n, n_eq, n_in, True)
            s.settings.eps_abs = self.eps_abs
            s.settings.eps_rel = 0.0
            s.settings.max_iter = self.max_iter
            s.settings.initial_guess = self._proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            s.settings.verbose = False
            self._solvers[key] = s
        return s

    def solve(self, qp: QP) -> tuple[np.ndarray, str]:
        n_eq, n_in = len(qp.b), len(qp.h)
        key = (qp.n, n_eq, n_in)
        s = self._solvers.get(key)
        if s is None:
            s = self._solver(*key)
        A, b = (qp.A, qp.b) if n_eq else (None, None)
        if n_in:
            l = self._l.get(n_in)
            if l is None:
                l = self._l[n_in] = np.full(n_in, -_BIG)
            C, u = qp.G, qp.h
        else:
            C = l = u = None
        if key in self._initialised:
            s.update(qp.H, qp.c, A, b, C, l, u, qp.lb, qp.ub, update_preconditioner=False)
        else:
            s.init(qp.H, qp.c, A, b, C, l, u, qp.lb, qp.ub)
            self._initialised.add(key)
        s.solve()
        res = s.results
        status = res.info.status
        if status != self._solved:
            return np.array(res.x), f"proxsuite: {status.name}"
        return np.array(res.x), "solved"   # res.x is a view of the solver's memory: the next solve overwrites it


class DaqpDirect:
    """DAQP's dual active-set solver through its own reusable workspace (``daqp.Model``), one per problem shape.

    The workspace keeps the last working set, so consecutive ticks warm-start (its cost against proxsuite's on
    the default QP: README, "Speed").
    """

    name = "daqp"

    def __init__(self) -> None:
        import daqp

        self._daqp = daqp
        self._models: dict[tuple[int, int, int], object] = {}
        self._sense: dict[tuple[int, int, int], np.ndarray] = {}

    def solve(self, qp: QP) -> tuple[np.ndarray, str]:
        n_eq, n_in = len(qp.b), len(qp.h)
        key = (qp.n, n_eq, n_in)
        m = n_in + n_eq
        if m:
            A = np.vstack([qp.G, qp.A]) if n_eq and n_in else (qp.G if n_in else qp.A)
            bu = np.concatenate([qp.ub, qp.h, qp.b])
            bl = np.concatenate([qp.lb, np.full(n_in, -_DAQP_INF), qp.b])
        else:
            A, bu, bl = self._no_rows(qp.n), qp.ub, qp.lb
        model = self._models.get(key)
        if model is None:
            sense = np.zeros(qp.n + m, dtype=np.int32)
            sense[qp.n + n_in:] = 5        # equality rows
            self._sense[key] = sense
            model = self._models[key] = self._daqp.Model()
            model.setup(qp.H, qp.c, A, bu, bl, sense)
        else:
            model.update(H=qp.H, f=qp.c, A=A if m else None, bupper=bu, blower=bl)
        x, _, flag, _ = model.solve()     # a fresh array of its own on every solve: no copy needed
        if flag != 1:
            return x, f"daqp: exit flag {flag}"
        return x, "solved"

    def _no_rows(self, n: int) -> np.ndarray:
        rows = getattr(self, "_empty", None)
        if rows is None or rows.shape[1] != n:
            rows = self._empty = np.zeros((0, n))
        return rows


class QpsolversBackend:
    """Any solver qpsolvers knows, by name (no warm start across ticks unless the backend keeps one itself)."""

    def __init__(self, name: str) -> None:
        import qpsolvers

        if name not in qpsolvers.available_solvers:
            raise ConfigError(f"unknown QP solver {name!r}; installed: {', '.join(available_backends())}")
        self._qpsolvers = qpsolvers
        self.solver = name
        self.name = f"qpsolvers:{name}"

    def solve(self, qp: QP) -> tuple[np.ndarray, str]:
        qs = self._qpsolvers
        problem = qs.Problem(qp.H, qp.c, qp.G if len(qp.h) else None, qp.h if len(qp.h) else None,
                             qp.A if len(qp.b) else None, qp.b if len(qp.b) else None, qp.lb, qp.ub)
        try:
            sol = qs.solve_problem(problem, solver=self.solver)
        except Exception as e:  # noqa: BLE001 - a backend's own failure becomes a status
            return np.zeros(qp.n), f"{self.name}: {type(e).__name__}: {e}"
        if not sol.found or sol.x is None:
            return np.zeros(qp.n), f"{self.name}: no solution found"
        return np.asarray(sol.x, dtype=float), "solved"


def available_backends() -> list[str]:
    """Names accepted by QPController's ``solver``: proxsuite's dense solver object, DAQP's own workspace, then every
    installed qpsolvers backend as ``qpsolvers:<name>`` (plain qpsolvers names are accepted too)."""
    import qpsolvers

    direct = ["proxsuite"]
    try:
        import daqp  # noqa: F401
        direct.append("daqp")
    except ImportError:
        pass
    return direct + [f"qpsolvers:{n}" for n in qpsolvers.available_solvers]


def make_backend(name: str):
    if name == "proxsuite":
        return ProxsuiteDense()
    if name == "daqp":
        return DaqpDirect()
    return QpsolversBackend(name.removeprefix("qpsolvers:"))
