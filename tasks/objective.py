"""The value a task returns: a quadratic objective over the control inputs v."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Objective:
    """Cost 1/2 v^T H v + c^T v over the (nv,) control inputs (base inputs first, then arm joints)."""

    H: np.ndarray
    c: np.ndarray

    @classmethod
    def zeros(cls, nv: int) -> Objective:
        return cls(np.zeros((nv, nv)), np.zeros(nv))

    def value(self, v: np.ndarray) -> float:
        """The objective's value at v."""
        return float(0.5 * v @ self.H @ v + self.c @ v)
