"""A tag's 6-DOF pose from its corners: a rigid (Kabsch) fit to the triangulated corners, and PnP orientation.

Stereo gives a good position, but the rotation of four triangulated corners is poor (each corner's depth noise tilts
the plane), while ``cv2.solvePnP`` with ``SOLVEPNP_IPPE_SQUARE`` in one image is better conditioned. The default
method, "stereo-pnp", therefore takes the position from stereo (the centroid of the triangulated corners, which is
the tag centre) and the orientation from PnP in the left image; "stereo" takes both from the Kabsch fit.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

from wbc.errors import ConfigError
from wbc.perception._rigid import rigid
from wbc.perception.calibration import StereoCalibration
from wbc.perception.errors import PerceptionError
from wbc.perception.tags import Fiducial
from wbc.perception.triangulation import project_both, project_px

#: Pose methods of :func:`fit_tag_pose` (the first is the default).
POSE_METHODS = ("stereo-pnp", "stereo")


@functools.lru_cache(maxsize=64)
def _model_corners(black_size: float) -> np.ndarray:
    """:meth:`Fiducial.corners` of a tag of ``black_size`` [m], read-only and cached (the hot path asks for it every
    frame)."""
    out = Fiducial("model", 0, black_size).corners()
    out.setflags(write=False)
    return out


def fit_rigid(model_points, measured_points) -> np.ndarray:
    """(4, 4) T minimising sum |R a_i + t - b_i|^2 over rotations R (det +1) and translations t, no scale (Kabsch).

    With centroids a0, b0 and H = sum (a_i - a0)(b_i - b0)^T = U S V^T: R = V diag(1, 1, d) U^T, d = sign det(V U^T),
    t = b0 - R a0. ``model_points`` a_i, ``measured_points`` b_i: (N, 3), N >= 3, not all on one line; so for tag
    corners in the tag frame and measured in the left camera frame T is T_left_tag.
    """
    A = np.asarray(model_points, dtype=np.float64)
    B = np.asarray(measured_points, dtype=np.float64)
    if A.ndim != 2 or A.shape[1] != 3 or A.shape != B.shape or A.shape[0] < 3:
        raise PerceptionError(f"fit_rigid needs two (N, 3) point sets of the same N >= 3; got {A.shape}, {B.shape}")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise PerceptionError("fit_rigid: points must be finite")
    a0, b0 = A.mean(axis=0), B.mean(axis=0)
    Hm = (A - a0).T @ (B - b0)
    U, S, Vt = np.linalg.svd(Hm)
    if S[1] <= 1e-12 * max(S[0], 1e-300):
        raise PerceptionError("fit_rigid: the points are collinear (or coincide); the rotation is undetermined")
    d = 1.0 if np.linalg.det(Vt.T @ U.T) > 0.0 else -1.0
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    return rigid(R, b0 - R @ a0)


def _reprojection(calibration: StereoCalibration, R: np.ndarray, position: np.ndarray, model: np.ndarray,
                  corners_left: np.ndarray, corners_right: np.ndarray | None) -> np.ndarray:
    """(k,) sums of squared pixel distances between the corners and the model's corners seen at the k poses
    (R[i] (k, 3, 3), ``position``) [px^2], left image plus, when given, the right."""
    pts = model @ R.transpose(0, 2, 1) + position                   # (k, 4, 3) corners in the left frame
    if corners_right is None:
        d = project_px(calibration, pts, 0) - corners_left
        return np.einsum("kij,kij->k", d, d)
    uv = project_both(calibration, pts)[0]                            # ((k, 4, 2) left, right)
    d0, d1 = uv[0] - corners_left, uv[1] - corners_right
    return np.einsum("kij,kij->k", d0, d0) + np.einsum("kij,kij->k", d1, d1)


def pnp_rotation(calibration: StereoCalibration, fiducial: Fiducial, corners_left: np.ndarray,
                 position: np.ndarray, corners_right: np.ndarray | None = None) -> np.ndarray | None:
    """(3, 3) rotation of the tag in the left camera frame from ``cv2.solvePnPGeneric(..., SOLVEPNP_IPPE_SQUARE)``
    on its (4, 2) left-image corners [px], or None if PnP finds nothing.

    IPPE gives two candidate orientations (a planar square's flip ambiguity); the one kept is the one whose pose
    (candidate rotation, ``position`` [m]) reprojects best into the left and, when given, the right image (the
    first of equals).
    """
    cal = calibration
    model = _model_corners(fiducial.black_size)
    n, rvecs, _, _ = cv2.solvePnPGeneric(model, np.ascontiguousarray(corners_left).reshape(4, 1, 2),
                                         cal.K_left, cal.dist_left, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    if not n:
        return None
    R = np.array([cv2.Rodrigues(rv)[0] for rv in rvecs])
    err = _reprojection(cal, R, np.asarray(position, dtype=np.float64), model, corners_left, corners_right)
    return R[int(np.argmin(err))]


def fit_tag_pose(calibration: StereoCalibration, fiducial: Fiducial, points_left, corners_left,
                 corners_right=None, method: str = "stereo-pnp") -> np.ndarray | None:
    """T_left_tag (4, 4), the pose of ``fiducial`` in the left camera frame, from its 4 triangulated corners
    ``points_left`` (4, 3) [m] (tag-frame order of :meth:`Fiducial.corners`) and its left/right image corners (4, 2)
    [px].

    "stereo-pnp" (default): position = centroid of the triangulated corners, rotation = :func:`pnp_rotation`;
    "stereo": :func:`fit_rigid` of the tag-frame corners to the triangulated ones. None if PnP finds no solution.
    """
    if method not in POSE_METHODS:
        raise ConfigError(f"unknown pose method {method!r}; valid: {', '.join(POSE_METHODS)}")
    P = np.asarray(points_left, dtype=np.float64)
    if method == "stereo":
        return fit_rigid(fiducial.corners(), P)
    position = P.sum(axis=0) / P.shape[0]                          # the centroid (what P.mean computes)
    R = pnp_rotation(calibration, fiducial, np.asarray(corners_left, dtype=np.float64), position,
                     None if corners_right is None else np.asarray(corners_right, dtype=np.float64))
    return None if R is None else rigid(R, position)
