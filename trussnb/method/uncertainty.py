"""How sure is each identified mode: a parametric bootstrap of the record.

An FDD/EFDD estimate has no textbook variance: its random error depends on the
record's length, the mode's damping, the noise, the Welch segments and on every
choice of the picker and the bell, and on the SPEC truss's 12-s videos it was
measured at 1.5–3.2 times the classic √(ζ/(2π f T)). A record of 12 s at
120 fps also holds only four 512-sample Welch segments, too few to resample
segments (a non-parametric block bootstrap of the spectrum) or to split the
record into independent blocks. So the uncertainty is taken from the record
itself by a **parametric bootstrap**:

1. **the record's own model**: the identified modes (frequency f_k, damping ζ_k,
   real shape φ_k) and the other modes the record shows (their neighbours, found
   by automatic detection, which leak into their estimates); each mode's modal variance σ_k² from its modal coordinate
   q_k = (Φ⁺ y)_k — Φ⁺ the pseudo-inverse of the found shapes — by fitting the
   expected Welch spectrum of a sampled SDOF oscillator
   (:func:`trussnb.method.modal_id.sdof_model_spectrum`) to q_k's spectrum near
   the peak, above its floor; and each channel's white noise level from the
   residual y − Φ q (the median of its spectrum in the band of the modes,
   divided by 1 − P_cc, the share of channel c's noise the projection P onto
   the shapes leaves in the residual);
2. **B records like it**: each mode an AR(2) process with the poles of the
   oscillator sampled at 4 times the rate, exp((−ζ ± i √(1 − ζ²)) ω Δt), started
   stationary and taken every fourth step (so its spectrum folds at fs/2 as a
   sampled oscillator's does), scaled to σ_k, times its shape, plus the
   channels' noise — of the record's length and rate;
3. **the same estimator on each** (the caller's ``identify``, so the bands, the
   prior, the detection criterion and the EFDD settings are those of the
   estimate itself), each mode matched to the original one it is (by band, or
   by Eq. 13's per-mode term and MAC ≥ 0.8). A mode's estimate is
   :attr:`ModeEstimate.frequency` and ``damping``: SSI-cov's where SSI identified
   it (``modal.method: ssi``), else EFDD's; a bootstrap record's estimate of it is
   taken from the same one (a mode SSI found: the record's SSI estimate, NaN —
   missed — where SSI did not find it there, never EFDD's in its place).

The spread of the B estimates about the value they were simulated at is the
standard error; their mean offset from it is the estimator's bias at that
value (EFDD's damping, in particular, is biased on short records). The
interval is the bias-corrected normal one, θ̂ − b̂ ± z σ̂ (z for the level,
1.645 at 90 %), so a biased estimator's interval still sits where the true value
is likely to be. What the model leaves out — modes not found, a coloured
excitation, noise that is not white — it does not cover; the coverage on truth
records is measured, not assumed (``benchmarks/bench_mode_uncertainty.py``).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from scipy import signal, stats

from trussnb.method.modal_basics import ModalIDError, aligned, best_match, mac
from trussnb.method.modal_id import (ModeEstimate, identify_modes, sdof_model_spectrum,
                                     segment_length)

__all__ = ["RecordModel", "ModeUncertainty", "record_model", "other_modes",
           "simulate_records", "bias_corrected_interval", "bootstrap_modes", "match_modes"]


@dataclass(frozen=True)
class RecordModel:
    """The generating model fitted to a record (step 1 of the module docstring).

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    frequency : ndarray, shape (K,)
        Natural frequencies [Hz].
    damping : ndarray, shape (K,)
        Damping ratios [1].
    shapes : ndarray, shape (K, ch)
        Real mode shapes [1], unit norm.
    modal_std : ndarray, shape (K,)
        Standard deviation of each modal coordinate [record unit].
    noise_std : ndarray, shape (ch,)
        White noise standard deviation per channel [record unit].
    fs : float
        Sampling rate [Hz].
    n_samples : int
        Record length [samples].
    """

    frequency: np.ndarray
    damping: np.ndarray
    shapes: np.ndarray
    modal_std: np.ndarray
    noise_std: np.ndarray
    fs: float
    n_samples: int


@dataclass(frozen=True)
class ModeUncertainty:
    """Standard errors, biases and intervals of one mode's estimates.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    frequency_se, frequency_bias : float
        Of the mode's frequency estimate [Hz] (:attr:`ModeEstimate.frequency`: SSI's
        where SSI identified the mode, else EFDD's).
    frequency_ci : tuple of float
        Its interval (low, high) [Hz] at ``level``.
    damping_se, damping_bias : float
        Of its damping ratio estimate [1] (the same estimator's).
    damping_ci : tuple of float
        Its interval [1].
    shape_se : ndarray, shape (ch,)
        Of each shape component [1] (the shape unit norm, signs aligned).
    shape_ci : ndarray, shape (2, ch)
        Each component's interval (low row, high row) [1].
    level : float
        The intervals' nominal level [1].
    n_boot : int
        Bootstrap records analysed.
    n_missed : int
        Of them, those where the estimator did not find this mode.
    """

    frequency_se: float
    frequency_bias: float
    frequency_ci: tuple
    damping_se: float
    damping_bias: float
    damping_ci: tuple
    shape_se: np.ndarray
    shape_ci: np.ndarray
    level: float
    n_boot: int
    n_missed: int


def _floor(p: np.ndarray) -> float:
    return float(np.median(p))


def other_modes(y: np.ndarray, fs: float, modes: Sequence[ModeEstimate], *,
                nperseg: int | None, ssi: dict | None = None) -> list[ModeEstimate]:
    """The modes the record shows besides ``modes`` (automatic detection,
    :func:`trussnb.method.mode_detection.detect_modes`, or with ``ssi`` SSI-cov's
    clusters): a tracked mode's neighbours, which leak into its estimate and so belong
    in the bootstrap's model. A found mode within two lines of a tracked one with
    MAC ≥ 0.8 is that mode, not another.

    Parameters
    ----------
    y : ndarray, shape (n_time, ch)
        The record.
    fs : float
        Sampling rate [Hz].
    modes : sequence of ModeEstimate
        The tracked modes.
    nperseg : int or None
        Welch segment length [samples] (the identification's;
        :func:`~trussnb.method.modal_id.segment_length`).
    ssi : dict, optional
        Find them by SSI-cov (``identify_modes(..., method="ssi", ssi=ssi)``; ``{}``
        for its defaults), as the tracked modes were with ``modal.method: ssi``: it
        separates neighbours the spectrum's detection takes as one (on the SPEC
        truss, V2's at 26.5 Hz and V3's at 59.98 Hz). None: the detection.

    Returns
    -------
    list of ModeEstimate
        The other modes found (none if the detection fails).
    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            nper = segment_length(len(y), nperseg, warn=False)
            found = (identify_modes(y, fs, nperseg=nper) if ssi is None else
                     identify_modes(y, fs, nperseg=nper, method="ssi", ssi=ssi or None))
    except ModalIDError:
        return []
    df = fs / nper
    out = []
    for m in found:
        if not np.isfinite(m.frequency):
            continue
        same = any(abs(m.frequency - t.frequency) <= 2 * df
                   and mac(m.shape, t.shape) >= 0.8 for t in modes)
        if not same:
            out.append(m)
    return out


