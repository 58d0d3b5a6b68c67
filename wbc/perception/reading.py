"""What the stereo pipeline reports: one :class:`TagObservation` per fiducial inside a :class:`StereoReading`.

Both are immutable values: their arrays are read-only copies, their tag table a read-only mapping.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from wbc.perception._quad import quad_area_px
from wbc.perception._rigid import frozen, inv_rigid
from wbc.perception.errors import PerceptionError


def _frozen_or_none(a) -> np.ndarray | None:
    return None if a is None else frozen(a)


def tag_label(name: str) -> str:
    """How status sentences name a tag: "board" -> "board tag", "wrist_tag" -> "wrist tag"."""
    label = name.replace("_", " ").strip()
    return label if label.endswith("tag") else f"{label} tag"


@dataclass(frozen=True)
class TagObservation:
    """One fiducial in one stereo pair.

    ``corners_left`` / ``corners_right``: (4, 2) corners [px] (OpenCV order TL, TR, BR, BL), None where not seen;
    ``points_left``: (4, 3) triangulated corners in the left camera frame [m] (seen by both, else None);
    ``T_left_tag``: (4, 4) pose of the tag in the left camera frame, None unless seen by both cameras and accepted
    (never made up); ``reprojection_error_px``: RMS distance between the 8 corners and the reprojections of their
    triangulated points [px] (None unless seen by both); ``pixel_area``: area of the quadrilateral in the left
    image [px^2] (shoelace formula; None if the left camera did not see it); ``note``: why a tag seen by both has no
    pose ("" otherwise).
    """

    name: str
    tag_id: int
    corners_left: np.ndarray | None = None
    corners_right: np.ndarray | None = None
    points_left: np.ndarray | None = None
    T_left_tag: np.ndarray | None = None
    reprojection_error_px: float | None = None
    note: str = ""
    pixel_area: float | None = field(init=False)

    def __post_init__(self) -> None:
        for key in ("corners_left", "corners_right", "points_left", "T_left_tag"):
            object.__setattr__(self, key, _frozen_or_none(getattr(self, key)))
        if self.reprojection_error_px is not None:
            object.__setattr__(self, "reprojection_error_px", float(self.reprojection_error_px))
        area = None if self.corners_left is None else quad_area_px(self.corners_left)
        object.__setattr__(self, "pixel_area", area)

    @property
    def seen_left(self) -> bool:
        return self.corners_left is not None

    @property
    def seen_right(self) -> bool:
        return self.corners_right is not None

    @property
    def has_pose(self) -> bool:
        return self.T_left_tag is not None

    def problem(self) -> str:
        """A short phrase for the status: "" if the tag has a pose, else "<label> seen by the left camera only",
        "... right camera only", "<label> not seen", or "<label> rejected: <note>"."""
        label = tag_label(self.name)
        if self.has_pose:
            return ""
        if self.seen_left and self.seen_right:
            return f"{label} rejected: {self.note or 'no pose'}"
        if self.seen_left:
            return f"{label} seen by the left camera only"
        if self.seen_right:
            return f"{label} seen by the right camera only"
        return f"{label} not seen"


@dataclass(frozen=True)
class StereoReading:
    """The tags measured in one stereo pair taken at ``stamp`` [s] (the caller's clock).

    ``tags``: {fiducial name: :class:`TagObservation`} (read-only); ``T_board_wrist``: (4, 4) pose of the wrist tag in
    the board tag frame, inv(T_left_board) T_left_wrist, when both have poses (else None); ``board`` / ``wrist``: the
    names of those two fiducials (None if the pipeline has none); ``status``: a short sentence, "ok" when every tag
    has a pose, "no tag seen" when no camera saw any, else the problems joined by "; " (e.g. "board tag seen by the
    left camera only").
    """

    stamp: float
    tags: Mapping[str, TagObservation]
    board: str | None = None
    wrist: str | None = None
    T_board_wrist: np.ndarray | None = field(init=False)
    status: str = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "stamp", float(self.stamp))
        object.__setattr__(self, "tags", MappingProxyType(dict(self.tags)))
        for role in ("board", "wrist"):
            name = getattr(self, role)
            if name is not None and name not in self.tags:
                raise PerceptionError(f"{role} tag {name!r} is not among the observed tags {sorted(self.tags)}")
        T = None
        if self.board is not None and self.wrist is not None:
            b, w = self.tags[self.board], self.tags[self.wrist]
            if b.has_pose and w.has_pose:
                T = frozen(inv_rigid(b.T_left_tag) @ w.T_left_tag)
        object.__setattr__(self, "T_board_wrist", T)
        object.__setattr__(self, "status", self._status())

    def _status(self) -> str:
        obs = list(self.tags.values())
        if not any(o.seen_left or o.seen_right for o in obs):
            return "no tag seen"
        problems = [p for p in (o.problem() for o in obs) if p]
        return "; ".join(problems) if problems else "ok"

    @property
    def ok(self) -> bool:
        """True when every tag has a pose (status "ok")."""
        return self.status == "ok"

    def pose(self, name: str) -> np.ndarray:
        """T_left_<name> (4, 4) [m], or :class:`PerceptionError` saying why that tag has no pose (or that the name is
        unknown, listing the valid ones)."""
        if name not in self.tags:
            raise PerceptionError(f"unknown tag {name!r}; tags in this reading: {', '.join(sorted(self.tags))}")
        obs = self.tags[name]
        if obs.T_left_tag is None:
            raise PerceptionError(f"no pose for tag {name!r} at t = {self.stamp:.3f} s: {obs.problem()}")
        return obs.T_left_tag
