"""One whole simulated trial (SPEC 9-10): the plant from a start pose relative to the board, the robot side built as a
real robot's would be (its model, calibration, mounts, the task board's drawing), a strategy's tree run by the
executive, and the verdict from the ground truth.

Start pose (``start`` = (X [m], Y [m], heading [deg])): the base's origin X metres in front of the target hole along
the board's normal, Y metres to the side (positive: to the robot's left when it faces the board), turned
``heading`` degrees (counter-clockwise seen from above) from facing the board. Accepted: 0.9 <= X <= 4 m (nearer, the
base would touch the board), |Y| <= 3 m, |heading| <= 90 deg. The arm starts stowed, the head level and forward.

The robot side gets: the controller's model of the mobile WAM; a stereo calibration made from the cameras' nominal
model with a seeded calibration error (:meth:`StereoCalibration.with_error`, one per trial as each robot has one);
the nominal mounts (:func:`wbc.sim.nominal_mounts`); and vision either rendered (``vision="render"``: images through
the tag detector) or projected (``"project"``: the plant's on-board corner detector). Ground truth is read only for
the verdict: the plug in the target hole and the gripper let go is a success; the check passing with the plug in a
neighbour is a failure ("plug in the wrong hole").

Randomness: the plant is seeded with ``seed`` (its sensor and projection noise), the calibration error with
[seed, 1]. Attempts are timed from the end of the deploy (SPEC 10), the trial from the start.
"""

from __future__ import annotations

import math
import time

import numpy as np

from wbc.campaign.faults import FaultRates, as_rates, fault_summary
from wbc.errors import ConfigError
from wbc.executive import (
    STRATEGIES,
    VISION_MODES,
    Executive,
    RigGeometry,
    RobotContext,
    TaskBoard,
    VisionTracker,
    build_tree,
)
from wbc.executive.drive_up import floor_normal
from wbc.executive.known_obstacles import KnownObstacles
from wbc.model.obstacle import Obstacle
from wbc.model.robot_model import RobotModel
from wbc.perception import Fiducial, StereoCalibration, StereoTagPipeline
from wbc.trials.insertion_trial import CONTROLLERS, default_model, default_scene, force_sensing

START_LIMITS = {"x": (0.9, 4.0), "y": (-3.0, 3.0), "heading_deg": (-90.0, 90.0)}
#: SPEC 10's grid area: X [m], Y [m], heading [deg]
GRID_AREA = {"x": (1.5, 2.5), "y": (-2.0, 2.0), "heading_deg": (-60.0, 60.0)}
_HEAD: dict = {}


def check_start(start) -> tuple[float, float, float]:
    """(X, Y, heading_deg) checked against :data:`START_LIMITS` (:class:`wbc.ConfigError` naming the bounds)."""
    try:
        x, y, h = (float(v) for v in start)
    except (TypeError, ValueError):
        raise ConfigError(f"start must be three numbers (X [m], Y [m], heading [deg]); got {start!r}") from None
    for name, v in zip(("x", "y", "heading_deg"), (x, y, h), strict=True):
        lo, hi = START_LIMITS[name]
        if not (math.isfinite(v) and lo <= v <= hi):
            where = " (the base would be inside or against the board)" if name == "x" and v < lo else ""
            raise ConfigError(f"start {name} = {v} is out of range [{lo}, {hi}]{where}")
    return x, y, h


def start_base_pose(scene, start) -> tuple[float, float, float]:
    """The base's world pose (x, y, yaw) for a start relative to the board (module docstring)."""
    x, y, h = check_start(start)
    T = scene.T_world_board_nominal          # starts stay relative to the board's nominal pose
    n = floor_normal(T)
    left = np.array([-n[1], n[0], 0.0])            # to the robot's left when it faces the board (-n)
    p = T[:3, 3] + x * n - y * left
    yaw = math.atan2(-n[1], -n[0]) + math.radians(h)
    return float(p[0]), float(p[1]), float(yaw)


