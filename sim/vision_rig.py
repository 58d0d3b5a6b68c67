"""A small scene for measuring the stereo vision: the scene's board tag (and optionally the wrist tag) posed exactly in
front of the mobile WAM's stereo pair, rendered and degraded as the plant renders its cameras.

The rig is the insertion scene itself (:func:`wbc.sim.scene.build_spec`: floor, lights, headlight, board with its holes
and tag, the same materials and textures) with the robot and the plug taken out, plus a mocap body carrying two cameras
with the mobile WAM's camera model (fovy, resolution and relative pose read from the compiled ``mobile_wam.xml``).
The board stays where the plant's default board is, so its lighting is the plant's; :meth:`VisionRig.place` moves
the pair. With ``wrist_tag`` a second mocap body carries the wrist tag (AprilTag id 1, 5 cm, on its dark bracket as in
the scene), held at a fixed pose in the pair's view (:meth:`VisionRig.place_wrist_tag`), like the arm holding it up.
No physics is stepped: placing sets the mocap poses and runs the kinematics.

Frames: the pair frame has its origin at the midpoint of the two camera centres and the left camera's OpenCV axes
(x right, y down, z forward); tag frames are those of :mod:`wbc.sim.tags` (x right, y up, z out of the printed face,
at the tag site as in the plant's ground truth: on the printed face).
"""

from __future__ import annotations

import math
import os

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402
from wbc.sim.cameras import (  # noqa: E402
    DEFAULT_DEGRADATION,
    StereoCameraModel,
    StereoCameras,
    camera_poses,
    stereo_camera_model,
)
from wbc.sim.frames import mj_matrix_from_quat, mj_quat_from_matrix, pose, site_pose  # noqa: E402
from wbc.sim.paths import MOBILE_WAM_XML  # noqa: E402
from wbc.sim.plane_drawing import coarse_planes  # noqa: E402
from wbc.sim.scene import SceneConfig, add_tag_geom, build_spec  # noqa: E402
from wbc.sim.tags import BOARD_TAG, WRIST_TAG, TagSpec, tag_corners  # noqa: E402

from wbc.errors import ConfigError  # noqa: E402
from wbc.geometry.validation import positive  # noqa: E402

#: the tags a rig can hold, by short name
RIG_TAGS: dict[str, TagSpec] = {"board": BOARD_TAG, "wrist": WRIST_TAG}
#: largest |angle| [deg] :meth:`VisionRig.place` accepts (beyond it the tag is nearly edge-on)
MAX_ANGLE_DEG = 80.0
#: where the wrist tag sits in the pair's view until placed: (distance [m], angle [deg], offset (x right, y up) [m])
DEFAULT_WRIST_VIEW = (0.6, 0.0, (0.2, -0.15))

_PAIR_BODY = "stereo_pair"
_WRIST_BODY = "wrist_tag_holder"
_MUJOCO_FROM_OPENCV = np.diag([1.0, -1.0, -1.0])
#: R_pair_tag of a tag facing the pair squarely, upright: tag x = pair x, tag y = -pair y, tag z = -pair z
_R_FACING = np.diag([1.0, -1.0, -1.0])


