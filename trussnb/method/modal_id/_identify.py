"""The whole identification (:func:`identify_modes`): the inputs checked, then one mode
picked per band by the chosen method, or every mode the record shows found, each fitted
by EFDD, and with ``method="ssi"`` by covariance-driven SSI too (:mod:`._ssi`)."""
from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np

from trussnb.method import modal_id as _pkg  # svd_spectrum, efdd (see __init__)
from trussnb.method.modal_basics import ModalIDError, mac
from trussnb.method.mode_detection import DETECTION, MergedModesWarning, detect_modes
from trussnb.method.modal_id._efdd import _enhanced
from trussnb.method.modal_id._picking import _neighbours, pick_mode, pick_peak, tracked_spectrum
from trussnb.method.modal_id._shapes import _real_shape
from trussnb.method.modal_id._spectra import _check_rate, _check_record
from trussnb.method.modal_id._ssi import ssi_cov

__all__ = ["METHODS", "HOLD_CYCLES", "ModeEstimate", "identify_modes", "hold_ghosts"]

METHODS = ("robust", "classic", "ssi")   #: the ``method`` choices of :func:`identify_modes`
#: The frame-hold cycles P [frames] whose ghost modes are looked for (a film digitised
#: at a higher rate than it was shot repeats frames in a cycle of a few frames).
HOLD_CYCLES = tuple(range(2, 13))


@dataclass(frozen=True)
class ModeEstimate:
    """One identified mode.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    frequency_fdd : float
        FDD peak frequency [Hz].
    frequency_efdd : float
        EFDD natural frequency [Hz].
    damping_efdd : float
        EFDD damping ratio [1].
    shape : ndarray, shape (ch,)
        The mode shape [1], real, unit norm, largest entry positive.
    peak_index : int
        Index of the peak line.
    mac_reference : float, optional
        MAC of the shape with the FE prior's [1] (NaN without a prior).
    singular_index : int, optional
        Singular value of the shape (0: s₁ at the peak, 1: s₂ …).
    bell_hz : tuple of float, optional
        EFDD bell's first and last line [Hz].
    frequency_ssi : float, optional
        SSI-cov natural frequency [Hz] (NaN: not identified by SSI).
    damping_ssi : float, optional
        SSI-cov damping ratio [1].
    mpc_ssi : float, optional
        Modal phase collinearity of the SSI shape [1].
    """

    frequency_fdd: float
    frequency_efdd: float
    damping_efdd: float
    shape: np.ndarray
    peak_index: int
    mac_reference: float = float("nan")   #: MAC of the shape with the FE prior's
    singular_index: int = 0               #: 0: s₁ at the peak, 1: s₂ …
    bell_hz: tuple = (float("nan"), float("nan"))  #: EFDD bell's first and last line
    frequency_ssi: float = float("nan")   #: SSI-cov natural frequency
    damping_ssi: float = float("nan")     #: SSI-cov damping ratio
    mpc_ssi: float = float("nan")         #: modal phase collinearity of the SSI shape

    @property
    def frequency(self) -> float:
        """The natural frequency [Hz]: SSI's where SSI identified the mode, else EFDD's."""
        return self.frequency_ssi if np.isfinite(self.frequency_ssi) else self.frequency_efdd

    @property
    def damping(self) -> float:
        """The damping ratio [1]: SSI's where SSI identified the mode, else EFDD's."""
        return self.damping_ssi if np.isfinite(self.frequency_ssi) else self.damping_efdd


