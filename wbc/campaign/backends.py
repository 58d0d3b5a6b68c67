"""Backends for running independent tasks (campaign trials, say): :func:`run_tasks` calls ``fn(item)`` for every item
and yields ``(item, result)`` pairs in the order the tasks finish, so a caller can record each result as it arrives.

Two backends (:data:`BACKENDS`):

- ``"local"``: with one worker (or one item) the tasks run one after another in the calling process, in item order.
  With more workers they run in a ``fork`` multiprocessing pool of ``min(workers, len(items))`` processes (each task
  in one worker process, results sent back to the parent, which yields them). A worker process that dies (a crash,
  ``os._exit``) is not recovered: the pool would wait for it forever, so use ``"ray"`` for code that may crash.
- ``"ray"``: each item is one Ray task (``ray`` is the optional extra ``pip install '.[ray]'``, imported only here).
  Without ``address``, a local Ray instance of ``workers`` CPUs is started (if Ray is not running in this process
  yet) and shut down when the stream ends or is closed; a Ray instance the caller started is used as it is and left
  running. With ``address`` (:data:`ADDRESS_FORMS`: ``"auto"``, the head's ``HOST:PORT`` or ``"ray://HOST:PORT"``)
  the driver joins that existing cluster instead (``workers`` is then unused: the cluster's CPUs decide) and, when
  the stream ends or is closed, disconnects from it without stopping it. A task whose worker process died, or whose
  node was lost, is run again by Ray, up to ``max_retries`` times; an exception raised by ``fn`` is not retried. Each
  item is one task whose retries stay under its one result reference, so each item is yielded exactly once.

Joining a cluster is bounded in time (:data:`CONNECT_TIMEOUT_S`): before ``ray.init`` the address is probed, a TCP
connection to the head's port and an HTTP/2 greeting (the head's GCS and Ray's client server both speak gRPC), so
that a wrong or unreachable address is a :class:`wbc.ClusterUnreachableError` naming it within that time, not
Ray's own retries (at a closed port Ray 2.61 was still retrying after 5 minutes). ``"auto"`` is resolved as Ray
resolves it (``RAY_ADDRESS``, then the cluster last started with ``ray start`` on this machine) and the result
probed. With ``RAY_USE_TLS`` set only the TCP connection is probed.

An exception raised by ``fn`` propagates to the caller from the iteration that would have yielded its result (with
Ray as Ray's task error, which wraps it and is also an instance of its type). The arguments are checked when
:func:`run_tasks` is called, before anything runs; the tasks start when the first result is asked for. Closing the
stream early ends the pool's processes (local) or, with Ray, shuts down the instance it started or else cancels the
tasks not yet finished.
"""

from __future__ import annotations

import contextlib
import os
import socket
import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

from wbc.errors import ClusterUnreachableError, ConfigError

#: The valid ``backend`` names of :func:`run_tasks`.
BACKENDS = ("local", "ray")
#: The forms of a cluster address :func:`run_tasks` (and ``wbc campaign --address``) takes, as ``ray.init`` does.
ADDRESS_FORMS = ("auto", "HOST:PORT", "ray://HOST:PORT")
#: [s] the longest joining a cluster waits for its address to answer before raising ClusterUnreachableError
CONNECT_TIMEOUT_S = 10.0
#: Ray's connection attempts after a good probe (Ray's own default is 20 of up to 40 s each; set through Ray's
#: environment variable for the call unless the user has set it)
_RAY_CONNECT_ATTEMPTS = "1"

_RAY_MISSING = "backend 'ray' needs the optional extra: pip install '.[ray]'"
# the client preface and an empty SETTINGS frame of HTTP/2 (RFC 9113, 3.4 and 6.5): a gRPC server answers with its
# own SETTINGS frame (9-byte header, type 0x4 at byte 3)
_H2_GREETING = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + b"\x00\x00\x00\x04\x00\x00\x00\x00\x00"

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


