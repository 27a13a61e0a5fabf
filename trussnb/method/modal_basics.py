"""What every modal-identification module shares: its error, the record check and MAC.

MAC: the modal assurance criterion (Pastor et al. 2012).
"""
from __future__ import annotations

import numpy as np

__all__ = ["ModalIDError", "mac"]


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