def identify_modes(y: np.ndarray, fs: float, bands=None, *, nperseg: int | None = None,
                   reference_shapes=None, method: str = "robust", min_mac: float | None = None,
                   n_sv: int = 2, level: float = 0.2, decouple: bool = False,
                   detection: dict | None = None, spectrum=None,
                   ssi: dict | None = None) -> list[ModeEstimate]:
    """FDD + EFDD of the modes of a record (time, ch): those in ``bands``, or all it shows;
    with ``method="ssi"``, covariance-driven SSI beside them.

    With ``bands=None`` (any structure, no prior) the modes are found by
    :func:`trussnb.method.mode_detection.detect_modes` — prominent peaks of
    s₁ and s₂ whose singular vectors are coherent shapes, close modes kept
    apart, a :class:`~trussnb.method.mode_detection.MergedModesWarning` where
    the resolution may have merged two — and each mode's EFDD is taken on its
    enhanced spectrum with the other modes within ±10 % in frequency filtered
    out (:func:`projected_spectrum` with ``neighbours``).

    With ``bands`` (a mode expected in each, e.g. from an FE prior) one mode
    is picked per band by ``method``.

    Whatever the method, a mode found without bands has a finite positive EFDD
    damping, lies at least 2 spectral lines above DC (drift is no mode), and is
    no ghost of a frame-hold pattern (:func:`hold_ghosts`).

    ``method="ssi"`` (SSI-cov, :func:`~trussnb.method.modal_id.ssi_cov`, Peeters &
    De Roeck 1999): without bands, the modes are the clusters of stable poles —
    two close modes that one spectral line cannot separate are two clusters when
    their poles differ by more than the clustering's cut (relative frequency +
    1 − MAC: 0.03) — and each also gets its FDD line and EFDD estimate, taken on
    the enhanced spectrum of the SSI shape with the other SSI modes within ±10 %
    filtered out (the paper's method, as a cross-check; NaN where EFDD fails).
    With bands, the robust picker gives the FDD/EFDD estimate of each band and
    the SSI mode in the band (the best MAC with the reference shape, else the
    best-supported cluster) its SSI estimate; a band without an SSI mode keeps
    NaN there, with a warning.

    Parameters
    ----------
    y : array_like, shape (n_time, ch) or (n_time,)
        The record, in any unit (displacements [m], accelerations …); a 1-D
        record is one channel (which needs ``bands``).
    fs : float
        Sampling rate [Hz], finite and > 0.
    bands : sequence of tuple of float, optional
        (lo, hi) of each expected mode [Hz]; lo < hi, and no two bands may
        overlap (a mode in the shared stretch would be returned twice).
        None: every mode the record shows (at least 2 channels).
    nperseg : int, optional
        Welch segment length [samples] (resolution fs / nperseg): a case's
        ``modal.nperseg``; None chooses it from the record, and a record shorter
        than it is analysed in one segment, with a warning
        (:func:`~trussnb.method.modal_id.segment_length`).
    reference_shapes : sequence of ndarray, shape (ch,), optional
        Expected shapes [1], one per band (e.g. an FE prior's). Without them
        the robust picker takes the highest smoothed s₁ peak of each band.
    method : {"robust", "classic", "ssi"}, optional
        See the module docstring and above; "ssi" needs ``y`` (not only a
        ``spectrum``).
    min_mac : float, optional
        MAC a peak must reach with its reference [1]: default 0.8 (robust) or
        0.5 (classic).
    n_sv : int, optional
        Singular vectors tracked by the robust picker.
    level : float, optional
        EFDD bell level of the robust method and of the found modes [1].
    decouple : bool, optional
        Robust method with bands: filter out the shapes of the other peaks
        near the mode (:func:`projected_spectrum` with ``neighbours``). Off by
        default — on the SPEC truss's records the neighbours' shapes, read
        from s₁'s other peaks, still hold part of the mode itself (measured on
        the 22 full-profile records: EFDD camera-vs-truth within 0.1 % in 61
        instead of 64 of 66, the second vertical mode's mean error vs the FE
        0.66 % instead of 0.33 %). Without bands the found modes' shapes are
        used, always.
    detection : dict, optional
        Keyword arguments of :func:`~trussnb.method.mode_detection.detect_modes`
        over :data:`~trussnb.method.mode_detection.DETECTION` (e.g.
        ``{"f_range": (0.5, 30)}``); only without bands.
    spectrum : tuple, optional
        (f, S, U, G) already computed (:func:`svd_spectrum`, or
        :func:`trussnb.method.multi_setup.pre_ger_spectrum` for several
        setups); ``y`` is then not read (may be None) unless ``method="ssi"``.
    ssi : dict, optional
        Keyword arguments of :func:`~trussnb.method.modal_id.ssi_cov`
        (``block_rows``, ``max_order`` …); only with ``method="ssi"``. Its
        ``f_range`` defaults to 2 spectral lines (2 fs / nperseg) up to fs / 2, or
        ``detection``'s ``f_range``.

    Returns
    -------
    modes : list of ModeEstimate
        One per band, in the order of ``bands``; without bands, every mode
        found, in ascending frequency.

    Raises
    ------
    ModalIDError
        ``method`` is unknown, ``fs`` is not a finite positive rate,
        ``reference_shapes`` and ``bands`` differ in length, a band is empty or
        overlaps another, the record cannot be analysed (too short, NaN, or
        apparently transposed: (channels, samples), named with a hint), the
        record has one channel and no bands are given (one channel cannot tell
        a mode from noise), or a mode cannot be picked or fitted. Every input
        is checked before the spectrum is computed.

    Warns
    -----
    UserWarning
        A band has no peak of the expected shape (the best match is taken), or
        (``method="ssi"``) no SSI mode; a found mode was dropped as a ghost of a
        frame-hold pattern.
    MergedModesWarning
        Without bands: two modes the resolution may have merged.

    Examples
    --------
    A record of two modes, 2 and 7 Hz with 1 % damping, at three channels:

    >>> import numpy as np
    >>> from scipy.signal import lfilter
    >>> from trussnb import identify_modes
    >>> fs, n = 50.0, 6000
    >>> rng = np.random.default_rng(0)
    >>> def mode(f, zeta=0.01):       # a lightly damped oscillator under white noise
    ...     w = 2 * np.pi * f / fs
    ...     r = np.exp(-zeta * w)
    ...     return lfilter([1.0], [1.0, -2 * r * np.cos(w), r * r], rng.standard_normal(n))
    >>> y = np.outer(mode(2.0), [1.0, 2.0, 1.0]) + np.outer(mode(7.0), [1.0, 0.0, -1.0])
    >>> modes = identify_modes(y, fs, [(1.5, 2.5), (6.0, 8.0)], nperseg=1024)
    >>> [round(m.frequency_efdd, 2) for m in modes]
    [2.0, 6.98]
    >>> [np.round(m.shape, 1).tolist() for m in modes]
    [[0.4, 0.8, 0.4], [-0.7, 0.0, 0.7]]
    """
    # every input is checked before the spectrum is computed
    if method not in METHODS:
        raise ModalIDError(f"method must be one of {METHODS}, got {method!r}")
    fs = _check_rate(fs)
    if method == "ssi" and y is None:
        raise ModalIDError("method 'ssi' needs the record y (a spectrum alone cannot give "
                           "the output covariances)")
    if method == "ssi" and spectrum is not None:
        y = _check_record(y, None)
    if spectrum is None:
        y = _check_record(y, nperseg)
        nperseg = _pkg.segment_length(len(y), nperseg, fs=fs)
        n_ch = y.shape[1]
    else:
        n_ch = np.shape(spectrum[2])[1]          # U (n_freq, ch, n): the shapes' length
    if bands is None:
        if reference_shapes is not None:
            raise ModalIDError("reference_shapes need bands (one shape per band)")
        # One channel cannot tell a mode from noise, so automatic picking is refused
        # rather than given a damping or bandwidth test. The criterion that separates
        # them (mode_detection) is the coherence of the singular vector from line to
        # line, and with one channel every vector is the same scalar: every peak is
        # "coherent" (MAC 1), so each random peak of the Welch spectrum passes. A
        # bandwidth or damping test does not rescue it: a lightly damped mode's bell is
        # a few lines wide, as is a random peak of a spectrum of few averages, and the
        # EFDD fit returns a damping for either. Given bands, the user asserts that a
        # mode is there, and the fit in each band is still meaningful.
        if n_ch < 2:
            raise ModalIDError(
                "automatic mode picking (no bands) needs at least 2 channels: with one "
                "channel every peak of the spectrum has a coherent 'shape' (a single "
                "value), so a mode cannot be told from noise; give the bands where modes "
                "are expected (bands=[(lo, hi), ...], or --bands lo:hi), or record more "
                "channels")
    else:
        bands = [tuple(map(float, b)) for b in bands]
        for b in bands:
            if len(b) != 2 or not b[0] < b[1]:
                raise ModalIDError(f"a band is (lo, hi) with lo < hi, got {b}")
        order = sorted(range(len(bands)), key=lambda i: bands[i])
        for i, j in zip(order, order[1:]):
            if bands[j][0] <= bands[i][1]:
                raise ModalIDError(f"the bands {bands[i]} and {bands[j]} Hz overlap (or share "
                                   f"an edge line): one mode would be returned for both")
        if reference_shapes is not None and len(reference_shapes) != len(bands):
            raise ModalIDError(f"{len(bands)} bands but {len(reference_shapes)} reference "
                               f"shapes")
    f, S, U, G = spectrum if spectrum is not None else _pkg.svd_spectrum(y, fs, nperseg=nperseg)
    if method == "ssi":
        df = f[1] - f[0]
        rng = (detection or {}).get("f_range") or (2 * df, fs / 2)
        res = ssi_cov(y, fs, **{"f_range": rng, **(ssi or {})})
    if bands is None:
        if method == "ssi":
            return _identify_ssi(f, S, U, G, fs, res, level=level)
        return _identify_found(f, S, U, G, fs, level=level, detection=detection)
    if method == "ssi":
        out = identify_modes(None, fs, bands, reference_shapes=reference_shapes,
                             method="robust", min_mac=min_mac, n_sv=n_sv, level=level,
                             decouple=decouple, spectrum=(f, S, U, G))
        return [_with_ssi(e, band, res.modes,
                          None if reference_shapes is None else reference_shapes[b],
                          0.8 if min_mac is None else min_mac)
                for b, (e, band) in enumerate(zip(out, bands))]
    out = []
    if method == "classic":
        mm = 0.5 if min_mac is None else min_mac
        for m, band in enumerate(bands):
            ref = None if reference_shapes is None else reference_shapes[m]
            k = pick_peak(f, S[:, 0], U[:, :, 0], band, reference_shape=ref, min_mac=mm)
            fe, ze, (lo, hi) = _pkg.efdd(f, S[:, 0], U[:, :, 0], k, fs, mac_bell=0.8, level=0.0,
                                    fit="zc", correct=False, return_bell=True)
            shape = _real_shape(U[k, :, 0])
            mr = mac(shape, ref) if ref is not None else float("nan")
            out.append(ModeEstimate(float(f[k]), fe, ze, shape, k, mr, 0, (f[lo], f[hi])))
        return out
    mm = 0.8 if min_mac is None else min_mac
    for b, band in enumerate(bands):
        if reference_shapes is None:      # no prior: s1 and u1, every peak qualifies
            s, u, m, j = S[:, 0], U[:, :, 0], np.ones(len(f)), np.zeros(len(f), int)
        else:
            s, u, m, j = tracked_spectrum(S, U, reference_shapes[b], n_sv=n_sv)
        k = pick_mode(f, s, m, band, min_mac=mm)
        nb = _neighbours(f, S[:, 0], U[:, :, 0], k, u[k], max_half_width=0.1) if decouple else []
        e = _enhanced(G, u[k], nb)
        fe, ze, (lo, hi) = _pkg.efdd(f, e, None, k, fs, level=level, return_bell=True)
        shape = _real_shape(u[k])
        mr = float("nan") if reference_shapes is None else float(m[k])
        out.append(ModeEstimate(float(f[k]), fe, ze, shape, k, mr, int(j[k]),
                                (float(f[lo]), float(f[hi]))))
    return out