def parse_address(address: Any) -> tuple[str, str | None, int | None]:
    """``(form, host, port)`` of a cluster address: ``("auto", None, None)``, ``("gcs", host, port)`` for
    ``HOST:PORT`` (``[v6]:PORT`` for an IPv6 host) or ``("client", host, port)`` for ``ray://HOST:PORT``; anything
    else is a :class:`ConfigError` naming :data:`ADDRESS_FORMS`."""
    bad = ConfigError(f"a Ray cluster address is one of {', '.join(ADDRESS_FORMS)} (the head's GCS address, as "
                      f"`ray start --head` prints it, port 6379 by default); got {address!r}")
    if not isinstance(address, str) or not address.strip():
        raise bad
    a = address.strip()
    if a == "auto":
        return "auto", None, None
    form = "gcs"
    if a.startswith("ray://"):
        form, a = "client", a[len("ray://"):]
    host, sep, port = a.rpartition(":")
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    if not sep or not host or "/" in a or not port.isdigit() or not 0 < int(port) < 65536:
        raise bad
    return form, host, int(port)


def _check_address(backend: str, address: Any) -> None:
    """:class:`ConfigError` for an address with a backend other than "ray", or an address of no valid form."""
    if address is None:
        return
    if backend != "ray":
        raise ConfigError(f"a cluster address ({address!r}) is only for backend 'ray'; the {backend!r} backend runs "
                          "on this machine (leave out the address, or use backend 'ray')")
    parse_address(address)


def check_backend(backend: str, address: str | None = None, timeout_s: float = CONNECT_TIMEOUT_S, *,
                  probe: bool = True) -> None:
    """Check a campaign's ``backend`` and cluster ``address`` before it writes anything: :class:`ConfigError` for an
    unknown backend, an address without backend "ray", a malformed address or a missing ray; with an address and
    ``probe``, probe it (:func:`probe_address`: :class:`wbc.ClusterUnreachableError` within about ``timeout_s``).
    Joins nothing."""
    if backend not in BACKENDS:
        raise ConfigError(f"unknown backend {backend!r}; valid choices: {', '.join(BACKENDS)}")
    _check_address(backend, address)
    if address is None:
        return
    try:
        import ray  # noqa: F401  (the extra is needed to join the cluster)
    except ImportError:
        raise ConfigError(_RAY_MISSING) from None
    if probe:
        probe_address(address, timeout_s)


def run_tasks(fn: Callable[[T], R], items: Iterable[T], *, backend: str = "local", workers: int = 1,
              max_retries: int = 2, address: str | None = None) -> Iterator[tuple[T, R]]:
    """Yield ``(item, fn(item))`` for every item, in the order the tasks finish (see the module docstring).

    ``fn``: a picklable callable of one item returning a picklable value; ``items``: the items (a list; each is sent
    to the worker that runs it, so picklable too); ``backend``: one of :data:`BACKENDS`; ``workers``: processes
    (local) or, when this call starts Ray, the CPUs of that Ray instance; ``max_retries``: with Ray, how many times a
    task whose worker process died (or whose node was lost) is run again (unused by "local"); ``address``: with
    backend "ray", the existing cluster to join (:data:`ADDRESS_FORMS`; None: start a local instance). Raises
    :class:`wbc.ConfigError` on a bad argument (an ``address`` with backend "local" among them), or when backend
    "ray" is asked for and ray is not installed; joining a cluster that does not answer raises
    :class:`wbc.ClusterUnreachableError` (within :data:`CONNECT_TIMEOUT_S`) when the first result is asked for,
    before any task runs.
    """
    if backend not in BACKENDS:
        raise ConfigError(f"unknown backend {backend!r}; valid choices: {', '.join(BACKENDS)}")
    _check_int("workers", workers, 1)
    _check_int("max_retries", max_retries, 0)
    _check_address(backend, address)
    items = list(items)
    if backend == "local":
        return _run_local(fn, items, workers)
    try:
        import ray
    except ImportError:
        raise ConfigError(_RAY_MISSING) from None
    return _run_ray(ray, fn, items, workers, max_retries, address)