def board_tag_visible(start, scene=None, cameras: str = "any") -> bool:
    """Whether the board tag can be seen from ``start`` (some head angle shows it whole to one camera, ``cameras``
    "any", or to both, "both"; nothing in the way: :meth:`wbc.sim.GroundTruth.board_tag_view`), with the arm stowed.
    Ground truth, for choosing starts."""
    return board_tag_hidden_why(start, scene, cameras) is None


def board_tag_hidden_why(start, scene=None, cameras: str = "any") -> str | None:
    """Why the board tag cannot be seen from ``start`` with the arm stowed (:meth:`wbc.sim.GroundTruth.board_tag_sight`,
    with the cameras it needs named), or None when it can (:func:`board_tag_visible`). Ground truth."""
    from wbc.sim import GroundTruth, Plant, arm_posture

    scene = scene if scene is not None else default_scene()
    plant = Plant.from_scene(scene, seed=0, base_pose=start_base_pose(scene, start),
                             arm_q=arm_posture("stow"))
    try:
        view, why = GroundTruth(plant).board_tag_sight(cameras=cameras)
    finally:
        plant.close()
    if view is not None:
        return None
    return f"no camera sees the board tag: {why}" if cameras == "any" else f"not both cameras see the board tag: {why}"


def sample_start(rng: np.random.Generator, area: dict | None = None, visible: bool = True,
                 max_draws: int = 100) -> tuple[float, float, float]:
    """A start (X, Y, heading_deg) uniform in ``area`` (default :data:`GRID_AREA`), redrawn until the board tag is
    visible from it to at least one camera when ``visible`` (SPEC 10 leaves out starts with no tag in view; the
    robot's one-camera glimpse turns the base towards a tag one camera sees)."""
    area = area or GRID_AREA
    for _ in range(max_draws):
        start = tuple(float(rng.uniform(*area[k])) for k in ("x", "y", "heading_deg"))
        if not visible or board_tag_visible(start):
            return start
    raise ConfigError(f"no start with the board tag in view in {max_draws} draws from {area}")


def head_model() -> RobotModel:
    """The pan-tilt chain of the mobile WAM (built once per process)."""
    if "head" not in _HEAD:
        from wbc.sim import MOBILE_WAM_XML

        _HEAD["head"] = RobotModel.from_mjcf(MOBILE_WAM_XML, "ptu_tilt", arm_joints=("pan", "tilt"))
    return _HEAD["head"]


def collision_model() -> RobotModel:
    """The controller's model of the mobile WAM with its collision geometry (geom group 1), built once per process:
    the robot side's model in a cluttered scene."""
    if "collision" not in _HEAD:
        from wbc.sim import mobile_wam

        _HEAD["collision"] = mobile_wam(collision_groups=(1,))
    return _HEAD["collision"]


def known_clutter(T_tag_hole: np.ndarray) -> KnownObstacles:
    """What the robot knows of the clutter: the board's drawing of its parts (:func:`wbc.sim.clutter.nominal_layout`,
    in the target hole's frame) and the pillar at its nominal place in the world, as :class:`wbc.Obstacle` values;
    never the trial's drawn layout."""
    from wbc.sim.clutter import nominal_layout

    def obstacle(p):
        if p.kind == "box":
            return Obstacle.box(p.size, p.T, name=p.name)
        return Obstacle.capsule(p.size[0], 2.0 * p.size[1], p.T, name=p.name)

    layout = nominal_layout()
    return KnownObstacles([obstacle(p) for p in layout.parts], [obstacle(layout.pillar)], T_tag_hole)


def trial_clutter(clutter, seed: int):
    """The trial's :class:`wbc.sim.clutter.ClutterLayout`: drawn from ``seed`` when ``clutter`` is True, None when
    False, or the given layout."""
    from wbc.sim.clutter import ClutterLayout

    if isinstance(clutter, ClutterLayout) or clutter is None:
        return clutter
    if isinstance(clutter, bool):
        return ClutterLayout.draw(seed) if clutter else None
    raise ConfigError(f"clutter must be True, False or a wbc.sim.clutter.ClutterLayout; got {clutter!r}")


