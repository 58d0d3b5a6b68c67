"""The quadratic program a QP controller builds each tick, as an object to print, save and test.

    minimise    1/2 v^T H v + c^T v
    subject to  G v <= h,   A v = b,   lb <= v <= ub

over the control inputs v (base inputs first, then arm joints). ``rows`` records which constraint term produced
which inequality and equality rows, so a failed solve can say what it was asked; ``labels`` names each inequality
row (the term's label for it, e.g. the pair of shapes of a collision row, else "<term>[k]"). A controller with a
projected hierarchy also attaches the primary-only objective (``Hp``, ``cp``: the pose task and the metric, without the
secondary tasks), which its two-stage solve uses when a constraint is active. A controller with a strict hierarchy
attaches its levels (``levels``: :class:`wbc.control.strict_hierarchy.Level`, highest priority first; H and c are then
the first level's objective, and G, h, A, b, lb, ub the hard rows that hold above every level).
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass, field

import numpy as np


@dataclass
class QP:
    H: np.ndarray
    c: np.ndarray
    G: np.ndarray
    h: np.ndarray
    A: np.ndarray
    b: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    input_names: tuple[str, ...] = ()
    rows: list[tuple[str, int, int]] = field(default_factory=list)  # (term, inequality rows, equality rows)
    Hp: np.ndarray | None = None
    cp: np.ndarray | None = None
    labels: list[str] = field(default_factory=list)     # one per row of G
    levels: list | None = None                          # a strict hierarchy's levels (see the module docstring)

    @property
    def n(self) -> int:
        return self.c.shape[0]

    def copy(self) -> QP:
        """A deep copy (a controller reuses its QP's arrays from tick to tick)."""
        return QP(self.H.copy(), self.c.copy(), self.G.copy(), self.h.copy(), self.A.copy(), self.b.copy(),
                  self.lb.copy(), self.ub.copy(), self.input_names, list(self.rows),
                  None if self.Hp is None else self.Hp.copy(), None if self.cp is None else self.cp.copy(),
                  list(self.labels), None if self.levels is None else [lev.copy() for lev in self.levels])

    def objective(self, v: np.ndarray) -> float:
        return float(0.5 * v @ self.H @ v + self.c @ v)

    def violation(self, v: np.ndarray) -> float:
        """Largest constraint violation of v (0 when feasible)."""
        worst = 0.0
        if len(self.h):
            worst = max(worst, float(np.max(self.G @ v - self.h)))
        if len(self.b):
            worst = max(worst, float(np.max(np.abs(self.A @ v - self.b))))
        worst = max(worst, float(np.max(self.lb - v)), float(np.max(v - self.ub)))
        return max(worst, 0.0)

    def save(self, path: str | pathlib.Path) -> None:
        """Write the problem to an .npz file (every array, the input names and the row origins)."""
        np.savez(path, H=self.H, c=self.c, G=self.G, h=self.h, A=self.A, b=self.b, lb=self.lb, ub=self.ub,
                 input_names=np.array(self.input_names), rows=np.array([f"{n}:{i}:{e}" for n, i, e in self.rows]),
                 labels=np.array(self.labels, dtype=str))

    @classmethod
    def load(cls, path: str | pathlib.Path) -> QP:
        z = np.load(path)
        rows = [(s.split(":")[0], int(s.split(":")[1]), int(s.split(":")[2])) for s in z["rows"].tolist()]
        labels = z["labels"].tolist() if "labels" in z.files else []
        return cls(z["H"], z["c"], z["G"], z["h"], z["A"], z["b"], z["lb"], z["ub"], tuple(z["input_names"].tolist()),
                   rows, labels=labels)

    def __str__(self) -> str:
        lines = [f"QP over {self.n} inputs {self.input_names}: {len(self.h)} inequality rows, {len(self.b)} equality "
                 "rows, box bounds"]
        for name, ni, ne in self.rows:
            lines.append(f"  {name}: {ni} inequality, {ne} equality")
        if self.labels:
            lines.append(f"  inequality rows: {', '.join(self.labels)}")
        for k, lev in enumerate(self.levels or []):
            lines.append(f"  level {k + 1}: {', '.join(lev.names)} ({len(lev.h)} soft inequality rows)")
        with np.printoptions(precision=4, suppress=True, linewidth=120):
            lines.append(f"  c = {self.c}")
            lines.append(f"  lb = {self.lb}")
            lines.append(f"  ub = {self.ub}")
        return "\n".join(lines)
