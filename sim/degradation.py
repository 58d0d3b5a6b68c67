"""What makes clean renders behave like the real cameras: contrast, blur and pixel noise (:func:`degrade`,
:class:`ImageDegrader`).

out = round(clip(contrast (G * img - 127.5) + 127.5 + noise_sigma n, 0, 255)), G a Gaussian blur of ``blur_sigma``
[px] (7 taps at the default 0.8 px: OpenCV's kernel size for float images, reflected borders), n per-pixel (per
channel) standard normal noise (:func:`gaussian_noise`: a quantile table indexed by 16-bit uniform draws, the
generator's raw 64-bit outputs cut in four).

Cost. The blur is OpenCV's separable filter from the uint8 image straight to float32; the contrast, the noise, the
rounding and the saturation are one compiled pass (numba) over the blurred image, which can also turn the image
upside down on the way (GL reads its rows bottom-up). An :class:`ImageDegrader` keeps the blurred buffer and the
noise table between images, so a 1024 x 768 RGB image costs a few milliseconds, without float64 round trips.
"""

from __future__ import annotations

import functools
import statistics

import cv2
import numpy as np
from numba import njit

from wbc.errors import ConfigError
from wbc.geometry.validation import positive

_NOISE_LEVELS = 1 << 16


@functools.cache
def _normal_table() -> np.ndarray:
    """(65536,) float32 standard normal quantiles at (k + 0.5) / 65536, scaled to unit variance exactly."""
    inv = statistics.NormalDist().inv_cdf
    t = np.array([inv((k + 0.5) / _NOISE_LEVELS) for k in range(_NOISE_LEVELS)])
    t /= np.sqrt(np.mean(t * t))
    t = t.astype(np.float32)
    t.setflags(write=False)
    return t


