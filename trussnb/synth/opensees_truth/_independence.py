"""How far the field truth is from the pipeline's nominal model: MAC, the share
of the motion outside the expansion basis, the independence report. The nominal model
(:mod:`trussnb.model.fe`, :mod:`trussnb.model.prior`) is imported inside the functions
that compare with it, so building the truth never loads it."""
from __future__ import annotations

import numpy as np
import xarray as xr

from trussnb.model.structure import Truss, build_truss
from trussnb.synth.opensees_truth._model import (MIDSPAN_NODE, TOP_MIDSPAN_NODE, FieldModel,
                                                 build_field_model)
from trussnb.synth.opensees_truth._modes import field_modes
from trussnb.synth.opensees_truth._options import FieldModelOptions
from trussnb.synth.opensees_truth._response import field_response

__all__ = ["mac", "out_of_span_share", "compare_modes", "independence_report"]


def mac(a, b) -> float:
    """Modal assurance criterion |aᵀb|² / (aᵀa bᵀb) of two real vectors.

    Parameters
    ----------
    a, b : array_like
        Shapes (flattened).

    Returns
    -------
    mac : float
        In [0, 1].
    """
    a, b = np.ravel(a), np.ravel(b)
    return float(np.dot(a, b) ** 2 / (np.dot(a, a) * np.dot(b, b)))


def out_of_span_share(u, basis) -> float:
    """Share of the energy of ``u`` outside the column span of ``basis``.

    Parameters
    ----------
    u : array_like, shape (n_time, n_dof)
        Sensor displacements [m] (demeaned here).
    basis : array_like, shape (n_dof, K)
        Mode shapes at the same DOFs, same order.

    Returns
    -------
    share : float
        ‖u − P u‖² / ‖u‖² with P the least-squares projection on the span [1].
    """
    u = np.asarray(u, float)
    u = u - u.mean(0)
    coef, *_ = np.linalg.lstsq(np.asarray(basis, float), u.T, rcond=None)
    res = u.T - np.asarray(basis, float) @ coef
    return float(np.sum(res**2) / np.sum(u**2))


def _shape_out_of_span(shape: np.ndarray, basis: np.ndarray) -> float:
    """Share of one shape vector's energy outside the span of ``basis`` (not demeaned)."""
    coef, *_ = np.linalg.lstsq(basis, shape, rcond=None)
    return float(np.sum((shape - basis @ coef) ** 2) / np.sum(shape**2))


def _field_vertical_sensor_shapes(model: FieldModel, numbers, n_modes: int) -> list:
    """The sensor (x, y, z) shapes of the field modes ``numbers`` (1-based), flattened."""
    fld = field_modes(model, n_modes)
    sensors = model.truss.sensor_nodes
    return [fld.shape.values[m - 1][sensors - 1, :3].reshape(-1) for m in numbers]


def compare_modes(model: FieldModel, n_modes: int) -> dict:
    """The field model's first three vertical modes against the nominal model's.

    Each nominal vertical mode (the package's FE model of the drawing,
    :func:`trussnb.model.fe.modal_analysis`, imported here for the
    comparison only) is matched to the field mode of highest MAC over the 56
    joints' translations; the MAC quoted is at the 16 sensors (x, y, z).

    Parameters
    ----------
    model : FieldModel
        The field model.
    n_modes : int
        Field modes computed.

    Returns
    -------
    comparison : dict
        ``frequencies_nominal_hz``, ``frequencies_field_hz``,
        ``frequency_ratio``, ``mac_sensors``, ``mac_joints``,
        ``field_modes`` (matched mode numbers), ``field_frequencies_hz``
        (the lowest 15 field modes).
    """
    from trussnb.model.fe import FEModel, modal_analysis   # the nominal reference only

    sensors = model.truss.sensor_nodes
    nom = modal_analysis(FEModel.from_truss(build_truss()), n_modes=20)
    nom_v = nom.where(nom.vertical_order > 0, drop=True).isel(mode=slice(0, 3))
    fld = field_modes(model, n_modes)
    joints = np.arange(1, model.n_joints + 1)
    f_field, macs, mac_all, which = [], [], [], []
    for k in range(3):
        ref_all = nom_v.shape.isel(mode=k).sel(node=joints, dof=["ux", "uy", "uz"]).values
        cand = [mac(ref_all, fld.shape.values[m][:, :3]) for m in range(fld.sizes["mode"])]
        m = int(np.argmax(cand))
        which.append(m + 1)
        mac_all.append(float(cand[m]))
        f_field.append(float(fld.frequency.values[m]))
        ref = nom_v.shape.isel(mode=k).sel(node=sensors, dof=["ux", "uy", "uz"]).values
        macs.append(mac(ref, fld.shape.values[m][sensors - 1, :3]))
    f_nom = [float(v) for v in nom_v.frequency.values]
    return {"frequencies_nominal_hz": f_nom, "frequencies_field_hz": f_field,
            "frequency_ratio": [f / n for f, n in zip(f_field, f_nom)],
            "mac_sensors": macs, "mac_joints": mac_all, "field_modes": which,
            "field_frequencies_hz": [float(v) for v in fld.frequency.values[:15]]}


