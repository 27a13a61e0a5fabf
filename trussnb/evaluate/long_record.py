"""How close the modal identification gets with a longer record.

The videos are 12 s long (1440 frames); the paper's Table 4 uses the first
1200. The identification's frequency error then has a random part that
falls as 1/√T and a bias that does not. To tell them apart, this module
makes a long *truth-only* ambient record of a case with the PBGM's own
response generator (:func:`trussnb.synth.response.ambient_response` — no video,
so ten minutes cost about a minute) and runs the refined estimator
(:func:`trussnb.method.modal_id.identify_modes`, EFDD) on its first T seconds for
increasing T, against the FE model's exact frequencies of the case. The
yardstick for the random part is

    ε_f ≈ √(ζ / (2π f T)),

with the mode's true damping ratio ζ and frequency f: the random error of
a frequency read from T seconds of a mode whose correlation decays in
1/(2π ζ f) seconds.

This is evaluation code: it uses the simulator's truth, never a video.
"""
from __future__ import annotations

import numpy as np
import xarray as xr

from trussnb.io import conventions as cv

__all__ = ["long_truth_record", "random_error_limit", "record_convergence",
           "DEFAULT_DURATIONS"]

#: Record lengths [s] of :func:`record_convergence` (12 s: the videos').
DEFAULT_DURATIONS = (12.0, 30.0, 60.0, 150.0, 300.0, 600.0)


def random_error_limit(zeta, frequency, duration_s):
    """√(ζ / (2π f T)): the relative random error of a frequency estimate.

    Parameters
    ----------
    zeta : float or ndarray
        Damping ratio(s).
    frequency : float or ndarray
        Natural frequency [Hz].
    duration_s : float or ndarray
        Record length T [s].

    Returns
    -------
    ndarray
        The relative random error [1], broadcast over the three inputs.
    """
    zeta, frequency, duration_s = (np.asarray(v, float) for v in (zeta, frequency, duration_s))
    if np.any(zeta <= 0) or np.any(frequency <= 0) or np.any(duration_s <= 0):
        raise ValueError("random_error_limit needs zeta, frequency and duration > 0")
    return np.sqrt(zeta / (2 * np.pi * frequency * duration_s))


def long_truth_record(params, *, duration_s: float = 600.0, seed: int | None = None,
                      band_hz: float | None = None, components=("z",)) -> xr.Dataset:
    """A long truth-only ambient record of the case's 16 sensors.

    Parameters
    ----------
    params : Params
        The case (its as-built, damaged FE model and ``excitation.*``).
    duration_s : float
        Record length [s], sampled at ``video.fps``.
    seed : int, optional
        Default ``Params.seed`` + 1 (not the video's own realisation).
    band_hz : float, optional
        Override ``excitation.band_hz`` (the force's low-pass edge). The
        parameter schema keeps it below the video's 60 Hz Nyquist frequency;
        here any value below the integration rate's Nyquist frequency is
        allowed, to show what a force band well above the third vertical
        mode (57 Hz) does to its estimate.
    components : sequence of {"x", "y", "z"}

    Returns
    -------
    xarray.Dataset
        ``displacement`` (time, point, component) [m]; per vertical mode
        (``mode`` 1–3) the FE exact ``fe_frequency`` [Hz] and the response's
        ``modal_damping``; the settings as attributes.
    """
    from trussnb.synth.world import case_model
    from trussnb.io.params import Params
    from trussnb.synth.response import ambient_response
    from trussnb.model.structure import build_truss

    if params["truth.engine"] != "modal":
        raise ValueError(f"{params.case}: the long truth record is the paper world's modal "
                         f"superposition; the {params.world} world's truth engine is "
                         f"{params['truth.engine']!r} (no long record of it here)")
    if duration_s <= 0:
        raise ValueError(f"duration_s must be positive, got {duration_s}")
    bad = [c for c in components if c not in cv.COMPONENTS]
    if bad or not components:
        raise ValueError(f"components must be a non-empty subset of {cv.COMPONENTS}, "
                         f"got {components}")
    if band_hz is not None:
        nyq = params["video.fps"] * params["excitation.substeps"] / 2
        if not 0 < band_hz < nyq:
            raise ValueError(f"band_hz must be in (0, {nyq}) Hz (the integration rate's "
                             f"Nyquist frequency), got {band_hz}")
        params = Params({**dict(params.items()), "excitation.band_hz": float(band_hz)},
                        params.case, params.profile, params.sources)
    seed = int(params.seed) + 1 if seed is None else int(seed)
    model = case_model(params)
    resp = ambient_response(model, params, duration_s=duration_s, seed=seed)
    sensors = build_truss().sensor_nodes
    modes = model.modes(20)
    vert = np.flatnonzero(modes.vertical_order.values > 0)[:3]
    f_fe = modes.frequency.values[vert]
    f_resp = resp.modal_frequency.values
    match = [int(np.argmin(np.abs(f_resp - f))) for f in f_fe]
    u = resp.displacement.sel(node=sensors, component=list(components)).values
    return xr.Dataset(
        {"displacement": (("time", "point", "component"), u,
                          cv.attrs("m", "sensor displacement (truth)")),
         "fe_frequency": ("mode", f_fe, cv.attrs("Hz", "FE exact (as built, damaged)")),
         "modal_damping": ("mode", resp.modal_damping.values[match],
                           cv.attrs("1", "damping ratio of the response's mode"))},
        coords={"time": ("time", resp.time.values, cv.attrs("s", "time")),
                "point": ("point", [f"S{k}" for k in range(1, 17)], cv.attrs("1", "sensor")),
                "node": ("point", sensors, cv.attrs("1", "node number")),
                "component": ("component", list(components), cv.attrs("1", "component")),
                "mode": ("mode", [1, 2, 3], cv.attrs("1", "vertical mode"))},
        attrs={"case": params.case, "seed": seed, "fps": float(resp.attrs["fps"]),
               "band_hz": float(resp.attrs["band_hz"]), "duration_s": float(duration_s)})


