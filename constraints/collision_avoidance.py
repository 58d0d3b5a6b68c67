"""CollisionAvoidance: a velocity damper on the signed distance of every pair of shapes that comes close (the robot
and the user's obstacles, and the robot with itself)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from wbc.constraints.constraint import Constraint, ConstraintTerm, TickContext

from wbc.errors import ConfigError, ModelError
from wbc.geometry.validation import positive
from wbc.model.obstacle import Obstacle
from wbc.model.pair_kernels import damper_rows
from wbc.model.robot_model import Kinematics, RobotModel


class CollisionAvoidance(ConstraintTerm):
    """One inequality row per pair of shapes closer than ``d_influence``: the velocity damper (Faverjon and
    Tournassoud; NEO and the Holistic controller of Haviland and Corke use this form)::

        d_dot >= -gain (d - d_safe) / (d_influence - d_safe)

    with d [m] the pair's signed distance (coal; negative when the shapes overlap), d_dot [m/s] its rate, ``d_safe``
    [m] the distance the pair is held at, ``d_influence`` [m] the distance below which the row exists and ``gain``
    [m/s] the approach speed allowed at d = d_influence. The allowed approach speed falls linearly to zero at
    d_safe; a pair already closer than d_safe must separate. As a QP row over the inputs v (d_dot = g B v, g the
    distance's gradient over qdot from the witness points and the normal, wbc.model.collision_geometry)::

        -(g B) v <= gain (d - d_safe) / (d_influence - d_safe)

    One tick of length dt moves a pair by at most gain dt (d - d_safe) / (d_influence - d_safe) towards it, less
    than d - d_safe whenever dt < (d_influence - d_safe) / gain (checked against the control period), so to first
    order no tick crosses d_safe.

    ``obstacles``: :class:`wbc.Obstacle` values (fixed in the world or attached to the base or a frame; for a
    base-attached one the base's own motion leaves the distance unchanged and drops out of the row).
    ``self_collision``: also the robot's self pairs (:attr:`wbc.RobotModel.collision_pairs`). A broad phase of
    bounding spheres skips the distance query of every pair whose spheres are farther apart than d_influence.
    Each row is labelled "<shape>|<shape>" in the QP (:attr:`labels` of the Constraint, ``QP.labels``); obstacle
    shapes are named "obstacle:<name>". ``modulate``: a QPController holding the term also bends its pose task's
    linear rate around the obstacles near the hand (wbc.control.hand_modulation: the rows alone stop a hand whose
    target is straight behind an obstacle). Beside the default rows:
    ``QPController(robot, dt, constraints=default_constraints(robot) + [CollisionAvoidance(robot, obstacles)])``
    (wbc.control.qp_controller.default_constraints), which keeps the compiled default build. Raises
    :class:`ConfigError` for parameters out of range and :class:`ModelError` for a robot description without
    collision geometry.
    """

    priority = 2
    rows_only = True        # inequality rows alone (no bounds, no equalities): the compiled default build takes it

    def __init__(self, robot: RobotModel, obstacles: Sequence[Obstacle] = (), d_safe: float = 0.02,
                 d_influence: float = 0.15, gain: float = 1.0, self_collision: bool = True,
                 modulate: bool = False) -> None:
        if not isinstance(robot, RobotModel):
            raise ConfigError(f"robot must be a wbc.RobotModel; got {type(robot).__name__}")
        self.d_safe = positive("d_safe [m]", d_safe, allow_zero=True)
        self.d_influence = positive("d_influence [m]", d_influence)
        if self.d_safe >= self.d_influence:
            raise ConfigError(f"need d_safe < d_influence [m]: the damper acts between them; got d_safe={d_safe}, "
                              f"d_influence={d_influence}. Lower d_safe or raise d_influence")
        self.gain = positive("gain [m/s]", gain)
        try:
            obstacles = tuple(obstacles)
        except TypeError:
            raise ConfigError(f"obstacles must be a sequence of wbc.Obstacle; got {obstacles!r}") from None
        geometry = robot.collision
        if geometry.empty:
            raise ModelError(f"{robot.source or 'the robot description'} has no collision geometry, so "
                             f"{'self-collision' if self_collision else 'no distance to an obstacle'} can be "
                             "checked: add <collision> elements to its URDF links, give its MJCF geoms a nonzero "
                             "contype or conaffinity, or load the MJCF with collision_groups=(<geom group>,)")
        if not obstacles and not self_collision:
            raise ConfigError("CollisionAvoidance needs obstacles, or self_collision=True")
        self.robot = robot
        self.obstacles = obstacles
        self.self_collision = bool(self_collision)
        self.modulate = bool(modulate)
        self.distances = robot.pair_distances(obstacles, self.self_collision)
        self._own_distances = False
        self._name = "collision_avoidance"
        self._inactive = Constraint(self._name, robot.nv)

    def place_obstacles(self, poses) -> None:
        """Move the obstacles to ``poses``: one (4, 4) rigid transform per obstacle, in their order, each the
        obstacle's new pose in the frame it is attached to (its shape, name and frame stay). For obstacles whose
        place is known only at run time (a part on a board whose pose the robot estimates)."""
        try:
            poses = list(poses)
        except TypeError:
            raise ConfigError(f"poses must be one (4, 4) transform per obstacle; got {poses!r}") from None
        if len(poses) != len(self.obstacles):
            raise ConfigError(f"poses must be one (4, 4) transform per obstacle ({len(self.obstacles)}); got "
                              f"{len(poses)}")
        moved = tuple(replace(ob, pose=Obstacle.box((1.0, 1.0, 1.0), T).pose)
                      for ob, T in zip(self.obstacles, poses, strict=True))
        if not self._own_distances:
            # the robot's cached distances may be shared with other terms over the same obstacles: move our own
            self.distances = self.robot.pair_distances(self.obstacles, self.self_collision, cached=False)
            self._own_distances = True
        for k, ob in enumerate(moved):
            self.distances.place_obstacle(k, ob.T)
        self.obstacles = moved

    @property
    def pair_names(self) -> tuple[str, ...]:
        """Every pair checked, "<shape>|<shape>"."""
        return self.distances.pair_names

    def compute(self, robot: RobotModel, kin: Kinematics, ctx: TickContext) -> Constraint:
        if robot is not self.robot:
            raise ConfigError("this CollisionAvoidance was made for another RobotModel; make one per robot")
        span = self.d_influence - self.d_safe
        if ctx.dt >= span / self.gain:
            raise ConfigError(f"dt={ctx.dt} s is too long for the collision damper: need dt < (d_influence - "
                              f"d_safe) / gain = {span / self.gain} s; lower the gain")
        pd = self.distances
        pd.update(kin.q)
        m = pd.near(self.d_influence)
        if m == 0:
            return self._inactive
        G, h = np.empty((m, robot.nv)), np.empty(m)
        damper_rows(m, pd.rate_rows(m), kin.B, pd.d, self.d_safe, self.gain / span, G, h)
        names = pd.pair_names
        labels = tuple([names[k] for k in pd.index[:m].tolist()])
        e = self._inactive      # its empty equality rows and bounds, shared (no term writes into them)
        return Constraint(self._name, robot.nv, G, h, e.A, e.b, e.lb_idx, e.lb_val, e.ub_idx, e.ub_val, labels)

    def __repr__(self) -> str:
        return (f"CollisionAvoidance({len(self.obstacles)} obstacles, self_collision={self.self_collision}, "
                f"d_safe={self.d_safe}, d_influence={self.d_influence}, gain={self.gain}, modulate={self.modulate})")
