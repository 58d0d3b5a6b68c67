"""The projection mode (wbc.sim.tag_projection): exact geometry, visibility, the noise and dropout model's statistics,
seeding, bad input, the committed fit, and the quick variants of the fit and benchmark scripts."""

from __future__ import annotations

import inspect
import json
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest
from scipy import stats
from wbc.sim import VisionRig
from wbc.sim.tag_projection import (
    DEFAULT_NOISE_PATH,
    ProjectionNoise,
    TagNoise,
    TagProjector,
    quad_axes,
)
from wbc.sim.tags import BOARD_TAG, WRIST_TAG
from wbc.sim.vision_rig import tag_in_view

from wbc.errors import ConfigError

ROOT = pathlib.Path(__file__).resolve().parents[2]
NO_GL = "no OpenGL backend works"
SIZES = {BOARD_TAG.tag_id: BOARD_TAG.black_size, WRIST_TAG.tag_id: WRIST_TAG.black_size}
#: a two-sided probability for the statistical checks below: a correct implementation fails one of them with
#: probability about this (they are seeded, so in fact never)
ALPHA = 1e-4


@pytest.fixture(scope="module")
def rig():
    r = VisionRig(seed=0, degradation=None, wrist_tag=True)      # no rendering here: poses and true corners only
    yield r
    r.close()


def _T_left(rig: VisionRig, distance: float, angle: float = 0.0, offset=(0.0, 0.0)) -> np.ndarray:
    """T_left_tag of a tag posed in the pair's view (pair frame = left camera frame shifted by half the baseline)."""
    T = tag_in_view(distance, angle, offset)
    T[0, 3] += 0.5 * rig.camera_model.baseline
    return T


def _noise(sigma: float, centre: float, p: float = 1.0, bias=None, tag_id: int | None = None) -> ProjectionNoise:
    """A model with constant tables (two nodes), optionally with tables of its own for ``tag_id``."""
    tags = {}
    if tag_id is not None:
        b = np.broadcast_to(np.zeros((4, 2)) if bias is None else np.asarray(bias, dtype=float), (2, 4, 2))
        tags[tag_id] = TagNoise((sigma,) * 2, (centre,) * 2, (p,) * 2,
                                tuple(tuple(tuple(float(v) for v in c) for c in row) for row in b))
    return ProjectionNoise(size_px=(10.0, 500.0), sigma_px=(sigma,) * 2, sigma_centre_px=(centre,) * 2,
                           p_detect=(p,) * 2, tags=tags)


#: certain detection from 20 px of narrow width, none below 10 px, no noise
VISIBLE = ProjectionNoise(size_px=(10.0, 20.0), sigma_px=(0.0, 0.0), sigma_centre_px=(0.0, 0.0), p_detect=(0.0, 1.0))


# ---------------------------------------------------------------------------------------------------- geometry
def test_exact_projection_equals_the_rigs_true_corners(rig):
    proj = TagProjector(rig.camera_model, 0, ProjectionNoise.exact())
    worst = 0.0
    for distance, angle, offset in ((1.5, 0.0, (0.0, 0.0)), (0.6, 35.0, (0.05, -0.02)), (3.0, -60.0, (0.1, 0.1))):
        rig.place(distance, angle, offset)
        rig.place_wrist_tag(0.5, 20.0, (0.1, -0.05))
        poses = {BOARD_TAG.tag_id: rig.T_left_tag("board"), WRIST_TAG.tag_id: rig.T_left_tag("wrist")}
        for out in (proj.observe(poses, SIZES), proj.project(poses, SIZES)):
            for camera, corners in zip(("left", "right"), out, strict=True):
                assert set(corners) == {BOARD_TAG.tag_id, WRIST_TAG.tag_id}
                for tag, spec in (("board", BOARD_TAG), ("wrist", WRIST_TAG)):
                    err = np.abs(corners[spec.tag_id] - rig.projected_corners(tag, camera)).max()
                    worst = max(worst, err)
    assert worst < 1e-9, worst


def test_corner_order_is_opencvs(rig):
    proj = TagProjector(rig.camera_model, 0, ProjectionNoise.exact())
    left, right = proj.project({0: _T_left(rig, 1.0)}, SIZES)
    for c in (left[0], right[0]):
        tl, tr, br, bl = c
        assert tl[0] < tr[0] and bl[0] < br[0]          # left corners left of the right ones (x right)
        assert tl[1] < bl[1] and tr[1] < br[1]          # top corners above (y down)
    # the tag turned 90 deg (anticlockwise, seen from the front) about its face normal: its top-left corner is now
    # where the bottom-left one was, and so on round (the code, not the image position, tells the order)
    T = _T_left(rig, 1.0)
    R90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    T[:3, :3] = T[:3, :3] @ R90
    turned, _ = proj.project({0: T}, SIZES)
    np.testing.assert_allclose(turned[0], np.roll(left[0], 1, axis=0), atol=1e-9)


