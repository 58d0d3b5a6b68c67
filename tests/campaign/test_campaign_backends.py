"""Task backends (wbc.campaign.backends): local (in process, fork pool) and Ray give the same results, stream them as
tasks finish, propagate fn's exceptions, and (Ray) retry a task whose worker process died.

Ray is a test dependency (the dev extra): it is imported here plainly, so a missing ray fails this module. One Ray
instance (the ``ray_cluster`` fixture) serves every Ray test; the tests that fork a local pool come first in the file,
before that instance starts, and the test of run_tasks starting and stopping Ray itself runs in a fresh interpreter.
"""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import textwrap
import time

import pytest
import ray

from wbc.campaign.backends import BACKENDS, run_tasks, start_ray
from wbc.errors import ConfigError

# Ray's workers cannot import this module (pytest puts tests/ on the path of this process only): send its functions by
# value, as Ray does for the functions of a script's __main__.
ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])

ITEMS = list(range(8))
SQUARES = {i: i * i for i in ITEMS}


def square(x: int) -> int:
    return x * x


def slow_first(x: int) -> int:
    """``x * x``, after 2 s for item 0 and 0.05 s for the others."""
    time.sleep(2.0 if x == 0 else 0.05)
    return x * x


def fail_on_3(x: int) -> int:
    if x == 3:
        raise ValueError("boom on 3")
    return x


def die_once(item: tuple[int, str]) -> int:
    """Kills its worker process the first time it runs for an item (leaving a marker file), then returns ``i * i``."""
    i, folder = item
    marker = pathlib.Path(folder) / f"died-{i}"
    if not marker.exists():
        marker.touch()
        os._exit(1)
    return i * i


def fail_counting(item: tuple[int, str]) -> int:
    """Appends a line to a file in the item's folder on every call, then raises."""
    i, folder = item
    with open(pathlib.Path(folder) / f"calls-{i}", "a") as f:
        f.write("call\n")
    raise RuntimeError(f"application error on {i}")


# ---- arguments -------------------------------------------------------------------------------------------------------

def test_backends_are_local_and_ray():
    assert BACKENDS == ("local", "ray")


