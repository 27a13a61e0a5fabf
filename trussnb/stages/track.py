"""Stage 03 (notebook ``03_tracking``): the sensors' ROIs tracked through the video.

Also the two calls a user makes on a video of their own,
:func:`track_points_file` (``python -m trussnb track``) and
:func:`tracking_settings`: the schema's ``tracking.*`` values (px of a
1920-wide image) scaled to the video being tracked.
"""
from __future__ import annotations

import json
import warnings
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.io.case import case_file, point_rois, read_points
from trussnb.io.method_params import TrackingParams
from trussnb.io.params import default_params, schema_defaults
from trussnb.io.video import VideoReader, frame_timestamps, reader_options
from trussnb.method.ego_motion import compensate, estimate_camera_motion
from trussnb.method.timing import frame_clock_report, to_frame_clock
from trussnb.method.tracking import TrackingError, TrackingSettings, rotation_factor
from trussnb.stages.calibrate import lens_of, to_ideal, to_image
from trussnb.stages.table import folder_of, open_input, video_of
from trussnb.stages.video_tracking import track_subsets, track_video

__all__ = ["tracking_settings", "track_case", "case_member_masks", "case_structure", "track_variants", "track_tutorial_ha",
           "track_points_file", "remove_camera_motion", "rolling_shutter_correction",
           "with_frame_stamps", "ideal_positions", "lost_points", "apply_rotation_factor",
           "STATION_PAIRS"]

#: (bottom, top) sensors of one station each: the pairs of Eq. 1's factor.
STATION_PAIRS = tuple((f"S{k}", f"S{k + 8}") for k in range(1, 9))


def tracking_settings(tracking: Mapping[str, Any] | None, width: int, **overrides
                      ) -> TrackingSettings:
    """Tracking settings for a video ``width`` px wide.

    Parameters
    ----------
    tracking : Params, TrackingParams, mapping or None
        A case's :class:`~trussnb.io.params.Params` (its ``tracking``
        section is used), its :class:`~trussnb.io.method_params.TrackingParams`,
        the section itself as a mapping (every key, no other), or None for the
        schema's defaults (``params/defaults.yaml``, no profile).
    width : int
        Width of the video [px]; sizes given in px of a 1920-wide image
        (ROI, minimum distance, LK window) are scaled by ``width / 1920``
        (odd; not below 15 px for the ROI and 9 px for the window, so a small
        frame's ROI still holds texture; the minimum distance at least 1 px:
        :meth:`~trussnb.method.tracking.TrackingSettings.scaled`).
    overrides
        :class:`~trussnb.method.tracking.TrackingSettings` fields, in px of
        *this* video (not scaled), e.g. ``rmse_filter=False``.

    Returns
    -------
    TrackingSettings
        The KLT and filter settings, sizes in px of this video.

    Examples
    --------
    The schema's 41 px ROI and 11 px window of a 1920-wide image, on a 640-wide
    video (the window at its 9 px floor):

    >>> from trussnb import tracking_settings
    >>> s = tracking_settings(None, 640)
    >>> s.roi_size, s.win_size, s.detector
    (15, 9, 'ME')
    >>> tracking_settings(None, 1920).roi_size
    41
    >>> tracking_settings(None, 640, roi_size=31, svd_filter=False).roi_size   # not scaled
    31
    """
    if tracking is None:
        t = default_params(TrackingParams)
    elif isinstance(tracking, TrackingParams):
        t = tracking
    elif hasattr(tracking, "typed"):
        t = tracking.typed(TrackingParams)
    else:
        t = TrackingParams.from_section(tracking)
    return TrackingSettings.scaled(t, width / 1920.0, **overrides)


