"""Operational modal analysis: FDD, EFDD, MAC and correlation (the paper's §3.4–3.5).

Frequency-domain decomposition (Brincker, Zhang & Andersen 2000): the
cross-spectral density matrix G(f) of the measured channels (Welch, Hann
window) is decomposed by SVD at every frequency, G = U S Uᴴ; near a
well-separated mode the first singular value s₁(f) is the mode's SDOF
auto-spectrum and u₁ its shape. FDD reads the frequency at the peak (one
bin, fs / nperseg) and the shape as the singular vector there.

Beyond the bin, EFDD (Brincker, Ventura & Andersen 2001): the SDOF bell
around the peak is taken back to the time domain by an inverse FFT and the
SDOF correlation function gives the frequency and the damping.

Two pickers and two EFDD variants are kept (``method`` of
:func:`identify_modes`):

``"classic"``
    The first implementation: the highest peak of s₁ in the band whose u₁
    reaches a MAC threshold with the FE prior's shape; the bell is the
    lines whose u₁ has MAC ≥ 0.8 with the peak's; the frequency from a line
    through the zero-crossing times of the correlation function.
``"robust"`` (default)
    Made for close modes — the truss's second vertical mode V2 has a
    lateral–torsional neighbour 0.45–0.7 Hz below it, and the third (V3)
    one 2.5 Hz above it (at sensor level nearly V3's shape, MAC 0.996), at
    the Nyquist frequency:

    1. *MAC-tracked spectrum* (:func:`tracked_spectrum`): at each line the
       singular vector among the first ``n_sv`` that best resembles the FE
       prior's vertical shape, and its singular value — where the neighbour
       dominates s₁, the vertical mode is followed into s₂.
    2. *Picking* (:func:`pick_mode`): lines whose tracked vector has MAC <
       ``min_mac`` (0.8) with the prior are gated out, the rest smoothed
       over three lines (¼, ½, ¼: with a few Welch averages the top of a
       lightly damped peak is flat and noisy over 2–3 lines) and the
       highest local maximum wins — a higher neighbour of another shape, or
       its flank, cannot take the pick (the classic MAC ≥ 0.5 test on the
       peaks lets a neighbour with MAC 0.6 through).
    3. *Enhanced spectrum* (:func:`projected_spectrum`, the FSDD of Zhang,
       Wang & Tamura 2010): G(f) projected on the identified shape φ,
       φᴴ G φ. The largest singular value mixes in a neighbour's energy
       (measured: V2 biased by −0.27 % on a 10-minute record); the
       projection keeps only MAC(φ, φ_neighbour) of it.
    4. *Bell* by level: the lines around the peak down to ``level`` (0.2) of
       it, at most ``max_half_width`` × f away — a MAC threshold at the bell
       edges switches lines in and out between two nearly equal records and
       moved EFDD by up to 0.5 %.
    5. *Fit*: a second-order linear prediction (AR(2), Prony) of the SDOF
       correlation function gives the discrete pole z = exp(λ Δt), hence
       f and ζ exactly for a damped cosine even at two samples per period
       (the zero-crossing line is off by −1.1 % at 57 Hz sampled at 120 Hz).
    6. *Bias correction* (:func:`sdof_model_spectrum`): the same bell and
       fit are applied to the expected Welch spectrum of an SDOF with the
       current (f, ζ); the difference from the record's estimate is added and
       the step repeated. This removes the bias of truncating the bell
       (−0.7 % for V3, whose bell meets the Nyquist frequency and folds)
       and of the window.

MAC (Pastor et al. 2012) and the correlation coefficient of Eq. 12.
"""
from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import signal

from trussnb.method.modal_basics import ModalIDError, _check, _mac_rows, mac
from trussnb.method.mode_detection import DETECTION, MergedModesWarning, detect_modes

__all__ = ["ModalIDError", "cross_spectral_matrix", "welch_csd", "fdd", "svd_spectrum", "tracked_spectrum",
           "pick_peak", "pick_mode", "projected_spectrum", "sdof_model_spectrum", "efdd",
           "mac", "correlation_coefficient", "ModeEstimate", "identify_modes", "METHODS"]

METHODS = ("robust", "classic")   #: the ``method`` choices of :func:`identify_modes`


