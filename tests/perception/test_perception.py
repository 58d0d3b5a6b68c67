"""wbc.perception without images: calibration, fiducials, triangulation, pose fits, readings, the pipeline fed with
corners, the package's exports and its import boundary (no mujoco, no wbc.sim)."""

from __future__ import annotations

import ast
import math
import pathlib
import subprocess
import sys

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc.perception as perception
from wbc.errors import ConfigError, WbcError
from wbc.perception import (
    Fiducial,
    PerceptionError,
    StereoCalibration,
    StereoReading,
    StereoTagPipeline,
    TagDetector,
    TagObservation,
    fit_rigid,
    fit_tag_pose,
    quad_area_px,
    triangulate,
)

F = 788.4
SIZE = (1024, 768)
K = np.array([[F, 0.0, 511.5], [0.0, F, 383.5], [0.0, 0.0, 1.0]])
T_LR = np.eye(4)
T_LR[0, 3] = 0.12
BOARD = Fiducial("board", 0, 0.127)
WRIST = Fiducial("wrist", 1, 0.05)


def rot(axis, angle: float) -> np.ndarray:
    return cv2.Rodrigues(np.asarray(axis, dtype=np.float64) * angle)[0]


def pose(R: np.ndarray, t) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def facing(d: float, x: float = 0.0, y: float = 0.0, yaw: float = 0.0, pitch: float = 0.0) -> np.ndarray:
    """T_left_tag: a tag at (x, y, d) in the left camera frame facing it, turned by yaw (about the tag's y) and
    pitch (about its x)."""
    return pose(np.diag([1.0, -1.0, -1.0]) @ rot([0, 1, 0], yaw) @ rot([1, 0, 0], pitch), (x, y, d))


def project(K_: np.ndarray, T_cam_obj: np.ndarray, pts: np.ndarray, dist=None) -> np.ndarray:
    rv = cv2.Rodrigues(T_cam_obj[:3, :3])[0]
    d = np.zeros(5) if dist is None else dist
    return cv2.projectPoints(pts, rv, T_cam_obj[:3, 3], K_, d)[0].reshape(-1, 2)


def stereo_corners(cal: StereoCalibration, fid: Fiducial, T_left_tag: np.ndarray):
    """The exact (4, 2) corners of ``fid`` at ``T_left_tag`` in the left and right images of ``cal``."""
    left = project(cal.K_left, T_left_tag, fid.corners(), cal.dist_left)
    right = project(cal.K_right, cal.T_right_left @ T_left_tag, fid.corners(), cal.dist_right)
    return left, right


def angle_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    return math.degrees(math.acos(np.clip((np.trace(R_a.T @ R_b) - 1.0) / 2.0, -1.0, 1.0)))


@pytest.fixture(scope="module")
def cal() -> StereoCalibration:
    return StereoCalibration(K, K, T_LR, SIZE)


@pytest.fixture(scope="module")
def pipe(cal) -> StereoTagPipeline:
    return StereoTagPipeline(cal, [BOARD, WRIST])


# ---------------------------------------------------------------- package surface and boundary

def test_every_exported_name_exists():
    assert perception.__all__, "wbc.perception exports nothing"
    missing = [n for n in perception.__all__ if not hasattr(perception, n)]
    assert not missing, missing
    assert issubclass(PerceptionError, WbcError)


@pytest.mark.subprocess
def test_importing_perception_loads_neither_mujoco_nor_the_sim(tmp_path):
    """In a fresh interpreter started outside the checkout (so that the installed package is imported, as in CI)."""
    code = ("import sys, wbc.perception\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] == 'mujoco' or m == 'wbc.sim' "
            "or m.startswith('wbc.sim.'))\n"
            "print(repr(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120,
                         cwd=tmp_path)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr
    assert "cv2" in subprocess.run([sys.executable, "-c", "import sys, wbc.perception; print(sorted(sys.modules))"],
                                   capture_output=True, text=True, check=True, timeout=120, cwd=tmp_path).stdout


