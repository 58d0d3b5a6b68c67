"""Names a package loads from its submodules on first use (so that importing the package stays light)."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Iterable


def lazy_exports(package: str, names: dict[str, str],
                 exported: Iterable[str]) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The module-level ``__getattr__`` and ``__dir__`` of ``package``: ``names`` maps each lazy name to the
    submodule that defines it; the first access imports it and keeps the value in the package's namespace."""
    listed = sorted(exported)

    def __getattr__(name: str) -> object:
        module = names.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f".{module}", package), name)
        vars(sys.modules[package])[name] = value
        return value

    def __dir__() -> list[str]:
        return listed

    return __getattr__, __dir__
