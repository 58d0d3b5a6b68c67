"""The simulation's stereo cameras (wbc.sim.cameras): camera model, one kept renderer per camera, trimmed drawing,
image degradation, and the error when no OpenGL backend works."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import cv2
import mujoco
import numpy as np
import pytest
import wbc.sim
from wbc.sim import MOBILE_WAM_XML, GroundTruth, Plant, PlantConfig
from wbc.sim import cameras as C
from wbc.sim.tags import BOARD_TAG, tag_corners

import wbc

NO_GL = "no OpenGL backend works"


def rendered(make):
    """``make()``, or an allowed skip when no GL context can be made (any other error propagates)."""
    try:
        return make()
    except wbc.ConfigError as e:
        if NO_GL not in str(e):
            raise
        pytest.skip(f"optional hardware: no OpenGL for offscreen rendering ({e})")


def _inline_model(body: str, size: str = "64 48", fovy: str = "45", fovy_right: str | None = None) -> mujoco.MjModel:
    w, h = size.split()
    right = f'<camera name="right" pos="0.1 0 3" fovy="{fovy_right or fovy}" resolution="{size}"/>'
    return mujoco.MjModel.from_xml_string(textwrap.dedent(f"""
        <mujoco><visual><global offwidth="{w}" offheight="{h}"/></visual><worldbody>
          <light pos="0 0 4" dir="0 0 -1"/>
          <camera name="left" pos="0 0 3" fovy="{fovy}" resolution="{size}"/>{right}
          {body}
        </worldbody></mujoco>"""))


# ------------------------------------------------------------------------------------------------ camera model
def test_camera_model_numbers_and_pose_against_the_plant_truth():
    plant = Plant(seed=0, pan_tilt=(-0.3, -0.25))
    cm = plant.camera_model
    assert isinstance(cm, C.StereoCameraModel)
    assert (cm.width, cm.height, cm.fovy_deg) == (1024, 768, pytest.approx(51.94))
    assert cm.fx == pytest.approx(788.4, abs=0.1) and cm.fy == cm.fx
    assert (cm.cx, cm.cy) == (511.5, 383.5)
    np.testing.assert_allclose(cm.K, [[cm.fx, 0, 511.5], [0, cm.fy, 383.5], [0, 0, 1]])
    for cam in ("left", "right"):
        np.testing.assert_allclose(plant.camera_intrinsics(cam), cm.K, atol=1e-12)
    assert cm.baseline == pytest.approx(0.12, abs=1e-12)
    # the nominal relative pose is the true one, at a panned and tilted head (a rigid mount): right is 12 cm to the
    # left camera's right (+x), same axes
    T_true = np.linalg.inv(GroundTruth(plant).camera_pose("left")) @ GroundTruth(plant).camera_pose("right")
    assert np.abs(T_true - np.eye(4)).max() > 0.1                      # not trivially the identity
    np.testing.assert_allclose(cm.T_left_right, T_true, atol=1e-12)
    np.testing.assert_allclose(cm.T_left_right[:3, 3], [0.12, 0.0, 0.0], atol=1e-12)
    # the same model from the robot description alone
    assert C.stereo_camera_model(mujoco.MjModel.from_xml_path(str(MOBILE_WAM_XML))) == cm
    # read-only value
    with pytest.raises(ValueError):
        cm.T_left_right[0, 3] = 1.0
    with pytest.raises(AttributeError):
        cm.fx = 1.0


def test_camera_model_rejects_bad_input():
    m = _inline_model("", fovy="45", fovy_right="50")
    with pytest.raises(wbc.ConfigError, match="differ"):
        C.stereo_camera_model(m)
    with pytest.raises(wbc.ConfigError, match="valid cameras: left, right"):
        C.stereo_camera_model(m, left="middle")
    with pytest.raises(wbc.ConfigError, match="unknown camera"):
        Plant(seed=0).camera_intrinsics("middle")
    with pytest.raises(wbc.ConfigError):
        C.StereoCameraModel.from_fovy(640, 480, 190.0, np.eye(4))
    bad = np.eye(4)
    bad[0, 1] = 0.5
    with pytest.raises(wbc.ConfigError, match="rigid"):
        C.StereoCameraModel.from_fovy(640, 480, 45.0, bad)
    with pytest.raises(wbc.ConfigError):
        C.StereoCameraModel.from_fovy(0, 480, 45.0, np.eye(4))
    with pytest.raises(wbc.ConfigError, match="offscreen buffer"):
        C.CameraRenderer(mujoco.MjModel.from_xml_string(
            '<mujoco><worldbody><camera name="c" resolution="1024 768"/></worldbody></mujoco>'), "c")
    with pytest.raises(wbc.ConfigError, match="msaa"):
        C.CameraRenderer(m, "left", msaa=-1)
    with pytest.raises(wbc.ConfigError, match="degradation"):
        C.StereoCameras(_inline_model(""), degradation=(0.4, 1.5))
    with pytest.raises(wbc.ConfigError, match="noise_sigma"):
        Plant(seed=0, config=PlantConfig(camera_degradation=(0.4, 1.5, -5.0)))


# ------------------------------------------------------------------------------------------------ degradation
def test_gaussian_noise_is_standard_normal():
    n = C.gaussian_noise(np.random.default_rng(0), (400_000,))
    assert n.dtype == np.float32 and n.shape == (400_000,)
    assert abs(n.mean()) < 0.01 and n.std() == pytest.approx(1.0, abs=0.01)
    for k, p in ((1.0, 0.682689), (2.0, 0.954500), (3.0, 0.997300)):
        assert np.mean(np.abs(n) < k) == pytest.approx(p, abs=0.004)
    kurtosis = np.mean(n.astype(float) ** 4) / np.mean(n.astype(float) ** 2) ** 2
    assert kurtosis == pytest.approx(3.0, abs=0.06)


def test_degrade_statistics_on_flat_and_edge_images():
    flat = np.full((256, 256, 3), 201, np.uint8)
    # contrast alone: scaled about mid-grey, rounded
    assert np.all(C.degrade(flat, 0.4, 0.0, 0.0, None) == round(127.5 + 0.4 * (201 - 127.5)))
    assert np.all(C.degrade(flat, 1.0, 1.5, 0.0, None) == 201)           # a blur keeps a flat image
    out = C.degrade(flat, 0.4, 1.5, 5.0, np.random.default_rng(1))
    assert out.dtype == np.uint8 and out.shape == flat.shape
    f = out.astype(float)
    assert f.mean() == pytest.approx(127.5 + 0.4 * 73.5, abs=0.05)
    assert f.std() == pytest.approx(np.sqrt(5.0**2 + 1.0 / 12.0), abs=0.05)   # noise, plus the rounding's 1/12
    # the blur: a step's derivative is the kernel, whose variance is sigma^2
    step = np.zeros((32, 64), np.uint8)
    step[:, 32:] = 255
    row = C.degrade(step, 1.0, 1.5, 0.0, None)[16].astype(float)
    assert row[0] == 0 and row[-1] == 255 and 0 < row[32] < 255
    k = np.diff(row)
    x = np.arange(k.size)
    mu = (k * x).sum() / k.sum()
    assert ((k * (x - mu) ** 2).sum() / k.sum()) == pytest.approx(1.5**2, abs=0.1)


def test_degrade_matches_the_reference_formula_and_is_seeded():
    img = np.random.default_rng(0).integers(0, 256, (48, 64, 3), dtype=np.uint8)
    ref = cv2.GaussianBlur((img.astype(np.float64) - 127.5) * 0.4 + 127.5, (0, 0), 1.5)
    clean = C.degrade(img, 0.4, 1.5, 0.0, None)
    assert np.abs(clean.astype(float) - ref).max() <= 0.51
    a = C.degrade(img, 0.4, 1.5, 5.0, np.random.default_rng(7))
    b = C.degrade(img, 0.4, 1.5, 5.0, np.random.default_rng(7))
    c = C.degrade(img, 0.4, 1.5, 5.0, np.random.default_rng(8))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert 4.5 < np.std(a.astype(float) - clean) < 5.5
    rng = np.random.default_rng(7)
    assert not np.array_equal(C.degrade(img, 0.4, 1.5, 5.0, rng), C.degrade(img, 0.4, 1.5, 5.0, rng))


def test_degrade_draws_gaussian_noise_and_a_degrader_turns_gl_rows_the_right_way_up():
    img = np.random.default_rng(3).integers(0, 256, (48, 64, 3), dtype=np.uint8)
    clean = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 1.5, borderType=cv2.BORDER_REFLECT_101)
    # the noise of a degraded image is gaussian_noise's, drawn from the same state
    n = C.gaussian_noise(np.random.default_rng(11), img.shape)
    ref = np.clip(0.4 * (clean - 127.5) + 127.5 + 5.0 * n, 0, 255)
    out = C.degrade(img, 0.4, 1.5, 5.0, np.random.default_rng(11)).astype(float)
    assert np.abs(out - ref).max() <= 0.51
    assert np.std(out - np.clip(0.4 * (clean - 127.5) + 127.5, 0, 255)) > 4.0      # the noise is there
    # a degrader fed GL's bottom-up rows with flip=True gives the image the right way up, with the same draws; it
    # keeps its buffer between images and returns a new array each time
    deg = C.ImageDegrader(0.4, 1.5, 5.0)
    up = deg(np.ascontiguousarray(img[::-1]), np.random.default_rng(11), flip=True)
    again = deg(np.ascontiguousarray(img[::-1]), np.random.default_rng(11), flip=True)
    assert up is not again and np.array_equal(up, again)
    assert np.abs(up.astype(int) - out).max() <= 1 and np.mean(up == out) > 0.999
    # a grey image and a non-contiguous view work too
    grey = np.ascontiguousarray(img[..., 0])
    assert deg(grey, np.random.default_rng(1)).shape == grey.shape
    assert np.array_equal(C.degrade(img[:, ::2], 0.4, 0.0, 0.0, None),
                          C.degrade(np.ascontiguousarray(img[:, ::2]), 0.4, 0.0, 0.0, None))


def test_degrade_validates_its_input():
    img = np.zeros((8, 8, 3), np.uint8)
    rng = np.random.default_rng(0)
    for args in ((-0.1, 1.5, 5.0), (0.4, -1.0, 5.0), (0.4, np.nan, 5.0), (0.4, 1.5, np.inf), (0.4, 1.5, "five")):
        with pytest.raises(wbc.ConfigError):
            C.degrade(img, *args, rng)
    with pytest.raises(wbc.ConfigError, match="uint8"):
        C.degrade(img.astype(np.float32), 0.4, 1.5, 5.0, rng)
    with pytest.raises(wbc.ConfigError, match="Generator"):
        C.degrade(img, 0.4, 1.5, 5.0, None)


# ------------------------------------------------------------------------------------------------ GL backends
def test_no_gl_backend_gives_a_config_error_naming_both_backends(monkeypatch):
    def fail(*args, **kwargs):
        raise RuntimeError("simulated: no context")

    for name in ("_mujoco_renderer", "_egl_renderer", "_osmesa_renderer"):
        monkeypatch.setattr(C, name, fail)
    plant = Plant(seed=0)
    with pytest.raises(wbc.ConfigError) as info:
        C.CameraRenderer(plant.model, "left")
    msg = str(info.value)
    for part in (NO_GL, "simulated: no context", "EGL", "OSMesa", "MUJOCO_GL=egl", "MUJOCO_GL=osmesa",
                 "PYOPENGL_PLATFORM=osmesa"):
        assert part in msg, part
    with pytest.raises(wbc.ConfigError, match=NO_GL):
        plant.camera_images()
    assert plant.cameras.renderers is None


def test_one_renderer_per_camera_kept_and_reused():
    plant = Plant(seed=0, pan_tilt=(-0.3, -0.25), config=PlantConfig(camera_degradation=None))
    try:
        left, right = rendered(plant.camera_images)
        renderers = plant.cameras.renderers
        assert len(renderers) == 2 and renderers[0] is not renderers[1]
        assert renderers[0].context is not renderers[1].context            # a GL context each
        assert [r.camera for r in renderers] == ["left", "right"] and all(r.trimmed for r in renderers)
        stamp = plant.camera_stamp
        for _ in range(40):                                                 # 80 ms: past one frame period
            plant.step()
        plant.camera_images()
        assert plant.camera_stamp > stamp
        assert plant.cameras.renderers is renderers
        assert all(a is b for a, b in zip(plant.cameras.renderers, renderers, strict=True))
        for img in (left, right):
            assert img.shape == (768, 1024, 3) and img.dtype == np.uint8 and img.flags.writeable
    finally:
        plant.close()
    assert plant.cameras.renderers is None and all(r.closed for r in renderers)
    with pytest.raises(wbc.ConfigError, match="closed"):
        renderers[0].render(plant.data)


def test_same_seed_same_degraded_frames():
    frames = []
    for seed in (5, 5, 6):
        plant = Plant(seed=seed, pan_tilt=(-0.3, -0.25))
        try:
            frames.append(rendered(plant.camera_images))
        finally:
            plant.close()
    np.testing.assert_array_equal(frames[0][0], frames[1][0])
    np.testing.assert_array_equal(frames[0][1], frames[1][1])
    assert not np.array_equal(frames[0][0], frames[2][0])
    assert not np.array_equal(frames[0][0], frames[0][1])


def test_trimmed_drawing_draws_what_a_camera_sees_and_the_tag_the_same():
    # a site and a group-2 geom in view: MuJoCo's default drawing shows both, the trimmed drawing neither
    m = _inline_model('<geom type="box" size="2 2 0.1" rgba="0.5 0.5 0.5 1"/>'
                      '<site pos="-0.4 0 1" size="0.3" rgba="1 0 0 1"/>'
                      '<geom pos="0.4 0 1" size="0.3" group="2" rgba="0 0 1 1" contype="0" conaffinity="0"/>')
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    with rendered(lambda: C.CameraRenderer(m, "left", trimmed=False)) as r:
        default = r.render(d)
    with C.CameraRenderer(m, "left") as r:
        trimmed = r.render(d)
    red = (default[..., 0] > 150) & (default[..., 1] < 80)
    blue = (default[..., 2] > 150) & (default[..., 0] < 80)
    assert red.sum() > 50 and blue.sum() > 50
    assert not np.any((trimmed[..., 0] > 150) & (trimmed[..., 1] < 80))
    assert not np.any((trimmed[..., 2] > 150) & (trimmed[..., 0] < 80))
    # the plant's view of the board: the trimmed drawing with the scene's 4x MSAA is the same image; without MSAA
    # (the default when trimmed) only polygon silhouettes change, not the tag's corners (texture features)
    plant = Plant(seed=0, pan_tilt=(-0.3, -0.25))
    assert plant.model.vis.quality.offsamples == 4
    images = []
    for trim, msaa in ((False, None), (True, 4), (True, None)):
        with C.CameraRenderer(plant.model, "left", trimmed=trim, msaa=msaa) as r:
            assert r.msaa == (0 if (trim and msaa is None) else 4)
            images.append(r.render(plant.data))
    assert plant.model.vis.quality.offsamples == 4                     # the model is left as it was
    default, trimmed_msaa, trimmed = images
    assert np.abs(default.astype(int) - trimmed_msaa).mean() < 0.05
    changed = np.any(default != trimmed, axis=2)
    assert 0 < changed.mean() < 0.01
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.cornerRefinementWinSize = 3
    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11), params)
    T_cw = np.linalg.inv(GroundTruth(plant).camera_pose("left"))
    T_wt = GroundTruth(plant).site_pose(BOARD_TAG.name)
    P = (T_cw @ T_wt)[:3] @ np.c_[tag_corners(BOARD_TAG.black_size), np.ones(4)].T
    uv = (plant.camera_model.K @ P).T
    uv = uv[:, :2] / uv[:, 2:]
    found = []
    for img in (default, trimmed):
        corners, ids, _ = det.detectMarkers(cv2.cvtColor(img, cv2.COLOR_RGB2GRAY))
        assert ids is not None and ids.ravel().tolist() == [BOARD_TAG.tag_id]
        assert np.abs(corners[0][0] - uv).max() < 1.0
        found.append(corners[0][0])
    assert np.abs(found[0] - found[1]).max() < 0.05


@pytest.mark.subprocess
def test_osmesa_fallback_when_egl_is_unavailable(tmp_path):
    """In a fresh process where EGL cannot be imported, the renderer falls back to OSMesa (if Mesa's OSMesa is
    installed); where OSMesa is missing too, the clear error comes instead."""
    script = textwrap.dedent("""
        import os, sys
        os.environ["MUJOCO_GL"] = "egl"
        os.environ.pop("PYOPENGL_PLATFORM", None)
        sys.modules["mujoco.egl"] = None         # EGL unavailable: importing it fails
        import mujoco
        from wbc.sim import cameras as C
        m = mujoco.MjModel.from_xml_string('''<mujoco><visual><global offwidth="64" offheight="48"/></visual>
            <worldbody><light pos="0 0 2"/><geom type="box" size="0.5 0.5 0.5" rgba="1 0 0 1"/>
            <camera name="c" pos="0 0 3" resolution="64 48"/></worldbody></mujoco>''')
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        try:
            with C.CameraRenderer(m, "c") as r:
                img = r.render(d)
                print("backend", r.backend, *img[24, 32], *img[0, 0])
        except Exception as e:
            print("error", type(e).__name__, e)
    """)
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    # outside the checkout, so that the installed package is imported (as in CI), not the source folder
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, env=env,
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout.strip().splitlines()[-1]
    if out.startswith("error"):
        assert out.startswith("error ConfigError") and NO_GL in out and "MUJOCO_GL=osmesa" in out, out
        pytest.skip(f"optional hardware: no OSMesa for offscreen rendering ({out})")
    word, backend, *px = out.split()
    r, g, b, r0, g0, b0 = (int(v) for v in px)
    assert backend == "osmesa"
    assert r > 150 and g < 120 and b < 120          # the red box in the middle
    assert (r0, g0, b0) == (0, 0, 0)                # black background in the corner


def test_sim_exports_the_camera_names():
    for name in ("StereoCameraModel", "stereo_camera_model", "camera_intrinsics", "CameraRenderer", "StereoCameras",
                 "degrade", "VisionRig"):
        assert name in wbc.sim.__all__ and getattr(wbc.sim, name) is not None
