"""Operational modal analysis: FDD, EFDD, MAC and correlation (the paper's §3.4–3.5).

Frequency-domain decomposition (Brincker, Zhang & Andersen 2000): the
cross-spectral density matrix G(f) of the measured channels (Welch, Hann
window) is decomposed by SVD at every frequency, G = U S Uᴴ; near a
well-separated mode the first singular value s₁(f) is the mode's SDOF
auto-spectrum and u₁ its shape. FDD reads the frequency at the peak of s₁
(one bin, fs / nperseg) and the shape as u₁ there.

Beyond the bin, EFDD (Brincker, Ventura & Andersen 2001): the SDOF bell —
the frequencies around the peak whose u₁ has MAC ≥ ``mac_bell`` with the
peak's — is taken back to the time domain by an inverse FFT; the zero
crossings of that SDOF correlation function give the damped frequency and
its logarithmic decrement the damping.

MAC (Eq. in Pastor et al. 2012) and the correlation coefficient of Eq. 12.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

__all__ = ["ModalIDError", "cross_spectral_matrix", "fdd", "pick_peak", "efdd", "mac",
           "correlation_coefficient", "ModeEstimate", "identify_modes"]


class ModalIDError(ValueError):
    """The record cannot be analysed (too short, NaNs …)."""


def _check(y: np.ndarray, nperseg: int) -> np.ndarray:
    y = np.asarray(y, float)
    if y.ndim == 1:
        y = y[:, None]
    if y.ndim != 2:
        raise ModalIDError(f"need a record of shape (time, channel), got {y.shape}")
    if not np.isfinite(y).all():
        bad = np.flatnonzero(~np.isfinite(y).all(0))
        raise ModalIDError(f"the record has NaN or infinite samples in channels "
                           f"{bad.tolist()}")
    if len(y) < nperseg:
        raise ModalIDError(f"the record has {len(y)} samples, fewer than the segment length "
                           f"{nperseg}")
    return y


def cross_spectral_matrix(y: np.ndarray, fs: float, *, nperseg: int = 512
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Welch CSD matrix G (n_freq, ch, ch) of a record y (time, ch); Hann, 50 % overlap."""
    y = _check(y, nperseg)
    x = y.T
    f, G = signal.csd(x[:, None, :], x[None, :, :], fs=fs, window="hann", nperseg=nperseg,
                      noverlap=nperseg // 2, detrend="constant", axis=-1)
    return f, np.moveaxis(G, -1, 0)


def fdd(y: np.ndarray, fs: float, *, nperseg: int = 512
        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frequencies, singular values (n_freq, ch) and first singular vectors (n_freq, ch)."""
    f, G = cross_spectral_matrix(y, fs, nperseg=nperseg)
    U, S, _ = np.linalg.svd(G)
    return f, S, U[:, :, 0]


def mac(a: np.ndarray, b: np.ndarray) -> float:
    """Modal assurance criterion |aᴴb|² / ((aᴴa)(bᴴb)) of two shapes."""
    a, b = np.asarray(a).ravel(), np.asarray(b).ravel()
    return float(np.abs(np.vdot(a, b)) ** 2 / (np.vdot(a, a).real * np.vdot(b, b).real))


def correlation_coefficient(exact: np.ndarray, est: np.ndarray) -> float:
    """Eq. 12: ρ = 1/(n−1) Σ ((y_exact − μ)/σ)((y_est − μ)/σ), σ with n − 1."""
    a, b = np.asarray(exact, float).ravel(), np.asarray(est, float).ravel()
    n = len(a)
    za = (a - a.mean()) / a.std(ddof=1)
    zb = (b - b.mean()) / b.std(ddof=1)
    return float(np.sum(za * zb) / (n - 1))


def _real_shape(u: np.ndarray) -> np.ndarray:
    """Rotate a complex singular vector to its best real form, largest entry positive."""
    u = np.asarray(u)
    k = np.argmax(np.abs(u))
    r = np.real(u * np.exp(-1j * np.angle(u[k])))
    return r / np.linalg.norm(r)


def pick_peak(f: np.ndarray, s1: np.ndarray, u1: np.ndarray, band: tuple[float, float], *,
              reference_shape: np.ndarray | None = None, min_mac: float = 0.0) -> int:
    """Index of the mode's FDD peak in ``band`` [Hz].

    Local maxima of s₁ in the band are candidates; with a ``reference_shape``
    (e.g. the FE model's vertical mode at the channels) a candidate must
    reach ``min_mac`` with it, and the highest s₁ among those wins — so a
    neighbouring mode of another shape (the lateral–torsional one next to the
    second vertical mode) is passed over even when its peak is higher.
    """
    inb = np.flatnonzero((f >= band[0]) & (f <= band[1]))
    if len(inb) == 0:
        raise ModalIDError(f"no frequency line in the band {band} Hz")
    s = s1[inb]
    peaks = [i for i in range(len(inb)) if (i == 0 or s[i] >= s[i - 1])
             and (i == len(inb) - 1 or s[i] >= s[i + 1])]
    cands = [inb[i] for i in peaks]
    if reference_shape is not None:
        good = [k for k in cands if mac(_real_shape(u1[k]), reference_shape) >= min_mac]
        if good:
            cands = good
        else:
            import warnings

            warnings.warn(f"no peak in {band[0]:.2f}-{band[1]:.2f} Hz resembles the expected "
                          f"shape (MAC >= {min_mac}); taking the highest peak", stacklevel=2)
    return int(max(cands, key=lambda k: s1[k]))


def efdd(f: np.ndarray, s1: np.ndarray, u1: np.ndarray, k_peak: int, fs: float, *,
         mac_bell: float = 0.8, max_half_width: float = 0.1, amp_range=(0.9, 0.25)
         ) -> tuple[float, float]:
    """EFDD frequency [Hz] and damping ratio of the mode peaking at ``k_peak``.

    The SDOF bell — lines around the peak whose singular vector has MAC ≥
    ``mac_bell`` with the peak's, at most ``max_half_width`` × f_peak away —
    is inverse-transformed to an SDOF correlation function. Its extremes
    between ``amp_range`` of the largest (Brincker's practice: past the
    start, before the noise floor) give the damping by the logarithmic
    decrement, and a line through the zero-crossing times in that stretch
    the damped frequency; f_n = f_d / sqrt(1 − ζ²).
    """
    ref = u1[k_peak]
    df = f[1] - f[0]
    span = max(2, int(max_half_width * f[k_peak] / df))
    lo = hi = k_peak
    while lo > 1 and k_peak - lo < span and mac(u1[lo - 1], ref) >= mac_bell:
        lo -= 1
    while hi < len(f) - 2 and hi - k_peak < span and mac(u1[hi + 1], ref) >= mac_bell:
        hi += 1
    bell = np.zeros(len(f))
    bell[lo:hi + 1] = s1[lo:hi + 1]
    r = np.fft.irfft(bell)                       # SDOF correlation function
    r = r[: len(r) // 2]
    dt = 1.0 / fs
    sgn = np.sign(r)
    zc = np.flatnonzero(sgn[1:] * sgn[:-1] < 0)
    if len(zc) < 6:
        raise ModalIDError("the SDOF correlation function has too few zero crossings")
    tz = (zc + r[zc] / (r[zc] - r[zc + 1])) * dt          # interpolated crossing times
    ext = np.array([np.max(np.abs(r[a:b + 1])) for a, b in zip(zc[:-1], zc[1:])])
    top = ext[0]
    use = np.flatnonzero((ext <= amp_range[0] * top) & (ext >= amp_range[1] * top))
    if len(use) < 3:
        use = np.arange(min(len(ext), 6))
    use = np.arange(use[0], use[-1] + 1)
    slope = np.polyfit(use, np.log(ext[use]), 1)[0]       # ln decrement per half period
    delta = -2.0 * slope
    zeta = delta / np.sqrt(4 * np.pi**2 + delta**2)
    k = np.arange(use[0], use[-1] + 2)
    half_period = np.polyfit(k, tz[k], 1)[0]
    fd = 1.0 / (2.0 * half_period)
    return float(fd / np.sqrt(1 - zeta**2)), float(zeta)


@dataclass(frozen=True)
class ModeEstimate:
    """One identified mode."""

    frequency_fdd: float
    frequency_efdd: float
    damping_efdd: float
    shape: np.ndarray
    peak_index: int


def identify_modes(y: np.ndarray, fs: float, bands, *, nperseg: int = 512,
                   reference_shapes=None, min_mac: float = 0.5) -> list[ModeEstimate]:
    """FDD + EFDD of the modes in ``bands`` ([(lo, hi), …] Hz) of a record (time, ch)."""
    f, S, U = fdd(y, fs, nperseg=nperseg)
    out = []
    for m, band in enumerate(bands):
        ref = None if reference_shapes is None else reference_shapes[m]
        k = pick_peak(f, S[:, 0], U, band, reference_shape=ref, min_mac=min_mac)
        fe, ze = efdd(f, S[:, 0], U, k, fs)
        out.append(ModeEstimate(float(f[k]), fe, ze, _real_shape(U[k]), k))
    return out
