"""Fiducial tags of the scene: AprilTag 36h11 images (generated with OpenCV's aruco module) and their geometry.

A 36h11 tag is 8 x 8 cells: a 6 x 6 data field inside a one-cell black border. The scene's tags add a one-cell white
border (10 x 10 cells in all), so ``black_size`` is 8 cells and the printed square is 10 cells wide. The board tag's
black square is 12.7 cm (NOTES: that size reproduces the source's tag pixel areas against distance).

Corner convention (OpenCV's, for the black square seen from the front, image upright): top-left, top-right,
bottom-right, bottom-left. In a tag's own frame (x right, y up, z out of the printed face, origin at its centre)
those are (-s, s), (s, s), (s, -s), (-s, -s) with s = black_size / 2; :func:`tag_corners` returns them.
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass

import numpy as np

TAG_FAMILY = "tag36h11"
CELLS_BLACK = 8          # data field 6 x 6 plus the black border
CELLS_TOTAL = 10         # plus a one-cell white border


@dataclass(frozen=True)
class TagSpec:
    """One tag of the scene: its 36h11 ``tag_id``, ``black_size`` [m] (edge of the black square), the MuJoCo names of
    its geom and of the site at its centre (site axes = tag frame: x right, y up, z out of the face)."""

    name: str
    tag_id: int
    black_size: float

    @property
    def total_size(self) -> float:
        """Edge of the printed square including the white border [m]."""
        return self.black_size * CELLS_TOTAL / CELLS_BLACK

    @property
    def png_name(self) -> str:
        return f"tag36h11_{self.tag_id}.png"


BOARD_TAG = TagSpec("board_tag", 0, 0.127)
WRIST_TAG = TagSpec("wrist_tag", 1, 0.05)


def tag_image(tag_id: int, px_per_cell: int = 40) -> np.ndarray:
    """(10 c, 10 c) uint8 image of 36h11 tag ``tag_id`` with a one-cell white border (c = ``px_per_cell``)."""
    import cv2

    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    black = cv2.aruco.generateImageMarker(dictionary, int(tag_id), CELLS_BLACK * px_per_cell, borderBits=1)
    out = np.full((CELLS_TOTAL * px_per_cell,) * 2, 255, dtype=np.uint8)
    out[px_per_cell:-px_per_cell, px_per_cell:-px_per_cell] = black
    return out


def write_tag_png(tag_id: int, directory: str | pathlib.Path, px_per_cell: int = 40) -> pathlib.Path:
    """Write :func:`tag_image` as ``tag36h11_<id>.png`` into ``directory``; returns the path."""
    import cv2

    path = pathlib.Path(directory) / f"tag36h11_{int(tag_id)}.png"
    cv2.imwrite(str(path), tag_image(tag_id, px_per_cell))
    return path


def tag_corners(black_size: float) -> np.ndarray:
    """(4, 3) corners of the black square in the tag frame, OpenCV order (TL, TR, BR, BL seen from the front) [m]."""
    s = black_size / 2.0
    return np.array([[-s, s, 0.0], [s, s, 0.0], [s, -s, 0.0], [-s, -s, 0.0]])
