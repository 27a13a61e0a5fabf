"""The localisation twin's fourth factor: the cross frames' stiffness, tuned on the
lateral–torsional neighbour of the second vertical mode.

Eq. 13 tunes the twin's global E, G and ρ on the three vertical modes. That leaves the
lateral–torsional modes where the nominal frame model puts them, and near V2 their place
matters: a member's loss lowers V2, and a neighbour just *below* it (the nominal model's:
25.7 Hz against V2's 26.2 Hz after Eq. 13 on the field world's modes) makes the twin's
V2 veer into it — its shape at the sensors changes by 0.4–0.7 in norm where the
structure's changes by 0.03 (the field world's truth model has the neighbour 1.4 Hz
*above* V2: its bearings and rigid joint zones stiffen the cross frames). A localisation
on that twin is misled by a model-form error of hundreds of units of J, not by noise
(``benchmarks/bench_localisation_limit.py``).

The record shows the neighbour: at the 16 vertical sensors its shape is another one than
V2's (MAC 0.001 with it), and the automatic detection finds it with MAC 0.96–0.99 with
the nominal model's neighbour (:func:`trussnb.method.uncertainty.other_modes`, stored by
stage 05). So one more factor, on the E of the cross frames (the top and bottom
transverse members: they set the lateral–torsional stiffness and barely touch the
vertical modes — V2 moves 0.01 Hz while the neighbour moves 2 Hz), is set so that the
twin's neighbour has the found mode's frequency (:func:`tune_cross_frames`). Without a
found neighbour the factor stays 1, and the result says why.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize

from trussnb.method.modal_basics import best_match, mac
from trussnb.model.fe import FEModel, modal_analysis
from trussnb.model.structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS

__all__ = ["CROSS_FRAME_KINDS", "CrossFrameTuning", "cross_frame_factors",
           "tune_cross_frames", "tune_after_eq13"]

#: The members whose E the fourth factor scales: the cross frames' transverse members.
CROSS_FRAME_KINDS = ("bottom_transverse", "top_transverse")


@dataclass(frozen=True)
class CrossFrameTuning:
    """The result of :func:`tune_cross_frames`.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    factor : float
        On the cross frames' E [1] (1: not tuned).
    measured_hz : float
        The found neighbour's frequency [Hz] (NaN: none found).
    initial_hz, twin_hz : float
        The twin's neighbour before and after [Hz].
    mac : float
        MAC of the found mode with the twin's neighbour at the sensors [1].
    note : str
        What was done, or why not.
    """

    factor: float
    measured_hz: float
    initial_hz: float
    twin_hz: float
    mac: float
    note: str


def cross_frame_factors(model: FEModel, factor: float, kinds=CROSS_FRAME_KINDS
                        ) -> np.ndarray:
    """Per-member E factors: ``factor`` on the members of ``kinds``, 1 elsewhere.

    Parameters
    ----------
    model : FEModel
        The SPEC truss's frame model (it must have its truss).
    factor : float
        The cross frames' E factor [1].
    kinds : tuple of str, optional
        The member kinds that are cross frames.

    Returns
    -------
    ndarray, shape (n_members,)
        The factors [1].
    """
    if model.truss is None:
        raise ValueError("the cross frames are the SPEC truss's; this model has no truss")
    return np.array([factor if m.kind in kinds else 1.0 for m in model.truss.members])


def _sensor_modes(model, sensors, E, G, density, e_factors, n_modes=16):
    m = modal_analysis(model, n_modes=n_modes, E=E, G=G, density=density, e_factors=e_factors)
    return m.frequency.values, m.shape.sel(node=sensors, dof="uz").values


def tune_cross_frames(model: FEModel, sensors, *, E: float, G: float, density: float,
                      tracked_frequency: float, tracked_shape, found_frequency,
                      found_shapes, kinds=CROSS_FRAME_KINDS, min_mac: float = 0.9,
                      max_rel: float = 0.10, bounds=(0.5, 3.0)) -> CrossFrameTuning:
    """Set the cross frames' E factor so that the twin's neighbour of a tracked mode has
    the frequency of the record's (module docstring).

    1. The twin's neighbour: among its modes within ±15 % of the tracked mode's
       frequency, the nearest in frequency whose MAC with the tracked shape at the
       sensors is below 0.5 (another shape).
    2. Its counterpart in the record: among the found modes within ±``max_rel`` of it
       with MAC ≥ ``min_mac``, the one of least ((Δf/f)² + 1 − MAC), Eq. 13's term of
       one mode.
    3. The factor in ``bounds`` at which the twin's mode most like that one (MAC,
       within ±15 %) has its frequency (Brent's root).

    Parameters
    ----------
    model : FEModel
        The SPEC truss's frame model.
    sensors : array_like of int
        The measured sensors' nodes.
    E, G, density : float
        Eq. 13's tuned properties [Pa, Pa, kg/m³].
    tracked_frequency : float
        The tracked mode's identified frequency (V2) [Hz].
    tracked_shape : array_like, shape (n_sensors,)
        Its identified shape at the sensors [1].
    found_frequency : array_like, shape (n_found,)
        The record's other found modes' frequencies [Hz] (NaN entries are skipped).
    found_shapes : array_like, shape (n_found, n_sensors)
        Their vertical shapes at the sensors [1].
    kinds : tuple of str, optional
        Member kinds scaled.
    min_mac, max_rel : float, optional
        The pairing's least MAC and largest relative frequency difference.
    bounds : tuple of float, optional
        The factor's range.

    Returns
    -------
    CrossFrameTuning
    """
    sensors = np.asarray(sensors, int)
    phi_t = np.asarray(tracked_shape, float)
    f0, s0 = _sensor_modes(model, sensors, E, G, density, None)
    near = np.abs(f0 / tracked_frequency - 1.0) <= 0.15
    k_t = int(np.argmax(np.where(near, [mac(s, phi_t) for s in s0], -1.0)))
    cand = [k for k in np.flatnonzero(near) if k != k_t and mac(s0[k], s0[k_t]) < 0.5]
    if not cand:
        return CrossFrameTuning(1.0, np.nan, np.nan, np.nan, np.nan,
                                "the twin has no mode of another shape within 15 % of the "
                                "tracked mode: nothing to tune")
    k_n = min(cand, key=lambda k: abs(f0[k] - tracked_frequency))
    f_n, s_n = float(f0[k_n]), s0[k_n]
    ff = np.asarray(found_frequency, float)
    fs_ = np.asarray(found_shapes, float).reshape(len(ff), -1)
    j, mac_best = best_match(f_n, s_n, ff, fs_, min_mac=min_mac, max_rel=max_rel)
    if j is None:
        return CrossFrameTuning(1.0, np.nan, f_n, f_n, np.nan,
                                f"no found mode within {100 * max_rel:.0f} % of the twin's "
                                f"neighbour ({f_n:.2f} Hz) with MAC >= {min_mac}: the cross "
                                f"frames keep their nominal stiffness")
    f_meas, s_meas = float(ff[j]), fs_[j]

    def twin_neighbour(x):
        f, s = _sensor_modes(model, sensors, E, G, density, cross_frame_factors(model, x, kinds))
        ok = np.abs(f / f_meas - 1.0) <= 0.15
        k = int(np.argmax(np.where(ok, [mac(v, s_meas) for v in s], -1.0)))
        return float(f[k])

    lo, hi = twin_neighbour(bounds[0]) - f_meas, twin_neighbour(bounds[1]) - f_meas
    if lo > 0 or hi < 0:
        x = bounds[0] if lo > 0 else bounds[1]
        note = (f"the found neighbour ({f_meas:.2f} Hz) is out of the twin's reach with the "
                f"cross frames' factor in {bounds}; the factor is held at {x}")
    else:
        x = float(optimize.brentq(lambda v: twin_neighbour(v) - f_meas, *bounds, xtol=1e-3))
        note = (f"the cross frames' E x {x:.3f} puts the twin's neighbour of the tracked "
                f"mode at the found {f_meas:.2f} Hz (it was {f_n:.2f} Hz)")
    return CrossFrameTuning(x, f_meas, f_n, twin_neighbour(x), float(mac_best), note)


def tune_after_eq13(model: FEModel, sensors, result, frequency, shapes, found_frequency,
                    found_shapes) -> CrossFrameTuning:
    """:func:`tune_cross_frames` on the twin of Eq. 13's optimum ``result``
    (:class:`trussnb.method.twin.SearchResult`, its first tie) with the identified
    vertical modes (``frequency`` (3,), ``shapes`` (3, n_sensors): V2 is tracked) and the
    record's other found modes — as stage 06 tunes it, and the evaluation.

    Parameters
    ----------
    model : FEModel
        The SPEC truss's frame model.
    sensors : array_like of int
        The measured sensors' nodes.
    result : SearchResult
        Eq. 13's search (its first tie's (E, ρ, G) factors are used).
    frequency : array_like, shape (3,)
        The identified vertical modes' frequencies [Hz].
    shapes : array_like, shape (3, n_sensors)
        Their shapes at the sensors [1].
    found_frequency : array_like, shape (n_found,)
        The record's other found modes' frequencies [Hz].
    found_shapes : array_like, shape (n_found, n_sensors)
        Their shapes at the sensors [1].

    Returns
    -------
    CrossFrameTuning
        The cross frames' factor and how it was found.
    """
    a, b, c = result.ties[0]
    return tune_cross_frames(model, sensors, E=a * YOUNGS_MODULUS, G=c * SHEAR_MODULUS,
                             density=b * DENSITY, tracked_frequency=float(frequency[1]),
                             tracked_shape=shapes[1], found_frequency=found_frequency,
                             found_shapes=found_shapes)