def robot_side(plant, scene, seed: int, vision: str, controller: str, say=None,
               message_loss: float = 0.0, robot=None, params=None) -> RobotContext:
    """The robot side of a trial over ``plant`` (module docstring); ``robot``: the interface the skills use (default
    the plant itself; e.g. :func:`wbc.trials.insertion_trial.force_sensing` over it); ``params``: the strategy's
    :class:`wbc.executive.StrategyParams` (None: the defaults). In a cluttered scene (``scene.config.clutter``) the
    robot knows the clutter's drawing (:func:`known_clutter`) and its QP controllers avoid it."""
    from wbc.sim import BOARD_TAG, WRIST_TAG, nominal_mounts

    mounts = nominal_mounts(scene)
    geometry = RigGeometry(head_model(), mounts["T_tilt_left"], mounts["T_ee_wrist"])
    board = TaskBoard(mounts["T_tag_hole"], scene.config.hole_spacing)
    cm = plant.camera_model
    cal = StereoCalibration.from_pinhole(cm.width, cm.height, cm.fovy_deg, cm.T_left_right)
    cal = cal.with_error(np.random.default_rng([seed, 1]))
    fids = [Fiducial("board", BOARD_TAG.tag_id, BOARD_TAG.black_size),
            Fiducial("wrist", WRIST_TAG.tag_id, WRIST_TAG.black_size)]
    tracker = VisionTracker(plant, StereoTagPipeline(cal, fids, board="board", wrist="wrist"), geometry, mode=vision)
    cluttered = scene.config.clutter is not None
    obstacles = known_clutter(board.T_tag_hole) if cluttered else None
    return RobotContext(plant if robot is None else robot, collision_model() if cluttered else default_model(),
                        controller=controller, tracker=tracker, geometry=geometry, board=board, say=say,
                        message_loss=message_loss, rng=np.random.default_rng([seed, 4]), params=params,
                        obstacles=obstacles)


WORLDS = ("nominal", "varied")


def trial_world(world, seed: int):
    """The :class:`wbc.sim.world.World` of a trial: ``"varied"`` or None (the default) drawn from ``seed`` with every
    variation group, ``"nominal"`` today's world, one group's name of :data:`wbc.sim.world.VARIATIONS` (or several
    joined by "+", e.g. ``"board_pose+grasp"``) drawn from ``seed`` with only those groups varied (the ablation's
    rows), or a given World."""
    from wbc.sim.world import VARIATIONS, World

    if isinstance(world, World):
        return world
    if world is None or world == "varied":
        return World.draw(seed)
    if world == "nominal":
        return World.nominal()
    groups = world.split("+") if isinstance(world, str) else []
    if groups and all(g in VARIATIONS for g in groups):
        return World.draw(seed, vary=tuple(groups))
    raise ConfigError(f"unknown world {world!r}; valid: {', '.join(WORLDS)}, a variation group "
                      f"({', '.join(VARIATIONS)}, or several joined by '+') or a wbc.sim.world.World")


def trial_scene(world, line: bool = False, clutter=None):
    """The scene realising ``world``: the default scene (built once) for the nominal world, else built for it;
    ``line``: with the board on the line's carrier (:class:`wbc.sim.scene.SceneConfig`'s ``line``); ``clutter``: a
    :class:`wbc.sim.clutter.ClutterLayout` placed in it (None: none)."""
    if world.is_nominal and not line and clutter is None:
        return default_scene()
    from wbc.sim import build_scene

    return build_scene(world=None if world.is_nominal else world, line=line, clutter=clutter)


