"""Camera (tripod) rotation: wind-driven 1/f jitter in a band, linear drift and a
random walk (:func:`ego_rotation`)."""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.signal import oaconvolve

from trussnb.synth.site._seeding import _S_DRIFT, _S_JITTER, _S_WALK, _chunked_normal, _rng

__all__ = ["EGO_FS_HZ", "ego_rotation"]

EGO_FS_HZ = 2000.0       # internal grid of ego_rotation [Hz]
_EGO_CHUNK = 1 << 15     # grid samples per seeded chunk (16.4 s at 2 kHz)


@lru_cache(maxsize=16)
def _jitter_fir(f_lo: float, f_hi: float, exponent: float, fs: float, order: int = 4
                ) -> np.ndarray:
    """Zero-phase FIR (odd length, centred) whose output PSD ∝ f^-exponent inside
    [f_lo, f_hi], with Butterworth-like skirts of the given order; unit energy,
    so white unit-variance input gives unit-variance output."""
    n = int(2 ** math.ceil(math.log2(8.0 * fs / f_lo)))
    f = np.fft.rfftfreq(n, 1.0 / fs)
    ff = np.maximum(f, 1e-12)
    hp = (ff / f_lo) ** order / np.sqrt(1.0 + (ff / f_lo) ** (2 * order))
    lp = 1.0 / np.sqrt(1.0 + (ff / f_hi) ** (2 * order))
    amp = ff ** (-exponent / 2.0) * hp * lp
    amp[0] = 0.0
    h = np.fft.fftshift(np.fft.irfft(amp, n))[1:]       # odd length n-1, centred
    m = len(h)
    taper = np.ones(m)
    k = m // 10                                           # Tukey: taper the outer 10 %
    ramp = 0.5 * (1 - np.cos(np.pi * np.arange(k) / k))
    taper[:k], taper[-k:] = ramp, ramp[::-1]
    h *= taper
    return h / np.sqrt(np.sum(h * h))


def _catmull_rom(grid: np.ndarray, i0: int, x: np.ndarray) -> np.ndarray:
    """Local cubic (Catmull–Rom) interpolation of ``grid`` (n, d) sampled at integer
    positions i0 .. i0+n-1, at real positions ``x`` (in grid steps)."""
    j = np.floor(x).astype(np.int64)
    u = (x - j)[:, None]
    j -= i0
    p0, p1, p2, p3 = grid[j - 1], grid[j], grid[j + 1], grid[j + 2]
    u2 = u * u
    u3 = u2 * u
    return 0.5 * (2 * p1 + (p2 - p0) * u + (2 * p0 - 5 * p1 + 4 * p2 - p3) * u2
                  + (3 * (p1 - p2) + p3 - p0) * u3)


