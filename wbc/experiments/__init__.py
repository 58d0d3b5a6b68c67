"""wbc.experiments: measurements that wire the simulator to the robot's own software and compare it with the source
system's figures. :mod:`wbc.experiments.vision` measures the stereo fiducial vision against ground truth (behind
``wbc vision``, ``examples/vision_accuracy.py`` and ``examples/calibrate_vision_realism.py``).
"""

from .vision import MAX_DISTANCE_M, MODES, VisionResult, measure_vision

__all__ = ["MAX_DISTANCE_M", "MODES", "VisionResult", "measure_vision"]
