"""wbc.trials: the wiring of one run over the plant: the strategy trial (:func:`run_trial`), the force-insertion
trial (:func:`run_insertion`), the reach demo, the vision experiment and the replay of a campaign trial.

The names load lazily (they import MuJoCo, OpenCV and the executive)."""

from __future__ import annotations

from wbc.lazy_exports import lazy_exports

_LAZY = {
    "run_trial": "strategy_trial", "run_insertion": "insertion_trial", "InsertionTrialResult": "insertion_trial",
    "reach_demo": "demo", "measure_vision": "vision_experiment", "VisionResult": "vision_experiment",
    "resimulate": "replay",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)
