"""The sensor after EMVA 1288: shot, read, PRNU, DSNU and column noise, 8-bit
quantisation (:class:`SensorNoise` and its numba kernels)."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from trussnb.synth.site._seeding import _S_BANK, _S_FPN, _rng

__all__ = ["SensorNoise"]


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
        """Expected temporal noise [DN] at a noise-free grey level (before quantisation).

        Parameters
        ----------
        level_dn : array_like
            Noise-free grey levels [DN].

        Returns
        -------
        ndarray
            √(K e + (K σ_read)²) [DN], e the level above the black level.
        """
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
