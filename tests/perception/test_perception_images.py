"""wbc.perception on synthetic stereo images rendered here without the simulator: detection (ids, corner order,
sub-pixel accuracy), triangulated position and orientation, the pipeline's statuses, windowed detection, image
validation, and lens distortion.

The renderer draws a 36h11 tag (black square plus a one-cell white border) onto a grey background by the exact
homography of its pose through each camera, supersampled 4x and area-averaged. Pixel centres are OpenCV's: texture
pixel i covers [i, i + 1) in texture units, its centre is at i + 0.5.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from wbc.perception import REFINEMENTS, Fiducial, PerceptionError, StereoCalibration, StereoTagPipeline, TagDetector

F = 788.4
W, H = 1024, 768
K = np.array([[F, 0.0, 511.5], [0.0, F, 383.5], [0.0, 0.0, 1.0]])
T_LR = np.eye(4)
T_LR[0, 3] = 0.12                     # right camera 12 cm to the +x of the left
T_RL = np.linalg.inv(T_LR)
BOARD = Fiducial("board", 0, 0.127)
WRIST = Fiducial("wrist", 1, 0.05)
BACKGROUND = 128
SUPERSAMPLE = 4
_DICT = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)


# ---------------------------------------------------------------- synthetic renders

def facing(d: float, x: float = 0.0, y: float = 0.0, yaw: float = 0.0, pitch: float = 0.0,
           roll: float = 0.0) -> np.ndarray:
    """T_cam_tag: tag centre at (x, y, d), its face towards the camera, turned by yaw/pitch/roll about its y/x/z."""
    R = np.diag([1.0, -1.0, -1.0])
    for axis, angle in (((0, 1, 0), yaw), ((1, 0, 0), pitch), ((0, 0, 1), roll)):
        R = R @ cv2.Rodrigues(np.array(axis, dtype=np.float64) * angle)[0]
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = (x, y, d)
    return T


def project(T_cam_tag: np.ndarray, pts: np.ndarray, K_: np.ndarray = K) -> np.ndarray:
    p = pts @ T_cam_tag[:3, :3].T + T_cam_tag[:3, 3]
    uv = p @ K_.T
    return uv[:, :2] / uv[:, 2:]


def tag_texture(tag_id: int, c: int) -> np.ndarray:
    """(10 c, 10 c) uint8: the 8 x 8-cell black square of 36h11 ``tag_id`` inside a one-cell white border."""
    black = cv2.aruco.generateImageMarker(_DICT, tag_id, 8 * c, borderBits=1)
    return cv2.copyMakeBorder(black, c, c, c, c, cv2.BORDER_CONSTANT, value=255)


def render(tags, K_: np.ndarray = K) -> np.ndarray:
    """(H, W) uint8 grey image of ``tags`` = [(Fiducial, T_cam_tag)] through the pinhole camera ``K_``."""
    img = np.full((H, W), BACKGROUND, np.uint8)
    for fid, T in tags:
        total = fid.black_size * 10.0 / 8.0
        quad = project(T, Fiducial("printed", fid.tag_id, total).corners(), K_)
        side = np.max(np.linalg.norm(quad - np.roll(quad, -1, axis=0), axis=1))
        c = int(np.clip(np.ceil(side * SUPERSAMPLE * 1.5 / 10.0), 4, 200))   # texture finer than the render
        n = 10 * c
        # texture pixel (a, b) -> tag plane (x, y, 1): x = ((a + 0.5) / n - 0.5) total, y = (0.5 - (b + 0.5) / n) total
        A = np.array([[total / n, 0.0, (0.5 / n - 0.5) * total], [0.0, -total / n, (0.5 - 0.5 / n) * total],
                      [0.0, 0.0, 1.0]])
        Hm = K_ @ np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]]) @ A
        lo = np.maximum(np.floor(quad.min(axis=0)).astype(int) - 3, 0)
        hi = np.minimum(np.ceil(quad.max(axis=0)).astype(int) + 4, (W, H))
        if np.any(hi <= lo):
            continue
        # supersampled patch: its pixel (X, Y) has its centre at image (x, y) = ((X + 0.5) / s - 0.5 + lo)
        s = SUPERSAMPLE
        S = np.array([[s, 0.0, 0.5 * s - 0.5 - s * lo[0]], [0.0, s, 0.5 * s - 0.5 - s * lo[1]], [0.0, 0.0, 1.0]])
        size = (int(hi[0] - lo[0]) * s, int(hi[1] - lo[1]) * s)
        patch = cv2.resize(img[lo[1]:hi[1], lo[0]:hi[0]], size, interpolation=cv2.INTER_NEAREST)
        cv2.warpPerspective(tag_texture(fid.tag_id, c), S @ Hm, size, dst=patch, flags=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_TRANSPARENT)
        img[lo[1]:hi[1], lo[0]:hi[0]] = cv2.resize(patch, (int(hi[0] - lo[0]), int(hi[1] - lo[1])),
                                                   interpolation=cv2.INTER_AREA)
    return img


def stereo(tags_left):
    """(left, right) images of ``tags_left`` = [(Fiducial, T_left_tag)]."""
    return render(tags_left), render([(f, T_RL @ T) for f, T in tags_left])


def degrade(img: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """NOTES' real-camera look: contrast x0.4 about mid-grey, Gaussian blur sigma 1.5 px, pixel noise sigma 5."""
    f = cv2.GaussianBlur(127.5 + 0.4 * (img.astype(np.float32) - 127.5), (0, 0), 1.5)
    f += 5.0 * rng.standard_normal(f.shape).astype(np.float32)
    return np.clip(np.rint(f), 0, 255).astype(np.uint8)