def trial_line(line_speed: float, line_stops: bool, seed: int):
    """The trial's :class:`wbc.sim.line.LineMotion`: ``line_speed`` [m/s] (0: the still board) with its ripple and,
    with ``line_stops``, its stops drawn from [seed, 8]."""
    from wbc.sim.line import MAX_LINE_SPEED, LineMotion

    if isinstance(line_speed, bool) or not isinstance(line_speed, (int, float)) or not (
            0.0 <= line_speed <= MAX_LINE_SPEED):
        raise ConfigError(f"line_speed must be a speed in [0, {MAX_LINE_SPEED:g}] m/s; got {line_speed!r}")
    if line_stops and line_speed == 0.0:
        raise ConfigError("line_stops needs a moving line: give a line_speed above 0")
    if line_speed == 0.0:
        return LineMotion.still()
    return LineMotion.draw(float(line_speed), np.random.default_rng([seed, 8]), stops=bool(line_stops))


class ContactTracking:
    """Ground truth for the record only: the plug tip's offset from the target hole across the hole's axis [m]
    while the tip is within :data:`CONTACT_BAND` of the board's surface (in contact or about to be), sampled every
    :data:`TRACK_EVERY` control periods."""

    def __init__(self, plant) -> None:
        from wbc.sim import GroundTruth

        self.gt = GroundTruth(plant)
        self.samples: list[float] = []
        self._k = 0

    def on_step(self) -> None:
        self._k += 1
        if self._k % TRACK_EVERY:
            return
        T = self.gt.hole_pose("target")
        e = T[:3, :3].T @ (self.gt.ee_pose()[:3, 3] - T[:3, 3])
        if abs(e[2]) <= CONTACT_BAND:
            self.samples.append(math.hypot(e[0], e[1]))

    def summary(self) -> dict | None:
        if not self.samples:
            return None
        x = np.array(self.samples)
        return {"median_mm": float(1e3 * np.median(x)), "p95_mm": float(1e3 * np.percentile(x, 95)),
                "max_mm": float(1e3 * x.max()), "samples": len(x)}


#: the plug tip within this of the board's surface counts as in contact for the tracking error [m]
CONTACT_BAND = 0.005
#: the tracking error is sampled every this many control periods
TRACK_EVERY = 10