@pytest.mark.parametrize("case", ["behind", "facing away", "out of the image", "one corner out", "edge-on"])
def test_a_tag_a_camera_cannot_see_is_not_seen(rig, case):
    proj = TagProjector(rig.camera_model, 0, VISIBLE)
    assert 0 in proj.observe({0: _T_left(rig, 1.0)}, SIZES)[0]
    T = _T_left(rig, 1.0)
    if case == "behind":
        T[2, 3] = -1.0
    elif case == "facing away":
        T[:3, :3] = T[:3, :3] @ np.diag([-1.0, 1.0, -1.0])        # turned 180 deg about its vertical axis
    elif case == "out of the image":
        T[0, 3] = 3.0
    elif case == "one corner out":
        # just past the right border in the left image: the right corners out by a pixel, the left ones in
        cm = rig.camera_model
        half = BOARD_TAG.black_size / 2.0
        T[0, 3] = (cm.width - 1 - cm.cx) * T[2, 3] / cm.fx - half + 1.0 * T[2, 3] / cm.fx
    elif case == "edge-on":                                 # turned 88 deg: a sliver a few pixels wide
        c, s = math.cos(math.radians(88.0)), math.sin(math.radians(88.0))
        T[:3, :3] = T[:3, :3] @ np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    left, right = proj.observe({0: T}, SIZES)
    assert 0 not in left
    if case != "one corner out":
        assert 0 not in right
    else:                                                   # the right camera sees it 12 cm further left: in view
        assert 0 in right
    if case != "edge-on":                                   # in view, but too narrow to be detected
        assert proj.project({0: T}, SIZES)[0] == {}


def test_the_margin_counts(rig):
    cm = rig.camera_model
    T = _T_left(rig, 1.0)
    half = BOARD_TAG.black_size / 2.0
    T[0, 3] = (cm.width - 1 - cm.cx - 2.0) * T[2, 3] / cm.fx - half    # right corners 2 px inside the border
    assert 0 in TagProjector(cm, 0, ProjectionNoise.exact(), margin_px=1.0).project({0: T}, SIZES)[0]
    assert 0 not in TagProjector(cm, 0, ProjectionNoise.exact(), margin_px=3.0).project({0: T}, SIZES)[0]


# ---------------------------------------------------------------------------------------------------- statistics
def _errors(proj: TagProjector, T: np.ndarray, n: int, tag_id: int = 0) -> tuple[np.ndarray, np.ndarray, int]:
    """(m, 2 cameras, 4, 2) corner errors in the quad axes (alpha, beta) of the m frames both cameras saw, the
    per-camera seen counts (2,), and n."""
    exact = TagProjector(proj.camera_model, 0, ProjectionNoise.exact()).project({tag_id: T}, SIZES)
    a, b, _, _ = quad_axes(np.stack([exact[0][tag_id], exact[1][tag_id]]))
    errs, seen = [], np.zeros(2, dtype=int)
    for _ in range(n):
        out = proj.observe({tag_id: T}, SIZES)
        for c in (0, 1):
            seen[c] += tag_id in out[c]
        if all(tag_id in o for o in out):
            e = np.stack([out[c][tag_id] - exact[c][tag_id] for c in (0, 1)])          # (2, 4, 2)
            M = np.stack([np.column_stack([a[c], b[c]]) for c in (0, 1)])             # (2, 2, 2)
            errs.append(np.einsum("cij,ckj->cki", np.linalg.inv(M), e))
    return np.array(errs), seen, n


def _chi2_bounds(dof: int) -> tuple[float, float]:
    return stats.chi2.ppf(ALPHA / 2, dof) / dof, stats.chi2.ppf(1 - ALPHA / 2, dof) / dof


