"""The compiled default build's buffer layout (wbc.control.fast_layout): one table, no overlaps, read alike by the
packer and the kernel."""

import numpy as np
import pytest
import wbc.sim

import wbc
from wbc.control.fast_layout import (
    AUX_SIZE,
    INTEGER,
    SHAPES,
    Aux,
    Field,
    Lim,
    Param,
    WorkM,
    WorkV,
    layout,
    table_of,
    view1,
    view2,
    view3,
    views,
)


def test_the_table_covers_every_field_once():
    assert len(SHAPES) == len(Field)
    assert min(INTEGER) == Field.LAYOUT and SHAPES[Field.LAYOUT][0][0] == len(Field)
    for enum in (Param, Lim, WorkM, WorkV):
        assert [int(m) for m in enum] == list(range(len(enum)))       # dense, in order
    assert AUX_SIZE == Aux.INTERIOR + 1 and Aux.M == Aux.E + 6


@pytest.mark.parametrize("nq,nv,na", [(10, 9, 7), (10, 10, 7), (7, 7, 7), (3, 2, 1)])
def test_fields_tile_their_buffers_without_overlap(nq, nv, na):
    table, n_float, n_int = layout(nq, nv, na)
    for integer, size in ((False, n_float), (True, n_int)):
        fields = sorted((f for f in Field if (f in INTEGER) == integer), key=lambda f: table[f, 0])
        end = 0
        for f in fields:
            assert table[f, 0] == end
            end += int(np.prod(table[f, 1:1 + len(SHAPES[f])]))
        assert end == size
    assert table[Field.LAYOUT, 0] == 0
    sizes = {"nq": nq, "nv": nv, "na": na}
    assert tuple(table[Field.WORK_M, 1:4]) == (len(WorkM), sizes["nv"], sizes["nv"])
    assert tuple(table[Field.FV, 1:3]) == (na, 4) and table[Field.GRAD, 1] == nq


def test_the_kernels_views_are_the_packers():
    """view1/2/3 (what the kernel reads, from the table at the head of the integer buffer) give the same arrays as
    the packer's NumPy views, for every field of each dimension."""
    nq, nv, na = 10, 9, 7
    table, n_float, n_int = layout(nq, nv, na)
    F, I = np.arange(n_float, dtype=float), np.zeros(n_int, dtype=np.int64)
    views(I, table, [Field.LAYOUT])[0][:] = table
    L = table_of(I)
    assert np.array_equal(L, table)
    kernel_view = {1: view1, 2: view2, 3: view3}
    for f in Field:
        buf = I if f in INTEGER else F
        ref = views(buf, table, [f])[0]
        got = kernel_view[len(SHAPES[f])](buf, L, f)
        assert got.shape == ref.shape and np.array_equal(got, ref), f.name
        assert got.size == 0 or np.shares_memory(got, buf)


def test_the_fast_path_allocates_its_buffers_from_the_table():
    robot = wbc.sim.mobile_wam("differential")
    ctrl = wbc.QPController(robot)
    fast = ctrl.fast_path
    table, n_float, n_int = layout(robot.nq, robot.nv, len(robot.arm_idx))
    assert fast.F.shape == (n_float,) and fast.I.shape == (n_int,)
    assert np.array_equal(table_of(fast.I), table)
    assert fast.H.shape == (robot.nv, robot.nv) and fast.cbox.shape == (3, robot.nv)
