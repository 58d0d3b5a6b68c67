"""Projection mode of the stereo vision: the tags' true corners through the camera model, then what the detector
would have made of them, for campaigns that cannot afford rendering (the cost of both modes:
examples/results/benchmark_vision.md).

:class:`TagProjector` projects each tag's four black-square corners into the left and right cameras of a
:class:`~wbc.sim.cameras.StereoCameraModel` (OpenCV pinhole, no distortion), decides whether each camera sees the tag
(in front of it, facing it, every corner inside the image by a margin, then a detection draw) and moves the corners
by a noise model, :class:`ProjectionNoise`, fitted to the rendered mode by ``examples/fit_projection_noise.py``
(rendered, degraded images through :class:`wbc.perception.TagDetector`). Its output feeds
:meth:`wbc.perception.StereoTagPipeline.process_corners` as detected corners would.

The noise model, in a tag's image quadrilateral (corners c_0..c_3 = TL, TR, BR, BL):

* **Axes and widths.** Axis a runs along the top and bottom edges, a = (c_1 - c_0) + (c_2 - c_3) normalised; axis
  b along the left and right edges, b = (c_3 - c_0) + (c_2 - c_1) normalised. The width along a is
  w_a = (|c_1 - c_0| + |c_2 - c_3|) / 2 [px], along b w_b likewise. A corner's error is written e_k = alpha_k a +
  beta_k b: what moves a corner along a is the position of the edges across a (left and right), which is set by the
  tag's extent along a. Face-on, w_a = w_b = sqrt(quad area).
* **Detection**: each camera independently sees the tag with probability p(w_n) q(w_w / w_n), w_n = min(w_a, w_b)
  the narrow width, w_w the wide one: the narrow width is what loses a small tag (a tag turned 50 deg is lost near
  the narrow width at which a face-on one is, not at the same area), and q (1 face-on) what a strong turn costs on
  top of that, even to a large tag.
* **Noise** per axis (w = that axis's width, r = the other axis's width / w): the four corners share a shift of
  standard deviation sigma_centre(w) g_centre(r) (the quadrilateral's centre: what stereo depth sees) and each has
  its own part, chosen so that each corner's total standard deviation is sigma(w) g(r) [px]; so
  alpha_k = s_c z_0 + s_n (z_k - mean z), s_n^2 = (4/3) (sigma^2 - sigma_centre^2), z standard normal.
* **Bias**: the detector's corners are off by a repeatable pattern that depends on the tag's code (the data cells
  next to the border pull the edge fits), so each tag id fitted has its own table of (alpha_k, beta_k) means against
  w_a and w_b; ids without one have no bias.

All tables are piecewise linear in the width [px] (clamped at the ends) over shared nodes, fitted per tag id where
the fit had data, with a pooled default for the other ids; the aspect factors g are piecewise linear in r.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from wbc.sim.paths import ASSETS_DIR
from wbc.sim.tag_projection_kernels import (
    _BIAS,
    _P,
    _SIG,
    _SIGC,
    RIGID_TOL,
    all_rigid,
    draw_kernel,
    project_kernel,
)
from wbc.sim.tags import tag_corners

from wbc.errors import ConfigError
from wbc.geometry.validation import nonnegative, positive

#: where :meth:`ProjectionNoise.load` reads the fitted model by default
DEFAULT_NOISE_PATH = ASSETS_DIR / "projection_noise.json"
#: the ``format`` field a noise file must carry
NOISE_FORMAT = "wbc.sim.tag_projection/1"
#: a corner closer than this to the image border [px] is out of view: OpenCV's ArucoDetector rejects a candidate
#: within ``minDistanceToBorder`` = 3 px of the border (its default)
DEFAULT_MARGIN_PX = 3.0


def quad_axes(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The noise model's axes of (..., 4, 2) quadrilaterals (TL, TR, BR, BL) [px]: unit vectors a (along the top and
    bottom edges) and b (along the left and right edges), each (..., 2), and the widths w_a, w_b (...,) [px], the
    mean lengths of those edge pairs."""
    c = np.asarray(corners, dtype=np.float64)
    top, bottom = c[..., 1, :] - c[..., 0, :], c[..., 2, :] - c[..., 3, :]
    left, right = c[..., 3, :] - c[..., 0, :], c[..., 2, :] - c[..., 1, :]
    a, b = top + bottom, left + right
    e = np.stack([a, b, top, bottom, left, right])
    length = np.sqrt(e[..., 0] ** 2 + e[..., 1] ** 2)                  # (6, ...)
    return (a / length[0][..., None], b / length[1][..., None], 0.5 * (length[2] + length[3]),
            0.5 * (length[4] + length[5]))


