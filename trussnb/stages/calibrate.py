"""Stage 01 (notebook ``01_calibration``): DLT calibration from the picked points."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.io.case import case_file, read_points
from trussnb.io.video import VideoReader
from trussnb.method.calibration import Calibration, backprojection_error, dlt
from trussnb.stages.table import folder_of, stage_input, video_of

__all__ = ["picked_point_set", "calibrate_case", "calibration_of", "calibration_variables",
           "point_coords"]


def picked_point_set(folder: str | Path) -> dict:
    """All clicked points with nominal coordinates: the sensors S1–S16 and
    the calibration nodes that are not sensors (the far plane).

    A node clicked twice (as a sensor and as a calibration node) is used
    once, with its sensor click.

    Returns
    -------
    dict
        ``labels`` (n,), ``nodes`` (n,) int, ``role`` (n,) "sensor" or
        "calibration", ``uv`` (n, 2) [px], ``xyz`` (n, 3) [m].
    """
    need = ("label", "u", "v", "X", "Y", "Z", "node")
    s = read_points(stage_input(folder, "sensor_points"), require=need)
    c = read_points(stage_input(folder, "picked_points"), require=need)
    keep = [k for k, n in enumerate(c.nodes) if n not in set(s.nodes.tolist())]
    return {"labels": s.labels + [c.labels[k] for k in keep],
            "nodes": np.r_[s.nodes, c.nodes[keep]].astype(int),
            "role": ["sensor"] * len(s) + ["calibration"] * len(keep),
            "uv": np.r_[s.uv, c.uv[keep]], "xyz": np.r_[s.xyz, c.xyz[keep]]}


def calibration_variables(cal: Calibration, pts: dict, uv: np.ndarray, prefix: str) -> dict:
    """The data variables describing a calibration (Eq. 3–5), names prefixed."""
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


def point_coords(pts: dict) -> dict:
    """Coordinates of the picked-point datasets."""
    return {"point": ("point", pts["labels"], cv.attrs("1", "picked point")),
            "node": ("point", pts["nodes"], cv.attrs("1", "node number")),
            "role": ("point", pts["role"], cv.attrs("1", "sensor or calibration point")),
            "axis": ("axis", ["u", "v"], cv.attrs("1", "pixel axis (u column, v row)")),
            "component": ("component", ["X", "Y", "Z"], cv.attrs("1", "physical axis"))}


def calibrate_case(params, folder: str | Path | None = None) -> xr.Dataset:
    """Stage 01: DLT calibration from the picked points (Eq. 2–4).

    Parameters
    ----------
    params : trussnb.io.params.Params
    folder : path, optional
        The case folder (default: that of ``params``).

    Returns
    -------
    xarray.Dataset
        Written as ``calibration``: picked uv (point, axis) [px], nominal
        xyz (point, component) [m], the projection matrix (3, 4), S⁻¹
        (4, 4), each point's projective depth [m] and its residuals in px
        and m.
    """
    folder = folder_of(params, folder)
    pts = picked_point_set(folder)
    with VideoReader(video_of(params, folder)) as v:
        size = (v.width, v.height)
    cal = dlt(pts["uv"], pts["xyz"], labels=pts["labels"], image_size=size)
    ds = xr.Dataset(
        {"picked_uv": (("point", "axis"), pts["uv"], cv.attrs("px", "picked pixel position")),
         "nominal_xyz": (("point", "component"), pts["xyz"],
                         cv.attrs("m", "nominal physical coordinates")),
         **calibration_variables(cal, pts, pts["uv"], "")},
        coords=point_coords(pts), attrs={"case": params.case, "image_width": size[0],
                                         "image_height": size[1]})
    cv.write_dataset(ds, case_file(folder, "calibration"), settings=params.to_dict())
    return ds


def calibration_of(ds: xr.Dataset, prefix: str = "") -> Calibration:
    """The :class:`~trussnb.method.calibration.Calibration` stored in a stage dataset."""
    return Calibration(ds[f"{prefix}projection_matrix"].values)