def _run_local(fn: Callable[[T], R], items: list[T], workers: int) -> Iterator[tuple[T, R]]:
    """The "local" backend: in this process (in order) or in a fork pool (in the order the tasks finish)."""
    if workers == 1 or len(items) <= 1:
        for item in items:
            yield item, fn(item)
        return
    import multiprocessing

    with multiprocessing.get_context("fork").Pool(min(workers, len(items))) as pool:
        yield from pool.imap_unordered(_Task(fn), items)


@contextlib.contextmanager
def _neutral_cwd() -> Iterator[None]:
    """Run the block from the system's temporary directory: Ray puts the driver's working directory first on its
    workers' ``sys.path``, and in a source checkout that directory's ``wbc/`` folder would shadow the installed
    package (whose ``wbc.tasks``, ``wbc.constraints`` and ``wbc.sim`` are mapped from other folders)."""
    import tempfile

    here = os.getcwd()
    os.chdir(tempfile.gettempdir())
    try:
        yield
    finally:
        os.chdir(here)


def start_ray(num_cpus: int, **kwargs) -> None:
    """``ray.init(num_cpus=...)`` for a new local instance (``address="local"``: never a cluster that ``RAY_ADDRESS``
    or an earlier ``ray start`` names; no dashboard, worker logs kept off the driver's output), started from a
    neutral working directory (:func:`_neutral_cwd`)."""
    import ray

    kwargs.setdefault("address", "local")
    with _neutral_cwd():
        ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False, **kwargs)


def _probe(address: str, host: str, port: int, timeout_s: float, client: bool = False) -> None:
    """Open a TCP connection to ``host:port`` and check that a gRPC (HTTP/2) server answers there, all within
    ``timeout_s``; else :class:`ClusterUnreachableError` naming ``address`` and what failed. ``client``: the port
    is meant to be Ray's client server (``ray://``), not the head's GCS."""
    deadline = time.monotonic() + timeout_s
    where = f"the Ray cluster at {address!r}"
    port_is = ("Ray's client server port (10001 by default)" if client
               else "the head's GCS port (6379 by default; 8265 is the dashboard's)")
    try:
        sock = socket.create_connection((host, port), timeout=timeout_s)
    except socket.gaierror as e:
        raise ClusterUnreachableError(f"cannot reach {where}: the host {host!r} is not known ({e.strerror})") from None
    except TimeoutError:
        raise ClusterUnreachableError(f"cannot reach {where}: no answer from {host} port {port} within "
                                      f"{timeout_s:g} s (a firewall, or a host that is down?)") from None
    except ConnectionRefusedError:
        raise ClusterUnreachableError(f"cannot reach {where}: nothing listens on port {port} of {host} "
                                      "(connection refused): is the head started (`ray start --head`), and is "
                                      f"this {port_is}?") from None
    except OSError as e:
        raise ClusterUnreachableError(f"cannot reach {where}: {e.strerror or e}") from None
    with sock:
        if os.environ.get("RAY_USE_TLS", "0").lower() in ("1", "true"):
            return                    # a TLS server waits for a TLS greeting: the TCP connection is all to check
        reply = b""
        try:
            sock.sendall(_H2_GREETING)
            while len(reply) < 9:
                sock.settimeout(max(deadline - time.monotonic(), 0.01))
                chunk = sock.recv(9 - len(reply))
                if not chunk:
                    break
                reply += chunk
        except (TimeoutError, OSError):
            pass
    if len(reply) < 9 or reply[3] != 0x04:
        raise ClusterUnreachableError(
            f"cannot join {where}: {host} port {port} accepts connections but does not answer as a Ray head (a gRPC "
            f"server) within {timeout_s:g} s; is this {port_is}?")