def record_model(y: np.ndarray, fs: float, modes: Sequence[ModeEstimate], *,
                 nperseg: int | None, others: Sequence[ModeEstimate] = ()) -> RecordModel:
    """Fit the bootstrap's generating model to a record (module docstring, step 1).

    Parameters
    ----------
    y : ndarray, shape (n_time, ch)
        The record the modes were identified on.
    fs : float
        Sampling rate [Hz].
    modes : sequence of ModeEstimate
        Its identified modes (their ``frequency`` and ``damping`` — SSI's where SSI
        identified the mode, else EFDD's —, shapes over ``ch``).
    nperseg : int or None
        Welch segment of the spectra fitted [samples] (the identification's;
        :func:`~trussnb.method.modal_id.segment_length`).
    others : sequence of ModeEstimate, optional
        Further modes the record shows (:func:`other_modes`), simulated too; they
        come after ``modes`` in the model.

    Returns
    -------
    RecordModel

    Raises
    ------
    ModalIDError
        No mode, a mode without a frequency, or shapes of another length
        than the record's channels.
    """
    y = np.asarray(y, float)
    if not len(modes):
        raise ModalIDError("no mode to bootstrap")
    n_ch = np.asarray(y).shape[1]
    modes = list(modes) + list(others)[:max(0, n_ch - len(modes) - 1)]
    f = np.array([m.frequency for m in modes], float)
    if not np.isfinite(f).all():
        raise ModalIDError(f"modes without a frequency: {np.round(f, 3).tolist()} Hz")
    z = np.array([m.damping for m in modes], float)
    z = np.where(np.isfinite(z) & (z > 0), z, 0.01)          # an unfitted damping: 1 %
    z = np.clip(z, 1e-4, 0.3)
    phi = np.array([np.real(m.shape) for m in modes], float)
    if phi.shape[1] != y.shape[1]:
        raise ModalIDError(f"shapes of {phi.shape[1]} channels for a record of {y.shape[1]}")
    phi /= np.linalg.norm(phi, axis=1, keepdims=True)
    n, ch = y.shape
    K = len(f)
    nper = segment_length(n, nperseg, warn=False)
    y0 = y - y.mean(0)
    q = y0 @ np.linalg.pinv(phi)                              # (n, K): y ≈ q Φ
    fl, P = signal.welch(q, fs, window="hann", nperseg=nper, axis=0)
    df = fl[1] - fl[0]
    modal_std = np.zeros(K)
    for k in range(K):
        m = sdof_model_spectrum(f[k], z[k], fs, nper)[:len(fl)]
        near = np.abs(fl - f[k]) <= max(2.5 * df, 3 * z[k] * f[k])
        p = P[:, k] - _floor(P[:, k])
        c = max(float(np.sum(p[near] * m[near]) / np.sum(m[near] ** 2)), 0.0)
        modal_std[k] = np.sqrt(c * df * np.sum(m))
    r = y0 - q @ phi
    fr, R = signal.welch(r, fs, window="hann", nperseg=nper, axis=0)
    band = (fr >= 0.5 * f.min()) & (fr <= min(1.5 * f.max(), fs / 2))
    level = np.median(R[band], axis=0) if band.sum() >= 3 else np.median(R, axis=0)
    # the residual keeps 1 − P_cc of channel c's noise (P the projection onto the shapes)
    keep = 1.0 - np.diag(phi.T @ np.linalg.pinv(phi @ phi.T) @ phi)
    noise_std = np.sqrt(level / np.clip(keep, 0.05, 1.0) * fs / 2)
    return RecordModel(f, z, phi, modal_std, noise_std, float(fs), int(n))


