"""The whole identification (:func:`identify_modes`): the inputs checked, then one mode
picked per band by the chosen method, or every mode the record shows found, each fitted
by EFDD."""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from trussnb.method import modal_id as _pkg  # svd_spectrum, efdd (see __init__)
from trussnb.method.modal_basics import ModalIDError, mac
from trussnb.method.mode_detection import DETECTION, MergedModesWarning, detect_modes
from trussnb.method.modal_id._efdd import _enhanced
from trussnb.method.modal_id._picking import _neighbours, pick_mode, pick_peak, tracked_spectrum
from trussnb.method.modal_id._shapes import _real_shape
from trussnb.method.modal_id._spectra import _check_rate, _check_record

__all__ = ["METHODS", "ModeEstimate", "identify_modes"]

METHODS = ("robust", "classic")   #: the ``method`` choices of :func:`identify_modes`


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
    """

    frequency_fdd: float
    frequency_efdd: float
    damping_efdd: float
    shape: np.ndarray
    peak_index: int
    mac_reference: float = float("nan")   #: MAC of the shape with the FE prior's
    singular_index: int = 0               #: 0: s₁ at the peak, 1: s₂ …
    bell_hz: tuple = (float("nan"), float("nan"))  #: EFDD bell's first and last line


def identify_modes(y: np.ndarray, fs: float, bands=None, *, nperseg: int | None = None,
                   reference_shapes=None, method: str = "robust", min_mac: float | None = None,
                   n_sv: int = 2, level: float = 0.2, decouple: bool = False,
                   detection: dict | None = None, spectrum=None) -> list[ModeEstimate]:
    """FDD + EFDD of the modes of a record (time, ch): those in ``bands``, or all it shows.

    With ``bands=None`` (any structure, no prior) the modes are found by
    :func:`trussnb.method.mode_detection.detect_modes` — prominent peaks of
    s₁ and s₂ whose singular vectors are coherent shapes, close modes kept
    apart, a :class:`~trussnb.method.mode_detection.MergedModesWarning` where
    the resolution may have merged two — and each mode's EFDD is taken on its
    enhanced spectrum with the other modes within ±10 % in frequency filtered
    out (:func:`projected_spectrum` with ``neighbours``).

    With ``bands`` (a mode expected in each, e.g. from an FE prior) one mode
    is picked per band by ``method``.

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
    method : {"robust", "classic"}, optional
        See the module docstring.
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
        setups); ``y`` is then not read (may be None).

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
        A band has no peak of the expected shape (the best match is taken).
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
    if bands is None:
        return _identify_found(f, S, U, G, fs, level=level, detection=detection)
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
    for a, b in zip(out, out[1:]):
        if a.peak_index != b.peak_index and abs(a.frequency_efdd - b.frequency_efdd) < 0.5 * df:
            warnings.warn(f"the modes found at {a.frequency_fdd:.3f} and {b.frequency_fdd:.3f} Hz "
                          f"collapse into one frequency by EFDD ({a.frequency_efdd:.3f} and "
                          f"{b.frequency_efdd:.3f} Hz): two modes may be one, or merged",
                          MergedModesWarning, stacklevel=3)
    return out