def ego_rotation(times, *, seed: int, jitter_rms_rad: float = 3.0e-5,
                 jitter_band_hz: tuple[float, float] = (0.5, 20.0),
                 spectral_exponent: float = 1.0, drift_rad_per_s: float = 2.0e-6,
                 walk_rad_per_sqrt_s: float = 2.0e-6,
                 axes_weights: tuple[float, float, float] = (1.0, 1.0, 0.5),
                 fs_hz: float = EGO_FS_HZ) -> np.ndarray:
    """Small rotation vectors of the camera (its tripod) at the given times.

    θ(t) = w ⊙ [σ_j · j(t) + q · W(t)] + ḋ · t · e

    * j(t): wind-driven jitter, unit-variance Gaussian noise with a PSD ∝
      f^-``spectral_exponent`` inside ``jitter_band_hz`` (4th-order skirts,
      ~95 % of the variance in the band for the defaults), σ_j =
      ``jitter_rms_rad``;
    * W(t): a Wiener process (W(0) = 0), q = ``walk_rad_per_sqrt_s``, so
      std θ_walk(t) = q √t (slow settling of the mount);
    * ḋ t e: a linear drift of rate ``drift_rad_per_s`` along a seeded unit
      direction e (weighted by ``axes_weights``) — thermal bending of the
      legs, creep of a phone clamp;
    * w = ``axes_weights``, per axis of the camera frame (x right, y down,
      z along the optical axis): θx tilts (the image moves vertically), θy
      pans (horizontally), θz rolls about the image centre.

    The two random terms are generated on a fixed grid of ``fs_hz`` from
    t = 0 (chunk-seeded white noise, a centred FIR for j, a cumulative sum
    from t = 0 for W) and interpolated by a local cubic, so the value at a
    time depends on the seed and the time only, not on the other times
    asked for (to rounding). The grid covers [min(times), max(times)] (and
    [0, max] for the walk).

    Parameters
    ----------
    times : array_like, shape (n,)
        Instants [s] — frame times, rolling-shutter row times, exposure
        sub-samples; any order, any sign.
    seed : int
        Non-negative; the camera's mount (one seed, one realisation).
    jitter_rms_rad : float
        RMS of the jitter on an axis of unit weight [rad]. Default 3e-5 rad.
    jitter_band_hz : (float, float)
        Band of the jitter [Hz]. Default (0.5, 20).
    spectral_exponent : float
        PSD ∝ f^-exponent inside the band (1: equal energy per octave).
    drift_rad_per_s : float
        Magnitude of the linear drift rate [rad/s]. Default 2e-6 rad/s.
    walk_rad_per_sqrt_s : float
        Random-walk coefficient [rad/√s]. Default 2e-6 rad/√s.
    axes_weights : (float, float, float)
        Relative size of (θx, θy, θz). Default (1, 1, 0.5).
    fs_hz : float
        Internal grid rate [Hz] (≥ 20× the band's top keeps the cubic's
        error below 1e-4 of the jitter).

    Returns
    -------
    ndarray, shape (n, 3)
        Rotation vectors [rad] in the camera frame.

    Notes
    -----
    Sources and size of the defaults. Camera (tripod) instability is one of
    the main field error sources of vision-based bridge displacement
    measurement, to be removed with static reference points: Brownjohn, Xu &
    Hester (2017), "Vision-based bridge deformation monitoring", Frontiers
    in Built Environment 3:23; Xu & Brownjohn (2018), "Review of
    machine-vision based methodologies for displacement measurement in civil
    structures", J. Civil Structural Health Monitoring 8:91–110;
    Abolhasannejad, Huang & Namazi (2018), "Developing an optical image-based
    method for bridge deformation measurement considering camera motion",
    Sensors (MDPI). None of them gives a spectrum that could be copied, so
    the numbers are an **engineering judgement** scaled to this scene: the
    structure moves ~1 mm RMS at ~4 m, i.e. ~2.5e-4 rad; a 3e-5 rad RMS
    jitter (0.06 px at f = 2100 px) is ~12 % of it — visible in an
    uncompensated record, small enough that compensation from static points
    is the realistic remedy. Band 0.5–20 Hz: wind gusts below ~1 Hz,
    tripod-head and phone-clamp resonances of a few Hz to ~20 Hz
    (judgement). Drift: a settled tripod's thermal drift is ~1e-7 rad/s
    (aluminium legs, α = 23e-6 /K, 1.5 m, a 1 K leg-to-leg difference over
    minutes: ~7e-5 rad per K); a freshly clamped phone creeps at up to
    ~1e-5 rad/s; the default 2e-6 rad/s (1.2e-4 rad over a minute) sits
    between them (judgement) — pass 1e-5 for a loose mount.
    """
    t = np.atleast_1d(np.asarray(times, dtype=float)).ravel()
    w = np.asarray(axes_weights, dtype=float)
    out = np.zeros((t.size, 3))
    if t.size == 0:
        return out
    f_lo, f_hi = map(float, jitter_band_hz)
    if not 0 < f_lo < f_hi < fs_hz / 2:
        raise ValueError(f"jitter_band_hz must satisfy 0 < f_lo < f_hi < fs/2, got "
                         f"{jitter_band_hz}")
    x = t * fs_hz
    lo = int(np.floor(x.min())) - 2
    hi = int(np.floor(x.max())) + 3                    # grid indices [lo, hi)
    grid = np.zeros((hi - lo, 3))
    if jitter_rms_rad > 0:
        h = _jitter_fir(f_lo, f_hi, float(spectral_exponent), float(fs_hz))
        half = len(h) // 2
        for a in range(3):
            if w[a] == 0:
                continue
            white = _chunked_normal(seed, _S_JITTER + 100 * a, lo - half, hi + half, _EGO_CHUNK)
            grid[:, a] += jitter_rms_rad * w[a] * oaconvolve(white, h, mode="valid")
    if walk_rad_per_sqrt_s > 0:
        step = walk_rad_per_sqrt_s / math.sqrt(fs_hz)
        for a in range(3):
            if w[a] == 0:
                continue
            walk = np.zeros(hi - lo)
            if hi - 1 > 0:                         # W_i = Σ_{j=1..i} z_j  (i > 0)
                z = _chunked_normal(seed, _S_WALK + 100 * a, 1, hi, _EGO_CHUNK)
                pos = np.cumsum(z)
                i = np.arange(max(lo, 1), hi)
                walk[i - lo] = pos[i - 1]
            if lo < 0:                             # W_i = -Σ_{j=i+1..0} z_j  (i < 0)
                z = _chunked_normal(seed, _S_WALK + 100 * a, lo + 1, 1, _EGO_CHUNK)
                neg = -np.cumsum(z[::-1])[::-1]    # neg[k] = -Σ z[k:], index lo+1+k
                i = np.arange(lo, min(hi, 0))
                walk[i - lo] = neg[i - lo]
            grid[:, a] += step * w[a] * walk
    out += _catmull_rom(grid, lo, x)
    if drift_rad_per_s > 0:
        g = _rng(seed, _S_DRIFT).standard_normal(3) * w
        e = g / max(np.linalg.norm(g), 1e-300)
        out += drift_rad_per_s * t[:, None] * e[None, :]
    return out
