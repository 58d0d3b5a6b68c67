"""Change detection for the public settings of tasks and constraints, so that a compiled fast path can pack them
only when one changed instead of on every tick.

:class:`Settings` counts every assignment to a public attribute (a name without a leading underscore, other than
the per-tick values a class lists in ``_per_tick``) of any instance in one process-wide counter; a reader keeps the
count it packed at and repacks when :func:`revision` differs. Arrays changed in place are not seen: readers pass
those arrays to their kernels every tick instead of packing them.
"""

from __future__ import annotations

_COUNT = [0]


def revision() -> int:
    """The number of settings assignments so far in this process."""
    return _COUNT[0]


class Settings:
    """Mixin: assignments to public attributes advance :func:`revision` (see the module docstring)."""

    #: public attributes rewritten every tick (targets, references, outputs), which do not count as settings
    _per_tick: frozenset[str] = frozenset()

    def __setattr__(self, name: str, value) -> None:
        if name[0] != "_" and name not in self._per_tick:
            _COUNT[0] += 1
        object.__setattr__(self, name, value)
