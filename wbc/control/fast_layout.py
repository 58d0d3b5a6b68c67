"""The layout of the compiled default build's two buffers, declared once: the packer (wbc.control.fast_path) and the
kernel (wbc.control.fast_kernel) both read it.

Every array the kernel reads or writes is a view of one float buffer or one integer buffer, so that the kernel takes
two arguments instead of some thirty (numba unboxes each argument on every call, about 0.1 us each). :class:`Field`
names the arrays in buffer order, :data:`SHAPES` gives each one's shape as coefficient tuples (c1, c_nq, c_nv, c_na)
meaning c1 + c_nq nq + c_nv nv + c_na na, and :data:`INTEGER` says which live in the integer buffer. :func:`layout`
turns the table into offsets and extents for a robot (nq, nv and na arm joints); the result is written at the head of
the integer buffer (:attr:`Field.LAYOUT`), where the kernel reads it (:func:`view1`, :func:`view2`, :func:`view3`).

The scalar parameters (:class:`Param`), the outputs (:class:`Aux`), the rows of the limits array (:class:`Lim`) and
the work arrays (:class:`WorkM`, :class:`WorkV`) are IntEnums as well; numba reads IntEnum members as compile-time
constants.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numba import njit


class Param(IntEnum):
    """Scalar parameters of the build (Field.PARAMS), packed from the term objects."""

    GAIN = 0            # FrameTask.gain [1/s]
    MAX_LIN = 1         # FrameTask.max_lin_speed [m/s]
    REFRESH = 2         # ManipulabilityTask.refresh [ticks]
    TICK = 3            # ticks built so far (advanced by the kernel; the gradient refreshes when TICK % REFRESH == 0)
    ARM_ONLY = 4        # 1 when the climb's measure is the arm's own manipulability
    ARM0 = 5            # first arm row in q (the arm rows are contiguous)
    NARM = 6            # number of arm joints
    YAW = 7             # index of the yaw in q (-1 without a base)
    POSTURE_GAIN = 8    # PostureTask.gain [1/s]
    NBASE = 9           # number of base inputs
    COST_NEAR = 10      # BaseTask.cost_near
    COST_FAR = 11       # BaseTask.cost_far
    DISTANCE = 12       # BaseTask.distance [m]
    HAS_BASE = 13       # 1 when there is a BaseTask
    DAMPER = 14         # 1 when the joint-limit damper applies
    SCALE = 15          # 1: the objective scaled uniformly into the velocity limits; 2: its minimiser alone
    NULL_BASE = 16      # BaseTask.null_cost
    HOLD_COST = 17      # BaseTask.hold_cost
    HOLD_DIST = 18      # BaseTask.hold_distance [m]
    SING_LAM2 = 19      # FrameTask.singular_damping ** 2
    SING_M0 = 20        # FrameTask.singular_threshold
    N_VEL = 21          # number of inputs VelocityLimit bounds (Field.VEL_IDX)
    N_LOCKED = 22       # number of inputs LockedJoints holds (Field.LOCKED_IDX)


class Aux(IntEnum):
    """Outputs of the build (Field.AUX): the pose error takes 6 entries from E."""

    E = 0               # (6,) pose error [m; sin(angle)]
    M = 6               # the climbed manipulability
    BASE_COST = 7       # the base's metric weight of this tick
    DAMPER = 8          # 1 when a joint-limit damper bound is active
    RATIO = 9           # the uniform scaling's ratio (0 when not computed)
    INTERIOR = 10       # 1 when the objective's unconstrained minimiser lies in the box (then it is in WorkV.SOL)


AUX_SIZE = Aux.INTERIOR + 1


class Lim(IntEnum):
    """Rows of the limits array (Field.LIM, nv columns)."""

    QMIN = 0            # joint position limits of the arm inputs [rad or m] (columns nb..)
    QMAX = 1
    VMAX = 2            # scaled velocity limits, the uniform scaling's bound
    LOOSE = 3           # the loose box every build starts from
    RHO_I = 4           # the damper's influence distance, safety distance and speed per arm input (columns nb..)
    RHO_S = 5
    ETA = 6
    VEL_LO = 7          # VelocityLimit's bounds on the inputs Field.VEL_IDX lists (first Param.N_VEL entries)
    VEL_HI = 8
    ZERO = 9            # zeros: LockedJoints' bounds


class WorkM(IntEnum):
    """(nv, nv) work matrices (Field.WORK_M)."""

    LW = 0              # Cholesky scratch
    HF = 1              # Cholesky scratch; the secondary objective's projected Hessian until the scaling
    HP = 2              # the primary-only Hessian (pose task and metric), for the two-stage solve
    HOLD = 3            # the base hold's D^-1 J^T


class WorkV(IntEnum):
    """(nv,) work vectors (Field.WORK_V)."""

    C2 = 0              # the secondary linear term
    CP = 1              # the primary-only linear term
    X = 2               # solve scratch
    W = 3               # the diagonal of the metric
    H2 = 4              # the diagonal of the secondary Hessian
    ROW = 5             # a row (and the pose rate, until the projection)
    SOL = 6             # the unconstrained minimiser (and the held metric's diagonal, until the interior test)
    GI = 7              # the climbed gradient over the inputs
    Y = 8               # a 6-vector
    DC = 9              # the base hold's D^-1 c2


class Field(IntEnum):
    """The arrays of the two buffers, in buffer order (shapes in SHAPES, the integer ones in INTEGER)."""

    PARAMS = 0          # Param
    AUX = 1             # Aux
    LIM = 2             # Lim x nv
    H = 3               # the QP's Hessian
    CBOX = 4            # the QP's c, lb, ub
    C_MANIP = 5         # the climb's linear term (kept between gradient refreshes)
    GRAD = 6            # the climb's gradient over q
    WORK_M = 7
    WORK_V = 8
    X = 9               # the projector's factor W^-1 J^T
    Y = 10              # the projector's factor (J X)^-1 J
    L6 = 11             # Cholesky factor of J X
    JX = 12             # J X (and scratch)
    GA = 13             # the arm's own gradient
    FV = 14             # (na, 4): the posture error, the damper's lower and upper bound values, spare
    LAYOUT = 15         # integer: this table's offsets and extents, (len(Field), 4)
    DAMPER_LO = 16      # integer: inputs with an active lower damper bound
    DAMPER_HI = 17      # integer: inputs with an active upper damper bound
    COUNTS = 18         # integer: (number of lower, number of upper) damper bounds
    FREE = 19           # integer: the uniform scaling's free inputs
    VEL_IDX = 20        # integer: inputs VelocityLimit bounds
    LOCKED_IDX = 21     # integer: inputs LockedJoints holds


def _n(k: int) -> tuple[int, int, int, int]:
    return (int(k), 0, 0, 0)


NQ, NV, NA = (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1)

#: each field's shape, one coefficient tuple (c1, c_nq, c_nv, c_na) per dimension
SHAPES: tuple[tuple[tuple[int, int, int, int], ...], ...] = (
    (_n(len(Param)),),                  # PARAMS
    (_n(AUX_SIZE),),                    # AUX
    (_n(len(Lim)), NV),                 # LIM
    (NV, NV),                           # H
    (_n(3), NV),                        # CBOX
    (NV,),                              # C_MANIP
    (NQ,),                              # GRAD
    (_n(len(WorkM)), NV, NV),           # WORK_M
    (_n(len(WorkV)), NV),               # WORK_V
    (NV, _n(6)),                        # X
    (_n(6), NV),                        # Y
    (_n(6), _n(6)),                     # L6
    (_n(6), _n(6)),                     # JX
    (NA,),                              # GA
    (NA, _n(4)),                        # FV
    (_n(len(Field)), _n(4)),            # LAYOUT
    (NA,),                              # DAMPER_LO
    (NA,),                              # DAMPER_HI
    (_n(2),),                           # COUNTS
    (NV,),                              # FREE
    (NV,),                              # VEL_IDX
    (NV,),                              # LOCKED_IDX
)

N_FIELDS = len(Field)

#: the fields held in the integer buffer (LAYOUT first, at offset 0)
INTEGER = frozenset({Field.LAYOUT, Field.DAMPER_LO, Field.DAMPER_HI, Field.COUNTS, Field.FREE, Field.VEL_IDX,
                     Field.LOCKED_IDX})


def layout(nq: int, nv: int, na: int) -> tuple[np.ndarray, int, int]:
    """(table, float size, int size): the (len(Field), 4) int64 table of each field's offset in its buffer and its
    extents (d0, d1, d2; 1 where the field has fewer dimensions), and the lengths of the two buffers."""
    sizes = np.array([1, nq, nv, na], dtype=np.int64)
    table = np.ones((N_FIELDS, 4), dtype=np.int64)
    end = {False: 0, True: 0}
    for f in Field:         # in order: LAYOUT is the first integer field, at offset 0
        dims = [int(np.dot(c, sizes)) for c in SHAPES[f]]
        table[f, 1:1 + len(dims)] = dims
        table[f, 0] = end[f in INTEGER]
        end[f in INTEGER] += int(np.prod(dims))
    return table, end[False], end[True]


def views(buffer: np.ndarray, table: np.ndarray, fields) -> list[np.ndarray]:
    """NumPy views of ``buffer`` for ``fields`` (all of one buffer), shaped as SHAPES says."""
    out = []
    for f in fields:
        o, dims = int(table[f, 0]), [int(d) for d in table[f, 1:1 + len(SHAPES[f])]]
        out.append(buffer[o:o + int(np.prod(dims))].reshape(dims))
    return out


@njit(cache=True)
def table_of(iw: np.ndarray) -> np.ndarray:
    """The layout table at the head of the integer buffer."""
    return iw[:4 * N_FIELDS].reshape((N_FIELDS, 4))


@njit(cache=True)
def view1(buf: np.ndarray, L: np.ndarray, f: int) -> np.ndarray:
    """Field f of a buffer, 1-D, by the layout table L."""
    o = L[f, 0]
    return buf[o:o + L[f, 1]]


@njit(cache=True)
def view2(buf: np.ndarray, L: np.ndarray, f: int) -> np.ndarray:
    """Field f of a buffer, 2-D."""
    o = L[f, 0]
    return buf[o:o + L[f, 1] * L[f, 2]].reshape((L[f, 1], L[f, 2]))


@njit(cache=True)
def view3(buf: np.ndarray, L: np.ndarray, f: int) -> np.ndarray:
    """Field f of a buffer, 3-D."""
    o = L[f, 0]
    return buf[o:o + L[f, 1] * L[f, 2] * L[f, 3]].reshape((L[f, 1], L[f, 2], L[f, 3]))