def run_trial(strategy: str = "vs-fi", start=(2.0, 0.0, 0.0), *, seed: int = 0, vision: str = "project",
              controller: str = "qp", say=None, on_tree=None, max_sim_time: float = 150.0,
              max_wall_time: float = 900.0, faults=None, on_step=None, force_model=None, world="varied",
              params=None, line_speed: float = 0.0, line_stops: bool = False, clutter=False) -> dict:
    """Run one trial; returns its JSON-ready record: ``success``, ``attempts``, ``sim_time_s``, ``attempt_times_s``,
    ``seed``, ``strategy``, ``start``, ``hole`` (ground truth: the hole the plug is in, or None), ``reason`` (why it
    failed; None on success), ``controller``, ``vision``, ``wall_time_s``, ``plug_held_by_gripper`` (ground truth at
    the end), ``truth`` (where the base really parked), ``robot_hole`` (the robot's own verdict by vision: "left",
    "target", "right" or None, :mod:`wbc.executive.hole_judgement`; ``hole_judgement`` its details),
    ``robot_claimed_success`` (the executive's result: a claim with ``hole`` not the target is a silent failure),
    ``contacts_after_retention`` (control periods after the retention ending with a robot geom, arm or base, touching
    the board), ``arm_board_contacts`` (control periods of the whole run ending with an arm or gripper geom touching
    the board), ``plug_contacts_max``, ``retained_drift_m`` [m] (the retained plug's largest move from its retained
    place), ``phases``, ``attempt_results``, ``events``. ``say`` is
    called with each event's text as it happens, ``on_tree`` (if given) with the tree's text before the run; the run
    is bounded by ``max_sim_time`` [s] of robot time and ``max_wall_time`` [s] of computing. ``faults``: fault rates
    (:class:`wbc.campaign.faults.FaultRates` or a dict of its fields; "all": the stated rates), or "targeted" (each
    fault placed inside its phase: :class:`wbc.campaign.targeted_faults.TargetedFaults`, or a dict of its fields with
    ``"mode": "targeted"``); None or "none": no faults; scheduled from the seed; the record's ``faults`` then says,
    per kind and per fault, what each did (:func:`wbc.campaign.fault_outcome.fault_summary`). ``on_step`` (if given)
    is called as ``on_step(plant, ctx)`` after every control period (e.g. to record the run for a replay).
    ``force_model``: the plant's :class:`wbc.sim.ForceModel` (None: none); with one, the robot senses force
    through its own model (:func:`wbc.trials.insertion_trial.force_sensing`) and the record carries
    ``force_model`` (default: drawn from the seed when the world's force-model variation is on). ``world``:
    the trial's world (:func:`trial_world`: "varied" drawn from the seed, "nominal", or a
    :class:`wbc.sim.world.World`); the record's ``world`` is its :meth:`~wbc.sim.world.World.to_dict`. ``params``:
    the strategy's :class:`wbc.executive.StrategyParams` (None: the defaults). ``line_speed`` [m/s] (0 to 0.25;
    default 0, the still board) puts the board on a moving line (:func:`trial_line`, with seeded stops when
    ``line_stops``); the robot is told neither; the record's ``line`` is the line's
    :meth:`~wbc.sim.line.LineMotion.to_dict` (None for a still board) and ``contact_tracking`` the plug's offset
    from the hole across its axis while at the surface (:class:`ContactTracking`; None when it never got there).
    ``clutter``: True places parts on the board around the target hole and a pillar beside the park, drawn from the
    seed (:func:`trial_clutter`, :mod:`wbc.sim.clutter`), the robot told their drawing (:func:`known_clutter`); the
    record's ``clutter`` is the layout's :meth:`~wbc.sim.clutter.ClutterLayout.to_dict` (None without) and
    ``arm_obstacle_contacts`` the control periods ending with an arm or gripper geom touching a clutter geom."""
    from wbc.sim import GroundTruth, Plant, arm_posture

    if strategy not in STRATEGIES:
        raise ConfigError(f"unknown strategy {strategy!r}; valid: {', '.join(STRATEGIES)}")
    if vision not in VISION_MODES:
        raise ConfigError(f"unknown vision mode {vision!r}; valid: {', '.join(VISION_MODES)}")
    if controller not in CONTROLLERS:
        raise ConfigError(f"unknown controller {controller!r}; valid: {', '.join(CONTROLLERS)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer; got {seed!r}")
    seed = int(seed)
    start = check_start(start)
    wall0 = time.perf_counter()
    world = trial_world(world, seed)
    if force_model is None and world.force_model:
        from wbc.sim import ForceModel

        force_model = ForceModel.draw(np.random.default_rng([seed, 7]))
    line = trial_line(line_speed, line_stops, seed)
    layout = trial_clutter(clutter, seed)
    if layout is not None and controller != "qp":
        raise ConfigError(f"a cluttered trial needs the QP controller (its collision rows); got {controller!r}")
    scene = trial_scene(world, line=line.moving, clutter=layout)
    rates = as_rates(faults)
    plant_faults, message_loss = (rates.draw(seed, horizon=max_sim_time) if isinstance(rates, FaultRates)
                                  else (None, 0.0))
    targeted = rates.scheduler(seed, strategy) if rates is not None and not isinstance(rates, FaultRates) else None
    plant = Plant.from_scene(scene, seed=seed, base_pose=start_base_pose(scene, start),
                             arm_q=arm_posture("stow"), faults=plant_faults, force_model=force_model,
                             line=line if line.moving else None)
    tracking = ContactTracking(plant)
    robot = None if force_model is None else force_sensing(plant, scene)
    truth: dict = {}
    T_hole = scene.hole_pose("target")

    def watch(text: str) -> None:
        # ground truth for the record only: where the base really parked, relative to the hole
        if "drive up:" in text or "refine the park:" in text:
            park = _base_in_hole_frame(GroundTruth(plant).base_pose(), T_hole)
            truth["park" if "refine" in text else "park_first"] = park
        if say is not None:
            say(text)

    try:
        ctx = robot_side(plant, scene, seed, vision, controller, say=watch, message_loss=message_loss, robot=robot,
                         params=params)
        root = build_tree(strategy, ctx)
        ex = Executive(ctx, root, max_sim_time=max_sim_time, max_wall_time=max_wall_time)
        if on_tree is not None:
            on_tree(ex.show())
        def step_hook(plant, ctx):
            tracking.on_step()
            if targeted is not None:
                targeted.on_step(plant, ctx)
            if on_step is not None:
                on_step(plant, ctx)

        ex.begin()
        try:
            while ex.step():
                step_hook(plant, ctx)
        finally:
            res = ex.finish()
        gt = GroundTruth(plant)
        st = gt.plug_state()
        hole = st.inserted_hole
        judged = ctx.log.hole_judgement or {}
        success = res.success and hole == "target"
        reason = res.reason
        if res.success and hole != "target":
            reason = f"plug in the {hole} hole" if hole else "the check passed but the plug is not in a hole"
        times = []
        for k, a in enumerate(ctx.log.attempts):
            t_from = a.t_start if k or ctx.attempt_clock is None else ctx.attempt_clock
            times.append(a.t_end - t_from)
        return {"success": bool(success), "attempts": len(ctx.log.attempts), "sim_time_s": res.sim_time_s,
                "attempt_times_s": times, "seed": seed, "strategy": strategy,
                "start": {"x_m": start[0], "y_m": start[1], "heading_deg": start[2]}, "hole": hole,
                "reason": None if success else reason, "controller": controller, "vision": vision,
                "wall_time_s": time.perf_counter() - wall0, "plug_held_by_gripper": bool(st.held),
                "truth": truth, "world": world.to_dict(), "robot_hole": judged.get("hole"),
                "robot_claimed_success": bool(res.success),
                "hole_judgement": ctx.log.hole_judgement, "contacts_after_retention": gt.contacts_after_retention,
                "arm_board_contacts": gt.arm_board_contacts,
                "clutter": layout.to_dict() if layout is not None else None,
                "arm_obstacle_contacts": gt.arm_obstacle_contacts,
                "plug_contacts_max": gt.plug_contacts_max, "retained_drift_m": gt.retained_drift,
                "faults": (fault_summary(plant, ctx.log, plant.time(), bool(success), claimed=bool(res.success),
                                         placed=targeted.placed if targeted is not None else None)
                           if rates is not None else None),
                "line": line.to_dict() if line.moving else None, "contact_tracking": tracking.summary(),
                "phases": [p.to_dict() for p in ctx.log.phases],
                "attempt_results": [a.to_dict() for a in ctx.log.attempts],
                "events": [[t, e] for t, e in ctx.log.events],
                **({"force_model": force_model.to_dict()} if force_model is not None else {})}
    finally:
        plant.close()


def _base_in_hole_frame(base_pose, T_hole: np.ndarray) -> dict:
    """The true base pose as (X in front [m], Y to the side [m], heading [deg]) relative to the hole (the start's
    convention)."""
    n = floor_normal(T_hole)
    left = np.array([-n[1], n[0], 0.0])
    d = np.array([base_pose[0], base_pose[1], 0.0]) - T_hole[:3, 3] * np.array([1.0, 1.0, 0.0])
    yaw0 = math.atan2(-n[1], -n[0])
    h = (base_pose[2] - yaw0 + math.pi) % (2 * math.pi) - math.pi
    return {"x_m": float(d @ n), "y_m": float(-(d @ left)), "heading_deg": math.degrees(h)}
