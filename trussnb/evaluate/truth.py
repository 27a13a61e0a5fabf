"""Evaluation against the synthetic truth — never called by a measurement stage.

The package's code that opens ``truth`` or ``truth_camera`` lives in
:mod:`trussnb.evaluate` (the import contracts keep :mod:`trussnb.stages`
and :mod:`trussnb.method` from importing it), so a reader can check at a
glance that the measurement stages do not. These functions compare a
stage's result with the exact answer after the fact, as the paper compares
with the exact displacements; the ``write_*`` ones are the evaluation rows
of :data:`trussnb.stages.table.STAGES`.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.method.calibration import dlt
from trussnb.method.conversion import error_std, tracking_floor
from trussnb.method.modal_id import correlation_coefficient, mac
from trussnb.method.twin import vertical_modes_at
from trussnb.model.fe import FEModel
from trussnb.model.structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS, build_truss
from trussnb.stages.identify import Estimator, identify_case
from trussnb.stages.table import folder_of, open_input, reference_dataset
from trussnb.synth.camera import Camera
from trussnb.synth.world import as_built_scale, case_model

__all__ = ["true_camera", "truth_vertical_modes", "true_point_pixels", "point_errors", "true_pixel_displacement",
           "tracking_errors", "conversion_floor", "table3", "table4", "damaged_twin", "write_table3",
           "write_table4", "write_table4_mx", "write_damaged_twin"]


def true_camera(case_folder: str | Path) -> Camera:
    """The camera the case was rendered with.

    Parameters
    ----------
    case_folder : path
        The case folder (its ``truth_camera`` JSON).

    Returns
    -------
    Camera
        The true pinhole camera.
    """
    return Camera.from_json(case_file(case_folder, "truth_camera").read_text())


def _as_built(params):
    return build_truss(as_built_scale(params))


def true_point_pixels(case_folder: str | Path, params, nodes: np.ndarray,
                      frame: int = 0) -> np.ndarray:
    """Exact pixel positions (n, 2) of ``nodes`` (numbers) in ``frame``.

    Parameters
    ----------
    case_folder : path
        The case folder (its ``truth`` and ``truth_camera``).
    params : Params
        The case's parameters (the as-built geometry).
    nodes : ndarray of int, shape (n,)
        Node numbers.
    frame : int, optional
        The frame (a time index of the truth).

    Returns
    -------
    ndarray, shape (n, 2)
        The true camera's projection (u, v) [px] of the as-built nodes displaced.
    """
    folder = Path(case_folder)
    truth = open_input(folder, "truth")
    built = _as_built(params)
    idx = np.asarray(nodes) - 1
    X = built.xyz[idx] + truth.displacement.values[frame, idx]
    uv, _ = true_camera(folder).project(X)
    return uv


def point_errors(case_folder: str | Path, params, refinement: xr.Dataset) -> xr.Dataset:
    """Distance of the picked and the refined points to their true projections [px].

    Parameters
    ----------
    case_folder : path
        The case folder.
    params : Params
        The case's parameters.
    refinement : xarray.Dataset
        Stage 02's dataset (``node``, ``picked_uv``, ``refined_uv``).

    Returns
    -------
    xarray.Dataset
        ``true_uv`` (point, axis) [px], ``picked_error`` and ``refined_error``
        (point,) [px]; attributes their RMS.
    """
    nodes = refinement.node.values
    true_uv = true_point_pixels(case_folder, params, nodes)
    picked = refinement.picked_uv.values
    refined = refinement.refined_uv.values
    e_p = np.linalg.norm(picked - true_uv, axis=1)
    e_r = np.linalg.norm(refined - true_uv, axis=1)
    return xr.Dataset(
        {"true_uv": (("point", "axis"), true_uv, cv.attrs("px", "true pixel position")),
         "picked_error": ("point", e_p, cv.attrs("px", "picked point to its truth")),
         "refined_error": ("point", e_r, cv.attrs("px", "refined point to its truth"))},
        coords={"point": refinement.point.values, "axis": ["u", "v"]},
        attrs={"picked_rms_px": float(np.sqrt(np.mean(e_p**2))),
               "refined_rms_px": float(np.sqrt(np.mean(e_r**2)))})


def true_pixel_displacement(case_folder: str | Path, params, nodes: np.ndarray) -> np.ndarray:
    """Exact image displacement (time, n, 2) [px] of ``nodes`` relative to frame 0.

    Parameters
    ----------
    case_folder : path
        The case folder.
    params : Params
        The case's parameters.
    nodes : ndarray of int, shape (n,)
        Node numbers.

    Returns
    -------
    ndarray, shape (time, n, 2)
        (u, v) [px] at every time of the truth minus that at the first.
    """
    folder = Path(case_folder)
    truth = open_input(folder, "truth")
    idx = np.asarray(nodes) - 1
    X = _as_built(params).xyz[idx][None] + truth.displacement.values[:, idx]
    uv, _ = true_camera(folder).project(X)
    return uv - uv[:1]


def tracking_errors(case_folder: str | Path, params, tracking: xr.Dataset) -> xr.Dataset:
    """Per point: std over time of (tracked − true) pixel displacement, per axis.

    Parameters
    ----------
    case_folder : path
        The case folder.
    params : Params
        The case's parameters.
    tracking : xarray.Dataset
        Stage 03's dataset (``displacement_px`` (time, point, axis), ``node``).

    Returns
    -------
    xarray.Dataset
        ``error_std`` and ``true_std`` (point, axis) [px] (NaN for a point without
        a measurement) and ``true_displacement`` (time, point, axis) [px].
    """
    true = true_pixel_displacement(case_folder, params, tracking.node.values)
    err = tracking.displacement_px.values - true
    with warnings.catch_warnings():  # a sensor without a measurement is NaN, by design
        warnings.filterwarnings("ignore", "Degrees of freedom", RuntimeWarning)
        err_std = np.nanstd(err, axis=0)
    return xr.Dataset(
        {"error_std": (("point", "axis"), err_std,
                       cv.attrs("px", "std over time of tracked minus true displacement")),
         "true_std": (("point", "axis"), true.std(axis=0),
                      cv.attrs("px", "std over time of the true displacement")),
         "true_displacement": (("time", "point", "axis"), true,
                               cv.attrs("px", "true image displacement"))},
        coords={"point": tracking.point.values, "axis": ["u", "v"],
                "time": tracking.time.values})


def conversion_floor(params, case_folder: str | Path, key: str = "tracking") -> xr.Dataset:
    """The tracking-noise floor of a case's conversions (evaluation: it needs the truth).

    The measured tracking error (std over time of tracked minus true image
    displacement, per sensor and axis: :func:`tracking_errors` of the
    ``tracking`` dataset the conversions use) through the calibration's
    metres per pixel at each sensor (:func:`trussnb.method.conversion.tracking_floor`
    with stage 04's plain DLT of the refined points, Eq. 2–4): what any
    conversion of one point's own pixels cannot get below, whatever its
    geometry. Table 3 stores it beside each conversion's error.

    Parameters
    ----------
    params : Params
        The case's parameters.
    case_folder : path
        The case folder (its ``ga_refinement``, ``tracking`` and truth).
    key : str, optional
        The tracking dataset.

    Returns
    -------
    xarray.Dataset
        ``floor`` [m] (the case figure), ``node_floor`` (point,
        error_component) [m], ``tracking_error_px`` (point, axis) [px],
        ``metres_per_pixel`` (point) [m/px] (RMS over x and z for an
        isotropic pixel error); attributes ``tracking_error_px`` (mean over
        the sensors and axes) and ``metres_per_pixel`` (mean).
    """
    folder = Path(case_folder)
    g = open_input(folder, "ga_refinement")
    tracking = open_input(folder, key)
    sensor = g.role.values == "sensor"
    cal = dlt(g.refined_uv.values, g.nominal_xyz.values, check=False)
    xyz = g.nominal_xyz.values[sensor]
    order = [list(g.node.values[sensor]).index(n) for n in tracking.node.values]
    xyz = xyz[order]
    sigma = tracking_errors(folder, params, tracking).error_std.values
    figure, per = tracking_floor(cal, xyz, sigma)
    _, unit = tracking_floor(cal, xyz, np.ones_like(sigma))
    m_px = np.sqrt(np.mean(unit**2, axis=1))
    return xr.Dataset(
        {"floor": ((), figure, cv.attrs("m", "tracking-noise floor of a one-point conversion "
                                              "(mean of x and z over the sensors)")),
         "node_floor": (("point", "error_component"), per,
                        cv.attrs("m", "tracking-noise floor per sensor")),
         "tracking_error_px": (("point", "axis"), sigma,
                               cv.attrs("px", "tracking error std (tracked - true)")),
         "metres_per_pixel": ("point", m_px,
                              cv.attrs("m/px", "Eq. 4's metres per pixel at the sensor"))},
        coords={"point": ("point", tracking.point.values, cv.attrs("1", "sensor")),
                "axis": ("axis", ["u", "v"], cv.attrs("1", "image axis")),
                "error_component": ("error_component", ["x", "z"],
                                    cv.attrs("1", "component of the error measure"))},
        attrs={"tracking_error_px": float(np.nanmean(sigma)),
               "metres_per_pixel": float(np.nanmean(m_px))})


def table3(displacement: xr.Dataset, case_folder: str | Path) -> xr.Dataset:
    """Error std (the measure of :func:`trussnb.method.conversion.error_std`) of every
    method of a case's ``displacement.nc`` against the truth [m].

    Parameters
    ----------
    displacement : xarray.Dataset
        Stage 04's dataset (``displacement`` (conversion, time, point, component)).
    case_folder : path
        The case folder (its ``truth``).

    Returns
    -------
    xarray.Dataset
        ``error_std`` (conversion,) [m] and ``node_error_std`` (conversion, point,
        error_component) [m], the components x and z.
    """
    truth = open_input(case_folder, "truth")
    true = truth.displacement.sel(node=displacement.node.values).values
    err, per = zip(*(error_std(displacement.displacement.sel(conversion=m).values, true)
                     for m in displacement.conversion.values))
    return xr.Dataset(
        {"error_std": ("conversion", np.array(err), cv.attrs("m", "mean error std (x and z)")),
         "node_error_std": (("conversion", "point", "error_component"), np.array(per),
                            cv.attrs("m", "per-node error std"))},
        coords={"conversion": ("conversion", displacement.conversion.values,
                               cv.attrs("1", "Table 3 method")),
                "point": ("point", displacement.point.values, cv.attrs("1", "sensor")),
                "error_component": ("error_component", ["x", "z"],
                                    cv.attrs("1", "component of the error measure"))})


def table4(params, case_folder: str | Path, modal: xr.Dataset, *, nperseg: int | None = None
           ) -> xr.Dataset:
    """Table 4 of one case: camera vs truth with the same estimator on the same
    samples, MAC between their shapes, and the FE model's exact frequencies
    and shapes (as built, with the case's damage); plus Eq. 12 per sensor
    (whole record).

    The estimator is the one ``modal`` was made with (its ``method`` and
    ``components`` attributes; a dataset without them was made by the
    "classic" one on "z"). Also the modal-fidelity checks per record and
    mode: ``same_fdd_bin`` (camera and truth FDD on the same line),
    ``efdd_difference`` (camera / truth − 1) and ``mac_fe`` (camera's shape
    vs the FE exact one).

    Parameters
    ----------
    params : Params
        The case's parameters (its as-built, damaged FE model).
    case_folder : path
        The case folder (``truth``, ``displacement``).
    modal : xarray.Dataset
        Stage 05's ``modal_id`` (or one made the same way, e.g. of OPTME_MX).
    nperseg : int, optional
        Welch segment length (default ``modal``'s).

    Returns
    -------
    xarray.Dataset
        Per (record, mode): the truth's and the camera's FDD and EFDD frequencies
        [Hz] and EFDD damping [1], the MACs and the fidelity checks; per mode the FE
        exact and nominal frequencies [Hz]; per point Eq. 12's coefficient [1].
    """
    folder = Path(case_folder)
    truth = open_input(folder, "truth")
    disp = open_input(folder, "displacement")
    nodes = disp.node.values
    est = Estimator.of_modal(modal, nperseg=nperseg)   # stage 05's, as it ran
    fs, keep, components = est.fs, est.keep, est.components
    y_true = [truth.displacement.sel(node=nodes, component=c).values for c in components]
    y_true = est.channels(y_true)
    if int(modal.attrs.get("resampled", 0)):   # as the camera's: onto the same uniform clock
        from trussnb.method.timing import to_uniform_clock

        y_true, _ = to_uniform_clock(y_true, truth.time.values, fs)
    vz = est.vertical_channels
    f_fdd, f_efdd, z_efdd, macs, truth_shapes = [], [], [], [], []
    for rec, n in zip(modal.record.values, modal.n_samples.values):
        found = est.identify(y_true[:int(n)])
        f_fdd.append([e.frequency_fdd for e in found])
        f_efdd.append([e.frequency_efdd for e in found])
        z_efdd.append([e.damping_efdd for e in found])
        macs.append([mac(e.shape[vz], modal.shape.sel(record=rec).values[k][keep])
                     for k, e in enumerate(found)])
        truth_shapes.append([est.at_points(np.real(e.shape)) for e in found])
    exact = truth_vertical_modes(folder, nodes)        # the truth's own model's modes
    fe_v = exact.frequency.values
    mac_fe = [[mac(modal.shape.sel(record=rec).values[k][keep], exact.shape.values[k][keep])
               for k in range(3)] for rec in modal.record.values]
    nominal = case_model(params).modes(20)               # trussnb's FE model, as built
    f_nominal = nominal.frequency.values[nominal.vertical_order.values > 0][:3]
    est_z = disp.displacement.sel(conversion=modal.attrs["conversion"], component="z").values
    y_z = truth.displacement.sel(node=nodes, component="z").values
    rho = [correlation_coefficient(y_z[:, k], est_z[:, k]) if keep[k] else np.nan
           for k in range(len(nodes))]
    dims = ("record", "mode")
    same = np.isclose(modal.frequency_fdd.values, f_fdd, rtol=0, atol=1e-9)
    return xr.Dataset(
        {"truth_frequency_fdd": (dims, f_fdd, cv.attrs("Hz", "FDD of the truth")),
         "truth_frequency_efdd": (dims, f_efdd, cv.attrs("Hz", "EFDD of the truth")),
         "truth_damping_efdd": (dims, z_efdd, cv.attrs("1", "EFDD damping of the truth")),
         "camera_frequency_fdd": modal.frequency_fdd,
         "camera_frequency_efdd": modal.frequency_efdd,
         "camera_damping_efdd": modal.damping_efdd,
         "mac": (dims, macs, cv.attrs("1", "MAC camera vs truth shapes")),
         "truth_shape": (("record", "mode", "point"), truth_shapes,
                         cv.attrs("1", "the truth's vertical shape at the sensors by the same "
                                  "estimator (unit norm; NaN: a sensor the camera lost)")),
         "mac_fe": (dims, mac_fe, cv.attrs("1", "MAC camera shape vs the exact (truth's "
                                                "model's) shape")),
         "same_fdd_bin": (dims, same.astype(np.int8),
                          cv.attrs("1", "camera and truth FDD on the same line (1) or not")),
         "efdd_difference": (dims, modal.frequency_efdd.values / np.array(f_efdd) - 1,
                             cv.attrs("1", "camera EFDD / truth EFDD - 1")),
         "fe_frequency": ("mode", fe_v, cv.attrs("Hz", "exact: the truth's own model "
                                                 f"({exact.attrs['model']}), as built, damaged")),
         "nominal_fe_frequency": ("mode", f_nominal,
                                  cv.attrs("Hz", "trussnb's FE model, as built, damaged (the "
                                           "model the pipeline's models come from)")),
         "correlation": ("point", rho, cv.attrs("1", "Eq. 12, truth vs camera (z)"))},
        coords={"record": ("record", modal.record.values, cv.attrs("1", "samples analysed")),
                "mode": ("mode", modal.mode.values, cv.attrs("1", "vertical mode")),
                "point": ("point", disp.point.values, cv.attrs("1", "sensor"))},
        attrs={"method": est.method, "components": ",".join(components),
               "exact_model": exact.attrs["model"]})


def truth_vertical_modes(case_folder: str | Path, nodes=None) -> xr.Dataset:
    """The first three vertical bending modes of the truth's own model (evaluation only).

    Read from ``truth_modes``, which stage 00 stores beside the truth
    (:func:`trussnb.synth.world.truth_modes`): in the field world the
    OpenSeesPy model's eigen solve, not trussnb's FE model.

    Parameters
    ----------
    case_folder : path
        The case folder.
    nodes : array_like of int, optional
        Nodes of the returned shapes (default the 16 sensors' nodes).

    Returns
    -------
    xarray.Dataset
        ``frequency`` (mode) [Hz] and ``shape`` (mode, point) of the vertical
        (``uz``) component at ``nodes``; ``mode`` 1, 2, 3; attribute ``model``.
    """
    modes = open_input(case_folder, "truth_modes")
    nodes = build_truss().sensor_nodes if nodes is None else np.asarray(nodes)
    order = modes.vertical_order.values
    idx = [int(np.flatnonzero(order == k)[0]) for k in (1, 2, 3)]
    shape = modes.shape.isel(mode=idx).sel(node=nodes, dof="uz").values
    return xr.Dataset(
        {"frequency": ("mode", modes.frequency.values[idx], cv.attrs("Hz", "exact frequency")),
         "shape": (("mode", "point"), shape, cv.attrs("1", "vertical shape at the nodes"))},
        coords={"mode": ("mode", [1, 2, 3], cv.attrs("1", "vertical mode"))},
        attrs={"model": str(modes.attrs.get("model", "truth's model"))})


def damaged_twin(params, twin: xr.Dataset) -> xr.Dataset:
    """The tuned twin (one point of its tie set) with the case's *known* Table 1 damage.

    Evaluation: a user does not know the damage; the paper builds its
    damaged twins this way to compare with the damaged cases (Fig. 11).

    Parameters
    ----------
    params : Params
        The case's parameters (``damage.member``, ``damage.reduction``).
    twin : xarray.Dataset
        The reference case's ``twin`` (its first tie (E, ρ, G) factors is used).

    Returns
    -------
    xarray.Dataset
        ``frequency`` (mode,) [Hz] and ``shape`` (mode, point) of the first
        three vertical modes at the sensors.
    """
    truss = build_truss()
    model = FEModel.from_truss(truss)
    a, b, c = twin.ties.values[0]
    f, s = vertical_modes_at(model, truss.sensor_nodes, E=a * YOUNGS_MODULUS,
                             G=c * SHEAR_MODULUS, density=b * DENSITY,
                             e_factors=model.damage_factors(params["damage.member"],
                                                            params["damage.reduction"]))
    return xr.Dataset({"frequency": ("mode", f, cv.attrs("Hz", "damaged twin")),
                       "shape": (("mode", "point"), s, cv.attrs("1", "sensor vertical shape"))},
                      coords={"mode": ("mode", [1, 2, 3], cv.attrs("1", "vertical mode"))})


# ----- the evaluation rows of the stage table ------------------------------------
def write_table3(params, folder: str | Path | None = None) -> xr.Dataset:
    """This case's row of Table 3 (:func:`table3` of its ``displacement``) with
    its tracking-noise floor (:func:`conversion_floor`) and each conversion's
    ratio to it, written as ``table3``.

    Parameters
    ----------
    params : Params
        The case's parameters.
    folder : path, optional
        The case folder (default: that of ``params``).

    Returns
    -------
    xarray.Dataset
        The dataset written.
    """
    folder = folder_of(params, folder)
    t3 = table3(open_input(folder, "displacement"), folder)
    fl = conversion_floor(params, folder)
    t3 = xr.merge([t3, fl], combine_attrs="override").assign(
        floor_ratio=("conversion", t3.error_std.values / float(fl.floor),
                     cv.attrs("1", "error std over the tracking-noise floor")))
    t3.attrs.update(fl.attrs)
    cv.write_dataset(t3, case_file(folder, "table3"), settings=params.to_dict())
    return t3


def write_table4(params, folder: str | Path | None = None) -> xr.Dataset:
    """Table 4 of this case (:func:`table4` of its ``modal_id``), written as ``table4``.

    Parameters
    ----------
    params : Params
        The case's parameters.
    folder : path, optional
        The case folder (default: that of ``params``).

    Returns
    -------
    xarray.Dataset
        The dataset written.
    """
    folder = folder_of(params, folder)
    t4 = table4(params, folder, open_input(folder, "modal_id"))
    cv.write_dataset(t4, case_file(folder, "table4"), settings=params.to_dict())
    return t4


def write_table4_mx(params, folder: str | Path | None = None) -> xr.Dataset:
    """Table 4 of the modal expansion's displacements (OPTME_MX identified the
    same way, not stored), written as ``table4_mx``.

    Parameters
    ----------
    params : Params
        The case's parameters.
    folder : path, optional
        The case folder (default: that of ``params``).

    Returns
    -------
    xarray.Dataset
        The dataset written.
    """
    folder = folder_of(params, folder)
    modal = identify_case(params, folder, conversion="OPTME_MX", write=False)
    t4 = table4(params, folder, modal)
    cv.write_dataset(t4, case_file(folder, "table4_mx"), settings=params.to_dict())
    return t4


def write_damaged_twin(params, folder: str | Path | None = None) -> xr.Dataset:
    """:func:`damaged_twin` of the reference case's tuned twin, written as
    ``twin_damaged``.

    Parameters
    ----------
    params : Params
        The case's parameters.
    folder : path, optional
        The case folder (default: that of ``params``).

    Returns
    -------
    xarray.Dataset
        The dataset written.
    """
    folder = folder_of(params, folder)
    dt = damaged_twin(params, reference_dataset(folder, "twin"))
    cv.write_dataset(dt, case_file(folder, "twin_damaged"), settings=params.to_dict())
    return dt