def test_no_perception_source_mentions_mujoco_or_the_sim_even_lazily():
    root = pathlib.Path(perception.__file__).parent
    files = sorted(root.glob("*.py"))
    assert len(files) >= 8
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for name in names:
                assert not name.startswith(("mujoco", "wbc.sim", "sim")), f"{path.name} imports {name}"
            if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "__import__":
                raise AssertionError(f"{path.name} uses __import__")


# ---------------------------------------------------------------- calibration

def test_from_pinhole_gives_the_notes_camera():
    c = StereoCalibration.from_pinhole(1024, 768, 51.94, T_LR)
    assert c.K_left[0, 0] == pytest.approx(788.4, abs=0.1)
    assert c.K_left[0, 0] == c.K_left[1, 1]
    assert (c.K_left[0, 2], c.K_left[1, 2]) == (511.5, 383.5)
    assert np.array_equal(c.K_left, c.K_right)
    assert c.image_size == (1024, 768) and c.baseline == pytest.approx(0.12)
    assert np.array_equal(c.dist_left, np.zeros(5))


def test_projection_matrices_project_like_the_cameras(cal):
    p_left = np.array([0.3, -0.2, 1.7])
    for P, T_cam_left in ((cal.P_left, np.eye(4)), (cal.P_right, cal.T_right_left)):
        h = P @ np.append(p_left, 1.0)
        expected = project(K, T_cam_left, p_left[None])[0]
        assert np.allclose(h[:2] / h[2], expected, atol=1e-9)
    assert not np.allclose(cal.P_left, cal.P_right)
    # [R|t] = inv(T_left_right): the right optical centre (0.12, 0, 0) in the left frame maps to P_right's null space
    assert np.allclose(cal.P_right @ np.array([0.12, 0.0, 0.0, 1.0]), 0.0, atol=1e-12)


def test_calibration_arrays_are_read_only_copies(cal):
    K_in = K.copy()
    c = StereoCalibration(K_in, K_in, T_LR, SIZE)
    K_in[0, 0] = 1.0
    assert c.K_left[0, 0] == F
    with pytest.raises(ValueError):
        c.K_left[0, 0] = 2.0
    with pytest.raises(ValueError):
        cal.T_left_right[0, 3] = 0.0