def simulate_records(model: RecordModel, n_records: int, *, seed: int = 0, sub: int = 4
                     ) -> np.ndarray:
    """B records of the model (module docstring, step 2).

    Each modal coordinate is an AR(2) process at ``sub`` times the sampling rate
    (the sampled oscillator's poles), then sampled every ``sub``-th step without a
    filter: the spectrum of a sampled continuous oscillator, folded at fs/2 as a
    camera's record is, not the AR(2) of the sampling rate's own skirts.

    Parameters
    ----------
    model : RecordModel
        The record's model (:func:`record_model`).
    n_records : int
        B, the records made.
    seed : int, optional
        The generator's seed.
    sub : int, optional
        Steps of the AR(2) processes per sample.

    Returns
    -------
    ndarray, shape (n_records, n_samples, ch)
    """
    rng = np.random.default_rng(seed)
    n, dt = model.n_samples, 1.0 / (model.fs * sub)
    out = rng.standard_normal((n_records, n, len(model.noise_std))) * model.noise_std
    for k in range(len(model.frequency)):
        w, z = 2 * np.pi * model.frequency[k], model.damping[k]
        rho = np.exp(-z * w * dt)
        a = [1.0, -2 * rho * np.cos(w * np.sqrt(1 - z ** 2) * dt), rho ** 2]
        burn = int(min(20 * n * sub, np.ceil(8.0 / (z * w * dt))))   # e^-8 of the start gone
        e = rng.standard_normal((n_records, burn + n * sub))
        x = signal.lfilter([1.0], a, e, axis=1)[:, burn::sub]   # sampled, aliasing and all
        x *= model.modal_std[k] / x.std(axis=1, keepdims=True).clip(1e-300)
        out += x[:, :, None] * model.shapes[k][None, None, :]
    return out