def _interp_rows(nodes: np.ndarray, table: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Rows of ``table`` (n, k) piecewise-linearly interpolated at ``x`` (m,) over ``nodes`` (n,), clamped at the
    ends -> (m, k)."""
    i, f = _weights(nodes, x)
    return table[i] * (1.0 - f)[:, None] + table[i + 1] * f[:, None] if nodes.size > 1 else table[i]


def _weights(nodes: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interval index i (same shape as ``x``) and weight f in [0, 1] of the piecewise-linear interpolation over
    ``nodes`` (clamped at the ends): value = y[i] (1 - f) + y[i + 1] f. One node: i = 0, f = 0."""
    if nodes.size == 1:
        return np.zeros(np.shape(x), dtype=np.intp), np.zeros(np.shape(x))
    xc = np.minimum(np.maximum(x, nodes[0]), nodes[-1])
    i = np.minimum(np.searchsorted(nodes, xc, side="right") - 1, nodes.size - 2)
    lo = nodes[i]
    return i, (xc - lo) / (nodes[i + 1] - lo)


def _segments(table: np.ndarray) -> np.ndarray:
    """(..., n, 2k) of a (..., n, k) table over n nodes: each node's values and the slope to the next node's
    (0 at the last), so that value(i, f) = seg[i, :k] + seg[i, k:] f with (i, f) from :func:`_weights`."""
    slope = np.zeros_like(table)
    slope[..., :-1, :] = np.diff(table, axis=-2)
    return np.concatenate([table, slope], axis=-1)


# ---------------------------------------------------------------------------------------------------- the model
def _floats(value: Any, name: str, where: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: {name} must be a list of numbers; got {value!r}") from None
    if not out or not all(math.isfinite(v) for v in out):
        raise ConfigError(f"{where}: {name} must be a non-empty list of finite numbers; got {value!r}")
    return out


def _nodes(value: Any, name: str, where: str) -> tuple[float, ...]:
    out = _floats(value, name, where)
    if any(v <= 0.0 for v in out) or any(b <= a for a, b in zip(out, out[1:], strict=False)):
        raise ConfigError(f"{where}: {name} must be positive and strictly increasing; got {list(out)}")
    return out


def _column(value: Any, name: str, where: str, n: int, lo: float, hi: float) -> tuple[float, ...]:
    out = _floats(value, name, where)
    if len(out) != n:
        raise ConfigError(f"{where}: {name} must have one value per node ({n}); got {len(out)}")
    if any(v < lo or v > hi for v in out):
        raise ConfigError(f"{where}: {name} must lie in [{lo:g}, {hi:g}]; got {list(out)}")
    return out


@dataclass(frozen=True)
class TagNoise:
    """The tables of one tag id (or the pooled default), one value per node of :attr:`ProjectionNoise.size_px`:
    ``sigma_px`` each corner's noise standard deviation per axis [px], ``sigma_centre_px`` that of the mean of the
    four corners' noise (the quadrilateral's shift) [px], ``p_detect`` the per-camera detection probability [-],
    ``bias_px`` (nodes, 4, 2) the mean corner error (alpha_k, beta_k) along the axes a and b [px] (all zero for the
    default)."""

    sigma_px: tuple[float, ...]
    sigma_centre_px: tuple[float, ...]
    p_detect: tuple[float, ...]
    bias_px: tuple[tuple[tuple[float, float], ...], ...]

    @classmethod
    def from_dict(cls, d: Mapping, n: int, where: str) -> TagNoise:
        """The tables from their JSON object (``bias_px`` optional: zeros) for ``n`` nodes; :class:`ConfigError`
        naming ``where`` and what is wrong."""
        if not isinstance(d, Mapping):
            raise ConfigError(f"{where} must be an object with sigma_px, sigma_centre_px, p_detect; got {d!r}")
        missing = [k for k in ("sigma_px", "sigma_centre_px", "p_detect") if k not in d]
        if missing:
            raise ConfigError(f"{where} lacks {', '.join(missing)}")
        sigma = _column(d["sigma_px"], "sigma_px", where, n, 0.0, math.inf)
        centre = _column(d["sigma_centre_px"], "sigma_centre_px", where, n, 0.0, math.inf)
        if any(c > s * (1.0 + 1e-9) for c, s in zip(centre, sigma, strict=True)):
            raise ConfigError(f"{where}: sigma_centre_px cannot exceed sigma_px (the mean of four corners' noise "
                              f"is at most as large as each's); got {list(centre)} and {list(sigma)}")
        p = _column(d["p_detect"], "p_detect", where, n, 0.0, 1.0)
        raw = d.get("bias_px")
        if raw is None:
            bias = np.zeros((n, 4, 2))
        else:
            try:
                bias = np.array(raw, dtype=np.float64)
            except (TypeError, ValueError):
                raise ConfigError(f"{where}: bias_px must be a (nodes, 4, 2) array of numbers [px]") from None
            if bias.shape != (n, 4, 2) or not np.all(np.isfinite(bias)):
                raise ConfigError(f"{where}: bias_px must be a finite ({n}, 4, 2) array [px]; got shape {bias.shape}")
        return cls(sigma, centre, p, tuple(tuple(tuple(c) for c in row) for row in bias.tolist()))

    def packed(self) -> np.ndarray:
        """(nodes, 11) columns p, sigma, sigma_centre, then the 8 bias values (corner-major, alpha then beta)."""
        bias = np.asarray(self.bias_px, dtype=np.float64).reshape(len(self.p_detect), 8)
        return np.column_stack([self.p_detect, self.sigma_px, self.sigma_centre_px, bias])


@dataclass(frozen=True)
class ProjectionNoise:
    """The fitted noise and dropout model of the projection mode (see the module docstring for its form).

    ``size_px``: nodes of the width w [px] (strictly increasing); ``sigma_px``, ``sigma_centre_px``, ``p_detect``:
    the pooled default tables (:class:`TagNoise` without bias) used for tag ids not in ``tags``; ``tags``: {tag id:
    :class:`TagNoise`}; ``aspect``: nodes of the aspect ratio r [-] with ``aspect_sigma`` and ``aspect_centre``, the
    factors g(r) and g_centre(r) on sigma and sigma_centre [-], and ``aspect_detect``, q(r) on p_detect (read at
    r = wide / narrow width >= 1) [-]; ``meta``: how the fit was made (degradation,
    refinement, frames, ...). Load one with :meth:`load`; :meth:`exact` is the model without noise or dropout.
    """

    size_px: tuple[float, ...]
    sigma_px: tuple[float, ...]
    sigma_centre_px: tuple[float, ...]
    p_detect: tuple[float, ...]
    tags: Mapping[int, TagNoise] = field(default_factory=dict)
    aspect: tuple[float, ...] = (1.0,)
    aspect_sigma: tuple[float, ...] = (1.0,)
    aspect_centre: tuple[float, ...] = (1.0,)
    aspect_detect: tuple[float, ...] = (1.0,)
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        where = "ProjectionNoise"
        n = len(_nodes(self.size_px, "size_px", where))
        default = TagNoise.from_dict({"sigma_px": self.sigma_px, "sigma_centre_px": self.sigma_centre_px,
                                      "p_detect": self.p_detect}, n, where)
        tags = {}
        for tag_id, t in dict(self.tags).items():
            if not isinstance(t, TagNoise):
                raise ConfigError(f"{where}: tags[{tag_id!r}] must be a TagNoise; got {type(t).__name__}")
            TagNoise.from_dict({"sigma_px": t.sigma_px, "sigma_centre_px": t.sigma_centre_px,
                                "p_detect": t.p_detect, "bias_px": t.bias_px}, n, f"{where}: tag {tag_id}")
            tags[int(tag_id)] = t
        na = len(_nodes(self.aspect, "aspect", where))
        object.__setattr__(self, "size_px", tuple(float(v) for v in self.size_px))
        object.__setattr__(self, "sigma_px", default.sigma_px)
        object.__setattr__(self, "sigma_centre_px", default.sigma_centre_px)
        object.__setattr__(self, "p_detect", default.p_detect)
        object.__setattr__(self, "aspect", tuple(float(v) for v in self.aspect))
        object.__setattr__(self, "aspect_sigma", _column(self.aspect_sigma, "aspect_sigma", where, na, 0.0, math.inf))
        object.__setattr__(self, "aspect_centre",
                           _column(self.aspect_centre, "aspect_centre", where, na, 0.0, math.inf))
        if len(self.aspect_detect) == 1 and na > 1:
            object.__setattr__(self, "aspect_detect", tuple(self.aspect_detect) * na)
        object.__setattr__(self, "aspect_detect", _column(self.aspect_detect, "aspect_detect", where, na, 0.0, 1.0))
        object.__setattr__(self, "tags", MappingProxyType(tags))
        object.__setattr__(self, "meta", MappingProxyType(dict(self.meta)))
        # packed tables for the projector's hot path
        object.__setattr__(self, "_nodes", np.array(self.size_px))
        object.__setattr__(self, "_default", default.packed())
        object.__setattr__(self, "_packed", {i: t.packed() for i, t in tags.items()})
        # all tables stacked, the default first, as segments: (1 + tags, nodes, 22), and each tag id's index into it
        object.__setattr__(self, "_stack", _segments(np.stack([self._default, *self._packed.values()])))
        object.__setattr__(self, "_index", {i: k + 1 for k, i in enumerate(self._packed)})
        object.__setattr__(self, "_aspect_nodes", np.array(self.aspect))
        object.__setattr__(self, "_aspect", np.column_stack([self.aspect_sigma, self.aspect_centre,
                                                             self.aspect_detect]))
        object.__setattr__(self, "_aspect_seg", _segments(self._aspect))

    # ------------------------------------------------------------------ construction
    @classmethod
    def exact(cls) -> ProjectionNoise:
        """No noise, no bias, every tag in view detected: the projection of the true corners."""
        return cls(size_px=(1.0,), sigma_px=(0.0,), sigma_centre_px=(0.0,), p_detect=(1.0,),
                   meta={"source": "exact"})

    @classmethod
    def from_dict(cls, d: Mapping, where: str = "projection noise") -> ProjectionNoise:
        """The model from its JSON object (the format :meth:`to_dict` writes); :class:`ConfigError` naming what is
        missing or invalid."""
        if not isinstance(d, Mapping):
            raise ConfigError(f"{where} must be a JSON object; got {type(d).__name__}")
        if d.get("format") != NOISE_FORMAT:
            raise ConfigError(f"{where}: format must be {NOISE_FORMAT!r}; got {d.get('format')!r}")
        for key in ("size_px", "default"):
            if key not in d:
                raise ConfigError(f"{where} lacks {key!r}")
        n = len(_nodes(d["size_px"], "size_px", where))
        default = TagNoise.from_dict(d["default"], n, f"{where}: default")
        raw_tags = d.get("tags", {})
        if not isinstance(raw_tags, Mapping):
            raise ConfigError(f"{where}: tags must be an object {{tag id: tables}}; got {raw_tags!r}")
        tags = {}
        for key, t in raw_tags.items():
            try:
                tag_id = int(key)
            except (TypeError, ValueError):
                raise ConfigError(f"{where}: tags keys must be tag ids; got {key!r}") from None
            tags[tag_id] = TagNoise.from_dict(t, n, f"{where}: tag {tag_id}")
        asp = d.get("aspect", {"nodes": [1.0], "sigma": [1.0], "centre": [1.0], "detect": [1.0]})
        if not isinstance(asp, Mapping) or not {"nodes", "sigma", "centre"} <= set(asp):
            raise ConfigError(f"{where}: aspect must be an object with nodes, sigma, centre; got {asp!r}")
        meta = {k: v for k, v in d.items() if k not in ("format", "size_px", "default", "tags", "aspect")}
        return cls(size_px=tuple(d["size_px"]), sigma_px=default.sigma_px, sigma_centre_px=default.sigma_centre_px,
                   p_detect=default.p_detect, tags=tags, aspect=_nodes(asp["nodes"], "aspect.nodes", where),
                   aspect_sigma=tuple(asp["sigma"]), aspect_centre=tuple(asp["centre"]),
                   aspect_detect=tuple(asp.get("detect", (1.0,))), meta=meta)

    @classmethod
    def load(cls, path: str | os.PathLike | None = None) -> ProjectionNoise:
        """Read a model written by ``examples/fit_projection_noise.py`` (default: :data:`DEFAULT_NOISE_PATH`,
        ``sim/assets/projection_noise.json``). :class:`ConfigError` if the file is missing, not JSON, or invalid."""
        p = pathlib.Path(DEFAULT_NOISE_PATH if path is None else path)
        try:
            text = p.read_text()
        except OSError as e:
            raise ConfigError(f"cannot read the projection noise model {str(p)!r}: {e.strerror or e}; write one "
                              "with examples/fit_projection_noise.py") from None
        try:
            d = json.loads(text)
        except json.JSONDecodeError as e:
            raise ConfigError(f"projection noise model {str(p)!r} is not valid JSON: {e}") from None
        return cls.from_dict(d, where=f"projection noise model {str(p)!r}")

    def to_dict(self) -> dict:
        """The JSON object :meth:`from_dict` reads (``meta`` entries at the top level)."""
        def tables(t: TagNoise, bias: bool) -> dict:
            out = {"sigma_px": list(t.sigma_px), "sigma_centre_px": list(t.sigma_centre_px),
                   "p_detect": list(t.p_detect)}
            if bias:
                out["bias_px"] = [[list(c) for c in row] for row in t.bias_px]
            return out

        zero = tuple(((0.0, 0.0),) * 4 for _ in self.size_px)
        return {"format": NOISE_FORMAT, **dict(self.meta), "size_px": list(self.size_px),
                "default": tables(TagNoise(self.sigma_px, self.sigma_centre_px, self.p_detect, zero), False),
                "tags": {str(i): tables(t, True) for i, t in sorted(self.tags.items())},
                "aspect": {"nodes": list(self.aspect), "sigma": list(self.aspect_sigma),
                           "centre": list(self.aspect_centre), "detect": list(self.aspect_detect)}}

    # ------------------------------------------------------------------ evaluation
    def _table(self, tag_id: int | None) -> np.ndarray:
        return self._packed.get(tag_id, self._default) if tag_id is not None else self._default

    def _at(self, s, tag_id: int | None, column: slice | int) -> np.ndarray:
        x = np.atleast_1d(np.asarray(s, dtype=np.float64)).ravel()
        return _interp_rows(self._nodes, self._table(tag_id), x)[:, column]

    def sigma(self, s, tag_id: int | None = None) -> np.ndarray | float:
        """Each corner's noise standard deviation per axis [px] at width(s) ``s`` [px], face-on (aspect 1), for
        ``tag_id`` (None or an id without tables: the pooled default); piecewise linear, clamped."""
        return _scalar(self._at(s, tag_id, _SIG), s)

    def sigma_centre(self, s, tag_id: int | None = None) -> np.ndarray | float:
        """Standard deviation of the four corners' mean noise per axis [px] at width(s) ``s`` [px] (as
        :meth:`sigma`)."""
        return _scalar(self._at(s, tag_id, _SIGC), s)

    def p(self, s, tag_id: int | None = None, aspect=1.0) -> np.ndarray | float:
        """Probability [-] that one camera detects the tag when its narrow width is ``s`` [px] and its wide width
        ``aspect`` times that (1: face-on; values below 1 count as 1): p(s) q(aspect), tables as for :meth:`sigma`."""
        r = np.maximum(np.broadcast_to(np.asarray(aspect, dtype=np.float64), np.shape(s)), 1.0).ravel()
        q = _interp_rows(self._aspect_nodes, self._aspect, np.atleast_1d(r))[:, 2]
        return _scalar(self._at(s, tag_id, _P) * q, s)

    def bias(self, w_a: float, w_b: float, tag_id: int | None = None) -> np.ndarray:
        """(4, 2) mean corner errors (alpha_k along a at width ``w_a``, beta_k along b at ``w_b``) [px] of
        ``tag_id`` (zeros for an id without tables)."""
        rows = _interp_rows(self._nodes, self._table(tag_id), np.array([float(w_a), float(w_b)]))
        b = rows[:, _BIAS:].reshape(2, 4, 2)
        return np.column_stack([b[0, :, 0], b[1, :, 1]])

    def aspect_factors(self, r) -> tuple[np.ndarray | float, np.ndarray | float]:
        """(g(r), g_centre(r)) [-]: the factors on sigma and sigma_centre at aspect ratio(s) ``r`` [-]."""
        x = np.atleast_1d(np.asarray(r, dtype=np.float64)).ravel()
        g = _interp_rows(self._aspect_nodes, self._aspect, x)
        return _scalar(g[:, 0], r), _scalar(g[:, 1], r)


def _scalar(values: np.ndarray, like) -> np.ndarray | float:
    return float(values[0]) if np.ndim(like) == 0 else values.reshape(np.shape(like))


# ---------------------------------------------------------------------------------------------------- projector
def _camera(camera_model) -> tuple[np.ndarray, np.ndarray, int, int]:
    try:
        fx, fy, cx, cy = (float(camera_model.fx), float(camera_model.fy), float(camera_model.cx),
                          float(camera_model.cy))
        width, height = int(camera_model.width), int(camera_model.height)
        T = np.array(camera_model.T_left_right, dtype=np.float64)
    except (AttributeError, TypeError, ValueError):
        raise ConfigError("camera_model must be a StereoCameraModel (width, height, fx, fy, cx, cy, T_left_right); "
                          f"got {type(camera_model).__name__}") from None
    if not (all(math.isfinite(v) for v in (fx, fy, cx, cy)) and fx > 0.0 and fy > 0.0 and width > 0 and height > 0):
        raise ConfigError(f"camera_model: fx, fy must be positive, cx, cy finite, the size positive; got fx={fx}, "
                          f"fy={fy}, cx={cx}, cy={cy}, {width} x {height} px")
    T_rl = np.linalg.inv(_rigid(T, "camera_model.T_left_right"))
    return np.array([[fx, fy], [cx, cy]]), T_rl, width, height


#: the corners of a tag of unit black size in its frame (:func:`wbc.sim.tags.tag_corners`)
_UNIT_CORNERS = tag_corners(1.0)


def _rigid(T, name: str) -> np.ndarray:
    try:
        M = np.asarray(T, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a (4, 4) rigid transform of numbers; got {T!r}") from None
    if M.shape != (4, 4) or not np.isfinite(M).all():
        raise ConfigError(f"{name} must be a finite (4, 4) rigid transform; got shape {M.shape}")
    R = M[:3, :3]
    err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if err > RIGID_TOL or np.max(np.abs(M[3] - (0.0, 0.0, 0.0, 1.0))) > RIGID_TOL or np.linalg.det(R) <= 0.0:
        raise ConfigError(f"{name} is not a rigid transform (rotation block orthonormal with det +1 and bottom row "
                          f"0 0 0 1; max|R^T R - I| = {err:.2e})")
    return M


class TagProjector:
    """Projected, noisy tag corners for the stereo pair of ``camera_model`` (a
    :class:`~wbc.sim.cameras.StereoCameraModel`: K of both cameras, ``T_left_right``, image size).

    ``rng``: the noise's ``numpy.random.Generator`` or a seed; ``noise``: the :class:`ProjectionNoise` (default:
    :meth:`ProjectionNoise.load` of the committed fit; :meth:`ProjectionNoise.exact` for none); ``margin_px``
    [px]: how far inside the image every corner must be. Each :meth:`observe` call draws, per tag (in increasing id
    order) and camera (left, then right), one uniform and ten normal numbers whether or not the tag is seen, so one
    tag's visibility never shifts another's noise.
    """

    def __init__(self, camera_model, rng: np.random.Generator | int, noise: ProjectionNoise | None = None,
                 margin_px: float = DEFAULT_MARGIN_PX) -> None:
        self._fc, self._T_rl, self.width, self.height = _camera(camera_model)
        self.camera_model = camera_model
        if isinstance(rng, np.random.Generator):
            self.rng = rng
        elif isinstance(rng, int | np.integer) and not isinstance(rng, bool) and rng >= 0:
            self.rng = np.random.default_rng(int(rng))
        else:
            raise ConfigError(f"rng must be a numpy.random.Generator or a non-negative int seed; got {rng!r}")
        if noise is None:
            noise = ProjectionNoise.load()
        elif not isinstance(noise, ProjectionNoise):
            raise ConfigError(f"noise must be a ProjectionNoise or None; got {type(noise).__name__}")
        #: the noise model in use
        self.noise = noise
        self.margin_px = m = nonnegative("margin_px", margin_px)       # [px]
        self._far = np.array([self.width - 1 - m, self.height - 1 - m])  # farthest corner pixel (u, v) in view

    # ------------------------------------------------------------------ geometry
    def _poses(self, T_left_tag: Mapping[int, np.ndarray], black_size: Mapping[int, float]
               ) -> tuple[list[int], np.ndarray, np.ndarray]:
        """Sorted ids, their poses (n, 4, 4) and their corners in the tag frame (n, 4, 3) [m], validated."""
        if not isinstance(T_left_tag, Mapping):
            raise ConfigError(f"T_left_tag must be a mapping {{tag id: (4, 4) pose}}; got {type(T_left_tag).__name__}")
        if not isinstance(black_size, Mapping):
            raise ConfigError(f"black_size must be a mapping {{tag id: edge [m]}}; got {type(black_size).__name__}")
        ids = sorted(T_left_tag)
        sizes = np.empty(len(ids))
        for n, tag_id in enumerate(ids):
            if tag_id not in black_size:
                raise ConfigError(f"no black_size for tag id {tag_id!r}: black_size knows ids "
                                  f"{sorted(black_size) or 'none'}")
            sizes[n] = positive(f"black_size[{tag_id!r}] [m]", black_size[tag_id])
        try:
            T = np.array([T_left_tag[i] for i in ids], dtype=np.float64).reshape(len(ids), 4, 4)
            ok = all_rigid(T)
        except (TypeError, ValueError):
            ok = False
        if not ok:                                      # find the culprit and say what is wrong with it
            for tag_id in ids:
                _rigid(T_left_tag[tag_id], f"T_left_tag[{tag_id!r}]")
        return ids, T, _UNIT_CORNERS * sizes[:, None, None]

    def _project(self, T: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n, 2, 4, 2) pixels of the tags' corners in the left and right cameras and (n, 2) whether each camera
        can see each tag (in front, facing, inside the image by the margin): :func:`project_kernel`."""
        return project_kernel(T, P, self._T_rl, self._fc, self.margin_px, self._far)

    def project(self, T_left_tag: Mapping[int, np.ndarray], black_size: Mapping[int, float]
                ) -> tuple[dict[int, np.ndarray], dict[int, np.ndarray]]:
        """({tag id: (4, 2) corners [px]} left, {...} right): the true corners of every tag each camera can see
        (in front of it, facing it, inside the image by the margin), without noise or detection draws. Arguments as
        for :meth:`observe`."""
        ids, T, P = self._poses(T_left_tag, black_size)
        if not ids:
            return {}, {}
        uv, visible = self._project(T, P)
        return tuple({tag_id: uv[n, c].copy() for n, tag_id in enumerate(ids) if visible[n, c]}  # type: ignore
                     for c in (0, 1))

    def observe(self, T_left_tag: Mapping[int, np.ndarray], black_size: Mapping[int, float]
                ) -> tuple[dict[int, np.ndarray], dict[int, np.ndarray]]:
        """What the detector would report: ({tag id: (4, 2) corners [px], OpenCV order TL, TR, BR, BL} of the left
        image, {...} of the right).

        ``T_left_tag``: {tag id: (4, 4) true pose of the tag in the left camera's OpenCV frame [m]} (rigid);
        ``black_size``: {tag id: edge of its black square [m]} for every id posed. A tag is in a camera's dict when
        that camera can see it (see :meth:`project`) and the detection draw succeeds (probability
        p(w_n) q(w_w / w_n)); its corners carry the fitted bias and noise (module docstring). :class:`ConfigError`
        on bad input.
        """
        ids, T, P = self._poses(T_left_tag, black_size)
        if not ids:
            return {}, {}
        uv, visible = self._project(T, P)
        return self._perturb(ids, uv, visible)

    def _perturb(self, ids: list[int], uv: np.ndarray, visible: np.ndarray
                 ) -> tuple[dict[int, np.ndarray], dict[int, np.ndarray]]:
        """The detection draws and the noise for tags ``ids`` with true corners ``uv`` (n, 2, 4, 2) [px] in the
        (left, right) cameras, where ``visible`` (n, 2): :func:`draw_kernel` with this call's draws."""
        n = len(ids)
        u = self.rng.random((n, 2))
        z = self.rng.standard_normal((n, 2, 2, 5))                         # (tag, camera, axis, shift + 4 corners)
        out: tuple[dict[int, np.ndarray], dict[int, np.ndarray]] = ({}, {})
        if not visible.any():
            return out
        noise = self.noise
        index = np.array([noise._index.get(t, 0) for t in ids], dtype=np.intp)
        corners, seen = draw_kernel(uv, visible, index, noise._stack, noise._nodes, noise._aspect_nodes,
                                     noise._aspect_seg, u, z)
        for k in range(n):
            for c in (0, 1):
                if seen[k, c]:
                    out[c][ids[k]] = corners[k, c]
        return out

    def __repr__(self) -> str:
        src = self.noise.meta.get("source", "fitted")
        return f"TagProjector({self.width}x{self.height}, noise={src!r}, margin_px={self.margin_px:g})"