def apply_rotation_factor(ds: xr.Dataset, pairs: list[tuple[str, str]]) -> xr.Dataset:
    """Eq. 1: divide each point's pixel response by its station's y′/y factor.

    The factor is :func:`rotation_factor` of the tracked positions of a
    station's bottom and top point and applies to both. The measured
    response is kept as ``displacement_px_measured``; ``rotation_factor``
    (time, point) is added.

    Parameters
    ----------
    ds : xarray.Dataset
        A tracking (:func:`~trussnb.stages.video_tracking.track_video`) (``reference_uv`` and
        ``displacement_px`` [px] are used).
    pairs : list of tuple of str
        (bottom, top) point labels of one station each (e.g. S1 and S9).

    Returns
    -------
    xarray.Dataset
        A copy of ``ds`` whose ``displacement_px`` (time, point, axis) [px] is
        divided by the factor, with ``displacement_px_measured`` (time, point,
        axis) [px] and ``rotation_factor`` (time, point) [1] (1 for points in
        no pair or left uncorrected).

    Raises
    ------
    ValueError
        A label of ``pairs`` is not a point of ``ds``.

    Warns
    -----
    UserWarning
        A pair with a point without a measurement (NaN) in some frame: both
        are left uncorrected.
    """
    ds = ds.copy()
    pos = ds.reference_uv.values[None] + ds.displacement_px.values
    labels = [str(p) for p in ds.point.values]
    factor = np.ones(ds.displacement_px.shape[:2])
    for b, t in pairs:
        i, j = labels.index(b), labels.index(t)
        if not (np.isfinite(pos[:, i]).all() and np.isfinite(pos[:, j]).all()):
            warnings.warn(f"Eq. 1 factor of {b}/{t} not computed: one of them has no "
                          f"measurement; {b} and {t} are left uncorrected", stacklevel=2)
            continue
        f = rotation_factor(pos[:, i], pos[:, j])
        factor[:, i] = factor[:, j] = f
    ds["displacement_px_measured"] = ds.displacement_px.copy()
    ds["displacement_px_measured"].attrs = cv.attrs("px", "mean displacement of the kept "
                                                    "tracks, before Eq. 1")
    ds["rotation_factor"] = (("time", "point"), factor,
                             cv.attrs("1", "out-of-plane rotation factor y'/y (Eq. 1)"))
    ds["displacement_px"] = ds.displacement_px / ds.rotation_factor
    ds["displacement_px"].attrs = cv.attrs("px", "displacement divided by the Eq. 1 factor")
    return ds


def _track(video, uv, labels, settings: TrackingSettings, *, progress: bool,
           allow_short: bool, stamps: bool = True, rois: dict | None = None,
           fps: float | None = None, frames=None, channel: str | None = None,
           search: int | None = None, masks: dict | None = None) -> xr.Dataset:
    """The tracker ``settings.detector`` names: KLT features (ME, HA; in the user's ROI
    rectangles where given) or DIC subsets (integer search ``search`` px; None: the
    tracker's default; the features or subsets on ``masks``, label → frame mask, where
    given);
    on the frames' own stamps
    (:func:`with_frame_stamps`) unless a rate or a frame range is given (the recording's
    reader options ``fps``, ``frames``, ``channel``: :class:`~trussnb.io.video.VideoReader`)."""
    reader = reader_options(fps, frames, channel)
    if settings.detector == "DIC":
        if rois:
            raise TrackingError("the DIC tracker matches square subsets of "
                                "tracking.roi_size_px: it takes no ROI rectangles "
                                "(the user's ROI file); use the KLT detector ME or HA")
        ds = track_subsets(video, uv, labels, subset=settings.roi_size, progress=progress,
                           search=search, shape=settings.dic_shape, masks=masks, **reader)
        ds.attrs["tracking_settings"] = json.dumps(asdict(settings))
    else:
        ds = track_video(video, uv, labels, settings=settings, progress=progress,
                         allow_short=allow_short, rois=rois, masks=masks, **reader)
    if not stamps or reader or isinstance(video, np.ndarray):
        ds.attrs["frame_clock"] = "nominal (k / fps)"
        return ds
    return with_frame_stamps(ds, video)


def lost_points(ds: xr.Dataset) -> list[str]:
    """The points of a tracking that were measured in no frame.

    Parameters
    ----------
    ds : xarray.Dataset
        A tracking (:func:`~trussnb.stages.video_tracking.track_video` or the DIC
        tracker's), with ``displacement_px`` (time, point, axis) [px].

    Returns
    -------
    list of str
        The points whose ``displacement_px`` is NaN in every frame after the
        first (frame 0 is the reference; a DIC tracking holds 0 there) along every
        axis their ROI determines (``determined``: an edge determines one; without
        it, both axes).
    """
    d = np.isfinite(ds.displacement_px.values[1:])               # (time, point, axis)
    if "determined" in ds:
        det = ds.determined.values.astype(bool)
        measured = np.array([d[:, k][:, det[k]].all(-1).any() if det[k].any() else False
                             for k in range(d.shape[1])])
    else:
        measured = d.all(-1).any(0)
    return [str(p) for p, ok in zip(ds.point.values, measured) if not ok]


