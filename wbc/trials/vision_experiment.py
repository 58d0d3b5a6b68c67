"""How well the robot's stereo vision measures the board tag: :func:`measure_vision` against the simulator's truth.

The measurement behind ``wbc vision``, ``examples/vision_accuracy.py`` (SPEC 5's sensor figure) and
``examples/calibrate_vision_realism.py`` (which sets :data:`wbc.sim.cameras.DEFAULT_DEGRADATION`). The simulator
(:class:`wbc.sim.vision_rig.VisionRig`) poses the board tag in front of the mobile WAM's stereo pair and renders it
(or, in "project" mode, :class:`wbc.sim.tag_projection.TagProjector` projects its corners with a fitted noise model);
the robot's own perception (:class:`wbc.perception.StereoTagPipeline`) measures it with the calibration the robot
would hold; the error is the estimate against the rig's ground truth.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from wbc.errors import ConfigError
from wbc.geometry.rotations import rotation_angle
from wbc.perception import Fiducial, StereoCalibration, StereoReading, StereoTagPipeline
from wbc.sim.cameras import DEFAULT_DEGRADATION

#: measurement modes: "render" (rendered, degraded images through the full pipeline), "project" (projected corners
#: with the fitted noise model of :mod:`wbc.sim.tag_projection`, then the same triangulation and fit)
MODES = ("render", "project")
#: farthest board tag distance [m] :func:`measure_vision` accepts
MAX_DISTANCE_M = 10.0
#: per-frame pose jitter (standard deviations): tag distance [m], tag shift in the view (x, y) [m], turn [deg]
JITTER_DISTANCE_M = 3e-3
JITTER_OFFSET_M = 3e-3
JITTER_ANGLE_DEG = 1.0
#: name of the board fiducial in the readings
BOARD = "board"


def _seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer; got {seed!r}")
    return int(seed)


def _checked(distance, angle_deg, samples, mode) -> tuple[float, float, int]:
    from wbc.sim.vision_rig import MAX_ANGLE_DEG

    try:
        d, a = float(distance), float(angle_deg)
    except (TypeError, ValueError):
        raise ConfigError(f"distance [m] and angle [deg] must be numbers; got {distance!r}, {angle_deg!r}") from None
    if not (math.isfinite(d) and 0.0 < d <= MAX_DISTANCE_M):
        raise ConfigError(f"distance must be in (0, {MAX_DISTANCE_M:g}] m; got {distance!r}")
    if not (math.isfinite(a) and abs(a) <= MAX_ANGLE_DEG):
        raise ConfigError(f"angle must be within +-{MAX_ANGLE_DEG:g} deg; got {angle_deg!r}")
    if isinstance(samples, bool) or not isinstance(samples, int | np.integer) or samples < 1:
        raise ConfigError(f"samples must be a whole number >= 1; got {samples!r}")
    if mode not in MODES:
        raise ConfigError(f"unknown mode {mode!r}; valid modes: {', '.join(MODES)}")
    return d, a, int(samples)


def _opt(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def spread_m(errors: np.ndarray) -> float:
    """Spread of 3D position errors [m]: the standard deviation along the principal axis of largest variance,
    sqrt(max eigenvalue of cov(e_i)) (sample covariance, N - 1), of the error vectors e_i = p_est,i - p_true,i (N, 3)
    [m]; NaN with fewer than 2.

    Why this figure: stereo's error is nearly one-dimensional, along the viewing ray (depth, which scales with z^2
    while the lateral error scales with z), so this is the depth standard deviation a sensor's datasheet or a
    repeated-measurement test quotes, SPEC 5's "standard deviation", whatever the view's angle; a per-axis RMS would
    divide it by about sqrt(3) with the two well-measured axes. Taken about the mean error (so a calibration's bias
    is not spread) and of the errors rather than the estimates, so the per-frame jitter of the true pose does not
    count as spread.
    """
    e = np.asarray(errors, dtype=float)
    if e.ndim != 2 or e.shape[0] < 2:
        return math.nan
    cov = np.cov(e, rowvar=False)
    return float(math.sqrt(max(0.0, float(np.linalg.eigvalsh(cov)[-1]))))


@dataclass(frozen=True)
class VisionResult:
    """The frames of one :func:`measure_vision` run (N = samples), against ground truth.

    ``pos_err`` (N, 3) estimate minus truth of the board tag's position in the left camera frame [m] (NaN rows where
    it got no pose); ``rot_err_deg`` (N,) angle between estimated and true orientation [deg] (NaN without a pose);
    ``detected`` (N,) bool: the board tag got a pose; ``pixel_area`` (N,) area of its quadrilateral in the left
    image [px^2] (NaN where the left camera did not see it); ``frame_s`` (N,) wall time of each stereo frame [s]
    (rendering or projection, detection, triangulation and fit); ``status`` (N,) the readings' status sentences;
    ``distance_m``, ``angle_deg`` the nominal placement; ``degradation`` the image degradation (render mode) or None.
    """

    distance_m: float
    angle_deg: float
    mode: str
    seed: int
    degradation: tuple[float, float, float] | None
    calibration_error: bool
    jitter: bool
    pos_err: np.ndarray
    rot_err_deg: np.ndarray
    detected: np.ndarray
    pixel_area: np.ndarray
    frame_s: np.ndarray
    status: tuple[str, ...]

    @property
    def samples(self) -> int:
        return int(self.detected.size)

    def summary(self) -> dict:
        """The run's figures as a JSON-able dict (None where undefined, e.g. no detection; never NaN):

        ``distance_m``, ``angle_deg``, ``mode``, ``samples``, ``seed``, ``degradation`` ([contrast, blur sigma px,
        noise sigma grey] or None), ``calibration_error``, ``jitter``; ``detected`` (frames with a board pose),
        ``detection_rate`` [-], ``seen_left_rate`` [-]; over the detected frames: ``pos_err_mean_m`` (mean of |e|),
        ``pos_err_max_m``, ``pos_bias_m`` (|mean e|: mostly the calibration error), ``pos_err_std_m`` (the spread,
        :func:`spread_m`), ``depth_err_mean_m`` (mean of e_z, signed), ``rot_err_mean_deg``; ``pixel_area`` (mean
        over frames the left camera saw it) [px^2]; ``ms_per_frame`` (median) [ms].
        """
        ok = self.detected
        e = self.pos_err[ok]
        norms = np.linalg.norm(e, axis=1)
        n = int(ok.sum())
        seen = np.isfinite(self.pixel_area)
        return {
            "distance_m": self.distance_m,
            "angle_deg": self.angle_deg,
            "mode": self.mode,
            "samples": self.samples,
            "seed": self.seed,
            "degradation": None if self.degradation is None else [float(v) for v in self.degradation],
            "calibration_error": self.calibration_error,
            "jitter": self.jitter,
            "detected": n,
            "detection_rate": n / self.samples,
            "seen_left_rate": float(seen.mean()),
            "pos_err_mean_m": _opt(norms.mean()) if n else None,
            "pos_err_max_m": _opt(norms.max()) if n else None,
            "pos_bias_m": _opt(np.linalg.norm(e.mean(axis=0))) if n else None,
            "pos_err_std_m": _opt(spread_m(e)),
            "depth_err_mean_m": _opt(e[:, 2].mean()) if n else None,
            "rot_err_mean_deg": _opt(self.rot_err_deg[ok].mean()) if n else None,
            "pixel_area": _opt(self.pixel_area[seen].mean()) if seen.any() else None,
            "ms_per_frame": 1e3 * float(np.median(self.frame_s)),
        }


def _projector(camera_model, rng: np.random.Generator):
    try:
        from wbc.sim.tag_projection import TagProjector
    except ModuleNotFoundError as e:
        if e.name not in ("wbc.sim.tag_projection", "sim.tag_projection"):
            raise
        raise ConfigError("mode 'project' needs the projection mode (wbc.sim.tag_projection), which this install "
                          "does not have; use mode 'render'") from None
    return TagProjector(camera_model, rng)


def measure_vision(distance: float, angle_deg: float = 0.0, samples: int = 20, mode: str = "render", seed: int = 0,
                   degradation: tuple[float, float, float] | None = DEFAULT_DEGRADATION,
                   calibration_error: bool = True, jitter: bool = True, progress: bool = False) -> VisionResult:
    """Measure the board tag ``distance`` [m] (0 < d <= 10) in front of the stereo pair, turned ``angle_deg`` [deg]
    (|a| <= 80) about its vertical axis, in ``samples`` stereo frames, against the rig's ground truth.

    The robot's calibration is the nominal pinhole model of the rig's cameras
    (:meth:`StereoCalibration.from_pinhole`), with ``calibration_error`` perturbed once per run by
    :meth:`StereoCalibration.with_error` (its default sizes), as one real robot has one calibration. ``mode``:
    "render" renders the pair through :class:`~wbc.sim.vision_rig.VisionRig` with ``degradation`` (contrast,
    blur sigma [px], noise sigma [grey levels]; None: clean) and runs :meth:`StereoTagPipeline.process`, each frame
    hinted by the previous reading (windowed search, as the robot tracks); "project" projects the true corners with
    :class:`wbc.sim.tag_projection.TagProjector`'s fitted noise and runs :meth:`StereoTagPipeline.process_corners`
    (``degradation`` is then unused). With ``jitter`` each frame moves the tag from its nominal placement by
    independent normal draws: distance sigma 3 mm, a shift in the view (x right, y up) of sigma 3 mm per axis, and a
    turn about its vertical axis of sigma 1 deg (clipped to +-80 deg); so the spread is measured across poses (and
    pixel-grid alignments: 3 mm is 1.6 px at 1.5 m), not at one pose. Without it every frame is the nominal pose and
    only the image noise (or projection noise) varies.

    Everything is reproducible from ``seed`` (non-negative int): the image noise (or projection noise) stream is
    seeded with it, the calibration error with [seed, 1], the jitter with [seed, 2]. In "render" mode one capture
    before the first frame, which makes the GL contexts, is discarded and not timed. ``progress`` shows a tqdm bar
    on stderr (when it is a terminal). Raises :class:`ConfigError` on bad arguments, in "project" mode when the
    projection mode is missing, and in "render" mode when no OpenGL backend can render.
    """
    from wbc.sim.vision_rig import MAX_ANGLE_DEG, VisionRig

    d, a, n = _checked(distance, angle_deg, samples, mode)
    s = _seed(seed)
    rig = VisionRig(seed=s, degradation=degradation if mode == "render" else None)
    try:
        cm = rig.camera_model
        cal = StereoCalibration.from_pinhole(cm.width, cm.height, cm.fovy_deg, cm.T_left_right)
        if calibration_error:
            cal = cal.with_error(np.random.default_rng([s, 1]))
        spec = rig.tag_spec("board")
        fiducial = Fiducial(BOARD, spec.tag_id, spec.black_size)
        pipeline = StereoTagPipeline(cal, [fiducial], board=BOARD, wrist=None)
        projector = _projector(cm, np.random.default_rng(s)) if mode == "project" else None
        if projector is None:
            rig.capture()          # makes the GL contexts (about 0.6 s), which no frame's time should include
        jitter_rng = np.random.default_rng([s, 2])

        pos_err = np.full((n, 3), np.nan)
        rot_err = np.full(n, np.nan)
        detected = np.zeros(n, dtype=bool)
        area = np.full(n, np.nan)
        frame_s = np.zeros(n)
        status: list[str] = []
        hint: StereoReading | None = None
        frames = range(n)
        if progress:
            import sys

            from tqdm import tqdm

            frames = tqdm(frames, desc=f"vision {d:g} m {a:g} deg", unit="frame", file=sys.stderr, leave=False,
                          disable=None)
        for k in frames:
            if jitter:
                dd, dx, dy, da = jitter_rng.standard_normal(4)
                rig.place(d + JITTER_DISTANCE_M * dd,
                          float(np.clip(a + JITTER_ANGLE_DEG * da, -MAX_ANGLE_DEG, MAX_ANGLE_DEG)),
                          (JITTER_OFFSET_M * dx, JITTER_OFFSET_M * dy))
            elif k == 0:
                rig.place(d, a)
            T_true = rig.T_left_tag("board")
            t0 = time.perf_counter()
            if projector is None:
                left, right = rig.capture()
                reading = pipeline.process(left, right, float(k), hint=hint)
            else:
                cl, cr = projector.observe({spec.tag_id: T_true}, {spec.tag_id: spec.black_size})
                reading = pipeline.process_corners(cl, cr, float(k))
            frame_s[k] = time.perf_counter() - t0
            obs = reading.tags[BOARD]
            status.append(reading.status)
            hint = reading if obs.seen_left or obs.seen_right else None
            if obs.pixel_area is not None:
                area[k] = obs.pixel_area
            if obs.has_pose:
                detected[k] = True
                pos_err[k] = obs.T_left_tag[:3, 3] - T_true[:3, 3]
                rot_err[k] = math.degrees(rotation_angle(obs.T_left_tag[:3, :3], T_true[:3, :3]))
    finally:
        rig.close()
    return VisionResult(distance_m=d, angle_deg=a, mode=mode, seed=s,
                        degradation=None if mode != "render" or degradation is None else tuple(degradation),
                        calibration_error=bool(calibration_error), jitter=bool(jitter), pos_err=pos_err,
                        rot_err_deg=rot_err, detected=detected, pixel_area=area, frame_s=frame_s,
                        status=tuple(status))


__all__ = ["MAX_DISTANCE_M", "MODES", "VisionResult", "measure_vision"]