def _K(**kw):
    M = K.copy()
    for key, val in kw.items():
        M[{"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "cy": (1, 2), "k10": (1, 0), "k22": (2, 2)}[key]] = val
    return M


def _T(**kw):
    T = T_LR.copy()
    if "scale" in kw:
        T[:3, :3] *= kw["scale"]
    if "bottom" in kw:
        T[3] = kw["bottom"]
    if "mirror" in kw:
        T[:3, :3] = np.diag([1.0, 1.0, -1.0])
    if "t" in kw:
        T[:3, 3] = kw["t"]
    return T


@pytest.mark.parametrize(("K_bad", "T_bad", "size", "match"), [
    (_K(fx=-788.4), T_LR, SIZE, "focal lengths must be positive"),
    (_K(fy=0.0), T_LR, SIZE, "focal lengths must be positive"),
    (_K(cx=1100.0), T_LR, SIZE, "principal point"),
    (_K(cy=-3.0), T_LR, SIZE, "principal point"),
    (_K(k10=0.1), T_LR, SIZE, "upper triangular"),
    (_K(k22=2.0), T_LR, SIZE, "upper triangular"),
    (_K(fx=np.nan), T_LR, SIZE, "finite"),
    (K[:2], T_LR, SIZE, "shape"),
    (K, _T(t=(0.0, 0.0, 0.0)), SIZE, "non-zero baseline"),
    (K, _T(scale=1.01), SIZE, "not a rigid transform"),
    (K, _T(mirror=True), SIZE, "det"),
    (K, _T(bottom=(0.0, 0.0, 0.1, 1.0)), SIZE, "bottom row"),
    (K, _T(t=(np.inf, 0.0, 0.0)), SIZE, "finite"),
    (K, T_LR[:3], SIZE, "shape"),
    (K, T_LR, (1024, 0), "image_size"),
    (K, T_LR, (1024.5, 768), "image_size"),
    (K, T_LR, "big", "image_size"),
])
def test_invalid_calibrations_are_refused(K_bad, T_bad, size, match):
    with pytest.raises(ConfigError, match=match):
        StereoCalibration(K_bad, K, T_bad, size)


def test_invalid_distortion_and_fov_are_refused():
    with pytest.raises(ConfigError, match="distortion"):
        StereoCalibration(K, K, T_LR, SIZE, dist_left=[0.1, 0.2, 0.3])
    with pytest.raises(ConfigError, match="distortion"):
        StereoCalibration(K, K, T_LR, SIZE, dist_right=[np.nan, 0, 0, 0, 0])
    with pytest.raises(ConfigError, match="fovy_deg"):
        StereoCalibration.from_pinhole(1024, 768, 180.0, T_LR)


def test_with_error_is_seeded_and_zero_error_is_an_identical_copy(cal):
    a = cal.with_error(np.random.default_rng(3))
    b = cal.with_error(np.random.default_rng(3))
    c = cal.with_error(np.random.default_rng(4))
    assert a == b and a != c and a != cal
    zero = cal.with_error(np.random.default_rng(3), focal_sigma=0.0, principal_sigma_px=0.0, rot_sigma_deg=0.0,
                          trans_sigma_m=0.0)
    assert zero == cal and zero is not cal
    # the defaults are small: a good calibration, not a different camera
    assert 0.0 < abs(a.K_left[0, 0] / F - 1.0) < 0.01
    assert a.K_left[0, 0] / K[0, 0] == pytest.approx(a.K_left[1, 1] / K[1, 1])
    assert 0.0 < np.max(np.abs(a.K_left[:2, 2] - K[:2, 2])) < 3.0
    assert 0.0 < angle_deg(a.T_left_right[:3, :3], T_LR[:3, :3]) < 0.2
    assert 0.0 < np.linalg.norm(a.T_left_right[:3, 3] - T_LR[:3, 3]) < 2e-3
    with pytest.raises(ConfigError, match="rot_sigma_deg"):
        cal.with_error(np.random.default_rng(0), rot_sigma_deg=-1.0)
    with pytest.raises(ConfigError, match="Generator"):
        cal.with_error(3)


# ---------------------------------------------------------------- fiducials

def test_fiducial_corners_follow_the_tag_frame():
    c = BOARD.corners()
    s = 0.127 / 2.0
    assert np.array_equal(c, [[-s, s, 0.0], [s, s, 0.0], [s, -s, 0.0], [-s, -s, 0.0]])
    assert np.allclose(np.linalg.norm(c - np.roll(c, -1, axis=0), axis=1), 0.127)
    c[0, 0] = 9.0
    assert BOARD.corners()[0, 0] == -s  # a new array each call
    assert BOARD.cell_size == pytest.approx(0.127 / 8.0)


@pytest.mark.parametrize(("args", "match"), [
    (("board", 587, 0.1), "unknown tag id 587"), (("board", -1, 0.1), "unknown tag id"),
    (("board", 1.0, 0.1), "integer"), (("board", True, 0.1), "integer"),
    (("board", 0, 0.0), "black_size"), (("board", 0, -0.1), "black_size"), (("board", 0, math.nan), "black_size"),
    (("", 0, 0.1), "name"), ((None, 0, 0.1), "name"),
])
def test_invalid_fiducials_are_refused(args, match):
    with pytest.raises(ConfigError, match=match):
        Fiducial(*args)


def test_fiducial_accepts_the_last_36h11_id():
    assert Fiducial("last", 586, 0.1).tag_id == 586


# ---------------------------------------------------------------- triangulation

@pytest.mark.parametrize("dist", [None, np.array([-0.2, 0.05, 0.001, -0.001, 0.0])], ids=["pinhole", "distorted"])
def test_triangulation_recovers_exact_points(dist):
    c = StereoCalibration(K, K, pose(rot([0, 1, 0], -0.02), (0.12, 0.003, -0.002)), SIZE, dist, dist)
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-0.5, 0.5, 20), rng.uniform(-0.4, 0.4, 20), rng.uniform(0.5, 3.0, 20)])
    left = project(c.K_left, np.eye(4), pts, c.dist_left)
    right = project(c.K_right, c.T_right_left, pts, c.dist_right)
    tri = triangulate(c, left, right)
    assert tri.points.shape == (20, 3)
    assert np.max(np.abs(tri.points - pts)) < 1e-6
    assert np.max(tri.error_left_px) < 1e-4 and np.max(tri.error_right_px) < 1e-4
    if dist is not None:  # the distortion is used: the pinhole model misplaces the same pixels
        naive = triangulate(StereoCalibration(K, K, c.T_left_right, SIZE), left, right)
        assert np.max(np.abs(naive.points - pts)) > 1e-2


