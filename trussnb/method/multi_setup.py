"""Several setups, one global mode shape: the PreGER merging of multi-setup records.

A structure with more points than sensors is measured in setups: a few
**reference** sensors stay in place, the others **rove** from setup to setup.
Each setup has its own excitation level (another hour's wind or traffic), so
its shapes are scaled differently. PreGER (pre-global-estimation re-scaling,
Döhler, Andersen & Mevel 2010; pyOMA2's ``MultiSetup_PreGER``) merges the
setups *before* identification:

1. per setup i, the Welch CSD between every channel and the references,
   G⁽ⁱ⁾_all,ref(f) (Hann, 50 % overlap — the same estimate as
   :func:`trussnb.method.modal_id.cross_spectral_matrix`);
2. the references' mean spectrum over the setups,
   Ḡ_ref,ref = (1/n) Σᵢ G⁽ⁱ⁾_ref,ref;
3. each setup's roving block rescaled to it,
   G⁽ⁱ⁾_mov,ref (G⁽ⁱ⁾_ref,ref)⁻¹ Ḡ_ref,ref;
4. the global spectrum, rows [references; roving of setup 1; …], columns the
   references: G (n_freq, n_ref + Σ n_mov, n_ref).

Its SVD G = U S Vᴴ gives global shapes in U, and
:func:`trussnb.method.modal_id.identify_modes` (``spectrum=``) finds and fits
the modes on it as on one setup's.
"""
from __future__ import annotations

import numpy as np

from trussnb.method.modal_id import (MIN_SEGMENT, ModalIDError, ModeEstimate, _check,
                                     identify_modes, segment_length, welch_csd)

__all__ = ["pre_ger_spectrum", "identify_multi_setup", "global_channels"]


def _references(references, records) -> list[list[int]]:
    if len(records) < 2:
        raise ModalIDError(f"a multi-setup analysis needs at least 2 setups, got {len(records)}")
    refs = ([list(references)] * len(records)
            if len(references) and np.isscalar(references[0]) else [list(r) for r in references])
    if len(refs) != len(records):
        raise ModalIDError(f"{len(records)} setups but {len(refs)} reference lists")
    n_ref = len(refs[0])
    if n_ref < 1:
        raise ModalIDError("at least one reference channel is needed")
    for i, (r, y) in enumerate(zip(refs, records)):
        if len(r) != n_ref:
            raise ModalIDError(f"setup {i} has {len(r)} references, setup 0 has {n_ref}: "
                               f"every setup keeps the same reference sensors")
        if len(set(r)) != len(r) or min(r) < 0 or max(r) >= y.shape[1]:
            raise ModalIDError(f"setup {i}: reference channels {r} are not distinct channels "
                               f"of its {y.shape[1]}")
        if y.shape[1] <= n_ref:
            raise ModalIDError(f"setup {i} has no roving channel ({y.shape[1]} channels, "
                               f"{n_ref} references)")
    return refs


def global_channels(records, references) -> list[tuple[int, int]]:
    """The global shape's rows as (setup, channel of that setup): the references (of
    setup 0), then each setup's roving channels in order.

    Parameters
    ----------
    records, references
        As :func:`pre_ger_spectrum`.

    Returns
    -------
    list of tuple of int
        (setup, channel) of each global row.

    Raises
    ------
    ModalIDError
        As :func:`pre_ger_spectrum` for the setups and references.
    """
    records = [np.asarray(y) for y in records]
    refs = _references(references, records)
    out = [(0, r) for r in refs[0]]
    for i, (r, y) in enumerate(zip(refs, records)):
        out += [(i, c) for c in range(y.shape[1]) if c not in r]
    return out


