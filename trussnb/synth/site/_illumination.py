"""Illumination: cloud passes times a reactive, quantised auto-exposure
(:func:`illumination_gain`)."""
from __future__ import annotations

import math

import numpy as np

from trussnb.synth.site._seeding import _S_CLOUD, _rng

__all__ = ["illumination_gain"]

_CLOUD_CHUNK_S = 120.0   # seconds per seeded chunk of cloud passes


def _cloud_factor(t: np.ndarray, seed: int, depth: float, period_s: float,
                  duration_s: tuple[float, float], depth_spread: float) -> np.ndarray:
    g = np.ones_like(t)
    if depth <= 0 or not np.isfinite(period_s) or t.size == 0:
        return g
    w_max = float(duration_s[1])
    c0 = int(np.floor((t.min() - w_max) / _CLOUD_CHUNK_S))
    c1 = int(np.floor((t.max() + w_max) / _CLOUD_CHUNK_S))
    for c in range(c0, c1 + 1):
        rng = _rng(seed, _S_CLOUD, c)
        n = rng.poisson(_CLOUD_CHUNK_S / period_s)
        centre = (c + rng.random(n)) * _CLOUD_CHUNK_S
        width = rng.uniform(duration_s[0], duration_s[1], n)
        d = depth * (1.0 - depth_spread * rng.random(n))
        for tc, wc, dc in zip(centre, width, d):
            m = np.abs(t - tc) < wc / 2
            if m.any():
                g[m] *= 1.0 - dc * 0.5 * (1.0 + np.cos(2 * np.pi * (t[m] - tc) / wc))
    return g


def illumination_gain(times, *, seed: int, cloud_depth: float = 0.15,
                      cloud_period_s: float = 60.0,
                      cloud_duration_s: tuple[float, float] = (4.0, 20.0),
                      depth_spread: float = 0.7, ae_step: float = 0.03,
                      ae_deadband: float = 0.05, ae_rate_per_s: float = 1.0) -> np.ndarray:
    """Multiplicative scene-brightness gain: cloud passes times auto-exposure.

    gain(t) = C(t) · E(t)

    * **Clouds** C(t) = Π_i (1 − d_i b((t − t_i)/w_i)), b a raised-cosine
      dip (C¹, 1 at its centre, 0 beyond ±w/2): passes arrive as a Poisson
      process of mean interval ``cloud_period_s``, full durations w uniform
      in ``cloud_duration_s``, depths d = ``cloud_depth`` · (1 − U ·
      ``depth_spread``) (``depth_spread`` = 0: every dip is exactly
      ``cloud_depth`` deep).
    * **Auto-exposure** E(t): a reactive, rate-limited, quantised
      controller. At its decision instants k / ``ae_rate_per_s`` (k ≥ 1, from
      t = 0) it looks at the brightness B = C · E and, when |ln B| >
      ln(1 + ``ae_deadband``), changes E by one step, × (1 + ``ae_step``)^∓1
      (at most one step per decision). Before t = 0 the AE is converged: E
      = the quantised level nearest 1 / C(0). So a dip of 15 % makes ~4 steps
      of 3 % in and ~3 out, seconds behind the cloud; with the defaults
      this is a few steps a minute. ``ae_step`` = 0 switches the AE off.

    The result depends on the seed and the time only (chunk-seeded cloud
    passes; the AE runs on its fixed decision grid from t = 0).

    Parameters
    ----------
    times : array_like, shape (n,)
        Instants [s]. A per-frame AE (a new exposure at a frame's start) is
        had by passing the frames' start times.
    seed : int
        Non-negative.
    cloud_depth : float
        Largest fractional dip of a pass (0–1). Default 0.15.
    cloud_period_s : float
        Mean interval between passes [s] (``inf``: no clouds). Default 60.
    cloud_duration_s : (float, float)
        Range of a pass's full duration [s]. Default (4, 20).
    depth_spread : float
        Relative spread of the depths (0–1). Default 0.7.
    ae_step : float
        Fractional size of one AE step. Default 0.03.
    ae_deadband : float
        Fractional brightness error the AE tolerates; ≥ ``ae_step`` / 2
        (else it would hunt forever). Default 0.05.
    ae_rate_per_s : float
        AE decisions per second (its largest step rate) [1/s]. Default 1.

    Returns
    -------
    ndarray, shape (n,)
        The gain (1 = the brightness the renderer's light gives).

    Notes
    -----
    Sources. Clear-sky to cloud-shadow ramps of solar irradiance happen on
    time scales of seconds to minutes (Lave & Kleissl 2010, "Solar
    variability of four sites across the state of Colorado", Renewable
    Energy 35:2867–2873; Hoff & Perez 2010, "Quantifying PV power output
    variability", Solar Energy 84:1782–1793); a thick cumulus shadow cuts
    the direct beam by well over half. The scene a camera sees dims less
    (diffuse sky light remains, and shade under a deck sees mostly diffuse
    light), so the defaults — dips up to 15 %, lasting 4–20 s, once a minute
    — are an **engineering judgement** for a thin, broken cloud deck; pass
    ``cloud_depth`` 0.5–0.7 for cumulus shadows in direct sun. AE: phones'
    exposure control moves in fine steps (the user-facing exposure
    compensation step of Android's camera2 API,
    ``android.control.aeCompensationStep``, is e.g. 1/3 EV = 26 % in the
    API's own example, but a video AE's own ISO/exposure-time updates are
    finer); 3 % steps, a 5 % deadband and one
    decision a second are an **engineering judgement** that makes discrete,
    visible gain jumps a few times a minute.
    """
    t = np.atleast_1d(np.asarray(times, dtype=float)).ravel()
    if ae_step > 0 and ae_deadband < ae_step / 2:
        raise ValueError(f"ae_deadband ({ae_deadband}) must be at least ae_step / 2 "
                         f"({ae_step / 2}), or the AE hunts forever")
    c = _cloud_factor(t, seed, cloud_depth, cloud_period_s, cloud_duration_s, depth_spread)
    if ae_step <= 0 or t.size == 0:
        return c
    ls, lb = math.log1p(ae_step), math.log1p(ae_deadband)
    c0 = _cloud_factor(np.zeros(1), seed, cloud_depth, cloud_period_s, cloud_duration_s,
                       depth_spread)[0]
    level = int(round(-math.log(c0) / ls))
    n_dec = int(np.floor(max(t.max(), 0.0) * ae_rate_per_s))
    levels = np.empty(n_dec + 1, dtype=np.int64)
    levels[0] = level
    if n_dec > 0:
        td = np.arange(1, n_dec + 1) / ae_rate_per_s
        lc = np.log(_cloud_factor(td, seed, cloud_depth, cloud_period_s, cloud_duration_s,
                                  depth_spread))
        for k in range(n_dec):
            err = lc[k] + level * ls
            if err > lb:
                level -= 1
            elif err < -lb:
                level += 1
            levels[k + 1] = level
    k = np.clip(np.floor(t * ae_rate_per_s).astype(np.int64), 0, n_dec)
    return c * np.exp(levels[k] * ls)
