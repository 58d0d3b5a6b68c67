"""The replay page: a re-simulated campaign trial (:class:`wbc.trials.replay.Recording`) in the teleop viewer's scene,
with a time slider, play/pause and a playback speed. The slider's callback only notes the time asked for; one playback
thread moves the scene (in one batch per frame) and, while playing, the slider."""

from __future__ import annotations

import threading
import time

from wbc.teleop.scene_view import SceneView
from wbc.teleop.server import DEFAULT_HOST, DEFAULT_PORT, Page, stop_server

SPEEDS = ("0.5x", "1x", "2x", "5x")


def replay_markdown(rec, t: float) -> str:
    """The replay's status block at robot time ``t`` [s]."""
    s = rec.stored
    start = s["start"]
    verdict = "success" if s.get("success") else f"failure: {s.get('reason')}"
    match = "yes" if rec.matches else "**NO**: " + "; ".join(rec.mismatches)
    i = rec.index_at(t)
    lines = [f"**Trial {s['trial_id']}** ({s['strategy'].upper()}, {s['controller'].upper()}, {s['vision']} vision, "
             f"seed {s['seed']}) from X {start['x_m']:.2f} m, Y {start['y_m']:.2f} m, "
             f"heading {start['heading_deg']:.0f} deg",
             f"**Recorded:** {verdict}, {s.get('attempts')} attempt(s), {s.get('sim_time_s', float('nan')):.2f} s",
             f"**Replay matches the record:** {match}",
             f"**Time:** {rec.times[i]:.2f} s &nbsp; **Task:** {rec.tasks[i] or '-'}"]
    ev = rec.events_until(t)
    if ev:
        lines.append("**Events:**\n\n" + "\n".join(f"- {e}" for e in ev))
    return "\n\n".join(lines)


class ReplayApp(Page):
    """Serves ``recording`` on ``host``:``port``; :meth:`start` starts playback's thread, :meth:`stop` ends it and
    frees the port (also a context manager). :meth:`seek` moves to a robot time (as the slider does)."""

    def __init__(self, recording, *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT) -> None:
        self.rec = recording
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._t = 0.0
        self._shown = -1
        self.playing = False
        self._open(host, port, self._build)

    @property
    def time(self) -> float:
        return self._t

    def _build(self) -> None:
        s, gui, rec = self.server, self.server.gui, self.rec
        s.scene.set_up_direction("+z")
        self.view = SceneView(s, rec.meshes)
        self.status = gui.add_markdown(replay_markdown(rec, 0.0))
        step = float(rec.times[1] - rec.times[0]) if len(rec.times) > 1 else 0.05
        self.slider = gui.add_slider("Time [s]", min=0.0, max=float(rec.times[-1]), step=round(step, 4),
                                     initial_value=0.0)
        self.slider.on_update(self._on_slider)
        self.play = gui.add_button("Play")
        self.play.on_click(lambda _e: self.toggle())
        self.speed = gui.add_dropdown("Speed", SPEEDS, initial_value="1x")
        self.show(0.0)

    def _on_slider(self, event) -> None:
        if event.client is not None:
            self.seek(float(self.slider.value))

    def seek(self, t: float) -> None:
        """Show robot time ``t`` [s] (clipped to the recording)."""
        with self._lock:
            self._t = min(max(float(t), 0.0), float(self.rec.times[-1]))
            self._shown = -1

    def toggle(self) -> None:
        """Play or pause (playing from the end starts again)."""
        with self._lock:
            if not self.playing and self._t >= self.rec.times[-1]:
                self._t = 0.0
            self.playing = not self.playing

    def show(self, t: float) -> None:
        i = self.rec.index_at(t)
        if i == self._shown:
            return
        self._shown = i
        with self.server.atomic():
            self.view.show(self.rec.poses[i])
            self.status.content = replay_markdown(self.rec, t)

    def _loop(self) -> None:
        last = time.perf_counter()
        while not self._stop.is_set():
            now = time.perf_counter()
            with self._lock:
                if self.playing:
                    self._t += (now - last) * float(self.speed.value.rstrip("x"))
                    if self._t >= self.rec.times[-1]:
                        self._t, self.playing = float(self.rec.times[-1]), False
                t, playing = self._t, self.playing
            last = now
            self.show(t)
            if playing:
                self.slider.value = round(t, 3)
                self.play.label = "Pause"
            elif self.play.label != "Play":
                self.play.label = "Play"
            self._stop.wait(1.0 / 30.0)

    def start(self) -> ReplayApp:
        self._thread = threading.Thread(target=self._loop, name="wbc-replay", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        stop_server(self.server)


__all__ = ["SPEEDS", "ReplayApp", "replay_markdown"]
