"""Measures of a tag's image quadrilateral (4, 2) [px]: its mean edge length and its area."""

from __future__ import annotations

import numpy as np


def quad_side_px(corners) -> float:
    """Mean edge length of a (4, 2) quadrilateral [px]: the tag's apparent size."""
    c = np.asarray(corners, dtype=np.float64)
    return float(np.mean(np.linalg.norm(c - np.roll(c, -1, axis=0), axis=1)))


def quad_area_px(corners) -> float:
    """Area of a (4, 2) quadrilateral [px^2], shoelace formula: |sum_i (x_i y_{i+1} - x_{i+1} y_i)| / 2."""
    c = np.asarray(corners, dtype=np.float64)
    x, y = c[:, 0], c[:, 1]
    xn, yn = np.concatenate([x[1:], x[:1]]), np.concatenate([y[1:], y[:1]])   # np.roll(., -1), without its overhead
    return 0.5 * abs(float(np.dot(x, yn) - np.dot(xn, y)))
