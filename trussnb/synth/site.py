"""Camera effects of a real bridge site, for the field world's renderer.

Pure functions (and one class) of plain arrays, seeded and vectorised; no
function here reads a file, the params or another part of the synthetic
world, so :mod:`trussnb.synth.render` can import this module (this module
imports nothing of ``trussnb``). Angles in rad, times in s, lengths in m,
image quantities in px and DN (8-bit grey levels, 0–255).

=============================  ==============================================
:func:`ego_rotation`           tripod rotation: wind-driven 1/f jitter in a
                               band, linear drift and a random walk
:func:`illumination_gain`      cloud passes times auto-exposure (AE) steps
:class:`SensorNoise`           EMVA 1288 sensor model: shot, read, PRNU,
                               DSNU and column noise, 8-bit quantisation
:func:`frame_times`            a phone's variable-frame-rate capture times:
                               jitter and dropped frames
:func:`painted_steel_texture`  near-uniform paint; bolts, welds, rust spots
                               and an optional marker where a truss has them
:func:`site_background`        abutments, ground, a sign: static corners for
                               camera-motion compensation
:func:`lens_distortion_presets`, :func:`distort_normalised`,
:func:`undistort_normalised`   Brown–Conrady lens distortion (OpenCV order)
=============================  ==============================================

Determinism. Every random quantity is drawn from ``numpy.random.SeedSequence``
entropy ``[seed, stream, chunk]``: a stream per effect and per axis, and time
split into fixed chunks (of a fixed grid from t = 0), so the value at a time
never depends on which other times were asked for, nor on the length of the
record (to floating-point rounding, ~1e-16 relative, where an FFT
convolution is involved). Seeds are non-negative integers.

Where a default is an engineering judgement rather than a published value,
its docstring says so.
"""
from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import cv2
import numpy as np
from numba import njit
from scipy.ndimage import gaussian_filter1d
from scipy.signal import oaconvolve
from scipy.special import erfc

__all__ = ["ego_rotation", "illumination_gain", "SensorNoise", "frame_times", "FrameTimes",
           "painted_steel_texture", "site_background", "lens_distortion_presets",
           "distort_normalised", "undistort_normalised", "checkerboard_views"]

# SeedSequence stream identifiers (one per random quantity)
_S_JITTER, _S_WALK, _S_DRIFT, _S_CLOUD, _S_FRAMES, _S_FPN, _S_BANK = 11, 12, 13, 21, 31, 41, 42

EGO_FS_HZ = 2000.0       # internal grid of ego_rotation [Hz]
_EGO_CHUNK = 1 << 15     # grid samples per seeded chunk (16.4 s at 2 kHz)
_CLOUD_CHUNK_S = 120.0   # seconds per seeded chunk of cloud passes
_FRAME_CHUNK = 4096      # nominal captures per seeded chunk of frame_times


def _zigzag(c: int) -> int:
    """A chunk index (any integer) as a non-negative SeedSequence word."""
    return 2 * c if c >= 0 else -2 * c - 1


def _rng(seed: int, stream: int, chunk: int = 0) -> np.random.Generator:
    if int(seed) < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed}")
    return np.random.default_rng([int(seed), stream, _zigzag(int(chunk))])


def _chunked_normal(seed: int, stream: int, i0: int, i1: int, chunk: int) -> np.ndarray:
    """Standard normals for the integer grid indices i0 .. i1-1, drawn chunk by chunk
    (the value at an index is the same whatever range is asked for)."""
    c0, c1 = i0 // chunk, (i1 - 1) // chunk
    parts = [_rng(seed, stream, c).standard_normal(chunk) for c in range(c0, c1 + 1)]
    w = np.concatenate(parts)
    off = i0 - c0 * chunk
    return w[off:off + (i1 - i0)]


# =============================================================================
# 1. camera (tripod) rotation
# =============================================================================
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


# =============================================================================
# 2. illumination: clouds and auto-exposure
# =============================================================================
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


# =============================================================================
# 3. sensor noise (EMVA 1288)
# =============================================================================
@njit(cache=True, nogil=True, fastmath=True)
def _sensor_row(irow, arow, brow, nrow, orow, x0, x1, shift, K, black, var0):
    for x in range(x0, x1):
        s = arow[x] * irow[x] + brow[x]
        e = s - black
        v = K * e if e > 0.0 else np.float32(0.0)
        val = s + math.sqrt(v + var0) * nrow[x + shift] + np.float32(0.5)
        val = min(max(val, np.float32(0.0)), np.float32(255.0))
        orow[x] = np.uint8(val)


@njit(cache=True, nogil=True)
def _sensor_frame(img, A, B, bank, b, dy, dx, K, black, var0, out):
    """out = clip(rint(s + sqrt(K·max(s − black, 0) + var0) · n)), s = A·img + B, with n
    the noise bank's frame b rolled by (dy, dx); two contiguous runs per row."""
    H, W = img.shape
    K = np.float32(K)
    black = np.float32(black)
    var0 = np.float32(var0)
    for y in range(H):
        yy = y + dy
        if yy >= H:
            yy -= H
        nrow = bank[b, yy]
        _sensor_row(img[y], A[y], B[y], nrow, out[y], 0, W - dx, dx, K, black, var0)
        _sensor_row(img[y], A[y], B[y], nrow, out[y], W - dx, W, dx - W, K, black, var0)


