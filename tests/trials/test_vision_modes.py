"""The rendered and the projection modes of the stereo vision agree statistically (issue 8 item 4), and the
comparison is sharp enough to reject a wrong noise model.

Each point (board tag distance, turn) is measured with :func:`wbc.trials.vision_experiment.measure_vision` in both modes
from the same seed (so the same per-frame pose jitter), without calibration error (it is common to both modes and
would only add the same bias to each): N_RENDER rendered stereo frames, N_PROJECT projected ones. The projected
sample is large, so its figures stand for the model's; the tolerances come from the rendered sample's size:

* detection rate (frames with a board pose): the rendered count k of N_RENDER is Binomial(N_RENDER, p) if the model
  is right; p is known from the projected sample to within its own binomial interval, so k must lie between the
  ALPHA/2 and 1 - ALPHA/2 quantiles of Binomial(N_RENDER, p) for p at the ends of that interval;
* mean position error (mean of |e| over detected frames): the difference of the two means, over its standard error
  sqrt(s^2 / n_r + s^2 / n_p) with s the model's standard deviation of |e|, is standard normal if the model is
  right: |z| must stay within its ALPHA quantile (3.3);
* spread (:func:`wbc.trials.vision_experiment.spread_m`: the standard deviation along the principal axis, here depth):
the
  rendered sample variance over the model's is chi2(n_r - 1) / (n_r - 1) if the model is right: it must lie between
  that distribution's ALPHA/2 and 1 - ALPHA/2 quantiles (with 14 frames, a spread ratio of about 0.44 to 1.7);
* pooled over the points: the sum of the z's over sqrt(points) is standard normal, and the sum of (n_r - 1) x
  variance ratio is chi2(sum (n_r - 1)) (a spread ratio of about 0.65 to 1.4 for four points).

With ALPHA = 0.001 and 14 comparisons a right model fails one with probability under 1.5 %, and the seeds are fixed.
A model with sigma x 4 or / 4 fails every spread and mean test, sigma x 2 the pooled spread test, detection x 0.6
the detection test. What N_RENDER = 14 cannot tell apart: a detection rate off by less than about 0.3 where it is
near 0.85 (3 m), a spread off by less than about 30 % (pooled) or 70 % (one point).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy import stats
from wbc.sim.tag_projection import ProjectionNoise, TagNoise

from wbc.errors import ConfigError
from wbc.trials.vision_experiment import VisionResult, measure_vision, spread_m

NO_GL = "no OpenGL backend works"
POINTS = ((1.0, 0.0), (2.0, 0.0), (3.0, 0.0), (1.5, 40.0))
N_RENDER = 14
N_PROJECT = 400
SEED = 5
ALPHA = 1e-3


@pytest.fixture(scope="module")
def rendered() -> dict[tuple[float, float], VisionResult]:
    out = {}
    for d, a in POINTS:
        try:
            out[(d, a)] = measure_vision(d, a, samples=N_RENDER, mode="render", seed=SEED, calibration_error=False)
        except ConfigError as e:
            if NO_GL not in str(e):
                raise
            pytest.skip(f"optional hardware: no OpenGL for offscreen rendering ({e})")
    return out


def _projected(noise: ProjectionNoise | None = None, monkeypatch=None) -> dict[tuple[float, float], VisionResult]:
    if noise is not None:
        monkeypatch.setattr(ProjectionNoise, "load", classmethod(lambda cls, path=None: noise))
    return {(d, a): measure_vision(d, a, samples=N_PROJECT, mode="project", seed=SEED, calibration_error=False)
            for d, a in POINTS}


def _figures(r: VisionResult) -> tuple[int, int, np.ndarray, float]:
    e = r.pos_err[r.detected]
    return int(r.detected.sum()), r.samples, np.linalg.norm(e, axis=1), spread_m(e)


def compare(rendered: dict, projected: dict) -> tuple[list[str], list[str]]:
    """(problems, table rows): every test of the module docstring that fails, and the figures per point."""
    problems, rows = [], []
    z_lim = stats.norm.ppf(1 - ALPHA / 2)
    zs, chi, dof = [], 0.0, 0
    for key in POINTS:
        kr, nr, err_r, spread_r = _figures(rendered[key])
        kp, n_p, err_p, spread_p = _figures(projected[key])
        # detection: binomial, with the model's p known to within its own (Clopper-Pearson) interval
        p_lo = stats.beta.ppf(ALPHA / 2, kp, n_p - kp + 1) if kp > 0 else 0.0
        p_hi = stats.beta.ppf(1 - ALPHA / 2, kp + 1, n_p - kp) if kp < n_p else 1.0
        k_lo, k_hi = stats.binom.ppf(ALPHA / 2, nr, p_lo), stats.binom.ppf(1 - ALPHA / 2, nr, p_hi)
        row = (f"{key[0]:.1f} m {key[1]:2.0f} deg: detected {kr}/{nr} (model {kp / n_p:.2f}, accept {k_lo:.0f}.."
               f"{k_hi:.0f})")
        if not k_lo <= kr <= k_hi:
            problems.append(f"{key}: detection {kr}/{nr} outside {k_lo:.0f}..{k_hi:.0f} (model p {kp / n_p:.3f})")
        if kr >= 3 and kp >= 3:
            s = float(np.std(err_p, ddof=1))
            z = (err_r.mean() - err_p.mean()) / (s * math.sqrt(1.0 / kr + 1.0 / kp))
            q = (spread_r / spread_p) ** 2
            lo, hi = stats.chi2.ppf(ALPHA / 2, kr - 1) / (kr - 1), stats.chi2.ppf(1 - ALPHA / 2, kr - 1) / (kr - 1)
            row += (f"; mean |e| {1e3 * err_r.mean():.2f} vs {1e3 * err_p.mean():.2f} mm (z {z:+.2f}); spread "
                    f"{1e3 * spread_r:.2f} vs {1e3 * spread_p:.2f} mm (ratio {math.sqrt(q):.2f}, accept "
                    f"{math.sqrt(lo):.2f}..{math.sqrt(hi):.2f})")
            if abs(z) > z_lim:
                problems.append(f"{key}: mean error {1e3 * err_r.mean():.2f} mm rendered vs {1e3 * err_p.mean():.2f} "
                                f"mm projected, z = {z:.2f}")
            if not lo <= q <= hi:
                problems.append(f"{key}: spread {1e3 * spread_r:.2f} mm rendered vs {1e3 * spread_p:.2f} mm "
                                f"projected, ratio {math.sqrt(q):.2f} outside {math.sqrt(lo):.2f}..{math.sqrt(hi):.2f}")
            zs.append(z)
            chi += (kr - 1) * q
            dof += kr - 1
        rows.append(row)
    if zs:
        z_all = sum(zs) / math.sqrt(len(zs))
        lo, hi = stats.chi2.ppf(ALPHA / 2, dof), stats.chi2.ppf(1 - ALPHA / 2, dof)
        rows.append(f"pooled: z {z_all:+.2f}; spread ratio {math.sqrt(chi / dof):.2f} (accept "
                    f"{math.sqrt(lo / dof):.2f}..{math.sqrt(hi / dof):.2f})")
        if abs(z_all) > z_lim:
            problems.append(f"pooled mean error z = {z_all:.2f}")
        if not lo <= chi <= hi:
            problems.append(f"pooled spread ratio {math.sqrt(chi / dof):.2f} outside "
                            f"{math.sqrt(lo / dof):.2f}..{math.sqrt(hi / dof):.2f}")
    return problems, rows


def _scaled(noise: ProjectionNoise, sigma: float = 1.0, p: float = 1.0) -> ProjectionNoise:
    """``noise`` with every sigma table times ``sigma`` and every detection probability times ``p``."""
    def tables(t):
        return {"sigma_px": tuple(sigma * v for v in t.sigma_px),
                "sigma_centre_px": tuple(sigma * v for v in t.sigma_centre_px),
                "p_detect": tuple(p * v for v in t.p_detect)}

    tags = {i: TagNoise(**tables(t), bias_px=t.bias_px) for i, t in noise.tags.items()}
    return dataclasses.replace(noise, **tables(noise), tags=tags)


@pytest.mark.slow
def test_rendered_and_projected_modes_agree(rendered):
    problems, rows = compare(rendered, _projected())
    print("\n".join(rows))
    assert not problems, "\n".join(problems + [""] + rows)


@pytest.mark.slow
@pytest.mark.parametrize("wrong, expect", [({"sigma": 4.0}, "spread"), ({"sigma": 0.25}, "spread"),
                                           ({"sigma": 2.0}, "pooled spread"), ({"p": 0.6}, "detection")])
def test_a_wrong_noise_model_is_rejected(rendered, monkeypatch, wrong, expect):
    noise = _scaled(ProjectionNoise.load(), **wrong)
    problems, rows = compare(rendered, _projected(noise, monkeypatch))
    print("\n".join(rows))
    assert any(expect in p for p in problems), "\n".join(rows)
