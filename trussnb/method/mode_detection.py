"""Modes found without bands or a prior: automatic peak detection on the FDD spectrum.

For a structure whose modes nobody listed (a user's bridge, §3.4 of the
paper without its FE prior), a mode is a line where one singular value of
the CSD matrix G(f) (:func:`trussnb.method.modal_id.svd_spectrum`) peaks
*and* its singular vector is a physical shape rather than noise:

1. **Prominence.** A local maximum of sⱼ(f) (j = 1 … ``n_sv``) whose
   topographic prominence (:func:`scipy.signal.find_peaks`) is at least
   ``prominence_db`` in 10·log₁₀ sⱼ — measured from the higher of the two
   valleys, so a small mode on a big one's flank counts by its own height.
2. **Modal coherence.** The singular vector is the same shape on the lines
   either side: on each side, the largest MAC of uⱼ(k) with one of that
   line's first ``n_sv`` vectors is ≥ ``coherence`` (where two modes cross,
   the shape passes from s₁ to s₂ between lines). Where noise or
   leakage makes the peak, the vector turns from line to line; a mode's
   vector holds over its half-power band (Brincker & Ventura 2015, §10.3,
   the "modal coherence" indicator).
3. **One mode once.** Candidates of s₁ are taken first, then those of s₂,
   each by height; a candidate within ``same_mode_width`` · f of an accepted
   mode whose shape has MAC ≥ ``same_mode_mac`` with it is that mode again
   (s₂ carries a mode near another mode's peak) and is dropped. A peak of s₂
   whose vector is a new shape — not the shape of any accepted mode, however
   far — is a close mode — where two modes share a band,
   s₁ follows one and s₂ the other — if it lies under a peak of s₁ (s₁ there
   within ``prominence_db`` of an accepted s₁ mode's peak nearby). Where s₁
   passes from one mode's flank to another's, in its valley, s₂ shows a peak
   of the weaker mode's tail with a coherent vector; that is not a mode.

Two modes that the resolution cannot tell apart are **warned about**, never
silently merged:

* two accepted modes on the same line: their frequencies are not resolved
  (a longer segment, hence a longer record, would resolve them);
  :func:`trussnb.method.modal_id.identify_modes` also warns where two modes'
  EFDD frequencies come out less than half a line apart;
* a prominent peak of s₁ itself where neither vector holds from line to line
  but the plane of the first two does, with s₂ within ``prominence_db`` of
  s₁: two modes in one
  peak (returned once, :attr:`DetectedMode.merged`);
* a prominent peak of s₁ that no mode was taken from (its vector does not
  hold: noise, or modes merged);
* a mode of s₁ alone whose vector turns across its own peak,
  MAC(u₁(k − 2), u₁(k + 2)) < ``rotation_mac`` while both lines are within
  10 dB of the peak: a second mode is hidden in the same peak.

The criterion's values (:data:`DETECTION`) were chosen on random synthetic
records (:func:`trussnb.synth.oma_records.random_modal_case`, tune seeds;
``benchmarks/tune_mode_detection.py`` prints the grid and the choice), never on
a record that a report shows.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy import signal

from trussnb.method.modal_basics import ModalIDError, _mac_rows, mac

__all__ = ["DETECTION", "DetectedMode", "detect_modes", "tracked_branches", "MergedModesWarning"]

#: The detection criterion, chosen on synthetic tune records
#: (benchmarks/tune_mode_detection.py): prominence [dB], coherence [MAC].
DETECTION = {"prominence_db": 6.0, "coherence": 0.8}


class MergedModesWarning(UserWarning):
    """Two modes that the spectrum's resolution may not tell apart."""


@dataclass(frozen=True)
class DetectedMode:
    """A mode found on the singular-value spectrum.

    Parameters
    ----------
    index : int
        Line of the peak (into ``f``).
    singular_index : int
        The singular value it peaks in (0: s₁, 1: s₂ …).
    frequency : float
        The line's frequency [Hz].
    prominence_db : float
        The peak's prominence in 10·log₁₀ s [dB].
    coherence : float
        The smaller MAC of its vector with the vectors of the lines either side [1].
    shape : ndarray of complex, shape (ch,)
        The singular vector at the peak [1].
    merged : bool, optional
        Two modes share the peak: the first two vectors span a plane that
        holds from line to line, but neither vector does alone; the shape is
        a mixture of the two (a :class:`MergedModesWarning` says so).
    """

    index: int
    singular_index: int
    frequency: float
    prominence_db: float
    coherence: float
    shape: np.ndarray
    merged: bool = False


