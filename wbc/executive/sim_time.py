"""Decorators and behaviours timed by the robot's (simulated) clock.

py_trees' own ``decorators.Timeout`` and ``timers.Timer`` read the wall clock, and ``BehaviourTree.tick_tock`` sleeps
on it; a tree ticked from a simulation loop must count the robot's time instead, so that a run is the same however
fast the computer is. Both take ``clock``, a callable returning the robot's time [s].
"""

from __future__ import annotations

import math
from collections.abc import Callable

import py_trees
from py_trees.common import Status

from wbc.errors import ConfigError


def _duration(duration: float) -> float:
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not (math.isfinite(duration)
                                                                                    and duration > 0):
        raise ConfigError(f"duration must be a positive number of seconds; got {duration!r}")
    return float(duration)


class SimTimeout(py_trees.decorators.Decorator):
    """FAILURE if the child is still RUNNING ``duration`` [s] of robot time after it was initialised (the child is
    stopped); otherwise the child's status. The feedback message says which timed out."""

    def __init__(self, child: py_trees.behaviour.Behaviour, duration: float, clock: Callable[[], float],
                 name: str | None = None) -> None:
        super().__init__(name=name or f"Timeout {duration:g} s", child=child)
        self.duration = _duration(duration)
        self.clock = clock
        self._t0 = 0.0

    def initialise(self) -> None:
        self._t0 = self.clock()
        self.feedback_message = ""

    def update(self) -> Status:
        if self.decorated.status == Status.RUNNING and self.clock() - self._t0 >= self.duration:
            self.decorated.stop(Status.INVALID)
            self.feedback_message = f"{self.decorated.name} timed out after {self.duration:g} s"
            return Status.FAILURE
        self.feedback_message = self.decorated.feedback_message
        return self.decorated.status


class SimWait(py_trees.behaviour.Behaviour):
    """RUNNING for ``duration`` [s] of robot time after it was initialised, then SUCCESS."""

    def __init__(self, name: str, duration: float, clock: Callable[[], float]) -> None:
        super().__init__(name=name)
        self.duration = _duration(duration)
        self.clock = clock
        self._t0 = 0.0

    def initialise(self) -> None:
        self._t0 = self.clock()

    def update(self) -> Status:
        return Status.SUCCESS if self.clock() - self._t0 >= self.duration else Status.RUNNING


__all__ = ["SimTimeout", "SimWait"]
