"""Stage 03 (notebook ``03_tracking``): the sensors' ROIs tracked through the video.

Also the two calls a user makes on a video of their own,
:func:`track_points_file` (``python -m trussnb track``) and
:func:`tracking_settings`: the schema's ``tracking.*`` values (px of a
1920-wide image) scaled to the video being tracked.
"""
from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any, Mapping

import xarray as xr

from trussnb.io import conventions as cv
from trussnb.io.case import case_file, read_points
from trussnb.io.params import schema_defaults
from trussnb.io.video import VideoReader
from trussnb.method.tracking import TrackingSettings, apply_rotation_factor, track_video
from trussnb.stages.calibrate import folder_of, video_of
from trussnb.stages.table import open_input

__all__ = ["tracking_settings", "track_case", "track_variants", "track_tutorial_ha",
           "track_points_file", "STATION_PAIRS"]

#: (bottom, top) sensors of one station each: the pairs of Eq. 1's factor.
STATION_PAIRS = tuple((f"S{k}", f"S{k + 8}") for k in range(1, 9))


def tracking_settings(tracking: Mapping[str, Any] | None, width: int, **overrides
                      ) -> TrackingSettings:
    """Tracking settings for a video ``width`` px wide.

    Parameters
    ----------
    tracking : Params, mapping or None
        A case's :class:`~trussnb.io.params.Params` (its ``tracking``
        section is used), the section itself as a mapping, or None for the
        schema's defaults (``params/defaults.yaml``, no profile).
    width : int
        Width of the video [px]; sizes given in px of a 1920-wide image
        (ROI, minimum distance, LK window) are scaled by ``width / 1920``
        (odd, at least 5 px; the minimum distance at least 1 px).
    overrides
        :class:`~trussnb.method.tracking.TrackingSettings` fields, in px of
        *this* video (not scaled), e.g. ``rmse_filter=False``.
    """
    if tracking is None:
        t = schema_defaults("tracking")
    elif hasattr(tracking, "section"):
        t = tracking.section("tracking")
    else:
        t = dict(tracking)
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
               points: str = "refined", key: str = "tracking", write: bool = True,
               **overrides) -> xr.Dataset:
    """Stage 03: track the sensors' ROIs through the case's video (§2.2).

    Parameters
    ----------
    params : trussnb.io.params.Params
        Its ``tracking.*`` values are the settings (scaled to the video).
    folder : path, optional
        The case folder (default: that of ``params``).
    points : {"refined", "picked"}
        The GA-refined sensor points (the paper's method) or the raw clicks.
    key : str
        The dataset written (a key of :data:`trussnb.io.case.FILES`).
    write : bool
        Write it (False: only return it, e.g. for a benchmark).
    overrides
        TrackingSettings fields that differ from ``params`` on purpose (the
        comparison and tutorial trackings of :func:`track_variants` and
        :func:`track_tutorial_ha`).

    Returns
    -------
    xarray.Dataset
        ``displacement_px`` (time, point, axis) [px] and the tracks; with
        ``tracking.rotation_correction``, divided by Eq. 1's factor.
    """
    folder = folder_of(params, folder)
    ref = open_input(folder, "ga_refinement")
    sensor = ref.role.values == "sensor"
    uv = ref[f"{points}_uv"].values[sensor]
    labels = [str(x) for x in ref.point.values[sensor]]
    settings = tracking_settings(params, int(ref.attrs["image_width"]), **overrides)
    ds = track_video(video_of(params, folder), uv, labels, settings=settings,
                     progress=progress, allow_short=params["video.allow_short"])
    ds = ds.assign_coords(node=("point", ref.node.values[sensor],
                                cv.attrs("1", "node number")))
    if params["tracking.rotation_correction"]:
        ds = apply_rotation_factor(ds, list(STATION_PAIRS))
    ds.attrs["points"] = points
    if write:
        cv.write_dataset(ds, case_file(folder, key), settings={**params.to_dict(),
                                                              "tracking_effective": asdict(settings),
                                                              "points": points})
    return ds


def track_variants(params, folder: str | Path | None = None) -> dict[str, xr.Dataset]:
    """Stage 03, Fig. 5(c)'s comparisons: every feature kept (no filters), from
    the raw clicks and from the GA-refined points.

    Returns
    -------
    dict
        {"picked, all features": dataset, "refined, all features": dataset},
        written as ``tracking_picked_all`` and ``tracking_refined_all``.
    """
    off = dict(rmse_filter=False, svd_filter=False, progress=False)
    return {"picked, all features": track_case(params, folder, points="picked",
                                               key="tracking_picked_all", **off),
            "refined, all features": track_case(params, folder, key="tracking_refined_all",
                                                **off)}


def track_tutorial_ha(params, folder: str | Path | None = None) -> xr.Dataset:
    """Stage 03, the paper's tutorial baseline for Table 3's HA columns: Harris
    corners around the raw clicks, without the filters — by definition,
    whatever ``tracking.detector`` says. Written as ``tracking_ha_picked``."""
    return track_case(params, folder, points="picked", detector="HA", rmse_filter=False,
                      svd_filter=False, key="tracking_ha_picked", progress=False)


def track_points_file(video: str | Path, points_csv: str | Path, out: str | Path | None = None,
                      *, settings: TrackingSettings | None = None, progress: bool = True,
                      allow_short: bool = False) -> xr.Dataset:
    """Track the points of a ``label,u,v`` CSV through a video of your own, in one call.

    Parameters
    ----------
    video : path
    points_csv : path
        Header row with at least ``label,u,v`` [px] (more columns allowed).
    out : path, optional
        netCDF file to write.
    settings : TrackingSettings, optional
        Default: the schema's (:func:`tracking_settings` of None) scaled to
        the video's width.
    allow_short : bool
        Track the frames that decode when a video has fewer than its
        container declares (a warning) instead of refusing it.

    Returns
    -------
    xarray.Dataset
        ``displacement_px`` (time, point, axis) [px], axis = [u, v], time in
        seconds from the frame rate, relative to the first frame.
    """
    pts = read_points(points_csv)
    if settings is None:
        with VideoReader(video) as v:
            settings = tracking_settings(None, v.width)
    ds = track_video(video, pts.uv, pts.labels, settings=settings, progress=progress,
                     allow_short=allow_short)
    if out is not None:
        cv.write_dataset(ds, out, settings={"tracking": asdict(settings),
                                            "video": str(video), "points": str(points_csv)})
    return ds

