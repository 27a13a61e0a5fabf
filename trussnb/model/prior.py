"""The FE prior: what a user knows before measuring, from the *nominal* drawing.

The nominal FE model's frequencies and mode shapes at the sensors — the
bands and shapes that guide the modal identification (§3.4), the mode
shapes of the modal expansion (OPTME_MX) and the number of them below the
record's Nyquist frequency. Never the as-built structure, never the damage:
those belong to the synthetic world (:mod:`trussnb.synth.world`).
"""
from __future__ import annotations

import numpy as np

from trussnb.model.fe import FEModel, modal_analysis
from trussnb.model.structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS, build_truss

__all__ = ["sensor_mode_shapes", "nominal_mode_shapes", "modes_below_nyquist", "fe_prior",
           "tested_modes"]


def sensor_mode_shapes(modes, nodes, n_modes: int | None = None) -> tuple[np.ndarray,
                                                                          np.ndarray]:
    """Translational shapes of ``nodes`` from a :func:`trussnb.model.fe.modal_analysis` result.

    Returns (Φ, frequency): Φ (node, 3, K) with the first K = ``n_modes``
    modes (all by default), frequency (K,) [Hz].

    Parameters
    ----------
    modes : xarray.Dataset
        A modal analysis (``shape`` (mode, node, dof), ``frequency`` (mode,)).
    nodes : array_like of int
        Node numbers, all in the model.
    n_modes : int, optional
        K, in 1 … the modes computed (default: all).

    Returns
    -------
    shapes : ndarray, shape (n_nodes, 3, K)
        The (ux, uy, uz) components of each mode at each node, as scaled by the
        analysis.
    frequency : ndarray, shape (K,)
        The modes' natural frequencies [Hz].
    """
    nodes = np.asarray(nodes, int)
    n_all = modes.sizes["mode"]
    k = n_all if n_modes is None else int(n_modes)
    if not 1 <= k <= n_all:
        raise ValueError(f"n_modes must be in 1..{n_all}, got {n_modes}")
    unknown = set(nodes.tolist()) - set(modes.node.values.tolist())
    if unknown:
        raise ValueError(f"nodes {sorted(unknown)} are not in the modal model")
    sh = modes.shape.isel(mode=slice(0, k)).sel(node=nodes, dof=["ux", "uy", "uz"]).values
    return np.transpose(sh, (1, 2, 0)), modes.frequency.values[:k]


def nominal_mode_shapes(nodes, n_modes: int, *, scale=(1.0, 1.0, 1.0),
                        E: float | None = None, G: float | None = None,
                        density: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Φ (node, 3, K) and frequencies (K,) of the first K modes of the drawing's FE model.

    ``scale`` (longitudinal, lateral, vertical) builds the truss with scaled
    bay dimensions (e.g. Table 2's optimised ones); the default is the
    nominal drawing. Material defaults to the paper's values (SPEC §1).
    The undamaged model: a user does not know the damage.

    Parameters
    ----------
    nodes : array_like of int
        Node numbers of the SPEC truss.
    n_modes : int
        K ≥ 1, the first modes of every kind (not only vertical ones).
    scale : tuple of float, length 3, optional
        (longitudinal, lateral, vertical) factors [1] on the bay dimensions.
    E, G : float, optional
        Young's and shear modulus [Pa] (default the paper's).
    density : float, optional
        Density [kg/m³] (default the paper's).

    Returns
    -------
    shapes : ndarray, shape (n_nodes, 3, K)
        Translational shapes at ``nodes`` (:func:`sensor_mode_shapes`).
    frequency : ndarray, shape (K,)
        Natural frequencies [Hz].
    """
    if int(n_modes) < 1:
        raise ValueError(f"n_modes must be ≥ 1, got {n_modes}")
    model = FEModel.from_truss(build_truss(tuple(scale)))
    modes = modal_analysis(model, n_modes=int(n_modes),
                           E=YOUNGS_MODULUS if E is None else E,
                           G=SHEAR_MODULUS if G is None else G,
                           density=DENSITY if density is None else density)
    return sensor_mode_shapes(modes, nodes, int(n_modes))


def modes_below_nyquist(fs: float, *, n_max: int = 32) -> int:
    """How many of the nominal model's modes lie below the Nyquist frequency fs/2.

    The modal expansion's K when ``conversion.expansion_modes`` is 0: a mode
    above fs/2 aliases (measured on the full profile: K = 11 at 120 fps,
    also the best K found on the undamaged reference). At least 1.

    Parameters
    ----------
    fs : float
        Sampling rate of the record [Hz].
    n_max : int
        Modes computed.

    Returns
    -------
    int
        The number of the first ``n_max`` nominal modes below fs/2, at least 1.
    """
    _, f = nominal_mode_shapes(np.array([1]), n_max)
    return max(1, int(np.sum(f < fs / 2)))


def fe_prior(fs: float, n_modes: int = 3, *, components=("z",)):
    """Bands and shapes of the first vertical modes of the *nominal* FE model.

    What a user knows before measuring: ±15 % bands around each frequency
    (capped below 0.499 fs, the Nyquist frequency of a record sampled at
    ``fs``) and the vertical modes' shapes at the 16 sensors, the
    ``components`` ("z", "x") stacked in that order (16 entries each), unit
    norm.

    Parameters
    ----------
    fs : float
        Sampling rate [Hz].
    n_modes : int
        Vertical modes wanted.
    components : sequence of {"x", "y", "z"}

    Returns
    -------
    frequencies : ndarray, (n_modes,) [Hz]
    bands : list of (lo, hi) [Hz]
    shapes : list of ndarray, each (16 · len(components),), unit norm
    """
    dof = {"x": "ux", "y": "uy", "z": "uz"}
    bad = [c for c in components if c not in dof]
    if bad or not components:
        raise ValueError(f"components must be a non-empty subset of x, y, z; got {components}")
    truss = build_truss()
    modes = modal_analysis(FEModel.from_truss(truss), n_modes=20)
    vert = modes.where(modes.vertical_order > 0, drop=True)
    if vert.sizes["mode"] < n_modes:
        raise ValueError(f"the nominal model has {vert.sizes['mode']} vertical modes among its "
                         f"first 20, fewer than n_modes = {n_modes}")
    fe = vert.frequency.values[:n_modes]
    shapes = [np.concatenate([vert.shape.isel(mode=k).sel(node=truss.sensor_nodes,
                                                          dof=dof[c]).values
                              for c in components]) for k in range(n_modes)]
    shapes = [s / np.linalg.norm(s) for s in shapes]
    bands = [(0.85 * f, min(1.15 * f, 0.499 * fs)) for f in fe]
    return fe, bands, shapes


def tested_modes(fs: float) -> np.ndarray:
    """Which of :func:`fe_prior`'s vertical modes stage 06b tests and localises on: not
    one whose band is capped at the Nyquist frequency (the estimator may take another
    peak there: V3 at 120 fps).

    Parameters
    ----------
    fs : float
        Sampling rate of the record [Hz].

    Returns
    -------
    ndarray of bool, shape (3,)
        Per vertical mode of :func:`fe_prior`: its band's upper edge is below the cap
        0.499 fs.
    """
    return np.array([hi < 0.499 * fs * (1 - 1e-9) for _, hi in fe_prior(fs)[1]])
