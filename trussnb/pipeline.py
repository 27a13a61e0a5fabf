"""The measurement stages as functions: what each notebook calls.

Each stage reads what a user would have (the video, the picked points with
their nominal coordinates, the previous stage's dataset) and writes its own
dataset to the case folder. None of them opens the truth.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from . import conventions as cv
from .calibration import Calibration, backprojection_error, dlt
from .paths import case_dir
from .pbgm import case_files, case_video as _video, read_points
from .refine import refine_points
from .video import VideoReader

__all__ = ["picked_point_set", "calibrate_case", "refine_case", "calibration_of",
           "tracking_settings", "track_case", "geometry_optimisation", "convert_case",
           "METHODS", "expansion_modes", "fe_prior", "identify_case", "tune_twin", "damaged_twin"]


def picked_point_set(folder: str | Path) -> dict:
    """All clicked points with nominal coordinates: the sensors S1–S16 and
    the calibration nodes that are not sensors (the far plane).

    A node clicked twice (as a sensor and as a calibration node) is used once,
    with its sensor click. Returns labels, node numbers, roles, uv (n, 2) and
    xyz (n, 3).
    """
    files = case_files(Path(folder))
    s_lab, s_uv, s_xyz = read_points(files["sensors"])
    c_lab, c_uv, c_xyz = read_points(files["picked"])
    s_nodes = _nodes(files["sensors"])
    c_nodes = _nodes(files["picked"])
    keep = [k for k, n in enumerate(c_nodes) if n not in set(s_nodes)]
    return {"labels": s_lab + [c_lab[k] for k in keep],
            "nodes": np.r_[s_nodes, np.asarray(c_nodes)[keep]].astype(int),
            "role": ["sensor"] * len(s_lab) + ["calibration"] * len(keep),
            "uv": np.r_[s_uv, c_uv[keep]], "xyz": np.r_[s_xyz, c_xyz[keep]]}


def _nodes(path: Path) -> list[int]:
    import csv

    with open(path, newline="") as fh:
        return [int(r["node"]) for r in csv.DictReader(fh)]


def _calibration_dataset(cal: Calibration, pts: dict, uv: np.ndarray, prefix: str
                         ) -> dict:
    w = cal.projective_depth(pts["xyz"])
    return {
        f"{prefix}projection_matrix": (("row", "col"), cal.projection_matrix,
                                       cv.attrs("px or 1", "projection matrix Proj (Eq. 3)")),
        f"{prefix}S_inv": (("row4", "col"), cal.S_inv,
                           cv.attrs("m or 1/px", "inverse projection matrix S^-1 (Eq. 4)")),
        f"{prefix}projective_depth": ("point", w, cv.attrs("m", "projective depth w")),
        f"{prefix}reprojection_error": ("point", cal.reprojection_error(uv, pts["xyz"]),
                                        cv.attrs("px", "reprojection error")),
        f"{prefix}backprojection_error": ("point", backprojection_error(uv, pts["xyz"], cal),
                                          cv.attrs("m", "inverse-projection error (Eq. 5)")),
    }


def _coords(pts: dict) -> dict:
    return {"point": ("point", pts["labels"], cv.attrs("1", "picked point")),
            "node": ("point", pts["nodes"], cv.attrs("1", "node number")),
            "role": ("point", pts["role"], cv.attrs("1", "sensor or calibration point")),
            "axis": ("axis", ["u", "v"], cv.attrs("1", "pixel axis (u column, v row)")),
            "component": ("component", ["X", "Y", "Z"], cv.attrs("1", "physical axis"))}


def calibrate_case(params, folder: str | Path | None = None) -> xr.Dataset:
    """Stage 01: DLT calibration from the picked points (Eq. 2–4).

    Writes ``calibration.nc``: picked uv, nominal xyz, the projection matrix,
    S⁻¹, each point's projective depth and its residuals in px and m.
    """
    folder = Path(folder) if folder is not None else case_dir(params.case, params.profile)
    pts = picked_point_set(folder)
    with VideoReader(_video(folder, params)) as v:
        size = (v.width, v.height)
    cal = dlt(pts["uv"], pts["xyz"], labels=pts["labels"], image_size=size)
    ds = xr.Dataset(
        {"picked_uv": (("point", "axis"), pts["uv"], cv.attrs("px", "picked pixel position")),
         "nominal_xyz": (("point", "component"), pts["xyz"],
                         cv.attrs("m", "nominal physical coordinates")),
         **_calibration_dataset(cal, pts, pts["uv"], "")},
        coords=_coords(pts), attrs={"case": params.case, "image_width": size[0],
                                    "image_height": size[1]})
    cv.write_dataset(ds, folder / "calibration.nc", settings=params.to_dict())
    return ds


def calibration_of(ds: xr.Dataset, prefix: str = "") -> Calibration:
    """The :class:`Calibration` stored in a stage dataset."""
    return Calibration(ds[f"{prefix}projection_matrix"].values)


def refine_case(params, folder: str | Path | None = None, *, progress: bool = True
                ) -> xr.Dataset:
    """Stage 02: GA refinement of the picked points (Eq. 5), then the DLT again.

    Reads ``calibration.nc``; writes ``ga_refinement.nc`` with the refined
    points, the GA's best Eq. 5 value per generation, and the refined
    calibration (variables prefixed ``refined_``).
    """
    folder = Path(folder) if folder is not None else case_dir(params.case, params.profile)
    c = cv.read_dataset(folder / "calibration.nc")
    pts = {"labels": list(c.point.values), "nodes": c.node.values, "role": list(c.role.values),
           "uv": c.picked_uv.values, "xyz": c.nominal_xyz.values}
    g = params.section("calibration")
    scale = int(c.attrs["image_width"]) / 1920.0
    res = refine_points(pts["uv"], pts["xyz"], pop_size=g["ga_pop_size"],
                        n_gen=g["ga_generations"], crossover_prob=g["ga_crossover"],
                        bound_px=g["ga_bound_px"] * scale, seed=params["case.seed"],
                        labels=pts["labels"], progress=progress)
    cal = dlt(res.uv, pts["xyz"], check=False)
    ds = xr.Dataset(
        {"picked_uv": c.picked_uv, "nominal_xyz": c.nominal_xyz,
         "refined_uv": (("point", "axis"), res.uv, cv.attrs("px", "GA-refined pixel position")),
         "eq5_best": ("generation", res.history,
                      cv.attrs("m", "best Eq. 5 objective of the generation")),
         **_calibration_dataset(cal, pts, res.uv, "refined_")},
        coords={**_coords(pts), "generation": ("generation", np.arange(1, len(res.history) + 1),
                                               cv.attrs("1", "GA generation"))},
        attrs={"case": params.case, "eq5_initial_m": res.initial, "eq5_final_m": res.final,
               "image_width": c.attrs["image_width"], "image_height": c.attrs["image_height"]})
    cv.write_dataset(ds, folder / "ga_refinement.nc",
                     settings={**params.to_dict(), "ga": res.settings})
    return ds


def tracking_settings(params, width: int, **overrides) -> "TrackingSettings":
    """Tracking settings of ``params`` scaled to a video ``width`` px wide."""
    from .tracking import TrackingSettings

    t = params.section("tracking")
    k = width / 1920.0
    odd = lambda x: max(5, int(round(x * k)) | 1)  # noqa: E731
    kw = dict(roi_size=odd(t["roi_size_px"]), detector=t["detector"],
              max_features=t["max_features"], quality_level=t["quality_level"],
              min_distance=max(1.0, t["min_distance_px"] * k), win_size=odd(t["win_size_px"]),
              levels=t["levels"], fb_max_px=t["fb_max_px"], rmse_filter=t["rmse_filter"],
              rmse_two_sided=t["rmse_two_sided"], svd_filter=t["svd_filter"],
              svd_min=t["svd_min"])
    kw.update(overrides)
    return TrackingSettings(**kw)


def track_case(params, folder: str | Path | None = None, *, progress: bool = True,
               points: str = "refined", name: str = "tracking.nc", **overrides) -> xr.Dataset:
    """Stage 03: track the sensors' ROIs through the case's video.

    points : "refined" (GA-refined sensor points, the paper's method) or
        "picked" (the raw clicks, for comparison).
    overrides : TrackingSettings fields (e.g. ``rmse_filter=False``).
    Writes ``name`` in the case folder.
    """
    from dataclasses import asdict

    from .tracking import track_video

    folder = Path(folder) if folder is not None else case_dir(params.case, params.profile)
    ref = cv.read_dataset(folder / "ga_refinement.nc")
    sensor = ref.role.values == "sensor"
    uv = ref[f"{points}_uv"].values[sensor]
    labels = [str(x) for x in ref.point.values[sensor]]
    settings = tracking_settings(params, int(ref.attrs["image_width"]), **overrides)
    ds = track_video(_video(folder, params), uv, labels, settings=settings, progress=progress)
    ds = ds.assign_coords(node=("point", ref.node.values[sensor],
                                cv.attrs("1", "node number")))
    if params["tracking.rotation_correction"]:
        from .tracking import apply_rotation_factor

        ds = apply_rotation_factor(ds, [(f"S{k}", f"S{k + 8}") for k in range(1, 9)])
    ds.attrs["points"] = points
    cv.write_dataset(ds, folder / name, settings={**params.to_dict(),
                                                  "tracking_effective": asdict(settings),
                                                  "points": points})
    return ds


# ----- stage 04: pixels to metres ---------------------------------------------
def _stage_inputs(folder: Path, tracking_name: str = "tracking.nc") -> dict:
    g = cv.read_dataset(folder / "ga_refinement.nc")
    tr = cv.read_dataset(folder / tracking_name)
    sensor = g.role.values == "sensor"
    return {"cal_uv": g.refined_uv.values, "cal_xyz": g.nominal_xyz.values,
            "cal_nodes": g.node.values, "near": g.nominal_xyz.values[:, 1] == 0.0,
            "xyz0": g.nominal_xyz.values[sensor], "uv0": tr.reference_uv.values,
            "d_px": tr.displacement_px.values, "time": tr.time.values,
            "nodes": tr.node.values, "points": tr.point.values,
            "picked_uv": g.picked_uv.values}


def _reference(folder: Path, nodes: np.ndarray, n_time: int) -> np.ndarray:
    """The undamaged case's measured displacements (time, node, 3) [m] of ``nodes``,
    in that order (matched by node number, not by position)."""
    ref = cv.read_dataset(case_files(folder)["reference"])
    if ref.sizes["time"] != n_time:
        raise ValueError(f"the reference has {ref.sizes['time']} samples but the video "
                         f"{n_time} frames")
    return ref.displacement.sel(sensor_node=np.asarray(nodes)).values


def _tr(inp: dict, uv_key: str = "cal_uv"):
    from .conversion import homography_tr
    from .structure import BAY_LENGTH, CAPTURED_STATIONS

    near = inp["near"]
    span = (CAPTURED_STATIONS[-1] - CAPTURED_STATIONS[0]) * BAY_LENGTH
    return homography_tr(inp[uv_key][near], inp["cal_xyz"][near][:, [0, 2]], span)


def geometry_optimisation(params, folder: str | Path | None = None, *,
                          progress: bool = True) -> xr.Dataset:
    """Stage 04a, on the undamaged case: Eq. 10's GA and OPTTR's correction.

    Uses only what the paper had: the video's measurements and the
    undamaged case's measured sensor displacements. Writes
    ``geometry_optimisation.nc`` (Table 2, Fig. 6b, Fig. 6c).
    """
    from .conversion import (depth_interpolated_calibration, error_std, inv_displacement,
                             optimise_inverse_projection, opttr_factor, tr_displacement)

    if params["damage.member"] != 0:
        raise ValueError("the geometry optimisation runs on the undamaged case (the one "
                         "with measured displacements)")
    folder = Path(folder) if folder is not None else case_dir(params.case, params.profile)
    inp = _stage_inputs(folder)
    ref = _reference(folder, inp["nodes"], len(inp["time"]))
    g = params.section("conversion")
    opt = optimise_inverse_projection(inp["cal_uv"], inp["cal_xyz"], inp["cal_nodes"],
                                      inp["uv0"], inp["xyz0"], inp["d_px"], ref,
                                      pop_size=g["ga_pop_size"], n_gen=g["ga_generations"],
                                      n_int_max=g["n_int_max"], seed=params["case.seed"],
                                      progress=progress)
    plain = dlt(inp["cal_uv"], inp["cal_xyz"], check=False)
    before = inv_displacement(plain, inp["uv0"], inp["xyz0"], inp["d_px"])
    cal = depth_interpolated_calibration(inp["cal_uv"], inp["cal_xyz"], inp["cal_nodes"],
                                         scale=opt.scale, n_int=opt.n_int)
    after = inv_displacement(cal, inp["uv0"], inp["xyz0"] * np.asarray(opt.scale), inp["d_px"])
    e0, per0 = error_std(before, ref)
    e1, per1 = error_std(after, ref)
    H, factor = _tr(inp)
    c_me = opttr_factor(tr_displacement(H, factor, inp["uv0"], inp["d_px"]), ref)
    if not (folder / "tracking_ha_picked.nc").exists():
        raise FileNotFoundError(f"{folder / 'tracking_ha_picked.nc'} is missing: run stage 03's "
                                f"Harris tracking of the picked points (notebook 03 does)")
    ha = _stage_inputs(folder, "tracking_ha_picked.nc")
    Hh, fh = _tr(ha, "picked_uv")
    c_ha = opttr_factor(tr_displacement(Hh, fh, ha["uv0"], ha["d_px"]), ref)
    # the modal expansion (beyond the paper): per-axis factors on the same reference
    from .expansion import fit_expansion_factors, nominal_mode_shapes

    n_mx = expansion_modes(params, 1.0 / float(np.median(np.diff(inp["time"]))))
    phi = nominal_mode_shapes(inp["nodes"], n_mx)[0]
    c_mx = fit_expansion_factors(plain, inp["uv0"], inp["xyz0"], inp["d_px"], phi, ref)
    from .structure import BAY_HEIGHT, BAY_LENGTH, BAY_WIDTH
    nominal = np.array([BAY_LENGTH, BAY_WIDTH, BAY_HEIGHT])
    ds = xr.Dataset(
        {"scale_factor": ("direction", np.asarray(opt.scale),
                          cv.attrs("1", "optimised scale factor l (Eq. 10)")),
         "bay_initial": ("direction", nominal, cv.attrs("m", "nominal bay dimension")),
         "bay_optimised": ("direction", nominal * np.asarray(opt.scale),
                           cv.attrs("m", "optimised bay dimension")),
         "n_int": ((), opt.n_int, cv.attrs("1", "depth-interpolation points (Eq. 11)")),
         "eq10_best": ("generation", opt.history, cv.attrs("m", "best Eq. 10 per generation")),
         "error_initial": ((), e0, cv.attrs("m", "error std, INV before optimisation")),
         "error_optimised": ((), e1, cv.attrs("m", "error std, optimised INV")),
         "node_error_initial": (("point", "component"), per0,
                                cv.attrs("m", "per-node error std before (Fig. 6c)")),
         "node_error_optimised": (("point", "component"), per1,
                                  cv.attrs("m", "per-node error std after (Fig. 6c)")),
         "opttr_correction_me": ((), c_me, cv.attrs("1", "OPTTR correction, ME tracks")),
         "opttr_correction_ha": ((), c_ha, cv.attrs("1", "OPTTR correction, HA tracks")),
         "expansion_factor": ("component3", c_mx,
                              cv.attrs("1", "modal-expansion factor per axis (OPTME_MX)")),
         "expansion_n_modes": ((), n_mx, cv.attrs("1", "nominal modes of the expansion"))},
        coords={"direction": ("direction", ["longitudinal", "lateral", "vertical"],
                              cv.attrs("1", "bay direction")),
                "generation": ("generation", np.arange(1, len(opt.history) + 1),
                               cv.attrs("1", "GA generation")),
                "point": ("point", inp["points"], cv.attrs("1", "sensor")),
                "component": ("component", ["x", "z"], cv.attrs("1", "component")),
                "component3": ("component3", ["x", "y", "z"], cv.attrs("1", "component"))},
        attrs={"eq10_initial_m": opt.initial, "eq10_final_m": opt.final})
    cv.write_dataset(ds, folder / "geometry_optimisation.nc",
                     settings={**params.to_dict(), "ga": opt.settings})
    return ds


#: The paper's six (Table 3), then OPTME_MX: trussnb's modal expansion (beyond the paper).
METHODS = ("tutorial_HA_TR", "OPTME_TR", "OPTME_INV", "HA_OPTTR", "OPTME_OPTTR", "proposed",
           "OPTME_MX")


def expansion_modes(params, fs: float) -> int:
    """K of the modal expansion: ``conversion.expansion_modes``, or with 0 the
    nominal FE modes below the Nyquist frequency fs/2 (a mode above it
    aliases; measured on the full profile, K = 11 at 120 fps, is also the
    best K found on the undamaged reference)."""
    k = int(params["conversion.expansion_modes"])
    if k:
        return k
    from .expansion import nominal_mode_shapes

    _, f = nominal_mode_shapes(np.array([1]), 32)
    return max(1, int(np.sum(f < fs / 2)))


def convert_case(params, optimum: xr.Dataset, folder: str | Path | None = None
                 ) -> xr.Dataset:
    """Stage 04b: the sensors' displacements in metres by every Table 3 method.

    ``optimum`` is the undamaged case's ``geometry_optimisation.nc``, applied
    unchanged. Writes ``displacement.nc``: ``displacement`` (method, time,
    point, component) [m].
    """
    from .conversion import depth_interpolated_calibration, inv_displacement, tr_displacement

    folder = Path(folder) if folder is not None else case_dir(params.case, params.profile)
    me = _stage_inputs(folder)
    ha = _stage_inputs(folder, "tracking_ha_picked.nc")
    H, f = _tr(me)
    Hh, fh = _tr(ha, "picked_uv")
    scale = optimum.scale_factor.values
    cal = depth_interpolated_calibration(me["cal_uv"], me["cal_xyz"], me["cal_nodes"],
                                         scale=scale, n_int=int(optimum.n_int))
    plain = dlt(me["cal_uv"], me["cal_xyz"], check=False)
    tr_me = tr_displacement(H, f, me["uv0"], me["d_px"])
    tr_ha = tr_displacement(Hh, fh, ha["uv0"], ha["d_px"])
    est = {"tutorial_HA_TR": tr_ha, "OPTME_TR": tr_me,
           "OPTME_INV": inv_displacement(plain, me["uv0"], me["xyz0"], me["d_px"]),
           "HA_OPTTR": float(optimum.opttr_correction_ha) * tr_ha,
           "OPTME_OPTTR": float(optimum.opttr_correction_me) * tr_me,
           "proposed": inv_displacement(cal, me["uv0"], me["xyz0"] * scale, me["d_px"])}
    if "expansion_factor" not in optimum:
        raise ValueError("the geometry optimum has no modal-expansion factors (made before "
                         "OPTME_MX existed): rerun notebook 04 on the undamaged case")
    from .expansion import expansion_displacement, nominal_mode_shapes

    phi = nominal_mode_shapes(me["nodes"], int(optimum.expansion_n_modes))[0]
    est["OPTME_MX"] = expansion_displacement(plain, me["uv0"], me["xyz0"], me["d_px"], phi,
                                             factors=optimum.expansion_factor.values)
    ds = xr.Dataset(
        {"displacement": (("conversion", "time", "point", "component"),
                          np.stack([est[m] for m in METHODS]),
                          cv.attrs("m", "sensor displacement from the video"))},
        coords={"conversion": ("conversion", list(METHODS),
                               cv.attrs("1", "Table 3 method (pixels to metres)")),
                "time": ("time", me["time"], cv.attrs("s", "time")),
                "point": ("point", me["points"], cv.attrs("1", "sensor")),
                "node": ("point", me["nodes"], cv.attrs("1", "node number")),
                "component": ("component", ["x", "y", "z"], cv.attrs("1", "component"))},
        attrs={"case": params.case})
    cv.write_dataset(ds, folder / "displacement.nc", settings=params.to_dict())
    return ds


# ----- stage 05: modal identification ----------------------------------------
def fe_prior(fs: float = 120.0, n_modes: int = 3, *, components=("z",)):
    """Bands and shapes of the first vertical modes from the *nominal* FE model
    (what a user knows before measuring): ±15 % bands (capped below 0.499 fs,
    the Nyquist frequency of a record sampled at ``fs``) and the vertical
    modes' shapes at the 16 sensors, the ``components`` ("z", "x") stacked
    in that order (16 entries each), unit norm.

    Returns
    -------
    frequencies (n_modes,) [Hz], bands [(lo, hi), …] [Hz], shapes [(16·n_comp,), …]
    """
    from .fe import FEModel, modal_analysis
    from .structure import build_truss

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


def identify_case(params, folder: str | Path | None = None, *, conversion: str = "proposed",
                  n_samples=(1200, None), nperseg: int = 512, method: str = "robust",
                  components=("z",), write: bool = True) -> xr.Dataset:
    """Stage 05: FDD + EFDD of the sensors' displacement (one conversion method's).

    Runs on the first 1200 samples (the paper's Table 4) and on the whole
    record, with :func:`trussnb.modal_id.identify_modes` (``method``
    "robust": MAC-tracked, gated picking against the nominal FE prior and a
    bias-corrected EFDD on the FSDD spectrum; "classic": the first
    implementation). ``components`` are the displacement components used
    (default the vertical "z"; ("z", "x") adds the in-plane longitudinal
    one); the stored ``shape`` is always the vertical part at the 16
    sensors, unit norm. Writes ``modal_id.nc`` unless ``write=False``.
    """
    from .modal_id import identify_modes

    folder = Path(folder) if folder is not None else case_dir(params.case, params.profile)
    disp = cv.read_dataset(folder / "displacement.nc")
    if conversion not in disp.conversion.values:
        raise ValueError(f"no conversion {conversion!r} in {folder / 'displacement.nc'}; "
                         f"it has {list(disp.conversion.values)}")
    components = tuple(components)
    if "z" not in components:
        raise ValueError(f"components must include the vertical 'z', got {components}")
    ys = [disp.displacement.sel(conversion=conversion, component=c).values for c in components]
    fs = 1.0 / float(disp.time.values[1] - disp.time.values[0])
    _, bands, shapes = fe_prior(fs, components=components)
    n_pt = ys[0].shape[1]
    keep = np.all([np.isfinite(y).all(0) for y in ys], axis=0)   # sensors measured throughout
    n_keep = int(keep.sum())
    if n_keep < 3:
        raise ValueError(f"{params.case}: only {n_keep} sensors have a measurement")
    keep_ch = np.tile(keep, len(components))
    refs = [s[keep_ch] / np.linalg.norm(s[keep_ch]) for s in shapes]
    y_all = np.concatenate([y[:, keep] for y in ys], axis=1)
    iz = components.index("z") * n_keep
    labels = ["whole" if n is None or n >= len(y_all) else f"first_{n}" for n in n_samples]
    if len(set(labels)) != len(labels):
        raise ValueError(f"records {n_samples} are not distinct for {len(y_all)} samples")
    rec = []
    for n in n_samples:
        y = y_all[:n]
        rec.append(identify_modes(y, fs, bands, nperseg=min(nperseg, len(y)),
                                  reference_shapes=refs, method=method))

    def vertical(shape):
        out = np.full(n_pt, np.nan)
        z = shape[iz:iz + n_keep]
        out[keep] = z / np.linalg.norm(z)
        return out
    lengths = [len(y_all) if n is None else min(n, len(y_all)) for n in n_samples]
    dims = ("record", "mode")
    ds = xr.Dataset(
        {"frequency_fdd": (dims, [[e.frequency_fdd for e in r] for r in rec],
                           cv.attrs("Hz", "FDD peak frequency")),
         "frequency_efdd": (dims, [[e.frequency_efdd for e in r] for r in rec],
                            cv.attrs("Hz", "EFDD natural frequency")),
         "damping_efdd": (dims, [[e.damping_efdd for e in r] for r in rec],
                          cv.attrs("1", "EFDD damping ratio")),
         "mac_prior": (dims, [[e.mac_reference for e in r] for r in rec],
                       cv.attrs("1", "MAC of the picked shape with the nominal FE prior")),
         "singular_index": (dims, [[e.singular_index for e in r] for r in rec],
                            cv.attrs("1", "singular vector picked (0: the first)")),
         "shape": (("record", "mode", "point"), [[vertical(e.shape) for e in r] for r in rec],
                   cv.attrs("1", "vertical mode shape at the sensors (unit norm)"))},
        coords={"record": ("record", labels, cv.attrs("1", "samples analysed")),
                "n_samples": ("record", lengths, cv.attrs("1", "samples in the record")),
                "mode": ("mode", [1, 2, 3], cv.attrs("1", "vertical mode")),
                "point": ("point", disp.point.values, cv.attrs("1", "sensor"))},
        attrs={"conversion": conversion, "nperseg": nperseg, "fs": fs, "method": method,
               "components": ",".join(components)})
    if write:
        cv.write_dataset(ds, folder / "modal_id.nc", settings=params.to_dict())
    return ds


# ----- stage 06: digital twin -------------------------------------------------
def tune_twin(params, folder: str | Path | None = None, *, record: str = "whole",
              tolerance: float = 0.01) -> xr.Dataset:
    """Stage 06 on the undamaged case: the 251³ search of Eq. 13 (Table 5).

    The twin is the nominal FE model; the 'experiment' is the camera's
    identified frequencies (EFDD) and sensor shapes of ``record``. Reports
    the tie set of the optimum and, for J within ``tolerance`` (relative) of
    it, the range of the G factor. Writes ``twin.nc``.
    """
    from .fe import FEModel
    from .structure import build_truss
    from .twin import GRID, exhaustive_search, sweep_shear_ratio

    folder = Path(folder) if folder is not None else case_dir(params.case, params.profile)
    m = cv.read_dataset(folder / "modal_id.nc").sel(record=record)
    f_exp, phi = m.frequency_efdd.values, m.shape.values
    if not np.isfinite(phi).all():
        raise ValueError("the undamaged case has sensors without a measurement; the twin "
                         "needs all 16 identified shape entries")
    truss = build_truss()
    model = FEModel.from_truss(truss)
    sweep = sweep_shear_ratio(model, truss.sensor_nodes)
    res = exhaustive_search(sweep, f_exp, phi)
    f0, s0 = sweep.frequencies(1.0), sweep.mode_shapes(1.0)
    from .modal_id import mac

    near = res.J_grid_min_per_c <= res.J * (1 + tolerance)
    a, b, c = res.ties[0]
    from .structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS
    ds = xr.Dataset(
        {"experiment_frequency": ("mode", f_exp, cv.attrs("Hz", "identified (camera, EFDD)")),
         "initial_frequency": ("mode", f0, cv.attrs("Hz", "untuned twin")),
         "tuned_frequency": ("mode", res.frequencies, cv.attrs("Hz", "tuned twin")),
         "initial_mac": ("mode", [mac(s0[k], phi[k]) for k in range(3)],
                         cv.attrs("1", "MAC untuned twin vs experiment")),
         "tuned_mac": ("mode", [mac(res.shapes[k], phi[k]) for k in range(3)],
                       cv.attrs("1", "MAC tuned twin vs experiment")),
         "experiment_shape": (("mode", "point"), phi,
                              cv.attrs("1", "identified sensor vertical shape")),
         "tuned_shape": (("mode", "point"), res.shapes,
                         cv.attrs("1", "tuned twin's sensor vertical shape")),
         "ties": (("tie", "factor"), res.ties, cv.attrs("1", "grid points sharing the optimum")),
         "J_min_per_G": ("G_factor", res.J_grid_min_per_c,
                         cv.attrs("1", "min over E, rho of Eq. 13 at each G factor"))},
        coords={"mode": ("mode", [1, 2, 3], cv.attrs("1", "vertical mode")),
                "point": ("point", m.point.values, cv.attrs("1", "sensor")),
                "factor": ("factor", ["E", "rho", "G"], cv.attrs("1", "scaled property")),
                "G_factor": ("G_factor", GRID, cv.attrs("1", "G factor on the grid"))},
        attrs={"J_optimum": res.J, "E_over_rho_factor": res.ratio_E_rho,
               "G_over_E_factor": res.ratio_G_E, "n_ties": len(res.ties),
               "G_range_within_tolerance": [float(GRID[near].min()), float(GRID[near].max())],
               "tolerance": tolerance, "record": record,
               "tuned_E_Pa": float(a * YOUNGS_MODULUS), "tuned_G_Pa": float(c * SHEAR_MODULUS),
               "tuned_rho": float(b * DENSITY)})
    cv.write_dataset(ds, folder / "twin.nc", settings=params.to_dict())
    return ds


def damaged_twin(params, twin: xr.Dataset) -> xr.Dataset:
    """The tuned twin (one point of the tie set) with the case's Table 1 damage."""
    from .fe import FEModel
    from .structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS, build_truss
    from .twin import vertical_modes_at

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