def _refuse_lost(ds: xr.Dataset, allow_lost: bool) -> None:
    """A point measured in no frame is an error unless ``allow_lost`` (then a warning
    has already named it)."""
    lost = lost_points(ds)
    if lost and not allow_lost:
        raise TrackingError(
            f"{len(lost)} of {ds.sizes['point']} points have no valid frame (no feature in "
            f"the ROI, or every track lost or filtered out): {', '.join(lost)}; nothing is "
            f"measured there. Move the point onto texture, or change the ROI (--roi) or "
            f"the filters (--no-rmse, --no-svd); allow_lost=True (--allow-lost) keeps them "
            f"as NaN")


def with_frame_stamps(ds: xr.Dataset, video: str | Path) -> xr.Dataset:
    """A tracking's ``time`` set to the frames' stamps from the video's container
    (a phone's variable-frame-rate video; dropped frames and the
    jitter are recorded as attributes ``frames_dropped`` and ``frame_jitter_s``).
    A container without per-frame stamps (AVI) keeps k / fps (``frame_clock``
    says which).

    Parameters
    ----------
    ds : xarray.Dataset
        A tracking of ``video``.
    video : path
        The video.

    Returns
    -------
    xarray.Dataset
        ``ds`` with the stamps as ``time`` [s] (from the first) and the clock's
        attributes, or with ``frame_clock`` "nominal (k / fps)" only (no stamps,
        or fewer than the frames).
    """
    stamps = frame_timestamps(video)
    if stamps is None or len(stamps) < ds.sizes["time"]:
        ds.attrs["frame_clock"] = "nominal (k / fps)"
        return ds
    stamps = stamps[:ds.sizes["time"]]
    rep = frame_clock_report(stamps)
    ds = ds.assign_coords(time=("time", stamps, cv.attrs("s", "the frame's stamp in the "
                                                              "video, from the first")))
    ds.attrs.update(frame_clock="container stamps", frames_dropped=rep["frames_dropped"],
                    frame_jitter_s=rep["jitter_s"], frame_rate_median=rep["fs"])
    return ds


def _frame_rate(ds: xr.Dataset) -> float:
    return 1.0 / float(np.median(np.diff(ds.time.values)))


def rolling_shutter_correction(ds: xr.Dataset, readout_s: float, height: int) -> xr.Dataset:
    """Each point's ``displacement_px`` moved from its row's instant to its frames'
    stamps (:func:`trussnb.method.timing.to_frame_clock`, Eq. RS).

    The tracked series is kept as ``displacement_px_row_time``; ``sample_delay_s``
    (point) is each point's delay after its frame's stamp; attribute
    ``readout_s``. With ``readout_s`` 0, ``ds`` is returned unchanged.

    Parameters
    ----------
    ds : xarray.Dataset
        A tracking (``displacement_px``, ``reference_uv``, ``time``).
    readout_s : float
        The camera's readout time of a whole frame [s].
    height : int
        The video's height [px].

    Returns
    -------
    xarray.Dataset
        A copy with the moved ``displacement_px`` [px] (or ``ds`` itself).
    """
    if readout_s <= 0:
        return ds
    moved, delay = to_frame_clock(ds.displacement_px.values, ds.reference_uv.values,
                                  _frame_rate(ds), readout_s, height)
    out = ds.copy()
    out["displacement_px_row_time"] = out.displacement_px.copy()
    out["displacement_px_row_time"].attrs = cv.attrs(
        "px", "tracked displacement, each sample at its row's instant")
    out["displacement_px"] = (("time", "point", "axis"), moved,
                              cv.attrs("px", "displacement at the frames' stamps "
                                             "(rolling shutter's row delay removed)"))
    out["sample_delay_s"] = ("point", delay,
                             cv.attrs("s", "the point's row delay after its frame's stamp"))
    out.attrs["readout_s"] = float(readout_s)
    return out


