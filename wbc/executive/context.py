"""RobotContext: what the skills share: the robot (through its interface), the controllers, the vision tracker, the
one motion that may run at a time, the parameters, and the run's log. The executive's loop calls :meth:`tick` once
per control period.

One tick: watch the arm's safety (clear a halt once the link is back), poll the vision (at its rate), command the
running move (:class:`wbc.moves.MoveExecution`), drive the base alongside a moving line when a
:class:`wbc.executive.line_follower.LineFollower` is on (:attr:`RobotContext.follower`: it takes each new reading
and overrides the base's command; the arm's moves are then written in the board's moving frame), send the
heartbeat, step the robot, let the move observe the new sample. Skills start and cancel moves and read their results;
they never step the robot themselves. Every skill sees the robot only through this context, i.e. the robot interface and
the perception package.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from wbc.control.qp_controller import default_constraints
from wbc.errors import ConfigError
from wbc.executive.geometry import RigGeometry, TaskBoard
from wbc.executive.known_obstacles import KnownObstacles
from wbc.executive.move_request import MoveRequest
from wbc.executive.params import InsertionConfig, StrategyParams
from wbc.executive.records import PhaseOutcome
from wbc.executive.run_log import RunLog
from wbc.executive.vision_tracker import SERVO_RATE, VisionTracker
from wbc.geometry.rotations import exp_so3
from wbc.model.robot_model import RobotModel
from wbc.moves import MoveExecution, MoveResult, MoveSample, Regulator, make_controller
from wbc.moves.drive_path import planar_pose
from wbc.robot_interface import RobotInterface

CONTROLLER_ROLES = ("arm", "whole", "drive")
_ROBOT_METHODS = [name for name in dir(RobotInterface) if not name.startswith("_") and name != "control_period"]


class RobotContext:
    """The skills' shared view of the robot (see the module docstring).

    ``robot``: a :class:`wbc.robot_interface.RobotInterface`; ``model``: the controller's :class:`wbc.RobotModel`
    (differential base); ``controller``: "qp" or "rmrc" for the arm-only and whole-body moves (the base-only drive
    always uses the QP, the one controller that can lock the arm); ``tracker``: a :class:`VisionTracker` (None: no
    vision); ``geometry`` / ``board``: :class:`RigGeometry` / :class:`TaskBoard`; ``insertion`` / ``params``: the
    force insertion's :class:`wbc.executive.params.InsertionConfig` and :class:`wbc.executive.params.StrategyParams`
    (validated here); ``say``: called with
    each event's text (e.g. ``print``); ``controllers``: {role: controller} to use instead of building them (at least
    "arm"); ``message_loss``: the probability that a request from the executive to a skill is lost on the way (fault
    injection; ``rng`` draws it); ``obstacles``: a :class:`wbc.executive.known_obstacles.KnownObstacles` (None:
    none) whose collision terms join the QP controllers it builds (the model needs collision geometry; RMRC takes
    no rows), posed from the board readings at each move's start. The current skill's name is :attr:`phase` (set by
    the skills); the robot time the attempts are timed from, :attr:`attempt_clock` (None until set).
    """

    def __init__(self, robot: RobotInterface, model: RobotModel, *, controller: str = "qp",
                 tracker: VisionTracker | None = None, geometry: RigGeometry | None = None,
                 board: TaskBoard | None = None, insertion: InsertionConfig | None = None,
                 params: StrategyParams | None = None, say: Callable[[str], None] | None = None,
                 controllers: dict | None = None, message_loss: float = 0.0,
                 rng: np.random.Generator | None = None, obstacles: KnownObstacles | None = None) -> None:
        missing = [m for m in _ROBOT_METHODS if not callable(getattr(robot, m, None))]
        if missing:
            raise ConfigError(f"robot must implement wbc.robot_interface.RobotInterface; {type(robot).__name__} lacks "
                              f"{', '.join(missing)}")
        if not isinstance(model, RobotModel):
            raise ConfigError(f"model must be a wbc.RobotModel; got {type(model).__name__}")
        self.robot, self.model = robot, model
        self.insertion = insertion or InsertionConfig()
        self.insertion.validate()
        self.params = params or StrategyParams()
        self.params.validate()
        given = {"deploy": self.params.deploy_arm, "stow": self.params.stow_arm}
        #: the arm's postures the trees move to: the params' where given, else the description's (see arm_posture)
        self.postures = {name: np.array(q, dtype=float) if q is not None else model.posture(name)
                         for name, q in given.items()}
        self.tracker, self.geometry, self.board = tracker, geometry, board
        self.controller_kind = controller
        dt = robot.control_period
        if controllers is not None:
            bad = set(controllers) - set(CONTROLLER_ROLES)
            if bad or "arm" not in controllers:
                raise ConfigError(f"controllers must map roles {', '.join(CONTROLLER_ROLES)} (at least 'arm') to "
                                  f"controllers; got {sorted(controllers)}")
            self.controllers = dict(controllers)
        elif obstacles is None:
            self.controllers = {"arm": make_controller(model, controller, dt=dt)}
            if model.base is not None and model.n_base == 2:
                self.controllers["whole"] = make_controller(model, controller, arm_only=False, dt=dt)
                self.controllers["drive"] = make_controller(model, "qp", arm_only=False, lock_arm=True, dt=dt)
        else:
            self.controllers = self._avoiding_controllers(model, controller, obstacles, dt)
        #: the known obstacles the controllers avoid (None: none)
        self.obstacles = obstacles
        self.say = say
        self.log = RunLog()
        if not (isinstance(message_loss, (int, float)) and 0.0 <= message_loss < 1.0):
            raise ConfigError(f"message_loss must be a probability in [0, 1); got {message_loss!r}")
        self.message_loss = float(message_loss)
        self._rng = rng if rng is not None else np.random.default_rng(0)
        self.move: MoveExecution | None = None
        self.attempt = 0
        self.phase = ""
        self.attempt_clock: float | None = None
        self.tick_hooks: list[Callable[[MoveSample], None]] = []
        #: the base's line follower while it drives alongside a moving board (None: the base obeys the moves)
        self.follower = None
        #: the tool's roll about its axis [rad] in the waypoints (on a line the base stands beside the board and the
        #: tool turns so that the wrist tag faces the head)
        self.tool_roll = 0.0
        self._halt_t: float | None = None
        self._clear_t = -math.inf
        self._arm_zero = np.zeros(len(model.arm_idx))

    @staticmethod
    def _avoiding_controllers(model: RobotModel, controller: str, obstacles: KnownObstacles, dt: float) -> dict:
        """The roles' QP controllers, each with its collision term over the known obstacles."""
        if not isinstance(obstacles, KnownObstacles):
            raise ConfigError(f"obstacles must be a wbc.executive.known_obstacles.KnownObstacles or None; got "
                              f"{type(obstacles).__name__}")
        if controller != "qp":
            raise ConfigError(f"avoiding known obstacles needs the QP controller (its collision rows); got "
                              f"controller={controller!r}")

        def cons(role: str) -> list:
            return default_constraints(model) + [obstacles.term(model, role)]

        out = {"arm": make_controller(model, "qp", dt=dt, constraints=cons("arm"))}
        if model.base is not None and model.n_base == 2:
            out["whole"] = make_controller(model, "qp", arm_only=False, dt=dt, constraints=cons("whole"))
            out["drive"] = make_controller(model, "qp", arm_only=False, lock_arm=True, dt=dt,
                                           constraints=cons("drive"))
        return out

    # ------------------------------------------------------------------ clock and log
    def arm_posture(self, name: str) -> np.ndarray:
        """The arm's posture ``name`` ("deploy" or "stow") [rad], a copy: StrategyParams' ``<name>_arm`` where given,
        else the robot description's keyframe of that name (:meth:`wbc.RobotModel.posture`)."""
        if name not in self.postures:
            raise ConfigError(f"unknown arm posture {name!r}; valid: {', '.join(self.postures)}")
        return self.postures[name].copy()

    def now(self) -> float:
        return self.robot.time()

    def event(self, text: str) -> None:
        self.log.events.append((self.now(), text))
        if self.say is not None:
            self.say(f"[{self.now():7.2f} s] {text}")

    # ------------------------------------------------------------------ the executive's link and faults
    def request_delivered(self, skill: str) -> bool:
        """Whether a request to ``skill`` arrives (False with probability ``message_loss``)."""
        if self.message_loss > 0.0 and self._rng.random() < self.message_loss:
            self.log.lost_requests += 1
            return False
        return True

    def fault_recovered(self, fault: str) -> None:
        self.log.recovered[fault] = self.log.recovered.get(fault, 0) + 1

    # ------------------------------------------------------------------ moves
    def start_move(self, req: MoveRequest) -> MoveExecution:
        """Start ``req`` (cancelling a move still running). While the base follows a moving line the move is written
        in the board's moving frame (the follower's :meth:`~wbc.executive.line_follower.LineFollower.frame_motion`)
        and a move held by the board (``req.yields_across``) gives way across the tool's axis: "=" 0 N force
        regulators on the ee's x and y at the contact hold's gain."""
        if req.role not in self.controllers:
            raise ConfigError(f"no {req.role!r} controller for this model; valid: {', '.join(self.controllers)}")
        if self.follower is not None and req.role != "arm":
            raise ConfigError(f"a {req.role!r} move while the base follows the line: stop following first "
                              "(the base is the follower's)")
        if self.move is not None and not self.move.done:
            self.move.cancel("superseded by a new move")
        hooks = list(self.tick_hooks) + ([req.on_tick] if req.on_tick is not None else [])

        def on_tick(sample: MoveSample) -> None:
            for h in hooks:
                h(sample)

        if self.obstacles is not None:
            self.obstacles.place(req.role, self.now(), self.T_odom_base())
        constraints = list(req.constraints)
        if self.follower is not None and req.yields_across:
            c = self.insertion
            constraints += [Regulator("force", axis, "=", 0.0, gain=c.contact_gain, tolerance=c.contact_tolerance,
                                      name=f"yield_{axis}")
                            for axis in ("x", "y")]
        self.move = MoveExecution(self.robot, self.controllers[req.role], self.model, req.primitive,
                                  constraints, timeout=req.timeout, safety_force=self.insertion.safety_force,
                                  arm_only=req.role == "arm", record=False,
                                  on_tick=on_tick if hooks else None,
                                  frame_motion=self._frame_motion(req))
        return self.move

    def _frame_motion(self, req: MoveRequest):
        """The moving frame of an arm move while the base follows a line (None otherwise); a move on the board
        (``req.contact``) has the follower hold the base's heading."""
        if self.follower is None or req.role != "arm":
            return None
        self.follower.steady = req.contact
        return self.follower.frame_motion()

    def cancel_move(self, reason: str = "cancelled") -> None:
        if self.move is not None:
            self.move.cancel(reason)

    def record(self, name: str, res: MoveResult, ok: bool, label: str, value: float | None = None) -> PhaseOutcome:
        """Log a finished move as a :class:`wbc.executive.records.PhaseOutcome` (and say it)."""
        rec = PhaseOutcome(name=name, status=res.status.value, ok=ok, label=label, t_start=res.start_time,
                           t_end=res.end_time, value=value, force=[float(x) for x in res.end_wrench[:3]],
                           distance=res.distance, message=res.message)
        return self.record_outcome(rec)

    def record_outcome(self, rec: PhaseOutcome) -> PhaseOutcome:
        """Log a finished phase (and say it)."""
        self.log.phases.append(rec)
        self.event(f"{rec.name}: {rec.label}")
        return rec

    # ------------------------------------------------------------------ state the skills read
    def q(self) -> np.ndarray:
        """The model's configuration from odometry and the measured arm joints."""
        q = self.model.neutral()
        if self.model.base is not None:
            x, y, yaw, _ = self.robot.base_odometry()
            q[self.model.base_idx] = (x, y, yaw)
        q[self.model.arm_idx] = self.robot.arm_positions()
        return q

    def T_odom_base(self) -> np.ndarray:
        x, y, yaw, _ = self.robot.base_odometry()
        return planar_pose(x, y, yaw)

    def T_base_ee(self) -> np.ndarray:
        """The ee in the base frame from the measured arm joints."""
        q = self.q()
        return np.linalg.inv(self.model.fk(q, "base")) @ self.model.fk(q)

    def tool_waypoint(self, standoff: float, offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """T_tag_ee of the board's :meth:`TaskBoard.tool_waypoint` with the tool turned by :attr:`tool_roll` about
        its axis."""
        T = self.board.tool_waypoint(standoff, offset)
        if self.tool_roll:
            T[:3, :3] = T[:3, :3] @ exp_so3(np.array([0.0, 0.0, self.tool_roll]))
        return T

    # ------------------------------------------------------------------ the tick
    def _watch_halt(self) -> None:
        """The arm's safety halted it (a missed heartbeat): keep sending heartbeats, clear the halt every
        ``params.halt_retry`` [s] (while the link is still down the watchdog halts it again), and count a recovery
        once the arm has stayed enabled ``params.halt_settle`` [s] after a clear."""
        robot, now = self.robot, self.robot.time()
        if robot.arm_halted():
            if self._halt_t is None:
                self._halt_t = self._clear_t = now
                self.event("the arm's safety halted it (heartbeats lost); waiting for the link")
            if now - self._clear_t >= self.params.halt_retry:
                robot.clear_halt()
                self._clear_t = now
        elif self._halt_t is not None and now - self._clear_t >= self.params.halt_settle:
            self.event(f"halt cleared: the link is back after {now - self._halt_t:.1f} s")
            self.fault_recovered("heartbeat_loss")
            self._halt_t = None

    def tick(self) -> None:
        """One control period: the arm's halt, vision, the move's command, heartbeat, step, the move's observation."""
        self._watch_halt()
        if self.tracker is not None:
            view = self.tracker.poll()
            if self.follower is not None and view is not None:
                self.follower.feed(view)
            if self.obstacles is not None and view is not None and view.T_base_board is not None:
                self.obstacles.see(view.stamp, view.T_base_board, self.T_odom_base())
        mv = self.move
        running = mv is not None and not mv.done
        if running:
            mv.command()
        if self.follower is not None:
            self.robot.command_base(*self.follower.command())
        if not running or mv.done:          # a move still running after its command has sent this period's heartbeat
            self.robot.heartbeat()
        self.robot.step()
        if running:
            mv.observe()

    def start_following(self, follower) -> None:
        """Hand the base to ``follower`` (a :class:`wbc.executive.line_follower.LineFollower`); vision runs at the
        camera's rate meanwhile."""
        self.follower = follower
        if self.tracker is not None:
            self.tracker.rate_floor = SERVO_RATE

    def stop_following(self) -> None:
        """Take the base back from the follower (stopped) and vision back to its own rate."""
        if self.follower is not None:
            self.follower = None
            self.robot.command_base(0.0, 0.0)
        if self.tracker is not None:
            self.tracker.rate_floor = 0.0

    def halt_motion(self) -> None:
        """Stop everything: cancel the move, zero arm and base commands."""
        self.cancel_move("halted by the executive")
        self.robot.command_arm_velocity(self._arm_zero)
        self.robot.command_base(0.0, 0.0)


__all__ = ["CONTROLLER_ROLES", "RobotContext"]