def test_triangulation_reports_inconsistent_pixels(cal):
    pts = np.array([[0.1, 0.05, 1.5]])
    left = project(K, np.eye(4), pts)
    right = project(K, cal.T_right_left, pts) + (0.0, 4.0)  # 4 px of vertical disparity: not one point
    tri = triangulate(cal, left, right)
    assert tri.error_left_px[0] == pytest.approx(2.0, abs=0.1) and tri.error_right_px[0] == pytest.approx(2.0, abs=0.1)
    assert tri.rms_px == pytest.approx(2.0, abs=0.1)


def test_triangulation_input_errors(cal):
    with pytest.raises(PerceptionError, match="match point for point"):
        triangulate(cal, np.zeros((4, 2)), np.zeros((3, 2)))
    with pytest.raises(PerceptionError, match=r"\(N, 2\)"):
        triangulate(cal, np.zeros((4, 3)), np.zeros((4, 3)))
    with pytest.raises(PerceptionError, match="finite"):
        triangulate(cal, np.full((1, 2), np.nan), np.zeros((1, 2)))


# ---------------------------------------------------------------- pose fits

unit = st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 0.1)


def _matrix(q) -> np.ndarray:
    w, x, y, z = np.asarray(q) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@settings(max_examples=60, deadline=None)
@given(q=unit, t=st.lists(st.floats(-5.0, 5.0), min_size=3, max_size=3), n=st.integers(3, 12),
       seed=st.integers(0, 2**31 - 1))
def test_kabsch_recovers_random_rigid_transforms(q, t, n, seed):
    model = np.random.default_rng(seed).uniform(-1.0, 1.0, (n, 3))
    _, S, _ = np.linalg.svd(model - model.mean(axis=0))
    if S[1] < 1e-2:  # (nearly) collinear: the rotation about that line is undetermined
        return
    T = pose(_matrix(q), t)
    T_fit = fit_rigid(model, model @ T[:3, :3].T + T[:3, 3])
    assert np.allclose(T_fit, T, atol=1e-8)
    assert np.linalg.det(T_fit[:3, :3]) == pytest.approx(1.0)


def test_kabsch_returns_a_proper_rotation_for_mirrored_points():
    model = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    T = fit_rigid(model, model * (1.0, 1.0, -1.0))
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
    with pytest.raises(PerceptionError, match="collinear"):
        fit_rigid([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 0, 0], [1, 0, 0], [2, 0, 0]])
    with pytest.raises(PerceptionError, match="N >= 3"):
        fit_rigid(np.zeros((2, 3)), np.zeros((2, 3)))


@pytest.mark.parametrize("method", ["stereo-pnp", "stereo"])
@pytest.mark.parametrize("T_true", [facing(1.2), facing(1.5, 0.3, -0.1, 0.6, -0.4), facing(0.6, -0.2, 0.1, -0.9, 0.2)],
                         ids=["frontal", "oblique", "steep"])
def test_tag_pose_from_exact_corners(cal, method, T_true):
    left, right = stereo_corners(cal, BOARD, T_true)
    points = triangulate(cal, left, right).points
    T = fit_tag_pose(cal, BOARD, points, left, right, method=method)
    assert np.allclose(T, T_true, atol=1e-6)
    with pytest.raises(ConfigError, match="stereo-pnp"):
        fit_tag_pose(cal, BOARD, points, left, right, method="magic")


# ---------------------------------------------------------------- readings