def ideal_positions(ds: xr.Dataset, lens) -> xr.Dataset:
    """A tracking's positions through the lens's inverse: ``reference_uv``
    and ``displacement_px`` in the ideal (pinhole) image the DLT models; the image's
    kept as ``reference_uv_image`` and ``displacement_px_image``.

    Parameters
    ----------
    ds : xarray.Dataset
        A tracking in the image.
    lens : tuple or None
        (K, coeffs) (:func:`trussnb.stages.calibrate.lens_of`).

    Returns
    -------
    xarray.Dataset
        A copy in the ideal image [px], attribute ``lens`` "removed".
    """
    uv0 = ds.reference_uv.values
    pos = uv0[None] + ds.displacement_px.values
    ideal0 = to_ideal(uv0, lens)
    out = ds.copy()
    out["reference_uv_image"] = out.reference_uv.copy()
    out["displacement_px_image"] = out.displacement_px.copy()
    out["reference_uv"] = (("point", "axis"), ideal0,
                           cv.attrs("px", "frame-0 position, ideal (the lens removed)"))
    out["displacement_px"] = (("time", "point", "axis"), to_ideal(pos, lens) - ideal0[None],
                              cv.attrs("px", "displacement in the ideal image"))
    out.attrs["lens"] = "removed"
    return out


def remove_camera_motion(ds: xr.Dataset, video: str | Path, fixed_csv: str | Path, *,
                         settings: TrackingSettings, progress: bool = False,
                         allow_short: bool = False, model: str = "similarity",
                         readout_s: float = 0.0, lens=None, reader: dict | None = None
                         ) -> xr.Dataset:
    """Track the static points of ``fixed_csv`` and remove the camera's motion from ``ds``.

    The static points (a ``label,u,v`` CSV, at least 4) are tracked with the
    same settings; :func:`trussnb.method.ego_motion.estimate_camera_motion`
    fits the frame-to-frame-0 homography of the static scene (RANSAC) and
    :func:`trussnb.method.ego_motion.compensate` maps every measurement
    point back through it. A static point that moves is named in a warning
    and in the dataset, and left out of the fit. With a rolling shutter
    (``readout_s``), the static points' tracks are first moved to their
    frames' stamps like the measurement points' (:func:`rolling_shutter_correction`,
    which ``ds`` must already have had), so both see the camera at one instant.

    Parameters
    ----------
    ds : xarray.Dataset
        A tracking of the measurement points (:func:`track_video`).
    video : path
    fixed_csv : path
    settings : TrackingSettings
        The measurement points' settings (the static points are tracked without
        the two filters, and by ME features instead of DIC).
    progress : bool, optional
        Show the static points' progress bar.
    allow_short : bool, optional
        As :func:`~trussnb.stages.video_tracking.track_video`.
    model : {"homography", "similarity", "translation"}
        The static scene's image motion
        (:func:`trussnb.method.ego_motion.estimate_camera_motion`).
    readout_s : float
        The camera's readout time [s]; 0: a global shutter.
    lens : (K, coeffs), optional
        The camera's lens: the static points are clicked on the image and
        fitted in the ideal image, where a rotating camera's motion is a
        homography (``ds`` must already be ideal, :func:`ideal_positions`).
    reader : dict, optional
        The recording's reader options (``fps``, ``frames``, ``channel``) ``ds``
        was tracked with.

    Returns
    -------
    xarray.Dataset
        ``ds`` with ``displacement_px`` relative to the static scene [px]; the
        tracked one kept as ``displacement_px_camera``; ``camera_homography``
        (time, row, col); ``fixed_residual_px`` and ``fixed_inlier`` (time,
        fixed_point); attribute ``fixed_moving`` (names, comma-separated).
    """
    pts = read_points(fixed_csv)
    clash = sorted(set(pts.labels) & {str(x) for x in ds.point.values})
    if clash:
        raise ValueError(f"{fixed_csv}: static points share labels with the measurement "
                         f"points: {', '.join(clash)}")
    # the static scene: features suffice; and without the two filters, which keep the
    # features that share the structure's vibration (Eq. 6-9) — a static point has none,
    # so on a full-size video the SVD filter dropped every feature of most static points
    settings = replace(settings, detector="ME" if settings.detector == "DIC" else
                       settings.detector, rmse_filter=False, svd_filter=False,
                       static_filter=False)
    reader = dict(reader or {})
    fx = track_video(video, pts.uv, pts.labels, settings=settings, progress=progress,
                     allow_short=allow_short, **reader)
    if readout_s > 0:
        with VideoReader(video, **reader) as v:
            fx = rolling_shutter_correction(fx, readout_s, v.height)
    if lens is not None:
        fx = ideal_positions(fx, lens)
    n = min(fx.sizes["time"], ds.sizes["time"])
    uv = fx.reference_uv.values[None] + fx.displacement_px.values[:n]
    motion = estimate_camera_motion(uv, pts.labels, model=model)
    if motion.moving:
        warnings.warn(f"static point(s) {', '.join(motion.moving)} move with respect to the "
                      f"others; left out of the camera-motion fit", stacklevel=2)
    out = ds.isel(time=slice(0, n)).copy()
    out["displacement_px_camera"] = out.displacement_px.copy()
    out["displacement_px_camera"].attrs = cv.attrs(
        "px", "mean displacement of the kept tracks, camera motion included")
    out["displacement_px"] = (("time", "point", "axis"),
                              compensate(motion, out.reference_uv.values,
                                         out.displacement_px.values),
                              cv.attrs("px", "displacement relative to the static scene"))
    out = out.assign_coords(fixed_point=("fixed_point", pts.labels,
                                         cv.attrs("1", "static scene point")))
    out["fixed_uv"] = (("fixed_point", "axis"), pts.uv,
                       cv.attrs("px", "static point as clicked, frame 0"))
    out["camera_homography"] = (("time", "row", "col"), motion.homography,
                                cv.attrs("1", "homography mapping frame-t px to frame-0 px"))
    out["fixed_residual_px"] = (("time", "fixed_point"), motion.residual_px,
                                cv.attrs("px", "static point's distance from frame 0 after "
                                               "the camera motion is removed"))
    out["fixed_inlier"] = (("time", "fixed_point"), motion.inlier,
                           cv.attrs("1", "counted as static by RANSAC"))
    out.attrs["fixed_moving"] = ",".join(motion.moving)
    out.attrs["fixed_points"] = str(fixed_csv)
    out.attrs["camera_model"] = model
    return out