def test_noise_statistics_match_the_model(rig):
    """Per corner and axis the error's variance is sigma^2 and that of the four corners' mean sigma_centre^2; the
    mean is zero. With N frames x 2 cameras x 4 corners x 2 axes the variance estimates are chi2 with that many
    degrees of freedom (corners of one frame are correlated, so the per-corner test uses the frames' count): the
    bounds are its ALPHA quantiles, about +-5 % on sigma here."""
    sigma, centre = 0.3, 0.2
    proj = TagProjector(rig.camera_model, np.random.default_rng(4), _noise(sigma, centre))
    e, _, _ = _errors(proj, _T_left(rig, 1.5), 3000)
    n = e.shape[0]
    assert n == 3000
    lo, hi = _chi2_bounds(n)
    for c in (0, 1):
        for axis in (0, 1):
            var_corner = np.mean(e[:, c, :, axis] ** 2, axis=0)                 # (4,) each over n frames
            assert np.all((lo * sigma**2 <= var_corner) & (var_corner <= hi * sigma**2)), var_corner
            var_centre = np.mean(e[:, c, :, axis].mean(axis=1) ** 2)
            assert lo * centre**2 <= var_centre <= hi * centre**2, var_centre
    z = stats.norm.ppf(1 - ALPHA / 2)
    assert np.all(np.abs(e.mean(axis=0)) <= z * sigma / math.sqrt(n))
    # independent between the cameras and between the axes
    r = np.corrcoef(e[:, 0, :, 0].mean(axis=1), e[:, 1, :, 0].mean(axis=1))[0, 1]
    assert abs(r) <= z / math.sqrt(n)


def test_a_tags_bias_table_is_its_mean_error(rig):
    bias = np.array([[0.3, -0.1], [0.0, 0.2], [-0.25, 0.05], [0.1, 0.0]])
    noise = _noise(0.1, 0.05, bias=bias, tag_id=0)
    proj = TagProjector(rig.camera_model, np.random.default_rng(5), noise)
    e, _, _ = _errors(proj, _T_left(rig, 2.0, 30.0), 1500)
    z = stats.norm.ppf(1 - ALPHA / 2)
    np.testing.assert_array_less(np.abs(e.mean(axis=0) - bias), z * 0.1 / math.sqrt(e.shape[0]))
    # another tag id has no bias table: the default's zero bias
    e1, _, _ = _errors(TagProjector(rig.camera_model, np.random.default_rng(6), noise), _T_left(rig, 0.8), 1500,
                       tag_id=1)
    np.testing.assert_array_less(np.abs(e1.mean(axis=0)), z * 0.1 / math.sqrt(e1.shape[0]))
    np.testing.assert_allclose(noise.bias(50.0, 60.0, 0), bias)
    np.testing.assert_array_equal(noise.bias(50.0, 60.0, 7), np.zeros((4, 2)))


def test_p_detect_is_honoured_per_camera(rig):
    p, n = 0.3, 4000
    proj = TagProjector(rig.camera_model, np.random.default_rng(7), _noise(0.1, 0.05, p=p))
    e, seen, _ = _errors(proj, _T_left(rig, 1.0), n)
    lo, hi = stats.binom.ppf(ALPHA / 2, n, p), stats.binom.ppf(1 - ALPHA / 2, n, p)
    assert np.all((lo <= seen) & (seen <= hi)), seen
    both = e.shape[0]                                  # the cameras draw independently: p^2 of the frames
    assert stats.binom.ppf(ALPHA / 2, n, p * p) <= both <= stats.binom.ppf(1 - ALPHA / 2, n, p * p), both


def test_a_turned_tag_is_detected_less_often(rig):
    n = 4000
    noise = ProjectionNoise(size_px=(10.0, 500.0), sigma_px=(0.1, 0.1), sigma_centre_px=(0.05, 0.05),
                            p_detect=(1.0, 1.0), aspect=(1.0, 2.0), aspect_sigma=(1.0, 1.0), aspect_centre=(1.0, 1.0),
                            aspect_detect=(1.0, 0.4))
    T = _T_left(rig, 1.0, 60.0)
    exact = TagProjector(rig.camera_model, 0, ProjectionNoise.exact()).project({0: T}, SIZES)
    _, seen, _ = _errors(TagProjector(rig.camera_model, np.random.default_rng(8), noise), T, n)
    for c in (0, 1):
        _, _, w_a, w_b = quad_axes(exact[c][0])
        p = float(noise.p(min(w_a, w_b), aspect=max(w_a, w_b) / min(w_a, w_b)))
        assert 0.3 < p < 0.7                            # a turn of 60 deg: r about 1.8, q about 0.5
        assert stats.binom.ppf(ALPHA / 2, n, p) <= seen[c] <= stats.binom.ppf(1 - ALPHA / 2, n, p), (seen, p)