def _resolve_auto() -> str | None:
    """The ``HOST:PORT`` (or ``ray://`` address) that ``ray.init(address="auto")`` would join, found as Ray finds
    it; :class:`ClusterUnreachableError` when there is none; None when this Ray cannot say (then Ray itself tries)."""
    try:
        from ray._private.services import canonicalize_bootstrap_address_or_die
    except ImportError:               # a Ray without this helper: ray.init resolves "auto" itself
        return None
    env = os.environ.get("RAY_ADDRESS", "")
    if env.startswith("ray://"):
        return env
    try:
        return canonicalize_bootstrap_address_or_die("auto")
    except ConnectionError as e:
        raise ClusterUnreachableError(
            f"cannot join the Ray cluster at 'auto': no running cluster was found on this machine ({e}); start one "
            "with `ray start --head`, or give the head's HOST:PORT") from None
    except ValueError:                # RAY_ADDRESS in a form Ray's resolver does not parse: let ray.init judge it
        return None


@contextlib.contextmanager
def _env_default(name: str, value: str) -> Iterator[None]:
    """``os.environ[name] = value`` for the block unless the user has set ``name``."""
    if name in os.environ:
        yield
        return
    os.environ[name] = value
    try:
        yield
    finally:
        os.environ.pop(name, None)


def probe_address(address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> str:
    """Check that a Ray head answers at ``address`` (:data:`ADDRESS_FORMS`; "auto" resolved as Ray resolves it) within
    about ``timeout_s`` (module docstring); returns the address to give ``ray.init``. Raises
    :class:`ClusterUnreachableError` naming the address and what failed, :class:`ConfigError` for a malformed one."""
    form, host, port = parse_address(address)
    target = address.strip()
    if form == "auto":
        resolved = _resolve_auto()
        if resolved is None:
            return target
        target = resolved
        form, host, port = parse_address(resolved)
    _probe(address.strip() if target == address.strip() else f"{address.strip()} = {target}", host, port, timeout_s,
           client=form == "client")
    return target


def connect_ray(address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
    """Join the existing Ray cluster at ``address`` (:data:`ADDRESS_FORMS`) from a neutral working directory, worker
    logs kept off the driver's output. The address is probed first (:func:`probe_address`), so that a cluster that
    does not answer is a :class:`ClusterUnreachableError` naming it within about ``timeout_s``; after a good probe
    Ray makes one connection attempt (its own timeouts: about 40 s at most), not its default twenty.
    :class:`ConfigError` when Ray is already initialised in this process or the address is malformed."""
    import ray

    parse_address(address)
    if ray.is_initialized():
        raise ConfigError(f"Ray is already initialised in this process; cannot also join {address!r} (leave out the "
                          "address to use the running instance)")
    target = probe_address(address, timeout_s)
    try:
        with _neutral_cwd(), _env_default("RAY_gcs_server_port_wait_time_s", _RAY_CONNECT_ATTEMPTS):
            ray.init(address=target, log_to_driver=False)
    except (ConnectionError, RuntimeError, ValueError) as e:   # Ray's: auth (a ConnectionError), no node, ray[client]
        raise ClusterUnreachableError(f"cannot join the Ray cluster at {address!r}: {e}") from None


def _run_ray(ray: Any, fn: Callable[[T], R], items: list[T], workers: int, max_retries: int,
             address: str | None) -> Iterator[tuple[T, R]]:
    """The "ray" backend: one task per item, streamed with ``ray.wait``; starts (and stops) Ray if it is not running,
    or joins (and leaves, running) the cluster at ``address``."""
    if not items:
        return
    started = address is not None or not ray.is_initialized()
    if address is not None:
        connect_ray(address)
    elif started:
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
            # one reference per item, retries included: popping it yields each item once
            (ref,), pending = ray.wait(pending, num_returns=1)
            yield item_of.pop(ref), ray.get(ref)
    finally:
        if started:
            ray.shutdown()    # a joined cluster: the driver disconnects, the cluster and its other jobs run on
        else:
            for ref in pending:  # closed early, or a task failed: do not leave the caller's Ray busy with them
                with contextlib.suppress(Exception):  # best effort: the task may have finished meanwhile
                    ray.cancel(ref)
