"""Is it damage or the record's scatter: one test of a case's modes against the baseline's.

The modes of a damaged case (D) and of the undamaged baseline (U) each come with their
bootstrap samples (:mod:`trussnb.method.uncertainty`). From them, per tracked mode k:

* **frequency**: z_k = −δ_k / σ_δ,k with δ_k = f_D,k / f_U,k − 1 and σ²_δ,k the variance
  of that ratio from the two cases' bootstrap variances. The test is one-sided: a loss of
  stiffness lowers every natural frequency (Rayleigh's quotient: K decreases, M does
  not), so only a fall counts; p_k = 1 − Φ(z_k).
* **shape**: the MAC deficit m_k = 1 − MAC(φ_U,k, φ_D,k), and its null distribution —
  the deficit between two records of one shape — from the bootstrap: the MAC of
  φ_D + (S_U^b − S̄_U) with φ_D + (S_D^b − S̄_D). A scaled χ² (c χ²_ν, moments
  matched) gives p'_k = P(deficit ≥ m_k).

**One statistic, one threshold**: the smallest of the 2K p-values, Šidák-adjusted,
p = 1 − (1 − min p)^(2K); damage is declared when p < α (5 %). Testing 2K quantities
does not multiply the false alarms: under no damage, with independent p-values, P(p < α)
= α, and correlated ones make the test conservative. The false-alarm rate is measured,
not assumed (``benchmarks/bench_damage_detection.py``).

A temperature change moves every frequency too (steel's E by about −0.03 %/°C, so
±10 °C is ∓0.15 % in frequency); :func:`detect_change` takes an optional
``frequency_allowance`` [1], a relative fall that is not counted as damage (e.g. the
range the site's temperature explains).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy import stats

from trussnb.io.conventions import modal_estimate
from trussnb.method.modal_basics import sign_to

__all__ = ["ModeSet", "ChangeTest", "detect_change", "relative_change"]


@dataclass(frozen=True)
class ModeSet:
    """One case's tracked modes and their bootstrap samples.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    frequency : ndarray, shape (K,)
        Frequencies [Hz].
    shapes : ndarray, shape (K, P)
        Vertical shapes at the points [1], unit norm (NaN: not measured).
    frequency_boot : ndarray, shape (B, K)
        Bootstrap frequencies [Hz] (NaN: missed).
    shape_boot : ndarray, shape (B, K, P)
        Bootstrap shapes [1], signs aligned with ``shapes``.
    """

    frequency: np.ndarray
    shapes: np.ndarray
    frequency_boot: np.ndarray
    shape_boot: np.ndarray

    @classmethod
    def from_modal_id(cls, ds, record=None) -> "ModeSet":
        """From a stage-05 ``modal_id`` dataset (its last record by default).

        Parameters
        ----------
        ds : xarray.Dataset
            The ``modal_id`` (with ``frequency_boot`` and ``shape_boot``).
        record : str, optional
            The record (default: the last, the whole one).

        Returns
        -------
        ModeSet
            Its frequencies by the case's estimator (EFDD's, or with ``modal.method:
            ssi`` SSI's where SSI found the mode:
            :func:`trussnb.io.conventions.modal_estimate`, the estimate its bootstrap
            samples are of), shapes and bootstrap samples.

        Raises
        ------
        KeyError
            The dataset has no bootstrap samples.
        """
        r = ds.isel(record=-1) if record is None else ds.sel(record=record)
        if "frequency_boot" not in r:
            raise KeyError("this modal_id has no bootstrap samples (modal.bootstrap: 0)")
        return cls(modal_estimate(r).values, r.shape.values, r.frequency_boot.values,
                   r.shape_boot.values)


@dataclass(frozen=True)
class ChangeTest:
    """The result of :func:`detect_change`.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    detected : bool
        p < ``alpha``.
    p_value : float
        The Šidák-adjusted smallest p-value [1].
    alpha : float
        The test's level [1].
    frequency_change : ndarray, shape (K,)
        δ_k = f_D / f_U − 1 [1].
    frequency_change_se : ndarray, shape (K,)
        Its standard error [1].
    frequency_z : ndarray, shape (K,)
        −δ_k / σ_δ,k (after the allowance) [1].
    frequency_p : ndarray, shape (K,)
        One-sided p-values of the frequency falls [1].
    mac_deficit : ndarray, shape (K,)
        1 − MAC(φ_U, φ_D) [1].
    mac_p : ndarray, shape (K,)
        p-values of the deficits [1].
    shape_change : ndarray, shape (K, P)
        φ_D − φ_U [1].
    shape_change_se : ndarray, shape (K, P)
        Its standard error [1].
    """

    detected: bool
    p_value: float
    alpha: float
    frequency_change: np.ndarray
    frequency_change_se: np.ndarray
    frequency_z: np.ndarray
    frequency_p: np.ndarray
    mac_deficit: np.ndarray
    mac_p: np.ndarray
    shape_change: np.ndarray
    shape_change_se: np.ndarray


def _mac(a, b) -> np.ndarray:
    """MAC along the last axis, NaN entries left out."""
    ok = np.isfinite(a) & np.isfinite(b)
    a, b = np.where(ok, a, 0.0), np.where(ok, b, 0.0)
    return np.sum(a * b, -1) ** 2 / (np.sum(a * a, -1) * np.sum(b * b, -1))


def relative_change(u: ModeSet, d: ModeSet) -> tuple[np.ndarray, np.ndarray]:
    """δ = f_D / f_U − 1 and its standard error from the two cases' bootstraps.

    Parameters
    ----------
    u, d : ModeSet
        The undamaged (baseline) and the damaged case's modes.

    Returns
    -------
    delta : ndarray, shape (K,)
        The relative change [1].
    se : ndarray, shape (K,)
        Its standard error [1] (first-order, from the bootstrap variances).
    """
    delta = d.frequency / u.frequency - 1.0
    var_d = np.nanvar(d.frequency_boot, axis=0, ddof=1)
    var_u = np.nanvar(u.frequency_boot, axis=0, ddof=1)
    se = np.sqrt(var_d / u.frequency ** 2 + d.frequency ** 2 * var_u / u.frequency ** 4)
    return delta, se


def _scaled_chi2_sf(x: float, null: np.ndarray) -> float:
    """P(X ≥ x) for X ~ c χ²_ν with the moments of ``null``."""
    null = null[np.isfinite(null)]
    if len(null) < 5 or not np.var(null) > 0:
        return float("nan")
    m, v = float(np.mean(null)), float(np.var(null, ddof=1))
    if not m > 0:                      # a null of rounding error only
        return float("nan")
    c, nu = v / (2 * m), 2 * m * m / v
    return float(stats.chi2.sf(x / c, nu))


def detect_change(u: ModeSet, d: ModeSet, *, alpha: float,
                  frequency_allowance: float = 0.0, use_shapes: bool = True,
                  use=None) -> ChangeTest:
    """Whether the damaged case's modes differ from the baseline's beyond their scatter.

    Parameters
    ----------
    u, d : ModeSet
        The undamaged (baseline) and the tested case's modes, the same K modes in the
        same order, shapes at the same points.
    alpha : float
        The test's level (false-alarm rate) [1] (a case's ``detection.alpha``).
    frequency_allowance : float, optional
        A relative frequency fall not counted as damage [1] (e.g. 0.0015 for ±10 °C of
        steel); the fall is reduced by it before its z.
    use_shapes : bool, optional
        Test the MAC deficits too (default) or the frequencies alone.
    use : array_like of bool, shape (K,), optional
        The modes tested (default all); e.g. not a mode whose band reaches the
        Nyquist frequency, where the estimator may take another peak.

    Returns
    -------
    ChangeTest
    """
    with warnings.catch_warnings():          # a point lost in every bootstrap record: NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        return _detect_change(u, d, alpha, frequency_allowance, use_shapes, use)


def _detect_change(u, d, alpha, frequency_allowance, use_shapes, use) -> ChangeTest:
    if u.frequency.shape != d.frequency.shape or u.shapes.shape != d.shapes.shape:
        raise ValueError(f"the two cases' modes differ in number or points: "
                         f"{u.shapes.shape} and {d.shapes.shape}")
    if not 0 < alpha < 1:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    delta, se = relative_change(u, d)
    z = (-delta - float(frequency_allowance)) / se      # a fall beyond the allowance
    p_f = stats.norm.sf(z)
    sign = sign_to(d.shapes, u.shapes)          # d's shapes turned to u's signs
    phi_d = d.shapes * sign
    dphi = phi_d - u.shapes
    dphi_se = np.sqrt(np.nanvar(u.shape_boot, axis=0, ddof=1)
                      + np.nanvar(d.shape_boot, axis=0, ddof=1))
    deficit = 1.0 - _mac(u.shapes, phi_d)
    p_m = np.full(len(deficit), np.nan)
    if use_shapes:
        eu = u.shape_boot - np.nanmean(u.shape_boot, axis=0)
        sd = d.shape_boot * sign[None]
        ed = sd - np.nanmean(sd, axis=0)
        null = 1.0 - _mac(phi_d[None] + eu, phi_d[None] + ed)      # (B, K)
        p_m = np.array([_scaled_chi2_sf(deficit[k], null[:, k]) for k in range(len(deficit))])
    use = np.ones(len(delta), bool) if use is None else np.asarray(use, bool)
    ps = np.concatenate([p_f[use], p_m[use][np.isfinite(p_m[use])]])
    ps = ps[np.isfinite(ps)]
    if not len(ps):
        raise ValueError("no mode has a bootstrap spread to test against")
    p = float(1.0 - (1.0 - ps.min()) ** len(ps))
    return ChangeTest(bool(p < alpha), p, float(alpha), delta, se, z, p_f, deficit, p_m,
                      dphi, dphi_se)
