"""Stage 02 (notebook ``02_ga_refinement``): GA refinement of the picked points (Eq. 5)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from trussnb.io.method_params import CalibrationParams
from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.method.calibration import dlt
from trussnb.method.refine import refine_points
from trussnb.stages.calibrate import calibration_variables, point_coords
from trussnb.stages.table import folder_of, open_input

__all__ = ["refine_case"]


def refine_case(params, folder: str | Path | None = None, *, progress: bool = True
                ) -> xr.Dataset:
    """Stage 02: GA refinement of the picked points (Eq. 5), then the DLT again.

    Parameters
    ----------
    params : trussnb.io.params.Params
        ``calibration.ga_*`` set the GA (bounds in px of a 1920-wide image,
        scaled to the video); ``Params.seed`` its seed.
    folder : path, optional
        The case folder (default: that of ``params``).
    progress : bool, optional
        Show the GA's progress bar.

    Returns
    -------
    xarray.Dataset
        Written as ``ga_refinement``: the refined points (point, axis) [px],
        the GA's best Eq. 5 value per generation [m], and the refined
        calibration (variables prefixed ``refined_``).
    """
    folder = folder_of(params, folder)
    c = open_input(folder, "calibration")
    pts = {"labels": list(c.point.values), "nodes": c.node.values, "role": list(c.role.values),
           "uv": c.picked_uv.values, "xyz": c.nominal_xyz.values}
    g = params.typed(CalibrationParams)
    scale = int(c.attrs["image_width"]) / 1920.0
    res = refine_points(pts["uv"], pts["xyz"], pop_size=g.ga_pop_size,
                        n_gen=g.ga_generations, crossover_prob=g.ga_crossover,
                        bound_px=g.ga_bound_px * scale, seed=params.seed,
                        labels=pts["labels"], progress=progress)
    cal = dlt(res.uv, pts["xyz"], check=False)
    ds = xr.Dataset(
        {"picked_uv": c.picked_uv, "nominal_xyz": c.nominal_xyz,
         "refined_uv": (("point", "axis"), res.uv, cv.attrs("px", "GA-refined pixel position")),
         "eq5_best": ("generation", res.history,
                      cv.attrs("m", "best Eq. 5 objective of the generation")),
         **calibration_variables(cal, pts, res.uv, "refined_"),
         **{k: c[k] for k in ("lens_K", "lens_coeffs") if k in c}},   # for stage 03
        coords={**point_coords(pts), "generation": ("generation",
                                                    np.arange(1, len(res.history) + 1),
                                                    cv.attrs("1", "GA generation"))},
        attrs={"case": params.case, "eq5_initial_m": res.initial, "eq5_final_m": res.final,
               "lens_source": c.attrs.get("lens_source", "none"),
               "image_width": c.attrs["image_width"], "image_height": c.attrs["image_height"]})
    cv.write_dataset(ds, case_file(folder, "ga_refinement"),
                     settings={**params.to_dict(), "ga": res.settings})
    return ds
