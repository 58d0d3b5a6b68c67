"""The plant's stereo images rendered off the simulation thread: :class:`SnapshotCameras`.

The simulation thread calls :meth:`SnapshotCameras.snapshot` (a few microseconds: it copies the state into a
preallocated buffer under a lock). The render side is a :class:`StateRenderer`: its own copy of the model, its own
``MjData`` and GL contexts; it computes the kinematics of a snapshot and renders both cameras. It runs either in one
render thread of the same process (:meth:`SnapshotCameras.render`) or in another process, fed with
:meth:`SnapshotCameras.state` (a picklable copy of the latest snapshot) and built there from
:meth:`SnapshotCameras.renderer_spec`. The GL contexts (slow to make on software EGL) are made once, on the first
render or by ``warm_up``.

A snapshot costs microseconds, a render of two images tens of milliseconds. A render thread in the simulation's own
process is not free for the simulation: the drawing holds the GIL for parts of the frame and a software rasterizer's
threads compete for the cores, so a real-time loop should render in another process (what the teleop viewer does).

What a snapshot holds: ``qpos``, the mocap bodies' poses, ``time``, and the model's ``geom_pos``. The last one
because the plant edits its model at run time where that changes the view: the tag-occlusion fault moves the board
tag's geom into the panel (:mod:`wbc.sim.plant_faults`). The render side therefore works on a private copy of the
plant's model (taken at construction), into which each snapshot's ``geom_pos`` is written, so that it never reads a
model the simulation thread writes (making a render context also writes ``vis.quality.offsamples`` for a moment).
Nothing else the plant changes at run time (equality data, the contact switch, controls, applied forces) is drawn.

Kinematics. Right after :meth:`wbc.sim.Plant.step` the plant's own data holds the body poses of the start of the
last physics step (``mj_step`` computes them before it integrates), 1 ms behind its ``qpos`` and ``time``; a render
of a snapshot shows the poses of ``qpos`` itself, i.e. the scene at the stamp. The two agree pixel for pixel when
nothing moves, and differ by 1 ms of motion when something does.
"""

from __future__ import annotations

import copy
import os
import threading

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402
from wbc.sim.cameras import StereoCameras  # noqa: E402

from wbc.errors import ConfigError  # noqa: E402


class StateRenderer:
    """Renders snapshots (:meth:`SnapshotCameras.state`) of a plant's stereo pair: a private model copy, its own
    ``MjData``, two clean :class:`StereoCameras` renderers. ``spec`` is :meth:`SnapshotCameras.renderer_spec`
    (picklable: it can be built in another process). One thread: the one that first renders or warms up."""

    def __init__(self, spec: dict) -> None:
        try:
            self.model = spec["model"]
            self._names = tuple(spec["names"])
            self._trimmed = bool(spec["trimmed"])
        except (KeyError, TypeError):
            raise ConfigError("spec must be SnapshotCameras.renderer_spec()") from None
        if not isinstance(self.model, mujoco.MjModel):
            raise ConfigError(f"spec must be SnapshotCameras.renderer_spec(): its model is a "
                              f"{type(self.model).__name__}, not a mujoco.MjModel")
        self._data: mujoco.MjData | None = None
        self._cameras: StereoCameras | None = None
        self._full_position = bool(self.model.ntendon or self.model.nflex)

    def warm_up(self) -> None:
        """Make the ``MjData`` and the two GL contexts now (one render of the reference configuration). Idempotent."""
        if self._cameras is not None:
            return
        data = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_camlight(self.model, data)
        cameras = StereoCameras(self.model, left=self._names[0], right=self._names[1], degradation=None,
                                trimmed=self._trimmed)
        try:
            cameras.capture(data)          # StereoCameras makes its renderers on the first capture
        except Exception:
            cameras.close()
            raise
        self._data, self._cameras = data, cameras

    def render(self, state: dict) -> tuple[np.ndarray, np.ndarray]:
        """(left, right) (H, W, 3) uint8 RGB images of ``state`` (:meth:`SnapshotCameras.state`)."""
        if self._cameras is None:
            self.warm_up()
        m, d = self.model, self._data
        d.qpos[:] = state["qpos"]
        if m.nmocap:
            d.mocap_pos[:] = state["mocap_pos"]
            d.mocap_quat[:] = state["mocap_quat"]
        m.geom_pos[:] = state["geom_pos"]
        d.time = state["time"]
        if self._full_position:
            mujoco.mj_fwdPosition(m, d)    # tendon paths and flex vertices are drawn too
        else:
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)         # (cameras and lights that track a centre of mass)
            mujoco.mj_camlight(m, d)
        return self._cameras.capture(d)

    def close(self) -> None:
        """Free the GL contexts (from the rendering thread). Idempotent."""
        if self._cameras is not None:
            self._cameras.close()
            self._cameras = None


