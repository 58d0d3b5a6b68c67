"""The stereo cameras of the simulation: the camera model, one offscreen renderer per camera, image degradation.

Camera model (:class:`StereoCameraModel`, NOTES): OpenCV's pinhole model of a MuJoCo camera, fy = (H/2) / tan(fovy/2),
fx = fy (square pixels), principal point (W/2 - 0.5, H/2 - 0.5); camera frames in OpenCV axes (x right, y down,
z forward), i.e. MuJoCo's ``cam_xmat @ diag(1, -1, -1)``.

Rendering (:class:`CameraRenderer`): one GL context per camera, made once and kept. The backend is the one mujoco chose
at import (``MUJOCO_GL``, which this module defaults to ``egl``), through its ``GLContext`` as ``mujoco.Renderer``
uses it; when that cannot work
(GLFW without a display, or a backend that failed) an EGL context of our own, then an OSMesa one. OSMesa works
in-process only while neither PyOpenGL nor libEGL has been loaded: PyOpenGL fixes its platform (``PYOPENGL_PLATFORM``)
at its first import, and MuJoCo binds its GL functions once per process, through ``eglGetProcAddress`` whenever libEGL
is loaded. So after EGL was chosen, OSMesa needs a new process started with ``MUJOCO_GL=osmesa`` (and no other
``PYOPENGL_PLATFORM``); the error says so.

Drawing is trimmed to what a camera sees: no shadows, reflections, skybox, haze or post-processing, no sites or other
decor, only geom groups 0 and 1 (all the scene's geoms: group 0 the collision bodies, board, floor and plug, group 1
the visual and tag geoms), and no multisampling. With the scene's 4x MSAA kept, the plant's view of the board is
pixel-identical to MuJoCo's default drawing; without it only polygon silhouettes change (under 1 % of the pixels),
not the tags' corners, which are texture features (the same to 0.01 px). The trimmed drawing is several times faster
than the default one (see README).

Each render reads the pixels into the renderer's own buffer (GL's rows run bottom-up); a clean image is a copy of it
turned the right way up, a degraded one is degraded straight from it (:mod:`wbc.sim.degradation`, re-exported here:
:func:`degrade`, :func:`gaussian_noise`, :class:`ImageDegrader`: out = round(clip(contrast (G * img - 127.5) + 127.5 +
noise_sigma n, 0, 255)), G a Gaussian blur, n per-pixel standard normal noise).
"""

from __future__ import annotations

import ctypes
import math
import os
import sys
from dataclasses import dataclass

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402
from wbc.sim.degradation import ImageDegrader, degradation_params, degrade, gaussian_noise  # noqa: E402, F401

from wbc.errors import ConfigError  # noqa: E402
from wbc.geometry.validation import finite, positive  # noqa: E402

#: the scene flags (``MjvScene.flags``) the trimmed drawing turns off
TRIMMED_RENDER_FLAGS = ("mjRND_SHADOW", "mjRND_REFLECTION", "mjRND_SKYBOX", "mjRND_HAZE", "mjRND_POST_PROCESSING")
#: the geom groups the cameras draw (0: collision bodies, board, floor, plug; 1: visual and tag geoms)
CAMERA_GEOM_GROUPS = (0, 1)
#: the default image degradation (contrast [-], blur sigma [px], noise sigma [grey levels]) of :func:`degrade`, used by
#: the plant and the vision rig: chosen by examples/calibrate_vision_realism.py so that the rendered pipeline
#: reproduces SPEC 5's sensor (examples/results/vision_realism.md)
DEFAULT_DEGRADATION: tuple[float, float, float] = (0.2, 0.8, 17.0)

_OPENCV_FROM_MUJOCO = np.diag([1.0, -1.0, -1.0])