@pytest.mark.parametrize("kwargs, message", [
    ({"backend": "dask"}, "valid choices: local, ray"),
    ({"backend": "Local"}, "valid choices: local, ray"),
    ({"workers": 0}, "workers must be a positive integer"),
    ({"workers": -2}, "workers must be a positive integer"),
    ({"workers": True}, "workers must be a positive integer"),
    ({"workers": 2.0}, "workers must be a positive integer"),
    ({"max_retries": -1}, "max_retries must be a non-negative integer"),
    ({"max_retries": False}, "max_retries must be a non-negative integer"),
    ({"max_retries": 1.0}, "max_retries must be a non-negative integer"),
    ({"backend": "ray", "workers": 0}, "workers must be a positive integer"),
])
def test_bad_arguments_raise_config_error_when_called(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        run_tasks(square, ITEMS, **kwargs)  # checked at the call, before anything is iterated


@pytest.mark.slow
def test_ray_backend_without_ray_installed_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    with pytest.raises(ConfigError, match=r"backend 'ray' needs the optional extra: pip install '\.\[ray\]'"):
        run_tasks(square, ITEMS, backend="ray")
    assert list(run_tasks(square, ITEMS)) == [(i, i * i) for i in ITEMS]  # local needs no ray


# ---- local (these fork, so they run before the Ray instance of the fixture starts) -----------------------------------

def test_local_in_process_runs_in_item_order():
    assert list(run_tasks(square, ITEMS)) == [(i, i * i) for i in ITEMS]
    assert list(run_tasks(square, [5], workers=4)) == [(5, 25)]  # one item: in this process
    assert list(run_tasks(square, [], workers=4)) == []


def test_local_pool_gives_the_same_results_as_in_process():
    pairs = list(run_tasks(square, ITEMS, workers=2))
    assert len(pairs) == len(ITEMS)
    assert dict(pairs) == dict(run_tasks(square, ITEMS)) == SQUARES


def test_local_pool_streams_in_finishing_order():
    order = [item for item, _ in run_tasks(slow_first, list(range(4)), workers=2)]
    assert sorted(order) == [0, 1, 2, 3]
    assert order[0] != 0 and order[-1] == 0


@pytest.mark.parametrize("workers", [1, 2])
def test_local_exception_propagates_with_its_type(workers):
    with pytest.raises(ValueError, match="boom on 3"):
        list(run_tasks(fail_on_3, ITEMS, workers=workers))


# ---- ray ------------------------------------------------------------------------------------------------------------

@pytest.mark.subprocess
@pytest.mark.slow
def test_ray_backend_starts_and_stops_ray_itself(tmp_path):
    """Ray not running: run_tasks starts a Ray instance and shuts it down when the stream ends or is closed. In a fresh
    interpreter (outside the checkout), so that it neither meets nor stops the fixture's instance."""
    code = textwrap.dedent("""
        import ray
        from wbc.campaign.backends import run_tasks

        assert not ray.is_initialized()
        out = dict(run_tasks(abs, [-1, -2, 3], backend="ray", workers=2))
        assert out == {-1: 1, -2: 2, 3: 3}, out
        assert not ray.is_initialized(), "run_tasks left Ray running after the stream ended"

        stream = run_tasks(abs, [-4, -5, 6], backend="ray", workers=1)
        assert not ray.is_initialized(), "Ray started before the first result was asked for"
        first = next(stream)
        assert first[0] in (-4, -5, 6) and ray.is_initialized()
        stream.close()
        assert not ray.is_initialized(), "run_tasks left Ray running after the stream was closed"
        print("ok")
    """)
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "ok"


@pytest.fixture(scope="module")
def ray_cluster():
    """One local Ray instance of 2 CPUs for the Ray tests of this module."""
    start_ray(2)          # from a neutral working directory (Ray puts it on the workers' sys.path)
    yield
    ray.shutdown()


@pytest.mark.slow
def test_ray_gives_the_same_results_as_local(ray_cluster):
    pairs = list(run_tasks(square, ITEMS, backend="ray", workers=2))
    assert len(pairs) == len(ITEMS)
    assert dict(pairs) == SQUARES
    assert list(run_tasks(square, [], backend="ray")) == []
    assert ray.is_initialized()  # the caller's instance is left running


@pytest.mark.slow
def test_ray_streams_in_finishing_order(ray_cluster):
    order = [item for item, _ in run_tasks(slow_first, list(range(4)), backend="ray", workers=2)]
    assert sorted(order) == [0, 1, 2, 3]
    assert order[0] != 0 and order[-1] == 0


@pytest.mark.slow
def test_ray_closing_the_stream_early_leaves_the_callers_ray_running(ray_cluster):
    stream = run_tasks(slow_first, list(range(4)), backend="ray")
    item, result = next(stream)
    assert item != 0 and result == item * item
    stream.close()
    assert ray.is_initialized()
    assert dict(run_tasks(square, ITEMS, backend="ray")) == SQUARES  # still usable


@pytest.mark.slow
def test_ray_retries_a_task_whose_worker_died(ray_cluster, tmp_path):
    items = [(i, str(tmp_path)) for i in range(3)]
    out = dict(run_tasks(die_once, items, backend="ray", max_retries=2))
    assert out == {(i, str(tmp_path)): i * i for i in range(3)}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["died-0", "died-1", "died-2"]  # each died once


@pytest.mark.slow
def test_ray_without_retries_reports_the_dead_worker(ray_cluster, tmp_path):
    with pytest.raises(ray.exceptions.WorkerCrashedError):
        list(run_tasks(die_once, [(0, str(tmp_path))], backend="ray", max_retries=0))


@pytest.mark.slow
def test_ray_application_exception_propagates_and_is_not_retried(ray_cluster, tmp_path):
    with pytest.raises(ValueError, match="boom on 3") as info:
        list(run_tasks(fail_on_3, ITEMS, backend="ray", max_retries=2))
    assert isinstance(info.value, ray.exceptions.RayTaskError)  # Ray's task error, also an instance of the cause's type
    with pytest.raises(RuntimeError, match="application error on 0"):
        list(run_tasks(fail_counting, [(0, str(tmp_path))], backend="ray", max_retries=2))
    assert (tmp_path / "calls-0").read_text() == "call\n"  # ran once: exceptions are not retried
