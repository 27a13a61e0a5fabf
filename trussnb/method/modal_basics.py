"""What every modal-identification module shares: its error, the record check and MAC.

MAC: the modal assurance criterion (Pastor et al. 2012).
"""
from __future__ import annotations

import numpy as np

__all__ = ["ModalIDError", "mac", "best_match", "sign_to", "aligned"]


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


def mac(a: np.ndarray, b: np.ndarray) -> float:
    """Modal assurance criterion |aᴴb|² / ((aᴴa)(bᴴb)) of two shapes.

    Parameters
    ----------
    a, b : array_like
        The shapes, real or complex, any unit; flattened, of equal size.

    Returns
    -------
    mac : float
        MAC [1], in [0, 1].
    """
    a, b = np.asarray(a).ravel(), np.asarray(b).ravel()
    return float(np.abs(np.vdot(a, b)) ** 2 / (np.vdot(a, a).real * np.vdot(b, b).real))


def _mac_rows(U: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """MAC of every row of U (n, ch) with one shape."""
    ref = np.asarray(ref).ravel()
    return (np.abs(U.conj() @ ref) ** 2
            / (np.sum(np.abs(U) ** 2, -1) * np.vdot(ref, ref).real))


def best_match(f_ref: float, s_ref, frequencies, shapes, *, min_mac: float = 0.0,
               max_rel: float = np.inf, skip=()) -> tuple[int | None, float]:
    """The candidate mode most like a reference one by Eq. 13's term of one mode,
    ((f − f_ref) / f_ref)² + (1 − MAC(φ, φ_ref)).

    Parameters
    ----------
    f_ref : float
        The reference frequency [Hz].
    s_ref : array_like, shape (n,)
        The reference shape.
    frequencies : array_like, shape (m,)
        The candidates' frequencies [Hz]; a NaN one is passed over.
    shapes : array_like, shape (m, n)
        Their shapes; one with a NaN entry is passed over.
    min_mac, max_rel : float, optional
        The least MAC and the largest |f / f_ref − 1| a candidate may have.
    skip : collection of int, optional
        Candidates already taken.

    Returns
    -------
    index : int or None
        The best candidate's (the first on a tie); None if none qualifies.
    mac : float
        Its MAC with the reference (NaN for none).
    """
    best, cost, m_best = None, np.inf, float("nan")
    for j, (f, s) in enumerate(zip(frequencies, shapes)):
        if j in skip or not np.isfinite(f) or not np.all(np.isfinite(s)):
            continue
        c = mac(s, s_ref)
        d = f / f_ref - 1.0
        if c >= min_mac and abs(d) <= max_rel and d * d + 1.0 - c < cost:
            best, cost, m_best = j, d * d + 1.0 - c, c
    return best, m_best


def sign_to(shapes, reference) -> np.ndarray:
    """±1 per shape (…, n): the sign that turns it to its reference (…, n) — a
    non-negative dot product over the finite entries; +1 where the product is 0.

    Parameters
    ----------
    shapes : array_like, shape (..., n)
        The shapes (NaN entries ignored).
    reference : array_like, shape (..., n)
        Their references (broadcast against ``shapes``).

    Returns
    -------
    ndarray, shape (…, 1)
    """
    s = np.sign(np.nansum(np.asarray(shapes) * np.asarray(reference), axis=-1,
                          keepdims=True))
    return np.where(s == 0, 1.0, s)


def aligned(shapes, reference) -> np.ndarray:
    """``shapes`` turned to their references' signs (:func:`sign_to`).

    Parameters
    ----------
    shapes : array_like, shape (..., n)
        The shapes.
    reference : array_like, shape (..., n)
        Their references.

    Returns
    -------
    ndarray, shape (..., n)
        Each shape times ±1.
    """
    return np.asarray(shapes) * sign_to(shapes, reference)