def case_structure(params, folder: str | Path | None = None
                   ) -> tuple[np.ndarray, np.ndarray, float] | None:
    """The structure a case's member masks are drawn from: the case folder's
    ``structure.yaml`` (a tube section), else the SPEC truss where the world has it.

    Parameters
    ----------
    params : Params
        The case's parameters (its world).
    folder : path, optional
        The case folder (default: that of ``params``).

    Returns
    -------
    tuple or None
        ``xyz`` (node, 3) [m], ``connectivity`` (member, 2) node numbers and the
        tubes' outer diameter [m]; None without a structure, or with a section that
        is not a tube (no diameter).
    """
    from trussnb.io.case import USER_FILES
    from trussnb.io.worlds import world_of

    path = folder_of(params, folder) / USER_FILES["structure"]
    if path.exists():
        from trussnb.model.structure_file import read_structure

        st = read_structure(path)
        D = getattr(st.section, "outer_diameter", None)
        return None if D is None else (st.xyz, st.connectivity, float(D))
    if world_of(params).spec_truss:
        from trussnb.model.structure import build_truss

        t = build_truss()
        return t.xyz, t.connectivity, float(t.section.outer_diameter)
    return None


def case_member_masks(params, folder: str | Path | None = None, *, points: str = "refined",
                      half_size: int | None = None) -> dict[str, np.ndarray] | None:
    """Each sensor's member mask in the case's video: the tubes at its node, projected by
    stage 02's calibration and its lens (:func:`trussnb.method.member_masks.sensor_masks`).

    The margin is ``tracking.mask_margin_px`` (px of a 1920-wide image, scaled to the
    video). With ``tracking.mask_align_px``, each sensor's silhouettes are first moved
    onto the first frame's tube edges (:func:`trussnb.method.member_masks.align_sensors`;
    the shifts are the returned masks' ``shifts``). A sensor whose node is not a node
    of the structure, or where no member meets, gets no mask (named in a warning).

    Parameters
    ----------
    params : Params
        The case's parameters.
    folder : path, optional
        The case folder (default: that of ``params``).
    points : {"refined", "picked"}
        The sensor points the windows are centred on (as :func:`track_case`'s).
    half_size : int, optional
        The window's half-size around each sensor [px] (default half the ROI,
        ``tracking.roi_size_px`` scaled).

    Returns
    -------
    dict or None
        label → ndarray of bool (height, width); None without a structure
        (:func:`case_structure`, with a warning). Its attribute ``shifts``: label →
        ((du, dv) [px], the edges' correlation [1]) where the masks were aligned.
    """
    from trussnb.method.member_masks import align_sensors, sensor_masks

    folder = folder_of(params, folder)
    structure = case_structure(params, folder)
    if structure is None:
        warnings.warn(f"{params.case}: tracking.member_mask is on but there is no structure "
                      f"with a tube section (a structure.yaml in the case folder): the "
                      f"features are detected in the whole ROI", stacklevel=2)
        return None
    xyz, conn, D = structure
    ref = open_input(folder, "ga_refinement")
    sensor = ref.role.values == "sensor"
    lens = lens_of(ref)
    uv = to_image(ref[f"{points}_uv"].values[sensor], lens)
    labels = [str(x) for x in ref.point.values[sensor]]
    nodes = np.asarray(ref.node.values[sensor], int)
    W, H = int(ref.attrs["image_width"]), int(ref.attrs["image_height"])
    if half_size is None:
        half_size = tracking_settings(params, W).roi_size // 2
    ok = np.array([1 <= n <= len(xyz) and bool((np.asarray(conn) == n).any()) for n in nodes])
    if not ok.all():
        warnings.warn(f"{params.case}: sensor(s) {', '.join(np.array(labels)[~ok])} are on "
                      f"no member of the structure: no member mask (their whole ROI)",
                      stacklevel=2)
    P = ref.refined_projection_matrix.values
    keep = list(np.array(labels)[ok])
    shifts = {}
    reach = params["tracking.mask_align_px"] * W / 1920.0
    if reach > 0:
        with VideoReader(video_of(params, folder)) as v:
            first = next(iter(v))
        shifts = align_sensors(first, P, xyz, conn, D, uv[ok], keep, half_size=int(half_size),
                               reach_px=reach, lens=lens)
    masks = _Masks(sensor_masks(P, xyz, conn, D, nodes[ok], uv[ok], keep, (H, W),
                                half_size=int(half_size),
                                margin_px=params["tracking.mask_margin_px"] * W / 1920.0,
                                lens=lens, shifts={k: s for k, (s, _) in shifts.items()}))
    masks.shifts = shifts
    return masks


