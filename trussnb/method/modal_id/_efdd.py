"""EFDD: a mode's enhanced (FSDD) spectrum, its bell, the SDOF correlation function's
fit (AR(2) or zero crossings) and the bias correction by the expected spectrum of an
SDOF."""
from __future__ import annotations

import functools

import numpy as np
from scipy import signal

from trussnb.method.modal_basics import ModalIDError, mac

__all__ = ["projected_spectrum", "sdof_model_spectrum", "efdd"]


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