class SensorNoise:
    """A camera's sensor after EMVA 1288: temporal and fixed-pattern noise, 8-bit output.

    The linear camera model of the EMVA 1288 standard (European Machine
    Vision Association, *Standard for Characterization of Image Sensors and
    Cameras*, Release 3.1, 2016; Release 4.0, 2021) and the photon-transfer
    method (Janesick 2007, *Photon Transfer: DN → λ*, SPIE Press):

        y = black + K · (μ_e (1 + PRNU_ij) + DSNU_ij + col_j + n_shot + n_read) ,

    with μ_e the mean signal [e⁻] (the noise-free grey level above black
    divided by the conversion gain K [DN/e⁻]), n_shot Gaussian of variance
    μ_e (a normal approximation of Poisson), n_read Gaussian of std
    ``read_noise_e``, PRNU_ij (relative, std ``prnu``), DSNU_ij (std
    ``dsnu_e``) and col_j (std ``column_fpn_e``) drawn **once** from the
    seed — the camera's fixed pattern — and y rounded and clipped to 0–255.
    So the temporal variance follows the photon-transfer line
    σ²_y = K (μ_y − black) + K² σ²_read (+ 1/12 of quantisation).

    The per-frame temporal noise comes from a bank of ``n_bank``
    standard-normal frames drawn once (seeded), picked and rolled by the
    frame's ``rng`` (as :meth:`trussnb.synth.render.Renderer.render` does):
    spatially white and independent from frame to frame in every statistic
    that matters, at a fraction of the cost of fresh normals.

    Parameters
    ----------
    width, height : int
        Image size [px].
    seed : int
        Non-negative; the camera (its fixed pattern and noise bank).
    full_well_e : float
        Saturation capacity [e⁻] mapped onto 255 − black DN (sets K when
        ``gain_dn_per_e`` is None). Default 10 000 e⁻.
    read_noise_e : float
        Temporal dark noise [e⁻ RMS]. Default 3 e⁻.
    prnu : float
        Photo-response non-uniformity (relative std). Default 0.01.
    dsnu_e : float
        Dark-signal non-uniformity [e⁻ RMS]. Default 1 e⁻.
    column_fpn_e : float
        Column offset non-uniformity [e⁻ RMS]. Default 0.5 e⁻.
    gain_dn_per_e : float or None
        Conversion gain K [DN/e⁻]; None: (255 − black) / ``full_well_e``.
    black_level_dn : float
        Dark offset [DN] of the output (the input grey levels are above it).
        Default 0.
    n_bank : int
        Standard-normal frames in the bank. Default 4.

    Notes
    -----
    Defaults: a consumer CMOS sensor in 1080p video (pixels of ~1–2 µm,
    often 2×2-binned in video): full well ~10⁴ e⁻, read noise ~3 e⁻, PRNU
    ~1 %, DSNU ~1 e⁻ — an **engineering judgement** of the order of
    published EMVA 1288 data sheets of CMOS sensors, chosen so that the
    temporal noise at mid-grey is K·128 + K²·9 + 1/12 → 1.83 DN (K =
    0.0255 DN/e⁻), inside the 1.5–2.5 DN of 8-bit phone video (the
    renderer's former default is 1.5 DN). The model is linear: a phone's
    gamma curve, denoiser and sharpening are not modelled.
    """

    def __init__(self, width: int, height: int, *, seed: int, full_well_e: float = 10_000.0,
                 read_noise_e: float = 3.0, prnu: float = 0.01, dsnu_e: float = 1.0,
                 column_fpn_e: float = 0.5, gain_dn_per_e: float | None = None,
                 black_level_dn: float = 0.0, n_bank: int = 4):
        self.width, self.height = int(width), int(height)
        self.black = float(black_level_dn)
        self.K = float(gain_dn_per_e) if gain_dn_per_e is not None else \
            (255.0 - self.black) / float(full_well_e)
        self.read_noise_e, self.prnu, self.dsnu_e = float(read_noise_e), float(prnu), float(dsnu_e)
        self.column_fpn_e = float(column_fpn_e)
        H, W = self.height, self.width
        rng = _rng(seed, _S_FPN)
        self.prnu_map = (self.prnu * rng.standard_normal((H, W), dtype=np.float32))
        dsnu = self.dsnu_e * rng.standard_normal((H, W), dtype=np.float32)
        col = self.column_fpn_e * rng.standard_normal(W).astype(np.float32)
        self.A = (1.0 + self.prnu_map).astype(np.float32)
        self.B = (self.black * (1.0 - self.A) + self.K * (dsnu + col[None, :])).astype(np.float32)
        self._seed, self._n_bank = int(seed), int(n_bank)
        self._bank = None

    @property
    def conversion_gain(self) -> float:
        """K [DN/e⁻]."""
        return self.K

    def temporal_std_dn(self, level_dn) -> np.ndarray:
        """Expected temporal noise [DN] at a noise-free grey level (before quantisation)."""
        e = np.maximum(np.asarray(level_dn, float) - self.black, 0.0)
        return np.sqrt(self.K * e + (self.K * self.read_noise_e) ** 2)

    @property
    def bank(self) -> np.ndarray:
        if self._bank is None:
            self._bank = _rng(self._seed, _S_BANK).standard_normal(
                (self._n_bank, self.height, self.width), dtype=np.float32)
        return self._bank

    def apply(self, img_float_dn: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One noisy 8-bit frame of a noise-free float image.

        Parameters
        ----------
        img_float_dn : ndarray (height, width)
            Noise-free grey levels [DN], 0–255 (float32 is used as is;
            anything else is converted).
        rng : numpy.random.Generator
            Picks the bank frame and its roll for this frame.

        Returns
        -------
        ndarray (height, width), uint8
        """
        img = np.ascontiguousarray(img_float_dn, dtype=np.float32)
        if img.shape != (self.height, self.width):
            raise ValueError(f"image of shape {img.shape}, the sensor is "
                             f"{(self.height, self.width)}")
        out = np.empty(img.shape, np.uint8)
        b = int(rng.integers(self._n_bank))
        dy, dx = int(rng.integers(self.height)), int(rng.integers(self.width))
        _sensor_frame(img, self.A, self.B, self.bank, b, dy, dx, self.K, self.black,
                      (self.K * self.read_noise_e) ** 2, out)
        return out


# =============================================================================
# 4. frame timing of a phone's variable-frame-rate video
# =============================================================================
class FrameTimes(NamedTuple):
    """What :func:`frame_times` returns: ``times, dropped = frame_times(...)``."""

    times: np.ndarray     #: capture time of every stored frame [s], increasing
    dropped: np.ndarray   #: nominal capture indices that were dropped (below the last stored)

    @property
    def index(self) -> np.ndarray:
        """Nominal capture index k of every stored frame (its time ≈ k / fps)."""
        n = len(self.times) + len(self.dropped)
        return np.delete(np.arange(n), self.dropped)


def frame_times(n_frames: int, fps: float, *, seed: int, jitter_std_s: float = 5.0e-4,
                drop_rate: float = 2.0e-3) -> FrameTimes:
    """Capture times of the frames a phone's variable-frame-rate (VFR) video holds.

    Nominal capture k happens at k / fps plus a white timing jitter
    (Gaussian of std ``jitter_std_s``, truncated at ±0.45 / fps so the
    order never changes); each capture is dropped with probability
    ``drop_rate`` (independently), and the video holds the first
    ``n_frames`` captures that were not dropped — so after a drop every
    later frame is one period later than its position in the file
    suggests. Chunk-seeded: a longer video starts with the same frames.

    Parameters
    ----------
    n_frames : int
        Frames stored in the video.
    fps : float
        Nominal frame rate [1/s].
    seed : int
        Non-negative.
    jitter_std_s : float
        Timing jitter [s]. Default 0.5 ms.
    drop_rate : float
        Probability that a capture is dropped. Default 0.002.

    Returns
    -------
    FrameTimes
        ``times`` (n_frames,) [s] and ``dropped``, the nominal indices that
        were dropped (a named 2-tuple; ``.index`` gives the nominal index of
        every stored frame).

    Notes
    -----
    Sources. Latimer (2014), "SocialSync: sub-frame synchronization in a
    smartphone camera network", MSc thesis, Rice University
    (hdl.handle.net/1911/87803), characterises the statistics of Android
    frame delivery and estimates capture timestamps to within a
    millisecond; Ansari, Wadhwa, Garg & Chen (2019), "Wireless software
    synchronization of multiple distributed cameras", IEEE ICCP, synchronise
    phones' captures to < 250 µs from the sensor timestamps, which bounds
    their noise well below a millisecond. A VFR container
    stores such timestamps. The 0.5 ms jitter (inside the 0.3–1 ms of
    these reports) and the 0.2 % drop rate (a busy encoder's occasional
    drop) are an **engineering judgement**.
    """
    n_frames = int(n_frames)
    if n_frames <= 0:
        return FrameTimes(np.zeros(0), np.zeros(0, np.int64))
    if not 0 <= drop_rate < 1:
        raise ValueError(f"drop_rate must be in [0, 1), got {drop_rate}")
    period = 1.0 / float(fps)
    keep_idx, jit, drops = [], [], []
    n_kept, c = 0, 0
    while n_kept < n_frames:
        rng = _rng(seed, _S_FRAMES, c)
        dropped = rng.random(_FRAME_CHUNK) < drop_rate
        j = np.clip(jitter_std_s * rng.standard_normal(_FRAME_CHUNK), -0.45 * period,
                    0.45 * period)
        k = c * _FRAME_CHUNK + np.arange(_FRAME_CHUNK)
        keep_idx.append(k[~dropped])
        jit.append(j[~dropped])
        drops.append(k[dropped])
        n_kept += int((~dropped).sum())
        c += 1
    idx = np.concatenate(keep_idx)[:n_frames]
    times = idx * period + np.concatenate(jit)[:n_frames]
    dropped = np.concatenate(drops)
    return FrameTimes(times, dropped[dropped < idx[-1]])


# =============================================================================
# 5. painted-steel member texture
# =============================================================================
def _soft_step(d, sigma):
    """0 → 1 across d = 0 (Gaussian-blurred step, σ in the units of d)."""
    return 0.5 * erfc(-np.asarray(d) / (math.sqrt(2.0) * sigma))


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def painted_steel_texture(shape: tuple[int, int], rng: np.random.Generator, *,
                          texel_m: float = 1.5e-3, length_m: float, radius_m: float,
                          pad: int | None = None, paint_albedo: float = 0.52,
                          paint_variation: float = 0.012, paint_scale_m: float = 0.15,
                          fine_variation: float = 0.004, end_features: bool = True,
                          end_ring_m: float = 0.004, bolt_s_m: float = 0.015,
                          bolt_radius_m: float = 0.004, n_bolts: int | None = None,
                          weld_s_m: float = 0.026, weld_width_m: float = 0.006,
                          rust_area_fraction: float = 5.0e-4,
                          rust_radius_m: tuple[float, float] = (0.0015, 0.004),
                          markers: bool = False, marker_size_m: float = 0.02,
                          marker_positions_m: tuple[float, ...] | None = None,
                          marker_angle_rad: float | None = None) -> np.ndarray:
    """Albedo of a painted steel tube: uniform paint, texture only where a truss has it.

    Same conventions as :func:`trussnb.synth.render.speckle_texture`: rows
    are arc length along the member at ``texel_m`` spacing, row r at s = (r
    − pad)·``texel_m`` from end i (so ``pad`` rows lie beyond each end);
    columns are the angle φ = 2π c / n_ang around the axis (periodic, the
    renderer's angle from e2 towards e3, less torsion).

    * **Paint**: ``paint_albedo`` with a very low-contrast large-scale
      variation (std ``paint_variation``, correlation ``paint_scale_m``
      along, first harmonics around) and a faint fine "orange peel" (std
      ``fine_variation``, ~2 texels).
    * **End zones** (both ends, distance s_e from the nearer end): a dark
      ring s_e < ``end_ring_m`` (the end sleeve / joint line); ``n_bolts``
      bolt heads at s_e = ``bolt_s_m`` (dark heads of radius
      ``bolt_radius_m`` on bright washer rings of 2 texels); a weld band
      centred at s_e = ``weld_s_m``, ``weld_width_m`` wide: a darker bead
      with ripples (period ≥ 4 texels) and dark toe lines.
    * **Rust spots / paint chips**: small dark blobs (radius uniform in
      ``rust_radius_m``, slightly elliptical), covering on average
      ``rust_area_fraction`` of the surface.
    * **Markers** (``markers``): black/white quadrant targets of length
      ``marker_size_m`` along the member, centred at the arc lengths
      ``marker_positions_m`` (default: next to both joints, 5.5 cm from each
      end, just beyond the weld; one at mid-length on members shorter than
      15 cm). With ``marker_angle_rad`` None (default) each is a band
      wrapped round the tube, a checker of 2 (along) × 4 (around) fields,
      so an X-corner faces every viewing direction; with an angle, a square
      sticker (``marker_size_m`` wide, 2×2 quadrants) centred at that angle
      (the camera-facing angle is atan2(d·e3, d·e2), d the direction from
      the member to the camera).

    Every edge is a Gaussian-blurred step of σ = 0.7 texel and no feature is
    narrower than 2 texels, so the atlas is anti-alias friendly.

    Parameters
    ----------
    shape : (int, int)
        (rows, n_ang) of the texture.
    rng : numpy.random.Generator
        Draws the paint variation, the bolts' angular phase, the spots.
    texel_m : float
        Texel size [m] (the renderer's TEXEL, 1.5 mm).
    length_m, radius_m : float
        Member length and outer radius [m].
    pad : int or None
        Rows beyond each end; None: (rows − 1 − ceil(L / texel)) / 2, the
        renderer's sizing.
    paint_albedo, paint_variation, paint_scale_m, fine_variation : float
        The paint (albedo, relative std, correlation length [m], std).
    end_features : bool
        Draw the end ring, bolts and welds.
    end_ring_m, bolt_s_m, bolt_radius_m, weld_s_m, weld_width_m : float
        End-zone geometry [m] (defaults: within 1.5–3 cm of the ends).
    n_bolts : int or None
        Bolt heads per end; None: max(2, round(2πr / 50 mm)).
    rust_area_fraction : float
        Mean rusted fraction of the surface. Default 5e-4 (0.05 %).
    rust_radius_m : (float, float)
        Range of a spot's radius [m] (clamped to ≥ 1 texel).
    markers : bool
        Add the quadrant target.
    marker_size_m : float
        A target's length along the member (and a sticker's width) [m].
    marker_positions_m : tuple of float or None
        Arc lengths of the targets' centres [m] (None: near both joints).
    marker_angle_rad : float or None
        None: wrap-around bands; else the angle of a sticker's centre [rad].

    Returns
    -------
    ndarray (rows, n_ang), float32
        Albedo in [0, 1].

    Notes
    -----
    Rust density: ISO 4628-3 (*Paints and varnishes — Evaluation of
    degradation of coatings — Part 3: Assessment of degree of rusting*)
    grades Ri 0–5 by rusted area, Ri 1 = 0.05 %, Ri 2 = 0.5 %, Ri 3 = 1 %,
    Ri 4 = 8 %; the default is Ri 1, a well-kept coat (~5 spots on a 1.5 m,
    15.5 mm tube). Paint albedo ~0.5 (a mid-grey coat) and its variation,
    the end-zone geometry (bolted sleeves and a fillet weld within 1.5–3 cm
    of the ends) and the 2 cm target are an **engineering judgement**.
    """
    rows, n_ang = int(shape[0]), int(shape[1])
    T = float(texel_m)
    L, r = float(length_m), float(radius_m)
    if pad is None:
        pad = (rows - 1 - int(math.ceil(L / T))) // 2
    s = ((np.arange(rows) - pad) * T)[:, None]                    # (rows, 1) [m]
    phi = (2 * np.pi * np.arange(n_ang) / n_ang)[None, :]         # (1, n_ang) [rad]
    sig = 0.7 * T                                                 # edge blur [m]

    # --- paint: large-scale variation along (cubic through knots) and around
    n_knots = max(int(math.ceil((L + 2 * (pad + 2) * T) / paint_scale_m)) + 4, 4)
    knots_s = -(pad + 2) * T + paint_scale_m * (np.arange(n_knots) - 1)
    kv = rng.standard_normal(n_knots)
    along = np.interp(s[:, 0], knots_s, kv)
    along = gaussian_filter1d(along, max(paint_scale_m / T / 3, 1.0), mode="nearest")
    harm = rng.standard_normal(4) * 0.5
    around = harm[0] * np.cos(phi) + harm[1] * np.sin(phi) + \
        0.5 * (harm[2] * np.cos(2 * phi) + harm[3] * np.sin(2 * phi))
    large = along[:, None] + around
    large = (large - large.mean()) / (large.std() + 1e-12)
    fine = rng.standard_normal((rows, n_ang)).astype(np.float32)
    wrapc = np.concatenate([fine[:, -4:], fine, fine[:, :4]], axis=1)
    fine = cv2.GaussianBlur(wrapc, (0, 0), 1.0, borderType=cv2.BORDER_REFLECT)[:, 4:-4]
    fine /= fine.std() + 1e-12
    tex = paint_albedo * (1.0 + paint_variation * large) + fine_variation * fine

    def over(base, value, alpha):
        return base * (1.0 - alpha) + value * alpha

    arc = lambda dphi: r * _wrap(dphi)                         # noqa: E731  (arc offset [m])
    if end_features:
        se = np.minimum(s, L - s)                                  # to the nearer end [m]
        # end ring: the sleeve / joint line (dark)
        tex = over(tex, 0.28, _soft_step(end_ring_m - se, sig))
        # bolts: dark heads on bright washer rings, n per end, diametrically spread
        nb = n_bolts if n_bolts is not None else max(2, int(round(2 * np.pi * r / 0.05)))
        rb = max(bolt_radius_m, 1.5 * T)
        ring = 2.0 * T
        phase = rng.uniform(0, 2 * np.pi)
        for end_s in (bolt_s_m, L - bolt_s_m):
            for k in range(nb):
                d = np.hypot(s - end_s, arc(phi - phase - 2 * np.pi * k / nb))
                tex = over(tex, 0.72, _soft_step(rb + ring - d, sig))
                tex = over(tex, 0.20, _soft_step(rb - d, sig))
        # weld bead: darker, rippled around the circumference, dark toe lines
        lam = max(4 * T, 0.005)
        n_rip = max(int(round(2 * np.pi * r / lam)), 1)
        hw = max(weld_width_m / 2, 1.5 * T)
        for cen in (weld_s_m, L - weld_s_m):
            ds = np.abs(s - cen)
            bead = _soft_step(hw - ds, sig)
            ripple = 0.06 * np.cos(n_rip * phi + 2 * np.pi * (s - cen) / (2 * lam))
            tex = over(tex, 0.42 + ripple, bead)
            toe = np.exp(-0.5 * ((ds - hw) / (1.0 * T)) ** 2)       # 2-texel-wide dark lines
            tex = over(tex, 0.25, 0.8 * toe)
    # rust spots / paint chips
    if rust_area_fraction > 0:
        r_lo, r_hi = max(rust_radius_m[0], T), max(rust_radius_m[1], T)
        mean_area = np.pi * (r_lo ** 2 + r_lo * r_hi + r_hi ** 2) / 3
        n_spots = rng.poisson(rust_area_fraction * L * 2 * np.pi * r / mean_area)
        for _ in range(n_spots):
            s0, p0 = rng.uniform(0, L), rng.uniform(0, 2 * np.pi)
            rad = rng.uniform(r_lo, r_hi)
            ax, ang = rng.uniform(0.7, 1.3), rng.uniform(0, np.pi)
            ds, da = s - s0, arc(phi - p0)
            u = (ds * np.cos(ang) + da * np.sin(ang)) * ax
            v = (-ds * np.sin(ang) + da * np.cos(ang)) / ax
            d = np.hypot(u, v)
            tex = over(tex, rng.uniform(0.15, 0.28), _soft_step(rad - d, sig))
    if markers:
        half = marker_size_m / 2
        if marker_positions_m is None:
            marker_positions_m = (0.055, L - 0.055) if L >= 0.15 else (L / 2,)
        for sc in marker_positions_m:
            ds = s - sc
            if marker_angle_rad is None:          # a band: 4 fields around, 2 along
                inside = _soft_step(half - np.abs(ds), sig) * np.ones_like(phi)
                ang = 0.5 * r * np.sin(2 * phi)    # ≈ signed arc to the nearest of the 4 borders
                qa = 2 * _soft_step(ang, sig) - 1
            else:                                  # a sticker facing marker_angle_rad
                da = arc(phi - marker_angle_rad)
                inside = _soft_step(half - np.abs(ds), sig) * _soft_step(half - np.abs(da), sig)
                qa = 2 * _soft_step(da, sig) - 1
            q = (2 * _soft_step(ds, sig) - 1) * qa                    # ±1 quadrants
            tex = over(tex, 0.485 - 0.435 * q, inside)
    return np.clip(tex, 0.0, 1.0).astype(np.float32)


# =============================================================================
# 6. static site background
# =============================================================================
def _soft_background(width: int, height: int, rng: np.random.Generator) -> np.ndarray:
    """Out-of-focus scenery of the kind :func:`trussnb.synth.render.background_image`
    makes (not imported: the renderer is to import this module), its wide blurs done on
    coarse grids."""
    k = width / 1920.0
    out = np.zeros((height, width), np.float32)
    for scale, amp in ((120, 40.0), (40, 22.0), (12, 12.0), (4, 6.0)):
        s = max(scale * k, 0.8)
        f = max(s / 4.0, 1.0)      # a wide blur is done on a grid 4 samples per σ, upsampled
        h, w = max(int(round(height / f)), 2), max(int(round(width / f)), 2)
        n = cv2.GaussianBlur(rng.standard_normal((h, w)).astype(np.float32), (0, 0), s / f)
        if (h, w) != (height, width):
            n = cv2.resize(n, (width, height), interpolation=cv2.INTER_CUBIC)
        out += amp * n / (n.std() + 1e-9)
    out += 150.0 - 45.0 * np.linspace(0.0, 1.0, height, dtype=np.float32)[:, None]
    return cv2.GaussianBlur(out, (0, 0), max(2.0 * k, 0.6))


def _box(u, v, x0, y0, x1, y1):
    """Exact pixel coverage of the axis-aligned box [x0, x1] × [y0, y1] (pixel centres at
    integers, each pixel a unit square)."""
    cx = np.clip(np.minimum(u + 0.5, x1) - np.maximum(u - 0.5, x0), 0.0, 1.0)
    cy = np.clip(np.minimum(v + 0.5, y1) - np.maximum(v - 0.5, y0), 0.0, 1.0)
    return (cy * cx).astype(np.float32)


def site_background(width: int, height: int, rng: np.random.Generator, *,
                    base: np.ndarray | None = None,
                    abutments: tuple[str, ...] = ("left", "right"),
                    abutment_width_frac: float = 0.12, abutment_top_frac: float = 0.70,
                    ground: bool = True, ground_frac: float = 0.88, sign: bool = True,
                    sign_box_frac: tuple[float, float, float, float] = (0.03, 0.06, 0.15, 0.17),
                    psf_sigma_px: float = 0.6) -> tuple[np.ndarray, np.ndarray]:
    """A static site: soft scenery plus an abutment, ground and a sign with good corners.

    Drawn by exact pixel coverage of axis-aligned boxes (and a per-column
    soft edge for the ground line), then blurred by the optics' PSF, so the
    corners are sharp, anti-aliased and exactly where the returned points
    say.

    * **Abutments** (one per entry of ``abutments``, "left"/"right", at the
      image's bottom corners): a concrete front face (grey ~150, fine
      aggregate texture, a formwork panel joint, a grid of dark tie holes)
      from ``abutment_top_frac``·H down, ``abutment_width_frac``·W wide; a
      brighter bearing shelf above it (lit from above), a dark side face on
      its inner side and a bearing plinth on the shelf.
    * **Ground** (``ground``): dark, high-frequency vegetation below a
      wavy line around ``ground_frac``·H. (Real vegetation moves in the
      wind: no static point is put on it.)
    * **Sign** (``sign``): a white panel with a black border and black
      "letters" (bars) inside ``sign_box_frac`` = (u0, v0, u1, v1) as
      fractions of (W, H), on a thin grey post.

    Parameters
    ----------
    width, height : int
        Image size [px]. Sizes scale with width / 1920.
    rng : numpy.random.Generator
        Draws the scenery, the textures and the letters.
    base : ndarray (height, width) or None
        Soft scenery to draw on (e.g. the renderer's ``background_image``);
        None: the same kind, drawn here from ``rng``.
    abutments : tuple of str
        Which bottom corners get an abutment.
    abutment_width_frac, abutment_top_frac : float
        Front face width (fraction of W) and top (fraction of H).
    ground : bool
        Draw the ground/vegetation band.
    ground_frac : float
        Mean height of the ground line (fraction of H).
    sign : bool
        Draw the sign.
    sign_box_frac : (float, float, float, float)
        The sign panel (u0, v0, u1, v1), fractions of (W, H).
    psf_sigma_px : float
        Final Gaussian blur [px of a 1920-wide image].

    Returns
    -------
    image : ndarray (height, width), float32
        Grey levels (0–255).
    static_points : ndarray (n, 2)
        (u, v) [px] of strong static corners: the sign's four inner border
        corners and, per abutment, the shelf's inner corner (front face,
        shelf and side face meet) and the plinth's two bottom corners on the
        shelf.

    Notes
    -----
    Layout, sizes and grey levels are an **engineering judgement** (a site
    as seen from a tripod beside a short span); the points are corners of
    three-region junctions or of a high-contrast frame, so their minimum
    eigenvalue of the structure tensor (Shi & Tomasi 1994, "Good features
    to track", CVPR) is far above the scene's median.
    """
    W, H = int(width), int(height)
    k = W / 1920.0
    img = _soft_background(W, H, rng) if base is None else \
        np.array(base, dtype=np.float32, copy=True)
    if img.shape != (H, W):
        raise ValueError(f"base of shape {img.shape}, expected {(H, W)}")
    points = []

    def region(x0, y0, x1, y1):
        """Pixel window covering [x0, x1] × [y0, y1] (clipped) and its pixel centres."""
        c0, c1 = max(int(math.floor(x0)) - 1, 0), min(int(math.ceil(x1)) + 2, W)
        r0, r1 = max(int(math.floor(y0)) - 1, 0), min(int(math.ceil(y1)) + 2, H)
        u = np.arange(c0, c1, dtype=np.float64)[None, :]
        v = np.arange(r0, r1, dtype=np.float64)[:, None]
        return (slice(r0, r1), slice(c0, c1)), u, v

    def texture(shape, scale_px, amp):
        n = rng.standard_normal(shape).astype(np.float32)
        n = cv2.GaussianBlur(n, (0, 0), max(scale_px * k, 0.6))
        return amp * n / (n.std() + 1e-9)

    def box(x0, y0, x1, y1, value, tex=()):
        """Paint a box by its exact pixel coverage: value plus textures ((scale, amp), ...)."""
        win, u, v = region(x0, y0, x1, y1)
        if u.size == 0 or v.size == 0:
            return
        alpha = _box(u, v, x0, y0, x1, y1)
        val = np.float32(value)
        for scale, amp in tex:
            val = val + texture(alpha.shape, scale, amp)
        img[win] = img[win] * (1.0 - alpha) + val * alpha

    if ground:
        xs = np.arange(W)
        line = ground_frac * H + k * (6 * np.sin(2 * np.pi * xs / (W / 2.3) + rng.uniform(0, 6))
                                      + 4 * np.sin(2 * np.pi * xs / (W / 7.1) + rng.uniform(0, 6)))
        jag = cv2.GaussianBlur(rng.standard_normal((1, W)).astype(np.float32), (0, 0),
                               max(3 * k, 0.8))[0]
        line = line + 5 * k * jag / (jag.std() + 1e-9)
        r0 = max(int(line.min()) - 1, 0)
        v = np.arange(r0, H, dtype=np.float64)[:, None]
        alpha = np.clip(v - line[None, :] + 0.5, 0.0, 1.0).astype(np.float32)
        veg = 82.0 + texture(alpha.shape, 1.0, 14.0) + texture(alpha.shape, 6.0, 10.0) \
            + (10.0 * (v - H) / H).astype(np.float32)
        img[r0:] = img[r0:] * (1.0 - alpha) + veg * alpha
    if sign:
        u0, v0, u1, v1 = (sign_box_frac[0] * W, sign_box_frac[1] * H,
                          sign_box_frac[2] * W, sign_box_frac[3] * H)
        post_w = max(6 * k, 2.0)
        pc = 0.5 * (u0 + u1)
        box(pc - post_w / 2, v1, pc + post_w / 2, ground_frac * H + 10 * k, 105.0, ((1.0, 4.0),))
        box(u0, v0, u1, v1, 28.0)                                    # black border
        bw = max(0.07 * min(u1 - u0, v1 - v0), 3.0)
        iu0, iv0, iu1, iv1 = u0 + bw, v0 + bw, u1 - bw, v1 - bw
        box(iu0, iv0, iu1, iv1, 228.0)                               # white panel
        # two lines of "letters": black bars of random widths
        lh = (iv1 - iv0) / 5
        for line_top in (iv0 + lh, iv0 + 3 * lh):
            x = iu0 + 0.6 * lh
            while True:
                wl = rng.uniform(0.35, 0.9) * lh
                if x + wl > iu1 - 0.6 * lh:
                    break
                box(x, line_top, x + wl, line_top + lh, 28.0)
                x += wl + rng.uniform(0.3, 0.5) * lh
        points += [(iu0, iv0), (iu1, iv0), (iu0, iv1), (iu1, iv1)]
    for side in abutments:
        if side not in ("left", "right"):
            raise ValueError(f"abutments: 'left' or 'right', got {side!r}")
        aw, top = abutment_width_frac * W, abutment_top_frac * H
        shelf, side_w = 0.025 * H, 0.018 * W
        pw, ph = 0.35 * aw, 0.03 * H
        if side == "left":
            x0, x1 = -10.0, aw                                   # front face spans [x0, x1]
            sx0, sx1 = x1, x1 + side_w                           # side face, inner side
            px0 = x1 - 0.12 * aw - pw
        else:
            x0, x1 = W - aw, W + 10.0
            sx0, sx1 = x0 - side_w, x0
            px0 = x0 + 0.12 * aw
        box(x0, top, x1, H + 10, 150.0, ((0.8, 6.0), (12.0, 6.0)))   # concrete front face
        # formwork panel joint (a thin dark line) and tie holes in a grid
        jy = top + 0.45 * (H - top)
        box(x0, jy - 1.0 * k, x1, jy + 1.0 * k, 130.0)
        step = 0.33 * aw
        hr = max(2.5 * k, 1.2)
        for hx in np.arange(min(x0, x1) + 0.5 * step, max(x0, x1) - 0.3 * step, step):
            for hy in (top + 0.25 * (H - top), top + 0.7 * (H - top)):
                win, u, v = region(hx - hr, hy - hr, hx + hr, hy + hr)
                if u.size == 0 or v.size == 0:
                    continue
                alpha = np.clip(hr - np.hypot(u - hx, v - hy) + 0.5, 0.0, 1.0)
                img[win] = img[win] * (1.0 - alpha) + 70.0 * alpha
        box(x0, top - shelf, x1, top, 222.0, ((0.8, 3.0),))           # lit bearing shelf
        box(sx0, top - shelf, sx1, H + 10, 75.0, ((0.8, 3.0),))       # shaded side face
        # bearing plinth on the shelf: its front (dark) and its lit top
        ptop = top - shelf - ph
        box(px0, ptop, px0 + pw, top - 0.4 * shelf, 105.0)
        box(px0, ptop - 0.3 * ph, px0 + pw, ptop, 200.0)
        inner = x1 if side == "left" else x0
        points += [(inner, top), (px0, top - 0.4 * shelf), (px0 + pw, top - 0.4 * shelf)]
    img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), max(psf_sigma_px * k, 0.3))
    pts = np.array(points, dtype=float).reshape(-1, 2)
    return np.clip(img, 0.0, 255.0).astype(np.float32), pts


# =============================================================================
# 7. lens distortion (Brown–Conrady, OpenCV order)
# =============================================================================
def lens_distortion_presets() -> dict[str, dict]:
    """Two published lens classes as OpenCV distortion vectors (k1, k2, p1, p2, k3).

    Returns
    -------
    dict
        name → {"k": ndarray (5,), "source": str}:

        * ``"action"`` (an action camera): strong barrel, k = (−0.26, 0.08, 0, 0, 0) —
          the GoPro HERO4 entries of the Argus camera-calibration database
          (Jackson, Evangelista, Ray & Hedrick 2016, "3D for the people:
          multi-camera motion capture in the field with consumer-grade
          cameras and open source software", Biology Open 5:1334–1342;
          argus.web.unc.edu), e.g. k1 = −0.258, k2 = 0.081 (2.7K, f ≈ 1788
          px); its 720p narrow modes reach k1 ≈ −0.31…−0.36, k2 ≈
          0.17…0.28. The wide (fisheye) modes are not fitted well by this
          model (Argus's own note) and are not covered.
        * ``"standard"``: a normal lens or a phone's main camera after the
          ISP's distortion correction, k = (−0.03, 0.01, 0, 0, 0) — an
          **engineering judgement** (residual |k1| of a few 1e-2).

        Both in normalised coordinates (x = X/Z, y = Y/Z), the model of
        Brown (1971, "Close-range camera calibration", Photogrammetric
        Engineering 37:855–866) after Conrady (1919), as OpenCV's
        ``projectPoints`` applies it.
    """
    return {
        "action": {
            "k": np.array([-0.26, 0.08, 0.0, 0.0, 0.0]),
            "source": "Argus calibration database (Jackson et al. 2016, Biology Open 5:1334), "
                      "GoPro HERO4: k1 -0.258, k2 0.081",
        },
        "standard": {
            "k": np.array([-0.03, 0.01, 0.0, 0.0, 0.0]),
            "source": "engineering judgement: a normal lens / a phone's ISP-corrected main "
                      "camera",
        },
    }


def _coeffs(k) -> tuple[float, float, float, float, float]:
    k = np.asarray(k, dtype=float).ravel()
    if k.size not in (4, 5):
        raise ValueError(f"distortion: 4 or 5 coefficients (k1, k2, p1, p2[, k3]), got {k.size}")
    k1, k2, p1, p2 = k[:4]
    k3 = k[4] if k.size == 5 else 0.0
    return float(k1), float(k2), float(p1), float(p2), float(k3)


def distort_normalised(xn, yn, k) -> tuple[np.ndarray, np.ndarray]:
    """Apply Brown–Conrady distortion to normalised coordinates (OpenCV's model).

    x_d = x R + 2 p1 x y + p2 (r² + 2x²),  y_d = y R + p1 (r² + 2y²) + 2 p2 x y,
    R = 1 + k1 r² + k2 r⁴ + k3 r⁶, r² = x² + y².

    Parameters
    ----------
    xn, yn : array_like
        Undistorted normalised coordinates (X/Z, Y/Z).
    k : array_like
        (k1, k2, p1, p2[, k3]).

    Returns
    -------
    (ndarray, ndarray)
        Distorted normalised coordinates.
    """
    k1, k2, p1, p2, k3 = _coeffs(k)
    x, y = np.asarray(xn, float), np.asarray(yn, float)
    r2 = x * x + y * y
    rad = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return xd, yd


def undistort_normalised(xd, yd, k, *, tol: float = 1e-13, max_iter: int = 50
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Invert :func:`distort_normalised` (Newton's method on the 2×2 Jacobian).

    Starts from OpenCV's fixed-point guess and iterates Newton steps until
    every point's residual |distort(x) − x_d| < ``tol`` (quadratic
    convergence: a few steps to ~1e-15). Points where it does not converge
    (beyond the radius where the distortion folds) come back as NaN.

    Parameters
    ----------
    xd, yd : array_like
        Distorted normalised coordinates.
    k : array_like
        (k1, k2, p1, p2[, k3]).
    tol : float
        Residual to reach (normalised units).
    max_iter : int
        Newton steps at most.

    Returns
    -------
    (ndarray, ndarray)
        Undistorted normalised coordinates.
    """
    k1, k2, p1, p2, k3 = _coeffs(k)
    xd, yd = np.broadcast_arrays(np.asarray(xd, float), np.asarray(yd, float))
    x, y = xd.copy(), yd.copy()
    for _ in range(5):                       # OpenCV's fixed-point start
        r2 = x * x + y * y
        rad = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        x, y = (xd - dx) / rad, (yd - dy) / rad
    done = np.zeros(x.shape, bool)
    for _ in range(max_iter):
        r2 = x * x + y * y
        rad = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        drad = k1 + r2 * (2 * k2 + 3 * k3 * r2)              # dR / d(r²)
        fx = x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) - xd
        fy = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y - yd
        done = np.hypot(fx, fy) < tol
        if done.all():
            break
        jxx = rad + 2 * x * x * drad + 2 * p1 * y + 6 * p2 * x
        jyy = rad + 2 * y * y * drad + 6 * p1 * y + 2 * p2 * x
        jxy = 2 * x * y * drad + 2 * p1 * x + 2 * p2 * y
        det = jxx * jyy - jxy * jxy
        with np.errstate(divide="ignore", invalid="ignore"):
            sx = (jyy * fx - jxy * fy) / det
            sy = (jxx * fy - jxy * fx) / det
        x = np.where(done, x, x - sx)
        y = np.where(done, y, y - sy)
    bad = ~done
    if bad.any():
        x, y = np.where(bad, np.nan, x), np.where(bad, np.nan, y)
    return x, y


def checkerboard_views(K: np.ndarray, k, size: tuple[int, int], *, n_views: int = 12,
                       pattern: tuple[int, int] = (9, 6), square_m: float = 0.03,
                       seed: int = 0, supersample: int = 2, noise_sigma: float = 1.5
                       ) -> list[np.ndarray]:
    """Frames of a printed checkerboard held in front of the camera, seen through its lens.

    What a user films once to calibrate a camera's lens (OpenCV's
    ``calibrateCamera``; Zhang 2000, "A flexible new technique for camera
    calibration", IEEE TPAMI 22:1330): a flat board of (pattern + 1)
    squares with a white margin, 0.30–0.45 of the frame's height across, tilted up to ±35° and
    placed so that over the views it covers the frame to its corners,
    where the distortion is largest (each view in one cell of a 4 × 3 grid
    of the frame, the whole board and its margin inside the frame).

    Each pixel is the mean of ``supersample``² sub-pixel rays: a ray's
    distorted normalised position is undistorted (the lens of ``k``, the
    camera's own, :func:`undistort_normalised`), intersected with the
    board's plane and coloured; then the optics' blur (σ 0.6 px), grey
    noise and 8-bit rounding.

    Parameters
    ----------
    K : ndarray (3, 3)
        The camera's intrinsic matrix [px].
    k : array_like
        Its lens (k1, k2, p1, p2[, k3]).
    size : (int, int)
        (width, height) [px].
    n_views, pattern, square_m, seed, supersample, noise_sigma
        Views; inner corners (columns, rows); square side [m]; the poses'
        and noise's seed; sub-pixel rays per axis; noise std [grey levels].

    Returns
    -------
    list of ndarray (height, width) uint8
    """
    from scipy import ndimage

    W, H = int(size[0]), int(size[1])
    rng = np.random.default_rng([int(seed), 61])
    s = int(supersample)
    off = (np.arange(s) + 0.5) / s - 0.5
    gu = (np.arange(W)[None, :, None, None] + off[None, None, None, :])
    gv = (np.arange(H)[:, None, None, None] + off[None, None, :, None])
    gu, gv = np.broadcast_arrays(gu, gv)
    x, y = undistort_normalised((gu - K[0, 2]) / K[0, 0], (gv - K[1, 2]) / K[1, 1], k)
    nx, ny = pattern[0] + 1, pattern[1] + 1
    bw, bh = nx * square_m, ny * square_m
    f = float(K[0, 0])
    views = []
    # board centres spread over a 3 × 4 grid of the frame (then at random within a cell)
    cells = [(i, j) for j in range(3) for i in range(4)]
    for v in range(n_views):
        i, j = cells[v % len(cells)]
        for _ in range(200):                 # a pose whose board lies inside the frame
            span = rng.uniform(0.30, 0.45) * H          # the board's larger side [px]
            dist = max(bw, bh) * f / span
            cu = (i + rng.uniform(0.0, 1.0)) / 4 * W
            cv_ = (j + rng.uniform(0.0, 1.0)) / 3 * H
            centre = dist * np.array([(cu - K[0, 2]) / f, (cv_ - K[1, 2]) / K[1, 1], 1.0])
            ax, ay, az = np.radians(rng.uniform(-35, 35, 3) * np.array([1, 1, 0.5]))
            Rx = np.array([[1, 0, 0], [0, np.cos(ax), -np.sin(ax)],
                           [0, np.sin(ax), np.cos(ax)]])
            Ry = np.array([[np.cos(ay), 0, np.sin(ay)], [0, 1, 0],
                           [-np.sin(ay), 0, np.cos(ay)]])
            Rz = np.array([[np.cos(az), -np.sin(az), 0], [np.sin(az), np.cos(az), 0],
                           [0, 0, 1]])
            R = Rz @ Ry @ Rx
            ex, ey, n = R[:, 0], R[:, 1], R[:, 2]
            corners = np.array([centre + sa * (0.5 * bw + square_m) * ex +
                                sb * (0.5 * bh + square_m) * ey
                                for sa in (-1, 1) for sb in (-1, 1)])
            xd, yd = distort_normalised(corners[:, 0] / corners[:, 2],
                                        corners[:, 1] / corners[:, 2], k)
            uc, vc = xd * f + K[0, 2], yd * K[1, 1] + K[1, 2]
            if uc.min() > 8 and vc.min() > 8 and uc.max() < W - 9 and vc.max() < H - 9:
                break
        origin = centre - 0.5 * bw * ex - 0.5 * bh * ey
        img = np.empty((H, W))
        for r0 in range(0, H, 128):          # in row blocks: a few tens of MB at a time
            xs, ys = x[r0:r0 + 128], y[r0:r0 + 128]
            with np.errstate(invalid="ignore", divide="ignore"):
                t = (n @ origin) / (n[0] * xs + n[1] * ys + n[2])
                px, py, pz = t * xs - origin[0], t * ys - origin[1], t - origin[2]
                a = px * ex[0] + py * ex[1] + pz * ex[2]
                b = px * ey[0] + py * ey[1] + pz * ey[2]
                inside = (a >= 0) & (a < bw) & (b >= 0) & (b < bh) & (t > 0)
                margin = (a >= -square_m) & (a < bw + square_m) & (b >= -square_m) & \
                    (b < bh + square_m) & (t > 0)
                dark = (np.floor(a / square_m) + np.floor(b / square_m)) % 2 == 0
            val = np.where(margin, 225.0, 90.0)
            val = np.where(inside & dark, 25.0, val)
            img[r0:r0 + 128] = val.mean(axis=(2, 3))
        img = ndimage.gaussian_filter(img, 0.6)
        img = img + rng.normal(0.0, noise_sigma, img.shape)
        views.append(np.clip(np.rint(img), 0, 255).astype(np.uint8))
    return views
