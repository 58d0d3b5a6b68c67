"""One kinematics pass of the robot model and its buffers: the whole-body Jacobian over the control inputs, and the
compiled integration of a command.

A robot's kinematics lives in one float buffer (so that a compiled kernel takes it as one argument), laid out by
:func:`kin_offsets`: Jq (6, nq) the joint Jacobian, B (nq, nv) the input map qdot = B v, J = Jq B (6, nv) the
whole-body Jacobian, T (4, 4) the end-effector pose and dB (nq, nv) = dB/dyaw. The robot's integer description
(:class:`RobotInfo`) says where its base joints sit in q. :class:`wbc.RobotModel` owns both
(:attr:`wbc.RobotModel.buffers`); the compiled QP build of the default terms (wbc.control.fast_kernel) fills them
with :func:`whole_body` as :meth:`wbc.RobotModel.kinematics` does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numba import njit

from wbc.geometry.linalg import all_finite, matmul_into


@dataclass
class Kinematics:
    """Everything one control tick needs from one kinematics pass at q (arrays owned by the model: copy to keep)."""

    q: np.ndarray
    T: np.ndarray        # (4, 4) world pose of the end-effector frame, T_world_ee
    Jq: np.ndarray       # (6, nq) joint Jacobian
    J: np.ndarray        # (6, nv) whole-body Jacobian over the control inputs
    B: np.ndarray        # (nq, nv) map from inputs to joint rates, qdot = B v


class RobotInfo(IntEnum):
    """Entries of a robot's integer description (an int64 array of len(RobotInfo))."""

    IX = 0          # row of the base's x slide in q
    IY = 1          # row of the base's y slide in q
    IYAW = 2        # row of the base's yaw hinge in q
    NBASE = 3       # number of base inputs: 0 (fixed base), 2 (differential), 3 (holonomic)
    NV = 4          # number of control inputs
    YAW = 5         # index of the yaw in q (0 without a base)


@dataclass(frozen=True)
class KinematicsBuffers:
    """A robot model's buffers for the hot path, reused and rewritten by every kinematics pass (copy to keep).

    ``kbuf``: the kinematics buffer (:func:`kin_offsets`); ``rinfo``: the integer description (:class:`RobotInfo`);
    ``ee_R`` (3, 3), ``ee_t`` (3,): live views of the end-effector's placement in Pinocchio's data, updated by every
    end-effector Jacobian computation; ``kin``: the :class:`Kinematics` whose arrays are views of ``kbuf``.
    """

    kbuf: np.ndarray
    rinfo: np.ndarray
    ee_R: np.ndarray
    ee_t: np.ndarray
    kin: Kinematics


@njit(cache=True)
def kin_offsets(nq: int, nv: int) -> tuple:
    """Offsets of Jq, B, J, T, dB in a kinematics buffer, and its length."""
    o_B = 6 * nq
    o_J = o_B + nq * nv
    o_T = o_J + 6 * nv
    o_dB = o_T + 16
    return 0, o_B, o_J, o_T, o_dB, o_dB + nq * nv


@njit(cache=True)
def kin_views(kbuf: np.ndarray, nq: int, nv: int) -> tuple:
    """(Jq, B, J, T, dB) as views of a kinematics buffer."""
    o_Jq, o_B, o_J, o_T, o_dB, end = kin_offsets(nq, nv)
    return (kbuf[o_Jq:o_B].reshape((6, nq)), kbuf[o_B:o_J].reshape((nq, nv)), kbuf[o_J:o_T].reshape((6, nv)),
            kbuf[o_T:o_dB].reshape((4, 4)), kbuf[o_dB:end].reshape((nq, nv)))


