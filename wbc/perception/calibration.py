"""A stereo pair's calibration: each camera's intrinsics and distortion, and the pose of the right camera in the left.

Camera frames are OpenCV's: x right, y down, z forward (the optical axis); pixel (u, v) = (column, row) with the
centre of the top-left pixel at (0, 0).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from wbc.errors import ConfigError
from wbc.geometry.validation import nonnegative
from wbc.perception._rigid import checked_rigid, finite_matrix, frozen, inv_rigid

#: Smallest accepted baseline |t| of ``T_left_right`` [m].
MIN_BASELINE = 1e-6
#: Accepted lengths of an OpenCV distortion vector (k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4 [tx ty]]]]).
DIST_LENGTHS = (4, 5, 8, 12, 14)


def _image_size(image_size) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in image_size)
        ok = all(float(v) == int(v) for v in image_size)
    except (TypeError, ValueError):
        raise ConfigError(f"image_size must be (width, height) in pixels; got {image_size!r}") from None
    if not ok or w <= 0 or h <= 0:
        raise ConfigError(f"image_size must be two positive integers (width, height) [px]; got {image_size!r}")
    return w, h


def _intrinsics(K, name: str, size: tuple[int, int]) -> np.ndarray:
    M = finite_matrix(K, name, (3, 3), "camera matrix")
    if M[1, 0] != 0.0 or M[2, 0] != 0.0 or M[2, 1] != 0.0 or M[2, 2] != 1.0:
        raise ConfigError(f"{name} must be upper triangular [[fx, skew, cx], [0, fy, cy], [0, 0, 1]]; "
                          f"got {M.tolist()}")
    if M[0, 0] <= 0.0 or M[1, 1] <= 0.0:
        raise ConfigError(f"{name}: focal lengths must be positive [px]; got fx = {M[0, 0]}, fy = {M[1, 1]}")
    w, h = size
    if not (0.0 <= M[0, 2] <= w - 1 and 0.0 <= M[1, 2] <= h - 1):
        raise ConfigError(f"{name}: principal point ({M[0, 2]}, {M[1, 2]}) [px] must lie inside the "
                          f"{w} x {h} image (0..{w - 1}, 0..{h - 1})")
    return M


def _distortion(dist, name: str) -> np.ndarray:
    if dist is None:
        return np.zeros(5)
    try:
        d = np.array(dist, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a vector of distortion coefficients; got {dist!r}") from None
    if d.size not in DIST_LENGTHS or not np.all(np.isfinite(d)):
        raise ConfigError(f"{name} must hold {', '.join(map(str, DIST_LENGTHS))} finite OpenCV distortion "
                          f"coefficients (k1 k2 p1 p2 k3 ...); got {d.tolist()}")
    return d


class StereoCalibration:
    """Intrinsics of a left and a right camera and ``T_left_right``, the pose of the right camera in the left frame.

    Args:
        K_left, K_right: (3, 3) camera matrices [[fx, s, cx], [0, fy, cy], [0, 0, 1]] [px]; fx, fy > 0, the
            principal point inside the image.
        T_left_right: (4, 4) rigid transform (pose of the right camera in the left camera frame) [m]; its translation
            (the baseline) must be non-zero.
        image_size: (width, height) of both cameras' images [px].
        dist_left, dist_right: OpenCV distortion coefficients (k1 k2 p1 p2 [k3 ...]); None means no distortion.

    Raises :class:`ConfigError` on any invalid value. The stored arrays are read-only copies.
    """

    def __init__(self, K_left, K_right, T_left_right, image_size, dist_left=None, dist_right=None) -> None:
        self.image_size: tuple[int, int] = _image_size(image_size)
        self.K_left = frozen(_intrinsics(K_left, "K_left", self.image_size))
        self.K_right = frozen(_intrinsics(K_right, "K_right", self.image_size))
        T = checked_rigid(T_left_right, "T_left_right")
        if np.linalg.norm(T[:3, 3]) < MIN_BASELINE:
            raise ConfigError(f"T_left_right must have a non-zero baseline (|t| >= {MIN_BASELINE} m); got "
                              f"t = {T[:3, 3].tolist()}: the two cameras cannot coincide for stereo")
        self.T_left_right = frozen(T)
        self.dist_left = frozen(_distortion(dist_left, "dist_left"))
        self.dist_right = frozen(_distortion(dist_right, "dist_right"))
        T_rl = inv_rigid(T)
        self.P_left = frozen(self.K_left @ np.hstack([np.eye(3), np.zeros((3, 1))]))
        self.P_right = frozen(self.K_right @ T_rl[:3, :])
        # derived values the per-frame code reuses (read-only arrays, like everything above, so they stay true):
        # T_rl = inv(T_left_right); distorted: (left, right) has a non-zero distortion; focal_centre: ((fx, fy),
        # (cx, cy)) [px] per camera; R_rl_T, t_rl with p_right = p_left @ R_rl_T + t_rl [m]
        self.T_rl = frozen(T_rl)
        self.distorted = (bool(np.any(self.dist_left)), bool(np.any(self.dist_right)))
        self.focal_centre = tuple((frozen(K[[0, 1], [0, 1]]), frozen(K[:2, 2])) for K in (self.K_left, self.K_right))
        self.R_rl_T, self.t_rl = frozen(T_rl[:3, :3].T), frozen(T_rl[:3, 3])   # p_right = p_left @ R_rl_T + t_rl

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_pinhole(cls, width: int, height: int, fovy_deg: float, T_left_right) -> StereoCalibration:
        """Two identical distortion-free pinhole cameras of vertical field of view ``fovy_deg`` [deg].

        fy = (H / 2) / tan(fovy / 2), fx = fy, principal point (W/2 - 0.5, H/2 - 0.5) [px] (the image centre in
        OpenCV's pixel-centre convention). 1024 x 768 at 51.94 deg gives fx = fy = 788.4 px.
        """
        fovy = float(fovy_deg)
        if not math.isfinite(fovy) or not 0.0 < fovy < 180.0:
            raise ConfigError(f"fovy_deg must be in (0, 180) degrees; got {fovy_deg!r}")
        w, h = _image_size((width, height))
        f = (h / 2.0) / math.tan(math.radians(fovy) / 2.0)
        K = np.array([[f, 0.0, w / 2.0 - 0.5], [0.0, f, h / 2.0 - 0.5], [0.0, 0.0, 1.0]])
        return cls(K, K, T_left_right, (w, h))

    def with_error(self, rng: np.random.Generator, focal_sigma: float = 1e-3, principal_sigma_px: float = 0.15,
                   rot_sigma_deg: float = 0.01, trans_sigma_m: float = 2e-4) -> StereoCalibration:
        """A perturbed copy: what a real calibration leaves between the model and the cameras.

        Each camera's (fx, fy) is scaled by one factor (1 + focal_sigma N(0, 1)) [relative], its principal point
        moved by principal_sigma_px N(0, 1) per axis [px]; ``T_left_right`` becomes
        [exp(w) R, t + dt] with w ~ N(0, rot_sigma_deg^2) per axis [deg, converted to rad] and dt ~ N(0,
        trans_sigma_m^2) per axis [m]. Distortion is kept. The defaults are the size a good checkerboard calibration
        of a 1024 x 768 stereo pair leaves (0.8 px of focal length, 0.15 px of principal point, 0.01 deg and
        0.2 mm of extrinsics), sized so that the calibration's bias alone keeps the typical error within SPEC 5's
        "generally under 2 cm" out to 2.5 m (examples/calibrate_vision_realism.py tabulates it). The principal points
        dominate: a disparity error of delta px moves depth by z^2 delta / (f b). All sigmas zero give an identical
        copy. The draws come from ``rng`` only (reproducible from its seed).
        """
        if not isinstance(rng, np.random.Generator):
            raise ConfigError(f"rng must be a numpy.random.Generator; got {type(rng).__name__}")
        focal_sigma = nonnegative("focal_sigma", focal_sigma)
        principal_sigma_px = nonnegative("principal_sigma_px", principal_sigma_px)
        rot_sigma_deg = nonnegative("rot_sigma_deg", rot_sigma_deg)
        trans_sigma_m = nonnegative("trans_sigma_m", trans_sigma_m)
        w, h = self.image_size
        Ks = []
        for K in (self.K_left, self.K_right):
            Kp = np.array(K)
            scale = 1.0 + focal_sigma * rng.standard_normal()
            Kp[0, 0] *= scale
            Kp[1, 1] *= scale
            dc = principal_sigma_px * rng.standard_normal(2)
            Kp[0, 2] = np.clip(K[0, 2] + dc[0], 0.0, w - 1.0)
            Kp[1, 2] = np.clip(K[1, 2] + dc[1], 0.0, h - 1.0)
            Ks.append(Kp)
        w_rot = np.radians(rot_sigma_deg) * rng.standard_normal(3)
        dt = trans_sigma_m * rng.standard_normal(3)
        T = np.array(self.T_left_right)
        if np.any(w_rot != 0.0):
            T[:3, :3] = cv2.Rodrigues(w_rot)[0] @ T[:3, :3]
        T[:3, 3] += dt
        return StereoCalibration(Ks[0], Ks[1], T, self.image_size, self.dist_left, self.dist_right)

    # ------------------------------------------------------------------ derived values
    @property
    def T_right_left(self) -> np.ndarray:
        """Pose of the left camera in the right camera frame: inv(T_left_right) (a new array)."""
        return np.array(self.T_rl)

    @property
    def baseline(self) -> float:
        """Distance between the two optical centres |t| [m]."""
        return float(np.linalg.norm(self.T_left_right[:3, 3]))

    @property
    def width(self) -> int:
        return self.image_size[0]

    @property
    def height(self) -> int:
        return self.image_size[1]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, StereoCalibration):
            return NotImplemented
        return (self.image_size == other.image_size
                and all(np.array_equal(getattr(self, k), getattr(other, k))
                        for k in ("K_left", "K_right", "T_left_right", "dist_left", "dist_right")))

    __hash__ = None  # type: ignore[assignment]  (holds arrays; equality is by value)

    def __repr__(self) -> str:
        fl, fr = self.K_left[0, 0], self.K_right[0, 0]
        return (f"StereoCalibration({self.width}x{self.height}, fx_left={fl:.1f} px, fx_right={fr:.1f} px, "
                f"baseline={self.baseline:.4f} m)")

