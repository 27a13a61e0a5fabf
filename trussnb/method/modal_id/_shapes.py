"""Mode shapes and their comparison: Eq. 12's correlation coefficient, a singular
vector's real form, a reference shape's checks."""
from __future__ import annotations

import numpy as np

from trussnb.method.modal_basics import ModalIDError

__all__ = ["correlation_coefficient"]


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