def _with_ssi(e: ModeEstimate, band, modes, ref, min_mac) -> ModeEstimate:
    """The band's FDD/EFDD estimate with the SSI estimate of the SSI mode in the band."""
    inb = [m for m in modes if band[0] <= m.frequency <= band[1]]
    if ref is not None:
        good = [m for m in inb if mac(m.shape, ref) >= min_mac]
        m = max(good, key=lambda m: mac(m.shape, ref)) if good else None
    else:
        m = max(inb, key=lambda m: m.n_poles) if inb else None
    if m is None:
        warnings.warn(f"no SSI mode in {band[0]:g}-{band[1]:g} Hz"
                      + ("" if ref is None else f" of the expected shape (MAC >= {min_mac})")
                      + "; its SSI estimate is NaN, the FDD/EFDD one is kept", stacklevel=3)
        return e
    return replace(e, frequency_ssi=m.frequency, damping_ssi=m.damping, mpc_ssi=m.mpc)


def _identify_ssi(f, S, U, G, fs, res, *, level) -> list[ModeEstimate]:
    """The SSI modes, each with its FDD line and its EFDD estimate on the enhanced
    spectrum of its SSI shape (the other SSI modes within ±10 % filtered out)."""
    df = f[1] - f[0]
    out = []
    for m in res.modes:
        nb = [o.shape_complex for o in res.modes if o is not m
              and abs(o.frequency - m.frequency) <= 0.1 * m.frequency]
        e = _enhanced(G, m.shape_complex, nb)
        k = int(np.clip(np.rint(m.frequency / df), 1, len(f) - 2))
        lo_k, hi_k = max(1, k - 1), min(len(f) - 2, k + 1)
        k = lo_k + int(np.argmax(e[lo_k:hi_k + 1]))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                fe, ze, (lo, hi) = _pkg.efdd(f, e, None, k, fs, level=level, return_bell=True)
            bell = (float(f[lo]), float(f[hi]))
            if not (np.isfinite(ze) and ze > 0 and abs(fe - m.frequency) <= 2 * df):
                raise ModalIDError("no bell of its own")
        except ModalIDError:            # SSI's estimate stands; EFDD has no bell there
            fe, ze, bell = float("nan"), float("nan"), (float("nan"), float("nan"))
        out.append(ModeEstimate(float(f[k]), fe, ze, m.shape, k, float("nan"), 0, bell,
                                m.frequency, m.damping, m.mpc))
    ghosts = hold_ghosts([o.frequency for o in out], [o.damping for o in out],
                         [o.shape for o in out], [S[o.peak_index, 0] for o in out], fs)
    return _drop(out, ghosts)


