"""The viewer's web server: a viser server on exactly the host and port asked for.

viser moves to the next free port without a word when the one asked for is taken (NOTES), so a user who opens
``http://127.0.0.1:8080`` would look at another program, or at nothing. :func:`open_server` checks the port first and
again after viser has bound it, and raises :class:`wbc.PortInUseError` naming the port and the option to choose
another. viser's own start-up banner is kept out of the user's output (the viewer prints its address itself).
:func:`warm_http_cache` fetches the web client once before the simulation starts.
"""

from __future__ import annotations

import contextlib
import io
import socket

from wbc.errors import ConfigError, PortInUseError

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080


def check_port(port) -> int:
    """``port`` as an int in 1..65535, or :class:`wbc.ConfigError`."""
    if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535:
        raise ConfigError(f"port must be an integer in 1..65535; got {port!r}")
    return port


def port_free(host: str, port: int) -> bool:
    """Whether a TCP server could bind ``host``:``port`` now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def free_port(host: str = DEFAULT_HOST) -> int:
    """A port that is free on ``host`` now (the system's choice)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def warm_http_cache(host: str, port: int, timeout: float = 20.0) -> int:
    """Fetch the page and the files it names once, gzip-encoded, so that viser compresses and caches its multi-MB
    client bundle now rather than when the first browser connects (measured: that first request stalled a 500 Hz
    loop running beside it by 0.5 s). Returns the bytes fetched."""
    import re
    import urllib.request

    def get(path: str) -> bytes:
        req = urllib.request.Request(f"http://{host}:{port}/{path.lstrip('/')}", headers={"Accept-Encoding": "gzip"})
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.read()

    index = get("/")
    total = len(index)
    text = index.decode("utf-8", errors="replace") if not index.startswith(b"\x1f\x8b") else \
        __import__("gzip").decompress(index).decode("utf-8", errors="replace")
    for ref in dict.fromkeys(re.findall(r'(?:src|href)="(/?[^"#?:]+)"', text)):
        try:
            total += len(get(ref))
        except OSError:
            pass
    return total


def stop_server(server) -> None:
    """Stop ``server`` and free its port, without viser's farewell line."""
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()


class Page:
    """A viser page served on a port of its own: :meth:`_open` opens the server (:func:`open_server`), builds the
    page with ``build()`` and fetches the web client once (:func:`warm_http_cache`), stopping the server again if any
    of it fails. Subclasses give ``start()`` and ``stop()``; a page is also a context manager (start, then stop)."""

    def _open(self, host: str, port: int, build) -> None:
        self.server = open_server(host, port)
        self.host, self.port = host, self.server.get_port()
        try:
            build()
            warm_http_cache("127.0.0.1" if host in ("0.0.0.0", "") else host, self.port)
        except BaseException:
            stop_server(self.server)
            raise

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}"

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def _taken(host: str, port: int) -> PortInUseError:
    return PortInUseError(f"port {port} on {host} is already in use by another program; choose another with "
                          f"--port (e.g. --port {port + 1}) or stop the program that holds it")


def open_server(host: str = DEFAULT_HOST, port: int = DEFAULT_PORT):
    """A ``viser.ViserServer`` listening on ``host``:``port`` exactly; :class:`wbc.PortInUseError` if it is taken.
    The caller stops it (``server.stop()``)."""
    import viser

    port = check_port(port)
    if not isinstance(host, str) or not host:
        raise ConfigError(f"host must be a host name or address; got {host!r}")
    if not port_free(host, port):
        raise _taken(host, port)
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            server = viser.ViserServer(host=host, port=port, verbose=False)
        except OSError as exc:
            raise ConfigError(f"cannot serve on {host}:{port}: {exc}") from None
    if server.get_port() != port:              # taken between the check and the bind: viser moved on
        got = server.get_port()
        server.stop()
        raise PortInUseError(f"port {port} on {host} was taken while the viewer started (viser moved to {got}); "
                             f"choose another with --port")
    return server


__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "Page", "check_port", "free_port", "open_server", "port_free",
           "stop_server", "warm_http_cache"]
