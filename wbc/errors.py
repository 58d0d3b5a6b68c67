"""The package's exceptions (one root, :class:`WbcError`, and a subclass per kind of failure) and its warning
(:class:`ModelWarning`)."""

from __future__ import annotations

from typing import Any


class WbcError(Exception):
    """Root of every error this package raises on purpose."""


class ModelError(WbcError):
    """A robot description, frame name, joint name or base kind is not usable."""


class ConfigError(WbcError):
    """A controller, task or constraint was given an invalid parameter."""


class TargetError(WbcError):
    """A target (pose, twist, configuration) is malformed or not finite."""


class ConstraintSpecError(WbcError):
    """A constrained-move constraint specification is invalid."""


class PortInUseError(ConfigError):
    """A viewer's network port is taken by another program (names the port and how to choose another)."""


class ClusterUnreachableError(ConfigError):
    """A Ray cluster named by an address (``--address``) cannot be reached or joined; names the address and why."""


class ModelWarning(UserWarning):
    """A robot description was loaded with a stated assumption (a default limit, say) in place of a missing value."""


class SolverError(WbcError):
    """A QP solve failed or was infeasible; carries the problem that failed (``.problem``) and the status."""

    def __init__(self, message: str, problem: Any = None, status: str = "failed") -> None:
        super().__init__(message)
        self.problem = problem
        self.status = status


def unknown_name(kind: str, name: str, valid: list[str] | tuple[str, ...]) -> ModelError:
    """A :class:`ModelError` for an unknown ``kind`` called ``name`` that lists the valid names."""
    return ModelError(f"unknown {kind} {name!r}; valid {kind}s: {', '.join(sorted(valid))}")
