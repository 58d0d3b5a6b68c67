"""A tag's pose from one camera alone: the tag's known size makes the four corners of one image enough.

Stereo is the pipeline's way to a pose (:func:`wbc.perception.fit_tag_pose`); when only one camera sees a tag (the
other hidden, or the tag too small and oblique for both to detect it in the same frame), ``cv2.solvePnPGeneric`` with
``SOLVEPNP_IPPE_SQUARE`` on that camera's corners still gives the tag's pose, its depth from the tag's size in the
image. A planar square seen in one image has two candidate poses (a flip about the line of sight: a tag turned
theta one way or the other about its vertical); both are returned, best reprojection first, for the caller to choose
with what else it knows (several readings agree on one of them). Poses are given in the left camera's frame for either
camera (through the calibration's ``T_left_right``), like the stereo pipeline's.

Measured on the projection mode's corners (a board tag 2.1-2.7 m away and 50-60 deg off its normal, 43-53 px tall in
the image, 10 one-camera readings in two line trials): position within 10-50 mm of the truth, the better-reprojecting
candidate's orientation within 0.2-1.9 deg in 9 of 10 readings (the other candidate 116-122 deg off; in the tenth the
two reprojected within 0.05 px of each other and the wrong one came first).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from wbc.errors import ConfigError
from wbc.perception._rigid import frozen, rigid
from wbc.perception.calibration import StereoCalibration
from wbc.perception.pose_fit import _model_corners
from wbc.perception.tags import Fiducial

#: the cameras a one-camera pose can come from
CAMERAS = ("left", "right")


@dataclass(frozen=True)
class MonocularPose:
    """One candidate: ``T_left_tag`` (4, 4) [m] the tag's pose in the left camera frame, ``error_px`` the RMS distance
    between the detected corners and the candidate's reprojected ones [px], ``camera`` the camera it came from."""

    T_left_tag: np.ndarray
    error_px: float
    camera: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "T_left_tag", frozen(self.T_left_tag))
        object.__setattr__(self, "error_px", float(self.error_px))


def monocular_tag_poses(calibration: StereoCalibration, fiducial: Fiducial, corners, camera: str = "left"
                        ) -> list[MonocularPose]:
    """The candidate poses (module docstring) of ``fiducial`` from its (4, 2) corners [px] (OpenCV order TL, TR, BR,
    BL) in ``camera``'s image ("left" or "right"), best reprojection first; empty when PnP finds none.
    :class:`ConfigError` on a bad camera name, corners of the wrong shape or not finite."""
    if camera not in CAMERAS:
        raise ConfigError(f"camera must be one of {', '.join(CAMERAS)}; got {camera!r}")
    if not isinstance(calibration, StereoCalibration):
        raise ConfigError(f"calibration must be a StereoCalibration; got {type(calibration).__name__}")
    if not isinstance(fiducial, Fiducial):
        raise ConfigError(f"fiducial must be a Fiducial; got {type(fiducial).__name__}")
    c = np.asarray(corners, dtype=np.float64)
    if c.shape != (4, 2) or not np.all(np.isfinite(c)):
        raise ConfigError(f"corners must be a finite (4, 2) array [px]; got shape {c.shape}")
    K, dist = (calibration.K_left, calibration.dist_left) if camera == "left" else (calibration.K_right,
                                                                                    calibration.dist_right)
    model = _model_corners(fiducial.black_size)
    n, rvecs, tvecs, errs = cv2.solvePnPGeneric(model, np.ascontiguousarray(c).reshape(4, 1, 2), K, dist,
                                                flags=cv2.SOLVEPNP_IPPE_SQUARE)
    out = []
    for k in range(int(n)):
        T_cam_tag = rigid(cv2.Rodrigues(rvecs[k])[0], np.asarray(tvecs[k], dtype=np.float64).ravel())
        T = T_cam_tag if camera == "left" else calibration.T_left_right @ T_cam_tag
        out.append(MonocularPose(T, float(np.asarray(errs).ravel()[k]), camera))
    return sorted(out, key=lambda p: p.error_px)


__all__ = ["CAMERAS", "MonocularPose", "monocular_tag_poses"]
