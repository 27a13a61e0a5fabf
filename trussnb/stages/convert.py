"""Stage 04 (notebook ``04_geometry_optimisation``): pixels to metres (Eq. 4, 10–11).

:func:`geometry_optimisation` runs on the reference (undamaged) case, the
one with reference displacements (exact in the paper world, contact sensors
in the field world); :func:`convert_case` applies its optimum unchanged to
every case, by every method of Table 3.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from trussnb.io.method_params import ConversionParams
from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.method.calibration import dlt
from trussnb.method.conversion import (align_reference, correction_factors,
                                       fit_reference_clock, reference_clock_offset,
                                       depth_interpolated_calibration, error_std,
                                       homography_tr, inv_displacement,
                                       optimise_inverse_projection,
                                       resample_reference,
                                       tr_displacement)
from trussnb.method.expansion import expansion_displacement, fit_expansion_factors
from trussnb.model.prior import modes_below_nyquist, nominal_mode_shapes
from trussnb.model.structure import (BAY_HEIGHT, BAY_LENGTH, BAY_WIDTH, CAPTURED_STATIONS,
                                     DEPTH_BARS)
from trussnb.io.worlds import world_of
from trussnb.stages.table import (baseline_folder, folder_of, is_reference, open_input,
                                  reference_dataset)

__all__ = ["CONVERSIONS", "geometry_optimisation", "convert_case", "expansion_modes",
           "reference_record", "is_exact_reference", "depth_bars_of",
           "user_geometry_optimisation", "user_optimum"]

#: The conversions of ``displacement.nc``, in order: the paper's six (Table
#: 3), then OPTME_MX, trussnb's modal expansion (beyond the paper).
CONVERSIONS = ("tutorial_HA_TR", "OPTME_TR", "OPTME_INV", "HA_OPTTR", "OPTME_OPTTR",
               "proposed", "OPTME_MX")


def _inputs(folder: Path, key: str = "tracking") -> dict:
    g = open_input(folder, "ga_refinement")
    tr = open_input(folder, key)
    sensor = g.role.values == "sensor"
    return {"cal_uv": g.refined_uv.values, "cal_xyz": g.nominal_xyz.values,
            "cal_nodes": g.node.values, "near": g.nominal_xyz.values[:, 1] == 0.0,
            "xyz0": g.nominal_xyz.values[sensor], "uv0": tr.reference_uv.values,
            "d_px": tr.displacement_px.values, "time": tr.time.values,
            "nodes": tr.node.values, "points": tr.point.values,
            "picked_uv": g.picked_uv.values}


def is_exact_reference(folder: Path) -> bool:
    """Whether the reference case's reference is the paper world's exact one (the video's
    clock, every sensor's x, y, z) rather than contact sensors with their own clock.

    Parameters
    ----------
    folder : Path
        The reference case's folder (its ``reference_displacement``).

    Returns
    -------
    bool
        The dataset has no ``sensor_time`` dimension.
    """
    return "sensor_time" not in open_input(folder, "reference_displacement").dims


def reference_record(folder: Path, nodes: np.ndarray, time: np.ndarray, *,
                     offset_s: float = 0.0, drift_ppm: float = 0.0) -> np.ndarray:
    """The reference case's reference displacements (time, node, 3) [m] of ``nodes``,
    in that order, on the video's nominal sample times ``time`` [s].

    Two kinds (the ``reference_displacement`` dataset says which):

    * **exact** (the paper world, as in the paper): every sensor's x, y, z at
      every frame, used as stored;
    * **contact sensors** (the field world, a real site: e.g. three LVDTs) on
      their own clock and rate (a ``sensor_time`` axis): each sensor's series
      is put on the video's sample times by
      :func:`trussnb.method.conversion.resample_reference` (anti-alias filter,
      then interpolation on the sensor's clock, taken to start with the video);
      channels no sensor measures are NaN and left out of every fit. The
      record is read at t_sensor = (time + ``offset_s``) · (1 + ``drift_ppm`` · 1e-6),
      the clock model :func:`trussnb.method.conversion.fit_reference_clock`
      estimates.

    Parameters
    ----------
    folder : Path
        The reference case's folder.
    nodes : ndarray of int, shape (n,)
        The tracked sensors' nodes.
    time : ndarray, shape (n_t,)
        The video's nominal sample times [s].
    offset_s : float, optional
        The sensors' clock offset [s].
    drift_ppm : float, optional
        Their clock's drift [ppm].

    Returns
    -------
    ndarray, shape (n_t, n, 3)
        The reference displacements [m] (NaN where no sensor measures).

    Raises
    ------
    ValueError
        An exact reference of another length than the video, sensors that do not
        measure displacement, none at a tracked node, or a record that does not
        overlap the video.
    """
    ref = open_input(folder, "reference_displacement")
    nodes = np.asarray(nodes)
    if "sensor_time" not in ref.dims:
        if ref.sizes["time"] != len(time):
            raise ValueError(f"the reference has {ref.sizes['time']} samples but the video "
                             f"{len(time)} frames")
        return ref.displacement.sel(sensor_node=nodes).values
    if "displacement" not in ref:
        raise ValueError(f"the reference sensors measure {', '.join(ref.data_vars)}, not "
                         f"displacement: an accelerometer reference needs integrating to "
                         f"displacement first (not done by this pipeline yet)")
    out = np.full((len(time), len(nodes), 3), np.nan)
    fs = 1.0 / float(np.median(np.diff(time)))
    axis = {"x": 0, "y": 1, "z": 2}
    used = 0
    for k in range(ref.sizes["sensor"]):
        node = int(ref.node.values[k])
        if node not in nodes:
            continue
        j = int(np.flatnonzero(nodes == node)[0])
        t_s = (np.asarray(time, float) + offset_s) * (1.0 + drift_ppm * 1e-6)
        out[:, j, axis[str(ref.direction.values[k])]] = resample_reference(
            ref.sensor_time.values, ref.displacement.values[:, k], t_s, fs)
        used += 1
    if used and not np.isfinite(out).any():
        t_s = ref.sensor_time.values
        raise ValueError(f"the reference sensors' record ({t_s[0]:.3f} … {t_s[-1]:.3f} s on "
                         f"their clock) does not overlap the video ({time[0]:.3f} … "
                         f"{time[-1]:.3f} s, offset {offset_s:+.4f} s)")
    if not used:
        raise ValueError(f"no reference sensor is at a tracked sensor node (sensors at nodes "
                         f"{sorted(set(ref.node.values.tolist()))}, tracked {nodes.tolist()})")
    return out


def _tr(inp: dict, uv_key: str = "cal_uv"):
    near = inp["near"]
    span = (CAPTURED_STATIONS[-1] - CAPTURED_STATIONS[0]) * BAY_LENGTH
    return homography_tr(inp[uv_key][near], inp["cal_xyz"][near][:, [0, 2]], span)


def expansion_modes(k: int, fs: float) -> int:
    """K of the modal expansion: ``k`` (``conversion.expansion_modes``) or,
    with 0, the nominal FE modes below the Nyquist frequency fs/2 [Hz].

    Parameters
    ----------
    k : int
        ``conversion.expansion_modes`` (0: automatic).
    fs : float
        The video's sampling rate [Hz].

    Returns
    -------
    int
        K.
    """
    return int(k) if int(k) else modes_below_nyquist(fs)


def _reference_on_video_clock(params, folder: Path, inp: dict, before: np.ndarray):
    """The reference case's reference on the video's clock: (ref, offset [s], correlation,
    clock fit or None). The paper world's exact reference is on it as stored; contact
    sensors are put on it by ``compensation.reference_clock`` (fit, coarse or none)."""
    fs = 1.0 / float(np.median(np.diff(inp["time"])))
    clock = None
    if is_exact_reference(folder):   # the paper world's: on the video's clock, as stored
        ref = reference_record(folder, inp["nodes"], inp["time"])
        offset_s, offset_corr = 0.0, 1.0
    elif params["compensation.reference_clock"] == "fit":
        clock = fit_reference_clock(
            before, lambda o, d: reference_record(folder, inp["nodes"], inp["time"],
                                                  offset_s=o, drift_ppm=d), inp["time"])
        ref = reference_record(folder, inp["nodes"], inp["time"], offset_s=clock.offset_s,
                               drift_ppm=clock.drift_used_ppm)
        offset_s, offset_corr = clock.offset_s, clock.correlation
    elif params["compensation.reference_clock"] == "coarse":   # to one frame, no drift
        ref = reference_record(folder, inp["nodes"], inp["time"])
        offset_s, offset_corr = reference_clock_offset(before, ref, fs)
        ref = align_reference(ref, fs, offset_s)
    else:                            # both clocks taken to start together
        ref = reference_record(folder, inp["nodes"], inp["time"])
        offset_s, offset_corr = 0.0, np.nan
    return ref, offset_s, offset_corr, clock


def _clock_attrs(offset_s, offset_corr, clock) -> dict:
    return {"reference_clock_offset_s": offset_s, "reference_clock_correlation": offset_corr,
            **({} if clock is None else {
                "reference_clock_coarse_offset_s": clock.coarse_offset_s,
                "reference_clock_offset_se_s": clock.offset_se_s,
                "reference_clock_drift_ppm": clock.drift_ppm,
                "reference_clock_drift_se_ppm": clock.drift_se_ppm,
                "reference_clock_drift_applied": int(clock.drift_applied)})}


@dataclass(frozen=True)
class _Eq10Fit:
    """What :func:`_fit_eq10` found: the GA's optimum, the reference on the video's
    clock, plain INV's calibration, the error std (whole, per point) before and after,
    and the clock's offset, its correlation and its fit (or None)."""

    opt: object
    ref: np.ndarray
    plain: object
    before: tuple
    after: tuple
    clock: tuple


def _fit_eq10(params, folder: Path, inp: dict, bars, progress: bool) -> _Eq10Fit:
    """Eq. 10's GA on the reference (put on the video's clock first) with Eq. 11's
    ``bars``."""
    plain = dlt(inp["cal_uv"], inp["cal_xyz"], check=False)
    before = inv_displacement(plain, inp["uv0"], inp["xyz0"], inp["d_px"])
    ref, offset_s, offset_corr, clock = _reference_on_video_clock(params, folder, inp, before)
    g = params.typed(ConversionParams)
    opt = optimise_inverse_projection(inp["cal_uv"], inp["cal_xyz"], inp["cal_nodes"],
                                      inp["uv0"], inp["xyz0"], inp["d_px"], ref,
                                      pop_size=g.ga_pop_size, n_gen=g.ga_generations,
                                      n_int_max=g.n_int_max, seed=params.seed,
                                      progress=progress, bars=bars)
    cal = depth_interpolated_calibration(inp["cal_uv"], inp["cal_xyz"], inp["cal_nodes"],
                                         scale=opt.scale, n_int=opt.n_int, bars=bars)
    after = inv_displacement(cal, inp["uv0"], inp["xyz0"] * np.asarray(opt.scale), inp["d_px"])
    return _Eq10Fit(opt, ref, plain, error_std(before, ref), error_std(after, ref),
                    (offset_s, offset_corr, clock))


def _eq10_dataset(fit: _Eq10Fit, inp: dict, variables: dict, coords: dict,
                  attrs: dict) -> xr.Dataset:
    """The ``geometry_optimisation`` dataset: Eq. 10's results (Table 2, Fig. 6b, 6c)
    with a caller's further ``variables``, ``coords`` and ``attrs``."""
    opt, (e0, per0), (e1, per1) = fit.opt, fit.before, fit.after
    return xr.Dataset(
        {"scale_factor": ("direction", np.asarray(opt.scale),
                          cv.attrs("1", "optimised scale factor l (Eq. 10)")),
         "n_int": ((), opt.n_int, cv.attrs("1", "depth-interpolation points (Eq. 11)")),
         "eq10_best": ("generation", opt.history, cv.attrs("m", "best Eq. 10 per generation")),
         "error_initial": ((), e0, cv.attrs("m", "error std against the reference, INV "
                                            "before optimisation")),
         "error_optimised": ((), e1, cv.attrs("m", "error std against the reference, "
                                              "optimised INV")),
         "node_error_initial": (("point", "error_component"), per0,
                                cv.attrs("m", "per-point error std before (Fig. 6c)")),
         "node_error_optimised": (("point", "error_component"), per1,
                                  cv.attrs("m", "per-point error std after (Fig. 6c)")),
         **variables},
        coords={"direction": ("direction", ["longitudinal", "lateral", "vertical"],
                              cv.attrs("1", "bay direction (X, Y, Z)")),
                "generation": ("generation", np.arange(1, len(opt.history) + 1),
                               cv.attrs("1", "GA generation")),
                "point": ("point", inp["points"], cv.attrs("1", "sensor")),
                "error_component": ("error_component", ["x", "z"],
                                    cv.attrs("1", "component of the error measure")),
                **coords},
        attrs={"eq10_initial_m": opt.initial, "eq10_final_m": opt.final,
               **_clock_attrs(*fit.clock), **attrs})


def geometry_optimisation(params, folder: str | Path | None = None, *,
                          progress: bool = True) -> xr.Dataset:
    """Stage 04a on the reference case: Eq. 10's GA, OPTTR's corrections and
    the modal expansion's factors.

    Uses only what the paper had: the video's measurements and the
    reference case's reference displacements (exact in the paper world, as
    in the paper; a few contact sensors in the field world,
    :func:`reference_record`) — contact sensors first put on the video's
    clock (:func:`trussnb.method.conversion.fit_reference_clock`: offset to
    a fraction of a frame and drift, by cross-correlation with plain INV,
    with ``compensation.reference_clock``); the paper world's exact
    reference is on the video's clock and is used as stored.

    Parameters
    ----------
    params : Params
        The reference (undamaged) case's parameters.
    folder : path, optional
        Its case folder (default: that of ``params``).
    progress : bool, optional
        Show the GA's progress bar.

    Returns
    -------
    xarray.Dataset
        Written as ``geometry_optimisation`` (Table 2, Fig. 6b, 6c): scale
        factors l (direction,), N_int, the GA history [m], the error std
        before and after [m], per-node errors (point, component) [m], the
        OPTTR corrections and the expansion's per-axis factors.
    """
    if not is_reference(params.case) or params["damage.member"] != 0:
        raise ValueError("the geometry optimisation runs on the undamaged reference case "
                         "(the one with reference displacements)")
    folder = folder_of(params, folder)
    inp = _inputs(folder)
    g = params.typed(ConversionParams)
    fit = _fit_eq10(params, folder, inp, DEPTH_BARS, progress)
    opt, ref = fit.opt, fit.ref
    H, factor = _tr(inp)
    c_me = correction_factors(tr_displacement(H, factor, inp["uv0"], inp["d_px"]), ref,
                              joint=True)[0]
    ha = _inputs(folder, "tracking_ha_picked")
    Hh, fh = _tr(ha, "picked_uv")
    c_ha = correction_factors(tr_displacement(Hh, fh, ha["uv0"], ha["d_px"]), ref,
                              joint=True)[0]
    # the modal expansion (beyond the paper): per-axis factors on the same reference
    n_mx = expansion_modes(g.expansion_modes, 1.0 / float(np.median(np.diff(inp["time"]))))
    phi = nominal_mode_shapes(inp["nodes"], n_mx)[0]
    c_mx = fit_expansion_factors(fit.plain, inp["uv0"], inp["xyz0"], inp["d_px"], phi, ref)
    nominal = np.array([BAY_LENGTH, BAY_WIDTH, BAY_HEIGHT])
    ds = _eq10_dataset(
        fit, inp,
        {"bay_initial": ("direction", nominal, cv.attrs("m", "nominal bay dimension")),
         "bay_optimised": ("direction", nominal * np.asarray(opt.scale),
                           cv.attrs("m", "optimised bay dimension")),
         "opttr_correction_me": ((), c_me, cv.attrs("1", "OPTTR correction, ME tracks")),
         "opttr_correction_ha": ((), c_ha, cv.attrs("1", "OPTTR correction, HA tracks")),
         "expansion_factor": ("component", c_mx,
                              cv.attrs("1", "modal-expansion factor per axis (OPTME_MX)")),
         "expansion_n_modes": ((), n_mx, cv.attrs("1", "nominal modes of the expansion"))},
        {"component": ("component", ["x", "y", "z"], cv.attrs("1", "displacement component"))},
        {})
    cv.write_dataset(ds, case_file(folder, "geometry_optimisation"),
                     settings={**params.to_dict(), "ga": opt.settings})
    return ds


def convert_case(params, folder: str | Path | None = None) -> xr.Dataset:
    """Stage 04b: the sensors' displacements in metres by every method of Table 3.

    The reference case's ``geometry_optimisation`` is applied unchanged.

    Parameters
    ----------
    params : Params
        The case's parameters.
    folder : path, optional
        Its case folder (default: that of ``params``).

    Returns
    -------
    xarray.Dataset
        Written as ``displacement``: ``displacement`` (conversion, time,
        point, component) [m], conversions :data:`CONVERSIONS`.
    """
    folder = folder_of(params, folder)
    if not world_of(params).spec_truss:   # no planar near face, no FE prior: Eq. 4 (and 10)
        return _convert_user_case(params, folder)
    optimum = reference_dataset(folder, "geometry_optimisation")
    me = _inputs(folder)
    ha = _inputs(folder, "tracking_ha_picked")
    H, f = _tr(me)
    Hh, fh = _tr(ha, "picked_uv")
    scale = optimum.scale_factor.values
    cal = depth_interpolated_calibration(me["cal_uv"], me["cal_xyz"], me["cal_nodes"],
                                         scale=scale, n_int=int(optimum.n_int), bars=DEPTH_BARS)
    plain = dlt(me["cal_uv"], me["cal_xyz"], check=False)
    tr_me = tr_displacement(H, f, me["uv0"], me["d_px"])
    tr_ha = tr_displacement(Hh, fh, ha["uv0"], ha["d_px"])
    est = {"tutorial_HA_TR": tr_ha, "OPTME_TR": tr_me,
           "OPTME_INV": inv_displacement(plain, me["uv0"], me["xyz0"], me["d_px"]),
           "HA_OPTTR": float(optimum.opttr_correction_ha) * tr_ha,
           "OPTME_OPTTR": float(optimum.opttr_correction_me) * tr_me,
           "proposed": inv_displacement(cal, me["uv0"], me["xyz0"] * scale, me["d_px"])}
    phi = nominal_mode_shapes(me["nodes"], int(optimum.expansion_n_modes))[0]
    est["OPTME_MX"] = expansion_displacement(plain, me["uv0"], me["xyz0"], me["d_px"], phi,
                                             factors=optimum.expansion_factor.values)
    ds = xr.Dataset(
        {"displacement": (("conversion", "time", "point", "component"),
                          np.stack([est[m] for m in CONVERSIONS]),
                          cv.attrs("m", "sensor displacement from the video"))},
        coords={"conversion": ("conversion", list(CONVERSIONS),
                               cv.attrs("1", "Table 3 method (pixels to metres)")),
                "time": ("time", me["time"], cv.attrs("s", "time")),
                "point": ("point", me["points"], cv.attrs("1", "sensor")),
                "node": ("point", me["nodes"], cv.attrs("1", "node number")),
                "component": ("component", ["x", "y", "z"], cv.attrs("1", "component"))},
        attrs={"case": params.case})
    cv.write_dataset(ds, case_file(folder, "displacement"), settings=params.to_dict())
    return ds


def depth_bars_of(xyz: np.ndarray, nodes, *, tol_m: float = 1e-3) -> tuple:
    """Eq. 11's bars of a user case: pairs of control points on the two depth levels.

    A bar joins two control points with the same longitudinal and vertical
    coordinates (X, Z within ``tol_m``) at different lateral ones (Y): a cross
    member, as the SPEC truss's two bottom cross members
    (:data:`trussnb.model.structure.DEPTH_BARS`). Of all such pairs, those on
    the level (Z) holding most of them (the lowest on a tie: the deck's cross
    members) and of these the two farthest apart along X are used (the paper's
    two bars span the captured region); none: Eq. 11 adds no points (scale
    factors alone).

    Parameters
    ----------
    xyz : ndarray, shape (n, 3)
        The control points' coordinates [m].
    nodes : sequence of int
        Their point numbers.
    tol_m : float, optional
        The tolerance on equal coordinates [m].

    Returns
    -------
    tuple of (int, int)
        (near, far) node numbers, near the smaller Y.
    """
    xyz = np.asarray(xyz, float)
    nodes = [int(n) for n in nodes]
    pairs = []
    for i in range(len(xyz)):
        for j in range(len(xyz)):
            if (nodes[i] != nodes[j] and abs(xyz[i, 0] - xyz[j, 0]) < tol_m
                    and abs(xyz[i, 2] - xyz[j, 2]) < tol_m and xyz[j, 1] - xyz[i, 1] > tol_m):
                pairs.append((round(xyz[i, 2] / tol_m), xyz[i, 0], nodes[i], nodes[j]))
    if not pairs:
        return ()
    levels = sorted({p[0] for p in pairs}, key=lambda z: (-sum(p[0] == z for p in pairs), z))
    on = sorted(p[1:] for p in pairs if p[0] == levels[0])
    ends = [on[0], on[-1]] if len(on) > 1 else on
    return tuple((a, b) for _, a, b in ends)


def user_geometry_optimisation(params, folder: str | Path | None = None, *,
                               progress: bool = True) -> xr.Dataset | None:
    """Stage 04a on a user case with reference sensors: Eq. 10's GA (the proposed method).

    The user's contact sensors (``reference_sensors.csv``) are put on
    the video's clock as the field world's are (:func:`geometry_optimisation`),
    then the GA fits the scale factors l and N_int of Eqs. 10–11 with the bars of
    :func:`depth_bars_of`. The SPEC truss's OPTTR and modal-expansion factors are
    not fitted (they need its planar near face and its FE prior).

    Parameters
    ----------
    params : Params
        The user case's parameters.
    folder : path, optional
        Its case folder (default: that of ``params``).
    progress : bool, optional
        Show the GA's progress bar.

    Returns
    -------
    xarray.Dataset or None
        Written as ``geometry_optimisation``; None (nothing written) for a case
        without reference sensors or a later visit (``case.baseline``: it reuses
        the baseline's optimum).
    """
    folder = folder_of(params, folder)
    if params["case.baseline"] or not case_file(folder, "reference_displacement").exists():
        case_file(folder, "geometry_optimisation").unlink(missing_ok=True)
        return None
    inp = _inputs(folder)
    bars = depth_bars_of(inp["cal_xyz"], inp["cal_nodes"])
    fit = _fit_eq10(params, folder, inp, bars, progress)
    ds = _eq10_dataset(
        fit, inp,
        {"depth_bars": (("bar", "end"), np.asarray(bars, int).reshape(-1, 2),
                        cv.attrs("1", "(near, far) point numbers of Eq. 11's bars"))},
        {"end": ("end", ["near", "far"], cv.attrs("1", "bar end"))},
        {"note": "fitted on the user's contact sensors, which the same video's error is "
                 "measured against (not an independent check)"})
    cv.write_dataset(ds, case_file(folder, "geometry_optimisation"),
                     settings={**params.to_dict(), "ga": fit.opt.settings})
    return ds


def user_optimum(params, folder: Path) -> tuple[xr.Dataset | None, str]:
    """A user case's geometry optimum: its own, its baseline's, or none — and a sentence
    saying which (the report shows it).

    Parameters
    ----------
    params : Params
        The user case's parameters (``case.baseline``).
    folder : Path
        Its case folder.

    Returns
    -------
    optimum : xarray.Dataset or None
        The ``geometry_optimisation`` used, or None.
    how : str
        The sentence.
    """
    from trussnb.io.conventions import open_dataset

    own = case_file(folder, "geometry_optimisation")
    baseline = params["case.baseline"]
    base = baseline_folder(params, folder)
    if base is not None:
        path = case_file(base, "geometry_optimisation")
        if path.exists():
            return open_dataset(path), (f"the proposed method (Eqs. 10-11) with the geometry "
                                        f"optimum of the baseline visit {baseline!r}")
        return None, (f"the baseline visit {baseline!r} has no geometry optimum (no reference "
                      f"sensors): the plain inverse projection (Eq. 4) alone")
    if own.exists():
        return open_dataset(own), ("the proposed method (Eqs. 10-11), fitted on this case's "
                                   "reference sensors")
    return None, ("no reference sensors: Eq. 10 cannot run (no proposed method); the plain "
                  "inverse projection (Eq. 4) alone")


def _convert_user_case(params, folder: Path) -> xr.Dataset:
    """A user case: the inverse projection of Eq. 4 (``OPTME_INV``) and, with a
    geometry optimum (:func:`user_optimum`: this case's reference sensors or its
    baseline's), the proposed method (``proposed``, Eqs. 10–11).

    Without one, Eq. 10 has nothing to fit: the tracked points are converted with the
    DLT of the GA-refined control points, each at its own nominal depth, and the
    dataset's ``note`` says so.
    """
    me = _inputs(folder)
    plain = dlt(me["cal_uv"], me["cal_xyz"], check=False)
    est = {"OPTME_INV": inv_displacement(plain, me["uv0"], me["xyz0"], me["d_px"])}
    optimum, note = user_optimum(params, folder)
    if optimum is not None:
        scale = optimum.scale_factor.values
        bars = tuple(map(tuple, optimum.depth_bars.values.astype(int)))
        cal = depth_interpolated_calibration(me["cal_uv"], me["cal_xyz"], me["cal_nodes"],
                                             scale=scale, n_int=int(optimum.n_int), bars=bars)
        est["proposed"] = inv_displacement(cal, me["uv0"], me["xyz0"] * scale, me["d_px"])
    names = list(est)
    ds = xr.Dataset(
        {"displacement": (("conversion", "time", "point", "component"),
                          np.stack([est[k] for k in names]),
                          cv.attrs("m", "measurement point displacement from the video"))},
        coords={"conversion": ("conversion", names,
                               cv.attrs("1", "pixels to metres: the inverse projection (Eq. 4)"
                                        " and the proposed method (Eqs. 10-11)")),
                "time": ("time", me["time"], cv.attrs("s", "time")),
                "point": ("point", me["points"], cv.attrs("1", "measurement point")),
                "node": ("point", me["nodes"], cv.attrs("1", "point number")),
                "component": ("component", ["x", "y", "z"], cv.attrs("1", "component"))},
        attrs={"case": params.case, "note": note})
    cv.write_dataset(ds, case_file(folder, "displacement"), settings=params.to_dict())
    return ds