def independence_report(truss: Truss | None = None, *, e_factors=None,
                        options: FieldModelOptions | None = None, seed: int = 0,
                        duration_s: float = 2.0, rate_hz: float = 960.0,
                        response: xr.Dataset | None = None, n_modes: int | None = None,
                        video_fps: float | None = None, **response_kwargs) -> dict:
    """How far the field truth is from the pipeline's nominal model: the numbers to quote.

    The nominal reference is the package's own FE model of the drawing
    (:func:`compare_modes`) and the pipeline's expansion basis: the nominal
    modes below the video's Nyquist frequency
    (:func:`trussnb.model.prior.modes_below_nyquist`,
    :func:`trussnb.model.prior.nominal_mode_shapes`).

    Parameters
    ----------
    truss : Truss, optional
        Field geometry; default :data:`AS_BUILT_SCALE`.
    e_factors : array_like, optional
        Damage factors of the field model [1].
    options : FieldModelOptions, optional
        Field model settings.
    seed : int, optional
        Force seed of the response.
    duration_s, rate_hz : float, optional
        Record used for the out-of-span share [s, Hz].
    response : xarray.Dataset, optional
        A :func:`field_response` result (of this model) to use instead of
        computing one.
    n_modes : int, optional
        Field modes computed (enough to hold the first three vertical ones;
        default the schema's ``fe.n_modes``).
    video_fps : float, optional
        Frame rate of the video [1/s]: the expansion basis is the nominal
        modes below video_fps / 2; the share is also given for the record
        sampled at the frame instants (default the schema's ``video.fps``).
    **response_kwargs
        Passed to :func:`field_response` (``rms_vertical_m`` and
        ``lateral_ratio`` default to the schema's ``excitation.*``).

    Returns
    -------
    report : dict
        The :func:`compare_modes` entries, plus ``n_expansion_modes``,
        ``out_of_span_share`` (record at ``rate_hz``),
        ``out_of_span_share_video`` (at the frame instants),
        ``out_of_span_share_axis`` ({"x", "y", "z"}: each axis's sensor motion
        against the basis's rows of that axis), ``shape_out_of_span`` (the
        matched field modes' sensor shapes' share outside the basis),
        ``rms_vertical_m`` and ``rms_lateral_m`` (the two target nodes),
        ``response_wall_s`` and ``total_mass_kg``.
    """
    from trussnb.model.prior import modes_below_nyquist, nominal_mode_shapes

    from trussnb.io.params import schema_defaults

    d = schema_defaults()
    n_modes = d["fe.n_modes"] if n_modes is None else n_modes
    video_fps = d["video.fps"] if video_fps is None else video_fps
    response_kwargs = {"rms_vertical_m": d["excitation.rms_vertical_m"],
                       "lateral_ratio": d["excitation.lateral_ratio"], **response_kwargs}
    model = build_field_model(truss, e_factors=e_factors, options=options)
    out = compare_modes(model, n_modes)
    sensors = model.truss.sensor_nodes
    K = modes_below_nyquist(video_fps)
    phi, _ = nominal_mode_shapes(sensors, K)                   # (16, 3, K)
    basis = phi.reshape(-1, K)
    if response is None:
        response = field_response(model=model, duration_s=duration_s, rate_hz=rate_hz,
                                  seed=seed, **response_kwargs)
    u = response.displacement.sel(node=sensors).values.astype(float).reshape(
        response.sizes["time"], -1)
    step = max(1, int(round(float(response.attrs["rate_hz"]) / video_fps)))
    rms = lambda n, c: float(np.sqrt(np.mean(  # noqa: E731
        response.displacement.sel(node=n, component=c).values.astype(float) ** 2)))
    out.update({
        "n_expansion_modes": int(K),
        "out_of_span_share": out_of_span_share(u, basis),
        "out_of_span_share_video": out_of_span_share(u[::step], basis),
        # per axis: the sensors' x, y or z motion against the basis's rows of that axis
        "out_of_span_share_axis": {c: out_of_span_share(u[:, j::3], basis[j::3])
                                   for j, c in enumerate("xyz")},
        # the field model's first three vertical sensor shapes against the basis
        "shape_out_of_span": [_shape_out_of_span(fld_shape, basis) for fld_shape in
                              _field_vertical_sensor_shapes(model, out["field_modes"], n_modes)],
        "rms_vertical_m": rms(MIDSPAN_NODE, "z"),
        "rms_lateral_m": rms(TOP_MIDSPAN_NODE, "y"),
        "response_wall_s": float(response.attrs.get("wall_s", np.nan)),
        "total_mass_kg": model.total_mass(),
    })
    return out
