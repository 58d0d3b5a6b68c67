"""Stereo triangulation of matched image points into the left camera frame, with the reprojection error."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from wbc.perception.calibration import StereoCalibration
from wbc.perception.errors import PerceptionError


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


def project_px(calibration: StereoCalibration, points: np.ndarray, camera: int) -> np.ndarray:
    """(..., 2) pixels of (..., 3) points of the left camera frame [m] in the left (``camera`` 0) or right (1) image,
    through the distortion model: what ``cv2.projectPoints`` returns (it ignores K's skew, and so does this).
    Without distortion the pinhole model is evaluated here directly (u = fx x / z + cx, v = fy y / z + cy, z = 0
    counting as 1 as OpenCV counts it), several times faster than the OpenCV call for a few points."""
    cal = calibration
    T_rl = cal.T_rl
    if cal.distorted[camera]:
        K, dist = (cal.K_left, cal.dist_left) if camera == 0 else (cal.K_right, cal.dist_right)
        if camera == 0:
            rvec, tvec = np.zeros(3), np.zeros(3)
        else:
            rvec, tvec = cv2.Rodrigues(T_rl[:3, :3])[0], T_rl[:3, 3]
        flat = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        return cv2.projectPoints(flat, rvec, tvec, K, dist)[0].reshape(*points.shape[:-1], 2)
    p = points if camera == 0 else points @ cal.R_rl_T + cal.t_rl
    z = p[..., 2:3]
    if not z.all():
        z = np.where(z != 0.0, z, 1.0)
    f, c = cal.focal_centre[camera]
    return p[..., :2] / z * f + c


def triangulate(calibration: StereoCalibration, pts_left, pts_right) -> Triangulation:
    """Points seen at ``pts_left`` (N, 2) in the left image and ``pts_right`` (N, 2) in the right [px, distorted, as
    detected] -> :class:`Triangulation` in the left camera frame.

    Undistorts both (P = K), then ``cv2.triangulatePoints(P_left, P_right, ...)`` (linear DLT) with P_left =
    K_l [I | 0], P_right = K_r [R | t], [R | t] = inv(T_left_right); X = (x, y, z, w) / w. Reprojection through
    the distortion model (:func:`project_px`). A point at or behind a camera is returned as it is: check z.
    """
    pl = _points(pts_left, "pts_left")
    pr = _points(pts_right, "pts_right")
    if pl.shape != pr.shape:
        raise PerceptionError(f"pts_left and pts_right must match point for point; got {pl.shape} and {pr.shape}")
    return triangulate_checked(calibration, pl, pr)


def triangulate_checked(cal: StereoCalibration, pl: np.ndarray, pr: np.ndarray) -> Triangulation:
    """:func:`triangulate` of already-validated (N, 2) float64 finite point arrays of equal shape (no checks)."""
    return triangulate_with_depths(cal, pl, pr)[0]


def triangulate_with_depths(cal: StereoCalibration, pl: np.ndarray, pr: np.ndarray
                            ) -> tuple[Triangulation, float, tuple[np.ndarray, np.ndarray]]:
    """(:func:`triangulate_checked`, its ``rms_px``, ((N,) depths of the points in the left camera, in the right)
    [m]): what the pipeline needs of one tag, computed once."""
    ul = undistort_px(pl, cal.K_left, cal.dist_left) if cal.distorted[0] else pl
    ur = undistort_px(pr, cal.K_right, cal.dist_right) if cal.distorted[1] else pr
    X = cv2.triangulatePoints(cal.P_left, cal.P_right, ul.T, ur.T)
    pts = (X[:3] / X[3]).T
    uv, depth = project_both(cal, pts)
    d0, d1 = uv[0] - pl, uv[1] - pr
    el, er = np.sqrt(np.einsum("ni,ni->n", d0, d0)), np.sqrt(np.einsum("ni,ni->n", d1, d1))
    rms = math.sqrt((float(np.dot(el, el)) + float(np.dot(er, er))) / (2 * el.size))
    return Triangulation(points=pts, error_left_px=el, error_right_px=er), rms, depth


def project_both(cal: StereoCalibration, points: np.ndarray) -> tuple[tuple[np.ndarray, np.ndarray],
                                                                    tuple[np.ndarray, np.ndarray]]:
    """(((..., 2) pixels in the left image, in the right), ((...) depths in the left camera, in the right [m])) of
    (..., 3) points of the left camera frame [m]: :func:`project_px` for both cameras in one pass."""
    right = points @ cal.R_rl_T + cal.t_rl
    if cal.distorted[0] or cal.distorted[1]:
        return (project_px(cal, points, 0), project_px(cal, points, 1)), (points[..., 2], right[..., 2])
    zl, zr = points[..., 2:3], right[..., 2:3]
    if not (zl.all() and zr.all()):
        zl, zr = np.where(zl != 0.0, zl, 1.0), np.where(zr != 0.0, zr, 1.0)
    (fl, cl), (fr, cr) = cal.focal_centre
    return ((points[..., :2] / zl * fl + cl, right[..., :2] / zr * fr + cr), (points[..., 2], right[..., 2]))