def _inv(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def tag_in_view(distance: float, angle_deg: float = 0.0, offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """(4, 4) T_pair_tag: a tag ``distance`` [m] in front of the pair's midpoint along its optical axis, shifted by
    ``offset`` = (x right, y up) [m] in the view, facing the pair and turned ``angle_deg`` [deg] about its own
    vertical (y) axis (right-handed: positive turns its face towards the pair's right)."""
    d = positive("distance", distance)
    try:
        a = float(angle_deg)
    except (TypeError, ValueError):
        raise ConfigError(f"angle_deg must be a number of degrees; got {angle_deg!r}") from None
    if not (math.isfinite(a) and abs(a) <= MAX_ANGLE_DEG):
        raise ConfigError(f"angle_deg must be finite and within +-{MAX_ANGLE_DEG:g} deg; got {angle_deg!r}")
    o = np.asarray(offset, dtype=float) if np.ndim(offset) == 1 else np.full(3, np.nan)
    if o.shape != (2,) or not np.all(np.isfinite(o)):
        raise ConfigError(f"offset must be two finite numbers (x right, y up) [m]; got {offset!r}")
    c, s = math.cos(math.radians(a)), math.sin(math.radians(a))
    T = np.eye(4)
    T[:3, :3] = _R_FACING @ np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    T[:3, 3] = (o[0], -o[1], d)
    return T


class VisionRig:
    """The stereo pair and the board tag (optionally the wrist tag) in a small MuJoCo scene (see the module docstring).

    ``seed`` of the image noise (the same seed gives the same images); ``degradation`` (contrast [-], blur sigma [px],
    noise sigma [grey levels]) as for :func:`wbc.sim.cameras.degrade`, None for clean images; ``wrist_tag`` adds the
    wrist tag; ``trimmed`` as for :class:`wbc.sim.cameras.CameraRenderer`. Starts with the board tag 1.5 m straight
    ahead. Rendering needs OpenGL (the renderers are made on the first :meth:`capture`); everything else does not.
    """

    def __init__(self, seed: int = 0, degradation: tuple[float, float, float] | None = DEFAULT_DEGRADATION,
                 wrist_tag: bool = False, *, trimmed: bool = True) -> None:
        wam = mujoco.MjModel.from_xml_path(str(MOBILE_WAM_XML))
        #: the mobile WAM's nominal camera model, which the rig's cameras reproduce
        self.camera_model: StereoCameraModel = stereo_camera_model(wam)
        self.wrist_tag = bool(wrist_tag)
        self.model = self._build(self.camera_model, self.wrist_tag)
        self.data = mujoco.MjData(self.model)
        self._pair_mocap = int(self.model.body_mocapid[self.model.body(_PAIR_BODY).id])
        self._wrist_mocap = (int(self.model.body_mocapid[self.model.body(_WRIST_BODY).id]) if self.wrist_tag
                             else None)
        mujoco.mj_forward(self.model, self.data)
        self._T_world_board_tag = self._site_pose(BOARD_TAG.name)
        self._T_pair_wrist = tag_in_view(*DEFAULT_WRIST_VIEW)
        self._cameras = StereoCameras(self.model, degradation=degradation, rng=np.random.default_rng(seed),
                                      trimmed=trimmed)
        self.place(1.5)

    @staticmethod
    def _build(cm: StereoCameraModel, wrist_tag: bool) -> mujoco.MjModel:
        spec = build_spec(SceneConfig())
        # the scene without the robot and the plug (and what refers to them)
        for elements in (spec.actuators, spec.sensors, spec.equalities, spec.pairs, spec.excludes, spec.keys):
            for e in list(elements):
                spec.delete(e)
        for body in list(spec.worldbody.bodies):
            if body.name != "board":
                spec.delete(body)
        spec.visual.global_.offwidth = max(int(spec.visual.global_.offwidth), cm.width)
        spec.visual.global_.offheight = max(int(spec.visual.global_.offheight), cm.height)
        # the pair: body frame = pair frame (midpoint, left camera's OpenCV axes)
        pair = spec.worldbody.add_body(name=_PAIR_BODY, mocap=True)
        T_pair_left = np.eye(4)
        T_pair_left[:3, 3] = -0.5 * (cm.T_left_right[:3, 3])
        for name, T in (("left", T_pair_left), ("right", T_pair_left @ cm.T_left_right)):
            quat = mj_quat_from_matrix(T[:3, :3] @ _MUJOCO_FROM_OPENCV)
            pair.add_camera(name=name, pos=list(T[:3, 3]), quat=list(quat), fovy=cm.fovy_deg,
                            resolution=[cm.width, cm.height])
        if wrist_tag:
            # as in the scene: the tag on a dark bracket plate behind it (body frame = tag frame, on the printed face
            # of the 0.4 mm tag box)
            holder = spec.worldbody.add_body(name=_WRIST_BODY, mocap=True)
            add_tag_geom(holder, WRIST_TAG.name, "wrist_tag", WRIST_TAG.total_size, (0.0, 0.0, -0.0002), (1, 0, 0, 0))
            bracket = holder.add_geom()
            bracket.type = mujoco.mjtGeom.mjGEOM_BOX
            bracket.size = [WRIST_TAG.total_size / 2.0 + 0.003, WRIST_TAG.total_size / 2.0 + 0.003, 0.002]
            bracket.pos = [0.0, 0.0, -0.0026]
            bracket.contype = 0
            bracket.conaffinity = 0
            bracket.group = 1
            bracket.rgba = [0.15, 0.15, 0.15, 1]
        try:
            return coarse_planes(spec.compile())
        except ValueError as e:  # pragma: no cover - a broken asset
            raise ConfigError(f"the vision rig does not compile: {e}") from e

    # ------------------------------------------------------------------ posing
    def place(self, distance: float, angle_deg: float = 0.0, offset: tuple[float, float] = (0.0, 0.0)) -> None:
        """Move the pair so that the board tag is ``distance`` [m] in front of its midpoint, the pair aimed at the
        tag's centre (then the tag shifted by ``offset`` = (x right, y up) [m] in the view), the tag turned
        ``angle_deg`` [deg] (within +-80) about its own vertical axis (see :func:`tag_in_view`). The wrist tag, if
        any, keeps its pose in the pair's view."""
        T_world_pair = self._T_world_board_tag @ _inv(tag_in_view(distance, angle_deg, offset))
        self._set_mocap(self._pair_mocap, T_world_pair)
        if self._wrist_mocap is not None:
            self._set_mocap(self._wrist_mocap, T_world_pair @ self._T_pair_wrist)
        mujoco.mj_forward(self.model, self.data)

    def place_wrist_tag(self, distance: float, angle_deg: float = 0.0,
                        offset: tuple[float, float] = (0.0, 0.0)) -> None:
        """Hold the wrist tag at this pose in the pair's view (arguments as for :meth:`place`; the board tag and the
        pair stay put). Needs ``wrist_tag=True``. Behind the board (farther than it) the board hides it."""
        if self._wrist_mocap is None:
            raise ConfigError("this rig has no wrist tag; make it with VisionRig(wrist_tag=True)")
        self._T_pair_wrist = tag_in_view(distance, angle_deg, offset)
        self._set_mocap(self._wrist_mocap, self.T_world_pair() @ self._T_pair_wrist)
        mujoco.mj_forward(self.model, self.data)

    def _set_mocap(self, k: int, T: np.ndarray) -> None:
        self.data.mocap_pos[k] = T[:3, 3]
        self.data.mocap_quat[k] = mj_quat_from_matrix(T[:3, :3])

    # ------------------------------------------------------------------ images
    def capture(self) -> tuple[np.ndarray, np.ndarray]:
        """(left, right) (H, W, 3) uint8 RGB images of the current placement, degraded with the rig's seeded noise
        (each capture draws new noise)."""
        return self._cameras.capture(self.data)

    def close(self) -> None:
        """Free the renderers' GL contexts."""
        self._cameras.close()

    def __enter__(self) -> VisionRig:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ ground truth
    def _tag(self, tag: str) -> TagSpec:
        spec = RIG_TAGS.get(tag) or {t.name: t for t in RIG_TAGS.values()}.get(tag)
        if spec is None:
            raise ConfigError(f"unknown tag {tag!r}; valid tags: {', '.join(RIG_TAGS)}")
        if spec is WRIST_TAG and not self.wrist_tag:
            raise ConfigError("this rig has no wrist tag; make it with VisionRig(wrist_tag=True)")
        return spec

    def _site_pose(self, name: str) -> np.ndarray:
        return site_pose(self.model, self.data, name)

    def tag_spec(self, tag: str = "board") -> TagSpec:
        """The :class:`wbc.sim.tags.TagSpec` (id, size) of tag ``tag`` ('board' or 'wrist')."""
        return self._tag(tag)

    def T_world_tag(self, tag: str = "board") -> np.ndarray:
        """(4, 4) true world pose of tag ``tag`` ('board' or 'wrist')."""
        return self._site_pose(self._tag(tag).name)

    def T_world_camera(self, camera: str = "left") -> np.ndarray:
        """(4, 4) true world pose of ``camera`` ('left' or 'right') in OpenCV axes."""
        if camera not in ("left", "right"):
            raise ConfigError(f"unknown camera {camera!r}; valid cameras: left, right")
        return camera_poses(self.model, self.data, camera)[0]

    def T_world_pair(self) -> np.ndarray:
        """(4, 4) world pose of the pair frame (midpoint of the camera centres, the left camera's OpenCV axes)."""
        k = self._pair_mocap
        return pose(self.data.mocap_pos[k], mj_matrix_from_quat(self.data.mocap_quat[k]))

    def T_left_tag(self, tag: str = "board") -> np.ndarray:
        """(4, 4) true pose of tag ``tag`` in the left camera's OpenCV frame."""
        return self.T_camera_tag(tag, "left")

    def T_camera_tag(self, tag: str = "board", camera: str = "left") -> np.ndarray:
        """(4, 4) true pose of tag ``tag`` in ``camera``'s OpenCV frame."""
        return _inv(self.T_world_camera(camera)) @ self.T_world_tag(tag)

    def projected_corners(self, tag: str = "board", camera: str = "left") -> np.ndarray:
        """(4, 2) true pixel positions of the tag's black-square corners in ``camera`` (OpenCV order TL, TR, BR, BL,
        through the nominal camera model, which the rig's cameras match exactly)."""
        T = self.T_camera_tag(tag, camera)
        P = tag_corners(self._tag(tag).black_size) @ T[:3, :3].T + T[:3, 3]
        uv = P @ self.camera_model.K.T
        return uv[:, :2] / uv[:, 2:]
