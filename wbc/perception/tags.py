"""Fiducials the perception package looks for: AprilTag 36h11 tags of known size, and their corners in the tag frame.

A 36h11 tag's black square is 8 x 8 cells (a 6 x 6 data field inside a one-cell black border); printed tags add a
white border around it. Tag frame: origin at the centre of the black square, x right, y up, z out of the printed face.
The caller passes the set of fiducials (the package knows no scene).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wbc.errors import ConfigError

#: Number of tags in the AprilTag 36h11 family: valid ids are 0 .. TAG36H11_COUNT - 1.
TAG36H11_COUNT = 587
#: Cells across the black square of a 36h11 tag (data field plus the black border).
BLACK_CELLS = 8


def check_tag_id(tag_id) -> int:
    """``tag_id`` as an int in 0..586 (the 36h11 family), or :class:`ConfigError`."""
    if isinstance(tag_id, bool) or not isinstance(tag_id, int | np.integer):
        raise ConfigError(f"tag id must be an integer in 0..{TAG36H11_COUNT - 1} (AprilTag 36h11); got {tag_id!r}")
    if not 0 <= int(tag_id) < TAG36H11_COUNT:
        raise ConfigError(f"unknown tag id {int(tag_id)}: AprilTag 36h11 has ids 0..{TAG36H11_COUNT - 1}")
    return int(tag_id)


@dataclass(frozen=True)
class Fiducial:
    """One tag to look for: a ``name`` (used in readings), its 36h11 ``tag_id`` and ``black_size`` [m], the edge of
    its black square (not of the printed white border)."""

    name: str
    tag_id: int
    black_size: float

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ConfigError(f"a fiducial's name must be a non-empty string; got {self.name!r}")
        object.__setattr__(self, "tag_id", check_tag_id(self.tag_id))
        try:
            size = float(self.black_size)
        except (TypeError, ValueError):
            raise ConfigError(f"fiducial {self.name!r}: black_size must be a number [m]; got {self.black_size!r}") \
                from None
        if not math.isfinite(size) or size <= 0.0:
            raise ConfigError(f"fiducial {self.name!r}: black_size must be a finite positive length [m]; "
                              f"got {self.black_size!r}")
        object.__setattr__(self, "black_size", size)

    @property
    def cell_size(self) -> float:
        """Edge of one tag cell [m]: black_size / 8."""
        return self.black_size / BLACK_CELLS

    def corners(self) -> np.ndarray:
        """(4, 3) corners of the black square in the tag frame [m], OpenCV order seen from the front (TL, TR, BR,
        BL): (-s, s, 0), (s, s, 0), (s, -s, 0), (-s, -s, 0) with s = black_size / 2. A new array on each call."""
        s = self.black_size / 2.0
        return np.array([[-s, s, 0.0], [s, s, 0.0], [s, -s, 0.0], [-s, -s, 0.0]])
