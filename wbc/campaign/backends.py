"""Backends for running independent tasks (campaign trials, say): :func:`run_tasks` calls ``fn(item)`` for every item
and yields ``(item, result)`` pairs in the order the tasks finish, so a caller can record each result as it arrives.

Two backends (:data:`BACKENDS`):

- ``"local"``: with one worker (or one item) the tasks run one after another in the calling process, in item order.
  With more workers they run in a ``fork`` multiprocessing pool of ``min(workers, len(items))`` processes (each task
  in one worker process, results sent back to the parent, which yields them). A worker process that dies (a crash,
  ``os._exit``) is not recovered: the pool would wait for it forever, so use ``"ray"`` for code that may crash.
- ``"ray"``: each item is one Ray task (``ray`` is the optional extra ``pip install '.[ray]'``, imported only here).
  If Ray is not running yet, a local Ray instance of ``workers`` CPUs is started and shut down when the stream ends
  or is closed; a Ray instance the caller started is used as it is and left running. A task whose worker process
  died is run again by Ray, up to ``max_retries`` times; an exception raised by ``fn`` is not retried.

An exception raised by ``fn`` propagates to the caller from the iteration that would have yielded its result (with
Ray as Ray's task error, which wraps it and is also an instance of its type). The arguments are checked when
:func:`run_tasks` is called, before anything runs; the tasks start when the first result is asked for. Closing the
stream early ends the pool's processes (local) or, with Ray, shuts down the instance it started or else cancels the
tasks not yet finished.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

from wbc.errors import ConfigError

#: The valid ``backend`` names of :func:`run_tasks`.
BACKENDS = ("local", "ray")

_RAY_MISSING = "backend 'ray' needs the optional extra: pip install '.[ray]'"

T = TypeVar("T")
R = TypeVar("R")


class _Task:
    """Picklable wrapper for a process pool: calls ``fn`` on an item and returns ``(item, fn(item))``."""

    def __init__(self, fn: Callable[[Any], Any]) -> None:
        self.fn = fn

    def __call__(self, item: Any) -> tuple[Any, Any]:
        return item, self.fn(item)


def _call(fn: Callable[[T], R], item: T) -> R:
    """``fn(item)``: the body of one Ray task (a plain function, so that ``fn`` may be any picklable callable)."""
    return fn(item)


def _check_int(name: str, value: Any, minimum: int) -> int:
    """``value`` if it is an int (not a bool) of at least ``minimum``, else :class:`ConfigError`."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        kind = "positive" if minimum == 1 else "non-negative"
        raise ConfigError(f"{name} must be a {kind} integer; got {value!r}")
    return value


def run_tasks(fn: Callable[[T], R], items: Iterable[T], *, backend: str = "local", workers: int = 1,
              max_retries: int = 2) -> Iterator[tuple[T, R]]:
    """Yield ``(item, fn(item))`` for every item, in the order the tasks finish (see the module docstring).

    ``fn``: a picklable callable of one item returning a picklable value; ``items``: the items (a list; each is sent
    to the worker that runs it, so picklable too); ``backend``: one of :data:`BACKENDS`; ``workers``: processes
    (local) or, when this call starts Ray, the CPUs of that Ray instance; ``max_retries``: with Ray, how many times a
    task whose worker process died is run again (unused by "local"). Raises :class:`wbc.ConfigError` on a bad
    argument, or when backend "ray" is asked for and ray is not installed.
    """
    if backend not in BACKENDS:
        raise ConfigError(f"unknown backend {backend!r}; valid choices: {', '.join(BACKENDS)}")
    _check_int("workers", workers, 1)
    _check_int("max_retries", max_retries, 0)
    items = list(items)
    if backend == "local":
        return _run_local(fn, items, workers)
    try:
        import ray
    except ImportError:
        raise ConfigError(_RAY_MISSING) from None
    return _run_ray(ray, fn, items, workers, max_retries)


def _run_local(fn: Callable[[T], R], items: list[T], workers: int) -> Iterator[tuple[T, R]]:
    """The "local" backend: in this process (in order) or in a fork pool (in the order the tasks finish)."""
    if workers == 1 or len(items) <= 1:
        for item in items:
            yield item, fn(item)
        return
    import multiprocessing

    with multiprocessing.get_context("fork").Pool(min(workers, len(items))) as pool:
        yield from pool.imap_unordered(_Task(fn), items)


def start_ray(num_cpus: int, **kwargs) -> None:
    """``ray.init(num_cpus=...)`` for a local instance (no dashboard, worker logs kept off the driver's output),
    started from a neutral working directory: Ray puts the driver's working directory first on its workers'
    ``sys.path``, and in a source checkout that directory's ``wbc/`` folder would shadow the installed package
    (whose ``wbc.tasks``, ``wbc.constraints`` and ``wbc.sim`` are mapped from other folders)."""
    import tempfile

    import ray

    here = os.getcwd()
    os.chdir(tempfile.gettempdir())
    try:
        ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False, **kwargs)
    finally:
        os.chdir(here)


def _run_ray(ray: Any, fn: Callable[[T], R], items: list[T], workers: int,
             max_retries: int) -> Iterator[tuple[T, R]]:
    """The "ray" backend: one task per item, streamed with ``ray.wait``; starts (and stops) Ray if it is not running."""
    if not items:
        return
    started = not ray.is_initialized()
    if started:
        start_ray(workers)
    pending: list[Any] = []
    try:
        remote = ray.remote(max_retries=max_retries)(_call)
        fn_ref = ray.put(fn)  # sent to the object store once, not once per task
        item_of = {}
        for item in items:
            ref = remote.remote(fn_ref, item)
            item_of[ref] = item
            pending.append(ref)
        while pending:
            (ref,), pending = ray.wait(pending, num_returns=1)
            yield item_of.pop(ref), ray.get(ref)
    finally:
        if started:
            ray.shutdown()
        else:
            for ref in pending:  # closed early, or a task failed: do not leave the caller's Ray busy with them
                with contextlib.suppress(Exception):  # best effort: the task may have finished meanwhile
                    ray.cancel(ref)