def match_modes(reference: Sequence[ModeEstimate], found: Sequence[ModeEstimate], *,
                by_order: bool, min_mac: float = 0.8, max_rel: float = 0.1) -> list:
    """Each reference mode's counterpart in ``found`` (or None).

    By order (one mode per band: the same index) or, without bands, the found
    mode minimising ((f − f_ref)/f_ref)² + (1 − MAC) among those with MAC ≥
    ``min_mac`` within ``max_rel`` in frequency, each used once.

    Parameters
    ----------
    reference : sequence of ModeEstimate
        The record's own modes.
    found : sequence of ModeEstimate
        A bootstrap record's modes.
    by_order : bool
        Match by index (modes identified in bands).
    min_mac : float, optional
        The least MAC of a match [1].
    max_rel : float, optional
        The largest relative frequency difference of a match [1].

    Returns
    -------
    list of ModeEstimate or None
        One per reference mode.
    """
    if by_order:
        return [found[k] if k < len(found) else None for k in range(len(reference))]
    out, used = [], set()
    f_found = [m.frequency for m in found]
    s_found = [m.shape for m in found]
    for r in reference:
        best, _ = best_match(r.frequency, r.shape, f_found, s_found, min_mac=min_mac,
                             max_rel=max_rel, skip=used)
        out.append(None if best is None else found[best])
        if best is not None:
            used.add(best)
    return out


def _same_estimate(found: ModeEstimate, like: ModeEstimate) -> tuple[float, float]:
    """``found``'s frequency and damping by the estimator that gave ``like``'s: SSI's
    when ``like``'s are SSI's (NaN if SSI missed the mode in ``found``'s record),
    else EFDD's."""
    if np.isfinite(like.frequency_ssi):
        return found.frequency_ssi, found.damping_ssi
    return found.frequency_efdd, found.damping_efdd


def bias_corrected_interval(samples: np.ndarray, estimate, level: float):
    """Standard error, bias and the bias-corrected normal interval of an estimate from its
    bootstrap samples: θ̂ − b̂ ± z σ̂ (the module docstring).

    Parameters
    ----------
    samples : ndarray, shape (B, …)
        Bootstrap estimates (NaN: missed).
    estimate : float or ndarray, shape (…)
        The record's own estimate x₀.
    level : float
        Nominal level, in (0, 1).

    Returns
    -------
    se, bias : ndarray, shape (…)
        NaN where fewer than 5 samples are finite.
    interval : tuple of ndarray
        (x₀ − bias − z se, x₀ − bias + z se), z the normal quantile of ``level``.
    """
    x = np.asarray(samples, float)
    x0 = np.asarray(estimate, float)
    few = np.isfinite(x).sum(axis=0) < 5
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)       # all-NaN columns
        se = np.where(few, np.nan, np.nanstd(x, axis=0, ddof=1))
        bias = np.where(few, np.nan, np.nanmean(x, axis=0) - x0)
    z = stats.norm.ppf(0.5 + level / 2)
    centre = x0 - bias
    return se, bias, (centre - z * se, centre + z * se)


