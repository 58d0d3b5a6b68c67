"""Validation of user input at construction: numbers, integers and vectors checked once, here, with messages that
name what is valid. Each check returns the value in its canonical type or raises a :class:`wbc.WbcError` subclass
(:class:`wbc.ConfigError` unless the caller names another)."""

from __future__ import annotations

import math

import numpy as np

from wbc.errors import ConfigError, WbcError


def positive(name: str, value: float, allow_zero: bool = False) -> float:
    """``value`` as a finite positive (or, with ``allow_zero``, non-negative) float, or :class:`ConfigError`."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number; got {value!r}") from None
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        raise ConfigError(f"{name} must be a finite {'non-negative' if allow_zero else 'positive'} number; "
                          f"got {value!r}")
    return v


def nonnegative(name: str, value: float) -> float:
    """``value`` as a finite non-negative float, or :class:`ConfigError`."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a finite non-negative number; got {value!r}") from None
    if not (math.isfinite(value) and value >= 0.0):
        raise ConfigError(f"{name} must be a finite non-negative number; got {value}")
    return value


def finite(name: str, value, error: type[WbcError] = ConfigError) -> float:
    """``value`` as a finite float (a bool is refused), or ``error``."""
    if isinstance(value, bool):
        raise error(f"{name} must be a finite number; got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise error(f"{name} must be a finite number; got {value!r}") from None
    if not math.isfinite(v):
        raise error(f"{name} must be a finite number; got {value!r}")
    return v


def positive_int(name: str, value) -> int:
    """``value`` as an int >= 1 (a bool or a float is refused), or :class:`ConfigError`."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ConfigError(f"{name} must be a positive integer; got {value!r}")
    return int(value)


def finite_vector(name: str, value, size: int, error: type[WbcError] = ConfigError) -> np.ndarray:
    """``value`` as a new (size,) float array of finite numbers, or ``error``."""
    try:
        v = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name} must be {size} finite numbers; got {value!r}") from None
    if v.shape != (size,) or not np.all(np.isfinite(v)):
        raise error(f"{name} must be {size} finite numbers; got {value!r}")
    return v


def cost_vector(name: str, value: float | np.ndarray, size: int) -> np.ndarray:
    """A (size,) non-negative finite cost vector from a scalar or a vector, or :class:`ConfigError`."""
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (size,)).copy() if np.ndim(value) == 0 else \
            np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a non-negative finite scalar or a vector of length {size}; "
                          f"got {value!r}") from None
    if arr.shape != (size,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ConfigError(f"{name} must be a non-negative finite scalar or a vector of length {size}; got {value!r}")
    return arr
