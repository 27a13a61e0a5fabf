"""A video file through the trackers: frames streamed in, a dataset out.

The trackers themselves work on arrays (:func:`trussnb.method.tracking.track_frames`,
KLT features; :func:`trussnb.method.dic.match_subsets`, DIC subsets). Here a
video is opened (:class:`trussnb.io.video.VideoReader`), decoded ahead in a
thread while the tracker runs, checked against the frame count its container
declares, and the result becomes the tracking dataset stages 03–05 read
(``displacement_px`` (time, point, axis) [px], time from the frame rate).
"""
from __future__ import annotations

import json
import queue
import threading
import warnings
from dataclasses import asdict
from pathlib import Path

import numpy as np
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.io.method_params import TrackingParams
from trussnb.io.params import default_params
from trussnb.io.progress import bar as progress_bar
from trussnb.io.video import VideoError, VideoReader
from trussnb.method.tracking import TrackingError, TrackingSettings, track_frames

__all__ = ["track_video", "track_subsets"]


class _Prefetch:
    """Decode ahead in a thread (OpenCV releases the GIL) while the tracker runs.

    A context manager: on exit the thread is stopped and joined *before*
    the caller releases the video, even when the loop ends early.
    """

    def __init__(self, frames, depth: int = 4):
        self._q: queue.Queue = queue.Queue(maxsize=depth)
        self._stop = threading.Event()
        self._done = object()
        self._frames = frames
        self._t = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        try:
            for f in self._frames:
                while not self._stop.is_set():
                    try:
                        self._q.put(f, timeout=0.1)
                        break
                    except queue.Full:
                        continue
                if self._stop.is_set():
                    return
        finally:
            self._q.put(self._done)

    def __enter__(self):
        self._t.start()
        return self

    def __iter__(self):
        while (item := self._q.get()) is not self._done:
            yield item

    def __exit__(self, *exc):
        self._stop.set()
        while self._t.is_alive():
            try:
                self._q.get(timeout=0.1)
            except queue.Empty:
                pass
        self._t.join()


def _counted(ref, frames, bar, max_frames: int | None):
    """``ref``, then ``frames`` up to ``max_frames`` in all, each ticking ``bar``."""
    yield ref
    for i, frame in enumerate(frames, start=1):
        if max_frames is not None and i >= max_frames:
            return
        yield frame
        bar.update(1)


def _check_count(video, reader: VideoReader, decoded: int, max_frames: int | None,
                 allow_short: bool) -> None:
    """Refuse (or, with ``allow_short``, warn of) a video that decodes short of its count."""
    declared = reader.n_frames
    if max_frames is None and declared - decoded > max(2, 0.01 * declared):
        msg = (f"{video}: {decoded} frames decode but the container declares {declared}; "
               f"the file may be truncated or damaged")
        if not allow_short:
            raise VideoError(msg + f"; to track the {decoded} that exist: allow_short=True "
                                   f"(track_video, track_points_file), --allow-short (the "
                                   f"track command), or the parameter video.allow_short "
                                   f"(a case's YAML, or --set video.allow_short=true for a "
                                   f"batch)")
        warnings.warn(msg + f"; tracking the {decoded} that exist", stacklevel=3)


def _name(video) -> str:
    """A recording's name for messages (an array's shape)."""
    if isinstance(video, np.ndarray):
        return f"array {video.shape}"
    return Path(video).name


def _eight_bit(reader: VideoReader, video, ref_float: np.ndarray):
    """The mapping OpenCV's LK needs for a recording deeper than 8 bits: frame 0's
    0.1–99.9 % grey range onto 0–255, the same for every frame (linear, clipped):
    (function float frame → uint8 frame, (lo, hi) [8-bit-level units])."""
    lo, hi = (float(x) for x in np.percentile(ref_float, (0.1, 99.9)))
    if not hi > lo:
        hi = lo + 1.0
    k = 255.0 / (hi - lo)

    def to_uint8(f):
        return np.clip(np.rint((f - lo) * k), 0, 255).astype(np.uint8)
    return to_uint8, (lo, hi)


