"""Ambient records of a structure with known modes, for operational modal analysis.

Records made here have exactly known frequencies, damping ratios and shapes,
so an identification can be judged against them: the modal responses to
white modal forces, integrated exactly (:func:`trussnb.synth.response.integrate_modal`)
at a multiple of the sampling rate and sampled without an anti-alias
filter, plus white measurement noise.

* :func:`modal_record` — any modes and shapes;
* :func:`deck_shapes` — the shapes of a deck on two lines of sensors
  (bending: the same on both lines; torsion: opposite), a structure other
  than the SPEC truss, whose bending and torsion modes are orthogonal at the
  sensors and may lie close in frequency;
* :func:`random_modal_case` — a random case (frequencies, damping, shapes,
  force levels, noise) for choosing a detection criterion on many records;
* :func:`multi_setup_records` — one structure measured in several setups,
  reference sensors fixed and the rest roving (pyOMA2's multi-setup layout).

Nothing here is read by the pipeline; tests and benchmarks use it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trussnb.synth.response import integrate_modal

__all__ = ["ModalCase", "modal_record", "deck_shapes", "close_pair_deck", "random_modal_case",
           "multi_setup_records"]


@dataclass(frozen=True)
class ModalCase:
    """Known modes of a synthetic record.

    Parameters
    ----------
    frequencies : ndarray, shape (n_modes,)
        Natural frequencies [Hz].
    damping : ndarray, shape (n_modes,)
        Damping ratios [1].
    shapes : ndarray, shape (n_modes, ch)
        Mode shapes at the channels [1].
    force_std : ndarray, shape (n_modes,)
        Standard deviation of each white modal force [1].
    noise : float
        Measurement noise std as a fraction of the record's std [1].
    """

    frequencies: np.ndarray
    damping: np.ndarray
    shapes: np.ndarray
    force_std: np.ndarray
    noise: float


def modal_record(case: ModalCase, fs: float, n_samples: int, *, seed: int = 0,
                 sub: int = 8, burn_in: int = 0) -> np.ndarray:
    """The record y (n_samples, ch) = Σ_r φ_r q_r(t) + noise of a :class:`ModalCase`.

    Parameters
    ----------
    case : ModalCase
        The modes.
    fs : float
        Sampling rate [Hz].
    n_samples : int
        Samples per channel.
    seed : int, optional
        Seed of the forces and the noise.
    sub : int, optional
        Integration steps per sample (the modal responses are exact for
        forces linear between steps).
    burn_in : int, optional
        Samples integrated and discarded first (0: the record starts at rest;
        some 8 / (ζ ω) seconds make it stationary).

    Returns
    -------
    y : ndarray, shape (n_samples, ch)
        The record [1].
    """
    rng = np.random.default_rng(seed)
    n = (int(n_samples) + int(burn_in)) * sub
    w = rng.standard_normal((n, len(case.frequencies))) * np.asarray(case.force_std)
    q = integrate_modal(2 * np.pi * np.asarray(case.frequencies), np.asarray(case.damping),
                        w, 1.0 / (fs * sub))
    y = q[::sub][int(burn_in):] @ np.asarray(case.shapes)
    return y + case.noise * y.std() * rng.standard_normal(y.shape)


def deck_shapes(orders_bending, orders_torsion, n_stations: int = 4) -> np.ndarray:
    """Shapes (n_modes, 2 · n_stations) of a simply supported deck with two sensor lines.

    Stations at x = i / (n_stations + 1), i = 1 … n_stations, on the two
    edges; channel 2i is edge A, 2i + 1 edge B. Bending of order n:
    sin(nπx) on both edges; torsion of order n: sin(nπx) on A, −sin(nπx) on
    B. Bending and torsion shapes are orthogonal at the sensors.

    Parameters
    ----------
    orders_bending, orders_torsion : sequence of int
        The half-wave numbers of the bending and the torsion modes.
    n_stations : int, optional
        Stations per edge.

    Returns
    -------
    shapes : ndarray, shape (n_modes, 2 · n_stations)
        Bending modes first, then torsion [1].
    """
    x = np.arange(1, n_stations + 1) / (n_stations + 1)
    rows = []
    for n in orders_bending:
        rows.append(np.repeat(np.sin(n * np.pi * x), 2))
    for n in orders_torsion:
        s = np.sin(n * np.pi * x)
        rows.append(np.ravel(np.column_stack([s, -s])))
    return np.array(rows)


def close_pair_deck(fs: float, nperseg: int) -> ModalCase:
    """A deck of six modes with a close pair 1.5 spectral lines apart (the benchmarks'
    and tests' case for close modes).

    Modes at 2.0, 2.0 + 1.5 fs / nperseg, 6.3, 8.5, 13 and 17 Hz, 1 % damping, the
    shapes of :func:`deck_shapes` (bending and torsion orders 1-3), forces that give
    each mode a comparable displacement (∝ ω²), 5 % noise.

    Parameters
    ----------
    fs : float
        Sampling rate [Hz].
    nperseg : int
        The Welch segment whose line spacing fs / nperseg sets the pair's gap.

    Returns
    -------
    ModalCase
    """
    df = fs / nperseg
    f = np.array([2.0, 6.3, 13.0, 2.0 + 1.5 * df, 8.5, 17.0])
    force = (2 * np.pi * f) ** 2
    return ModalCase(f, np.full(6, 0.01), deck_shapes([1, 2, 3], [1, 2, 3]),
                     force / force.max(), 0.05)


def random_modal_case(rng: np.random.Generator, *, n_ch: int = 8, n_modes: int = 6,
                      f_range=(1.0, 20.0), fs: float = 100.0, nperseg: int = 1024
                      ) -> ModalCase:
    """A random case for choosing a detection criterion (never a reported record).

    Frequencies log-uniform in ``f_range``, at least 3 lines (fs / nperseg)
    apart; damping log-uniform in 0.5–3 %; shapes random unit vectors
    (Gaussian entries); modal forces chosen so each mode's peak response lies
    within 30 dB of the strongest; noise 1–20 % of the record's std.

    Parameters
    ----------
    rng : numpy.random.Generator
        The random source.
    n_ch, n_modes : int, optional
        Channels and modes.
    f_range : tuple of float, optional
        Frequency range [Hz].
    fs, nperseg : float, int, optional
        The analysis' sampling rate [Hz] and segment (for the spacing).

    Returns
    -------
    case : ModalCase
    """
    df = fs / nperseg
    while True:
        f = np.sort(np.exp(rng.uniform(*np.log(f_range), n_modes)))
        if np.all(np.diff(f) > 3 * df):
            break
    zeta = np.exp(rng.uniform(np.log(0.005), np.log(0.03), n_modes))
    shapes = rng.standard_normal((n_modes, n_ch))
    shapes /= np.linalg.norm(shapes, axis=1, keepdims=True)
    # peak displacement response ∝ force / (ω² · 2ζ): scale to within 30 dB
    level_db = rng.uniform(-30.0, 0.0, n_modes)
    force = (2 * np.pi * f) ** 2 * 2 * zeta * 10 ** (level_db / 20)
    return ModalCase(f, zeta, shapes, force / force.max(), float(rng.uniform(0.01, 0.2)))


def multi_setup_records(case: ModalCase, setups, references, fs: float, n_samples: int, *,
                        seed: int = 0, levels=None) -> list[np.ndarray]:
    """Records of several setups of one structure: the reference channels in every
    setup, the roving ones in one each.

    Parameters
    ----------
    case : ModalCase
        The modes at every channel of the structure (the global shapes).
    setups : sequence of sequence of int
        The roving channels of each setup (indices into the global shape).
    references : sequence of int
        The reference channels (in every setup).
    fs : float
        Sampling rate [Hz].
    n_samples : int
        Samples per setup.
    seed : int, optional
        Seed of the first setup; setup i uses seed + i (independent forces:
        each setup is another day's ambient response).
    levels : sequence of float, optional
        Each setup's excitation level (a factor on the forces; default 1):
        another day, another wind.

    Returns
    -------
    records : list of ndarray, shape (n_samples, n_ref + n_roving_i)
        One per setup, the reference channels first, in the order given.
    """
    from dataclasses import replace

    out = []
    for i, roving in enumerate(setups):
        scale = 1.0 if levels is None else float(levels[i])
        y = modal_record(replace(case, force_std=np.asarray(case.force_std) * scale), fs,
                         n_samples, seed=seed + i)
        out.append(y[:, [*references, *roving]])
    return out
