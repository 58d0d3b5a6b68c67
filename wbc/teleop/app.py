"""The teleop page: a viser server over a :class:`~wbc.teleop.session.TeleopSession`.

Three threads of ours, besides viser's own (its event loop and the callback pool):

* the **simulation loop** (:meth:`TeleopSession.run`), real time at 500 Hz; GUI callbacks only queue requests to it;
* the **view** thread, at the session's publish rate (30 Hz): takes the latest :class:`~wbc.teleop.session.Frame`
  and sends the bodies' poses and the readouts to every browser in one batch (``server.atomic()``);
* the **camera** thread, at the camera rate (2 Hz): sends the last snapshot of the stereo pair's state
  (:meth:`wbc.sim.SnapshotCameras.state`) to a child process that renders it, finds the tags with the robot's
  detector and draws them (:class:`~wbc.teleop.camera_process.CameraProcess`, so that the drawing never holds up the
  500 Hz loop), and shows the two images it sends back.

Every browser sees the same page: the scene and the GUI are the server's, not a client's, so a second browser shows
the same state and a browser closed mid-run changes nothing but the client count.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from wbc.executive import STRATEGIES
from wbc.teleop.camera_process import CameraProcess
from wbc.teleop.scene_view import SceneView
from wbc.teleop.server import DEFAULT_HOST, DEFAULT_PORT, Page, stop_server
from wbc.teleop.session import TeleopSession, wxyz_of

NUDGE_STEP = 0.05          # [m] per nudge button press
#: display precision of the readouts (viser rounds a number to its step)
_STEPS = {"manipulability": 1e-5, "solve_us": 0.1, "tick_hz": 0.1, "late_p99_ms": 0.01}
_NUDGES = ("x-", "x+", "y-", "y+", "z-", "z+")


def status_markdown(frame) -> str:
    """The page's status block for ``frame``."""
    lines = [f"**Mode:** {frame.mode} &nbsp; **Robot time:** {frame.t:.1f} s"]
    lines.append(f"**Task:** {frame.task or '-'}")
    lines.append(f"**Result:** {frame.result or '-'}")
    lines.append(f"**Notice:** {frame.message}")
    return "\n\n".join(lines)


