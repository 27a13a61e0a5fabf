"""Stage 06 (notebook ``06_twin_tuning``): the digital twin tuned on the reference case (Eq. 13)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from trussnb.io.method_params import TwinParams
from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.method.modal_id import mac
from trussnb.method.twin import GRID, exhaustive_search, sweep_shear_ratio
from trussnb.model.fe import FEModel
from trussnb.model.structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS, build_truss
from trussnb.stages.table import baseline_folder, folder_of, is_reference, open_input

__all__ = ["tune_twin", "tune_user_twin", "paired_modes", "twin_table"]


def tune_twin(params, folder: str | Path | None = None, *, record: str = "whole"
              ) -> xr.Dataset:
    """Stage 06 on the reference case: the 251³ search of Eq. 13 (Table 5).

    The twin is the nominal FE model; the 'experiment' is the camera's
    identified frequencies (the case's estimate:
    :func:`trussnb.io.conventions.modal_estimate`, EFDD's or with ``modal.method:
    ssi`` SSI's where SSI found the mode) and sensor shapes of ``record``.

    Parameters
    ----------
    params : trussnb.io.params.Params
        ``twin.tolerance``: the relative band above the optimum J within
        which the range of the G factor is reported.
    folder : path, optional
        The case folder (default: that of ``params``).
    record : str
        The record of ``modal_id`` used ("whole").

    Returns
    -------
    xarray.Dataset
        Written as ``twin``: experiment, initial and tuned frequencies
        (mode,) [Hz] and MACs, the shapes (mode, point), the tie set of the
        optimum (tie, factor) and min J per G factor.
    """
    if not is_reference(params.case):
        raise ValueError("the twin is tuned on the undamaged reference case")
    folder = folder_of(params, folder)
    m = open_input(folder, "modal_id").sel(record=record)
    f_exp, phi = cv.modal_estimate(m).values, m.shape.values
    # a sensor the tracking lost has no shape entry: Eq. 13's MAC term uses the others
    measured = np.isfinite(phi).all(axis=0)
    if measured.sum() < 8 or not np.isfinite(f_exp).all():
        raise ValueError(f"the undamaged case has {int(measured.sum())} of {phi.shape[1]} "
                         f"sensors with an identified shape and frequencies "
                         f"{np.round(f_exp, 3).tolist()} Hz; the twin needs the three "
                         f"frequencies and at least 8 sensors")
    phi_all, phi = phi, phi[:, measured]
    truss = build_truss()
    model = FEModel.from_truss(truss)
    sweep = sweep_shear_ratio(model, truss.sensor_nodes[measured], E=YOUNGS_MODULUS,
                              G=SHEAR_MODULUS, density=DENSITY)
    res = exhaustive_search(sweep, f_exp, phi)
    cf = _cross_frames(model, truss.sensor_nodes[measured], res, f_exp, phi,
                       open_input(folder, "modal_id"), measured)
    return _write_twin(params, folder, res, sweep, f_exp, phi_all, measured, [1, 2, 3],
                       m.point.values, YOUNGS_MODULUS, SHEAR_MODULUS, DENSITY, record=record,
                       estimate=_estimate_name(m), attrs={"cross_frame_factor": cf.factor,
                              "cross_frame_neighbour_hz": cf.measured_hz,
                              "cross_frame_initial_hz": cf.initial_hz,
                              "cross_frame_mac": cf.mac, "cross_frame_note": cf.note})


def _cross_frames(model, sensors, res, f_exp, phi, modal_id, measured):
    """The localisation twin's fourth factor (:func:`trussnb.method.cross_frames.
    tune_cross_frames`) on V2's neighbour among the other modes stage 05 found; factor 1
    (and the note says why) without them."""
    from trussnb.method.cross_frames import CrossFrameTuning, tune_after_eq13

    if "other_frequency" not in modal_id or not modal_id.sizes.get("other", 0):
        return CrossFrameTuning(1.0, np.nan, np.nan, np.nan, np.nan,
                                "stage 05 found no other mode in the record: the cross "
                                "frames keep their nominal stiffness")
    return tune_after_eq13(model, sensors, res, f_exp, phi, modal_id.other_frequency.values,
                           modal_id.other_shape.values[:, measured])


def _at_measured(shapes: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """(mode, measured point) values spread to (mode, point), NaN where not measured."""
    out = np.full((shapes.shape[0], len(measured)), np.nan)
    out[:, measured] = shapes
    return out


def paired_modes(m: xr.Dataset, min_mac: float) -> np.ndarray:
    """Indices of a user case's found modes that enter Eq. 13: those paired with a
    structure FE mode (``fe_mode``, stage 05) at MAC ≥ ``min_mac``, one per FE mode
    (the higher MAC where two found modes pair with the same one), by frequency.

    Parameters
    ----------
    m : xarray.Dataset
        One record of stage 05's ``modal_id`` (``fe_mode``, ``mac_prior``, its
        frequencies: :func:`trussnb.io.conventions.modal_estimate`).
    min_mac : float
        The least MAC of a pair [1].

    Returns
    -------
    ndarray of int
        The found modes' indices, in their order (empty without ``fe_mode``).
    """
    if "fe_mode" not in m:
        return np.zeros(0, int)
    fe, mp = m.fe_mode.values, m.mac_prior.values
    keep = {}
    for k in np.flatnonzero((fe > 0) & np.isfinite(mp) & (mp >= min_mac)
                            & np.isfinite(cv.modal_estimate(m).values)):
        if fe[k] not in keep or mp[k] > mp[keep[fe[k]]]:
            keep[fe[k]] = k
    return np.array(sorted(keep.values()), int)


def tune_user_twin(params, folder: str | Path | None = None, *, record: str = "whole"
                   ) -> xr.Dataset | None:
    """Stage 06 on a user case: Eq. 13's 251³ search on the user's ``structure.yaml``.

    The twin is the structure file's FE model (its E, G, ρ nominal); the
    experiment is every found mode that stage 05 paired with one of its FE modes
    at MAC ≥ ``twin.pair_min_mac``, with the vertical shape at the measurement
    points on the structure's nodes. The modes are followed along r = c/a from
    the paired FE modes (:func:`trussnb.method.twin.sweep_shear_ratio`'s
    ``start_shapes``), so any structure's modes — not only vertical bending
    ones — can be tuned on.

    A later visit (``case.baseline`` names its first, undamaged visit) is not
    tuned again: it reuses the baseline's twin, as Table 1's cases reuse the
    undamaged one, and records how its modes moved from the baseline's —
    each baseline twin mode matched to this visit's found mode of highest MAC
    (at least ``twin.pair_min_mac``), its frequency change [%] and that MAC.

    Parameters
    ----------
    params : Params
        The user case's parameters.
    folder : path, optional
        Its case folder (default: that of ``params``).
    record : str, optional
        The ``modal_id`` record tuned on.

    Returns
    -------
    xarray.Dataset or None
        Written as ``twin`` (as :func:`tune_twin`'s, plus ``fe_mode``; a later
        visit's with ``baseline_frequency``, ``frequency_change`` and
        ``mac_baseline``); None without a structure file (nothing to tune).

    Raises
    ------
    ValueError
        No found mode pairs with an FE mode well enough, or fewer than 3
        measurement points are on the structure's nodes.
    FileNotFoundError
        The baseline case has no twin yet (names the case to run first).
    """
    from trussnb.io.case import USER_FILES
    from trussnb.model.fe import modal_analysis
    from trussnb.model.structure_file import read_structure

    folder = folder_of(params, folder)
    min_mac = params.typed(TwinParams).pair_min_mac
    baseline = str(params["case.baseline"])
    base = baseline_folder(params, folder)
    if base is not None:
        if not case_file(base, "twin").exists():
            raise FileNotFoundError(
                f"{case_file(base, 'twin')} is missing: run the batch on the baseline case "
                f"{baseline!r} first (python -m trussnb batch --world user --cases {baseline}); "
                f"{params.case!r} reuses its twin")
        return _visit_against_baseline(params, folder, base, record, min_mac)
    path = folder / USER_FILES["structure"]
    if not path.exists():
        return None
    st = read_structure(path)
    m = open_input(folder, "modal_id").sel(record=record)
    use = paired_modes(m, min_mac)
    if not len(use):
        raise ValueError(f"{params.case}: no found mode pairs with an FE mode of {path} at "
                         f"MAC >= {min_mac} (MACs {np.round(m.mac_prior.values, 2).tolist()}); "
                         f"Eq. 13 has nothing to tune on (lower twin.pair_min_mac, or check "
                         f"the points' nodes)")
    nodes = np.asarray(m.node.values if "node" in m.coords else
                       open_input(folder, "displacement").node.values, int)
    phi_all = m.shape.values[use]
    on = (nodes >= 1) & (nodes <= len(st.xyz)) & np.isfinite(phi_all).all(axis=0)
    if on.sum() < 3:
        raise ValueError(f"{params.case}: {int(on.sum())} measurement points are on nodes of "
                         f"{path} with a shape; Eq. 13's MAC needs at least 3")
    model = st.fe_model()
    n_fe = min(40, int((~st.fixed).sum()))
    fe = modal_analysis(model, n_modes=n_fe, E=st.E, G=st.G, density=st.density)
    fe_mode = m.fe_mode.values[use].astype(int)
    start = fe.shape.sel(dof="uz").values[fe_mode - 1][:, nodes[on] - 1]
    start = start / np.linalg.norm(start, axis=1, keepdims=True)
    sweep = sweep_shear_ratio(model, nodes[on], E=st.E, G=st.G, density=st.density,
                              start_shapes=start, n_modes=n_fe)
    f_exp, phi = cv.modal_estimate(m).values[use], phi_all[:, on]
    res = exhaustive_search(sweep, f_exp, phi)
    return _write_twin(params, folder, res, sweep, f_exp, phi_all, on,
                       m.mode.values[use], m.point.values, st.E, st.G, st.density,
                       record=record, estimate=_estimate_name(m),
                       extra={"fe_mode": ("mode", fe_mode, cv.attrs(
                           "1", "the structure FE mode each found mode is paired with"))},
                       attrs={"structure": str(path.name), "tuned_on": params.case})


def _estimate_name(m: xr.Dataset) -> str:
    """How a ``modal_id``'s frequencies were estimated, in the twin's descriptions."""
    return ("SSI where found, else EFDD" if "frequency_estimate" in m.variables else "EFDD")


def _write_twin(params, folder, res, sweep, f_exp, phi_all, measured, modes, points, E, G,
                rho, *, record, estimate, extra=None, attrs=None) -> xr.Dataset:
    tolerance = params.typed(TwinParams).tolerance
    phi = phi_all[:, measured]
    f0, s0 = sweep.frequencies(1.0), sweep.mode_shapes(1.0)
    near = res.J_grid_min_per_c <= res.J + tolerance * abs(res.J) + 1e-12
    a, b, c = res.ties[0]
    k = len(f_exp)
    ds = xr.Dataset(
        {"experiment_frequency": ("mode", f_exp, cv.attrs("Hz", f"identified (camera, "
                                                            f"{estimate})")),
         "initial_frequency": ("mode", f0, cv.attrs("Hz", "untuned twin")),
         "tuned_frequency": ("mode", res.frequencies, cv.attrs("Hz", "tuned twin")),
         "initial_mac": ("mode", [mac(s0[j], phi[j]) for j in range(k)],
                         cv.attrs("1", "MAC untuned twin vs experiment")),
         "tuned_mac": ("mode", [mac(res.shapes[j], phi[j]) for j in range(k)],
                       cv.attrs("1", "MAC tuned twin vs experiment")),
         "experiment_shape": (("mode", "point"), phi_all,
                              cv.attrs("1", "identified sensor vertical shape (NaN: lost)")),
         "tuned_shape": (("mode", "point"), _at_measured(res.shapes, measured),
                         cv.attrs("1", "tuned twin's sensor vertical shape (at the "
                                  "sensors measured)")),
         "ties": (("tie", "factor"), res.ties, cv.attrs("1", "grid points sharing the optimum")),
         "J_min_per_G": ("G_factor", res.J_grid_min_per_c,
                         cv.attrs("1", "min over E, rho of Eq. 13 at each G factor")),
         **(extra or {})},
        coords={"mode": ("mode", np.asarray(modes), cv.attrs("1", "mode")),
                "point": ("point", points, cv.attrs("1", "sensor")),
                "factor": ("factor", ["E", "rho", "G"], cv.attrs("1", "scaled property")),
                "G_factor": ("G_factor", GRID, cv.attrs("1", "G factor on the grid"))},
        attrs={"J_optimum": res.J, "E_over_rho_factor": res.ratio_E_rho,
               "G_over_E_factor": res.ratio_G_E, "n_ties": len(res.ties),
               "G_range_within_tolerance": [float(GRID[near].min()), float(GRID[near].max())],
               "tolerance": tolerance, "record": record,
               "tuned_E_Pa": float(a * E), "tuned_G_Pa": float(c * G),
               "tuned_rho": float(b * rho), "nominal_E_Pa": float(E), "nominal_G_Pa": float(G),
               "nominal_rho": float(rho), **(attrs or {})})
    cv.write_dataset(ds, case_file(folder, "twin"), settings=params.to_dict())
    return ds


def _visit_against_baseline(params, folder: Path, base: Path, record: str, min_mac: float
                            ) -> xr.Dataset:
    """A later visit: the baseline's twin, and this visit's found modes against it."""
    from trussnb.io.conventions import open_dataset

    twin = open_dataset(case_file(base, "twin"))
    m = open_input(folder, "modal_id").sel(record=record)
    if list(m.point.values) != list(twin.point.values):
        raise ValueError(f"{params.case}: its measurement points {list(m.point.values)} are "
                         f"not its baseline {params['case.baseline']!r}'s "
                         f"{list(twin.point.values)}; a later visit measures the same points")
    base_phi = twin.experiment_shape.values
    match = np.full(twin.sizes["mode"], -1)
    macs = np.full(twin.sizes["mode"], np.nan)
    for j in range(twin.sizes["mode"]):
        ok = np.isfinite(base_phi[j])
        cand = [mac(base_phi[j][ok & np.isfinite(s)], s[ok & np.isfinite(s)])
                if (ok & np.isfinite(s)).sum() >= 3 else 0.0 for s in m.shape.values]
        if cand and max(cand) >= min_mac:
            match[j], macs[j] = int(np.argmax(cand)), max(cand)
    f_now = np.where(match >= 0, cv.modal_estimate(m).values[np.maximum(match, 0)], np.nan)
    f_base = twin.experiment_frequency.values
    ds = twin.assign(
        baseline_frequency=("mode", f_base, cv.attrs("Hz", "the baseline visit's (EFDD)")),
        experiment_frequency=("mode", f_now, cv.attrs("Hz", "this visit's matched found mode "
                                                      f"({_estimate_name(m)}; NaN: none "
                                                      "matched)")),
        frequency_change=("mode", 100.0 * (f_now / f_base - 1.0),
                          cv.attrs("%", "this visit against the baseline")),
        mac_baseline=("mode", macs, cv.attrs("1", "MAC of this visit's mode with the "
                                             "baseline's")),
        found_mode=("mode", np.where(match >= 0, m.mode.values[np.maximum(match, 0)], 0),
                    cv.attrs("1", "this visit's found mode (0: none)")))
    ds = ds.drop_vars(["initial_mac", "tuned_mac", "experiment_shape"])
    ds.attrs.update(baseline=params["case.baseline"], visit=params.case)
    cv.write_dataset(ds, case_file(folder, "twin"), settings=params.to_dict())
    return ds


def twin_table(twin: xr.Dataset):
    """Table 5 of a ``twin`` dataset: per mode the experiment's, the untuned and the tuned
    twin's frequencies [Hz] and MACs (a user case's: also its structure FE mode; a later
    visit's: its frequencies against its baseline's, the change [%] and that MAC).

    Parameters
    ----------
    twin : xarray.Dataset
        A ``twin`` dataset (stage 06).

    Returns
    -------
    pandas.DataFrame
        One row per mode.
    """
    import pandas as pd

    later = "frequency_change" in twin
    cols = {}
    if "fe_mode" in twin:
        cols["FE mode"] = twin.fe_mode.values
    if later:
        cols.update({"baseline [Hz]": twin.baseline_frequency.values,
                     "this visit [Hz]": twin.experiment_frequency.values,
                     "change [%]": twin.frequency_change.values,
                     "MAC with baseline": twin.mac_baseline.values,
                     "tuned twin [Hz]": twin.tuned_frequency.values})
    else:
        cols.update({"experiment [Hz]": twin.experiment_frequency.values,
                     "initial [Hz]": twin.initial_frequency.values,
                     "tuned [Hz]": twin.tuned_frequency.values,
                     "initial MAC": twin.initial_mac.values,
                     "tuned MAC": twin.tuned_mac.values})
    return pd.DataFrame(cols, index=pd.Index([f"mode {int(k)}" for k in twin.mode.values],
                                             name="mode"))
