"""The viewer's camera panel: the stereo pair's images with the detected tags drawn on them, made small for a web page.

Given images only (no MuJoCo, no simulation): :func:`annotate` draws tag quadrilaterals on a copy of an RGB image;
:class:`StereoPanel` detects the tags in both full-resolution images (:class:`wbc.perception.TagDetector`), draws
them and downsizes the result. Measured on two 1024 x 768 renders of the scene with the board tag in view (2 shared
cores): :meth:`StereoPanel.process` 47-53 ms median, of which detection is about 22 ms per image, drawing 0.25 ms and
resizing 0.15 ms. OpenCV's worker threads compete with a simulation thread for the cores (4-8 ms gaps between its
steps on 2 cores); ``cv2.setNumThreads(1)`` (process-wide, the application's choice) removed them for 10 % more time.
"""

from __future__ import annotations

import colorsys
from collections.abc import Iterable, Mapping

import cv2
import numpy as np

from wbc.errors import ConfigError
from wbc.perception import TagDetector, check_image

#: fractional bits of the pixel coordinates handed to OpenCV's drawing (sub-pixel placement of the lines)
_SHIFT = 4
_ONE = 1 << _SHIFT


def tag_colour(tag_id: int) -> tuple[int, int, int]:
    """A bright RGB colour of tag ``tag_id``, the same for each id, neighbouring ids far apart in hue."""
    hue = (int(tag_id) * 0.618033988749895 + 0.33) % 1.0
    r, g, b = colorsys.hsv_to_rgb(hue, 0.9, 1.0)
    return int(round(255 * r)), int(round(255 * g)), int(round(255 * b))


def annotate(image: np.ndarray, corners: Mapping[int, np.ndarray], labels: Mapping[int, str] | None = None,
             thickness: int | None = None) -> np.ndarray:
    """A copy of ``image`` with each tag's quadrilateral drawn on it.

    ``image`` uint8 (H, W, 3) RGB (or (H, W) grey, drawn on in RGB); ``corners`` {tag id: (4, 2) corners [px]} in
    OpenCV's order (TL, TR, BR, BL, pixel centres at integers), as :meth:`TagDetector.detect` returns them;
    ``labels`` {tag id: text} written next to corner 0 (default ``f"id {k}"``); ``thickness`` of the lines [px]
    (default: about W / 340, at least 2, so that lines stay visible once the image is halved). Each tag gets its
    colour (:func:`tag_colour`): anti-aliased edges, a filled dot on corner 0, the label in that colour on a dark
    outline. Tags with non-finite corners are skipped; no tags: an unchanged copy. The input is not modified.
    """
    check_image(image)
    out = cv2.cvtColor(image, cv2.COLOR_GRAY2RGB) if image.ndim == 2 else image.copy()
    w = out.shape[1]
    t = max(2, int(round(w / 340))) if thickness is None else int(thickness)
    if t < 1:
        raise ConfigError(f"thickness must be at least 1 px; got {thickness!r}")
    font_scale = max(0.4, w / 1100)
    for tag_id, c in corners.items():
        c = np.asarray(c, dtype=float)
        if c.shape != (4, 2):
            raise ConfigError(f"corners of tag {tag_id} must be (4, 2) pixel coordinates; got shape {c.shape}")
        if not np.all(np.isfinite(c)):
            continue
        colour = tag_colour(tag_id)
        pts = np.round(c * _ONE).astype(np.int32)
        cv2.polylines(out, [pts.reshape(-1, 1, 2)], True, colour, t, cv2.LINE_AA, _SHIFT)
        cv2.circle(out, (int(pts[0, 0]), int(pts[0, 1])), (2 * t + 1) * _ONE, colour, -1, cv2.LINE_AA, _SHIFT)
        text = f"id {tag_id}" if labels is None or tag_id not in labels else str(labels[tag_id])
        # beyond corner 0, away from the quad's centre, kept inside the image
        (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, font_scale, t)
        u = c[0] - c.mean(axis=0)
        u /= max(float(np.hypot(*u)), 1e-9)
        centre = c[0] + u * (3 * t + 0.6 * max(tw, th))
        x = int(np.clip(centre[0] - tw / 2, 0, max(0, w - tw)))
        y = int(np.clip(centre[1] + th / 2, th, out.shape[0] - base))
        cv2.putText(out, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, font_scale, (0, 0, 0), t + 2, cv2.LINE_AA)
        cv2.putText(out, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, font_scale, colour, t, cv2.LINE_AA)
    return out


class StereoPanel:
    """Detect, draw and downsize a stereo pair for display.

    ``tag_ids`` the tags to look for (:class:`wbc.perception.TagDetector`, default corner refinement); ``labels``
    {tag id: text} for :func:`annotate`; ``width`` of the images returned [px] (height in proportion). One detector:
    call :meth:`process` from one thread at a time (e.g. the viewer's render thread).
    """

    def __init__(self, tag_ids: Iterable[int], labels: Mapping[int, str] | None = None, width: int = 512) -> None:
        if isinstance(width, bool) or not isinstance(width, int | np.integer) or width < 1:
            raise ConfigError(f"width must be a positive whole number of pixels; got {width!r}")
        self.detector = TagDetector(tag_ids)
        self.labels = dict(labels) if labels is not None else None
        self.width = int(width)
        #: (left, right) {tag id: (4, 2) corners [px] in the full-resolution images} of the last :meth:`process`
        self.last_corners: tuple[dict[int, np.ndarray], dict[int, np.ndarray]] = ({}, {})

    def process(self, left: np.ndarray, right: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, tuple[tuple[int, ...], tuple[int, ...]]]:
        """(left, right, (left ids, right ids)): both uint8 RGB images annotated at full resolution, then resized to
        :attr:`width` px wide (``cv2.INTER_AREA``), and the sorted ids of the tags detected in each (their corners
        in :attr:`last_corners`). Cost: about 50 ms for two 1024 x 768 images, nearly all of it detection."""
        found = []
        out = []
        for image in (left, right):
            corners = self.detector.detect(image)
            found.append(corners)
            out.append(self._shrink(annotate(image, corners, self.labels)))
        self.last_corners = (found[0], found[1])
        return out[0], out[1], (tuple(sorted(found[0])), tuple(sorted(found[1])))

    def _shrink(self, image: np.ndarray) -> np.ndarray:
        h, w = image.shape[:2]
        if w == self.width:
            return image
        size = (self.width, max(1, int(round(h * self.width / w))))
        return cv2.resize(image, size, interpolation=cv2.INTER_AREA)
