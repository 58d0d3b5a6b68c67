"""wbc.teleop: the interactive viser viewer of the simulated mobile WAM (teleop and trial replay).

:class:`TeleopApp` serves a :class:`TeleopSession` (the real-time simulation loop) on a viser page; :class:`ReplayApp`
plays a re-simulated campaign trial (:mod:`wbc.trials.replay`). The names load lazily, so that the camera process, which
imports one module of this package, does not import viser and the executive.
"""

from __future__ import annotations

from wbc.lazy_exports import lazy_exports

_LAZY = {
    "TeleopApp": "app", "TeleopSession": "session", "Frame": "session", "ReplayApp": "replay_app",
    "SceneView": "scene_view", "StereoPanel": "camera_panel", "CameraProcess": "camera_process",
    "TickClock": "tick_clock", "TickStats": "tick_clock", "open_server": "server",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)