def record_convergence(record: xr.Dataset, *, nperseg: int, durations=DEFAULT_DURATIONS,
                       method: str = "robust") -> xr.Dataset:
    """EFDD of the first T seconds of a long record, for each T in ``durations``.

    Parameters
    ----------
    record : xarray.Dataset
        From :func:`long_truth_record` (``displacement`` with a "z"
        component, ``fe_frequency``, ``modal_damping``, attribute ``fps``).
    nperseg : int
        Welch segment length [samples] (a case's ``modal.nperseg``).
    durations : sequence of float
        Record lengths [s]; each must fit in the record and hold ``nperseg``
        samples.
    method : {"robust", "classic"}
        The estimator (:func:`trussnb.method.modal_id.identify_modes`).

    Returns
    -------
    xarray.Dataset
        Per (duration, mode): ``frequency_efdd``, ``damping_efdd``,
        ``frequency_fdd``, the relative ``error`` vs ``fe_frequency`` and
        the ``random_limit`` √(ζ/(2π f T)).
    """
    from trussnb.method.modal_id import identify_modes
    from trussnb.model.prior import fe_prior

    fs = float(record.attrs["fps"])
    y = record.displacement.sel(component="z").values
    durations = np.asarray(durations, float)
    n = np.round(durations * fs).astype(int)
    if np.any(n > len(y)) or np.any(n < nperseg):
        raise ValueError(f"durations must lie between {nperseg / fs:.1f} s (nperseg samples) "
                         f"and the record's {len(y) / fs:.1f} s; got {durations.tolist()}")
    _, bands, refs = fe_prior(fs)
    f_fe = record.fe_frequency.values
    zeta = record.modal_damping.values
    est = [identify_modes(y[:k], fs, bands, nperseg=nperseg, reference_shapes=refs,
                          method=method) for k in n]
    fe = np.array([[e.frequency_efdd for e in r] for r in est])
    dims = ("duration", "mode")
    return xr.Dataset(
        {"frequency_efdd": (dims, fe, cv.attrs("Hz", "EFDD natural frequency")),
         "damping_efdd": (dims, [[e.damping_efdd for e in r] for r in est],
                          cv.attrs("1", "EFDD damping ratio")),
         "frequency_fdd": (dims, [[e.frequency_fdd for e in r] for r in est],
                           cv.attrs("Hz", "FDD peak frequency")),
         "error": (dims, fe / f_fe - 1, cv.attrs("1", "EFDD / FE exact - 1")),
         "random_limit": (dims, random_error_limit(zeta[None, :], f_fe[None, :],
                                                   durations[:, None]),
                          cv.attrs("1", "sqrt(zeta / (2 pi f T))")),
         "fe_frequency": record.fe_frequency,
         "modal_damping": record.modal_damping},
        coords={"duration": ("duration", durations, cv.attrs("s", "record length T")),
                "mode": ("mode", record.mode.values, cv.attrs("1", "vertical mode"))},
        attrs={"nperseg": nperseg, "method": method, "fs": fs,
               "case": record.attrs.get("case", ""), "band_hz": record.attrs.get("band_hz", 0.0)})