def test_pixel_area_is_the_shoelace_area():
    assert quad_area_px([[0, 0], [100, 0], [100, 100], [0, 100]]) == pytest.approx(1e4)
    assert quad_area_px([[0, 0], [0, 100], [100, 100], [100, 0]]) == pytest.approx(1e4)  # either winding
    assert quad_area_px([[0, 0], [4, 0], [0, 3], [0, 3]]) == pytest.approx(6.0)


def test_board_tag_pixel_area_follows_spec_5(cal):
    areas = {}
    for d in (0.5, 1.0, 3.0):
        left, _ = stereo_corners(cal, BOARD, facing(d))
        areas[d] = quad_area_px(left)
    assert areas[0.5] == pytest.approx(4.0e4, rel=0.05)   # SPEC 5: about 4e4 px at 0.5 m, 1e4 at 1 m
    assert areas[1.0] == pytest.approx(1.0e4, rel=0.05)
    assert areas[3.0] == pytest.approx(areas[1.0] / 9.0, rel=1e-3)


def test_observation_and_reading_are_immutable_values():
    corners = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    obs = TagObservation("board", 0, corners_left=corners)
    corners[0, 0] = 99.0
    assert obs.corners_left[0, 0] == 0.0 and obs.pixel_area == pytest.approx(100.0)
    assert obs.seen_left and not obs.seen_right and obs.T_left_tag is None
    with pytest.raises(ValueError):
        obs.corners_left[0, 0] = 1.0
    with pytest.raises(AttributeError):
        obs.name = "other"
    tags = {"board": obs}
    reading = StereoReading(stamp=2.5, tags=tags, board="board", wrist=None)
    tags["wrist"] = obs
    assert list(reading.tags) == ["board"]
    with pytest.raises(TypeError):
        reading.tags["x"] = obs
    assert reading.status == "board tag seen by the left camera only" and not reading.ok


# ---------------------------------------------------------------- pipeline fed with corners

def test_two_tags_give_the_wrist_pose_in_the_board_frame(cal, pipe):
    T_lb, T_lw = facing(1.5, 0.1, 0.1, 0.3, -0.2), facing(1.1, -0.1, -0.05, -0.5, 0.3)
    bl, br = stereo_corners(cal, BOARD, T_lb)
    wl, wr = stereo_corners(cal, WRIST, T_lw)
    r = pipe.process_corners({0: bl, 1: wl, 7: bl + 50.0}, {0: br, 1: wr}, stamp=12.25)
    assert r.status == "ok" and r.ok and r.stamp == 12.25
    assert set(r.tags) == {"board", "wrist"}  # id 7 is no fiducial: ignored
    assert np.allclose(r.pose("board"), T_lb, atol=1e-6) and np.allclose(r.pose("wrist"), T_lw, atol=1e-6)
    assert np.allclose(r.T_board_wrist, np.linalg.inv(T_lb) @ T_lw, atol=1e-6)
    assert r.tags["board"].reprojection_error_px < 1e-4
    assert r.tags["board"].points_left.shape == (4, 3)
    with pytest.raises(ValueError):
        r.T_board_wrist[0, 0] = 0.0


def test_a_tag_seen_by_one_camera_has_no_pose_and_the_status_says_which(cal, pipe):
    bl, br = stereo_corners(cal, BOARD, facing(1.5))
    wl, wr = stereo_corners(cal, WRIST, facing(1.0))
    r = pipe.process_corners({0: bl, 1: wl}, {1: wr}, 0.0)
    board = r.tags["board"]
    assert board.seen_left and not board.seen_right and board.T_left_tag is None
    assert board.points_left is None and board.reprojection_error_px is None
    assert r.status == "board tag seen by the left camera only"
    assert r.T_board_wrist is None and r.tags["wrist"].has_pose
    with pytest.raises(PerceptionError, match="board.*left camera only"):
        r.pose("board")
    r = pipe.process_corners({}, {0: br}, 0.0)
    assert r.status == "board tag seen by the right camera only; wrist tag not seen"
    assert r.tags["board"].pixel_area is None


