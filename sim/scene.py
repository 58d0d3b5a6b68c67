"""The insertion scene: the mobile WAM in front of a car-body task board, holding a Christmas-tree plug.

:func:`build_scene` compiles ``assets/scene.xml`` (floor, lights, board body, plug, which includes the robot file
``assets/mobile_wam.xml`` unchanged) and adds, through ``mujoco.MjSpec``, everything that depends on parameters:

* **Board** (SPEC 3): a vertical panel (``panel_size`` [m], ``panel_thickness`` [m]) at ``board_pose`` (T_world_board;
  the board frame sits at the centre of the target hole on the front surface, +z out of the surface towards the robot,
  +y up). Three holes in a row along board x, ``hole_spacing`` apart (50 mm), the middle one the target, radius
  ``hole_radius`` (3 mm). MuJoCo collides convex hulls, so each hole is a ring of ``hole_boxes`` boxes whose inner
  faces are the sides of a regular polygon with apothem ``hole_radius`` (12 boxes: corner radius 3.11 mm); the rest of
  the panel is plain boxes around the row. A tag (AprilTag 36h11 id 0, black square 12.7 cm, white border) is printed
  13 cm below the target hole (``board_tag_offset``), 0.3 mm proud of the surface: above the hole, the arm reaching
  for the hole hides it from both cameras of the head (on the deck to the arm's left, looking up at the board).
* **Plug** (scene.xml): tapered nose of two capsules (a 2.0 mm radius tip leading the 2.8 mm shank's rounded end;
  0.2 mm radial clearance in the hole), a head 16 mm across whose front face bottoms out at 26 mm of tip depth. Its
  mass is ``plug_mass`` (50 g, against about 9 g for the real plug): MuJoCo's constraint stiffness is set per unit of
  acceleration, so the weld and contact compliance scale with 1/mass (NOTES), and the heavier plug keeps the gripper
  weld stiff. The fins that need force to pass are a detent force law the plant applies (:mod:`wbc.sim.plug`), not
  geoms. The rounded nose centres itself and inserts from up to about the hole's radius off the axis; sliding over
  the hole under the contact hold, it catches only nearer the axis, which sets the search spiral's pitch (see
  README).
* **Contact** (NOTES' measured settings): plug-vs-board and plug-vs-floor only through explicit ``<pair>`` elements,
  ``solref`` 0.002 1, ``solimp`` 0.95 0.99 0.0005 0.5 2, friction 0.3, ``condim`` 3, ``solreffriction`` 0.02 1,
  margin 0; physics at 1 ms, implicitfast, elliptic cone, Newton, 100 iterations. Nose, shank and head are paired
  with every board geom. The arm's geoms (every link of :data:`ARM_BODIES`, the gripper's box, the wrist tag and its
  bracket) collide with the board's geoms and nothing else, with the same stiff setting but MuJoCo's default
  solreffriction, through the collision bits rather than pairs (the broad phase keeps far pairs free): a wrist or
  gripper that hits the board is stopped at its surface. At bottom-out the
  gripper's front face is 4 mm behind the board's surface (head face 26 mm behind the tip, the tip 130 mm from the
  flange, the gripper box 100 mm long), so a square insertion does not touch it. Held against the
  surface the plug creeps tangentially (MuJoCo's soft friction), so a static push relaxes slowly unless a regulator
  holds it. The floor only catches a dropped plug: a 1 m fall meets it at about 4 m/s, which no contact stops within
  a millimetre at 1 ms steps and which the board's stiff setting would bounce away, so ``floor_contact`` is softer
  (``solref`` 0.005 1, ``solimp`` 0.9 0.95 0.001): the plug sinks in for a moment (centimetres at most) and settles
  near where it fell.
* **Welds**: ``gripper_hold`` (gripper -> plug, tip on the ee site, active at start: the spring gripper) and
  ``retention`` (board -> plug, inactive; the plant writes the current relative pose into its ``eq_data`` and switches
  it on at bottom-out). Both stiff (``weld_solref`` 0.002 1, ``weld_solimp`` 0.99 0.999 0.001).
* **Actuators** (names in ``ARM_POS_ACT`` etc.): per arm joint a position actuator (``arm_kp`` [Nm/rad]) and a
  velocity actuator (``arm_kd`` [Nm s/rad]) forming the 500 Hz joint servo tau = kp (q_ref - q) + kd (qd_ref - qd),
  clamped by the joints' ``actuatorfrcrange`` (SPEC 2's 25, 20, 15, 15, 5, 5, 5 Nm). Gravity compensation is MuJoCo's
  body ``gravcomp`` on the arm bodies, outside that clamp: with this description's masses the gravity load alone on
  j2 is 17-25 Nm at the deployed poses against 20 Nm, so counting it against the limit leaves an arm that sags.
  The base: three velocity actuators at the ``base_center`` site in the
  base's own frame, forward (``base_kv`` [N s/m], fed v), lateral (``base_kv_lateral``, fed 0: the wheels' no-slip
  constraint as a stiff damper) and yaw (``base_kv_yaw`` [Nm s/rad], fed omega). Pan and tilt: position servos
  (``ptu_kp``, ``ptu_kv``).
* **Sensors**: ``ft_force`` and ``ft_torque`` at site ``ft`` (gripper body origin = tool flange, axes of the ee): the
  wrist force/torque ground truth.
* **Wrist tag**: AprilTag 36h11 id 1, black square 5 cm, on a plate beside the gripper (gripper +y side, 5 cm out
  from the flange) whose normal points back and to the side, (0, 1, -1)/sqrt(2) in ee axes, towards the stereo pair
  behind and left of the arm.
* **Clutter** (``clutter``, a :class:`wbc.sim.clutter.ClutterLayout`; None: none): two boxes and a clip standing
  out of the board within 6 cm of the target hole (geoms of the board's body, so they ride a moving line) and a
  pillar on the floor beside the park; they collide with the arm's geoms (the pillar also with the chassis), the
  plug meets them through pairs with the board's contact setting (:func:`wbc.sim.clutter.add_clutter`).
* **Sites** for ground truth: ``hole_left``, ``hole_target``, ``hole_right`` (board; left/right as seen from the
  front, i.e. from the robot), ``board_tag`` and ``wrist_tag`` (tag frames: x right, y up, z out of the printed face;
  corners in :func:`wbc.sim.tags.tag_corners`), ``plug_tip``, ``ft``.

Only this subpackage imports mujoco (DESIGN boundary 1).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402
from wbc.sim.clutter import ClutterLayout, add_clutter  # noqa: E402
from wbc.sim.contact_pairs import add_pair  # noqa: E402
from wbc.sim.frames import mj_quat_from_matrix  # noqa: E402
from wbc.sim.paths import ASSETS_DIR  # noqa: E402
from wbc.sim.plane_drawing import coarse_planes  # noqa: E402
from wbc.sim.tags import BOARD_TAG, WRIST_TAG  # noqa: E402
from wbc.sim.world import World, offset_transform  # noqa: E402

from wbc.errors import ConfigError  # noqa: E402
from wbc.geometry.validation import positive  # noqa: E402

SCENE_XML = str(ASSETS_DIR / "scene.xml")

ARM_JOINTS = tuple(f"wam_j{i}" for i in range(1, 8))
BASE_JOINTS = ("base_x", "base_y", "base_yaw")
PTU_JOINTS = ("pan", "tilt")
ARM_BODIES = tuple(f"wam_link{i}" for i in range(1, 8)) + ("gripper",)
ARM_POS_ACT = tuple(f"servo_p_{j}" for j in ARM_JOINTS)
ARM_VEL_ACT = tuple(f"servo_v_{j}" for j in ARM_JOINTS)
BASE_ACT = ("base_forward", "base_lateral", "base_turn")
PTU_ACT = ("ptu_pan", "ptu_tilt")
HOLES = ("left", "target", "right")       # as seen from the front: board x = -spacing, 0, +spacing
PLUG_COLLISION_GEOMS = ("plug_tip", "plug_shank", "plug_head")
CARRIER_JOINT = "line_carrier"            # the board's slide joint when the scene has a line
CARRIER_ACT = "line_drive"               # its velocity servo
ARM_CONTACT_BIT = 2                       # contype of the arm's geoms, in the board geoms' conaffinity alone

#: arm servo gains: natural frequency about 50 rad/s, critically damped, at the deployed pose's joint inertias
DEFAULT_ARM_KP = (3600.0, 4000.0, 780.0, 620.0, 130.0, 135.0, 125.0)
DEFAULT_ARM_KD = (145.0, 165.0, 31.0, 25.0, 5.3, 5.4, 5.0)


def board_rotation() -> np.ndarray:
    """R_world_board of a board whose surface faces -x (towards a robot at the origin): z = -x, y = +z, x = -y."""
    return np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def default_board_pose(distance: float = 1.05, height: float = 1.0, lateral: float = 0.0) -> np.ndarray:
    """T_world_board: target hole ``distance`` [m] in front of the world origin along +x, at ``height`` [m], offset
    ``lateral`` [m] along +y, surface facing -x. At 1.05 m the parked base at the origin reaches it with the arm's elbow
    up and 60-90 N of push in reserve (the deployed pose's torque limits)."""
    T = np.eye(4)
    T[:3, :3] = board_rotation()
    T[:3, 3] = (distance, lateral, height)
    return T


@dataclass(frozen=True)
class ContactParams:
    """Plug contact parameters (NOTES' measured set; see the module docstring)."""

    solref: tuple[float, float] = (0.002, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.95, 0.99, 0.0005, 0.5, 2.0)
    friction: float = 0.3
    condim: int = 3
    solreffriction: tuple[float, float] = (0.02, 1.0)


@dataclass(frozen=True)
class SceneConfig:
    """Parameters of :func:`build_scene` (SI units; poses as 4x4 arrays)."""

    board_pose: np.ndarray = field(default_factory=default_board_pose)
    hole_radius: float = 0.003
    hole_spacing: float = 0.05
    hole_boxes: int = 12
    hole_tile: float = 0.012                # half-edge of the square tile each hole's ring fills [m]
    panel_thickness: float = 0.002
    panel_size: tuple[float, float] = (0.8, 0.6)      # width (board x), height (board y) [m], centred on the target
    board_tag_offset: tuple[float, float] = (0.0, -0.13)  # tag centre in board (x, y) [m]
    plug_mass: float = 0.05
    contact: ContactParams = field(default_factory=ContactParams)
    floor_contact: ContactParams = field(default_factory=lambda: ContactParams(solref=(0.005, 1.0),
                                                                                solimp=(0.9, 0.95, 0.001, 0.5, 2.0)))
    weld_solref: tuple[float, float] = (0.002, 1.0)
    weld_solimp: tuple[float, float, float, float, float] = (0.99, 0.999, 0.001, 0.5, 2.0)
    arm_kp: tuple[float, ...] = DEFAULT_ARM_KP
    arm_kd: tuple[float, ...] = DEFAULT_ARM_KD
    base_kv: float = 30000.0                # about 5 ms velocity time constant on the 157 kg robot
    base_kv_lateral: float = 300000.0       # no-slip damper: 0.1 mm/s of side slip per 30 N of centripetal force
    base_kv_yaw: float = 3500.0             # about 5 ms on its 17 kg m^2 about the vertical
    base_force_limit: float = 3000.0        # [N] per planar axis (and [Nm] in yaw)
    ptu_kp: float = 5.0
    ptu_kv: float = 0.15
    timestep: float = 0.001
    world: World | None = None              # the trial's drawn world (None: nominal); board_pose stays the nominal
    line: bool = False                      # the board rides a carrier along its x (sim.line; issue 20)
    carrier_mass: float = 400.0             # [kg] the carrier with its car body
    carrier_kv: float = 4.0e5               # [N/(m/s)] the carrier drive's velocity servo: 1 ms on 400 kg
    clutter: ClutterLayout | None = None    # parts on the board and a pillar (sim.clutter; issue 21); None: none

    @property
    def true_board_pose(self) -> np.ndarray:
        """T_world_board of the plant: ``board_pose`` moved by the world's board offset
        (:meth:`wbc.sim.world.World.board_pose`)."""
        T = np.asarray(self.board_pose, dtype=float)
        return T.copy() if self.world is None else self.world.board_pose(T)

    def validate(self) -> None:
        T = np.asarray(self.board_pose, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ConfigError(f"board_pose must be a finite (4, 4) homogeneous transform; got shape {T.shape}")
        R = T[:3, :3]
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0.0:
            raise ConfigError("board_pose's rotation block is not a proper rotation matrix")
        positives = {"hole_radius": self.hole_radius, "hole_spacing": self.hole_spacing, "hole_tile": self.hole_tile,
                    "panel_thickness": self.panel_thickness, "plug_mass": self.plug_mass, "timestep": self.timestep,
                    "base_kv": self.base_kv, "base_kv_yaw": self.base_kv_yaw,
                    "base_kv_lateral": self.base_kv_lateral, "ptu_kp": self.ptu_kp,
                    "carrier_mass": self.carrier_mass, "carrier_kv": self.carrier_kv}
        for name, value in positives.items():
            positive(name, value)
        if self.hole_boxes < 6:
            raise ConfigError(f"hole_boxes must be at least 6 to make a round hole; got {self.hole_boxes}")
        if not self.hole_radius < self.hole_tile < self.hole_spacing / 2.0:
            raise ConfigError(f"need hole_radius < hole_tile < hole_spacing / 2; got {self.hole_radius}, "
                              f"{self.hole_tile}, {self.hole_spacing}")
        if len(self.arm_kp) != 7 or len(self.arm_kd) != 7:
            raise ConfigError("arm_kp and arm_kd need one gain per arm joint (7 each)")
        if min(self.arm_kp) <= 0.0 or min(self.arm_kd) < 0.0:
            raise ConfigError("arm_kp must be positive and arm_kd non-negative")
        if self.world is not None and not isinstance(self.world, World):
            raise ConfigError(f"world must be a wbc.sim.world.World or None; got {type(self.world).__name__}")
        if self.clutter is not None:
            if not isinstance(self.clutter, ClutterLayout):
                raise ConfigError(f"clutter must be a wbc.sim.clutter.ClutterLayout or None; got "
                                  f"{type(self.clutter).__name__}")
            self.clutter.check(self.hole_spacing)
        if self.timestep > 0.001 + 1e-12:
            raise ConfigError(f"timestep must be 1 ms or finer (NOTES: 2 ms softens the contacts); got {self.timestep}")


@dataclass
class Scene:
    """A compiled scene: the MuJoCo model, the config it came from, and derived geometry (world frame, SI)."""

    model: mujoco.MjModel
    config: SceneConfig
    T_world_board: np.ndarray
    hole_centers_board: np.ndarray          # (3, 3) hole centres on the front surface, board frame, order HOLES
    plug_head_depth: float                  # tip depth at which the head's front face meets the surface [m]
    clutter_geoms: tuple[str, ...] = ()     # the clutter's geoms (sim.clutter), empty without clutter

    @property
    def world(self) -> World:
        """The drawn world the scene realises (:class:`wbc.sim.world.World`; nominal when none was given)."""
        return self.config.world or World()

    @property
    def T_world_board_nominal(self) -> np.ndarray:
        """The board's nominal pose (the config's ``board_pose``), which starts are placed from."""
        return np.asarray(self.config.board_pose, dtype=float).copy()

    @property
    def hole_centers_world(self) -> np.ndarray:
        """(3, 3) hole centres on the front surface in the world frame, order :data:`HOLES`."""
        T = self.T_world_board
        return self.hole_centers_board @ T[:3, :3].T + T[:3, 3]

    def hole_pose(self, name: str = "target") -> np.ndarray:
        """T_world_hole of hole ``name`` (board axes, origin on the front surface at the hole's centre)."""
        if name not in HOLES:
            raise ConfigError(f"unknown hole {name!r}; valid holes: {', '.join(HOLES)}")
        T = self.T_world_board.copy()
        T[:3, 3] = self.hole_centers_world[HOLES.index(name)]
        return T


def _add_box(body, name: str, center_xy, half_xy, yaw: float, cfg: SceneConfig):
    t = cfg.panel_thickness
    geom = body.add_geom()
    geom.name = name
    geom.type = mujoco.mjtGeom.mjGEOM_BOX
    geom.size = [half_xy[0], half_xy[1], t / 2.0]
    geom.pos = [center_xy[0], center_xy[1], -t / 2.0]
    geom.quat = [math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)]
    geom.rgba = [0.62, 0.64, 0.68, 1.0]
    geom.friction = [cfg.contact.friction, 0.005, 0.0001]
    return geom


def hole_centers(cfg: SceneConfig) -> np.ndarray:
    """(3, 3) the holes' true centres in the board frame (order :data:`HOLES`): the drawing's row plus the world's
    hole errors."""
    s = cfg.hole_spacing
    holes = np.array([[-s, 0.0, 0.0], [0.0, 0.0, 0.0], [s, 0.0, 0.0]])
    if cfg.world is not None:
        holes[:, :2] += np.asarray(cfg.world.hole_errors, dtype=float)
    return holes


def _board_geoms(board, cfg: SceneConfig) -> list[str]:
    """Panel and hole-ring boxes in the board body; returns their names."""
    names = []
    centers = hole_centers(cfg)
    shift = float(np.abs(centers[:, :2] - hole_centers(SceneConfig())[:, :2]).max())
    s, a, r, n = cfg.hole_spacing, cfg.hole_tile, cfg.hole_radius, cfg.hole_boxes
    W, H = cfg.panel_size
    xl, xr, yb, yt = -W / 2.0, W / 2.0, -H / 2.0, H / 2.0
    if not (xl < -s - a and xr > s + a and yb < -a and yt > a):
        raise ConfigError(f"panel_size {cfg.panel_size} is too small for three holes {s} m apart")
    # above and below the row of holes
    for name, (y0, y1) in {"panel_top": (a, yt), "panel_bottom": (yb, -a)}.items():
        _add_box(board, name, ((xl + xr) / 2, (y0 + y1) / 2), ((xr - xl) / 2, (y1 - y0) / 2), 0.0, cfg)
        names.append(name)
    # the row between and beside the hole tiles
    cuts = [xl, -s - a, -s + a, -a, a, s - a, s + a, xr]
    for k in range(0, len(cuts), 2):
        x0, x1 = cuts[k], cuts[k + 1]
        name = f"panel_row_{k // 2}"
        _add_box(board, name, ((x0 + x1) / 2, 0.0), ((x1 - x0) / 2, a), 0.0, cfg)
        names.append(name)
    # rings: box k's inner face is the polygon side at angle phi_k, apothem r; it reaches out to the tile's corners
    r_out = a * math.sqrt(2.0) + 1e-4 + math.sqrt(2.0) * shift    # still covering the tile with a hole off-centre
    half_radial = (r_out - r) / 2.0
    half_tangential = r_out * math.tan(math.pi / n) + 1e-4
    for hole_name, (cx, cy, _) in zip(HOLES, centers, strict=True):
        for k in range(n):
            phi = 2.0 * math.pi * k / n
            c = r + half_radial
            name = f"hole_{hole_name}_{k:02d}"
            _add_box(board, name, (cx + c * math.cos(phi), cy + c * math.sin(phi)), (half_radial, half_tangential),
                     phi, cfg)
            names.append(name)
    return names


def _arm_against_board(spec, board_geoms: list[str], c: ContactParams) -> None:
    """Make every geom of the arm's bodies (:data:`ARM_BODIES`: links, gripper box, wrist tag and its bracket) collide
    with the board's geoms and nothing else, through the collision bits (so the broad phase skips far pairs; explicit
    pairs are each tested every step): arm geoms get ``contype`` :data:`ARM_CONTACT_BIT` and ``conaffinity`` 0, the
    board's geoms add that bit to their ``conaffinity``. The arm geoms take priority, so their contact parameters
    (``c``'s solref, solimp, friction, condim) set the contact; solreffriction stays MuJoCo's default (it can be set
    only on explicit pairs)."""
    for body in ARM_BODIES:
        for g in spec.body(body).geoms:
            g.contype, g.conaffinity, g.priority, g.condim = ARM_CONTACT_BIT, 0, 1, c.condim
            g.solref, g.solimp = list(c.solref), list(c.solimp)
            g.friction = [c.friction, 0.005, 0.0001]
    for name in board_geoms:
        g = spec.geom(name)
        g.conaffinity = g.conaffinity | ARM_CONTACT_BIT


def add_tag_geom(body, name: str, material: str, size: float, pos, quat) -> None:
    """Add to spec body ``body`` a tag plate: a box geom ``name`` (``size`` [m] square, 0.4 mm thick, drawn with
    ``material``, group 1, no contact, massless) at ``pos`` / ``quat`` (body frame), and a site ``name`` on its
    printed face (+z side): the tag frame."""
    g = body.add_geom()
    g.name = name
    g.type = mujoco.mjtGeom.mjGEOM_BOX
    half_thickness = 0.0002
    g.size = [size / 2.0, size / 2.0, half_thickness]
    g.pos = list(pos)
    g.quat = list(quat)
    g.material = material
    g.contype = 0
    g.conaffinity = 0
    g.group = 1
    g.mass = 0.0
    site = body.add_site()
    site.name = name
    face = np.zeros(3)        # the site (the tag frame) on the printed face, not at the box's centre
    mujoco.mju_rotVecQuat(face, np.array([0.0, 0.0, half_thickness]), np.asarray(quat, dtype=float))
    site.pos = list(np.asarray(pos, dtype=float) + face)
    site.quat = list(quat)
    site.size = [0.002, 0.002, 0.002]
    site.rgba = [0, 0, 1, 0]


def build_spec(config: SceneConfig | None = None) -> mujoco.MjSpec:
    """The scene as an editable ``MjSpec`` (see the module docstring); :func:`build_scene` compiles it."""
    cfg = config or SceneConfig()
    cfg.validate()
    spec = mujoco.MjSpec.from_file(SCENE_XML)
    spec.option.timestep = cfg.timestep
    T = cfg.true_board_pose
    world = cfg.world or World()

    # ---- board
    board = spec.body("board")
    board.pos = list(T[:3, 3])
    board.quat = list(mj_quat_from_matrix(T[:3, :3]))
    board_geoms = _board_geoms(board, cfg)
    for hole_name, center in zip(HOLES, hole_centers(cfg), strict=True):
        site = board.add_site()
        site.name = f"hole_{hole_name}"
        site.pos = list(center)
        site.size = [cfg.hole_radius, 0.0005, 0.0005]
        site.rgba = [1, 0, 0, 0]
    tx, ty = cfg.board_tag_offset
    ex, ey, erz = world.board_tag_place        # the plate off the drawing, in the board's plane
    half = math.radians(erz) / 2.0
    q_board_tag = (1, 0, 0, 0) if erz == 0.0 else (math.cos(half), 0.0, 0.0, math.sin(half))
    add_tag_geom(board, BOARD_TAG.name, "board_tag", BOARD_TAG.total_size, (tx + ex, ty + ey, 0.0003), q_board_tag)

    # ---- wrist: F/T site, wrist tag on a plate beside the gripper (tag faces back-left: seen by the stereo pair)
    gripper = spec.body("gripper")
    ft = gripper.add_site()
    ft.name = "ft"
    ft.size = [0.004, 0.004, 0.004]
    ft.rgba = [0, 1, 0, 0]
    # plate on the gripper's +y side, its normal 45 deg between +y and -z (gripper axes = ee axes)
    z_t = np.array([0.0, 1.0, -1.0]) / math.sqrt(2.0)
    x_t = np.array([1.0, 0.0, 0.0])
    y_t = np.cross(z_t, x_t)
    R_tag = np.column_stack([x_t, y_t, z_t])
    p_tag = np.array([0.0, 0.045, 0.05])
    if any(world.wrist_tag_mount):
        # the plate off its nominal mount, the motion given in the tag's own axes
        D = offset_transform(world.wrist_tag_mount)
        p_tag, R_tag = p_tag + R_tag @ D[:3, 3], R_tag @ D[:3, :3]
        z_t = R_tag[:, 2]
    q_tag = mj_quat_from_matrix(R_tag)
    add_tag_geom(gripper, WRIST_TAG.name, "wrist_tag", WRIST_TAG.total_size, tuple(p_tag), q_tag)
    bracket = gripper.add_geom()
    bracket.name = "wrist_tag_bracket"
    bracket.type = mujoco.mjtGeom.mjGEOM_BOX
    bracket.size = [WRIST_TAG.total_size / 2.0 + 0.003, WRIST_TAG.total_size / 2.0 + 0.003, 0.002]
    bracket.pos = list(p_tag - 0.0024 * z_t)
    bracket.quat = list(q_tag)
    bracket.contype = 0
    bracket.conaffinity = 0
    bracket.group = 1
    bracket.mass = 0.0
    bracket.rgba = [0.15, 0.15, 0.15, 1]

    # ---- the stereo pair's mount on the tilt link, off the nominal by a rigid motion about the pair's midpoint
    if any(world.camera_mount):
        _move_cameras(spec, offset_transform(world.camera_mount))

    # ---- arm dynamics: gravity compensation on the arm bodies (outside the torque clamp)
    for name in ARM_BODIES:
        spec.body(name).gravcomp = 1.0

    # ---- plug mass
    plug = spec.body("plug")
    plug.mass = cfg.plug_mass
    plug.inertia = [cfg.plug_mass * 8e-5, cfg.plug_mass * 8e-5, cfg.plug_mass * 2e-5]

    # ---- contact pairs: the plug's nose, shank and head with every board geom
    for g in PLUG_COLLISION_GEOMS:
        for b in board_geoms:
            add_pair(spec, g, b, cfg.contact)
        add_pair(spec, g, "floor", cfg.floor_contact)
    _arm_against_board(spec, board_geoms, cfg.contact)
    if cfg.clutter is not None:
        add_clutter(spec, board, cfg.clutter, cfg.contact, ARM_CONTACT_BIT, PLUG_COLLISION_GEOMS)

    # ---- welds
    hold = spec.add_equality()
    hold.name = "gripper_hold"
    hold.type = mujoco.mjtEq.mjEQ_WELD
    hold.objtype = mujoco.mjtObj.mjOBJ_BODY
    hold.name1, hold.name2 = "gripper", "plug"
    ee_pos = spec.site("ee").pos
    # data: anchor (3), relpose pos (3) and quat (4) of body2 in body1, torquescale
    hold.data = [0, 0, 0, ee_pos[0], ee_pos[1], ee_pos[2], 1, 0, 0, 0, 1] + [0] * (len(hold.data) - 11)
    if any(world.grasp):
        # the plug's pose in the gripper off the nominal: T_gripper_plug = T_gripper_ee T_ee_plug
        ee = spec.site("ee")
        T_ge = np.eye(4)
        T_ge[:3, 3] = ee.pos
        qe = np.asarray(ee.quat, dtype=float)
        R_ge = np.zeros(9)
        mujoco.mju_quat2Mat(R_ge, qe / np.linalg.norm(qe))
        T_ge[:3, :3] = R_ge.reshape(3, 3)
        T_gp = T_ge @ world.grasp_transform()
        hold.data = [0, 0, 0, *T_gp[:3, 3], *mj_quat_from_matrix(T_gp[:3, :3]), 1] + [0] * (len(hold.data) - 11)
    hold.solref = list(cfg.weld_solref)
    hold.solimp = list(cfg.weld_solimp)
    hold.active = True
    ret = spec.add_equality()
    ret.name = "retention"
    ret.type = mujoco.mjtEq.mjEQ_WELD
    ret.objtype = mujoco.mjtObj.mjOBJ_BODY
    ret.name1, ret.name2 = "board", "plug"
    ret.data = [0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1] + [0] * (len(ret.data) - 11)
    ret.solref = list(cfg.weld_solref)
    ret.solimp = list(cfg.weld_solimp)
    ret.active = False

    # ---- actuators
    # all position servos, then all velocity servos: contiguous control blocks for the plant
    for j, p_name, kp in zip(ARM_JOINTS, ARM_POS_ACT, cfg.arm_kp, strict=True):
        a = spec.add_actuator()
        a.name = p_name
        a.target = j
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_position(kp=float(kp))
        a.ctrllimited = 0
    for j, v_name, kd in zip(ARM_JOINTS, ARM_VEL_ACT, cfg.arm_kd, strict=True):
        a = spec.add_actuator()
        a.name = v_name
        a.target = j
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_velocity(kv=float(kd))
        a.ctrllimited = 0
    for name, gear, kv in ((BASE_ACT[0], [1, 0, 0, 0, 0, 0], cfg.base_kv),
                           (BASE_ACT[1], [0, 1, 0, 0, 0, 0], cfg.base_kv_lateral),
                           (BASE_ACT[2], [0, 0, 0, 0, 0, 1], cfg.base_kv_yaw)):
        a = spec.add_actuator()
        a.name = name
        a.target = "base_center"
        a.trntype = mujoco.mjtTrn.mjTRN_SITE
        a.gear = gear
        a.set_to_velocity(kv=float(kv))
        a.ctrllimited = 0
        a.forcelimited = 1
        a.forcerange = [-cfg.base_force_limit, cfg.base_force_limit]
    for name, joint in zip(PTU_ACT, PTU_JOINTS, strict=True):
        a = spec.add_actuator()
        a.name = name
        a.target = joint
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_position(kp=cfg.ptu_kp, kv=cfg.ptu_kv)
        a.ctrllimited = 0
    if cfg.line:
        _add_carrier(spec, board, cfg)

    # ---- wrist force/torque sensor (ground truth)
    for stype, name in ((mujoco.mjtSensor.mjSENS_FORCE, "ft_force"), (mujoco.mjtSensor.mjSENS_TORQUE, "ft_torque")):
        s = spec.add_sensor()
        s.name = name
        s.type = stype
        s.objtype = mujoco.mjtObj.mjOBJ_SITE
        s.objname = "ft"
    return spec


def _add_carrier(spec, board, cfg: SceneConfig) -> None:
    """The line's carrier: a slide joint :data:`CARRIER_JOINT` along the board's own x (the row of holes), the
    board body carrying ``carrier_mass``, driven by the velocity servo :data:`CARRIER_ACT` (gain ``carrier_kv``;
    the plant sets its speed, :mod:`wbc.sim.line`). The plug's contacts and retention weld meet a board that moves
    as a body with a velocity, not one teleported step by step."""
    j = board.add_joint()
    j.name = CARRIER_JOINT
    j.type = mujoco.mjtJoint.mjJNT_SLIDE
    j.axis = [1.0, 0.0, 0.0]
    board.explicitinertial = True
    board.mass = cfg.carrier_mass
    # a car body's bulk on the carrier (2 m along, 1.5 m up, 1 m deep) rather than the panel's thin plate
    a2, b2, c2 = 2.0 ** 2, 1.5 ** 2, 1.0 ** 2
    board.inertia = [cfg.carrier_mass * (b2 + c2) / 12.0, cfg.carrier_mass * (a2 + c2) / 12.0,
                     cfg.carrier_mass * (a2 + b2) / 12.0]
    a = spec.add_actuator()
    a.name = CARRIER_ACT
    a.target = CARRIER_JOINT
    a.trntype = mujoco.mjtTrn.mjTRN_JOINT
    a.set_to_velocity(kv=cfg.carrier_kv)
    a.ctrllimited = 0


def _move_cameras(spec, D: np.ndarray, names: tuple[str, str] = ("left", "right")) -> None:
    """Move the cameras ``names`` (children of one body) rigidly by ``D`` (4, 4), given in their parent's axes about
    the cameras' midpoint: p' = c + R_D (p - c) + t_D, R' = R_D R."""
    cams = [spec.camera(n) for n in names]
    c = np.mean([np.asarray(cam.pos, dtype=float) for cam in cams], axis=0)
    for cam in cams:
        if cam.alt.type != mujoco.mjtOrientation.mjORIENTATION_QUAT:
            R = _camera_rotation(cam)
            cam.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
        else:
            q = np.asarray(cam.quat, dtype=float)
            Rf = np.zeros(9)
            mujoco.mju_quat2Mat(Rf, q / np.linalg.norm(q))
            R = Rf.reshape(3, 3)
        p = np.asarray(cam.pos, dtype=float)
        cam.pos = list(c + D[:3, :3] @ (p - c) + D[:3, 3])
        cam.quat = list(mj_quat_from_matrix(D[:3, :3] @ R))


def _camera_rotation(cam) -> np.ndarray:
    """The camera's orientation in its parent from its ``xyaxes`` (MJCF: x and y axes, z = x cross y)."""
    xy = np.asarray(cam.alt.xyaxes, dtype=float)
    x = xy[:3] / np.linalg.norm(xy[:3])
    y = xy[3:] - (xy[3:] @ x) * x
    y /= np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def build_scene(config: SceneConfig | None = None, **overrides) -> Scene:
    """Compile the scene (see the module docstring). ``overrides`` replace fields of ``config`` (or of the default)."""
    cfg = config or SceneConfig()
    if overrides:
        unknown = set(overrides) - set(SceneConfig.__dataclass_fields__)
        if unknown:
            raise ConfigError(f"unknown scene parameters {sorted(unknown)}; valid: "
                              f"{', '.join(SceneConfig.__dataclass_fields__)}")
        cfg = SceneConfig(**{**cfg.__dict__, **overrides})
    spec = build_spec(cfg)
    try:
        model = coarse_planes(spec.compile())
    except ValueError as e:  # pragma: no cover - a broken asset
        raise ConfigError(f"the scene does not compile: {e}") from e
    holes = hole_centers(cfg)
    head = model.geom("plug_head")
    head_depth = -(float(model.geom_pos[head.id][2]) + float(model.geom_size[head.id][1]))
    clutter = () if cfg.clutter is None else tuple(f"clutter_{n}" for n in cfg.clutter.names)
    return Scene(model=model, config=cfg, T_world_board=cfg.true_board_pose,
                 hole_centers_board=holes, plug_head_depth=head_depth, clutter_geoms=clutter)
