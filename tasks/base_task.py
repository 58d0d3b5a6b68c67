"""BaseTask: the weight of base motion against arm motion in the controller's metric, and its hold in the pose
task's null space once the end-effector is on a still target.

The arithmetic of both weights and the hold's rule are the compiled functions below, which the modular build
(:class:`BaseTask`) and the compiled default build (wbc.control.fast_kernel) both call.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from wbc.tasks.frame_task import FrameTask
from wbc.tasks.task import Task

from wbc.errors import ConfigError
from wbc.geometry.linalg import cho_solve_vec, cholesky, sym_product
from wbc.geometry.validation import nonnegative, positive
from wbc.model.robot_model import Kinematics, RobotModel
from wbc.settings import Setting


@njit(cache=True)
def position_error2(T: np.ndarray, Td: np.ndarray) -> float:
    """d^2 = |p_d - p|^2 [m^2] between the positions of two (4, 4) poses."""
    return (Td[0, 3] - T[0, 3]) ** 2 + (Td[1, 3] - T[1, 3]) ** 2 + (Td[2, 3] - T[2, 3]) ** 2


@njit(cache=True)
def metric_weight(d2: float, cost_near: float, cost_far: float, distance: float) -> float:
    """The base's weight in the metric at squared position error d2 [m^2]:
    cost_far + (cost_near - cost_far) exp(-d^2 / distance^2)."""
    return cost_far + (cost_near - cost_far) * math.exp(-(d2 / (distance * distance)))


@njit(cache=True)
def hold_weight(d2: float, twist: np.ndarray, null_cost: float, hold_cost: float, hold_distance: float) -> float:
    """The hold's share of the base's null-space weight at squared position error d2 [m^2]:
    (hold_cost - null_cost) exp(-d^2 / hold_distance^2) while the target is still (``twist`` all zero), else 0.
    Taken only where :func:`hold_keeps_manipulability` says so."""
    for i in range(twist.shape[0]):
        if twist[i] != 0.0:
            return 0.0
    return (hold_cost - null_cost) * math.exp(-d2 / (hold_distance * hold_distance))


@njit(cache=True)
def add_base_weight(weight: float, n_base: int, H: np.ndarray) -> None:
    """H_ii += weight for the base inputs i < n_base; H is the (n, n) matrix or its diagonal (n,)."""
    for i in range(n_base):
        if H.ndim == 1:
            H[i] += weight
        else:
            H[i, i] += weight


@njit(cache=True)
def held_metric_factors(J: np.ndarray, d: np.ndarray, c2: np.ndarray, X2: np.ndarray, dc: np.ndarray) -> None:
    """For a diagonal held metric D = diag(d): X2 = D^-1 J^T (n, r) and dc = D^-1 c2 (n,), the inputs of
    :func:`hold_keeps_manipulability`."""
    r, n = J.shape
    for j in range(n):
        for a in range(r):
            X2[j, a] = J[a, j] / d[j]
    for j in range(n):
        dc[j] = c2[j] / d[j]


@njit(cache=True)
def hold_keeps_manipulability(B: np.ndarray, g: np.ndarray, J: np.ndarray, X: np.ndarray, L: np.ndarray,
                              r: np.ndarray, c2: np.ndarray, X2: np.ndarray, dc: np.ndarray, G2: np.ndarray,
                              L2: np.ndarray, gi: np.ndarray, y: np.ndarray, u: np.ndarray) -> bool:
    """The base hold's rule: whether a held command keeps the manipulability M from falling, g_v . (v_r + u) >= 0.

    g_v = B^T g is the climbed gradient over the inputs (g over q); v_r = X (J X)^-1 r the pose rate r's share of
    the command, with X = W^-1 J^T for the metric W and L the Cholesky factor of J X; u the null-space share under
    the held metric D (the metric plus the secondary and hold weights), u = argmin 1/2 u^T D u + c2^T u subject to
    J u = 0, i.e. u = -(D^-1 c2 - D^-1 J^T lam), lam = (J D^-1 J^T)^-1 J D^-1 c2, from X2 = D^-1 J^T and
    dc = D^-1 c2 (:func:`held_metric_factors` for a diagonal D). Work arrays G2, L2 (r, r), gi, u (n,), y (r,).
    False as well if J D^-1 J^T is not positive definite."""
    r_, n = J.shape
    for j in range(n):                                     # gi = B^T g
        s = 0.0
        for i in range(B.shape[0]):
            s += B[i, j] * g[i]
        gi[j] = s
    cho_solve_vec(L, r, y)                                 # v_r = X y, (J X) y = r
    rate = 0.0
    for a in range(r_):
        t = 0.0
        for j in range(n):
            t += X[j, a] * gi[j]
        rate += t * y[a]
    sym_product(J, X2, G2)
    if not cholesky(G2, L2):
        return False
    for a in range(r_):                                    # y = J D^-1 c2
        t = 0.0
        for j in range(n):
            t += X2[j, a] * c2[j]
        y[a] = t
    cho_solve_vec(L2, y, y)
    for j in range(n):
        t = dc[j]
        for a in range(r_):
            t -= X2[j, a] * y[a]
        u[j] = -t
        rate += gi[j] * u[j]
    return rate >= 0.0


class BaseTask(Task):
    """The base's two weights: in the metric (how the pose task shares the motion between base and arm), and inside
    the pose task's null space (how much the secondary tasks may move the base once the pose is held).

    Metric: e = 0, J = the selection of the base inputs, with a cost that may fall as the target gets far
    (:func:`metric_weight`):

        cost = cost_far + (cost_near - cost_far) exp(-(d / distance)^2)

    d [m] is the position error of the linked frame task at this tick (0 when none is linked); nothing else is read,
    so the cost does not depend on which task was evaluated first. Units of the cost: 1/(m/s)^2 for v,
    1/(rad/s)^2 for omega. As a regulariser it is part of the metric of the null-space projection
    (QPController(hierarchy="projected")). The default 0 leaves the base with the DampingTask's weight, the same as
    every arm joint's: RMRC's pseudo-inverse shares the motion that way, letting the base carry the reach.

    Null space: the base's weight inside the pose task's null space, 1/2 w_null |N v|_base^2 added to the projected
    secondary objective (N the pose task's null-space projector). It weighs the base's share of the self-motion the
    manipulability climb asks for, not the share of the reach itself (:func:`hold_weight`):

        w_null = null_cost + (hold_cost - null_cost) exp(-(d / hold_distance)^2)   while the target is still,
        w_null = null_cost                                                         while it moves (a twist is given).

    ``null_cost`` (default 0) leaves the self-motion as RMRC's: with a uniform metric the climb moves base and arm
    along the orthogonal null-space projection of the gradient. ``hold_cost`` (default 1e-2, a thousand times the
    damping) holds the base once the end-effector is on a still target (``hold_distance`` 0.2 mm): the pose is
    reached, and what would move the base from then on is only the climb, which the arm's own self-motion carries
    on with. The hold is taken only on ticks where the held command would not lower the climbed manipulability
    (:func:`hold_keeps_manipulability`: g . (v_r + u) >= 0, g its gradient over the inputs, v_r the pose rate's share
    of the command, u the null-space share with the base held); on the other ticks the base climbs as RMRC's does.
    What the rule costs and saves on the far reaches is measured in README ("The QP controller").

    A heavy near-target cost (cost_near > 0) makes fine corrections arm-only without locking the base, but the arm
    then stretches through the last ``distance`` of the approach; the package makes its fine moves arm-only by
    locking the base instead (LockedJoints), as the source system did.
    """

    role = "regularizer"
    cost_near = Setting(lambda name, v: positive(name, v, allow_zero=True), "metric weight at the target [see above]")
    cost_far = Setting(lambda name, v: positive(name, v, allow_zero=True), "metric weight far from the target")
    distance = Setting(positive, "distance scale of the near/far blend [m]")
    null_cost = Setting(lambda name, v: positive(name, v, allow_zero=True),
                        "weight of the base's share of the null-space motion [see above]")
    hold_cost = Setting(lambda name, v: positive(name, v, allow_zero=True),
                        "null-space weight of the base once on a still target [see above]")
    hold_distance = Setting(positive, "position error below which the hold takes over [m]")

    def __init__(self, robot: RobotModel, frame_task: FrameTask | None = None, cost_near: float = 0.0,
                 cost_far: float = 0.0, distance: float = 0.15, null_cost: float = 0.0, hold_cost: float = 1e-2,
                 hold_distance: float = 2e-4) -> None:
        if robot.base is None:
            raise ConfigError("BaseTask needs a robot with a mobile base (base='differential' or 'holonomic')")
        self.size = robot.n_base
        super().__init__(cost_far, gain=0.0)       # the cost setter: a uniform weight, cost_near = cost_far
        self.cost_near = cost_near
        self.distance = distance
        self.frame_task = frame_task
        self.null_cost = null_cost
        self.hold_cost = hold_cost
        self.hold_distance = hold_distance
        self._J = np.zeros((self.size, robot.nv))
        self._J[:, : self.size] = np.eye(self.size)
        self._e = np.zeros(self.size)

    @property
    def cost(self) -> np.ndarray:
        """(n_base,) uniform weight, when cost_near == cost_far; otherwise the weight depends on the distance and
        :meth:`weights` gives it for a tick."""
        if self.cost_near != self.cost_far:
            raise ConfigError("BaseTask's weight depends on the target distance (cost_near != cost_far): read "
                              "cost_near and cost_far, or weights(kin) for one tick")
        return np.full(self.size, self.cost_far)

    @cost.setter
    def cost(self, value: float) -> None:
        """Setting ``cost`` sets a uniform weight: cost_near = cost_far = value."""
        self.cost_near = self.cost_far = nonnegative("BaseTask.cost", float(np.max(value)) if np.ndim(value)
                                                        else value)

    def _d2(self, kin: Kinematics) -> float:
        """|p_d - p|^2 [m^2] of the linked frame task at this tick (0 when none is linked or it has no target)."""
        ft = self.frame_task
        return 0.0 if ft is None or ft.target is None else position_error2(kin.T, ft.target)

    def current_cost(self, kin: Kinematics) -> float:
        """The cost of this tick (:func:`metric_weight`); a pure function of the kinematics and the target."""
        return metric_weight(self._d2(kin), self.cost_near, self.cost_far, self.distance)

    def weights(self, kin: Kinematics) -> np.ndarray:
        """(n_base,) diagonal weights of this tick (the template's W, here all equal to :meth:`current_cost`)."""
        return np.full(self.size, self.current_cost(kin))

    def null_weight(self, robot: RobotModel, kin: Kinematics, W: np.ndarray | None = None,
                    H2: np.ndarray | None = None, c2: np.ndarray | None = None, measure: str = "arm") -> float:
        """w_null of this tick (see the class docstring): a pure function of the kinematics, the target, the metric
        W (default: uniform) and the secondary objective so far (H2, c2; default: none). ``measure``: the
        manipulability the climb climbs ("arm" or "whole_body"). The rule is :func:`hold_keeps_manipulability`,
        given the factors of W and of the held metric D = W + H2 + w_null on the base."""
        ft = self.frame_task
        if ft is None or ft.target is None:
            return self.null_cost
        hold = hold_weight(self._d2(kin), ft.twist, self.null_cost, self.hold_cost, self.hold_distance)
        if hold == 0.0:
            return self.null_cost
        nv = robot.nv
        W = np.eye(nv) if W is None else W
        D = W + (np.zeros((nv, nv)) if H2 is None else H2)
        D[np.arange(self.size), np.arange(self.size)] += self.null_cost + hold
        c2 = np.zeros(nv) if c2 is None else c2
        J = ft.jacobian(robot, kin)
        try:
            X = np.linalg.solve(W, J.T)                    # the pose rate's share of the command: X (J X)^-1 r
            L = np.linalg.cholesky(J @ X)
            X2, dc = np.linalg.solve(D, J.T), np.linalg.solve(D, c2)   # the held null-space share's factors
        except np.linalg.LinAlgError:
            return self.null_cost
        r = np.ascontiguousarray(ft.rate(ft.error(robot, kin)))
        _, g = robot.manipulability_and_gradient(kin, measure == "arm")
        m = J.shape[0]
        keeps = hold_keeps_manipulability(kin.B, g, np.ascontiguousarray(J), X, L, r, np.ascontiguousarray(c2), X2,
                                          dc, np.zeros((m, m)), np.zeros((m, m)), np.zeros(nv), np.zeros(m),
                                          np.zeros(nv))
        return self.null_cost + (hold if keeps else 0.0)

    def accumulate_null_space(self, robot: RobotModel, kin: Kinematics, H2: np.ndarray, c2: np.ndarray,
                              W: np.ndarray | None = None, measure: str = "arm") -> None:
        """H2[base, base] += w_null: a term of the secondary objective, which the controller projects into the
        pose task's null space (W: the controller's metric; H2, c2 hold the other secondary terms; measure: the
        climb's)."""
        add_base_weight(self.null_weight(robot, kin, W, H2, c2, measure), self.size, H2)

    def accumulate(self, robot: RobotModel, kin: Kinematics, H: np.ndarray, c: np.ndarray) -> None:
        """H[base, base] += cost (J is the base inputs' selection; the error is zero, so c is unchanged)."""
        add_base_weight(self.current_cost(kin), self.size, H)

    def error(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self._e

    def jacobian(self, robot: RobotModel, kin: Kinematics) -> np.ndarray:
        return self._J