def bootstrap_modes(y: np.ndarray, fs: float, modes: Sequence[ModeEstimate],
                    identify: Callable[[np.ndarray], Sequence[ModeEstimate]], *,
                    n_boot: int, level: float, nperseg: int | None,
                    by_order: bool = True, seed: int = 0, return_samples: bool = False,
                    others=True):
    """Standard errors and intervals of every identified mode (module docstring).

    Parameters
    ----------
    y : ndarray, shape (n_time, ch)
        The record.
    fs : float
        Sampling rate [Hz].
    modes : sequence of ModeEstimate
        What ``identify(y)`` gave.
    identify : callable
        ``identify(record) -> list of ModeEstimate``: the estimator, as it was
        run on ``y``.
    n_boot : int
        Bootstrap records B, at least 10 (a case's ``modal.bootstrap``).
    level : float
        Nominal interval level, in (0, 1) (``modal.ci_level``).
    nperseg : int or None
        Welch segment of the model fit [samples] (the identification's).
    by_order : bool, optional
        Modes returned one per band, in order (True) or found (False, matched).
    seed : int, optional
        Seed of the bootstrap records.
    return_samples : bool, optional
        Also return the bootstrap estimates.
    others : bool or sequence of ModeEstimate, optional
        Simulate the record's other modes too (:func:`other_modes`: the tracked
        modes' neighbours leak into their estimates, shapes above all); a sequence:
        those, already found on ``y`` by :func:`other_modes`.

    Returns
    -------
    list of ModeUncertainty
        One per mode of ``modes``, of its ``frequency`` and ``damping`` (SSI's where
        SSI identified it, else EFDD's: the module docstring, step 3).
    samples : dict, optional
        ``frequency`` and ``damping`` (B, K) and ``shape`` (B, K, ch), NaN where
        a mode was missed.

    Raises
    ------
    ModalIDError
        As :func:`record_model`; fewer than 10 records, or a level outside (0, 1).
    """
    if n_boot < 10:
        raise ModalIDError(f"n_boot must be at least 10, got {n_boot}")
    if not 0 < level < 1:
        raise ModalIDError(f"level must be in (0, 1), got {level}")
    extra = (other_modes(y, fs, modes, nperseg=nperseg) if others is True
             else list(others) if others is not False else [])
    model = record_model(y, fs, modes, nperseg=nperseg, others=extra)
    K, ch = len(modes), model.shapes.shape[1]
    F = np.full((n_boot, K), np.nan)
    Z = np.full((n_boot, K), np.nan)
    S = np.full((n_boot, K, ch), np.nan)
    for b, rec in enumerate(simulate_records(model, n_boot, seed=seed)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                got = identify(rec)
            except ModalIDError:
                continue
        for k, m in enumerate(match_modes(modes, got, by_order=by_order)):
            if m is None:
                continue
            F[b, k], Z[b, k] = _same_estimate(m, modes[k])
            s = np.real(m.shape) / np.linalg.norm(m.shape)
            S[b, k] = aligned(s, model.shapes[k])
    out = []
    for k, m in enumerate(modes):
        shape0 = np.real(m.shape) / np.linalg.norm(m.shape)

        fse, fb, fci = bias_corrected_interval(F[:, k], m.frequency, level)
        zse, zb, zci = bias_corrected_interval(Z[:, k], m.damping, level)
        sse, _, sci = bias_corrected_interval(S[:, k], shape0, level)
        out.append(ModeUncertainty(float(fse), float(fb), (float(fci[0]), float(fci[1])),
                                   float(zse), float(zb), (float(zci[0]), float(zci[1])),
                                   np.asarray(sse), np.vstack(sci), float(level), int(n_boot),
                                   int(np.sum(~np.isfinite(F[:, k])))))
    if return_samples:
        return out, {"frequency": F, "damping": Z, "shape": S}
    return out
