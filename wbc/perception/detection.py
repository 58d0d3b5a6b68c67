"""Finding AprilTag 36h11 corners in one image: :class:`TagDetector` over OpenCV's ``cv2.aruco.ArucoDetector``.

The detector finds each tag's quad; the corners are then refined by one of :data:`REFINEMENTS`. The default,
"edges", fits a line to each whole edge of the black square and intersects them, which blur does not pull inward
(``cv2.cornerSubPix`` is pulled inward by a blurred corner). A windowed search (``roi_hint``: last frame's corners)
looks only around the hinted tags, and falls back to the full image when a hinted tag is not found there.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import cv2
import numpy as np

from wbc.errors import ConfigError
from wbc.geometry.validation import nonnegative
from wbc.perception._quad import quad_area_px, quad_side_px
from wbc.perception.corner_refinement import refine_edge_lines, refine_subpix_adaptive
from wbc.perception.errors import PerceptionError
from wbc.perception.tags import check_tag_id

#: Corner refinement options of :class:`TagDetector` (the first is the default).
REFINEMENTS = ("edges", "subpix-adaptive", "none", "aruco-subpix", "apriltag")

_ARUCO_REFINE = {"edges": cv2.aruco.CORNER_REFINE_NONE, "subpix-adaptive": cv2.aruco.CORNER_REFINE_NONE,
                 "none": cv2.aruco.CORNER_REFINE_NONE, "aruco-subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
                 "apriltag": cv2.aruco.CORNER_REFINE_APRILTAG}
#: What OpenCV's CORNER_REFINE_APRILTAG adds to each corner coordinate [px] (the AprilTag library puts pixel centres
#: at +0.5); "apriltag" refinement subtracts it.
APRILTAG_OFFSET_PX = 0.5


def check_image(image, image_size: tuple[int, int] | None = None, name: str = "image") -> np.ndarray:
    """``image`` unchanged after checking it is a uint8 (H, W) grey or (H, W, 3) RGB array, of ``image_size`` =
    (W, H) [px] when given; otherwise :class:`PerceptionError` naming what is wrong."""
    if not isinstance(image, np.ndarray):
        raise PerceptionError(f"{name} must be a numpy array (H, W) or (H, W, 3) of uint8; got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise PerceptionError(f"{name} must have dtype uint8 (grey levels 0..255); got {image.dtype}")
    if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)):
        raise PerceptionError(f"{name} must be (H, W) grey or (H, W, 3) RGB; got shape {image.shape}")
    if image_size is not None and (image.shape[1], image.shape[0]) != tuple(image_size):
        raise PerceptionError(f"{name} is {image.shape[1]} x {image.shape[0]} px but the calibration is "
                              f"{image_size[0]} x {image_size[1]} px (width x height)")
    return image


def _gray(image: np.ndarray) -> np.ndarray:
    """(H, W) uint8 grey of a checked image: itself if grey, else the RGB luma (OpenCV's RGB2GRAY)."""
    if image.ndim == 2:
        return np.ascontiguousarray(image)
    return cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2GRAY)