def tracked_branches(S: np.ndarray, U: np.ndarray, n_sv: int = 2
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The first ``n_sv`` singular values re-ordered line by line into branches
    that each follow one shape.

    At each line the values are permuted so that branch b's vector has the
    largest total MAC with branch b's vector on the line before. Where two
    modes cross (the one in s₁ passing to s₂), each branch keeps its mode, so a
    mode that is never the largest (a close mode under another's peak) still
    has a peak of its own.

    Parameters
    ----------
    S : ndarray, shape (n_freq, n)
        Singular values, descending.
    U : ndarray of complex, shape (n_freq, ch, n)
        Their vectors (column j the j-th).
    n_sv : int, optional
        Branches (at most n, at most 4).

    Returns
    -------
    value : ndarray, shape (n_freq, n_sv)
        Each branch's singular value.
    vector : ndarray of complex, shape (n_freq, ch, n_sv)
        Its vector.
    index : ndarray of int, shape (n_freq, n_sv)
        Which singular value it is at each line (0: s₁).
    """
    import itertools

    n_sv = max(1, min(n_sv, S.shape[1], 4))
    perms = list(itertools.permutations(range(n_sv)))
    idx = np.zeros((len(S), n_sv), int)
    idx[0] = np.arange(n_sv)
    Un = U[:, :, :n_sv] / np.linalg.norm(U[:, :, :n_sv], axis=1, keepdims=True)
    for k in range(1, len(S)):
        prev = Un[k - 1][:, idx[k - 1]]
        M = np.abs(prev.conj().T @ Un[k]) ** 2            # (branch, candidate)
        best = max(perms, key=lambda pm: sum(M[b, pm[b]] for b in range(n_sv)))
        idx[k] = best
    rows = np.arange(len(S))[:, None]
    return S[rows, idx], np.transpose(U[rows, :, idx], (0, 2, 1)), idx


def _coherence(V: np.ndarray, b: int, k: np.ndarray) -> np.ndarray:
    """min(MAC(v_b(k), v_b(k − 1)), MAC(v_b(k), v_b(k + 1))) of branch b, lines k."""
    u = V[k, :, b]
    nu = np.sum(np.abs(u) ** 2, 1)
    out = []
    for d in (-1, 1):
        v = V[k + d, :, b]
        out.append(np.abs(np.sum(u.conj() * v, 1)) ** 2 / (nu * np.sum(np.abs(v) ** 2, 1)))
    return np.minimum(*out)


def _plane_coherence(U: np.ndarray, k: int) -> float:
    """How well the plane of the first two vectors at line k holds on the lines either
    side: the smaller over the sides of the mean squared cosine of the principal angles."""
    A = U[k, :, :2]
    return float(min(np.mean(np.linalg.svd(A.conj().T @ U[k + d, :, :2], compute_uv=False) ** 2)
                     for d in (-1, 1)))


def detect_modes(f: np.ndarray, S: np.ndarray, U: np.ndarray, *,
                 prominence_db: float = DETECTION["prominence_db"],
                 coherence: float = DETECTION["coherence"], n_sv: int = 2,
                 same_mode_mac: float = 0.9, same_mode_width: float = 0.1,
                 rotation_mac: float = 0.8, f_range: tuple[float, float] | None = None,
                 warn: bool = True) -> list[DetectedMode]:
    """The modes of a singular-value spectrum, by the criterion of the module docstring.

    Parameters
    ----------
    f : ndarray, shape (n_freq,)
        Frequency lines [Hz], evenly spaced.
    S : ndarray, shape (n_freq, n_sv_all)
        Singular values, descending [(unit)²/Hz].
    U : ndarray of complex, shape (n_freq, ch, n_sv_all)
        Left singular vectors [1] (column j the j-th).
    prominence_db : float, optional
        Least prominence of a peak [dB].
    coherence : float, optional
        Least MAC of the peak's vector with its neighbours' [1].
    n_sv : int, optional
        Singular values searched (2: s₁ and s₂).
    same_mode_mac, same_mode_width : float, optional
        A candidate this close in shape [MAC] and in frequency [fraction of f]
        to an accepted mode is that mode.
    rotation_mac : float, optional
        Least MAC between the vectors two lines either side of a lone peak;
        below it a merged pair is warned about.
    f_range : tuple of float, optional
        (lo, hi) [Hz]: only peaks inside; default the whole spectrum but DC
        and the Nyquist line.
    warn : bool, optional
        Issue :class:`MergedModesWarning` where two modes may be merged.

    Returns
    -------
    modes : list of DetectedMode
        In ascending frequency.

    Raises
    ------
    ModalIDError
        Fewer than 5 lines, ``S`` and ``U`` inconsistent with ``f``, or a
        criterion outside its range.

    Warns
    -----
    MergedModesWarning
        Two modes at most one line apart, or a peak whose shape turns.
    """
    f, S = np.asarray(f, float), np.asarray(S, float)
    if len(f) < 5 or S.shape[0] != len(f) or U.shape[0] != len(f):
        raise ModalIDError(f"need at least 5 frequency lines and S, U on them; got "
                           f"{len(f)} lines, S {S.shape}, U {U.shape}")
    if not prominence_db > 0 or not 0 < coherence < 1:
        raise ModalIDError(f"prominence_db must be > 0 and coherence in (0, 1), got "
                           f"{prominence_db}, {coherence}")
    df = f[1] - f[0]
    lo, hi = f_range if f_range is not None else (f[1], f[-2])
    n_sv = max(1, min(n_sv, S.shape[1]))
    val, vec, which = tracked_branches(S, U, n_sv)
    s1_peaks = set(signal.find_peaks(10 * np.log10(np.maximum(S[:, 0], np.finfo(float).tiny)),
                                     prominence=prominence_db)[0].tolist())
    cands = []
    for b in range(val.shape[1]):
        db = 10 * np.log10(np.maximum(val[:, b], np.finfo(float).tiny))
        k, props = signal.find_peaks(db, prominence=prominence_db)
        keep = (k >= 1) & (k <= len(f) - 2) & (f[k] >= lo) & (f[k] <= hi)
        k, prom = k[keep], props["prominences"][keep]
        if len(k) == 0:
            continue
        coh = _coherence(vec, b, k)
        for kk, p, c in zip(k, prom, coh):
            # the shape's line: the peak, or a line beside it within 3 dB whose vector holds
            # (where two modes cross at the peak, its own vector mixes them)
            q = kk
            if c < coherence:
                side = [(mac(vec[kk + d, :, b], vec[kk + 2 * d, :, b]), kk + d)
                        for d in (-1, 1) if 0 <= kk + 2 * d <= len(f) - 1
                        and val[kk + d, b] >= 0.5 * val[kk, b]]
                side = [x for x in side if x[0] >= coherence]
                if side:
                    c, q = max(side)
            if c >= coherence:
                cands.append(DetectedMode(int(kk), int(which[kk, b]), float(f[kk]), float(p),
                                          float(c), vec[q, :, b].copy()))
            elif (S.shape[1] > 1 and kk in s1_peaks
                  and S[kk, 1] >= 10 ** (-prominence_db / 10) * S[kk, 0]
                  and _plane_coherence(U, kk) >= coherence):
                # two modes in one peak: their plane holds, neither vector does
                cands.append(DetectedMode(int(kk), 0, float(f[kk]), float(p),
                                          _plane_coherence(U, kk), U[kk, :, 0].copy(), True))
    cands.sort(key=lambda m: -S[m.index, m.singular_index])
    accepted: list[DetectedMode] = []
    floor = 10 ** (-prominence_db / 10)
    for m in cands:
        near = [a for a in accepted if abs(m.frequency - a.frequency) <= same_mode_width * a.frequency]
        if any(mac(m.shape, a.shape) >= same_mode_mac for a in near):
            continue
        if m.singular_index > 0 and not m.merged:
            if any(mac(m.shape, a.shape) >= same_mode_mac for a in accepted):
                continue    # a known mode's tail, carried by s2 elsewhere
            if not any(a.singular_index == 0 and S[m.index, 0] >= floor * S[a.index, 0]
                       for a in near):
                continue    # not under a peak of s1: where s1 passes between two modes
        if m.merged and any(a.merged and abs(a.index - m.index) <= 1 for a in accepted):
            continue        # the same merged peak, seen from the other branch
        accepted.append(m)
    accepted.sort(key=lambda m: m.frequency)
    if warn:
        _warn_merged(f, S, U, accepted, rotation_mac, df)
        for k in sorted(s1_peaks):
            if lo <= f[k] <= hi and not any(abs(a.index - k) <= 2 for a in accepted):
                c = float(_coherence(vec, int(np.argmax(which[k] == 0)), np.array([k]))[0])
                warnings.warn(
                    f"the peak of s1 at {f[k]:.3f} Hz is not taken as a mode: its vector does "
                    f"not hold from line to line (coherence {c:.2f} < {coherence}); noise, "
                    f"or modes merged", MergedModesWarning, stacklevel=2)
    return accepted


def _warn_merged(f, S, U, modes, rotation_mac, df) -> None:
    for a, b in zip(modes, modes[1:]):
        if a.index == b.index:
            warnings.warn(
                f"two modes peak on the same line, {a.frequency:.3f} Hz (resolution "
                f"{df:.4g} Hz): their frequencies are not resolved (a longer segment, "
                f"hence record, would resolve them)", MergedModesWarning, stacklevel=3)
    for m in modes:
        if m.merged:
            warnings.warn(
                f"two modes have merged into the peak at {m.frequency:.3f} Hz: the first two "
                f"singular vectors span a plane that holds across the peak (coherence "
                f"{m.coherence:.2f}) but neither holds alone, and s2 is within "
                f"{10 * np.log10(S[m.index, 0] / S[m.index, 1]):.1f} dB of s1; the shape "
                f"returned mixes the two and one frequency stands for both (a longer "
                f"segment, hence record, may resolve them)", MergedModesWarning, stacklevel=3)
            continue
        if m.singular_index != 0 or any(o is not m and abs(o.index - m.index) <= 3
                                        for o in modes):
            continue
        k = m.index
        if k - 2 < 0 or k + 2 >= len(f):
            continue
        near = S[[k - 2, k + 2], 0] >= 0.1 * S[k, 0]
        if near.all():
            turn = float(_mac_rows(U[k - 2:k - 1, :, 0], U[k + 2, :, 0])[0])
            if turn < rotation_mac:
                warnings.warn(
                    f"the shape turns across the peak at {m.frequency:.3f} Hz (MAC "
                    f"{turn:.2f} between the vectors two lines either side): two modes "
                    f"may have merged into one", MergedModesWarning, stacklevel=3)