def track_video(video, points_uv: np.ndarray, labels: list[str], *,
                settings: TrackingSettings, progress: bool = True,
                max_frames: int | None = None, allow_short: bool = False,
                rois: dict | None = None, fps: float | None = None, frames=None,
                channel: str | None = None, masks: dict | None = None) -> xr.Dataset:
    """Track ROIs around ``points_uv`` through a recording (§2.2, Eq. 6–9).

    Frames are streamed (one in memory besides the reference) through
    :func:`trussnb.method.tracking.track_frames`; the result grows only by the
    tracks themselves. Any recording :class:`~trussnb.io.video.VideoReader` reads
    will do (a video file, a Photron or Phantom recording, an image sequence, an
    array). A recording deeper than 8 bits reaches OpenCV's LK (which takes 8-bit
    frames) through frame 0's grey range mapped linearly onto 0–255, the same for
    every frame (attribute ``klt_levels``). A video that decodes fewer frames than
    its container declares (a truncated or damaged file) is refused unless
    ``allow_short``; the tolerance, 2 frames or 1 %, covers containers whose count is
    an estimate from the duration (some MP4). The counts are kept as the attributes
    ``frames_declared`` and ``frames_decoded``.

    A feature is used in the frames where it is valid (a lost frame does not drop
    it); a blank or repeated frame is skipped (NaN there, ``frame_status``); a ROI
    that is an edge has its undetermined axis NaN (``determined``). Each point's
    share of measured frames is ``valid_fraction``, with a warning below 90 %.

    Parameters
    ----------
    video : str, Path or ndarray
        The recording, or its frames as an array (time, height, width[, 3]) with
        ``fps``.
    points_uv : array_like, shape (n, 2)
        ROI centres in the first frame [px], (u column, v row).
    labels : list of str, length n
        The points' names.
    settings : TrackingSettings
        KLT and filter settings, in px of this video
        (:func:`trussnb.stages.track.tracking_settings`).
    progress : bool, optional
        Show a progress bar over the frames.
    max_frames : int, optional
        Track at most this many frames [1], the first included (default: all).
    allow_short : bool, optional
        Track a video that decodes fewer frames than it declares (with a
        warning) instead of refusing it.
    rois : dict, optional
        label → (u0, v0, u1, v1) [px]: a point's own ROI rectangle (e.g. drawn
        in the picking widget), instead of the ``settings.roi_size`` square
        centred on it; its displacement is still the mean of its ROI's kept
        tracks.
    fps : float, optional
        Frame rate [1/s], over the recording's own (required for an array or an
        image sequence).
    frames : slice or str, optional
        The frames tracked, e.g. ``"100:600"`` (:class:`~trussnb.io.video.VideoReader`).
    channel : {"grey", "r", "g", "b"}, optional
        A colour recording's luminance (default) or one channel.
    masks : dict, optional
        label → ndarray of bool, shape (height, width): a point's features are
        detected only where its mask is True (e.g. its members' pixels,
        :func:`trussnb.method.member_masks.sensor_masks`); the dataset then has
        ``mask_pixels`` (point), each mask's pixel count (−1: none given).

    Returns
    -------
    xarray.Dataset
        ``track`` (time, feature, axis) [px]: feature positions; ``valid`` (time,
        feature): a measurement there; ``feature_point`` (feature): the point whose
        ROI holds it; ``kept`` (feature); ``dropped_by`` (feature): '', 'lost',
        'static', 'rmse' or 'svd'; ``similarity`` (feature): Γ of Eq. 9 [1];
        ``keyframe`` (feature): the frame it was detected in (0, or a re-detection's);
        ``reference_uv`` (point, axis) [px]: the ROI centres; ``displacement_px``
        (time, point, axis) [px]: mean of the kept tracks relative to frame 0, the
        re-detected features joined on their overlap (NaN, with a warning, where a
        point has none); ``displacement_se`` (time, point, axis) [px], its predicted
        standard error; ``valid_fraction``, ``reseeds``, ``redetections`` and
        ``determined`` (point[, axis]); ``frame_status`` (time). Coordinate ``time``
        [s] from the frame rate; attributes ``video``, ``fps``, ``fps_source``,
        ``bit_depth``, ``frames_declared``, ``frames_decoded``, ``frames_skipped``,
        ``noise_level`` [levels] and ``tracking_settings``.

    Raises
    ------
    TrackingError
        ``labels`` and ``points_uv`` differ in length, or a point or its ROI
        lies outside the frame.
    VideoError
        The recording cannot be read, has no frame or only one, or it decodes fewer
        frames than it declares and ``allow_short`` is not set.

    Warns
    -----
    UserWarning
        A point's ROI has no feature, or every track of a point was lost or
        filtered out (its displacement is NaN); a point measured in fewer than 90 %
        of the frames; a ROI that is an edge or was clipped at the frame's edge; a
        short video tracked with ``allow_short``.

    Examples
    --------
    A bright blob moving 0.5 px a frame to the right, ten frames of a lossless
    video in a temporary folder:

    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from trussnb import track_video, tracking_settings
    >>> from trussnb.io.video import VideoWriter
    >>> yy, xx = np.mgrid[0:96, 0:128]
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp) / "blob.avi"
    ...     with VideoWriter(path, 30.0, (128, 96), codec="ffv1") as vw:
    ...         for k in range(10):
    ...             blob = np.exp(-((xx - 64 - 0.5 * k) ** 2 + (yy - 48) ** 2) / 32.0)
    ...             vw.write((40 + 180 * blob).astype(np.uint8))
    ...     ds = track_video(path, [[64, 48]], ["blob"], progress=False,
    ...                      settings=tracking_settings(None, 128, roi_size=31, win_size=15))
    >>> ds.displacement_px.sel(point="blob", axis="u").values.round(1).tolist()
    [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5]
    >>> round(float(ds.time[-1]), 3), ds.attrs["fps"]          # time [s] from the rate
    (0.3, 30.0)
    """
    s = settings
    if s.detector == "DIC":
        raise TrackingError("detector 'DIC' is subset matching, not features: use "
                            "trussnb.stages.video_tracking.track_subsets (the stages choose "
                            "for you)")
    pts = np.asarray(points_uv, float).reshape(-1, 2)
    labels = [str(x) for x in labels]
    if len(labels) != len(pts):
        raise TrackingError(f"{len(pts)} points but {len(labels)} labels")
    opts = dict(fps=fps, frames=frames, channel=channel)
    reader = VideoReader(video, **opts)
    convert, levels = None, None
    if reader.bit_depth > 8:              # full depth in, mapped once onto LK's 8 bits
        reader.close()
        reader = VideoReader(video, dtype="float32", **opts)
    frames_in = iter(reader)
    ref = next(frames_in, None)
    if ref is None:
        raise VideoError(f"{_name(video)}: the video has no frame")
    if reader.bit_depth > 8:
        convert, levels = _eight_bit(reader, video, ref)
        ref = convert(ref)
        frames_in = map(convert, frames_in)
    n_total = reader.n_frames if max_frames is None else min(reader.n_frames, max_frames)
    bar = progress_bar(total=n_total, initial=1, desc=f"track {_name(video)}",
                       unit="frame", progress=progress)
    with _Prefetch(frames_in) as ahead:
        t = track_frames(_counted(ref, ahead, bar, max_frames), pts, labels, settings=s,
                         rois=rois, masks=masks)
    bar.close()
    reader.close()
    decoded = len(t.track)
    if decoded < 2:
        raise VideoError(f"{_name(video)}: the video has one frame; tracking needs at least "
                         f"two")
    _check_count(_name(video), reader, decoded, max_frames, allow_short)
    share = t.valid_fraction
    low = [f"{lab} ({100 * v:.0f} %)" for lab, v in zip(labels, share) if 0 < v < 0.9]
    if low:
        warnings.warn(f"{len(low)} point(s) measured in fewer than 90 % of the frames: "
                      f"{', '.join(low)}", stacklevel=2)
    again = [f"{lab} ({n}×)" for lab, n in zip(labels, t.redetections) if n]
    if again:
        warnings.warn(f"new features were detected for {len(again)} point(s) whose own were "
                      f"lost: {', '.join(again)}; each join adds its offset's error, and a "
                      f"chain of them can drift (tracking.redetect)", stacklevel=2)
    skipped = {w: int(np.sum(t.frame_status == w)) for w in ("blank", "repeated")}
    owner = t.feature_point
    time = np.arange(decoded) / reader.fps
    extra = {}
    if skipped["blank"] or skipped["repeated"]:
        extra["frame_status"] = ("time", t.frame_status,
                                 cv.attrs("1", "why a frame was skipped ('': tracked)"))
    if masks:
        extra["mask_pixels"] = ("point", np.array([np.count_nonzero(masks[lab]) if lab in masks
                                                   else -1 for lab in labels], int),
                                cv.attrs("1", "pixels of the point's mask its features were "
                                              "detected on (-1: no mask, the whole ROI)"))
    return xr.Dataset(
        {"track": (("time", "feature", "axis"), t.track.astype(np.float32),
                   cv.attrs("px", "feature position (u column, v row)")),
         "valid": (("time", "feature"), t.valid,
                   cv.attrs("1", "the feature's position is a measurement in that frame")),
         "feature_point": ("feature", np.asarray(labels, dtype=object)[owner] if len(owner)
                           else np.zeros(0, object), cv.attrs("1", "point whose ROI holds it")),
         "kept": ("feature", t.kept, cv.attrs("1", "used in the point's mean")),
         "dropped_by": ("feature", t.dropped_by, cv.attrs("1", "why it was dropped")),
         "similarity": ("feature", t.similarity, cv.attrs("1", "SVD similarity index (Eq. 9)")),
         "keyframe": ("feature", t.keyframe, cv.attrs("1", "frame the feature was detected "
                                                      "in and is tracked against")),
         "reference_uv": (("point", "axis"), pts, cv.attrs("px", "ROI centre (frame 0)")),
         "displacement_px": (("time", "point", "axis"), t.displacement,
                             cv.attrs("px", "mean displacement of the kept tracks")),
         "displacement_se": (("time", "point", "axis"), t.standard_error,
                             cv.attrs("px", "predicted standard error of the displacement "
                                      "(the features' gradients and the video's noise)")),
         "valid_fraction": ("point", share, cv.attrs("1", "share of the frames after the "
                                                     "first in which the point is measured")),
         "reseeds": ("point", t.reseeds, cv.attrs("1", "features found again after frames "
                                                  "where they were lost")),
         "redetections": ("point", t.redetections, cv.attrs("1", "times the point's features "
                                                            "were detected anew")),
         "determined": (("point", "axis"), t.determined,
                        cv.attrs("1", "the ROI's texture determines the axis (an edge "
                                 "determines one)")),
         **extra},
        coords={"time": ("time", time, cv.attrs("s", "time from the video's frame rate")),
                "feature": ("feature", np.arange(len(owner)), cv.attrs("1", "feature number")),
                "point": ("point", labels, cv.attrs("1", "tracked point")),
                "axis": ("axis", ["u", "v"], cv.attrs("1", "pixel axis (u column, v row)"))},
        attrs={"video": _name(video) if isinstance(video, np.ndarray) else str(video),
               "fps": reader.fps, "fps_source": reader.fps_source,
               "bit_depth": int(reader.bit_depth), "frames_declared": reader.n_frames,
               "frames_decoded": decoded, "frames_skipped_blank": skipped["blank"],
               "frames_skipped_repeated": skipped["repeated"],
               "noise_level": float(t.noise_level),
               "tracking_settings": json.dumps(asdict(s)),
               **({"klt_levels": [levels[0], levels[1]]} if levels else {}),
               **({"rois": json.dumps({k: [float(x) for x in v] for k, v in rois.items()})}
                  if rois else {})})