def cross_spectral_matrix(y: np.ndarray, fs: float, *, nperseg: int = 512
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Welch CSD matrix G of a record; Hann window, 50 % overlap.

    Parameters
    ----------
    y : array_like, shape (time, ch) or (time,)
        The record, one column per channel, in any unit (here displacements
        [m]); a 1-D record is one channel.
    fs : float
        Sampling rate [Hz].
    nperseg : int, optional
        Welch segment length [samples].

    Returns
    -------
    f : ndarray, shape (n_freq,)
        Frequency lines k fs / nperseg [Hz], n_freq = nperseg // 2 + 1.
    G : ndarray of complex, shape (n_freq, ch, ch)
        One-sided cross-spectral density [(unit of y)²/Hz].

    Raises
    ------
    ModalIDError
        ``fs`` is not a finite positive rate, or the record is not (time, ch)
        (with a hint when it looks transposed), has NaN or infinite samples,
        or is shorter than ``nperseg``.
    """
    fs = _check_rate(fs)
    y = _check_record(y, nperseg)
    return welch_csd(y.T, y.T, fs, nperseg)


def _check_rate(fs) -> float:
    """``fs`` as a float, or a :class:`ModalIDError` if it is not a finite positive rate."""
    try:
        rate = float(fs)
    except (TypeError, ValueError):
        raise ModalIDError(f"fs must be the sampling rate in Hz (a number), got {fs!r}") from None
    if not (np.isfinite(rate) and rate > 0):
        raise ModalIDError(f"fs must be a finite sampling rate > 0 Hz, got {rate:g}")
    return rate


def _check_record(y, nperseg: int) -> np.ndarray:
    """The record as (time, ch) floats (:func:`~trussnb.method.modal_basics._check`); a
    record with fewer samples than channels and than ``nperseg`` gets the hint that it
    may be (channels, samples)."""
    a = np.asarray(y, float)
    if a.ndim == 2 and a.shape[0] < a.shape[1] and a.shape[0] < nperseg:
        raise ModalIDError(f"the record has {a.shape[0]} samples × {a.shape[1]} channels, fewer "
                           f"samples than the segment length {nperseg}: did you pass "
                           f"(channels, samples)? pass Y.T (the record is (time, channel))")
    return _check(a, nperseg)


def welch_csd(a: np.ndarray, b: np.ndarray, fs: float, nperseg: int
              ) -> tuple[np.ndarray, np.ndarray]:
    """The Welch CSD of every channel of ``a`` with every channel of ``b`` (Hann, 50 %
    overlap, constant detrend): f (n_freq,) and G (n_freq, n_a, n_b), G[i, j] the CSD
    of a_i with b_j; ``a``, ``b`` are (channel, time)."""
    f, G = signal.csd(a[:, None, :], b[None, :, :], fs=fs, window="hann", nperseg=nperseg,
                      noverlap=nperseg // 2, detrend="constant", axis=-1)
    return f, np.moveaxis(G, -1, 0)


def svd_spectrum(y: np.ndarray, fs: float, *, nperseg: int = 512
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """FDD in full: the SVD G = U S Uᴴ of the CSD matrix at every line.

    Parameters
    ----------
    y : array_like, shape (time, ch) or (time,)
        The record, in any unit (here displacements [m]).
    fs : float
        Sampling rate [Hz].
    nperseg : int, optional
        Welch segment length [samples].

    Returns
    -------
    f : ndarray, shape (n_freq,)
        Frequencies [Hz].
    S : ndarray, shape (n_freq, ch)
        Singular values, descending [(unit of y)²/Hz].
    U : ndarray of complex, shape (n_freq, ch, ch)
        Singular vectors [1] (column j the j-th).
    G : ndarray of complex, shape (n_freq, ch, ch)
        The CSD matrix [(unit of y)²/Hz] (:func:`cross_spectral_matrix`).

    Raises
    ------
    ModalIDError
        As :func:`cross_spectral_matrix`.
    """
    f, G = cross_spectral_matrix(y, fs, nperseg=nperseg)
    U, S, _ = np.linalg.svd(G)
    return f, S, U, G


def fdd(y: np.ndarray, fs: float, *, nperseg: int = 512
        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frequencies, singular values and first singular vectors (FDD).

    Parameters
    ----------
    y : array_like, shape (time, ch) or (time,)
        The record, in any unit (here displacements [m]).
    fs : float
        Sampling rate [Hz].
    nperseg : int, optional
        Welch segment length [samples].

    Returns
    -------
    f : ndarray, shape (n_freq,)
        Frequencies [Hz].
    S : ndarray, shape (n_freq, ch)
        Singular values, descending [(unit of y)²/Hz].
    u1 : ndarray of complex, shape (n_freq, ch)
        First singular vectors [1].

    Raises
    ------
    ModalIDError
        As :func:`cross_spectral_matrix`.
    """
    f, S, U, _ = svd_spectrum(y, fs, nperseg=nperseg)
    return f, S, U[:, :, 0]


def correlation_coefficient(exact: np.ndarray, est: np.ndarray) -> float:
    """Eq. 12: ρ = 1/(n−1) Σ ((y_exact − μ)/σ)((y_est − μ)/σ), σ with n − 1.

    Parameters
    ----------
    exact, est : array_like
        The exact and the estimated series, any (same) unit; flattened, of
        equal size n.

    Returns
    -------
    rho : float
        The correlation coefficient [1], in [−1, 1].
    """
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


def _reference(reference_shape, n_ch: int) -> np.ndarray:
    ref = np.asarray(reference_shape, float).ravel()
    if len(ref) != n_ch:
        raise ModalIDError(f"the reference shape has {len(ref)} entries, the record {n_ch} "
                           f"channels")
    if not np.isfinite(ref).all() or not np.any(ref):
        raise ModalIDError("the reference shape must be finite and not all zero")
    return ref


def _band_text(band) -> str:
    """A band (lo, hi) as text, "6-10 Hz", with plain floats (never numpy reprs)."""
    try:
        lo, hi = (float(x) for x in band)
    except (TypeError, ValueError):
        return f"{band!r} (not (lo, hi))"
    return f"{lo:g}-{hi:g} Hz"


# ----- picking -----------------------------------------------------------------
def pick_peak(f: np.ndarray, s1: np.ndarray, u1: np.ndarray, band: tuple[float, float], *,
              reference_shape: np.ndarray | None = None, min_mac: float = 0.0) -> int:
    """Index of the mode's FDD peak in ``band`` [Hz] (the ``"classic"`` picker).

    Local maxima of s₁ in the band are candidates; with a ``reference_shape``
    (e.g. the FE model's vertical mode at the channels) a candidate must
    reach ``min_mac`` with it, and the highest s₁ among those wins.

    Parameters
    ----------
    f : ndarray, shape (n_freq,)
        Frequencies [Hz].
    s1 : ndarray, shape (n_freq,)
        First singular value [(unit of y)²/Hz].
    u1 : ndarray, shape (n_freq, ch)
        First singular vectors [1].
    band : tuple of float
        (lo, hi) [Hz], both included.
    reference_shape : ndarray, shape (ch,), optional
        Expected shape [1].
    min_mac : float, optional
        MAC a candidate must reach with ``reference_shape`` [1].

    Returns
    -------
    k : int
        Index of the peak into ``f``.

    Raises
    ------
    ModalIDError
        No frequency line in the band.

    Warns
    -----
    UserWarning
        No peak reaches ``min_mac``; the highest peak is taken.
    """
    inb = np.flatnonzero((f >= band[0]) & (f <= band[1]))
    if len(inb) == 0:
        raise ModalIDError(f"no frequency line in the band {_band_text(band)}")
    s = s1[inb]
    peaks = [i for i in range(len(inb)) if (i == 0 or s[i] >= s[i - 1])
             and (i == len(inb) - 1 or s[i] >= s[i + 1])]
    cands = [inb[i] for i in peaks]
    if reference_shape is not None:
        good = [k for k in cands if mac(_real_shape(u1[k]), reference_shape) >= min_mac]
        if good:
            cands = good
        else:
            warnings.warn(f"no peak in {band[0]:.2f}-{band[1]:.2f} Hz resembles the expected "
                          f"shape (MAC >= {min_mac}); taking the highest peak", stacklevel=2)
    return int(max(cands, key=lambda k: s1[k]))


def tracked_spectrum(S: np.ndarray, U: np.ndarray, reference_shape: np.ndarray, *,
                     n_sv: int = 2) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The singular value whose vector best resembles ``reference_shape``, line by line.

    Parameters
    ----------
    S : ndarray, shape (n_freq, ch)
        Singular values [(unit of y)²/Hz].
    U : ndarray, shape (n_freq, ch, ch)
        Singular vectors [1]. Both from :func:`svd_spectrum`.
    reference_shape : array_like, shape (ch,)
        Expected shape [1], finite and not all zero.
    n_sv : int, optional
        How many singular vectors are compared at each line (1: s₁ alone).

    Returns
    -------
    s : ndarray, shape (n_freq,)
        The tracked singular value [(unit of y)²/Hz].
    u : ndarray, shape (n_freq, ch)
        Its vector [1].
    mac_ref : ndarray, shape (n_freq,)
        Its MAC with the reference [1].
    j : ndarray of int, shape (n_freq,)
        Its index (0 for s₁).

    Raises
    ------
    ModalIDError
        ``n_sv`` below 1, or ``reference_shape`` of the wrong length, not
        finite or all zero.
    """
    if n_sv < 1:
        raise ModalIDError(f"n_sv must be at least 1, got {n_sv}")
    n_sv = min(n_sv, S.shape[1])
    ref = _reference(reference_shape, S.shape[1])
    m = np.stack([_mac_rows(U[:, :, j], ref) for j in range(n_sv)], 1)
    j = m.argmax(1)
    idx = np.arange(len(S))
    return S[idx, j], U[idx, :, j], m[idx, j], j


def pick_mode(f: np.ndarray, s: np.ndarray, mac_ref: np.ndarray, band: tuple[float, float], *,
              min_mac: float = 0.8, smooth: bool = True) -> int:
    """Index of the mode's FDD peak in ``band`` [Hz] (the ``"robust"`` picker).

    ``s`` and ``mac_ref`` are the tracked spectrum and its MAC with the FE
    prior (:func:`tracked_spectrum`). Lines whose MAC is below ``min_mac``
    are gated out (set to 0), the rest smoothed over three lines (weights
    ¼, ½, ¼; ``smooth=False`` for none), and the highest local maximum wins.
    A neighbouring mode of another shape is passed over even when its peak
    is higher, and its flank cannot swallow the mode's own peak; if no line
    qualifies, the local maximum with the best MAC is taken, with a warning.

    Parameters
    ----------
    f : ndarray, shape (n_freq,)
        Frequencies [Hz].
    s : ndarray, shape (n_freq,)
        Tracked spectrum [(unit of y)²/Hz].
    mac_ref : ndarray, shape (n_freq,)
        Its MAC with the FE prior [1].
    band : tuple of float
        (lo, hi) [Hz], lo < hi; the first and the last line are never picked.
    min_mac : float, optional
        Least MAC of a line that may be picked [1].
    smooth : bool, optional
        Smooth over three lines before picking.

    Returns
    -------
    k : int
        Index of the peak into ``f``.

    Raises
    ------
    ModalIDError
        The band is empty or holds no frequency line.

    Warns
    -----
    UserWarning
        No line qualifies; the best match is taken.
    """
    if band[0] >= band[1]:
        raise ModalIDError(f"empty band {_band_text(band)}")
    inb = np.flatnonzero((f >= band[0]) & (f <= band[1]) & (np.arange(len(f)) > 0)
                         & (np.arange(len(f)) < len(f) - 1))
    if len(inb) == 0:
        raise ModalIDError(f"no frequency line in the band {_band_text(band)}")
    def peaks(x, lines):
        xs = np.convolve(x, [0.25, 0.5, 0.25], mode="same") if smooth else np.asarray(x)
        return xs, [k for k in lines if xs[k] > 0 and xs[k] >= xs[k - 1] and xs[k] >= xs[k + 1]]

    gate = mac_ref >= min_mac
    ss, good = peaks(np.where(gate, s, 0.0), inb[gate[inb]])
    if not good:
        ss, loc = peaks(np.asarray(s, float), inb)
        if not loc:
            k = int(inb[np.argmax(np.asarray(s)[inb])])
            warnings.warn(f"the spectrum has no local maximum in {band[0]:.2f}-{band[1]:.2f} Hz; "
                          f"taking its highest line, {f[k]:.3f} Hz (the mode may lie outside "
                          f"the band)", stacklevel=2)
            return k
        warnings.warn(f"no peak in {band[0]:.2f}-{band[1]:.2f} Hz resembles the expected shape "
                      f"(MAC >= {min_mac}, best {max(mac_ref[loc]):.2f}); taking the best "
                      f"match", stacklevel=2)
        return int(max(loc, key=lambda k: mac_ref[k]))
    return int(max(good, key=lambda k: ss[k]))


def projected_spectrum(G: np.ndarray, shape: np.ndarray, *, neighbours=()) -> np.ndarray:
    """Enhanced (FSDD) spectrum of a mode.

    Without ``neighbours``: φᴴ G(f) φ / (φᴴφ)² (Zhang, Wang & Tamura 2010).
    With the shapes of neighbouring modes: the modal filter ψ, the first
    row of the pseudo-inverse of [φ, φ_n1, …], so ψᴴφ = 1 and ψᴴφ_n = 0,
    and the spectrum ψᴴ G ψ — a neighbour of similar shape, which a plain
    projection keeps MAC(φ, φ_n) of, is removed.

    Parameters
    ----------
    G : ndarray, shape (n_freq, ch, ch)
        CSD matrix [(unit of y)²/Hz] (:func:`cross_spectral_matrix`).
    shape : array_like, shape (ch,)
        The mode's shape φ [1].
    neighbours : sequence of array_like, shape (ch,), optional
        Shapes of neighbouring modes [1].

    Returns
    -------
    spectrum : ndarray, shape (n_freq,)
        The enhanced spectrum [(unit of y)²/Hz] (for a unit-norm φ).

    Raises
    ------
    ModalIDError
        ``shape`` does not have one entry per channel of ``G``.
    """
    phi = np.asarray(shape).ravel()
    if G.shape[1] != len(phi):
        raise ModalIDError(f"the shape has {len(phi)} entries, the CSD matrix {G.shape[1]}")
    Phi = np.column_stack([phi, *[np.asarray(n).ravel() for n in neighbours]])
    psi = np.linalg.pinv(Phi)[0].conj()
    return np.einsum("i,fij,j->f", psi.conj(), G, psi).real


def _neighbours(f, s1, u1, k, phi, *, max_half_width: float, max_mac: float = 0.8,
                min_level: float = 0.1, n_max: int = 2) -> list[np.ndarray]:
    """Shapes u₁ of the other modes near line k: local maxima of s₁ within
    ``max_half_width`` × f(k), at least 2 lines away, at least ``min_level``
    of s₁(k), whose u₁ has MAC < ``max_mac`` with φ; the ``n_max`` highest."""
    span = max(2, int(max_half_width * f[k] / (f[1] - f[0])))
    cand = [q for q in range(max(1, k - span), min(len(f) - 1, k + span + 1))
            if abs(q - k) >= 2 and s1[q] >= s1[q - 1] and s1[q] >= s1[q + 1]
            and s1[q] >= min_level * s1[k] and mac(u1[q], phi) < max_mac]
    cand = sorted(cand, key=lambda q: -s1[q])[:n_max]
    return [u1[q] for q in cand]


# ----- EFDD ----------------------------------------------------------------------
@functools.lru_cache(maxsize=8)
def _lag_window(n: int) -> np.ndarray:
    """Σ w_i w_(i+k) / Σ w_i² of the periodic Hann window, lags 0 … n − 1."""
    w = signal.get_window("hann", n)
    c = np.correlate(w, w, "full")[n - 1:] / np.sum(w ** 2)
    c.setflags(write=False)
    return c


def sdof_model_spectrum(fn: float, zeta: float, fs: float, nperseg: int) -> np.ndarray:
    """Expected Welch spectrum of an SDOF oscillator's sampled displacement, up to a factor.

    The spectrum is the Welch (Hann, ``nperseg``) estimate's expectation for
    the sampled displacement of an SDOF oscillator under white force, on the
    lines k fs / nperseg. The displacement correlation
    R(τ) = e^{−ζω|τ|}(cos ω_d τ + ζ/√(1−ζ²) sin ω_d|τ|) is sampled at 1/fs (so
    the spectrum folds at fs/2 as the record's does) and multiplied by the
    window's lag weights; the spectrum is its DTFT.

    Parameters
    ----------
    fn : float
        Natural frequency [Hz], > 0.
    zeta : float
        Damping ratio [1], in (0, 1).
    fs : float
        Sampling rate [Hz].
    nperseg : int
        Welch segment length [samples].

    Returns
    -------
    spectrum : ndarray, shape (nperseg // 2 + 1,)
        The spectrum on the lines k fs / nperseg [arbitrary unit].

    Raises
    ------
    ModalIDError
        ``fn`` ≤ 0 or ``zeta`` outside (0, 1).
    """
    if not (fn > 0 and 0 < zeta < 1):
        raise ModalIDError(f"SDOF model needs fn > 0 and 0 < zeta < 1, got {fn}, {zeta}")
    w = 2 * np.pi * fn
    wd = w * np.sqrt(1 - zeta ** 2)
    tau = np.arange(nperseg) / fs
    r = np.exp(-zeta * w * tau) * (np.cos(wd * tau) + zeta / np.sqrt(1 - zeta ** 2)
                                   * np.sin(wd * tau)) * _lag_window(nperseg)
    full = np.zeros(2 * nperseg)
    full[:nperseg] = r
    full[nperseg + 1:] = r[1:][::-1]
    return np.fft.rfft(full).real[::2]


def _correlation(bell: np.ndarray) -> np.ndarray:
    r = np.fft.irfft(bell)
    return r[: len(r) // 2]


def _fit_correlation(r: np.ndarray, fs: float, amp_range, fit: str) -> tuple[float, float]:
    """Natural frequency and damping ratio of an SDOF correlation function r (lags k/fs).

    The stretch between the extremes within ``amp_range`` of the first
    (past the start, before the noise floor) is used; ``fit="zc"`` draws a
    line through the interpolated zero-crossing times and the log-decrement
    through the extremes, ``fit="ar"`` solves r_k = c₁ r_(k−1) + c₂ r_(k−2) by
    least squares and reads the pole z = e^{λ/fs}: f = |λ|/2π, ζ = −Re λ/|λ|.
    """
    dt = 1.0 / fs
    sgn = np.sign(r)
    zc = np.flatnonzero(sgn[1:] * sgn[:-1] < 0)
    if len(zc) < 6:
        raise ModalIDError("the SDOF correlation function has too few zero crossings")
    ext = np.maximum.reduceat(np.abs(r), zc)[:-1]        # |r| max between crossings
    ext = np.maximum(ext, np.abs(r[zc[1:]]))
    top = ext[0]
    use = np.flatnonzero((ext <= amp_range[0] * top) & (ext >= amp_range[1] * top))
    if len(use) < 3:
        use = np.arange(min(len(ext), 6))
    use = np.arange(use[0], use[-1] + 1)
    if fit == "ar":
        seg = r[zc[use[0]]: min(zc[use[-1] + 1] + 2, len(r))]
        A = np.c_[seg[1:-1], seg[:-2]]
        c1, c2 = np.linalg.lstsq(A, seg[2:], rcond=None)[0]
        z = np.roots([1.0, -c1, -c2]).astype(complex)
        z = z[np.argmax(z.imag)]
        if z.imag <= 0 or not 0 < abs(z) < 1:
            raise ModalIDError("the SDOF correlation function has no damped oscillating pole")
        lam = np.log(z) / dt
        return float(abs(lam) / (2 * np.pi)), float(-lam.real / abs(lam))
    if fit != "zc":
        raise ModalIDError(f"fit must be 'ar' or 'zc', got {fit!r}")
    tz = (zc + r[zc] / (r[zc] - r[zc + 1])) * dt          # interpolated crossing times
    slope = np.polyfit(use, np.log(ext[use]), 1)[0]       # ln decrement per half period
    delta = -2.0 * slope
    zeta = delta / np.sqrt(4 * np.pi ** 2 + delta ** 2)
    k = np.arange(use[0], use[-1] + 2)
    half_period = np.polyfit(k, tz[k], 1)[0]
    fd = 1.0 / (2.0 * half_period)
    return float(fd / np.sqrt(1 - zeta ** 2)), float(zeta)


def _bell(f, s, u, k_peak, *, mac_bell, level, max_half_width) -> tuple[int, int]:
    df = f[1] - f[0]
    span = max(2, int(max_half_width * f[k_peak] / df))
    ref = u[k_peak] if u is not None else None

    def inside(q):
        return ((level <= 0 or s[q] >= level * s[k_peak])
                and (mac_bell is None or mac(u[q], ref) >= mac_bell))
    lo = hi = k_peak
    while lo > 1 and k_peak - lo < span and inside(lo - 1):
        lo -= 1
    while hi < len(f) - 2 and hi - k_peak < span and inside(hi + 1):
        hi += 1
    return lo, hi


def efdd(f: np.ndarray, s1: np.ndarray, u1: np.ndarray | None, k_peak: int, fs: float, *,
         mac_bell: float | None = None, level: float = 0.2, max_half_width: float = 0.1,
         amp_range=(0.9, 0.25), fit: str = "ar", correct: bool = True, n_iter: int = 20,
         return_bell: bool = False):
    """EFDD natural frequency [Hz] and damping ratio of the mode peaking at ``k_peak``.

    Parameters
    ----------
    f : ndarray, shape (n_freq,)
        Lines k fs / nperseg of a Welch spectrum (DC to Nyquist) [Hz].
    s1 : array_like, shape (n_freq,)
        The mode's spectrum: a singular value, a tracked one or the
        projected (FSDD) spectrum [(unit of y)²/Hz].
    u1 : ndarray, shape (n_freq, ch), optional
        The singular vectors [1] (needed only with ``mac_bell``).
    k_peak : int
        Index of the peak into ``f``, not the first or last line.
    fs : float
        Sampling rate [Hz].
    mac_bell : float, optional
        Keep only lines whose vector has at least this MAC with the peak's
        [1] (Brincker's criterion; 0.8 in the classic EFDD).
    level : float, optional
        Keep only lines with s ≥ level · s(peak) [1] (0: no limit).
    max_half_width : float, optional
        The bell ends at most this fraction of f(peak) from the peak [1].
    amp_range : tuple of float, optional
        Extremes of the correlation function between these fractions of the
        first are fitted [1].
    fit : {"ar", "zc"}, optional
        AR(2) pole or zero crossings + log decrement (see
        :func:`_fit_correlation`).
    correct : bool, optional
        Remove the estimator's bias for an SDOF (bell truncation, window,
        folding at fs/2): shift (f, ζ) by the bias that the expected spectrum
        of an SDOF with the current (f, ζ) (:func:`sdof_model_spectrum`), cut
        to the same bell lines and fitted the same way, shows; ``n_iter``
        fixed-point steps (a Newton step, which also uses the estimate's
        sensitivity to ζ, amplifies the difference between two nearly equal
        records: measured, camera-vs-truth EFDD within 0.1 % in 55 instead of
        64 of 66). At most 2 %.
    n_iter : int, optional
        Most fixed-point steps of the bias correction [1].
    return_bell : bool, optional
        Also return the bell's first and last line indices.

    Returns
    -------
    fn : float
        Natural frequency [Hz].
    zeta : float
        Damping ratio [1].
    bell : tuple of int
        (lo, hi), the bell's first and last line indices into ``f``; only with
        ``return_bell``.

    Raises
    ------
    ModalIDError
        ``k_peak`` is at the edge of the spectrum, ``mac_bell`` is given
        without ``u1``, ``fit`` is not "ar" or "zc", or the SDOF correlation
        function cannot be fitted (too few zero crossings, no damped
        oscillating pole).
    """
    if not 0 < k_peak < len(f) - 1:
        raise ModalIDError(f"peak index {k_peak} is at the edge of the spectrum")
    if mac_bell is not None and u1 is None:
        raise ModalIDError("mac_bell needs the singular vectors u1")
    s1 = np.asarray(s1, float)
    lo, hi = _bell(f, s1, u1, k_peak, mac_bell=mac_bell, level=level,
                   max_half_width=max_half_width)
    mask = np.zeros(len(f))
    mask[lo:hi + 1] = 1.0
    fd, zd = _fit_correlation(_correlation(s1 * mask), fs, amp_range, fit)
    theta = np.array([fd, zd])
    if correct:
        nperseg = 2 * (len(f) - 1)

        def estimate(th):
            model = sdof_model_spectrum(th[0], float(np.clip(th[1], 1e-4, 0.5)), fs, nperseg)
            return np.array(_fit_correlation(_correlation(model * mask), fs, amp_range, fit))
        target = theta.copy()
        try:
            for _ in range(n_iter):   # fixed point: shift (f, ζ) by the model's bias
                delta = target - estimate(theta)
                theta = theta + delta
                theta[1] = float(np.clip(theta[1], 0.2 * target[1], 5 * target[1]))
                if abs(delta[0]) < 1e-7 * theta[0] and abs(delta[1]) < 1e-6:
                    break
        except ModalIDError:
            theta = target
        if abs(theta[0] / target[0] - 1) > 0.02:     # never more than 2 %
            theta = target
    fn, zn = float(theta[0]), float(theta[1])
    return (fn, zn, (lo, hi)) if return_bell else (fn, zn)


# ----- the whole identification ----------------------------------------------------
@dataclass(frozen=True)
class ModeEstimate:
    """One identified mode.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    frequency_fdd : float
        FDD peak frequency [Hz].
    frequency_efdd : float
        EFDD natural frequency [Hz].
    damping_efdd : float
        EFDD damping ratio [1].
    shape : ndarray, shape (ch,)
        The mode shape [1], real, unit norm, largest entry positive.
    peak_index : int
        Index of the peak line.
    mac_reference : float, optional
        MAC of the shape with the FE prior's [1] (NaN without a prior).
    singular_index : int, optional
        Singular value of the shape (0: s₁ at the peak, 1: s₂ …).
    bell_hz : tuple of float, optional
        EFDD bell's first and last line [Hz].
    """

    frequency_fdd: float
    frequency_efdd: float
    damping_efdd: float
    shape: np.ndarray
    peak_index: int
    mac_reference: float = float("nan")   #: MAC of the shape with the FE prior's
    singular_index: int = 0               #: 0: s₁ at the peak, 1: s₂ …
    bell_hz: tuple = (float("nan"), float("nan"))  #: EFDD bell's first and last line


def identify_modes(y: np.ndarray, fs: float, bands=None, *, nperseg: int = 512,
                   reference_shapes=None, method: str = "robust", min_mac: float | None = None,
                   n_sv: int = 2, level: float = 0.2, decouple: bool = False,
                   detection: dict | None = None, spectrum=None) -> list[ModeEstimate]:
    """FDD + EFDD of the modes of a record (time, ch): those in ``bands``, or all it shows.

    With ``bands=None`` (any structure, no prior) the modes are found by
    :func:`trussnb.method.mode_detection.detect_modes` — prominent peaks of
    s₁ and s₂ whose singular vectors are coherent shapes, close modes kept
    apart, a :class:`~trussnb.method.mode_detection.MergedModesWarning` where
    the resolution may have merged two — and each mode's EFDD is taken on its
    enhanced spectrum with the other modes within ±10 % in frequency filtered
    out (:func:`projected_spectrum` with ``neighbours``).

    With ``bands`` (a mode expected in each, e.g. from an FE prior) one mode
    is picked per band by ``method``.

    Parameters
    ----------
    y : array_like, shape (n_time, ch) or (n_time,)
        The record, in any unit (displacements [m], accelerations …); a 1-D
        record is one channel (which needs ``bands``).
    fs : float
        Sampling rate [Hz], finite and > 0.
    bands : sequence of tuple of float, optional
        (lo, hi) of each expected mode [Hz]; lo < hi, and no two bands may
        overlap (a mode in the shared stretch would be returned twice).
        None: every mode the record shows (at least 2 channels).
    nperseg : int, optional
        Welch segment length [samples] (resolution fs / nperseg).
    reference_shapes : sequence of ndarray, shape (ch,), optional
        Expected shapes [1], one per band (e.g. an FE prior's). Without them
        the robust picker takes the highest smoothed s₁ peak of each band.
    method : {"robust", "classic"}, optional
        See the module docstring.
    min_mac : float, optional
        MAC a peak must reach with its reference [1]: default 0.8 (robust) or
        0.5 (classic).
    n_sv : int, optional
        Singular vectors tracked by the robust picker.
    level : float, optional
        EFDD bell level of the robust method and of the found modes [1].
    decouple : bool, optional
        Robust method with bands: filter out the shapes of the other peaks
        near the mode (:func:`projected_spectrum` with ``neighbours``). Off by
        default — on the SPEC truss's records the neighbours' shapes, read
        from s₁'s other peaks, still hold part of the mode itself (measured on
        the 22 full-profile records: EFDD camera-vs-truth within 0.1 % in 61
        instead of 64 of 66, the second vertical mode's mean error vs the FE
        0.66 % instead of 0.33 %). Without bands the found modes' shapes are
        used, always.
    detection : dict, optional
        Keyword arguments of :func:`~trussnb.method.mode_detection.detect_modes`
        over :data:`~trussnb.method.mode_detection.DETECTION` (e.g.
        ``{"f_range": (0.5, 30)}``); only without bands.
    spectrum : tuple, optional
        (f, S, U, G) already computed (:func:`svd_spectrum`, or
        :func:`trussnb.method.multi_setup.pre_ger_spectrum` for several
        setups); ``y`` is then not read (may be None).

    Returns
    -------
    modes : list of ModeEstimate
        One per band, in the order of ``bands``; without bands, every mode
        found, in ascending frequency.

    Raises
    ------
    ModalIDError
        ``method`` is unknown, ``fs`` is not a finite positive rate,
        ``reference_shapes`` and ``bands`` differ in length, a band is empty or
        overlaps another, the record cannot be analysed (too short, NaN, or
        apparently transposed: (channels, samples), named with a hint), the
        record has one channel and no bands are given (one channel cannot tell
        a mode from noise), or a mode cannot be picked or fitted. Every input
        is checked before the spectrum is computed.

    Warns
    -----
    UserWarning
        A band has no peak of the expected shape (the best match is taken).
    MergedModesWarning
        Without bands: two modes the resolution may have merged.
    """
    # every input is checked before the spectrum is computed
    if method not in METHODS:
        raise ModalIDError(f"method must be one of {METHODS}, got {method!r}")
    fs = _check_rate(fs)
    if spectrum is None:
        y = _check_record(y, nperseg)
        n_ch = y.shape[1]
    else:
        n_ch = np.shape(spectrum[2])[1]          # U (n_freq, ch, n): the shapes' length
    if bands is None:
        if reference_shapes is not None:
            raise ModalIDError("reference_shapes need bands (one shape per band)")
        # One channel cannot tell a mode from noise, so automatic picking is refused
        # rather than given a damping or bandwidth test. The criterion that separates
        # them (mode_detection) is the coherence of the singular vector from line to
        # line, and with one channel every vector is the same scalar: every peak is
        # "coherent" (MAC 1), so each random peak of the Welch spectrum passes. A
        # bandwidth or damping test does not rescue it: a lightly damped mode's bell is
        # a few lines wide, as is a random peak of a spectrum of few averages, and the
        # EFDD fit returns a damping for either. Given bands, the user asserts that a
        # mode is there, and the fit in each band is still meaningful.
        if n_ch < 2:
            raise ModalIDError(
                "automatic mode picking (no bands) needs at least 2 channels: with one "
                "channel every peak of the spectrum has a coherent 'shape' (a single "
                "value), so a mode cannot be told from noise; give the bands where modes "
                "are expected (bands=[(lo, hi), ...], or --bands lo:hi), or record more "
                "channels")
    else:
        bands = [tuple(map(float, b)) for b in bands]
        for b in bands:
            if len(b) != 2 or not b[0] < b[1]:
                raise ModalIDError(f"a band is (lo, hi) with lo < hi, got {b}")
        order = sorted(range(len(bands)), key=lambda i: bands[i])
        for i, j in zip(order, order[1:]):
            if bands[j][0] <= bands[i][1]:
                raise ModalIDError(f"the bands {bands[i]} and {bands[j]} Hz overlap (or share "
                                   f"an edge line): one mode would be returned for both")
        if reference_shapes is not None and len(reference_shapes) != len(bands):
            raise ModalIDError(f"{len(bands)} bands but {len(reference_shapes)} reference "
                               f"shapes")
    f, S, U, G = spectrum if spectrum is not None else svd_spectrum(y, fs, nperseg=nperseg)
    if bands is None:
        return _identify_found(f, S, U, G, fs, level=level, detection=detection)
    out = []
    if method == "classic":
        mm = 0.5 if min_mac is None else min_mac
        for m, band in enumerate(bands):
            ref = None if reference_shapes is None else reference_shapes[m]
            k = pick_peak(f, S[:, 0], U[:, :, 0], band, reference_shape=ref, min_mac=mm)
            fe, ze, (lo, hi) = efdd(f, S[:, 0], U[:, :, 0], k, fs, mac_bell=0.8, level=0.0,
                                    fit="zc", correct=False, return_bell=True)
            shape = _real_shape(U[k, :, 0])
            mr = mac(shape, ref) if ref is not None else float("nan")
            out.append(ModeEstimate(float(f[k]), fe, ze, shape, k, mr, 0, (f[lo], f[hi])))
        return out
    mm = 0.8 if min_mac is None else min_mac
    for b, band in enumerate(bands):
        if reference_shapes is None:      # no prior: s1 and u1, every peak qualifies
            s, u, m, j = S[:, 0], U[:, :, 0], np.ones(len(f)), np.zeros(len(f), int)
        else:
            s, u, m, j = tracked_spectrum(S, U, reference_shapes[b], n_sv=n_sv)
        k = pick_mode(f, s, m, band, min_mac=mm)
        nb = _neighbours(f, S[:, 0], U[:, :, 0], k, u[k], max_half_width=0.1) if decouple else []
        e = _enhanced(G, u[k], nb)
        fe, ze, (lo, hi) = efdd(f, e, None, k, fs, level=level, return_bell=True)
        shape = _real_shape(u[k])
        mr = float("nan") if reference_shapes is None else float(m[k])
        out.append(ModeEstimate(float(f[k]), fe, ze, shape, k, mr, int(j[k]),
                                (float(f[lo]), float(f[hi]))))
    return out


def _identify_found(f, S, U, G, fs, *, level, detection) -> list[ModeEstimate]:
    """Every mode :func:`~trussnb.method.mode_detection.detect_modes` finds, EFDD on
    each one's enhanced spectrum with the other found modes nearby filtered out."""
    found = detect_modes(f, S, U, **{**DETECTION, **(detection or {})})
    out = []
    for m in found:
        nb = [o.shape for o in found if o is not m
              and abs(o.frequency - m.frequency) <= 0.1 * m.frequency]
        e = _enhanced(G, m.shape, nb)
        try:
            fe, ze, (lo, hi) = efdd(f, e, None, m.index, fs, level=level, return_bell=True)
            bell = (float(f[lo]), float(f[hi]))
        except ModalIDError as exc:      # one mode's fit must not lose the others
            warnings.warn(f"the mode at {m.frequency:.3f} Hz: EFDD failed ({exc}); its FDD "
                          f"frequency is kept, EFDD frequency and damping are NaN",
                          stacklevel=3)
            fe, ze, bell = float("nan"), float("nan"), (float("nan"), float("nan"))
        out.append(ModeEstimate(m.frequency, fe, ze, _real_shape(m.shape), m.index,
                                float("nan"), m.singular_index, bell))
    df = f[1] - f[0]
    for a, b in zip(out, out[1:]):
        if a.peak_index != b.peak_index and abs(a.frequency_efdd - b.frequency_efdd) < 0.5 * df:
            warnings.warn(f"the modes found at {a.frequency_fdd:.3f} and {b.frequency_fdd:.3f} Hz "
                          f"collapse into one frequency by EFDD ({a.frequency_efdd:.3f} and "
                          f"{b.frequency_efdd:.3f} Hz): two modes may be one, or merged",
                          MergedModesWarning, stacklevel=3)
    return out


def _enhanced(G: np.ndarray, shape: np.ndarray, neighbours) -> np.ndarray:
    """:func:`projected_spectrum`, also of a rectangular (PreGER) G (n_freq, N, n_ref),
    whose columns are the first n_ref rows' channels (the references)."""
    if G.shape[1] == G.shape[2]:
        return projected_spectrum(G, shape, neighbours=neighbours)
    n_ref = G.shape[2]
    Phi = np.column_stack([np.asarray(shape).ravel(), *[np.asarray(n).ravel() for n in neighbours]])
    if Phi.shape[1] > n_ref:                 # the references cannot filter that many
        Phi = Phi[:, :1]
    psi = np.linalg.pinv(Phi)[0].conj()
    psi_ref = np.linalg.pinv(Phi[:n_ref])[0].conj()
    return np.abs(np.einsum("i,fij,j->f", psi.conj(), G, psi_ref))