class TeleopApp(Page):
    """The page and its threads over ``session`` (built here when None, from ``session_kwargs``), served on
    ``host``:``port`` (:func:`~wbc.teleop.server.open_server`: a taken port is an error, never another port).
    :meth:`start` starts the threads, :meth:`stop` ends them and frees the port; also a context manager."""

    def __init__(self, session: TeleopSession | None = None, *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 **session_kwargs) -> None:
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []

        def build() -> None:
            self.session = session if session is not None else TeleopSession(**session_kwargs)
            self._build()

        self._open(host, port, build)

    # ------------------------------------------------------------------ page
    def _build(self) -> None:
        from wbc.sim import GroundTruth

        s, gui, session = self.server, self.server.gui, self.session
        s.scene.set_up_direction("+z")
        self.view = SceneView(s, session.meshes)
        f = session.frame
        frame_camera(s, GroundTruth(session.plant).base_pose(), session.scene.hole_pose("target")[:3, 3])
        self.gizmo = s.scene.add_transform_controls("/target", scale=0.2, position=tuple(f.target[:3, 3]),
                                                    wxyz=tuple(wxyz_of(f.target)))
        self.gizmo.on_update(self._on_gizmo)
        self.status = gui.add_markdown(status_markdown(f))
        with gui.add_folder("Teleop"):
            self.controller = gui.add_dropdown("Controller", ("QP", "RMRC"), initial_value=session.controller.upper())
            self.controller.on_update(self._on_controller)
            self.lock = gui.add_checkbox("Lock base", initial_value=session.base_locked)
            self.lock.on_update(self._on_lock)
            self.target = gui.add_vector3("Target [m]", initial_value=tuple(float(v) for v in f.target[:3, 3]),
                                          step=0.01)
            self.target.on_update(self._on_target)
            self.nudge = gui.add_button_group(f"Nudge {100 * NUDGE_STEP:.0f} cm", _NUDGES)
            self.nudge.on_click(self._on_nudge)
        with gui.add_folder("Strategies"):
            self.buttons = {}
            for name in STRATEGIES:
                b = gui.add_button(name.upper())
                b.on_click(lambda _e, n=name: self.session.request_strategy(n))
                self.buttons[name] = b
            gui.add_button("Stop").on_click(lambda _e: self.session.request_stop())
            gui.add_button("Reset").on_click(lambda _e: self.session.request_reset())
        with gui.add_folder("Readouts"):
            ro = {}
            for key, label in (("manipulability", "Manipulability (arm)"), ("joint_margin_deg", "Joint margin [deg]"),
                               ("force_n", "EE force [N]"), ("solve_us", "Controller tick [us]"),
                               ("tick_hz", "Loop rate [Hz]"), ("late_p99_ms", "Loop late p99 [ms]")):
                ro[key] = gui.add_number(label, initial_value=0.0, step=_STEPS.get(key, 0.01), disabled=True)
            ro["joint_margin_joint"] = gui.add_text("Closest limit", initial_value="-", disabled=True)
            ro["solver_status"] = gui.add_text("Solver", initial_value="-", disabled=True)
            self.readout = ro
        self.labels: dict[int, str] = {}
        if session.cameras is not None:
            from wbc.sim import BOARD_TAG, WRIST_TAG

            self.labels = {BOARD_TAG.tag_id: "board", WRIST_TAG.tag_id: "wrist"}
            blank = np.zeros((384, 512, 3), dtype=np.uint8)
            with gui.add_folder("Cameras"):
                self.images = (gui.add_image(blank, label="left"), gui.add_image(blank, label="right"))
                self.seen = gui.add_text("Tags seen", initial_value="-", disabled=True)
        self._shown_version = f.target_version

    # ------------------------------------------------------------------ callbacks (viser's pool: queue only)
    def _on_gizmo(self, _event) -> None:
        self.session.request_target(np.array(self.gizmo.position), np.array(self.gizmo.wxyz), source="gizmo")

    def _on_target(self, event) -> None:
        if event.client is not None:                 # not our own echo of the session's target
            self.session.request_target(np.array(self.target.value, dtype=float))

    def _on_nudge(self, _event) -> None:
        v = self.nudge.value
        self.session.request_nudge(v[0], NUDGE_STEP if v[1] == "+" else -NUDGE_STEP)

    def _on_controller(self, event) -> None:
        if event.client is not None:
            self.session.request_controller(self.controller.value.lower())

    def _on_lock(self, event) -> None:
        if event.client is not None:
            self.session.request_base_lock(self.lock.value)

    # ------------------------------------------------------------------ threads
    def start(self) -> TeleopApp:
        """Start the camera process (waiting until it is ready, so that its start-up does not fall in the loop's
        run), then the simulation, view and camera threads."""
        self._camera_proc = None
        self._camera_error = ""
        if self.session.cameras is not None:
            try:
                self._camera_proc = CameraProcess(self.session.cameras.renderer_spec(), tuple(self.labels),
                                                  labels=self.labels)
            except Exception as exc:              # no GL in the child, say: the page says so, the rest runs
                self._camera_error = f"no camera images: {exc}"
                self.seen.value = self._camera_error
        targets = [("wbc-sim", lambda: self.session.run(self._stop)), ("wbc-view", self._view_loop)]
        if self._camera_proc is not None:
            targets.append(("wbc-cameras", self._camera_loop))
        for name, fn in targets:
            t = threading.Thread(target=fn, name=name, daemon=True)
            t.start()
            self._threads.append(t)
        return self

    def _view_loop(self) -> None:
        last = -1
        period = self.session.publish_period
        while not self._stop.is_set():
            f = self.session.frame
            if f is not None and f.serial != last:
                last = f.serial
                self.show(f)
            self._stop.wait(period)

    def show(self, f) -> None:
        """Send frame ``f`` to the browsers (one batch)."""
        r, ro = f.readouts, self.readout
        with self.server.atomic():
            self.view.show(f.poses)
            self.status.content = status_markdown(f)
            ro["manipulability"].value = round(r["manipulability"], 5)
            ro["joint_margin_deg"].value = round(r["joint_margin_deg"], 2)
            ro["force_n"].value = round(r["force_n"], 2)
            ro["solve_us"].value = round(r["solve_us"], 1)
            ro["tick_hz"].value = round(f.tick.rate_hz, 1)
            ro["late_p99_ms"].value = round(f.tick.late_p99_ms, 3)
            ro["joint_margin_joint"].value = r["joint_margin_joint"]
            ro["solver_status"].value = f"{r['controller']}: {r['solver_status']}"
            self.gizmo.visible = f.mode != "strategy"
            if f.target_version != self._shown_version:
                self._shown_version = f.target_version
                p = tuple(float(v) for v in f.target[:3, 3])
                self.target.value = p
                if f.target_echo:
                    self.gizmo.position = p
                    self.gizmo.wxyz = tuple(float(v) for v in wxyz_of(f.target))

    def _camera_loop(self) -> None:
        cams, proc = self.session.cameras, self._camera_proc
        last = -1
        try:
            while not self._stop.is_set():
                t0 = time.perf_counter()
                state = cams.state()
                if state is not None and state["seq"] != last:
                    last = state["seq"]
                    proc.request(state)
                    la, ra, seen, _stamp, _ms = proc.result()
                    with self.server.atomic():
                        self.images[0].image = la
                        self.images[1].image = ra
                        self.seen.value = seen_text(seen, self.labels)
                self._stop.wait(max(0.0, self.session.camera_period - (time.perf_counter() - t0)))
        except Exception as exc:
            self.seen.value = f"camera images stopped: {exc}"
        finally:
            proc.close()

    def stop(self) -> None:
        """Stop the threads, the server and the session's plant."""
        self._stop.set()
        for t in self._threads:
            t.join(timeout=10.0)
        self._threads.clear()
        stop_server(self.server)
        self.session.close()


def frame_camera(server, base_pose, hole: np.ndarray) -> None:
    """Point the browsers' initial view at the robot and the board: from behind the robot's right, above."""
    base = np.array([base_pose[0], base_pose[1], 0.6])
    mid = 0.5 * (base + np.array([hole[0], hole[1], 0.6]))
    d = base - mid
    d = d / max(np.linalg.norm(d), 1e-9)
    side = np.array([-d[1], d[0], 0.0])
    server.initial_camera.position = tuple(float(v) for v in mid + 2.6 * d - 1.6 * side + np.array([0, 0, 1.4]))
    server.initial_camera.look_at = tuple(float(v) for v in mid)


def seen_text(seen, labels: dict | None = None) -> str:
    """"left: board, wrist | right: board" from the panel's detections ((left ids, right ids)) and tag labels."""
    labels = labels or {}
    parts = []
    for cam, ids in zip(("left", "right"), seen, strict=True):
        parts.append(f"{cam}: {', '.join(labels.get(i, f'id {i}') for i in ids) or 'none'}")
    return " | ".join(parts)


__all__ = ["NUDGE_STEP", "TeleopApp", "seen_text", "status_markdown"]