def test_tables_interpolate_piecewise_linearly_and_clamp():
    noise = ProjectionNoise(size_px=(20.0, 40.0, 80.0), sigma_px=(0.4, 0.2, 0.1), sigma_centre_px=(0.2, 0.1, 0.05),
                            p_detect=(0.0, 1.0, 1.0), aspect=(1.0, 2.0), aspect_sigma=(1.0, 1.5),
                            aspect_centre=(1.0, 2.0), aspect_detect=(1.0, 0.5))
    assert noise.sigma(30.0) == pytest.approx(0.3)
    assert noise.sigma(10.0) == pytest.approx(0.4) and noise.sigma(1e3) == pytest.approx(0.1)
    assert noise.p(25.0) == pytest.approx(0.25) and noise.p(5.0) == 0.0
    np.testing.assert_allclose(noise.sigma_centre([20.0, 60.0]), [0.2, 0.075])
    assert noise.aspect_factors(1.5) == pytest.approx((1.25, 1.5))
    assert noise.p(60.0, aspect=1.5) == pytest.approx(0.75) and noise.p(60.0, aspect=0.5) == 1.0
    assert noise.sigma(30.0, tag_id=5) == noise.sigma(30.0)       # no tables of its own: the default


def test_the_same_seed_gives_the_same_corners(rig):
    poses = {0: _T_left(rig, 2.5, 20.0), 1: _T_left(rig, 0.9, -10.0, (0.1, 0.0))}
    runs = []
    for seed in (3, 3, 4):
        proj = TagProjector(rig.camera_model, seed)
        runs.append([proj.observe(poses, SIZES) for _ in range(5)])
    flat = [[(c, k, v.tolist()) for frame in run for c, d in enumerate(frame) for k, v in sorted(d.items())]
            for run in runs]
    assert flat[0] == flat[1]
    assert flat[0] != flat[2]


# ---------------------------------------------------------------------------------------------------- bad input
def test_bad_input_is_a_config_error(rig):
    cm = rig.camera_model
    proj = TagProjector(cm, 0, ProjectionNoise.exact())
    T = _T_left(rig, 1.0)
    with pytest.raises(ConfigError, match="no black_size for tag id 5"):
        proj.observe({5: T}, SIZES)
    sheared = T.copy()
    sheared[0, 1] = 0.3
    with pytest.raises(ConfigError, match="not a rigid transform"):
        proj.observe({0: sheared}, SIZES)
    with pytest.raises(ConfigError, match="finite"):
        proj.observe({0: np.full((4, 4), np.nan)}, SIZES)
    with pytest.raises(ConfigError, match="black_size"):
        proj.observe({0: T}, {0: -0.1})
    with pytest.raises(ConfigError, match="mapping"):
        proj.observe([T], SIZES)
    with pytest.raises(ConfigError, match="rng"):
        TagProjector(cm, "seed")
    with pytest.raises(ConfigError, match="camera_model"):
        TagProjector(object(), 0)
    with pytest.raises(ConfigError, match="noise"):
        TagProjector(cm, 0, noise={"sigma": 1})
    with pytest.raises(ConfigError, match="margin_px"):
        TagProjector(cm, 0, margin_px=-1.0)
    assert proj.observe({}, SIZES) == ({}, {})


def _model_dict() -> dict:
    return ProjectionNoise(size_px=(20.0, 40.0), sigma_px=(0.3, 0.2), sigma_centre_px=(0.1, 0.1),
                           p_detect=(0.5, 1.0), meta={"degradation": [0.4, 1.5, 5.0]}).to_dict()


@pytest.mark.parametrize("spoil, message", [
    (lambda d: d.update(format="something else"), "format"),
    (lambda d: d.pop("default"), "lacks 'default'"),
    (lambda d: d.update(size_px=[40.0, 20.0]), "strictly increasing"),
    (lambda d: d["default"].update(sigma_px=[0.3]), "one value per node"),
    (lambda d: d["default"].update(p_detect=[0.5, 1.5]), r"\[0, 1\]"),
    (lambda d: d["default"].update(sigma_centre_px=[0.5, 0.1]), "cannot exceed"),
    (lambda d: d["default"].update(sigma_px=[-0.1, 0.2]), r"\[0, inf\]"),
    (lambda d: d.update(tags={"0": {"sigma_px": [0.1, 0.1]}}), "lacks sigma_centre_px, p_detect"),
    (lambda d: d.update(tags={"x": d["default"]}), "tag ids"),
    (lambda d: d.update(aspect={"nodes": [1.0]}), "aspect"),
])
def test_a_bad_noise_file_is_a_config_error(tmp_path, spoil, message):
    d = _model_dict()
    ProjectionNoise.from_dict(d)                                       # the unspoilt one loads
    spoil(d)
    path = tmp_path / "noise.json"
    path.write_text(json.dumps(d))
    with pytest.raises(ConfigError, match=message):
        ProjectionNoise.load(path)


