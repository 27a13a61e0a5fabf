"""The record's spectra: the Welch cross-spectral density matrix and its SVD at every
line (FDD), with the checks of the record and its rate."""
from __future__ import annotations

import warnings

import numpy as np
from scipy import signal

from trussnb.method import modal_id as _pkg  # welch_csd, svd_spectrum (see __init__)
from trussnb.method.modal_basics import ModalIDError, _check

__all__ = ["cross_spectral_matrix", "welch_csd", "svd_spectrum", "fdd", "segment_length",
           "MIN_SEGMENT"]

#: Fewest samples a Welch segment (and so a record) may have: 33 lines from DC to
#: the Nyquist frequency, enough for a peak and its half-power band in a few lines.
MIN_SEGMENT = 64


def segment_length(n_samples: int, nperseg: int | None = None, *, fs: float | None = None,
                   warn: bool = True) -> int:
    """The Welch segment length for a record of ``n_samples`` samples.

    Given ``nperseg`` that the record holds, it is kept. A record shorter than
    ``nperseg`` is analysed in one segment of the whole record (a warning states
    the resolution); None chooses from the record: the largest power of two that
    gives at least 15 half-overlapping segments (``n_samples / 8``: enough averages
    for a stable spectrum), at least :data:`MIN_SEGMENT` and at most the record.

    Parameters
    ----------
    n_samples : int
        Samples in the record.
    nperseg : int, optional
        The segment length asked for [samples] (a case's ``modal.nperseg``).
    fs : float, optional
        Sampling rate [Hz], for the resolution the warning states.
    warn : bool, optional
        Warn of a record shorter than ``nperseg`` (False: a caller that has
        already said so, e.g. the bootstrap after the identification).

    Returns
    -------
    nperseg : int
        The segment length used [samples].

    Raises
    ------
    ModalIDError
        The record is shorter than :data:`MIN_SEGMENT`, or ``nperseg`` is below it.

    Warns
    -----
    UserWarning
        The record is shorter than ``nperseg``.

    Examples
    --------
    >>> from trussnb.method.modal_id import segment_length
    >>> segment_length(7200), segment_length(1200, 512), segment_length(75)
    (512, 512, 64)
    """
    n = int(n_samples)
    if n < MIN_SEGMENT:
        raise ModalIDError(f"the record has {n} samples; modal identification needs at least "
                           f"{MIN_SEGMENT}")
    if nperseg is None:
        return int(min(n, max(MIN_SEGMENT, 2 ** int(np.floor(np.log2(n / 8))))))
    nperseg = int(nperseg)
    if nperseg < MIN_SEGMENT:
        raise ModalIDError(f"the segment length is {nperseg} samples; at least {MIN_SEGMENT}")
    if n < nperseg and not warn:
        return n
    if n < nperseg:
        res = f", a resolution of {float(fs) / n:.3g} Hz" if fs else ""
        warnings.warn(f"the record has {n} samples, fewer than the segment length {nperseg}: "
                      f"it is analysed in one segment of {n} samples{res}", stacklevel=3)
        return n
    return nperseg


def cross_spectral_matrix(y: np.ndarray, fs: float, *, nperseg: int | None = None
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
        Welch segment length [samples]; see :func:`segment_length` (None: chosen
        from the record; longer than the record: the whole record, with a warning).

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
        or is shorter than :data:`MIN_SEGMENT`.
    """
    fs = _check_rate(fs)
    y = _check_record(y, nperseg)
    return _pkg.welch_csd(y.T, y.T, fs, segment_length(len(y), nperseg, fs=fs))


def _check_rate(fs) -> float:
    """``fs`` as a float, or a :class:`ModalIDError` if it is not a finite positive rate."""
    try:
        rate = float(fs)
    except (TypeError, ValueError):
        raise ModalIDError(f"fs must be the sampling rate in Hz (a number), got {fs!r}") from None
    if not (np.isfinite(rate) and rate > 0):
        raise ModalIDError(f"fs must be a finite sampling rate > 0 Hz, got {rate:g}")
    return rate


def _check_record(y, nperseg: int | None) -> np.ndarray:
    """The record as (time, ch) floats (:func:`~trussnb.method.modal_basics._check`); a
    record with fewer samples than channels and than ``nperseg`` (or
    :data:`MIN_SEGMENT`) gets the hint that it may be (channels, samples)."""
    a = np.asarray(y, float)
    least = max(MIN_SEGMENT, nperseg or 0)
    if a.ndim == 2 and a.shape[0] < a.shape[1] and a.shape[0] < least:
        raise ModalIDError(f"the record has {a.shape[0]} samples × {a.shape[1]} channels, fewer "
                           f"samples than the segment length {least}: did you pass "
                           f"(channels, samples)? pass Y.T (the record is (time, channel))")
    return _check(a, MIN_SEGMENT)


def welch_csd(a: np.ndarray, b: np.ndarray, fs: float, nperseg: int
              ) -> tuple[np.ndarray, np.ndarray]:
    """The Welch CSD of every channel of ``a`` with every channel of ``b`` (Hann, 50 %
    overlap, constant detrend): f (n_freq,) and G (n_freq, n_a, n_b), G[i, j] the CSD
    of a_i with b_j; ``a``, ``b`` are (channel, time).

    Parameters
    ----------
    a : ndarray, shape (n_a, n_time)
        The first channels.
    b : ndarray, shape (n_b, n_time)
        The second channels.
    fs : float
        Sampling rate [Hz].
    nperseg : int
        Segment length [samples].

    Returns
    -------
    f : ndarray, shape (n_freq,)
        Frequencies [Hz].
    G : ndarray of complex, shape (n_freq, n_a, n_b)
        The CSDs [(unit)²/Hz].
    """
    f, G = signal.csd(a[:, None, :], b[None, :, :], fs=fs, window="hann", nperseg=nperseg,
                      noverlap=nperseg // 2, detrend="constant", axis=-1)
    return f, np.moveaxis(G, -1, 0)


def svd_spectrum(y: np.ndarray, fs: float, *, nperseg: int | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """FDD in full: the SVD G = U S Uᴴ of the CSD matrix at every line.

    Parameters
    ----------
    y : array_like, shape (time, ch) or (time,)
        The record, in any unit (here displacements [m]).
    fs : float
        Sampling rate [Hz].
    nperseg : int, optional
        Welch segment length [samples]; see :func:`segment_length` (None: chosen
        from the record; longer than the record: the whole record, with a warning).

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


def fdd(y: np.ndarray, fs: float, *, nperseg: int | None = None
        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frequencies, singular values and first singular vectors (FDD).

    Parameters
    ----------
    y : array_like, shape (time, ch) or (time,)
        The record, in any unit (here displacements [m]).
    fs : float
        Sampling rate [Hz].
    nperseg : int, optional
        Welch segment length [samples]; see :func:`segment_length` (None: chosen
        from the record; longer than the record: the whole record, with a warning).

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