@njit(cache=True)
def whole_body(Jpin: np.ndarray, R: np.ndarray, t: np.ndarray, q: np.ndarray, rinfo: np.ndarray,
               kbuf: np.ndarray) -> None:
    """One pass from Pinocchio's frame Jacobian Jpin (6, nq) and frame placement (R, t) to the kinematics buffer:
    Jq = Jpin, T = [R t; 0 0 0 1], the base block of the input map B at the heading q[yaw] and its derivative dB/dyaw,
    and J = Jq B.

    B's arm block is the identity and its base block S(yaw): (v, omega) for n_base 2, (vx, vy, wz) for 3."""
    nq = Jpin.shape[1]
    Jq, B, J, T, dB = kin_views(kbuf, nq, rinfo[RobotInfo.NV])
    for i in range(6):
        for j in range(nq):
            Jq[i, j] = Jpin[i, j]
    for i in range(3):
        for j in range(3):
            T[i, j] = R[i, j]
        T[i, 3] = t[i]
    T[3, 0] = 0.0
    T[3, 1] = 0.0
    T[3, 2] = 0.0
    T[3, 3] = 1.0
    n_base = rinfo[RobotInfo.NBASE]
    if n_base > 0:
        yaw = q[rinfo[RobotInfo.YAW]]
        c, s = math.cos(yaw), math.sin(yaw)
        ix, iy, iyaw = rinfo[RobotInfo.IX], rinfo[RobotInfo.IY], rinfo[RobotInfo.IYAW]
        B[ix, 0] = c
        B[iy, 0] = s
        dB[ix, 0] = -s
        dB[iy, 0] = c
        if n_base == 2:
            B[iyaw, 1] = 1.0
        else:
            B[ix, 1] = -s
            B[iy, 1] = c
            B[iyaw, 2] = 1.0
            dB[ix, 1] = -c
            dB[iy, 1] = -s
    matmul_into(Jq, B, J)


@njit(cache=True)
def integrate(q: np.ndarray, v: np.ndarray, dt: float, base_rows: np.ndarray, n_base: int, arm_idx: np.ndarray,
              out: np.ndarray) -> None:
    """out = q after holding inputs v for dt: exact SE(2) arc for the base (n_base 2: (v, omega), 3: (vx, vy, wz) in
    the base frame; 0: none), Euler step for the arm joints. The compiled twin of
    wbc.model.base_model.BaseModel.integrate.
    """
    for i in range(q.shape[0]):
        out[i] = q[i]
    if n_base > 0:
        ix, iy, iyaw = base_rows[0], base_rows[1], base_rows[2]
        if n_base == 2:
            vx, vy, w = v[0] * dt, 0.0, v[1] * dt
        else:
            vx, vy, w = v[0] * dt, v[1] * dt, v[2] * dt
        if abs(w) < 1e-9:
            a, b = 1.0 - w * w / 6.0, w / 2.0
        else:
            a, b = math.sin(w) / w, 2.0 * math.sin(0.5 * w) ** 2 / w   # (1 - cos w) / w without the cancellation
        dxb, dyb = a * vx - b * vy, b * vx + a * vy
        yaw = q[iyaw]
        c, s = math.cos(yaw), math.sin(yaw)
        out[ix] = q[ix] + c * dxb - s * dyb
        out[iy] = q[iy] + s * dxb + c * dyb
        out[iyaw] = yaw + w
    for j in range(arm_idx.shape[0]):
        out[arm_idx[j]] += v[n_base + j] * dt


@njit(cache=True)
def integrate_checked(q: np.ndarray, v: np.ndarray, dt: float, rinfo: np.ndarray, arm_idx: np.ndarray,
                      out: np.ndarray) -> int:
    """:func:`integrate` for a robot's integer description rinfo (:class:`RobotInfo`), after checking q and v:
    returns 0, or 1 if q is not finite, 2 if v is not (out untouched then). One call for RobotModel.integrate."""
    if not all_finite(q):
        return 1
    if not all_finite(v):
        return 2
    integrate(q, v, dt, rinfo[:3], rinfo[RobotInfo.NBASE], arm_idx, out)
    return 0
