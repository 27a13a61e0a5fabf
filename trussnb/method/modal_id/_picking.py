"""Picking a mode's FDD peak in a band: the classic picker (s₁'s highest peak of the
expected shape) and the robust one (the MAC-tracked spectrum, gated and smoothed); the
neighbouring modes' shapes near a peak."""
from __future__ import annotations

import warnings

import numpy as np

from trussnb.method.modal_basics import ModalIDError, _mac_rows, mac
from trussnb.method.modal_id._shapes import _real_shape, _reference

__all__ = ["pick_peak", "tracked_spectrum", "pick_mode"]


def _band_text(band) -> str:
    """A band (lo, hi) as text, "6-10 Hz", with plain floats (never numpy reprs)."""
    try:
        lo, hi = (float(x) for x in band)
    except (TypeError, ValueError):
        return f"{band!r} (not (lo, hi))"
    return f"{lo:g}-{hi:g} Hz"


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