def test_a_missing_or_broken_noise_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot read.*fit_projection_noise"):
        ProjectionNoise.load(tmp_path / "none.json")
    (tmp_path / "broken.json").write_text("{not json")
    with pytest.raises(ConfigError, match="not valid JSON"):
        ProjectionNoise.load(tmp_path / "broken.json")


def test_a_model_survives_its_json(tmp_path):
    noise = ProjectionNoise.from_dict(_model_dict())
    path = tmp_path / "noise.json"
    path.write_text(json.dumps(noise.to_dict()))
    assert ProjectionNoise.load(path) == noise


# ---------------------------------------------------------------------------------------------------- the fit
def _check_tables(noise: ProjectionNoise) -> None:
    tables = [noise] + list(noise.tags.values())
    def monotone(v) -> bool:                            # either way: the data choose (the script fits both)
        d = np.diff(v)
        return bool(np.all(d >= 0.0) or np.all(d <= 0.0))

    for t in tables:
        assert np.all(np.diff(t.p_detect) >= 0.0), t.p_detect
        assert monotone(t.sigma_px), t.sigma_px
        assert monotone(t.sigma_centre_px), t.sigma_centre_px
        assert np.all(np.asarray(t.sigma_centre_px) <= np.asarray(t.sigma_px))
        assert 0.0 <= min(t.p_detect) and max(t.p_detect) <= 1.0


def test_the_committed_fit_is_valid_and_current():
    noise = ProjectionNoise.load()
    _check_tables(noise)
    assert {BOARD_TAG.tag_id, WRIST_TAG.tag_id} <= set(noise.tags)
    assert noise.meta["refinement"] == "edges"
    assert "--quick" not in noise.meta["source"]
    rig_default = inspect.signature(VisionRig.__init__).parameters["degradation"].default
    assert noise.meta["degradation"] == list(rig_default), (
        "the committed projection noise was fitted with another image degradation than the rig's default: rerun "
        "examples/fit_projection_noise.py")
    # the model's broad shape: detects large face-on tags, loses small ones, and strongly turned ones more often
    assert noise.p(150.0) > 0.95 and noise.p(16.0) < 0.1
    assert noise.p(60.0, aspect=2.0) < noise.p(60.0)
    assert np.all(np.diff(noise.aspect_detect) <= 0.0) and max(noise.aspect_detect) <= 1.0
    assert noise.sigma(40.0) > 0.0
    assert DEFAULT_NOISE_PATH.name == "projection_noise.json"


def _run(script: str, *args: str) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / script), *args], capture_output=True, text=True,
                          timeout=300, cwd=ROOT)
    if proc.returncode != 0 and NO_GL in proc.stderr:
        pytest.skip(f"optional hardware: no OpenGL for offscreen rendering ({proc.stderr.strip().splitlines()[-1]})")
    return proc


@pytest.mark.subprocess
@pytest.mark.slow
def test_fit_script_quick_writes_a_valid_model(tmp_path):
    out = tmp_path / "noise.json"
    proc = _run("fit_projection_noise.py", "--quick", "--out", str(out))
    assert proc.returncode == 0, proc.stderr[-3000:]
    d = json.loads(out.read_text())
    assert d["format"] == "wbc.sim.tag_projection/1" and d["refinement"] == "edges"
    assert d["degradation"] == list(inspect.signature(VisionRig.__init__).parameters["degradation"].default)
    noise = ProjectionNoise.load(out)
    _check_tables(noise)
    assert set(noise.tags) == {BOARD_TAG.tag_id, WRIST_TAG.tag_id}
    assert noise.sigma(40.0) > 0.0
    assert "| w [px] |" in out.with_suffix(".md").read_text()


@pytest.mark.subprocess
@pytest.mark.slow
def test_benchmark_script_quick(tmp_path):
    proc = _run("benchmark_vision.py", "--quick", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr[-3000:]
    res = json.loads((tmp_path / "benchmark_vision.json").read_text())
    for mode, stages in (("rendered", ("render", "degrade", "detect_full", "detect_window", "triangulate", "fit",
                                       "total")), ("projection", ("project", "process_corners", "total"))):
        for stage in stages:
            s = res[mode][stage]
            assert 0.0 < s["median_ms"] <= s["p99_ms"], (mode, stage, s)
    assert res["projection"]["both_tags_posed"] > 0.9
    assert "| projection | total |" in (tmp_path / "benchmark_vision.md").read_text()