# ---------------------------------------------------------------------------------------------------- camera model
@dataclass(frozen=True, eq=False)
class StereoCameraModel:
    """Nominal model of a stereo pair: both cameras' intrinsics (one ``K``) and the right camera's pose in the left's.

    ``width``, ``height`` [px]; ``fovy_deg`` vertical field of view [deg]; ``fx``, ``fy`` focal lengths [px];
    ``cx``, ``cy`` principal point [px] (OpenCV: pixel centres at integers); ``T_left_right`` (4, 4) pose of the right
    camera in the left camera's OpenCV frame (x right, y down, z forward) [m]. Read-only.
    """

    width: int
    height: int
    fovy_deg: float
    fx: float
    fy: float
    cx: float
    cy: float
    T_left_right: np.ndarray

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ConfigError(f"{name} must be a positive whole number of pixels; got {v!r}")
            object.__setattr__(self, name, int(v))
        for name in ("fovy_deg", "fx", "fy"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        if not 0.0 < self.fovy_deg < 180.0:
            raise ConfigError(f"fovy_deg must lie in (0, 180) deg; got {self.fovy_deg}")
        for name in ("cx", "cy"):
            object.__setattr__(self, name, finite(name, getattr(self, name)))
        T = np.array(self.T_left_right, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ConfigError(f"T_left_right must be a finite (4, 4) transform; got shape {T.shape}")
        R = T[:3, :3]
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0.0 or np.any(T[3] != (0, 0, 0, 1)):
            raise ConfigError("T_left_right is not a rigid transform (rotation block not orthonormal, or bad last row)")
        T.setflags(write=False)
        object.__setattr__(self, "T_left_right", T)

    @classmethod
    def from_fovy(cls, width: int, height: int, fovy_deg: float, T_left_right: np.ndarray) -> StereoCameraModel:
        """The model of two MuJoCo cameras of ``width`` x ``height`` [px] and vertical field of view ``fovy_deg``."""
        fovy = positive("fovy_deg", fovy_deg)
        if not fovy < 180.0:
            raise ConfigError(f"fovy_deg must lie in (0, 180) deg; got {fovy}")
        f = (height / 2.0) / math.tan(math.radians(fovy) / 2.0)
        return cls(width=width, height=height, fovy_deg=fovy, fx=f, fy=f, cx=width / 2.0 - 0.5,
                   cy=height / 2.0 - 0.5, T_left_right=T_left_right)

    @property
    def K(self) -> np.ndarray:
        """(3, 3) OpenCV camera matrix [px] (a new array)."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def baseline(self) -> float:
        """Distance between the two camera centres [m]."""
        return float(np.linalg.norm(self.T_left_right[:3, 3]))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, StereoCameraModel):
            return NotImplemented
        return (self.width, self.height, self.fovy_deg, self.fx, self.fy, self.cx, self.cy) == (
            other.width, other.height, other.fovy_deg, other.fx, other.fy, other.cx, other.cy) and bool(
            np.array_equal(self.T_left_right, other.T_left_right))

    __hash__ = None  # type: ignore[assignment]


def _camera_id(model: mujoco.MjModel, camera: str) -> int:
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, str(camera))
    if cid < 0:
        names = [model.camera(i).name for i in range(model.ncam)]
        raise ConfigError(f"unknown camera {camera!r}; valid cameras: {', '.join(names) or '(none in this model)'}")
    return cid


def camera_intrinsics(model: mujoco.MjModel, camera: str) -> np.ndarray:
    """(3, 3) OpenCV camera matrix [px] of MuJoCo camera ``camera`` (from its fovy and resolution, NOTES)."""
    cid = _camera_id(model, camera)
    W, H = (int(v) for v in model.cam_resolution[cid])
    return StereoCameraModel.from_fovy(W, H, float(model.cam_fovy[cid]), np.eye(4)).K


def camera_poses(model: mujoco.MjModel, data: mujoco.MjData, *cameras: str) -> list[np.ndarray]:
    """(4, 4) T_world_camera in OpenCV axes of each named camera, from ``data`` (kinematics computed)."""
    out = []
    for name in cameras:
        cid = _camera_id(model, name)
        T = np.eye(4)
        T[:3, :3] = data.cam_xmat[cid].reshape(3, 3) @ _OPENCV_FROM_MUJOCO
        T[:3, 3] = data.cam_xpos[cid]
        out.append(T)
    return out


def stereo_camera_model(model: mujoco.MjModel, left: str = "left", right: str = "right") -> StereoCameraModel:
    """The :class:`StereoCameraModel` of cameras ``left`` and ``right`` of a compiled model: fovy and resolution from
    ``cam_fovy`` / ``cam_resolution`` (both cameras must agree), ``T_left_right`` from their world poses at the
    model's reference configuration (``qpos0``, after the kinematics)."""
    ids = [_camera_id(model, c) for c in (left, right)]
    res = [tuple(int(v) for v in model.cam_resolution[i]) for i in ids]
    fovy = [float(model.cam_fovy[i]) for i in ids]
    if res[0] != res[1] or fovy[0] != fovy[1]:
        raise ConfigError(f"cameras {left!r} and {right!r} differ (resolution {res[0]} vs {res[1]}, fovy {fovy[0]} vs "
                          f"{fovy[1]} deg); a StereoCameraModel needs one camera matrix for both")
    if min(res[0]) < 1:
        raise ConfigError(f"camera {left!r} has no resolution ({res[0]}); set its resolution attribute in the MJCF")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    T_wl, T_wr = camera_poses(model, data, left, right)
    return StereoCameraModel.from_fovy(res[0][0], res[0][1], fovy[0], np.linalg.inv(T_wl) @ T_wr)


# ---------------------------------------------------------------------------------------------------- GL backends
class _ContextRenderer:
    """The renderer :class:`CameraRenderer` draws with (``scene``, ``render()``, ``render_raw()``, ``close()``): a GL
    context (``context_cls``: the ``GLContext`` of mujoco's chosen backend, ``mujoco.egl.GLContext`` or
    ``mujoco.osmesa.GLContext``), a MuJoCo render context on its offscreen buffer, and one preallocated pixel
    buffer."""

    def __init__(self, model: mujoco.MjModel, height: int, width: int, context_cls, max_geom: int) -> None:
        self._ctx = context_cls(width, height)
        self._con = None
        try:
            self._ctx.make_current()
            self._con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_50)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        except Exception:
            self.close()
            raise
        self.scene = mujoco.MjvScene(model, maxgeom=max_geom)
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._buf = np.empty((height, width, 3), dtype=np.uint8)

    def render_raw(self) -> np.ndarray:
        """The scene drawn and read into the renderer's own (H, W, 3) uint8 buffer, as GL reads it: rows bottom-up.
        The buffer is overwritten by the next render."""
        self._ctx.make_current()
        mujoco.mjr_render(self._rect, self.scene, self._con)
        mujoco.mjr_readPixels(self._buf, None, self._rect, self._con)
        return self._buf

    def render(self) -> np.ndarray:
        """The scene drawn, as a new (H, W, 3) uint8 image the right way up."""
        return np.ascontiguousarray(self.render_raw()[::-1])

    def close(self) -> None:
        if self._con is not None:
            self._ctx.make_current()
            self._con.free()
            self._con = None
        if self._ctx is not None:
            self._ctx.free()
            self._ctx = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - at interpreter exit the GL libraries may be gone already
            pass


def _mujoco_backend() -> str:
    """The GL backend mujoco chose when it was imported: 'egl', 'osmesa', 'glfw', 'cgl', 'wgl', or 'none' (disabled,
    or its import failed)."""
    try:
        from mujoco import gl_context
    except ImportError:
        return "none"
    module = getattr(getattr(gl_context, "GLContext", None), "__module__", "") or ""
    name = module.rsplit(".", 1)[-1]
    return name if module.startswith("mujoco.") and name in ("egl", "osmesa", "glfw", "cgl", "wgl") else "none"


def _mujoco_renderer(model: mujoco.MjModel, height: int, width: int, max_geom: int):
    """A renderer over the GL context class of the backend mujoco chose at import (what ``mujoco.Renderer`` uses)."""
    from mujoco import gl_context

    return _ContextRenderer(model, height, width, gl_context.GLContext, max_geom)


def _egl_renderer(model: mujoco.MjModel, height: int, width: int, max_geom: int):
    from mujoco import egl

    return _ContextRenderer(model, height, width, egl.GLContext, max_geom)


def _egl_is_loaded() -> bool:
    """True when libEGL's symbols are visible process-wide (MuJoCo then binds its GL functions through EGL)."""
    return hasattr(ctypes.CDLL(None), "eglGetProcAddress")


def _osmesa_renderer(model: mujoco.MjModel, height: int, width: int, max_geom: int):
    platform = os.environ.get("PYOPENGL_PLATFORM", "")
    if platform.lower() != "osmesa":
        if "OpenGL.platform" in sys.modules:
            raise RuntimeError(f"PyOpenGL was already set up for {platform or 'its default platform'!r} in this "
                               "process and picks its platform once")
        if _egl_is_loaded():
            raise RuntimeError("libEGL is loaded in this process, and MuJoCo binds its GL functions (once per "
                               "process) through EGL whenever it is")
        os.environ["PYOPENGL_PLATFORM"] = "osmesa"
    from mujoco import osmesa

    return _ContextRenderer(model, height, width, osmesa.GLContext, max_geom)


def _open_backend(model: mujoco.MjModel, height: int, width: int, max_geom: int, camera: str):
    """(renderer, backend name): the first of mujoco.Renderer (mujoco's own backend), EGL, OSMesa that works."""
    chosen = _mujoco_backend()
    failures: dict[str, str] = {}
    if chosen == "none":
        failures["mujoco.Renderer"] = "mujoco has no usable GL backend (MUJOCO_GL disabled or its backend failed)"
    elif chosen == "glfw" and sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                                        or os.environ.get("WAYLAND_DISPLAY")):
        # mujoco was imported before MUJOCO_GL was set and chose GLFW, which needs a display (and must not even be
        # tried without one)
        failures["mujoco.Renderer"] = "mujoco chose GLFW, which needs a display, and there is none"
    else:
        try:
            return _mujoco_renderer(model, height, width, max_geom), chosen
        except Exception as e:  # noqa: BLE001 - any failure: try the next backend
            failures[f"mujoco.Renderer ({chosen})"] = f"{type(e).__name__}: {e}"
    for name, make in (("egl", _egl_renderer), ("osmesa", _osmesa_renderer)):
        if name == chosen and f"mujoco.Renderer ({chosen})" in failures:
            continue                             # the same backend just failed
        try:
            return make(model, height, width, max_geom), name
        except Exception as e:  # noqa: BLE001
            failures[name.upper() if name == "egl" else "OSMesa"] = f"{type(e).__name__}: {e}"
    tried = "; ".join(f"{k}: {v}" for k, v in failures.items())
    raise ConfigError(
        f"cannot render camera {camera!r}: no OpenGL backend works in this process ({tried}). Offscreen rendering "
        "needs EGL (a GPU driver or Mesa's EGL; select it with MUJOCO_GL=egl) or OSMesa (Mesa's software renderer, "
        "package libosmesa6; select it with MUJOCO_GL=osmesa and PYOPENGL_PLATFORM=osmesa), set in the environment "
        "before mujoco and PyOpenGL are first imported; one process can use only one of them")


