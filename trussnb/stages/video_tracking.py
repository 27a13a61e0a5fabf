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
from trussnb.io.progress import bar as progress_bar
from trussnb.io.video import VideoError, VideoReader
from trussnb.method.dic import match_subsets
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


def track_video(video: str | Path, points_uv: np.ndarray, labels: list[str], *,
                settings: TrackingSettings, progress: bool = True,
                max_frames: int | None = None, allow_short: bool = False,
                rois: dict | None = None) -> xr.Dataset:
    """Track ROIs around ``points_uv`` through ``video`` (§2.2, Eq. 6–9).

    Frames are streamed (one in memory besides the reference) through
    :func:`trussnb.method.tracking.track_frames`; the result grows only by the
    tracks themselves. A video that decodes fewer frames than its container
    declares (a truncated or damaged file) is refused unless ``allow_short``;
    the tolerance, 2 frames or 1 %, covers containers whose count is an
    estimate from the duration (some MP4). The counts are kept as the
    attributes ``frames_declared`` and ``frames_decoded``.

    Parameters
    ----------
    video : str or Path
        The video file.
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

    Returns
    -------
    xarray.Dataset
        ``track`` (time, feature, axis) [px]: feature positions;
        ``feature_point`` (feature): the point whose ROI holds it;
        ``kept`` (feature); ``dropped_by`` (feature): '', 'lost', 'rmse' or
        'svd'; ``similarity`` (feature): Γ of Eq. 9 [1]; ``reference_uv``
        (point, axis) [px]: the ROI centres; ``displacement_px``
        (time, point, axis) [px]: mean of the kept tracks relative to frame 0
        (NaN, with a warning, where a point has none). Coordinate ``time`` [s]
        from the video's frame rate; attributes ``video``, ``fps``,
        ``frames_declared``, ``frames_decoded`` and ``tracking_settings``.

    Raises
    ------
    TrackingError
        ``labels`` and ``points_uv`` differ in length, or a point or its ROI
        lies (partly) outside the frame.
    VideoError
        The video has no frame or only one, or it decodes fewer frames than it
        declares and ``allow_short`` is not set.

    Warns
    -----
    UserWarning
        A point's ROI has no feature, or every track of a point was lost or
        filtered out (its displacement is NaN); a short video is tracked with
        ``allow_short``.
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
    reader = VideoReader(video)
    frames = iter(reader)
    ref = next(frames, None)
    if ref is None:
        raise VideoError(f"{video}: the video has no frame")
    n_total = reader.n_frames if max_frames is None else min(reader.n_frames, max_frames)
    bar = progress_bar(total=n_total, initial=1, desc=f"track {Path(video).name}",
                       unit="frame", progress=progress)
    with _Prefetch(frames) as ahead:
        t = track_frames(_counted(ref, ahead, bar, max_frames), pts, labels, settings=s,
                         rois=rois)
    bar.close()
    reader.close()
    decoded = len(t.track)
    if decoded < 2:
        raise VideoError(f"{video}: the video has one frame; tracking needs at least two")
    _check_count(video, reader, decoded, max_frames, allow_short)
    owner = t.feature_point
    time = np.arange(decoded) / reader.fps
    return xr.Dataset(
        {"track": (("time", "feature", "axis"), t.track.astype(np.float32),
                   cv.attrs("px", "feature position (u column, v row)")),
         "feature_point": ("feature", np.asarray(labels, dtype=object)[owner] if len(owner)
                           else np.zeros(0, object), cv.attrs("1", "point whose ROI holds it")),
         "kept": ("feature", t.kept, cv.attrs("1", "used in the point's mean")),
         "dropped_by": ("feature", t.dropped_by, cv.attrs("1", "why it was dropped")),
         "similarity": ("feature", t.similarity, cv.attrs("1", "SVD similarity index (Eq. 9)")),
         "reference_uv": (("point", "axis"), pts, cv.attrs("px", "ROI centre (frame 0)")),
         "displacement_px": (("time", "point", "axis"), t.displacement,
                             cv.attrs("px", "mean displacement of the kept tracks"))},
        coords={"time": ("time", time, cv.attrs("s", "time from the video's frame rate")),
                "feature": ("feature", np.arange(len(owner)), cv.attrs("1", "feature number")),
                "point": ("point", labels, cv.attrs("1", "tracked point")),
                "axis": ("axis", ["u", "v"], cv.attrs("1", "pixel axis (u column, v row)"))},
        attrs={"video": str(video), "fps": reader.fps, "frames_declared": reader.n_frames,
               "frames_decoded": decoded,
               "tracking_settings": json.dumps(asdict(s)),
               **({"rois": json.dumps({k: [float(x) for x in v] for k, v in rois.items()})}
                  if rois else {})})


def track_subsets(video, points_uv: np.ndarray, labels, *, subset: int, max_iter: int = 40,
                  tol: float = 1e-5, progress: bool = True) -> xr.Dataset:
    """Track points through a video by subset matching (DIC), always against frame 0.

    The frames are streamed through :func:`trussnb.method.dic.match_subsets`.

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

    Returns
    -------
    xarray.Dataset
        ``displacement_px`` (time, point, axis) [px] of each point relative to
        frame 0 (NaN where a match failed); ``zncc``, ``iterations`` and
        ``converged`` (time, point); ``reference_uv`` (point, axis) [px].

    Raises
    ------
    DICError
        A subset has no texture or leaves the first frame.
    VideoError
        The video cannot be read or has no frame.
    """
    pts = np.asarray(points_uv, float).reshape(-1, 2)
    labels = [str(x) for x in labels]
    with VideoReader(video) as reader:
        frames = iter(reader)
        first = next(frames, None)
        if first is None:
            raise VideoError(f"{video}: the video has no frame")
        bar = progress_bar(total=reader.n_frames, desc=f"DIC {len(pts)} subsets",
                           unit="frame", progress=progress, initial=1)
        m = match_subsets(_counted(first, frames, bar, None), pts, labels, subset=subset,
                          max_iter=max_iter, tol=tol)
        bar.close()
        fps = reader.fps
    time = np.arange(len(m.displacement)) / fps
    return xr.Dataset(
        {"displacement_px": (("time", "point", "axis"), m.displacement,
                             cv.attrs("px", "subset displacement (IC-GN, ZNSSD)")),
         "zncc": (("time", "point"), m.zncc, cv.attrs("1", "ZNCC of the match")),
         "iterations": (("time", "point"), m.iterations, cv.attrs("1", "IC-GN iterations")),
         "converged": (("time", "point"), m.converged, cv.attrs("1", "IC-GN converged")),
         "reference_uv": (("point", "axis"), pts, cv.attrs("px", "point in frame 0"))},
        coords={"time": ("time", time, cv.attrs("s", "time from the video's frame rate")),
                "point": ("point", labels, cv.attrs("1", "tracked point")),
                "axis": ("axis", ["u", "v"], cv.attrs("1", "pixel axis (u column, v row)"))},
        attrs={"video": str(video), "fps": fps, "subset": subset, "tracker": "IC-GN ZNSSD"})