class _Masks(dict):
    """label → mask, with the alignment's ``shifts`` (label → (shift, score))."""

    shifts: dict


def track_case(params, folder: str | Path | None = None, *, progress: bool = True,
               points: str = "refined", key: str = "tracking", write: bool = True,
               mask: bool | None = None, **overrides) -> xr.Dataset:
    """Stage 03: track the sensors' ROIs through the case's video (§2.2).

    Parameters
    ----------
    params : trussnb.io.params.Params
        Its ``tracking.*`` values are the settings (scaled to the video).
    folder : path, optional
        The case folder (default: that of ``params``).
    progress : bool, optional
        Show the progress bars.
    points : {"refined", "picked"}
        The GA-refined sensor points (the paper's method) or the raw clicks.
    key : str
        The dataset written (a key of :data:`trussnb.io.case.FILES`).
    write : bool
        Write it (False: only return it, e.g. for a benchmark).
    mask : bool, optional
        Detect each sensor's features (KLT), or match its subset (DIC, ZNSSD over
        the mask), on its member mask only (:func:`case_member_masks`); default
        ``tracking.member_mask``.
    overrides
        TrackingSettings fields that differ from ``params`` on purpose (the
        comparison and tutorial trackings of :func:`track_variants` and
        :func:`track_tutorial_ha`).

    Returns
    -------
    xarray.Dataset
        ``displacement_px`` (time, point, axis) [px] and the tracks; with
        ``tracking.rotation_correction``, divided by Eq. 1's factor; with
        ``compensation.readout_s``, at the frames' stamps
        (:func:`rolling_shutter_correction`); with a ``fixed_points`` CSV in
        the case folder and ``compensation.camera_motion``, relative to the
        static scene (:func:`remove_camera_motion`, ``compensation.camera_model``);
        with a member mask, the features or subsets on it (``mask_pixels``; attribute
        ``member_mask_shifts``, the alignments of :func:`case_member_masks`).
    """
    folder = folder_of(params, folder)
    ref = open_input(folder, "ga_refinement")
    sensor = ref.role.values == "sensor"
    lens = lens_of(ref)                 # the points are ideal; the video is seen through it
    uv = to_image(ref[f"{points}_uv"].values[sensor], lens)
    labels = [str(x) for x in ref.point.values[sensor]]
    settings = tracking_settings(params, int(ref.attrs["image_width"]), **overrides)
    video = video_of(params, folder)
    comp = params.section("compensation")
    rois_file = case_file(folder, "rois")   # a user's own ROI rectangles (picking widget)
    rois = point_rois(rois_file, labels, uv) if rois_file.exists() else None
    # a sensor with no valid frame stays NaN here (track_video warns): stage 05 identifies
    # the modes on the sensors measured throughout, and says so when fewer than 3 are
    masks = None
    if params["tracking.member_mask"] if mask is None else mask:
        half = settings.roi_size // 2              # the windows: the ROIs (a user's too)
        for c, lab in zip(uv, labels):
            if (r := (rois or {}).get(lab)) is not None:
                half = max(half, int(np.ceil(np.abs(np.subtract(r, [*c, *c])).max())))
        masks = case_member_masks(params, folder, points=points, half_size=half)
    ds = _track(video, uv, labels, settings, progress=progress,
                allow_short=params["video.allow_short"], stamps=comp["frame_stamps"],
                rois=rois, masks=masks)
    if masks is not None:      # where each mask was moved to meet the image's edges
        ds.attrs["member_mask_shifts"] = json.dumps(
            {k: {"du": round(float(s[0]), 3), "dv": round(float(s[1]), 3),
                 "score": round(float(c), 3)} for k, (s, c) in masks.shifts.items()})
    readout = float(comp["readout_s"])
    if readout > 0:  # every sample onto its frame's stamp (the camera's rolling shutter)
        with VideoReader(video) as v:
            ds = rolling_shutter_correction(ds, readout, v.height)
    if lens is not None:  # positions through the lens's inverse: the pinhole image
        ds = ideal_positions(ds, lens)
    fixed = case_file(folder, "fixed_points")
    if fixed.exists() and comp["camera_motion"]:  # static scene points: the camera's motion
        ds = remove_camera_motion(ds, video, fixed, settings=settings,
                                  allow_short=params["video.allow_short"],
                                  model=comp["camera_model"], readout_s=readout, lens=lens)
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

    Parameters
    ----------
    params : Params
        The case's parameters.
    folder : path, optional
        The case folder (default: that of ``params``).

    Returns
    -------
    dict
        {"picked, all features": dataset, "refined, all features": dataset},
        written as ``tracking_picked_all`` and ``tracking_refined_all``.
    """
    off = dict(rmse_filter=False, svd_filter=False, static_filter=False, progress=False)
    return {"picked, all features": track_case(params, folder, points="picked",
                                               key="tracking_picked_all", **off),
            "refined, all features": track_case(params, folder, key="tracking_refined_all",
                                                **off)}


def track_tutorial_ha(params, folder: str | Path | None = None) -> xr.Dataset:
    """Stage 03, the paper's tutorial baseline for Table 3's HA columns: Harris
    corners around the raw clicks, without the filters — by definition,
    whatever ``tracking.detector`` says. Written as ``tracking_ha_picked``.

    Parameters
    ----------
    params : Params
        The case's parameters.
    folder : path, optional
        The case folder (default: that of ``params``).

    Returns
    -------
    xarray.Dataset
        The tracking (:func:`track_case`).
    """
    return track_case(params, folder, points="picked", detector="HA", rmse_filter=False,
                      svd_filter=False, static_filter=False, key="tracking_ha_picked",
                      progress=False, mask=False)


def track_points_file(video: str | Path, points_csv: str | Path, out: str | Path | None = None,
                      *, settings: TrackingSettings | None = None, progress: bool = True,
                      allow_short: bool = False, fixed: str | Path | None = None,
                      camera_model: str | None = None, readout_s: float = 0.0,
                      allow_lost: bool = False, fps: float | None = None, frames=None,
                      channel: str | None = None, search: int | None = None) -> xr.Dataset:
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
    progress : bool, optional
        Show a progress bar over the frames.
    allow_short : bool
        Track the frames that decode when a video has fewer than its
        container declares (a warning) instead of refusing it.
    fixed : path, optional
        A ``label,u,v`` CSV of static scene points: the camera's motion is
        removed (:func:`remove_camera_motion`).
    camera_model : str, optional
        Its model (default the schema's ``compensation.camera_model``).
    readout_s : float
        The camera's rolling-shutter readout time [s]: every sample is moved
        to its frame's stamp (:func:`rolling_shutter_correction`); 0: none.
    allow_lost : bool
        Keep a point with no valid frame (its displacement NaN throughout, with
        a warning) instead of refusing the tracking (:func:`lost_points`).
    fps : float, optional
        Frame rate [1/s] over the recording's own (needed for an image sequence).
    frames : slice or str, optional
        The frames tracked, e.g. ``"100:600"``.
    channel : {"grey", "r", "g", "b"}, optional
        A colour recording's luminance (default) or one channel.
    search : int, optional
        DIC only: the integer-pixel search's reach [px] where a subset's match fails
        or it moves more than a pixel (default
        :func:`~trussnb.method.dic.default_search` of the subset).

    Returns
    -------
    xarray.Dataset
        ``displacement_px`` (time, point, axis) [px], axis = [u, v], time in
        seconds from the frame rate, relative to the first frame.

    Raises
    ------
    trussnb.method.tracking.TrackingError
        A point has no valid frame (unless ``allow_lost``), or as
        :func:`~trussnb.stages.video_tracking.track_video`; nothing is written.

    Examples
    --------
    A blob moving 0.5 px a frame to the right, its point clicked in a CSV, the
    result written as netCDF (all in a temporary folder):

    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from trussnb import open_dataset, track_points_file, tracking_settings
    >>> from trussnb.io.video import VideoWriter
    >>> yy, xx = np.mgrid[0:96, 0:128]
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     video, points = Path(tmp) / "blob.avi", Path(tmp) / "points.csv"
    ...     with VideoWriter(video, 30.0, (128, 96), codec="ffv1") as vw:
    ...         for k in range(10):
    ...             blob = np.exp(-((xx - 64 - 0.5 * k) ** 2 + (yy - 48) ** 2) / 32.0)
    ...             vw.write((40 + 180 * blob).astype(np.uint8))
    ...     _ = points.write_text("label,u,v\\nblob,64,48\\n")
    ...     settings = tracking_settings(None, 128, roi_size=31, win_size=15)
    ...     ds = track_points_file(video, points, Path(tmp) / "blob.nc", settings=settings,
    ...                            progress=False)
    ...     stored = open_dataset(Path(tmp) / "blob.nc")
    >>> stored.displacement_px.sel(point="blob", axis="u").values.round(1).tolist()
    [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5]
    """
    pts = read_points(points_csv)
    reader = reader_options(fps, frames, channel)
    if settings is None:
        with VideoReader(video, **reader) as v:
            settings = tracking_settings(None, v.width)
    model = camera_model or schema_defaults("compensation")["camera_model"]
    if search is not None and settings.detector != "DIC":
        raise TrackingError(f"search is the DIC tracker's integer-pixel search; the "
                            f"detector is {settings.detector!r}")
    ds = _track(video, pts.uv, pts.labels, settings, progress=progress, allow_short=allow_short,
                search=search, **reader)
    _refuse_lost(ds, allow_lost)
    if readout_s > 0:
        with VideoReader(video, **reader) as v:
            ds = rolling_shutter_correction(ds, readout_s, v.height)
    if fixed is not None:
        ds = remove_camera_motion(ds, video, fixed, settings=settings, allow_short=allow_short,
                                  model=model, readout_s=readout_s, reader=reader)
    if out is not None:
        name = f"array {np.shape(video)}" if isinstance(video, np.ndarray) else str(video)
        cv.write_dataset(ds, out, settings={"tracking": asdict(settings),
                                            "video": name, "points": str(points_csv),
                                            "fixed": str(fixed or ""),
                                            "reader": {k: str(v) for k, v in reader.items()},
                                            "compensation": {"camera_model": model,
                                                             "readout_s": readout_s}})
    return ds