def _trimmed_option() -> mujoco.MjvOption:
    opt = mujoco.MjvOption()
    opt.flags[:] = 0
    opt.flags[mujoco.mjtVisFlag.mjVIS_TEXTURE] = 1
    opt.flags[mujoco.mjtVisFlag.mjVIS_STATIC] = 1    # the world's bodies: floor, board
    opt.geomgroup[:] = 0
    opt.geomgroup[list(CAMERA_GEOM_GROUPS)] = 1
    opt.sitegroup[:] = 0
    opt.jointgroup[:] = 0
    opt.tendongroup[:] = 0
    opt.actuatorgroup[:] = 0
    opt.flexgroup[:] = 0
    opt.skingroup[:] = 0
    return opt


class CameraRenderer:
    """Offscreen renderer of one MuJoCo camera: one GL context (and MuJoCo render context), made here, kept and
    reused by every :meth:`render` until :meth:`close` (also a context manager).

    ``model`` compiled model; ``camera`` camera name (its ``resolution`` is the image size, at most the model's
    offscreen buffer ``<visual><global offwidth offheight>``); ``trimmed`` draws only what a camera sees (see the
    module docstring; False: MuJoCo's default drawing, for comparisons); ``msaa`` multisample anti-aliasing samples
    (default: none when trimmed, else the model's ``offsamples``). ``backend`` names the GL backend in use.
    Raises :class:`wbc.errors.ConfigError` when no backend works (the message says how to select one).
    """

    def __init__(self, model: mujoco.MjModel, camera: str = "left", *, trimmed: bool = True,
                 msaa: int | None = None) -> None:
        cid = _camera_id(model, camera)
        self.model = model
        self.camera = str(camera)
        self.width, self.height = (int(v) for v in model.cam_resolution[cid])
        if min(self.width, self.height) < 1:
            raise ConfigError(f"camera {camera!r} has no resolution; set its resolution attribute in the MJCF")
        offw, offh = int(model.vis.global_.offwidth), int(model.vis.global_.offheight)
        if self.width > offw or self.height > offh:
            raise ConfigError(f"camera {camera!r} renders {self.width}x{self.height} px but the model's offscreen "
                              f"buffer is {offw}x{offh}: set <visual><global offwidth=\"{self.width}\" "
                              f"offheight=\"{self.height}\"/></visual>")
        self.trimmed = bool(trimmed)
        if msaa is None:
            msaa = 0 if self.trimmed else int(model.vis.quality.offsamples)
        try:
            ok = int(msaa) == msaa and msaa >= 0
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ConfigError(f"msaa must be a non-negative whole number of samples; got {msaa!r}")
        #: multisample anti-aliasing samples of the offscreen buffer
        self.msaa = int(msaa)
        max_geom = int(model.ngeom + model.nsite + 1000)
        # the render context takes its offscreen buffer's samples from the model: set them for its creation only
        quality = model.vis.quality
        samples0 = int(quality.offsamples)
        quality.offsamples = self.msaa
        try:
            self._renderer, self.backend = _open_backend(model, self.height, self.width, max_geom, self.camera)
        finally:
            quality.offsamples = samples0
        flags = self._renderer.scene.flags
        if self.trimmed:
            for name in TRIMMED_RENDER_FLAGS:
                flags[getattr(mujoco.mjtRndFlag, name)] = 0
            self._option = _trimmed_option()
            self._catmask = int(mujoco.mjtCatBit.mjCAT_STATIC | mujoco.mjtCatBit.mjCAT_DYNAMIC)
        else:
            self._option = mujoco.MjvOption()
            self._catmask = int(mujoco.mjtCatBit.mjCAT_ALL)
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = cid

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """(H, W, 3) uint8 RGB image (a new array) of the camera in ``data`` (its kinematics must be current)."""
        return np.ascontiguousarray(self.render_raw(data)[::-1])

    def render_raw(self, data: mujoco.MjData) -> np.ndarray:
        """The camera's image of ``data`` as GL reads it, rows bottom-up: the renderer's own (H, W, 3) uint8 buffer,
        overwritten by the next render (copy it, or degrade it with ``flip=True``, before that)."""
        if self._renderer is None:
            raise ConfigError(f"the renderer of camera {self.camera!r} was closed")
        mujoco.mjv_updateScene(self.model, data, self._option, None, self._cam, self._catmask, self._renderer.scene)
        return self._renderer.render_raw()

    def close(self) -> None:
        """Free the GL context (further renders raise; make a new renderer instead)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    @property
    def closed(self) -> bool:
        return self._renderer is None

    @property
    def context(self):
        """The renderer over this camera's own GL context (mujoco's chosen backend, EGL or OSMesa), or None once
        closed."""
        return self._renderer

    def __enter__(self) -> CameraRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ---------------------------------------------------------------------------------------------------- the pair
class StereoCameras:
    """The stereo pair of a model: two :class:`CameraRenderer` (made on the first :meth:`capture`, then kept), the
    image degradation and its random stream.

    ``degradation`` (contrast [-], blur sigma [px], noise sigma [grey levels]) as for :func:`degrade`, or None for
    clean images; ``rng`` the noise's ``numpy.random.Generator`` or a seed; ``trimmed`` as for :class:`CameraRenderer`.
    ``camera_model`` is the pair's :class:`StereoCameraModel` (:func:`stereo_camera_model`).
    """

    def __init__(self, model: mujoco.MjModel, *, left: str = "left", right: str = "right",
                 degradation: tuple[float, float, float] | None = None,
                 rng: np.random.Generator | int = 0, trimmed: bool = True) -> None:
        if degradation is not None:
            try:
                c, b, n = degradation
            except (TypeError, ValueError):
                raise ConfigError("degradation must be (contrast, blur sigma [px], noise sigma [grey levels]) or "
                                  f"None; got {degradation!r}") from None
            degradation = degradation_params(c, b, n)
        self.degradation = degradation
        # one degrader per camera (each keeps its own blurred-image buffer)
        self._degraders = None if degradation is None else (ImageDegrader(*degradation), ImageDegrader(*degradation))
        self.model = model
        self.names = (str(left), str(right))
        self.camera_model = stereo_camera_model(model, left, right)
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self.trimmed = bool(trimmed)
        self._renderers: tuple[CameraRenderer, CameraRenderer] | None = None

    @property
    def renderers(self) -> tuple[CameraRenderer, CameraRenderer] | None:
        """(left, right) renderers, or None before the first capture (and after :meth:`close`)."""
        return self._renderers

    def capture(self, data: mujoco.MjData, rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(left, right) (H, W, 3) uint8 RGB images of ``data``, degraded with noise from ``rng`` (default: the
        pair's own ``rng``); left is rendered and degraded first."""
        if self._renderers is None:
            left = CameraRenderer(self.model, self.names[0], trimmed=self.trimmed)
            try:
                right = CameraRenderer(self.model, self.names[1], trimmed=self.trimmed)
            except Exception:
                left.close()
                raise
            self._renderers = (left, right)
        rng = self.rng if rng is None else rng
        if self._degraders is None:
            return self._renderers[0].render(data), self._renderers[1].render(data)
        # each image degraded straight from the renderer's bottom-up buffer (turned the right way up on the way)
        out = [d(r.render_raw(data), rng, flip=True) for r, d in zip(self._renderers, self._degraders, strict=True)]
        return out[0], out[1]

    def close(self) -> None:
        """Free both renderers' GL contexts (a later :meth:`capture` makes new ones)."""
        if self._renderers is not None:
            for r in self._renderers:
                r.close()
            self._renderers = None

    def __enter__(self) -> StereoCameras:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