def test_no_tag_and_no_stale_pose(pipe, cal):
    bl, br = stereo_corners(cal, BOARD, facing(1.5))
    wl, wr = stereo_corners(cal, WRIST, facing(1.0))
    first = pipe.process_corners({0: bl, 1: wl}, {0: br, 1: wr}, 0.0)
    assert first.ok
    empty = pipe.process_corners({}, {}, 0.1)
    assert empty.status == "no tag seen" and empty.T_board_wrist is None
    assert all(not o.seen_left and not o.seen_right and o.T_left_tag is None for o in empty.tags.values())
    with pytest.raises(PerceptionError, match="not seen"):
        empty.pose("wrist")
    with pytest.raises(PerceptionError, match="unknown tag 'elbow'.*board, wrist"):
        empty.pose("elbow")
    assert first.ok and np.allclose(first.pose("board"), facing(1.5), atol=1e-6)  # the old reading is unchanged


def test_inconsistent_stereo_corners_are_rejected_not_made_up(cal, pipe):
    bl, br = stereo_corners(cal, BOARD, facing(1.5))
    r = pipe.process_corners({0: bl}, {0: br + (0.0, 12.0)}, 0.0)
    obs = r.tags["board"]
    assert obs.seen_left and obs.seen_right and obs.T_left_tag is None
    assert obs.reprojection_error_px > pipe.max_reprojection_px
    assert r.status.startswith("board tag rejected: stereo reprojection error")
    # the right image's corners of a tag in front of the left camera but to its left: crossed disparity -> behind
    r = pipe.process_corners({0: bl}, {0: bl + (30.0, 0.0)}, 0.0)
    assert "behind a camera" in r.status and r.tags["board"].T_left_tag is None


def test_pipeline_refuses_bad_settings(cal):
    with pytest.raises(ConfigError, match="unknown tag id 600"):
        StereoTagPipeline(cal, [BOARD, Fiducial("x", 600, 0.1)])
    with pytest.raises(ConfigError, match="ids must be unique"):
        StereoTagPipeline(cal, [BOARD, Fiducial("other", 0, 0.1)])
    with pytest.raises(ConfigError, match="names must be unique"):
        StereoTagPipeline(cal, [BOARD, Fiducial("board", 3, 0.1)])
    with pytest.raises(ConfigError, match="wrist='hand' is not a fiducial name; valid: board, wrist"):
        StereoTagPipeline(cal, [BOARD, WRIST], wrist="hand")
    with pytest.raises(ConfigError, match="needs|need"):
        StereoTagPipeline(cal, [BOARD, WRIST], detector=TagDetector([0]))
    with pytest.raises(ConfigError, match="StereoCalibration"):
        StereoTagPipeline(K, [BOARD])
    with pytest.raises(ConfigError, match="pose_method"):
        StereoTagPipeline(cal, [BOARD, WRIST], pose_method="mono")
    with pytest.raises(ConfigError, match="at least one"):
        StereoTagPipeline(cal, [])
    with pytest.raises(ConfigError, match="unknown refinement 'best'; valid: edges"):
        TagDetector([0], refinement="best")
    with pytest.raises(ConfigError, match="unknown tag id 587"):
        TagDetector([0, 587])
    single = StereoTagPipeline(cal, [BOARD], board="board", wrist=None)
    bl, br = stereo_corners(cal, BOARD, facing(1.0))
    r = single.process_corners({0: bl}, {0: br}, 1.0)
    assert r.ok and r.T_board_wrist is None and r.wrist is None


def test_pipeline_refuses_bad_corners_and_stamps(pipe):
    with pytest.raises(PerceptionError, match=r"corners_left\[0\] must be \(4, 2\)"):
        pipe.process_corners({0: np.zeros((3, 2))}, {}, 0.0)
    with pytest.raises(PerceptionError, match="mapping"):
        pipe.process_corners([np.zeros((4, 2))], {}, 0.0)
    with pytest.raises(PerceptionError, match="stamp"):
        pipe.process_corners({}, {}, math.nan)
    with pytest.raises(PerceptionError, match="stamp"):
        pipe.process_corners({}, {}, "now")