def _square_counts(masks: dict, labels, pts: np.ndarray, size: int) -> np.ndarray:
    """Each point's mask pixels in the ``size`` square centred on it (−1: no mask)."""
    half = size // 2
    out = []
    for lab, (u, v) in zip(labels, np.rint(pts).astype(int)):
        m = masks.get(lab)
        out.append(-1 if m is None else int(np.count_nonzero(
            m[max(v - half, 0):v + half + 1, max(u - half, 0):u + half + 1])))
    return np.array(out, int)


def track_subsets(video, points_uv: np.ndarray, labels, *, subset: int, max_iter: int = 40,
                  tol: float = 1e-5, progress: bool = True, search: int | None = None,
                  zncc_min: float = 0.9, min_subset: int = 11, fps: float | None = None,
                  frames=None, channel: str | None = None, shape: str | None = None,
                  masks: dict | None = None) -> xr.Dataset:
    """Track points through a video by subset matching (DIC), always against frame 0.

    The frames are read at their full bit depth (``VideoReader(...,
    dtype="float32")``, 8-bit-level units: an 8-bit video gives exactly its
    values) and streamed through :func:`trussnb.method.dic.match_subsets`, which
    searches for a subset within ``search`` px of its previous position where
    IC-GN from the previous warp fails or the subset moves more than a pixel, and
    clips a subset the frame's edge cuts.

    Parameters
    ----------
    video : path
        The video file.
    points_uv : ndarray, shape (point, 2)
        Points [px] (u column, v row) in frame 0.
    labels : sequence of str, length point
        The points' names.
    subset : int
        Subset size [px] (odd): ``tracking.roi_size_px`` scaled to the video
        (:func:`trussnb.stages.track.tracking_settings`).
    max_iter, tol : int, float
        As :func:`trussnb.method.dic.match_subset`'s.
    progress : bool
        Show a progress bar over the frames.
    search : int, optional
        Half-width [px] of the integer-pixel search around each subset's previous
        position; default ``max(3, subset // 4)``; 0 turns it off.
    zncc_min : float, optional
        A match below this ZNCC [1] (or not converged) has the search run or
        IC-GN's other start tried (default 0.9).
    min_subset : int, optional
        Smallest width and height [px] a subset clipped by the frame's edge may
        keep (default 11).
    fps : float, optional
        Frame rate [1/s], over the recording's own (required for an array or an
        image sequence).
    frames : slice or str, optional
        The frames tracked, e.g. ``"100:600"`` (:class:`~trussnb.io.video.VideoReader`).
    channel : {"grey", "r", "g", "b"}, optional
        A colour recording's luminance (default) or one channel.
    shape : {"affine", "translation"}, optional
        The subsets' shape function (default the schema's ``tracking.dic_shape``).
    masks : dict, optional
        label → ndarray of bool, shape (height, width): a subset matched over its
        mask's pixels only (ZNSSD over the mask, :class:`~trussnb.method.dic.ReferenceSubset`);
        the dataset then has ``mask_pixels`` (point), the pixels each subset used.

    Returns
    -------
    xarray.Dataset
        ``displacement_px`` (time, point, axis) [px] of each point relative to
        frame 0 (NaN where a match failed); ``zncc``, ``iterations`` and
        ``converged`` (time, point); ``reference_uv`` (point, axis) [px];
        ``std_error`` (point, axis) [px], each subset's predicted standard error
        of a frame's displacement (its gradients and the noise its matches show);
        ``periodic`` and ``twin_zncc`` (point): a texture that repeats within the
        search's reach, named in a warning; ``weight`` (point) [1/px²], the
        inverse variance (a tenth of it for a periodic subset). Attributes
        ``video``, ``fps``, ``subset``, ``search`` [px], ``shape``, ``tracker``.

    Raises
    ------
    DICError
        One line (a :class:`~trussnb.method.tracking.TrackingError`): a point
        outside the first frame, or whose subset leaves it with less than
        ``min_subset`` px each way inside; a subset with no texture (or texture
        in one direction only).
    VideoError
        The video cannot be read or has no frame.

    Warns
    -----
    UserWarning
        A subset was clipped by the frame's edge (naming the point and the
        clipped size); a subset's texture is periodic; a subset was lost in some
        frames (NaN there).
    """
    from trussnb.method.dic import default_search, match_subsets   # scipy: only for DIC

    if shape is None:
        shape = default_params(TrackingParams).dic_shape

    pts = np.asarray(points_uv, float).reshape(-1, 2)
    labels = [str(x) for x in labels]
    search = default_search(subset) if search is None else int(search)
    with VideoReader(video, dtype="float32", fps=fps, frames=frames,
                     channel=channel) as reader:
        stream = iter(reader)
        first = next(stream, None)
        if first is None:
            raise VideoError(f"{_name(video)}: the video has no frame")
        bar = progress_bar(total=reader.n_frames, desc=f"DIC {len(pts)} subsets",
                           unit="frame", progress=progress, initial=1)
        m = match_subsets(_counted(first, stream, bar, None), pts, labels, subset=subset,
                          max_iter=max_iter, tol=tol, search=search, zncc_min=zncc_min,
                          min_subset=min_subset, shape=shape, masks=masks)
        bar.close()
        fps = reader.fps
    time = np.arange(len(m.displacement)) / fps
    return xr.Dataset(
        {"displacement_px": (("time", "point", "axis"), m.displacement,
                             cv.attrs("px", "subset displacement (IC-GN, ZNSSD)")),
         "zncc": (("time", "point"), m.zncc, cv.attrs("1", "ZNCC of the match")),
         "iterations": (("time", "point"), m.iterations, cv.attrs("1", "IC-GN iterations")),
         "converged": (("time", "point"), m.converged, cv.attrs("1", "IC-GN converged")),
         "reference_uv": (("point", "axis"), pts, cv.attrs("px", "point in frame 0")),
         "std_error": (("point", "axis"), m.std_error,
                       cv.attrs("px", "predicted standard error of a frame's displacement")),
         "periodic": ("point", m.periodic, cv.attrs("1", "the texture repeats within the "
                                                   "search's reach")),
         "twin_zncc": ("point", m.twin_zncc, cv.attrs("1", "ZNCC of the autocorrelation's "
                                                     "highest secondary peak")),
         "weight": ("point", m.weight, cv.attrs("1/px^2", "inverse-variance weight")),
         **({"mask_pixels": ("point", _square_counts(masks, labels, pts, subset),
                             cv.attrs("1", "pixels of the subset's mask ZNSSD ran over "
                                           "(-1: the whole square)"))} if masks else {})},
        coords={"time": ("time", time, cv.attrs("s", "time from the video's frame rate")),
                "point": ("point", labels, cv.attrs("1", "tracked point")),
                "axis": ("axis", ["u", "v"], cv.attrs("1", "pixel axis (u column, v row)"))},
        attrs={"video": _name(video) if isinstance(video, np.ndarray) else str(video),
               "fps": fps, "subset": subset, "search": search, "shape": shape,
               "tracker": "IC-GN ZNSSD"})