def hold_ghosts(frequencies, damping, shapes, levels, fs: float, *,
                min_mac: float = 0.9, min_ghosts: int = 2) -> list[int]:
    """The modes that are ghosts of a frame-hold pattern.

    A recording whose frames are repeated in a cycle of P frames (a film
    digitised at a higher rate than it was shot: :data:`HOLD_CYCLES`) samples
    the motion with a periodic delay d(t); the record is y(t − d(t)) ≈ y(t) −
    d(t) ẏ(t), and the product puts copies of every mode r at the frequencies
    |± f_r + m fs / P| (m = 1 … P − 1, folded into [0, fs / 2]) with the mode's
    shape and its absolute bandwidth ζ_r f_r (measured on synthetic records: at
    P = 5 and 100 Hz, the modes at 13 and 17 Hz gave "modes" at 7.0 and 3.0 Hz,
    ζ 1.4 and 5.0 %). A mode g is a ghost of a stronger mode r when their MAC is
    at least ``min_mac``, ζ_g f_g is within a factor 2 of ζ_r f_r, and f_g lies
    within 2 ζ_r f_r + 0.3 % of one of those frequencies; the cycle P that
    explains the most ghosts is taken, and only when it explains at least
    ``min_ghosts`` of them (one coincidence is no pattern).

    Parameters
    ----------
    frequencies : sequence of float
        The modes' frequencies [Hz].
    damping : sequence of float
        Their damping ratios [1].
    shapes : sequence of ndarray, shape (ch,)
        Their shapes [1].
    levels : sequence of float
        Their spectral levels (e.g. s₁ at the peak) [any unit]: a ghost is weaker
        than its mode.
    fs : float
        Sampling (frame) rate [Hz].
    min_mac : float, optional
        Least MAC of a ghost with its mode [1].
    min_ghosts : int, optional
        Least ghosts of one cycle that make a pattern.

    Returns
    -------
    ghosts : list of int
        Indices of the ghost modes, ascending.
    """
    fr, z, lv = (np.asarray(x, float) for x in (frequencies, damping, levels))
    n = len(fr)
    if n < 2:
        return []
    bw = np.abs(z) * fr
    best: list[int] = []
    for P in HOLD_CYCLES:
        mult = np.arange(1, P) * fs / P
        ghosts = set()
        for r in np.argsort(-lv, kind="stable"):
            if r in ghosts or not np.isfinite(fr[r]) or not bw[r] > 0:
                continue
            cand = np.concatenate([mult + fr[r], mult - fr[r]])
            cand = np.abs(cand - fs * np.rint(cand / fs))          # folded into [0, fs/2]
            for g in range(n):
                if g == r or g in ghosts or lv[g] >= lv[r] or not np.isfinite(fr[g]):
                    continue
                near = np.min(np.abs(cand - fr[g])) <= 2 * bw[r] + 0.003 * fr[g]
                if (near and 0.5 * bw[r] <= bw[g] <= 2 * bw[r]
                        and mac(shapes[g], shapes[r]) >= min_mac):
                    ghosts.add(g)
        if len(ghosts) > len(best):
            best = sorted(ghosts)
    return best if len(best) >= min_ghosts else []