class SnapshotCameras:
    """Clean (undegraded) renders of a plant's stereo pair from snapshots of its state.

    ``plant`` a :class:`wbc.sim.Plant`; its cameras' names and drawing (``plant.cameras``) are used, not their
    degradation. Its ``model`` and ``data`` are read through views taken here (the plant keeps both objects for its
    lifetime; ``reset()`` works in place).

    Threading: :meth:`snapshot` from the simulation thread (the one that steps the plant); :meth:`state` from any
    thread; :meth:`warm_up`, :meth:`render` and :meth:`close` from one render thread, the first of them to run fixing
    which (GL contexts belong to the thread that made them); calls from another thread raise ``RuntimeError``. Not a
    context manager: the render thread must call :meth:`close` itself. For another process:
    :meth:`renderer_spec` and :meth:`state`, rendered there by a :class:`StateRenderer`.
    """

    def __init__(self, plant) -> None:
        src_m, src_d = plant.model, plant.data
        self._names = plant.cameras.names
        self._trimmed = plant.cameras.trimmed
        # the render side's own model (see the module docstring); taken in the constructing thread, before the
        # simulation runs
        self.model = copy.copy(src_m)
        self._src_data = src_d
        self._keys = ("qpos", "mocap_pos", "mocap_quat", "geom_pos")
        self._src = [(src_d.qpos, np.empty(src_m.nq)),
                     (src_d.mocap_pos, np.empty((src_m.nmocap, 3))),
                     (src_d.mocap_quat, np.empty((src_m.nmocap, 4))),
                     (src_m.geom_pos, np.empty((src_m.ngeom, 3)))]
        self._lock = threading.Lock()
        self._time = float("nan")
        self._seq = 0              # snapshots taken
        self._rendered_seq = 0     # the snapshot of self._last
        self._last: tuple[np.ndarray, np.ndarray, float] | None = None
        self._renderer: StateRenderer | None = None
        self._thread: int | None = None
        self._closed = False

    # ------------------------------------------------------------------ simulation thread
    def snapshot(self) -> float:
        """Copy the plant's current state for the next :meth:`render`; returns its time [s]. Simulation thread
        only, between steps. Cost: about 2 us (four small array copies under a lock)."""
        with self._lock:
            for live, buf in self._src:
                np.copyto(buf, live)
            t = self._time = self._src_data.time
            self._seq += 1
        return t

    @property
    def snapshots(self) -> int:
        """How many snapshots were taken (any thread)."""
        return self._seq

    def state(self) -> dict | None:
        """The latest snapshot as a picklable dict (copies: ``qpos``, ``mocap_pos``, ``mocap_quat``, ``geom_pos``,
        ``time`` [s], ``seq`` its number), or None before the first. Any thread."""
        with self._lock:
            if self._seq == 0:
                return None
            out = {k: buf.copy() for k, (_, buf) in zip(self._keys, self._src, strict=True)}
            out["time"], out["seq"] = float(self._time), self._seq
        return out

    def renderer_spec(self) -> dict:
        """What a :class:`StateRenderer` is built from (picklable): a copy of the model, the camera names, the
        drawing."""
        return {"model": copy.copy(self.model), "names": tuple(self._names), "trimmed": bool(self._trimmed)}

    # ------------------------------------------------------------------ render thread
    def _claim_thread(self) -> None:
        me = threading.get_ident()
        if self._thread is None:
            self._thread = me
        elif self._thread != me:
            raise RuntimeError("SnapshotCameras renders from one thread only (its GL contexts belong to the thread "
                               "that made them): call warm_up, render and close from that thread")
        if self._closed:
            raise RuntimeError("SnapshotCameras was closed")

    def warm_up(self) -> None:
        """Make the render thread's ``MjData`` and the two GL contexts now (0.3-0.7 s on software EGL, plus one
        render of the model's reference configuration to make them), in the calling thread, which becomes the render
        thread. Idempotent."""
        self._claim_thread()
        if self._renderer is None:
            r = StateRenderer({"model": self.model, "names": self._names, "trimmed": self._trimmed})
            r.warm_up()
            self._renderer = r

    def render(self) -> tuple[np.ndarray, np.ndarray, float] | None:
        """(left, right, stamp): (H, W, 3) uint8 RGB images of the latest snapshot and its time [s]; None before the
        first snapshot. Render thread only (the first call warms up). A snapshot already rendered is not rendered
        again: the same tuple is returned (do not modify its images). Cost: 22-35 ms for two 1024 x 768 images on
        software EGL."""
        self._claim_thread()
        if self._renderer is None:
            self.warm_up()
        with self._lock:
            seq = self._seq
            if seq == 0:
                return None
            if seq == self._rendered_seq:
                return self._last
        state = self.state()
        left, right = self._renderer.render(state)
        self._last = (left, right, state["time"])
        self._rendered_seq = state["seq"]
        return self._last

    def close(self) -> None:
        """Free the GL contexts. From the render thread (or from any thread if it never rendered); later calls to
        :meth:`render` or :meth:`warm_up` raise. Idempotent."""
        if self._closed:
            return
        if self._renderer is not None:
            self._claim_thread()
            self._renderer.close()
            self._renderer = None
        self._closed = True
        self._last = None


__all__ = ["SnapshotCameras", "StateRenderer"]