def pre_ger_spectrum(records, references, fs: float, *, nperseg: int | None = None):
    """The PreGER global spectrum of several setups and its SVD (module docstring).

    Parameters
    ----------
    records : sequence of array_like, shape (n_time_i, ch_i)
        One record per setup, same sampling rate and unit; lengths may differ.
    references : sequence of int, or sequence of sequence of int
        The reference channels: one list for every setup, or one list per
        setup (the same sensors, in the same order, in every setup).
    fs : float
        Sampling rate [Hz].
    nperseg : int, optional
        Welch segment length [samples], the same for every setup
        (:func:`~trussnb.method.modal_id.segment_length` of the shortest record:
        None chooses it; longer than that record: the record, with a warning).

    Returns
    -------
    f : ndarray, shape (n_freq,)
        Frequencies [Hz].
    S : ndarray, shape (n_freq, n_ref)
        Singular values of the global spectrum, descending.
    U : ndarray of complex, shape (n_freq, n_global, n_ref)
        Left singular vectors: global shapes, rows as :func:`global_channels`.
    G : ndarray of complex, shape (n_freq, n_global, n_ref)
        The global spectrum [(unit)²/Hz].

    Raises
    ------
    ModalIDError
        Fewer than two setups, references that differ in number between
        setups or are not channels, a setup without roving channels, or a
        record that cannot be analysed (NaNs, shorter than
        :data:`~trussnb.method.modal_id.MIN_SEGMENT`).
    """
    records = [_check(y, MIN_SEGMENT) for y in records]
    nperseg = segment_length(min(len(y) for y in records), nperseg, fs=fs)
    refs = _references(references, records)
    blocks, rr = [], []
    for y, r in zip(records, refs):
        mov = [c for c in range(y.shape[1]) if c not in r]
        f, Gar = welch_csd(y.T, y.T[r], fs, nperseg)       # (n_freq, ch, n_ref)
        rr.append(Gar[:, r, :])
        blocks.append(Gar[:, mov, :])
    mean_rr = np.mean(rr, axis=0)
    rows = [mean_rr]
    for g_mov, g_rr in zip(blocks, rr):
        rows.append(g_mov @ np.linalg.solve(g_rr, mean_rr))    # G_mov G_rr⁻¹ Ḡ_rr
    G = np.concatenate(rows, axis=1)
    U, S, _ = np.linalg.svd(G, full_matrices=False)
    return f, S, U, G


def identify_multi_setup(records, references, fs: float, bands=None, *,
                         nperseg: int | None = None,
                         **kw) -> list[ModeEstimate]:
    """The modes of several setups with global shapes (PreGER, then
    :func:`~trussnb.method.modal_id.identify_modes` on the global spectrum).

    Parameters
    ----------
    records, references, fs, nperseg
        As :func:`pre_ger_spectrum`.
    bands : sequence of tuple of float, optional
        As :func:`~trussnb.method.modal_id.identify_modes`; None: every mode found.
    **kw
        Further arguments of :func:`~trussnb.method.modal_id.identify_modes`.

    Returns
    -------
    modes : list of ModeEstimate
        Shapes over the global channels (:func:`global_channels`).

    Examples
    --------
    Two modes (2 and 7 Hz) at four points, measured in two setups of another
    excitation level each; point 0 is the reference of both, setup 0 roves over
    point 1, setup 1 over points 2 and 3:

    >>> import numpy as np
    >>> from scipy.signal import lfilter
    >>> from trussnb import identify_multi_setup
    >>> fs, n = 50.0, 6000
    >>> rng = np.random.default_rng(1)
    >>> def mode(f, zeta=0.01):       # a lightly damped oscillator under white noise
    ...     w = 2 * np.pi * f / fs
    ...     r = np.exp(-zeta * w)
    ...     return lfilter([1.0], [1.0, -2 * r * np.cos(w), r * r], rng.standard_normal(n))
    >>> phi = np.array([[1.0, 2.0, 2.0, 1.0], [1.0, 1.0, -1.0, -1.0]])
    >>> setups = [level * np.stack([mode(2.0), mode(7.0)], axis=1) @ phi[:, points]
    ...           for level, points in ((1.0, [0, 1]), (3.0, [0, 2, 3]))]
    >>> modes = identify_multi_setup(setups, [0], fs, [(1.5, 2.5), (6.0, 8.0)],
    ...                              nperseg=1024)
    >>> [round(m.frequency_efdd, 2) for m in modes]
    [2.0, 7.01]
    >>> [np.round(m.shape / m.shape[0], 1).tolist() for m in modes]   # the global shapes
    [[1.0, 2.0, 2.0, 1.0], [1.0, 1.0, -1.0, -1.0]]
    """
    spec = pre_ger_spectrum(records, references, fs, nperseg=nperseg)
    return identify_modes(None, fs, bands, nperseg=nperseg, spectrum=spec, **kw)