def distort_image(img: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """What a lens with OpenCV distortion ``dist`` (and K) sees of the ideal pinhole image ``img``."""
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    src = cv2.undistortPoints(np.column_stack([u.ravel(), v.ravel()]).reshape(-1, 1, 2), K, dist, P=K,
                              criteria=(cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 30, 1e-4)).reshape(H, W, 2)
    return cv2.remap(img, src[..., 0].astype(np.float32), src[..., 1].astype(np.float32), cv2.INTER_LINEAR,
                     borderValue=BACKGROUND)


def angle_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    return math.degrees(math.acos(np.clip((np.trace(R_a.T @ R_b) - 1.0) / 2.0, -1.0, 1.0)))


@pytest.fixture(scope="module")
def cal() -> StereoCalibration:
    return StereoCalibration(K, K, T_LR, (W, H))


@pytest.fixture(scope="module")
def pipe(cal) -> StereoTagPipeline:
    return StereoTagPipeline(cal, [BOARD, WRIST])


@pytest.fixture(scope="module")
def docking():
    """Board tag at 1.5 m and wrist tag at 1.0 m, both turned: poses and clean images."""
    T_lb = facing(1.5, 0.05, 0.1, yaw=0.25, pitch=-0.15, roll=0.1)
    T_lw = facing(1.0, -0.15, -0.05, yaw=-0.4, pitch=0.3, roll=-0.3)
    return T_lb, T_lw, stereo([(BOARD, T_lb), (WRIST, T_lw)])


# ---------------------------------------------------------------- detection

def test_renderer_places_the_tag_where_the_camera_projects_it():
    T = facing(1.0)
    img = render([(BOARD, T)])
    u0, v0 = project(T, np.zeros((1, 3)))[0]
    assert img[int(round(v0)), int(round(u0))] < 20 or img[int(round(v0)), int(round(u0))] > 235
    half = F * 0.127 / 2.0  # the black square's half edge [px]
    assert img[int(v0), int(u0 - half - 3)] > 235   # white border just outside the black square
    assert img[int(v0), int(u0 - half + 3)] < 20    # black border just inside
    assert img[int(v0), int(u0 - 1.25 * half - 3)] == BACKGROUND


@pytest.mark.parametrize("refinement", REFINEMENTS)
def test_detects_the_requested_ids_with_corners_in_tag_order(refinement):
    T_b = facing(1.2, -0.1, 0.0, yaw=0.3, roll=0.6)    # rolled 34 deg: the order is not the image axes'
    T_w = facing(0.8, 0.15, 0.05, pitch=-0.3, roll=-2.5)
    T_other = facing(1.0, 0.1, -0.2)
    img = render([(BOARD, T_b), (WRIST, T_w), (Fiducial("other", 5, 0.05), T_other)])
    found = TagDetector([0, 1], refinement=refinement).detect(img)
    assert set(found) == {0, 1}                       # id 5 is in view but not asked for
    tol = 2.5 if refinement in ("none", "aruco-subpix") else 0.3
    for tag_id, fid, T in ((0, BOARD, T_b), (1, WRIST, T_w)):
        c = found[tag_id]
        assert c.shape == (4, 2) and c.dtype == np.float64
        err = np.linalg.norm(c - project(T, fid.corners()), axis=1)
        assert np.max(err) < tol, (refinement, tag_id, err)
        # each corner is nearer its own projection than any other corner's: the order is TL, TR, BR, BL
        truth = project(T, fid.corners())
        assert np.array_equal(np.argmin(np.linalg.norm(c[:, None] - truth[None], axis=2), axis=1), np.arange(4))


def test_default_refinement_is_sub_pixel_on_clean_images():
    det = TagDetector([0])
    assert det.refinement == REFINEMENTS[0] == "edges"
    for d in (0.6, 1.0, 2.0, 3.0):
        T = facing(d, 0.1, -0.05, yaw=0.3, pitch=0.2)
        err = np.linalg.norm(det.detect(render([(BOARD, T)]))[0] - project(T, BOARD.corners()), axis=1)
        assert np.max(err) < 0.3, (d, err)
        assert np.max(err) > 0.0


def test_rgb_images_give_the_grey_result():
    img = render([(BOARD, facing(1.0, yaw=0.2))])
    det = TagDetector([0])
    assert np.allclose(det.detect(np.dstack([img] * 3))[0], det.detect(img)[0], atol=1e-9)


@pytest.mark.parametrize(("image", "match"), [
    (np.zeros((H, W), np.float32), "uint8"),
    (np.zeros((H, W, 4), np.uint8), r"\(H, W, 3\) RGB"),
    (np.zeros((H, W, 1), np.uint8), r"\(H, W, 3\) RGB"),
    (np.zeros(W, np.uint8), r"\(H, W\)"),
    (np.zeros((480, 640), np.uint8), "640 x 480 px but the calibration is 1024 x 768"),
    ([[0, 1], [2, 3]], "numpy array"),
])
def test_bad_images_are_refused(cal, pipe, image, match):
    good = np.zeros((H, W), np.uint8)
    with pytest.raises(PerceptionError, match=match):
        pipe.process(image, good, 0.0)
    with pytest.raises(PerceptionError, match=match):
        pipe.process(good, image, 0.0)
    with pytest.raises(PerceptionError, match=match):
        TagDetector([0], image_size=(W, H)).detect(image)


def test_windowed_detection_matches_the_full_image_and_falls_back(docking):
    T_lb, T_lw, (left, _) = docking
    det = TagDetector([0, 1])
    full = det.detect(left)
    assert det.last_search == "full" and set(full) == {0, 1}
    windowed = det.detect(left, roi_hint=full)
    assert det.last_search == "window" and set(windowed) == {0, 1}
    for i in (0, 1):
        assert np.max(np.abs(windowed[i] - full[i])) < 0.05
    # the tags have moved far from the hinted windows: the full image is searched
    moved = render([(BOARD, facing(1.5, -0.5, -0.3)), (WRIST, facing(1.0, 0.3, 0.25))])
    found = det.detect(moved, roi_hint=full)
    assert det.last_search == "window+full" and set(found) == {0, 1}
    assert np.max(np.abs(found[0] - project(facing(1.5, -0.5, -0.3), BOARD.corners()))) < 0.3
    with pytest.raises(PerceptionError, match=r"roi_hint\[0\] must be \(4, 2\)"):
        det.detect(left, roi_hint={0: np.zeros((3, 2))})
    with pytest.raises(PerceptionError, match="camera must be"):
        det.detect(left, camera=(np.eye(2), np.zeros(5)))


# ---------------------------------------------------------------- stereo measurement

def test_clean_stereo_position_and_rotation_at_one_metre(pipe):
    T = facing(1.0, 0.08, -0.06, yaw=0.35, pitch=-0.2, roll=0.2)
    r = pipe.process(*stereo([(BOARD, T)]), stamp=3.0)
    board = r.tags["board"]
    assert board.seen_left and board.seen_right and board.T_left_tag is not None
    err_mm = np.linalg.norm(board.T_left_tag[:3, 3] - T[:3, 3]) * 1e3
    assert 0.0 < err_mm < 2.0
    assert angle_deg(board.T_left_tag[:3, :3], T[:3, :3]) < 0.5
    assert np.max(np.linalg.norm(board.points_left - (BOARD.corners() @ T[:3, :3].T + T[:3, 3]), axis=1)) < 4e-3
    assert board.reprojection_error_px < 0.3
    assert board.pixel_area == pytest.approx(1.0e4, rel=0.15)   # SPEC 5: about 1e4 px at 1 m
    assert r.status == "wrist tag not seen" and r.T_board_wrist is None


def test_wrist_in_board_frame_from_two_tags(pipe, docking):
    T_lb, T_lw, (left, right) = docking
    r = pipe.process(left, right, stamp=0.5)
    assert r.status == "ok"
    T_true = np.linalg.inv(T_lb) @ T_lw
    assert np.linalg.norm(r.T_board_wrist[:3, 3] - T_true[:3, 3]) < 5e-3
    assert angle_deg(r.T_board_wrist[:3, :3], T_true[:3, :3]) < 2.0
    hinted = pipe.process(left, right, stamp=0.6, hint=r)
    assert pipe.detector.last_search == "window"
    assert np.allclose(hinted.T_board_wrist, r.T_board_wrist, atol=1e-3)
    # a hint that missed the wrist tag does not stop the pipeline from finding it now
    board_only = pipe.process(*stereo([(BOARD, T_lb)]), stamp=0.7)
    assert board_only.status == "wrist tag not seen"
    back = pipe.process(left, right, stamp=0.8, hint=board_only)
    assert back.ok and pipe.detector.last_search == "full"
    # unless told not to search for missing tags: then only the board's windows are searched (a tracker's frames
    # between its searches for missing tags), and the board is measured as before
    tracked = pipe.process(left, right, stamp=0.9, hint=board_only, search_missing=False)
    assert pipe.detector.last_search == "window" and tracked.status == "wrist tag not seen"
    assert np.allclose(tracked.tags["board"].T_left_tag, back.tags["board"].T_left_tag, atol=1e-3)
    # a hint that saw no tag in an image gets that image searched whole all the same
    nothing = pipe.process(*stereo([]), stamp=1.0)
    assert nothing.status == "no tag seen"
    assert pipe.process(left, right, stamp=1.1, hint=nothing, search_missing=False).ok
    assert pipe.detector.last_search == "full"


@pytest.mark.parametrize(("x", "seen_by"), [(-0.55, "left"), (0.62, "right")])
def test_tag_seen_by_one_camera_only(pipe, x, seen_by):
    T = facing(1.0, x, 0.0)
    r = pipe.process(*stereo([(BOARD, T), (WRIST, facing(0.8, 0.05, 0.0))]), stamp=1.0)
    board = r.tags["board"]
    assert (board.seen_left, board.seen_right) == (seen_by == "left", seen_by == "right")
    assert board.T_left_tag is None and r.T_board_wrist is None
    assert r.status == f"board tag seen by the {seen_by} camera only"
    with pytest.raises(PerceptionError, match=f"{seen_by} camera only"):
        r.pose("board")


def test_no_tag_then_no_stale_pose(pipe, docking):
    _, _, (left, right) = docking
    rng = np.random.default_rng(0)
    blank = degrade(np.full((H, W), BACKGROUND, np.uint8), rng)
    seen = pipe.process(left, right, 1.0)
    assert seen.ok
    empty = pipe.process(blank, blank, 1.1, hint=seen)
    assert empty.status == "no tag seen" and empty.T_board_wrist is None and empty.stamp == 1.1
    assert not any(o.seen_left or o.seen_right or o.has_pose for o in empty.tags.values())
    with pytest.raises(PerceptionError, match="board tag not seen"):
        empty.pose("board")
    again = pipe.process(left, right, 1.2)
    assert again.ok and np.allclose(again.T_board_wrist, seen.T_board_wrist)


def test_degraded_images_at_docking_distance(pipe):
    """NOTES' degradation at 1.5 m: every pair detected, position spread of a few mm, orientation within degrees."""
    rng = np.random.default_rng(11)
    T = facing(1.5, 0.1, -0.05, yaw=0.2, pitch=0.15)
    left, right = stereo([(BOARD, T)])
    errs, angles = [], []
    for k in range(6):
        r = pipe.process(degrade(left, rng), degrade(right, rng), float(k))
        errs.append(r.pose("board")[:3, 3] - T[:3, 3])
        angles.append(angle_deg(r.pose("board")[:3, :3], T[:3, :3]))
    errs = np.array(errs)
    assert np.linalg.norm(errs.std(axis=0)) > 0.0          # the noise reaches the measurement
    assert np.max(np.linalg.norm(errs, axis=1)) < 6e-3
    assert max(angles) < 3.0


def test_lens_distortion_is_modelled(docking):
    dist = np.array([-0.15, 0.04, 0.0005, -0.0003, 0.0])
    cal = StereoCalibration(K, K, T_LR, (W, H), dist, dist)
    T = facing(1.0, 0.3, 0.15, yaw=0.2)                    # off-centre, where the lens bends most
    left, right = (distort_image(img, dist) for img in stereo([(BOARD, T)]))
    got = StereoTagPipeline(cal, [BOARD], wrist=None).process(left, right, 0.0)
    naive = StereoTagPipeline(StereoCalibration(K, K, T_LR, (W, H)), [BOARD], wrist=None).process(left, right, 0.0)
    err = np.linalg.norm(got.pose("board")[:3, 3] - T[:3, 3])
    err_naive = np.linalg.norm(naive.pose("board")[:3, 3] - T[:3, 3])
    assert err < 3e-3 and err_naive > 5.0 * err
    assert angle_deg(got.pose("board")[:3, :3], T[:3, :3]) < 1.0
