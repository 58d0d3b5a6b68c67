"""Stereo triangulation of matched image points into the left camera frame, with the reprojection error."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .calibration import StereoCalibration
from .errors import PerceptionError


@dataclass(frozen=True)
class Triangulation:
    """Triangulated points and how well they explain the two images.

    ``points``: (N, 3) in the left camera frame [m]; ``error_left_px``, ``error_right_px``: (N,) distance between
    each measured pixel and the reprojection of its point (through the distortion model) [px].
    """

    points: np.ndarray
    error_left_px: np.ndarray
    error_right_px: np.ndarray

    @property
    def rms_px(self) -> float:
        """RMS of all 2N reprojection distances [px]: sqrt(mean(e_l^2 ++ e_r^2))."""
        e = np.concatenate([self.error_left_px, self.error_right_px])
        return float(np.sqrt(np.mean(e * e)))


def _points(pts, name: str) -> np.ndarray:
    try:
        p = np.asarray(pts, dtype=np.float64)
    except (TypeError, ValueError):
        raise PerceptionError(f"{name} must be an (N, 2) array of pixel coordinates; got {pts!r}") from None
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] == 0:
        raise PerceptionError(f"{name} must be an (N, 2) array of pixel coordinates, N >= 1; got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise PerceptionError(f"{name} must be finite")
    return p


#: Iterations of cv2.undistortPoints: until the reprojection moves less than 1e-6 px, at most 50 (OpenCV's default
#: of 5 fixed iterations leaves 0.1 mm-size errors towards the image corners with k1 = -0.2).
UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 50, 1e-6)


def undistort_px(pts: np.ndarray, K: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """(N, 2) pixels as an ideal pinhole camera K would see them: ``cv2.undistortPoints(pts, K, dist, P=K)``
    (iterated to convergence). Without distortion the points come back unchanged."""
    if not np.any(dist):
        return pts
    return cv2.undistortPoints(pts.reshape(-1, 1, 2), K, dist, P=K, criteria=UNDISTORT_CRITERIA).reshape(-1, 2)


def triangulate(calibration: StereoCalibration, pts_left, pts_right) -> Triangulation:
    """Points seen at ``pts_left`` (N, 2) in the left image and ``pts_right`` (N, 2) in the right [px, distorted, as
    detected] -> :class:`Triangulation` in the left camera frame.

    Undistorts both (P = K), then ``cv2.triangulatePoints(P_left, P_right, ...)`` (linear DLT) with P_left =
    K_l [I | 0], P_right = K_r [R | t], [R | t] = inv(T_left_right); X = (x, y, z, w) / w. Reprojection through
    ``cv2.projectPoints`` with the distortion. A point at or behind a camera is returned as it is: check z.
    """
    pl = _points(pts_left, "pts_left")
    pr = _points(pts_right, "pts_right")
    if pl.shape != pr.shape:
        raise PerceptionError(f"pts_left and pts_right must match point for point; got {pl.shape} and {pr.shape}")
    cal = calibration
    ul = undistort_px(pl, cal.K_left, cal.dist_left)
    ur = undistort_px(pr, cal.K_right, cal.dist_right)
    X = cv2.triangulatePoints(cal.P_left, cal.P_right, ul.T, ur.T)
    pts = (X[:3] / X[3]).T
    T_rl = cal.T_right_left
    rl = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cal.K_left, cal.dist_left)[0].reshape(-1, 2)
    rvec = cv2.Rodrigues(T_rl[:3, :3])[0]
    rr = cv2.projectPoints(pts, rvec, T_rl[:3, 3], cal.K_right, cal.dist_right)[0].reshape(-1, 2)
    return Triangulation(points=pts, error_left_px=np.linalg.norm(rl - pl, axis=1),
                         error_right_px=np.linalg.norm(rr - pr, axis=1))
