"""The ambient forces: two independent seeded sets (vertical, lateral) of
band-limited white noise at the joints and along the members, as OpenSees load
patterns."""
from __future__ import annotations

import numpy as np
import scipy.signal as sg

from trussnb.model.structure import Truss
from trussnb.synth.opensees_truth._model import _STREAM, FieldModel

__all__ = ["LONGITUDINAL_SHARE", "PLANE_CORRELATION", "FILTER_ORDER"]

LONGITUDINAL_SHARE = 0.2   #: x force std / z force std within the vertical set
PLANE_CORRELATION = 0.8    #: near–far correlation of the vertical nodal forces (deck load)
FILTER_ORDER = 8           #: Butterworth order of the force band limit


def _plane_mix(truss: Truss) -> np.ndarray:
    """(56, 56) map from independent unit noise to z forces of near–far correlation ρ."""
    n = truss.n_nodes
    c = PLANE_CORRELATION
    mix = np.eye(n) * (np.sqrt(1 + c) + np.sqrt(1 - c)) / 2
    for chord, stations in (("bottom", range(15)), ("top", range(1, 14))):
        for s in stations:
            i, j = truss.node(chord, "near", s) - 1, truss.node(chord, "far", s) - 1
            mix[i, j] = mix[j, i] = (np.sqrt(1 + c) - np.sqrt(1 - c)) / 2
    return mix


def _force_sets(model: FieldModel, n_steps: int, rate_hz: float, band_hz: float, seed: int,
                member_load_ratio: float, member_patterns: int) -> list[dict]:
    """The two force sets as OpenSees load patterns, for unit-std white noise.

    Each set is a dict with ``series`` (n_steps, P), the band-limited time
    histories of its P patterns, and ``loads``, per pattern a list of
    (node, fx, fy, fz) [N per unit series value]. Unit-std white noise per
    step goes through an order-8 Butterworth low-pass at ``band_hz``.

    Vertical set: z forces at every joint, correlated between the near and
    far plane (:data:`PLANE_CORRELATION`, a deck load), x forces of std
    :data:`LONGITUDINAL_SHARE` (one pattern per joint and direction), and a
    distributed load on the members (z, with the same x share). Lateral set:
    independent y forces at every joint and a distributed y load on the
    members. The member load acts at each member's middle node (station
    n_sub // 2): the part of a load along the member that drives the member's
    own bending (its first, symmetric mode), the rest of it reaching the
    joints. Its force std is ``member_load_ratio`` times a joint's (1: every
    loaded node alike); it is spatially white, represented by
    ``member_patterns`` independent time histories, each acting on its own
    seeded random spatial pattern scaled by 1/√P (the nodal variances are
    exact in expectation; a rank-P field, cheap to apply at every step).
    """
    truss = model.truss
    ss = np.random.SeedSequence(int(seed), spawn_key=(_STREAM, 1))
    rng_v, rng_l, rng_mv, rng_ml = (np.random.default_rng(s) for s in ss.spawn(4))
    nj = truss.n_nodes
    sos = sg.butter(FILTER_ORDER, band_hz, fs=rate_hz, output="sos")
    filt = lambda w: sg.sosfilt(sos, w, axis=0)  # noqa: E731
    joints = np.arange(1, nj + 1)
    wv = rng_v.standard_normal((n_steps, 2 * nj))
    wl = rng_l.standard_normal((n_steps, nj))
    v_series = [filt(wv[:, :nj] @ _plane_mix(truss).T), LONGITUDINAL_SHARE * filt(wv[:, nj:])]
    v_loads = ([[(int(n), 0.0, 0.0, 1.0)] for n in joints]
               + [[(int(n), 1.0, 0.0, 0.0)] for n in joints])
    l_series, l_loads = [filt(wl)], [[(int(n), 0.0, 1.0, 0.0)] for n in joints]
    P = int(member_patterns) if member_load_ratio > 0 else 0
    if P:
        n_st = model.station_nodes.shape[1]
        internal = model.station_nodes[:, n_st // 2] - 1      # each member's middle node
        if n_st < 3:
            raise ValueError("member loads need n_sub ≥ 2 (an internal node a member)")
        scale = np.full(len(internal), member_load_ratio / np.sqrt(P))
        for rng, series, loads, comps in ((rng_mv, v_series, v_loads, (LONGITUDINAL_SHARE, 0, 1)),
                                          (rng_ml, l_series, l_loads, (0, 1, 0))):
            series.append(filt(rng.standard_normal((n_steps, P))))
            g = rng.standard_normal((P, len(internal), 3)) * np.asarray(comps, float)
            g *= scale[None, :, None]
            for k in range(P):
                loads.append([(int(n + 1), *map(float, f)) for n, f in zip(internal, g[k])])
    return [{"series": np.concatenate(v_series, axis=1), "loads": v_loads},
            {"series": np.concatenate(l_series, axis=1), "loads": l_loads}]
