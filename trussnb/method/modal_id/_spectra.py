"""The record's spectra: the Welch cross-spectral density matrix and its SVD at every
line (FDD), with the checks of the record and its rate."""
from __future__ import annotations

import numpy as np
from scipy import signal

from trussnb.method import modal_id as _pkg  # welch_csd, svd_spectrum (see __init__)
from trussnb.method.modal_basics import ModalIDError, _check

__all__ = ["cross_spectral_matrix", "welch_csd", "svd_spectrum", "fdd"]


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
    return _pkg.welch_csd(y.T, y.T, fs, nperseg)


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
    f, S, U, _ = _pkg.svd_spectrum(y, fs, nperseg=nperseg)
    return f, S, U[:, :, 0]