class TagDetector:
    """Detects the 36h11 tags ``tag_ids`` in an image and returns their black-square corners.

    Args:
        tag_ids: the ids to report (0..586); other tags in view are ignored.
        refinement: one of :data:`REFINEMENTS`: "edges" (default: a line fitted to each edge, corners where they
            meet: :func:`~wbc.perception.corner_refinement.refine_edge_lines`), "subpix-adaptive"
            (``cv2.cornerSubPix`` with a half-window w = clip(round(0.6 cell), 3, 5) [px], cell = mean edge / 8, so
            it shrinks with the tag's apparent size), "none" (the detector's polygon corners), "aruco-subpix"
            (ArucoDetector's own cornerSubPix, window relative to the cell), "apriltag" (ArucoDetector's AprilTag
            quad fit, less its +0.5 px offset; about 20x slower than the others on a full image).
        image_size: (W, H) [px]; when given every image must have that size.
        roi_margin: windowed search (``detect(..., roi_hint=...)``) grows each hinted tag's bounding box by
            roi_margin x its apparent edge + ``roi_pad_px`` on every side.
        roi_pad_px: fixed part of that margin [px].

    ``last_search`` tells how the last :meth:`detect` searched: "full", "window" or "window+full" (the window missed
    a hinted tag and the full image was searched). It is a diagnostic only: results never depend on earlier calls.
    """

    def __init__(self, tag_ids: Iterable[int], refinement: str = "edges",
                 image_size: tuple[int, int] | None = None, roi_margin: float = 1.0, roi_pad_px: int = 16) -> None:
        try:
            ids = tuple(check_tag_id(i) for i in tag_ids)
        except TypeError:
            raise ConfigError(f"tag_ids must be an iterable of ints in 0..586; got {tag_ids!r}") from None
        if not ids:
            raise ConfigError("tag_ids must name at least one tag id")
        if len(set(ids)) != len(ids):
            raise ConfigError(f"tag_ids must not repeat an id; got {list(ids)}")
        if refinement not in REFINEMENTS:
            raise ConfigError(f"unknown refinement {refinement!r}; valid: {', '.join(REFINEMENTS)}")
        roi_margin = nonnegative("roi_margin", roi_margin)
        if not (isinstance(roi_pad_px, int) and roi_pad_px >= 0):
            raise ConfigError(f"roi_pad_px must be a non-negative int [px]; got {roi_pad_px!r}")
        if image_size is not None:
            try:
                w, h = image_size
                ok = int(w) == w and int(h) == h and w > 0 and h > 0
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise ConfigError(f"image_size must be (width, height) positive integers [px]; got {image_size!r}")
            image_size = (int(w), int(h))
        self.tag_ids = ids
        self.refinement = refinement
        self.image_size = image_size
        self.roi_margin = float(roi_margin)
        self.roi_pad_px = roi_pad_px
        self.last_search = "none"
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = _ARUCO_REFINE[refinement]
        dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
        self._detector = cv2.aruco.ArucoDetector(dictionary, params)
        self._params = params
        # the detector's smallest candidate perimeter is a fraction of the searched image's larger side: a window is
        # searched with the fraction that gives the whole image's smallest perimeter in pixels (else a small window
        # would weigh every speck of noise as a candidate: slower, and not what the whole image finds)
        self._perimeter_rate = float(params.minMarkerPerimeterRate)
        self._rate_in_use = self._perimeter_rate
        self._wanted = frozenset(ids)

    # ------------------------------------------------------------------ detection
    def detect(self, image: np.ndarray, roi_hint: Mapping[int, np.ndarray | None] | None = None,
               camera: tuple[np.ndarray, np.ndarray] | None = None) -> dict[int, np.ndarray]:
        """{tag id: (4, 2) float64 corners [px]} of the requested tags seen in ``image``, OpenCV order (TL, TR, BR,
        BL of the black square seen from the front).

        ``image``: uint8 (H, W) grey or (H, W, 3) RGB. ``roi_hint``: {tag id: (4, 2) corners where it was last
        seen} (None values are skipped): only windows around those are searched, and if any hinted tag is missing
        from its window the whole image is searched instead. Tags not hinted are then not looked for: pass no hint
        now and then to pick up tags that came into view. ``camera`` = (K, dist) of the camera that took the image
        lets "edges" refinement fit its lines in undistorted coordinates. A tag id found twice keeps its larger
        quadrilateral.
        """
        check_image(image, self.image_size)
        if camera is not None:
            camera = _checked_camera(camera)
        boxes = self._windows(roi_hint, image.shape[1], image.shape[0]) if roi_hint else []
        if boxes:
            found: dict[int, np.ndarray] = {}
            for x0, y0, x1, y1 in boxes:
                crop = _gray(np.ascontiguousarray(image[y0:y1, x0:x1]))
                for tag_id, c in self._detect_gray(crop, camera, (x0, y0), max(image.shape[:2])).items():
                    _keep_larger(found, tag_id, c)
            hinted = {i for i, c in roi_hint.items() if c is not None and i in self._wanted}
            if hinted <= found.keys():
                self.last_search = "window"
                return found
            self.last_search = "window+full"
        else:
            self.last_search = "full"
        return self._detect_gray(_gray(image), camera)

    def _detect_gray(self, gray: np.ndarray, camera: tuple[np.ndarray, np.ndarray] | None = None,
                     origin: tuple[int, int] = (0, 0), full_side: int | None = None) -> dict[int, np.ndarray]:
        """Detect and refine in ``gray``, a window of the image whose top-left pixel is ``origin`` (x0, y0) [px] and
        whose larger side is ``full_side`` [px] (None: ``gray`` is the whole image); the corners returned are in
        full-image pixels."""
        rate = self._perimeter_rate * (1.0 if full_side is None else full_side / max(gray.shape))
        if rate != self._rate_in_use:
            self._params.minMarkerPerimeterRate = rate
            self._detector.setDetectorParameters(self._params)
            self._rate_in_use = rate
        corners, ids, _ = self._detector.detectMarkers(gray)
        out: dict[int, np.ndarray] = {}
        if ids is None:
            return out
        for c, i in zip(corners, ids.ravel(), strict=True):
            if int(i) in self._wanted:
                _keep_larger(out, int(i), c.reshape(4, 2).astype(np.float64))
        if self.refinement == "edges" and camera is not None and origin != (0, 0):
            K = np.array(camera[0], dtype=np.float64)
            K[:2, 2] -= origin                      # the window's own pixel frame
            camera = (K, camera[1])
        for tag_id, c in out.items():
            if self.refinement == "edges":
                c = refine_edge_lines(gray, c, camera)
            elif self.refinement == "subpix-adaptive":
                c = refine_subpix_adaptive(gray, c)
            elif self.refinement == "apriltag":
                c = c - APRILTAG_OFFSET_PX
            out[tag_id] = c + origin
        return out

    def _windows(self, roi_hint: Mapping[int, np.ndarray | None], width: int, height: int
                 ) -> list[tuple[int, int, int, int]]:
        """Search windows (x0, y0, x1, y1) [px, end exclusive] around the hinted tags, overlapping ones merged."""
        boxes = []
        for tag_id, c in roi_hint.items():
            if c is None or tag_id not in self._wanted:
                continue
            q = np.asarray(c, dtype=np.float64)
            if q.shape != (4, 2) or not np.all(np.isfinite(q)):
                raise PerceptionError(f"roi_hint[{tag_id}] must be (4, 2) finite corners [px]; got shape {q.shape}")
            m = self.roi_margin * quad_side_px(q) + self.roi_pad_px
            lo = np.floor(q.min(axis=0) - m).astype(int)
            hi = np.ceil(q.max(axis=0) + m).astype(int) + 1
            box = [max(lo[0], 0), max(lo[1], 0), min(hi[0], width), min(hi[1], height)]
            if box[2] > box[0] and box[3] > box[1]:
                boxes.append(box)
        merged = True
        while merged and len(boxes) > 1:
            merged = False
            for a in range(len(boxes)):
                for b in range(a + 1, len(boxes)):
                    A, B = boxes[a], boxes[b]
                    if A[0] < B[2] and B[0] < A[2] and A[1] < B[3] and B[1] < A[3]:
                        boxes[a] = [min(A[0], B[0]), min(A[1], B[1]), max(A[2], B[2]), max(A[3], B[3])]
                        del boxes[b]
                        merged = True
                        break
                if merged:
                    break
        return [tuple(int(v) for v in b) for b in boxes]

    def __repr__(self) -> str:
        return f"TagDetector(tag_ids={list(self.tag_ids)}, refinement={self.refinement!r})"


def _keep_larger(out: dict[int, np.ndarray], tag_id: int, c: np.ndarray) -> None:
    if tag_id not in out or quad_area_px(c) > quad_area_px(out[tag_id]):
        out[tag_id] = c


def _checked_camera(camera) -> tuple[np.ndarray, np.ndarray]:
    try:
        K, dist = camera
        K = np.asarray(K, dtype=np.float64)
        dist = np.asarray(dist, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise PerceptionError(f"camera must be (K (3, 3), distortion coefficients); got {camera!r}") from None
    if K.shape != (3, 3) or not (np.all(np.isfinite(K)) and np.all(np.isfinite(dist))):
        raise PerceptionError(f"camera must be (K (3, 3), distortion coefficients), finite; got K of shape {K.shape}")
    return K, dist
