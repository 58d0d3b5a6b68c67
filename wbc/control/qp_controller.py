"""The weighted-QP whole-body controller: RMRC's control law recast as a QP with limits.

Each tick, at configuration q, with one kinematics pass shared by every term::

    minimise    sum_i  1/2 v^T H_i v + c_i^T v              (tasks: pose, manipulability, posture, base, damping)
    subject to  G v <= h,  A v = b,  lb <= v <= ub          (constraints: joint-limit dampers, velocity limits, ...)

over the control inputs v (base inputs first, then the arm joints; see wbc.RobotModel). With the default terms
(:func:`default_tasks`) the objective's minimiser is RMRC's command, v = J+ x_dot + k_null N grad M: the pose task
gives the pseudo-inverse (the regularisation metric W acts only in the pose task's null space, so the pseudo-inverse
is undamped except near singularities, where RMRC's own damping rule applies), and the manipulability task's linear
term over the metric's curvature gives the null-space climb at RMRC's rate. A test checks the two commands agree to
1e-7 wherever no constraint is active. What the QP adds is what RMRC cannot express: joint-limit dampers and velocity
limits as hard rows, locked joints, and the base held once the end-effector is on a still target, or while a damper
binds, as far as that does not make the arm's manipulability fall faster (:meth:`QPController._held_base`).

Three steps make the QP keep RMRC's virtues where the one-QP form would trade them away:

* saturation in the null space (``saturation="null_space"``, the default): when the unconstrained minimiser v0 of the
  objective leaves the box (a velocity limit or a joint-limit damper would slow the task), the task's direction is
  kept and the redundancy buys the largest feasible task scale (wbc.control.null_space_saturation, after Flacco, De
  Luca and Khatib): inputs that would leave the box are held at their bounds one by one and the task's rate
  xdot = J v0 is re-solved on the rest with the metric-weighted pseudo-inverse, giving the largest s found with
  J v = s xdot inside the box; the command is then the QP's objective minimised under J v = s xdot and every
  constraint (the secondary tasks and the base hold in what is left; ``last_scale`` holds s, ``last_stages`` is 2).
  Where v0 lies in the box nothing changes: the command is RMRC's. ``saturation="uniform"`` is the former default,
  RMRC's own way: the linear term is divided by the largest ratio of an input to its limit, which scales that
  minimiser down uniformly (clipping input by input instead would let the arm stretch to make up for a saturated
  base); ``"none"`` leaves the objective unscaled (the solver clips it);
* an exact hierarchy when a constraint is active: the null-space projection keeps the secondary tasks off the pose
  only while no bound or row is active, so when one is (a joint-limit damper, say) and it moves the solution off the
  objective's unconstrained minimiser, the tick is solved again in two stages, the pose task and the metric alone
  (v1), then the whole objective under J v = J v1 (``last_stages`` is 3 then, 1 otherwise);
* the interior shortcut: when that minimiser (scaled, with uniform scaling) lies in the box and meets every
  inequality row it is the QP's solution, taken exactly rather than to a solver's tolerance (``interior_shortcut``).

Building (:meth:`QPController.build`, returns an inspectable :class:`wbc.control.qp.QP`) is separate from solving
(:meth:`QPController.solve`). The solver objects are kept across ticks and warm-started: DAQP's workspace (the
default) or one proxsuite dense solver per problem shape, updated every tick; any qpsolvers backend can be chosen by
name instead. A failed or infeasible solve never returns NaN: it returns a safe command (damped least squares on the
pose task, clipped into the box; zero if the box is empty) and sets ``status``; with ``strict=True`` it raises
:class:`wbc.SolverError` carrying the problem. QPController implements the controller protocol
(:class:`wbc.control.protocol.Controller`). How its command compares with RMRC's and placo's on the mobile WAM and a
held-out robot, and what a tick costs: README ("The QP controller").
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wbc.constraints import Constraint, ConstraintTerm, JointLimitDamper, TickContext, VelocityLimit
from wbc.constraints.constraint import merge_bounds
from wbc.control.fast_path import DefaultFastPath, default_terms
from wbc.control.hand_modulation import HandModulation
from wbc.control.null_space_saturation import SATURATIONS, SnsWork, null_space_step, saturation_option, scale_uniformly
from wbc.control.projected_hierarchy import add_projected, floor_metric
from wbc.control.qp import QP
from wbc.control.qp_solvers import make_backend
from wbc.control.solve_checks import finalize, finalize_box, rows_hold, safe_command, verdict
from wbc.control.strict_hierarchy import StrictHierarchy, build_strict, level_buffers, solve_strict, strict_options
from wbc.control.uniform_scale import scaled_minimiser
from wbc.errors import ConfigError, SolverError
from wbc.model.robot_model import RobotModel
from wbc.settings import bump
from wbc.tasks import BaseTask, DampingTask, FrameTask, ManipulabilityTask, PostureTask, Task
from wbc.tasks.frame_task import singular_damping


def default_tasks(robot: RobotModel) -> list[Task]:
    """The default objective: RMRC's law (SPEC 4) as QP terms, with a base hold on a still target.

    Pose (gain 4 1/s, 0.5 m/s cap); damping 1e-5 on every input, which with no base weight in the metric
    (BaseTask.cost 0) makes the null-space projector the orthogonal one RMRC uses; the manipulability climb at cost
    2e-5, whose linear term over that 1e-5 curvature gives RMRC's climb rate k_null = 2; posture at cost 0 (off:
    RMRC has none, and any posture weight changes the null-space metric; set a cost to use it); the base's hold
    once the end-effector is on a still target (BaseTask.hold_cost). So when no constraint is active the command
    is RMRC's (to 1e-7, tested) until the target is reached, after which the arm climbs alone where that keeps its
    manipulability rising; where RMRC would cross a joint limit the dampers hold the arm inside and the hierarchy
    keeps the pose (examples/compare_rmrc_qp.py, README)."""
    frame = FrameTask()
    tasks: list[Task] = [frame, ManipulabilityTask(cost=2e-5), PostureTask(robot, cost=0.0)]
    if robot.base is not None:
        tasks.append(BaseTask(robot, frame))
    tasks.append(DampingTask(robot, cost=1e-5))
    return tasks


def default_constraints(robot: RobotModel) -> list[ConstraintTerm]:
    """The default rows: joint-limit velocity dampers and velocity limits."""
    return [JointLimitDamper(), VelocityLimit()]


class QPController:
    """Weighted-QP whole-body controller (see the module docstring).

    Parameters:

    * ``tasks`` and ``constraints`` replace the defaults (:func:`default_tasks`, :func:`default_constraints`);
    * ``solver``: "daqp" (default: DAQP's reusable workspace, warm working set), "proxsuite" (one dense ProxQP
      object updated and warm-started every tick) or "qpsolvers:<name>" for any qpsolvers backend
      (wbc.available_backends()); their costs per solve are in README ("Speed");
    * ``strict``: raise :class:`wbc.SolverError` instead of falling back to a safe command;
    * ``hierarchy``: "projected" (default) adds the secondary tasks (posture, manipulability;
      ``Task.role == "secondary"``) and the regularisation metric W (the damping and base-weight tasks) through the
      null-space projector N = I - W^-1 J^T (J W^-1 J^T)^-1 J of the pose task's Jacobian J, as RMRC adds its
      null-space climb; then no secondary task can bias the pose at convergence (the argument is in
      wbc.control.projected_hierarchy.add_projected), and the metric does not damp the pseudo-inverse (W's
      range-space part would slow every reach by w / sigma^2). The range space is damped only near the pose task's
      singularities, by RMRC's rule (FrameTask.singular_damping). "weighted" sums every task as it is: a soft
      hierarchy set by the weights alone, which leaves a steady pose error wherever a secondary task keeps the robot
      moving in the null space. "strict" solves the tasks and rows of ``levels`` lexicographically: each level
      at the optimum of the levels above (wbc.control.strict_hierarchy: a sequence of QPs over the null space of
      the levels above, with the inequality rows of each kept at its optimal slacks);
    * ``levels`` (with hierarchy="strict" only, and then required): the priority levels, highest first, each a list
      of tasks (objectives, summed within the level) and/or constraint terms (their rows soft by priority: a row
      that cannot hold is relaxed by the least violation the levels above allow); ``tasks`` is then left None (the
      levels' tasks become ``self.tasks``), and ``constraints`` are the hard rows that hold above every level
      (default: joint-limit dampers and velocity limits). The uniform scaling and the interior shortcut do not
      apply to it;
    * ``fast_path`` (default True): build the QP of the default terms in one compiled pass (wbc.control.fast_path:
      the same QP, without the per-term orchestration), with the inequality rows of any row terms listed after the
      default ones (``ConstraintTerm.rows_only``, e.g. CollisionAvoidance) stacked on it; False forces the modular
      build;
    * ``saturation``: what happens when the objective's unconstrained minimiser leaves the box (module docstring):
      "null_space" (default: the task's direction kept, the largest feasible task scale found by saturating inputs
      in the null space; ``last_scale`` holds it, 1 when nothing saturated, -1 when no scale fitted and the tick
      fell back to the uniform scaling), "uniform" (every input scaled down together, RMRC's way and the former
      default) or "none" (unscaled: the solver clips). ``last_ratio`` holds the largest ratio of the minimiser's
      inputs to their velocity limits (0 when not computed, with "none");
    * ``saturate_base`` (default False): whether the null-space saturation may hold the base's inputs at their
      bounds too. Off, a saturated base input caps the task scale as in uniform scaling (the arm does not stretch
      to make up for a base at its speed limit, which cost far reaches up to half their minimum arm manipulability;
      README), while arm joints (a slow torso lift, a wrist at its limit or damper) are held and the task re-solved
      on the rest;
    * ``scale_to_limits``: the former switch, kept for compatibility: True is ``saturation="uniform"``, False is
      ``"none"`` (giving both raises :class:`wbc.ConfigError` unless they agree); as a property it says whether
      any scaling is on (``saturation != "none"``);
    * ``interior_shortcut`` (default True; with "null_space" or "uniform"): the scaling solves the objective's
      unconstrained minimiser anyway; when it lies in the box and meets every inequality row exactly (and no
      equality row is present), it is the QP's solution (a convex QP's minimum with no constraint active), so the
      solver is not called that tick (``last_shortcut`` says whether it was used). The same solution as the
      solver's, exactly rather than to the solver's tolerance (tests check they agree to 1e-9, with and without
      collision rows); False calls the solver every tick.

    After each call, ``status`` is "solved" or "fallback: <reason>", ``last_qp`` the problem just solved and
    ``last_v`` the command returned; ``tracking_gain`` is the pose task's rate gain [1/s].
    """

    HIERARCHIES = ("projected", "weighted", "strict")
    SATURATIONS = SATURATIONS

    def __init__(self, robot: RobotModel, dt: float = 0.002, tasks: Sequence[Task] | None = None,
                 constraints: Sequence[ConstraintTerm] | None = None, solver: str = "daqp",
                 strict: bool = False, hierarchy: str = "projected", fast_path: bool = True,
                 scale_to_limits: bool | None = None, interior_shortcut: bool = True,
                 saturation: str | None = None, saturate_base: bool = False,
                 levels: Sequence[Sequence[Task | ConstraintTerm]] | None = None) -> None:
        if not isinstance(robot, RobotModel):
            raise ConfigError(f"robot must be a wbc.RobotModel; got {type(robot).__name__}")
        dt = float(dt)
        if not (np.isfinite(dt) and dt > 0):
            raise ConfigError(f"dt must be a positive number of seconds; got {dt}")
        self.robot = robot
        self.dt = dt
        if hierarchy not in self.HIERARCHIES:
            raise ConfigError(f"unknown hierarchy {hierarchy!r}; valid: {', '.join(self.HIERARCHIES)}")
        self.levels: list[list[Task | ConstraintTerm]] | None
        self.levels, tasks = strict_options(hierarchy, levels, tasks, self.HIERARCHIES)
        self.tasks: list[Task] = list(default_tasks(robot) if tasks is None else tasks)
        self.constraints: list[ConstraintTerm] = list(default_constraints(robot) if constraints is None
                                                      else constraints)
        for t in self.tasks:
            if not isinstance(t, Task):
                raise ConfigError(f"tasks must be wbc.tasks.Task instances; got {type(t).__name__}")
        for c in self.constraints:
            if not isinstance(c, ConstraintTerm):
                raise ConfigError(f"constraints must be wbc.constraints.ConstraintTerm instances; got "
                                  f"{type(c).__name__}")
        # highest priority first: later (lower-priority) boxes are clipped into the box the earlier ones leave
        self._ordered = sorted(self.constraints, key=lambda c: -c.priority)
        self.frame_task: FrameTask | None = next((t for t in self.tasks if isinstance(t, FrameTask)), None)
        self.strict = bool(strict)
        self.hierarchy = hierarchy
        self._project = hierarchy == "projected" and self.frame_task is not None
        self._saturation = saturation_option(saturation, scale_to_limits, self.SATURATIONS)
        self.interior_shortcut = bool(interior_shortcut)
        self.last_shortcut = False
        self.backend = make_backend(solver)
        self.solver = solver
        self.strict_solver = StrictHierarchy(self.backend) if self.levels is not None else None
        nv = robot.nv
        self._H, self._c = np.zeros((nv, nv)), np.zeros(nv)
        self._H2, self._c2 = np.zeros((nv, nv)), np.zeros(nv)
        self._W = np.zeros((nv, nv))
        self._Hp = np.zeros((nv, nv))       # primary-only objective (pose task and metric), for the two-stage solve
        self._zero_c, self._zero_c2 = np.zeros(nv), np.zeros(nv)
        self._minimiser = np.zeros(nv)      # the scaled unconstrained minimiser of the last modular build
        self._interior = False              # whether it lies in that build's box (then it is the QP's solution)
        self._G6, self._L6 = np.zeros((6, 6)), np.zeros((6, 6))      # the singular damping's work arrays
        self._cp = np.zeros(nv)
        self._scale_work = (np.zeros((nv, nv)), np.zeros((nv, nv)), np.zeros(nv), np.zeros(nv, dtype=np.int64))
        vlim = next((c for c in self.constraints if isinstance(c, VelocityLimit)), None)
        self._vlim = vlim
        self.last_ratio, self.last_scale, self.last_stages = 0.0, 1.0, 1
        self._sns = SnsWork(nv, 6)
        self.saturate_base = saturate_base
        self._A2, self._b2 = np.zeros((6, nv)), np.zeros(6)     # the null-space step's equality rows, no others
        self._primary = [t for t in self.tasks if t.role not in ("secondary", "regularizer")]
        self._secondary = [t for t in self.tasks if t.role == "secondary"]
        self._regularizers = [t for t in self.tasks if t.role == "regularizer"]
        self._null_space_terms = [t for t in self._regularizers if hasattr(t, "accumulate_null_space")]
        self._climb = next((t for t in self.tasks if isinstance(t, ManipulabilityTask)), None)
        self._base_task = next((t for t in self.tasks if isinstance(t, BaseTask)), None)
        self._metric_diag: np.ndarray | None = None
        self.last_base_held = False
        self._lb, self._ub = np.zeros(nv), np.zeros(nv)
        self.last_v = np.zeros(nv)
        self._ctx = TickContext(dt, self.last_v)    # the previous command is last_v itself (one buffer)
        self._loose = np.where(np.isfinite(robot.v_max), 10.0 * robot.v_max, 1e3)
        self._loose_lo = -self._loose
        self._no_rows, self._no_vals = np.zeros((0, nv)), np.zeros(0)
        terms = default_terms(self) if fast_path else None
        self._fast = DefaultFastPath(self, terms) if terms is not None else None
        self._qp = QP(self._H, self._c, self._no_rows, self._no_vals, self._no_rows, self._no_vals, self._lb,
                      self._ub, robot.input_names, [])
        if self._fast is not None:
            cb = self._fast.cbox
            self._qp_fast = QP(self._fast.H, cb[0], self._no_rows, self._no_vals, self._no_rows, self._no_vals, cb[1],
                               cb[2], robot.input_names, [], self._fast.Hp, self._fast.cp)
            rows = [("velocity_limit", 0, 0)] + ([("locked_joints", 0, 0)] if terms[7] is not None else [])
            self._fast_rows = rows
            self._fast_rows_damper = rows + [("joint_limit_damper", 0, 0)]
        self._fast_extras = terms[8] if self._fast is not None else ()
        if self.levels is not None:
            level_buffers(self)
        self._kin = None
        self.status = "not run"
        self.last_qp: QP | None = None
        self._modulations = [HandModulation(robot, c) for c in self.constraints if getattr(c, "modulate", False)]

    @property
    def fast_path(self) -> DefaultFastPath | None:
        """The compiled build of the default terms (wbc.control.fast_path) when it applies to this controller's
        terms and was not turned off, else None (the modular build)."""
        return self._fast

    @property
    def saturation(self) -> str:
        """What the controller does when the objective's minimiser leaves the box: "null_space", "uniform" or
        "none" (see the class docstring); assignable."""
        return self._saturation

    @saturation.setter
    def saturation(self, value: str) -> None:
        self._saturation = saturation_option(value, None, self.SATURATIONS)
        bump()

    @property
    def saturate_base(self) -> bool:
        """Whether the null-space saturation may hold base inputs at their bounds (see the class docstring)."""
        return bool(self._sns.holdable[: self.robot.n_base].all()) if self.robot.n_base else True

    @saturate_base.setter
    def saturate_base(self, value: bool) -> None:
        self._sns.holdable[:] = 1
        if not value:
            self._sns.holdable[: self.robot.n_base] = 0

    @property
    def scale_to_limits(self) -> bool:
        """Whether the command is scaled into the limits at all (``saturation`` is "null_space" or "uniform").
        Assigning True selects "uniform" and False "none" (the former switch's meanings)."""
        return self._saturation != "none"

    @scale_to_limits.setter
    def scale_to_limits(self, value: bool) -> None:
        self._saturation = "uniform" if value else "none"
        bump()

    @property
    def loose_box(self) -> np.ndarray:
        """(nv,) the box |v_i| <= loose_i every build starts from, before any constraint term: 10 times the rated
        speed [m/s, rad/s] (1e3 where the robot states none), so that the box is always finite for the solver.
        The controller's own array: do not write to it."""
        return self._loose

    @property
    def tracking_gain(self) -> float:
        """The pose task's rate gain [1/s] (FrameTask.gain; 0 without a FrameTask), the controller protocol's."""
        return float(self.frame_task.gain) if self.frame_task is not None else 0.0

    # ------------------------------------------------------------------ build
    def build(self, q: np.ndarray) -> QP:
        """The QP of this tick at configuration q.

        The returned object and its arrays are the controller's own, rewritten by the next build: use
        ``qp.copy()`` to keep one.
        """
        robot = self.robot
        if self._fast is not None and self.frame_task.target is not None:
            fast = self._fast
            self._kin = fast.build(robot.check_q(q, finite=False))     # the kernel checks finiteness
            self._metric_diag = fast.metric     # the metric of this build (a view the kernel rewrites)
            qp = self._qp_fast
            qp.rows = self._fast_rows_damper if fast.damper_active else self._fast_rows
            if self._fast_extras:
                self._extra_rows(qp)
            self.last_ratio = fast.ratio
            self.last_qp = qp
            return qp
        if self.levels is not None:
            return build_strict(self, q)
        kin = robot.kinematics(robot.check_q(q))
        self._kin = kin
        self._metric_diag = None        # the modular build's metric is self._W
        H, c = self._H, self._c
        H.fill(0.0)
        c.fill(0.0)
        if self._project:
            H2, c2, W = self._H2, self._c2, self._W
            H2.fill(0.0)
            c2.fill(0.0)
            W.fill(0.0)
            for task in self._primary:
                task.accumulate(robot, kin, H, c)
            for task in self._secondary:
                task.accumulate(robot, kin, H2, c2)
            for task in self._regularizers:
                task.accumulate(robot, kin, W, c)
            floor_metric(W)
            measure = "arm" if self._climb is None else self._climb.measure
            for task in self._null_space_terms:  # a regulariser's own null-space part (BaseTask's null weight)
                task.accumulate_null_space(robot, kin, H2, c2, W, measure)
            ft = self.frame_task
            J = ft.jacobian(robot, kin)
            # the range space is damped only near the pose task's singularities (RMRC's rule); the metric acts in
            # the null space, with the secondary terms
            r = J.shape[0]
            lam2 = singular_damping(J, ft.singular_damping ** 2, ft.singular_threshold, self._G6[:r, :r],
                                            self._L6[:r, :r])
            Hp = self._Hp
            Hp[:] = H
            self._cp[:] = c
            H2 += W
            if (add_projected(J, W, H2, c2, H, c)
                    and add_projected(J, W, W, self._zero_c, Hp, self._zero_c2)):
                if lam2 > 0.0:      # the range-space damping lam2 P^T P, P = I - N = W^-1 J^T (J W^-1 J^T)^-1 J
                    X = np.linalg.solve(W, J.T)
                    P = X @ np.linalg.solve(J @ X, J)
                    H += lam2 * (P.T @ P)
                    Hp += lam2 * (P.T @ P)
            else:
                H += H2     # the pose task is singular to the metric: the plain sum this tick
                c += c2
                Hp += W
                H.flat[:: robot.nv + 1] += lam2
                Hp.flat[:: robot.nv + 1] += lam2
        else:
            for task in self.tasks:
                task.accumulate(robot, kin, H, c)
        qp = self._qp
        Gs, As = self._hard_rows(kin, qp)
        lb, ub = qp.lb, qp.ub
        qp.Hp, qp.cp = (self._Hp, self._cp) if self._project and self._secondary else (None, None)
        self.last_ratio = 0.0
        self._interior = False
        if self._saturation != "none":
            uniform = self._saturation == "uniform"     # else the minimiser alone, for the null-space step
            v_max = robot.v_max if self._vlim is None else self._vlim.scale * robot.v_max
            m = self._minimiser
            self.last_ratio = scaled_minimiser(H, c, self._cp, lb, ub, v_max, self._scale_work, m, uniform)
            if self.last_ratio > 0.0:
                self._interior = (As is None and bool(np.all(m >= lb)) and bool(np.all(m <= ub))
                                  and (Gs is None or rows_hold(qp.G, qp.h, m)))
        self.last_qp = qp
        return qp

    def _hard_rows(self, kin, qp: QP) -> tuple[list[Constraint] | None, list[Constraint] | None]:
        """The constraint terms' rows into qp (its box lb, ub, rows G, h, A, b, their origins and labels), the terms
        taken in priority order; returns the terms that gave inequality and equality rows (None: none did)."""
        robot = self.robot
        # the box starts loose (a multiple of the rated speeds) so that it is always finite for the solver
        lb, ub = qp.lb, qp.ub
        lb[:] = self._loose_lo
        ub[:] = self._loose
        rows = []
        Gs = As = None
        ctx = self._ctx
        for term in self._ordered:
            con: Constraint = term.compute(robot, kin, ctx)
            if con.inactive:
                continue
            if con.has_bounds:
                merge_bounds(lb, ub, con.lb_idx, con.lb_val, con.ub_idx, con.ub_val)
            ni, ne = len(con.h), len(con.b)
            if ni:
                Gs = [] if Gs is None else Gs
                Gs.append(con)
            if ne:
                As = [] if As is None else As
                As.append(con)
            rows.append((con.name, ni, ne))
        self._stack_inequalities(qp, Gs)
        if As is None:
            qp.A, qp.b = self._no_rows, self._no_vals
        else:
            qp.A, qp.b = np.vstack([k.A for k in As]), np.concatenate([k.b for k in As])
        qp.rows = rows
        return Gs, As

    def _stack_inequalities(self, qp: QP, cons: list[Constraint] | None) -> None:
        """qp.G, qp.h and qp.labels from the terms' inequality rows (none when ``cons`` is None or empty)."""
        if not cons:
            qp.G, qp.h, qp.labels = self._no_rows, self._no_vals, []
            return
        if len(cons) == 1:      # one term's rows as they are (nothing writes into a built QP's rows)
            qp.G, qp.h = cons[0].G, cons[0].h
        else:
            qp.G, qp.h = np.vstack([k.G for k in cons]), np.concatenate([k.h for k in cons])
        qp.labels = [label for k in cons for label in
                     (k.labels if len(k.labels) == len(k.h) else [f"{k.name}[{i}]" for i in range(len(k.h))])]

    def _extra_rows(self, qp: QP) -> None:
        """The row terms' inequalities added to the compiled build's QP (over the kinematics the kernel wrote)."""
        cons, rows = [], list(qp.rows)
        for term in self._fast_extras:
            con = term.compute(self.robot, self._kin, self._ctx)
            if con.inactive:
                continue
            if con.has_bounds or len(con.b):
                raise ConfigError(f"{type(term).__name__} declares rows_only but returned bounds or equality rows; "
                                  "set rows_only = False on it (the modular build takes any rows)")
            cons.append(con)
            rows.append((con.name, len(con.h), 0))
        self._stack_inequalities(qp, cons)
        qp.rows = rows

    # ------------------------------------------------------------------ solve
    def solve(self, qp: QP) -> np.ndarray:
        """Solve a built QP; returns a finite command within the box, falling back to a safe one on failure.

        The object :meth:`build` returned is solved as it was built (the interior shortcut reuses the build's own
        minimiser); to solve a changed problem, change and pass a copy (``qp.copy()``), which goes to the solver."""
        if qp.levels is not None:
            return self._settle(qp, *solve_strict(self, qp))
        fast = self._fast
        if (fast is not None and qp is self._qp_fast and self.interior_shortcut and fast.interior
                and (not len(qp.h) or rows_hold(qp.G, qp.h, fast.sol))):
            # the unconstrained minimiser is in the box (finite, checked by the kernel) and satisfies every row: it is
            # the solution (a strictly convex QP's minimum with no constraint active), and nothing is left to check
            # or clip
            v = fast.sol.copy()
            self.last_v[:] = v
            self.last_shortcut = True
            self.last_stages = 1
            self.last_scale = 1.0
            self.status = "solved"
            return v
        self.last_stages = 1
        self.last_scale = 1.0
        ns = None
        if qp is self._qp and self.interior_shortcut and self._interior:
            v, status = self._minimiser.copy(), "solved"      # the same, for the modular build
            self.last_shortcut = True
        else:
            self.last_shortcut = False
            own = qp is self._qp or (fast is not None and qp is self._qp_fast)
            if own and self._saturation == "null_space":
                ns = null_space_step(self, qp)
                if ns is None:
                    scale_uniformly(qp, self.last_ratio)    # no scale fits the task's direction: RMRC's way
            if ns is None:
                v, status = self._backend_solve(qp)
            else:
                v, status = ns, "solved"
        if status == "solved" and ns is not None:
            worst, _ = finalize(qp.G, qp.h, qp.A, qp.b, qp.lb, qp.ub, v, self.last_v, 1e-9)
            status = verdict(worst)
        elif status == "solved":
            # one compiled pass: the largest violation, whether a bound or row is active, and the clip into the box
            if fast is not None and qp is self._qp_fast and not len(qp.h):      # a box and no rows
                worst, active = finalize_box(qp.lb, qp.ub, v, self.last_v, 1e-9)
            else:
                worst, active = finalize(qp.G, qp.h, qp.A, qp.b, qp.lb, qp.ub, v, self.last_v, 1e-9)
            # a constraint at its bound that did not move the solution off the objective's unconstrained minimiser
            # (the uniform scaling puts the fastest input exactly at its limit) leaves the projection exact
            if self.last_shortcut:
                active = False
            elif active:
                minimiser = None
                if fast is not None and qp is self._qp_fast and fast.interior:
                    minimiser = fast.sol
                elif qp is self._qp and self.last_ratio > 0.0:
                    minimiser = self._minimiser
                active = minimiser is None or not np.allclose(v, minimiser, rtol=1e-9, atol=1e-12)
            if active and qp.Hp is not None and self._kin is not None:
                v = self._two_stage(qp, v)
                if self.last_stages > 1:
                    worst, _ = finalize(qp.G, qp.h, qp.A, qp.b, qp.lb, qp.ub, v, self.last_v, 1e-9)
            status = verdict(worst)
        return self._settle(qp, v, status)

    def _settle(self, qp: QP, v: np.ndarray, status: str) -> np.ndarray:
        """The command of a solve: v when ``status`` is "solved", else the safe command (or :class:`wbc.SolverError`
        with ``strict``); sets ``status``."""
        if status != "solved":
            if self.strict:
                raise SolverError(f"QP solve failed ({status}); the problem is attached as .problem", qp.copy(),
                                  status)
            v = safe_command(qp, self.robot, self._kin, self.frame_task)
            status = f"fallback: {status}"
            self.last_v[:] = v
        self.status = status
        return v

    def _backend_solve(self, qp: QP) -> tuple[np.ndarray, str]:
        """The backend's (v, status); a backend rejecting the problem is a failed solve, not an exception."""
        try:
            return self.backend.solve(qp)
        except (ValueError, RuntimeError) as e:
            return np.zeros(qp.n), f"{self.solver}: {e}"

    def _two_stage(self, qp: QP, v: np.ndarray) -> np.ndarray:
        """The hierarchy solved exactly when a constraint is active (the one-QP null-space projection is exact only
        when none is): stage 1 solves the pose task and the metric alone under every constraint (v1); stage 2
        solves the whole objective under the same constraints plus J v = J v1, so the secondary tasks keep the
        pose rate that stage 1 achieved and cannot bias the pose. Falls back to v (the one-QP solution) if a stage
        fails. Sets ``last_stages`` to 3 (the one-QP solve and both stages) when it ran. While a joint-limit damper
        binds, stage 2 is also tried with the base held (:meth:`_held_base`)."""
        if qp.Hp is None or qp.cp is None:
            return v
        v1, status = self._backend_solve(QP(qp.Hp, qp.cp, qp.G, qp.h, qp.A, qp.b, qp.lb, qp.ub, qp.input_names,
                                            qp.rows))
        if status != "solved":
            return v
        J = self.frame_task.jacobian(self.robot, self._kin)
        A2, b2 = np.vstack([qp.A, J]), np.concatenate([qp.b, J @ v1])
        v2, status = self._backend_solve(QP(qp.H, qp.c, qp.G, qp.h, A2, b2, qp.lb, qp.ub, qp.input_names, qp.rows))
        self.last_stages = 3
        if status != "solved":
            return v1
        held = self._held_base(qp, J, A2, b2, v2)
        return v2 if held is None else held

    def _held_base(self, qp: QP, J: np.ndarray, A2: np.ndarray, b2: np.ndarray, v2: np.ndarray) -> np.ndarray | None:
        """Stage 2 again with the base's share of the null-space motion weighed BaseTask.hold_cost, while a
        joint-limit damper binds: the arm, held off a limit, cannot move as the pose asks, and the least-norm answer
        lets the base make up much of it. The command is v2 + beta (v_held - v2) with the largest beta in [0, 1]
        that keeps the rate of the climbed manipulability at or above min(0, g . v2) (g its gradient over the
        inputs): the base held where M then falls no faster, and the mix continuous in the data (both answers are
        feasible, so is the mix); None when beta is 0 (``last_base_held`` says whether it was used). What it saves
        on the far reaches where RMRC's own path crosses a limit: README ("The QP controller")."""
        self.last_base_held = False
        base, robot, kin = self._base_task, self.robot, self._kin
        if base is None or base.hold_cost <= 0.0 or not any(r[0] == "joint_limit_damper" for r in qp.rows):
            return None
        W = self._W if self._metric_diag is None else np.diag(self._metric_diag)
        try:
            X = np.linalg.solve(W, J.T)
            N = np.eye(robot.nv) - X @ np.linalg.solve(J @ X, J)
        except np.linalg.LinAlgError:
            return None
        Nb = N[: robot.n_base]
        vh, status = self._backend_solve(QP(qp.H + base.hold_cost * (Nb.T @ Nb), qp.c, qp.G, qp.h, A2, b2, qp.lb,
                                            qp.ub, qp.input_names, qp.rows))
        if status != "solved":
            return None
        measure = "arm" if self._climb is None else self._climb.measure
        g = kin.B.T @ robot.manipulability_and_gradient(kin, measure == "arm")[1]
        rate, rate_held = float(g @ v2), float(g @ vh)
        floor = min(0.0, rate)
        if rate_held >= floor:
            beta = 1.0
        else:   # the most of the held answer that keeps the rate at the floor (both are feasible: so is the mix)
            beta = (floor - rate) / (rate_held - rate)
        if beta <= 0.0:
            return None
        self.last_base_held = True
        return v2 + beta * (vh - v2)

    # ------------------------------------------------------------------ the contract
    def velocity(self, q: np.ndarray, target: np.ndarray, twist: np.ndarray | None = None) -> np.ndarray:
        """Command v (nv,) driving the end-effector to the world pose ``target`` (4, 4): finite, within limits.

        ``twist``: the target's own world twist [v; w] (6,) [m/s; rad/s] when it moves (feed-forward), else None.
        """
        if self.frame_task is None:
            raise ConfigError("this controller has no FrameTask to take a target; add one to tasks")
        self.frame_task.set_target(target, twist)
        for mod in self._modulations:       # CollisionAvoidance(modulate=True): the rate bent near the hand
            mod.bend(self.robot.check_q(q), self.frame_task)
        return self.solve(self.build(q))

    def __repr__(self) -> str:
        return (f"QPController(solver={self.solver!r}, tasks={[type(t).__name__ for t in self.tasks]}, "
                f"constraints={[type(c).__name__ for c in self.constraints]})")
