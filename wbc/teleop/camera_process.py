"""The viewer's camera images, made in a process of their own.

Rendering a stereo pair and finding the tags in it take tens of milliseconds and hold the GIL for parts of a frame,
which a 500 Hz loop in the same process cannot afford (README, "Teleop and replay in the browser"). So a child process
(``spawn``: a fresh interpreter, its own GL contexts) gets the plant's model once
(:meth:`wbc.sim.SnapshotCameras.renderer_spec`) and then one state snapshot at a time
(:meth:`wbc.sim.SnapshotCameras.state`, about 2 kB); it renders both cameras (:class:`wbc.sim.StateRenderer`), runs
the robot's tag detector and draws what it found (:class:`~wbc.teleop.camera_panel.StereoPanel`), and sends back the
two annotated, downsized images and the ids seen. The child limits llvmpipe and OpenCV to one thread each and runs at
a lower priority (nice 10), so that it takes one core at most and yields to the simulation.

:class:`CameraProcess` is used from one thread (the viewer's camera thread): :meth:`request` a frame, :meth:`result`
waits for it. A child that dies is reported as a :class:`wbc.ConfigError` with its exit code.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time

from wbc.errors import ConfigError


def _worker(conn, spec: dict, tag_ids, labels, width: int) -> None:
    """The child: build the renderer and the panel, then answer each state with (left, right, seen, stamp, ms)."""
    os.environ.setdefault("LP_NUM_THREADS", "1")
    try:
        os.nice(10)                        # the simulation's loop comes first when the cores are busy
    except OSError:
        pass
    import cv2

    cv2.setNumThreads(1)
    from wbc.sim import StateRenderer
    from wbc.teleop.camera_panel import StereoPanel

    renderer = None
    try:
        renderer = StateRenderer(spec)
        panel = StereoPanel(tag_ids, labels=labels, width=width)
        renderer.warm_up()
        conn.send(("ready", None))
        while True:
            msg = conn.recv()
            if msg is None:
                break
            t0 = time.perf_counter()
            left, right = renderer.render(msg)
            la, ra, seen = panel.process(left, right)
            conn.send(("frame", (la, ra, seen, msg["time"], 1e3 * (time.perf_counter() - t0))))
    except (EOFError, KeyboardInterrupt, BrokenPipeError):
        pass
    except Exception as exc:               # reported to the parent, which raises it
        try:
            conn.send(("error", f"{type(exc).__name__}: {exc}"))
        except (BrokenPipeError, OSError):
            pass
    finally:
        if renderer is not None:
            renderer.close()


class CameraProcess:
    """A child process that renders and annotates snapshots (see the module docstring). ``spec`` from
    :meth:`wbc.sim.SnapshotCameras.renderer_spec`; ``tag_ids``, ``labels``, ``width`` as for
    :class:`~wbc.teleop.camera_panel.StereoPanel`; ``start_timeout`` [s] for the child to import and make its GL
    contexts."""

    def __init__(self, spec: dict, tag_ids, labels: dict | None = None, width: int = 512,
                 start_timeout: float = 60.0) -> None:
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_worker, args=(child, spec, tuple(tag_ids), labels, int(width)),
                                 name="wbc-cameras", daemon=True)
        self._proc.start()
        child.close()
        self._pending = False
        kind, _ = self._receive(start_timeout)
        if kind != "ready":
            self.close()
            raise ConfigError(f"the camera process did not start: {kind}")

    def _receive(self, timeout: float):
        if not self._conn.poll(timeout):
            if not self._proc.is_alive():
                raise ConfigError(f"the camera process ended (exit code {self._proc.exitcode})")
            raise ConfigError(f"the camera process gave no answer within {timeout:g} s")
        try:
            kind, payload = self._conn.recv()
        except EOFError:
            raise ConfigError(f"the camera process ended (exit code {self._proc.exitcode})") from None
        if kind == "error":
            raise ConfigError(f"the camera process failed: {payload}")
        return kind, payload

    def request(self, state: dict) -> None:
        """Send ``state`` to be rendered (one frame in flight at a time: call :meth:`result` first)."""
        if self._pending:
            raise ConfigError("a frame is already being made: call result() first")
        self._conn.send(state)
        self._pending = True

    def result(self, timeout: float = 10.0):
        """(left, right, (left ids, right ids), stamp [s], cost [ms]) of the frame requested last."""
        if not self._pending:
            raise ConfigError("no frame was requested")
        _, payload = self._receive(timeout)
        self._pending = False
        return payload

    def close(self) -> None:
        """Ask the child to stop and wait for it (killed after 5 s)."""
        try:
            if self._pending and self._conn.poll(5.0):
                self._conn.recv()
            self._conn.send(None)
        except (BrokenPipeError, OSError, EOFError):
            pass
        self._proc.join(5.0)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join(1.0)
        self._conn.close()


__all__ = ["CameraProcess"]
