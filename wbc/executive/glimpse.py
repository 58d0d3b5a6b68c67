"""A board tag that only one camera sees: what its glimpses say of the board, and the drive that makes both see it.

The visual search notes every reading in which one camera alone saw the board's tag (the other hidden by the stowed
arm at large bearings, or the tag too small and oblique for both to detect it in one frame). From such a reading the
tag's pose still follows, its depth from the tag's known size (:func:`wbc.perception.monocular_tag_poses`, two
candidates: a flip about the line of sight). :class:`Glimpse` keeps a reading's candidates in the odometry frame;
:func:`glimpse_estimate` makes one estimate of them: the candidates' orientations are chosen to agree (the
orientation that most readings' best candidates share within ``AGREE``; each reading then gives its candidate nearest
it), and, over at least ``MIN_SPAN`` [s] of readings, the line's speed along the board's x axis (the least-squares
fit :func:`wbc.executive.drive_up.line_fit`, as for stereo readings); fewer or shorter, the board is taken as still.

Why the drive: the board is seen far and oblique, and a board on a line moving away turns more edge-on as it goes:
traced in a line trial, the tag 2.2 m away and 58 deg off its normal was detected by one camera in most frames
(p = 0.7 for its 31-px narrow width); 7 s later, after the base had turned towards it, it was 2.4-3.1 m away, 66 deg
off, 11-18 px wide, and neither camera could detect it (p = 0 there) in a 10 s search. :func:`approach_glimpse`
therefore drives to ``approach_range`` [m] in front of where the glimpses say the board will be once the base gets
there (the drive's own time, from :func:`wbc.moves.drive_path.path_segments`, iterated twice, as the drive alongside a
moving board does), facing it; for a board already near and in front (:func:`wbc.executive.drive_up.approach_goal`'s
bounds) it only turns the base towards it, and with no one-camera pose it turns towards the glimpse's direction
(``/wbc/board_glimpse``, the yaw noted by the search).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from py_trees.common import Access

from wbc.executive.context import RobotContext
from wbc.executive.drive_up import _drive, _turn_by, _wrap, approach_goal, floor_normal, line_fit, mean_pose
from wbc.executive.move_request import MoveRequest
from wbc.executive.move_skill import MoveSkill, NoMove, completed
from wbc.moves.drive_path import path_segments

#: [rad] two candidates' floor normals within this angle agree on the board's orientation (the flip's other candidate
#: lies about twice the tag's angle off its normal away: 100-120 deg at the oblique views where one camera sees it)
AGREE = math.radians(25.0)
#: [s] the least span of glimpses over which a speed is fitted (0.1 m/s moves the board 50 mm in it, against
#: one-camera positions within 1-5 cm of each other)
MIN_SPAN = 0.5
#: the fewest glimpses a speed is fitted from
MIN_GLIMPSES = 5


@dataclass(frozen=True)
class Glimpse:
    """One reading in which one camera alone saw the board's tag: its ``stamp`` [s] and ``candidates``, the tag's
    candidate poses T_odom_tag (4, 4) in the odometry frame, best reprojection first."""

    stamp: float
    candidates: tuple[np.ndarray, ...]


@dataclass(frozen=True)
class GlimpseEstimate:
    """The board as its glimpses say: ``T`` (4, 4) the tag's pose (odometry frame) at ``stamp`` [s], the last
    glimpse's; ``velocity`` (3,) [m/s] (zero when not fitted); ``count`` glimpses over ``span`` [s]; ``fitted``
    whether the speed was fitted (enough glimpses over a long enough span)."""

    T: np.ndarray
    velocity: np.ndarray
    stamp: float
    count: int
    span: float
    fitted: bool

    def at(self, t: float) -> np.ndarray:
        """(4, 4) the tag's pose predicted at time ``t`` [s] (constant velocity)."""
        T = self.T.copy()
        T[:3, 3] += self.velocity * (t - self.stamp)
        return T


def glimpse_estimate(glimpses: list[Glimpse] | tuple[Glimpse, ...]) -> GlimpseEstimate | None:
    """One estimate from ``glimpses`` (module docstring), None if none has a candidate."""
    gl = [g for g in glimpses if g.candidates]
    if not gl:
        return None
    best = [floor_normal(g.candidates[0]) for g in gl]
    cos_agree = math.cos(AGREE)
    votes = [sum(1 for m in best if float(n @ m) >= cos_agree) for n in best]
    ref = best[int(np.argmax(votes))]
    chosen = [max(g.candidates, key=lambda T: float(floor_normal(T) @ ref)) for g in gl]
    stamps = [g.stamp for g in gl]
    span = stamps[-1] - stamps[0]
    if len(gl) >= MIN_GLIMPSES and span >= MIN_SPAN:
        T, v = line_fit(stamps, chosen)
        return GlimpseEstimate(T, v, stamps[-1], len(gl), span, True)
    return GlimpseEstimate(mean_pose(chosen), np.zeros(3), stamps[-1], len(gl), span, False)


def approach_glimpse(ctx: RobotContext, name: str = "approach the glimpse") -> MoveSkill:
    """The drive of the module docstring: fails when no camera saw the tag (nothing to go to)."""
    skill: MoveSkill
    p = ctx.params

    def request() -> MoveRequest | NoMove:
        glimpses = skill.bb.get("/wbc/board_glimpses") if skill.bb.exists("/wbc/board_glimpses") else None
        est = glimpse_estimate(glimpses or [])
        x, y, yaw, _ = ctx.robot.base_odometry()
        if est is None:
            if not skill.bb.exists("/wbc/board_glimpse") or skill.bb.get("/wbc/board_glimpse") is None:
                return NoMove(False, "board tag not seen anywhere in the search")
            ctx.event(f"{name}: no one-camera pose of the tag: turning towards the glimpse")
            return _turn_by(ctx, _wrap(skill.bb.get("/wbc/board_glimpse") - yaw))
        now = ctx.now()
        lead, goal, r, off = 0.0, None, 0.0, 0.0
        for _ in range(2):
            T_hole = est.at(now + lead) @ ctx.board.T_tag_hole
            goal, r, off = approach_goal(T_hole, (x, y), p.approach_range, p.approach_far, p.approach_oblique)
            if goal is None:                            # near and in front: face it
                goal = np.array([x, y, math.atan2(T_hole[1, 3] - y, T_hole[0, 3] - x)])
            _, _, lead, _ = path_segments((x, y, yaw), goal, p.drive_speed, p.drive_turn)
        speed = float(np.linalg.norm(est.velocity))
        moving = (f"moving {1e3 * speed:.0f} mm/s" if est.fitted else
                  f"its speed not fitted ({est.count} glimpses over {est.span:.1f} s)")
        dist = math.hypot(goal[0] - x, goal[1] - y)
        what = ("turning towards it" if dist < 1e-6 else
                f"driving to {p.approach_range:g} m in front of where it will be in {lead:.1f} s")
        ctx.event(f"{name}: one-camera poses ({est.count}) put the board {r:.2f} m away, {math.degrees(off):.0f} deg "
                  f"off its normal, {moving}: {what}")
        return _drive(ctx, goal, dist, 2 * math.pi)

    skill = MoveSkill(name, ctx, request, completed("facing the glimpsed board", "approach to the glimpse failed"))
    skill.bb.register_key("/wbc/board_glimpse", access=Access.READ)
    skill.bb.register_key("/wbc/board_glimpses", access=Access.READ)
    return skill


__all__ = ["AGREE", "MIN_GLIMPSES", "MIN_SPAN", "Glimpse", "GlimpseEstimate", "approach_glimpse", "glimpse_estimate"]
