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
           "point_coords", "case_lens", "lens_of", "to_ideal", "to_image"]


def picked_point_set(folder: str | Path) -> dict:
    """All clicked points with nominal coordinates: the sensors S1–S16 and
    the calibration nodes that are not sensors (the far plane).

    A node clicked twice (as a sensor and as a calibration node) is used
    once, with its sensor click.

    Parameters
    ----------
    folder : path
        The case folder (its ``sensor_points`` and ``picked_points``).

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
    """The data variables describing a calibration (Eq. 3–5), names prefixed.

    Parameters
    ----------
    cal : Calibration
        The calibration.
    pts : dict
        :func:`picked_point_set` (its ``xyz`` [m]).
    uv : ndarray, shape (n, 2)
        The points' pixel positions the errors are of [px].
    prefix : str
        Put before every name (e.g. ``"refined_"``).

    Returns
    -------
    dict
        Name -> (dims, values, attrs): the projection matrix, S⁻¹, the projective
        depths [m], the reprojection [px] and the inverse-projection errors [m].
    """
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
    """Coordinates of the picked-point datasets.

    Parameters
    ----------
    pts : dict
        :func:`picked_point_set`.

    Returns
    -------
    dict
        ``point`` (the labels), ``node``, ``role``, ``axis`` and ``component``
        coordinates, each (dim, values, attrs).
    """
    return {"point": ("point", pts["labels"], cv.attrs("1", "picked point")),
            "node": ("point", pts["nodes"], cv.attrs("1", "node number")),
            "role": ("point", pts["role"], cv.attrs("1", "sensor or calibration point")),
            "axis": ("axis", ["u", "v"], cv.attrs("1", "pixel axis (u column, v row)")),
            "component": ("component", ["X", "Y", "Z"], cv.attrs("1", "physical axis"))}


def case_lens(params, folder: Path, uv: np.ndarray, xyz: np.ndarray) -> tuple[dict, dict]:
    """The case's lens, as ``compensation.distortion`` says.

    * ``target``: calibrated from the case's ``lens_target`` video (a
      checkerboard filmed with the same camera,
      :func:`trussnb.method.distortion.calibrate_lens`), when there is one;
    * ``points``: fitted jointly with the DLT from the control points
      (:func:`trussnb.method.distortion.fit_distortion`), used only when they
      determine k1 to 10 % — else a warning with its standard error, and the
      target as above;
    * ``off``: none.

    The target-free estimate's k1 and standard error are recorded whenever
    there are enough points, so a case says with numbers whether its points
    could have told the lens.

    Parameters
    ----------
    params : Params
        The case's parameters (``compensation.distortion``).
    folder : Path
        The case folder (its ``lens_target``).
    uv : ndarray, shape (n, 2)
        The control points' pixel positions [px].
    xyz : ndarray, shape (n, 3)
        Their coordinates [m].

    Returns
    -------
    variables : dict
        ``lens_K`` (row3, col3) [px] and ``lens_coeffs`` (coefficient,) — empty
        without a lens.
    attrs : dict
        ``lens_source`` (target | points | none) and the fits' figures.
    """
    import warnings

    from trussnb.method.distortion import calibrate_lens, fit_distortion

    how = params["compensation.distortion"]
    attrs: dict = {"lens_source": "none"}
    try:
        free = fit_distortion(uv, xyz)
        attrs.update(points_k1=float(free.coeffs[0]), points_k1_se=float(free.stderr[0]),
                     points_rms_px=free.rms_px, points_dlt_rms_px=free.rms_dlt_px)
    except ValueError:
        free = None
    if how == "off":
        return {}, attrs
    K = coeffs = None
    if how == "points" and free is not None:
        if free.k1_determined:
            K = np.array([[free.f, 0.0, free.cx], [0.0, free.f, free.cy], [0.0, 0.0, 1.0]])
            coeffs = np.r_[free.coeffs, 0.0]
            attrs["lens_source"] = "points"
        else:
            warnings.warn(f"{params.case}: the control points do not determine the lens "
                          f"(k1 = {free.coeffs[0]:.4f} ± {free.stderr[0]:.4f}); the "
                          f"lens_target video is used if there is one", stacklevel=2)
    target = case_file(folder, "lens_target")
    if K is None and target.exists():
        from trussnb.method.distortion import LensCalibrationError

        try:
            with VideoReader(target) as frames:
                lens = calibrate_lens(frames)
        except LensCalibrationError as exc:
            raise LensCalibrationError(f"{target}: {exc}") from None
        K, coeffs = lens.K, lens.coeffs
        attrs.update(lens_source="target", lens_rms_px=lens.rms_px, lens_views=lens.n_views)
    if K is None:
        return {}, attrs
    return ({"lens_K": (("row3", "col3"), K, cv.attrs("px", "the lens calibration's camera "
                                                              "matrix")),
             "lens_coeffs": ("coefficient", np.asarray(coeffs, float),
                             cv.attrs("1", "lens distortion (OpenCV k1, k2, p1, p2, k3)"))},
            attrs)


def lens_of(ds: xr.Dataset):
    """(K, coeffs) of the lens stored in a calibration dataset, or None.

    Parameters
    ----------
    ds : xarray.Dataset
        Stage 01's (or a later stage's) dataset.

    Returns
    -------
    tuple of ndarray or None
        ``lens_K`` (3, 3) [px] and ``lens_coeffs`` [1]; None without a lens.
    """
    if "lens_K" not in ds:
        return None
    return ds.lens_K.values, ds.lens_coeffs.values


def to_ideal(uv: np.ndarray, lens) -> np.ndarray:
    """Image pixel positions to ideal (pinhole) ones; unchanged without a lens.

    Parameters
    ----------
    uv : ndarray, shape (..., 2)
        Image positions [px].
    lens : tuple or None
        :func:`lens_of`.

    Returns
    -------
    ndarray, shape (..., 2)
        The ideal positions [px].
    """
    from trussnb.method.distortion import undistort_pixels

    return np.asarray(uv, float) if lens is None else undistort_pixels(uv, *lens)


def to_image(uv: np.ndarray, lens) -> np.ndarray:
    """Ideal pixel positions to where the lens shows them; unchanged without a lens.

    Parameters
    ----------
    uv : ndarray, shape (..., 2)
        Ideal (pinhole) positions [px].
    lens : tuple or None
        :func:`lens_of`.

    Returns
    -------
    ndarray, shape (..., 2)
        The image positions [px].
    """
    from trussnb.method.distortion import distort_pixels

    return np.asarray(uv, float) if lens is None else distort_pixels(uv, *lens)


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
    lens_vars, lens_attrs = case_lens(params, folder, pts["uv"], pts["xyz"])
    clicked = pts["uv"]
    if lens_vars:  # every later position is ideal (pinhole): the DLT's model
        pts = {**pts, "uv": to_ideal(clicked, (lens_vars["lens_K"][1],
                                               lens_vars["lens_coeffs"][1]))}
    cal = dlt(pts["uv"], pts["xyz"], labels=pts["labels"], image_size=size)
    ds = xr.Dataset(
        {"picked_uv": (("point", "axis"), pts["uv"],
                       cv.attrs("px", "picked pixel position (ideal: the lens removed, "
                                      "when there is one)")),
         "clicked_uv": (("point", "axis"), clicked, cv.attrs("px", "as clicked on the image")),
         "nominal_xyz": (("point", "component"), pts["xyz"],
                         cv.attrs("m", "nominal physical coordinates")),
         **calibration_variables(cal, pts, pts["uv"], ""), **lens_vars},
        coords=point_coords(pts), attrs={"case": params.case, "image_width": size[0],
                                         "image_height": size[1], **lens_attrs})
    cv.write_dataset(ds, case_file(folder, "calibration"), settings=params.to_dict())
    return ds


def calibration_of(ds: xr.Dataset, prefix: str = "") -> Calibration:
    """The :class:`~trussnb.method.calibration.Calibration` stored in a stage dataset.

    Parameters
    ----------
    ds : xarray.Dataset
        A dataset with ``<prefix>projection_matrix``.
    prefix : str, optional
        The variables' prefix.

    Returns
    -------
    Calibration
        Made from that projection matrix.
    """
    return Calibration(ds[f"{prefix}projection_matrix"].values)