def _uniform16(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n,) uint16 uniform draws from ``rng``'s bit generator: its raw 64-bit outputs cut in four (native order)."""
    return rng.bit_generator.random_raw((n + 3) // 4).view(np.uint16)[:n]


def gaussian_noise(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """float32 standard normal noise of ``shape`` drawn from ``rng``: one 16-bit uniform draw per value mapped through
    the normal quantile table (65536 equiprobable levels, tails cut at 4.3 sigma, unit variance), the same draws
    :func:`degrade` makes for an image of that shape."""
    n = int(np.prod(shape, dtype=np.int64))
    return _normal_table().take(_uniform16(rng, n)).reshape(shape)


def degradation_params(contrast: float, blur_sigma: float, noise_sigma: float) -> tuple[float, float, float]:
    """(contrast [-], blur sigma [px], noise sigma [grey levels]), each a finite number >= 0, else
    :class:`ConfigError` naming it."""
    return (positive("contrast", contrast, allow_zero=True), positive("blur_sigma", blur_sigma, allow_zero=True),
            positive("noise_sigma", noise_sigma, allow_zero=True))


@njit(cache=True, nogil=True)
def _finish_noisy(blur, bits, table, contrast, flip, out):
    """out[y, i] = sat(round(contrast blur[y', i] + table[bits[y, i]])), y' = H - 1 - y if ``flip`` else y."""
    h, n = blur.shape
    lo, hi, half = np.float32(0.0), np.float32(255.0), np.float32(0.5)
    for y in range(h):
        src = blur[h - 1 - y] if flip else blur[y]
        idx = bits[y]
        dst = out[y]
        for i in range(n):
            v = contrast * src[i] + table[idx[i]]
            dst[i] = np.uint8(min(max(v, lo), hi) + half)
    return out


@njit(cache=True, nogil=True)
def _finish_clean(blur, offset, contrast, flip, out):
    """out[y, i] = sat(round(contrast blur[y', i] + offset)), y' as in :func:`_finish_noisy`."""
    h, n = blur.shape
    lo, hi, half = np.float32(0.0), np.float32(255.0), np.float32(0.5)
    for y in range(h):
        src = blur[h - 1 - y] if flip else blur[y]
        dst = out[y]
        for i in range(n):
            v = contrast * src[i] + offset
            dst[i] = np.uint8(min(max(v, lo), hi) + half)
    return out


def _check_image(img) -> np.ndarray:
    a = np.asarray(img)
    if a.dtype != np.uint8 or a.ndim not in (2, 3) or a.size == 0:
        raise ConfigError(f"img must be a non-empty (H, W) or (H, W, C) uint8 image; got {a.dtype} {a.shape}")
    return a


class ImageDegrader:
    """The degradation (contrast [-], blur sigma [px], noise sigma [grey levels]) of the module docstring, applied
    to image after image: it keeps (reuses) a float32 buffer for the blurred image of the last shape it saw and the
    noise table scaled by its parameters. Each call returns a new uint8 image."""

    def __init__(self, contrast: float, blur_sigma: float, noise_sigma: float) -> None:
        self.contrast, self.blur_sigma, self.noise_sigma = degradation_params(contrast, blur_sigma, noise_sigma)
        c = self.contrast
        #: the offset of the contrast about mid-grey, 127.5 (1 - contrast) [grey levels]
        self._offset = np.float32(127.5 * (1.0 - c))
        self._contrast = np.float32(c)
        self._table = ((self.noise_sigma * _normal_table().astype(np.float64) + 127.5 * (1.0 - c))
                       .astype(np.float32) if self.noise_sigma > 0.0 else None)
        if self.blur_sigma > 0.0:
            ksize = int(round(self.blur_sigma * 8.0 + 1.0)) | 1   # OpenCV's GaussianBlur size for float images
            self._kernel = cv2.getGaussianKernel(ksize, self.blur_sigma, cv2.CV_32F)
        else:
            self._kernel = None
        self._blur: np.ndarray | None = None

    @property
    def params(self) -> tuple[float, float, float]:
        return self.contrast, self.blur_sigma, self.noise_sigma

    def __call__(self, img: np.ndarray, rng: np.random.Generator | None, *, flip: bool = False) -> np.ndarray:
        """A degraded copy of the uint8 (H, W) or (H, W, C) image ``img``, with noise from ``rng`` (which may be None
        only when the noise sigma is 0); ``flip``: the copy upside down (for GL's bottom-up rows: the blur, with
        reflected borders, does not care which way up the image is)."""
        a = _check_image(img)
        if self._table is not None and not isinstance(rng, np.random.Generator):
            raise ConfigError(f"pixel noise needs a numpy.random.Generator; got {type(rng).__name__}")
        h = a.shape[0]
        flat = np.ascontiguousarray(a).reshape(h, -1)
        if self._blur is None or self._blur.shape != a.shape:
            self._blur = np.empty(a.shape, np.float32)
        blur = self._blur
        if self._kernel is not None:
            cv2.sepFilter2D(a if a.flags.c_contiguous else flat.reshape(a.shape), cv2.CV_32F, self._kernel,
                            self._kernel, dst=blur, borderType=cv2.BORDER_REFLECT_101)
        else:
            np.copyto(blur, a)
        out = np.empty(a.shape, np.uint8)
        b2, o2 = blur.reshape(h, -1), out.reshape(h, -1)
        if self._table is not None:
            bits = _uniform16(rng, b2.size).reshape(b2.shape)
            _finish_noisy(b2, bits, self._table, self._contrast, bool(flip), o2)
        else:
            _finish_clean(b2, self._offset, self._contrast, bool(flip), o2)
        return out


def degrade(img: np.ndarray, contrast: float, blur_sigma: float, noise_sigma: float,
            rng: np.random.Generator | None) -> np.ndarray:
    """A degraded copy of a uint8 image (module docstring): out = round(clip(contrast (G * img - 127.5) + 127.5 +
    noise_sigma n, 0, 255)), with G a Gaussian blur of ``blur_sigma`` [px] (0: none; reflected borders),
    ``contrast`` [-] the scale about mid-grey, and n standard normal pixel noise (per channel,
    :func:`gaussian_noise`) of ``noise_sigma`` [grey levels] from ``rng`` (which may be None only when
    ``noise_sigma`` is 0). Computed in float32. For image after image, :class:`ImageDegrader` keeps its buffers."""
    return ImageDegrader(contrast, blur_sigma, noise_sigma)(img, rng)


__all__ = ["ImageDegrader", "degradation_params", "degrade", "gaussian_noise"]