def _drop(out: list[ModeEstimate], ghosts: list[int]) -> list[ModeEstimate]:
    """``out`` without the ghosts, with a warning naming them."""
    if ghosts:
        warnings.warn("dropped as ghosts of a frame-hold pattern (copies of stronger modes "
                      "at their frequency ± multiples of fs / P, same shape and bandwidth): "
                      + ", ".join(f"{out[g].frequency:.3f} Hz" for g in ghosts), stacklevel=3)
    return [o for i, o in enumerate(out) if i not in set(ghosts)]


def _identify_found(f, S, U, G, fs, *, level, detection) -> list[ModeEstimate]:
    """Every mode :func:`~trussnb.method.mode_detection.detect_modes` finds, EFDD on
    each one's enhanced spectrum with the other found modes nearby filtered out."""
    found = detect_modes(f, S, U, **{**DETECTION, **(detection or {})})
    out = []
    for m in found:
        nb = [o.shape for o in found if o is not m
              and abs(o.frequency - m.frequency) <= 0.1 * m.frequency]
        e = _enhanced(G, m.shape, nb)
        try:
            fe, ze, (lo, hi) = _pkg.efdd(f, e, None, m.index, fs, level=level, return_bell=True)
            bell = (float(f[lo]), float(f[hi]))
        except ModalIDError as exc:      # one mode's fit must not lose the others
            warnings.warn(f"the mode at {m.frequency:.3f} Hz: EFDD failed ({exc}); its FDD "
                          f"frequency is kept, EFDD frequency and damping are NaN",
                          stacklevel=3)
            fe, ze, bell = float("nan"), float("nan"), (float("nan"), float("nan"))
        out.append(ModeEstimate(m.frequency, fe, ze, _real_shape(m.shape), m.index,
                                float("nan"), m.singular_index, bell))
    df = f[1] - f[0]
    # a mode needs a bandwidth: a finite positive EFDD damping, at least 2 lines above DC
    # (the first lines are drift, and a one-line "peak" there has no bell)
    ok = [bool(np.isfinite(o.damping_efdd) and o.damping_efdd > 0
               and o.frequency_efdd >= 2 * df) for o in out]
    if not all(ok):
        warnings.warn("not taken as modes (no finite damping fit, or below 2 spectral "
                      "lines: drift): " + ", ".join(f"{o.frequency_fdd:.3f} Hz"
                                                    for o, k in zip(out, ok) if not k),
                      stacklevel=3)
    out = [o for o, k in zip(out, ok) if k]
    out = _drop(out, hold_ghosts([o.frequency_efdd for o in out],
                                 [o.damping_efdd for o in out], [o.shape for o in out],
                                 [S[o.peak_index, 0] for o in out], fs))
    for a, b in zip(out, out[1:]):
        if a.peak_index != b.peak_index and abs(a.frequency_efdd - b.frequency_efdd) < 0.5 * df:
            warnings.warn(f"the modes found at {a.frequency_fdd:.3f} and {b.frequency_fdd:.3f} Hz "
                          f"collapse into one frequency by EFDD ({a.frequency_efdd:.3f} and "
                          f"{b.frequency_efdd:.3f} Hz): two modes may be one, or merged",
                          MergedModesWarning, stacklevel=3)
    return out
