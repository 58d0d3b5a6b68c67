"""Stereo pair + calibration -> tag poses: :class:`StereoTagPipeline` (detect, triangulate, fit, relate)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from wbc.errors import ConfigError
from wbc.geometry.validation import finite
from wbc.perception.calibration import StereoCalibration
from wbc.perception.detection import TagDetector, check_image
from wbc.perception.errors import PerceptionError
from wbc.perception.pose_fit import POSE_METHODS, fit_tag_pose
from wbc.perception.reading import StereoReading, TagObservation
from wbc.perception.tags import Fiducial, check_tag_id
from wbc.perception.triangulation import triangulate_with_depths


class StereoTagPipeline:
    """Measures the poses of ``fiducials`` in the left camera frame from a stereo pair, and the wrist tag's pose in
    the board tag's frame.

    Args:
        calibration: the pair's :class:`StereoCalibration`.
        fiducials: the tags to look for (unique names, unique 36h11 ids 0..586).
        board, wrist: names of the board and the wrist fiducials (for ``T_board_wrist``); None for none.
        detector: a :class:`TagDetector` covering the fiducials' ids; default: one with the default refinement
            and the calibration's image size.
        pose_method: one of :data:`wbc.perception.pose_fit.POSE_METHODS` ("stereo-pnp": stereo position, PnP
            orientation; "stereo": Kabsch fit of the triangulated corners).
        max_reprojection_px: a tag seen by both cameras whose triangulation reprojects worse than this (RMS [px]),
            or lies behind a camera, gets no pose (a mismatched or mis-calibrated pair, not a measurement).

    The pipeline keeps no state between readings: every reading comes from the images (or corners) it is given.
    """

    def __init__(self, calibration: StereoCalibration, fiducials: Iterable[Fiducial], board: str | None = "board",
                 wrist: str | None = "wrist", detector: TagDetector | None = None, pose_method: str = "stereo-pnp",
                 max_reprojection_px: float = 3.0) -> None:
        if not isinstance(calibration, StereoCalibration):
            raise ConfigError(f"calibration must be a StereoCalibration; got {type(calibration).__name__}")
        fids = tuple(fiducials)
        if not fids:
            raise ConfigError("fiducials must hold at least one Fiducial")
        for f in fids:
            if not isinstance(f, Fiducial):
                raise ConfigError(f"fiducials must be Fiducial objects; got {type(f).__name__}")
            check_tag_id(f.tag_id)
        names = [f.name for f in fids]
        ids = [f.tag_id for f in fids]
        if len(set(names)) != len(names):
            raise ConfigError(f"fiducial names must be unique; got {names}")
        if len(set(ids)) != len(ids):
            raise ConfigError(f"fiducial tag ids must be unique; got {ids}")
        for role, name in (("board", board), ("wrist", wrist)):
            if name is not None and name not in names:
                raise ConfigError(f"{role}={name!r} is not a fiducial name; valid: {', '.join(names)} (or None)")
        if board is not None and board == wrist:
            raise ConfigError(f"board and wrist must be different fiducials; both are {board!r}")
        if detector is None:
            detector = TagDetector(ids, image_size=calibration.image_size)
        elif not isinstance(detector, TagDetector):
            raise ConfigError(f"detector must be a TagDetector; got {type(detector).__name__}")
        elif not set(ids) <= set(detector.tag_ids):
            raise ConfigError(f"the detector looks for ids {list(detector.tag_ids)} but the fiducials need {ids}")
        if pose_method not in POSE_METHODS:
            raise ConfigError(f"unknown pose_method {pose_method!r}; valid: {', '.join(POSE_METHODS)}")
        if not (isinstance(max_reprojection_px, int | float) and max_reprojection_px > 0.0):
            raise ConfigError(f"max_reprojection_px must be a positive number [px]; got {max_reprojection_px!r}")
        self.calibration = calibration
        self.fiducials = fids
        self.board = board
        self.wrist = wrist
        self.detector = detector
        self.pose_method = pose_method
        self.max_reprojection_px = float(max_reprojection_px)

    def process(self, left: np.ndarray, right: np.ndarray, stamp: float,
                hint: StereoReading | None = None, search_missing: bool = True) -> StereoReading:
        """Detect the tags in the ``left`` and ``right`` images (uint8 (H, W) or (H, W, 3) RGB of the calibration's
        size) taken at ``stamp`` [s] and return the :class:`StereoReading`.

        ``hint``: an earlier reading whose corners bound the search: each image is searched in windows around the
        tags the hint saw in it (and in full if a window misses its tag); an image in which the hint saw no tag is
        searched in full. ``search_missing``: an image in which the hint missed some fiducial is searched in full, so
        that tag is found when it comes back (True, the default), or only in the windows of the tags it saw (False:
        a tag that comes into view is not looked for; a tracker passes True now and then). The hint only speeds the
        search up: no pose or corner of it is carried into the new reading.
        """
        size = self.calibration.image_size
        check_image(left, size, "left image")
        check_image(right, size, "right image")
        hl = hr = None
        if hint is not None:
            if not isinstance(hint, StereoReading):
                raise PerceptionError(f"hint must be a StereoReading or None; got {type(hint).__name__}")
            hl = _windows_of(hint, "corners_left", bool(search_missing))
            hr = _windows_of(hint, "corners_right", bool(search_missing))
        cal = self.calibration
        corners_left = self.detector.detect(left, hl, (cal.K_left, cal.dist_left))
        corners_right = self.detector.detect(right, hr, (cal.K_right, cal.dist_right))
        return self.process_corners(corners_left, corners_right, stamp)

    def process_corners(self, corners_left: Mapping[int, np.ndarray], corners_right: Mapping[int, np.ndarray],
                        stamp: float) -> StereoReading:
        """The reading from already-detected corners: {tag id: (4, 2) [px], OpenCV order} per image (ids not among
        the fiducials are ignored), e.g. projected noisy corners in a fast projection mode."""
        t = finite("stamp [s]", stamp, PerceptionError)
        cl = _checked_corners(corners_left, "corners_left")
        cr = _checked_corners(corners_right, "corners_right")
        tags = {f.name: self._observe(f, cl.get(f.tag_id), cr.get(f.tag_id)) for f in self.fiducials}
        return StereoReading(stamp=t, tags=tags, board=self.board, wrist=self.wrist)

    def _observe(self, fiducial: Fiducial, c_left: np.ndarray | None, c_right: np.ndarray | None) -> TagObservation:
        if c_left is None or c_right is None:
            return TagObservation(fiducial.name, fiducial.tag_id, corners_left=c_left, corners_right=c_right)
        cal = self.calibration
        tri, rms, depth = triangulate_with_depths(cal, c_left, c_right)
        obs = {"corners_left": c_left, "corners_right": c_right, "points_left": tri.points,
               "reprojection_error_px": rms}
        if (depth[0] <= 0.0).any() or (depth[1] <= 0.0).any():
            note = "triangulated behind a camera"
        elif rms > self.max_reprojection_px:
            note = (f"stereo reprojection error {rms:.1f} px > {self.max_reprojection_px:g} px "
                    f"(mismatched corners or calibration)")
        else:
            T = fit_tag_pose(cal, fiducial, tri.points, c_left, c_right, self.pose_method)
            note = "" if T is not None else "no PnP solution"
            return TagObservation(fiducial.name, fiducial.tag_id, T_left_tag=T, note=note, **obs)
        return TagObservation(fiducial.name, fiducial.tag_id, note=note, **obs)

    def __repr__(self) -> str:
        tags = ", ".join(f"{f.name}:{f.tag_id}" for f in self.fiducials)
        return f"StereoTagPipeline([{tags}], board={self.board!r}, wrist={self.wrist!r}, {self.detector!r})"


def _windows_of(hint: StereoReading, side: str, search_missing: bool) -> dict[int, np.ndarray] | None:
    """The detector's ``roi_hint`` for one image ({tag id: corners} of the tags the hint saw there, ``side`` the
    observation's corners attribute), or None (search the whole image) when it saw none there, or missed one and
    ``search_missing``."""
    seen = {o.tag_id: c for o in hint.tags.values() if (c := getattr(o, side)) is not None}
    if not seen or (search_missing and len(seen) < len(hint.tags)):
        return None
    return seen


def _checked_corners(corners: Mapping[int, np.ndarray], name: str) -> dict[int, np.ndarray]:
    if not isinstance(corners, Mapping):
        raise PerceptionError(f"{name} must be a mapping {{tag id: (4, 2) corners}}; got {type(corners).__name__}")
    out = {}
    for tag_id, c in corners.items():
        q = np.asarray(c, dtype=np.float64)
        if q.shape != (4, 2) or not np.isfinite(q).all():
            raise PerceptionError(f"{name}[{tag_id}] must be (4, 2) finite corners [px]; got shape {q.shape}")
        out[int(tag_id)] = q
    return out
