"""Change detection for the public settings of tasks and constraints, so that a compiled fast path can pack them
only when one changed instead of on every tick.

Every assignment to a setting (a :class:`Setting` attribute, or a validated property whose setter calls
:func:`bump`) advances one process-wide counter; a reader keeps the count it packed at and repacks when
:func:`revision` differs. Arrays changed in place are not seen: readers pass those arrays to their kernels every
tick instead of packing their values (or, like the fast path, cache the arrays themselves, which an assignment
replaces).
"""

from __future__ import annotations

from collections.abc import Callable

_COUNT = [0]


def revision() -> int:
    """The number of settings assignments so far in this process."""
    return _COUNT[0]


def bump() -> None:
    """Record that a setting changed (validated property setters call this)."""
    _COUNT[0] += 1


class Setting:
    """A public, validated setting: ``validate(name, value)`` returns the value to store (or raises
    :class:`wbc.ConfigError`); every assignment advances :func:`revision`. Stored in the instance as ``_<name>``."""

    def __init__(self, validate: Callable[[str, object], object], doc: str = "") -> None:
        self.validate = validate
        self.__doc__ = doc

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = f"{owner.__name__}.{name}"
        self.slot = "_" + name

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        return obj.__dict__[self.slot]

    def __set__(self, obj, value) -> None:
        obj.__dict__[self.slot] = self.validate(self.name, value)
        _COUNT[0] += 1
