"""The search plan of the force insertion's retries (SPEC 9: "re-spawn the insertion ... with the alignment waypoint
shifted so that the next spiral explores a different part of the board, using the end-effector poses seen during the
last spiral").

The measured ee positions of the last spiral, taken about its centre in its own plane, give the radius it reached
(r_seen) and where it ended (r_end). With p the spiral's pitch, R its radius and the turn phi' = phi + pi after an
odd attempt, phi + pi/2 after an even one (a spiral turned by pi lays its path half a pitch from the last one's):

* the spiral found something but the check failed: the next resumes at r_0 = min(max(0, r_end - p), R - p), turned
  to phi' (it crosses the neighbourhood of the false or jammed find along new chords, then covers the rest);
* it swept the disc (r_seen >= R - p) without a find: the next sweeps it again from the centre, turned to phi';
* it stopped short without a find: the next resumes at r_0 as above, unturned;
* no spiral ran (the board was not touched): the attempt is repeated as it was.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wbc.executive.params import InsertionConfig
from wbc.executive.records import AttemptResult


@dataclass
class SearchPlan:
    """Where an attempt's spiral starts: ``start_radius`` [m] and ``phase`` [rad] of a spiral about the alignment's
    point (:class:`wbc.moves.Spiral`), and why (``reason``)."""

    start_radius: float = 0.0
    phase: float = 0.0
    reason: str = "first attempt: a spiral from the rough alignment"


def next_search(plan: SearchPlan, attempt: AttemptResult, positions: np.ndarray | None, center: np.ndarray | None,
                axes: np.ndarray | None, config: InsertionConfig) -> SearchPlan:
    """The next attempt's spiral from the last one's outcome and the ee positions seen during it (module
    docstring): ``positions`` (N, 3) world [m], ``center`` (3,) the spiral's centre and ``axes`` (3, 2) its plane's
    x and y directions (None if no spiral ran)."""
    pitch, R = config.spiral_pitch, config.spiral_radius
    if positions is None or len(positions) == 0 or center is None:
        return SearchPlan(plan.start_radius, plan.phase, "repeat: the last attempt did not reach the search")
    rel = (positions - center) @ axes
    r_seen = float(np.max(np.hypot(rel[:, 0], rel[:, 1])))
    r_end = float(math.hypot(rel[-1, 0], rel[-1, 1]))
    turned = plan.phase + (math.pi if attempt.index % 2 == 1 else math.pi / 2.0)
    if attempt.phase("find_hole") is not None and attempt.phase("find_hole").ok:
        r0 = min(max(0.0, r_end - pitch), R - pitch)
        return SearchPlan(r0, turned, f"the find at r = {r_end * 1e3:.1f} mm did not hold: resume from "
                                      f"r = {r0 * 1e3:.1f} mm, turned half a turn")
    if r_seen >= R - pitch:
        return SearchPlan(0.0, turned, f"the spiral swept to r = {r_seen * 1e3:.1f} mm without a find: sweep "
                                       "again between its turns")
    r0 = min(max(0.0, r_end - pitch), R - pitch)
    return SearchPlan(r0, plan.phase, f"the spiral stopped at r = {r_end * 1e3:.1f} mm: resume from "
                                      f"r = {r0 * 1e3:.1f} mm")


__all__ = ["SearchPlan", "next_search"]
