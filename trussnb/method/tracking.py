"""Feature tracking: the improved KLT of the paper's §2.2 (Eq. 1, 6–9).

For every point a fixed-size ROI is centred on it; features are found in the
ROI of the first frame by the minimum eigenvalue (Shi & Tomasi, "ME") or the
Harris measure ("HA"), refined to sub-pixel, and followed by pyramidal
Lucas–Kanade (OpenCV) **always against the first frame** (no drift from
chaining frame to frame). A track is *lost* when OpenCV's status drops or
the forward–backward error exceeds ``fb_max_px``; a lost track is left out
of its point's mean entirely (never averaged in for the frames it survived).

Two outlier filters then act on each ROI's surviving tracks:

* **RMSE band** (Eq. 6–7): R_i = sqrt(mean_t (d_i(t) − d̄(t))²), the RMS
  distance of track i from the ROI's mean track; kept if R_i < E[R] + σ_R
  (the paper's lower bound E[R] − σ_R < R_i is an option: it drops the
  tracks nearest the mean, see :func:`rmse_band_filter`).
* **SVD similarity** (Eq. 8–9): the displacement matrix d (t × N, both
  axes stacked) has first left singular vector U_m, the dominant motion;
  Γ_i = d_iᵀ U_m / ‖d_i‖ and a track is kept if |Γ_i| ≥ ``svd_min``.

The point's displacement is the mean of its kept tracks. Eq. 1's
out-of-plane rotation factor is :func:`rotation_factor`.
"""
from __future__ import annotations

import json
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np
import xarray as xr
from trussnb.io.progress import bar as progress_bar

from trussnb.io import conventions as cv
from trussnb.io.video import VideoError, VideoReader

__all__ = ["TrackingSettings", "TrackingError", "track_video", "rmse_band_filter",
           "svd_similarity", "rotation_factor", "apply_rotation_factor"]


class TrackingError(ValueError):
    """Tracking cannot start (bad video, point or ROI); the message names it."""


@dataclass(frozen=True)
class TrackingSettings:
    """KLT and filter settings (pixels of the video being tracked).

    No defaults here: they live in the parameter schema (``tracking.*`` of
    ``params/defaults.yaml``, in px of a 1920-wide image) and reach this
    class scaled to the video through
    :func:`trussnb.stages.track.tracking_settings`.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    roi_size : int
        ROI width and height [px] (odd), at least 5.
    detector : {"ME", "HA", "DIC"}
        Feature detector: minimum eigenvalue (Shi & Tomasi) or Harris.
    max_features : int
        Most features detected per ROI [1].
    quality_level : float
        For the detector [1]: OpenCV's ``qualityLevel``, the least corner
        measure kept as a fraction of the ROI's best.
    min_distance : float
        For the detector: least distance between two features [px].
    win_size : int
        LK window [px] (width and height).
    levels : int
        Pyramid levels [1] (OpenCV's ``maxLevel``).
    fb_max_px : float
        Largest forward–backward error of a kept track [px].
    rmse_filter : bool
        Switch the RMSE band filter (Eq. 6–7) on.
    rmse_two_sided : bool
        Eq. 7 with its lower bound (see :func:`rmse_band_filter`).
    svd_filter : bool
        Switch the SVD similarity filter (Eq. 8–9) on.
    svd_min : float
        Least |Γ| kept [1].

    Raises
    ------
    TrackingError
        ``detector`` is not "ME" or "HA", or ``roi_size`` is below 5 px.
    """

    roi_size: int
    detector: str
    max_features: int
    quality_level: float
    min_distance: float
    win_size: int
    levels: int
    fb_max_px: float
    rmse_filter: bool
    rmse_two_sided: bool
    svd_filter: bool
    svd_min: float

    def __post_init__(self):
        if self.detector not in ("ME", "HA", "DIC"):
            raise TrackingError(f"detector must be 'ME', 'HA' or 'DIC', not {self.detector!r}")
        if self.roi_size < 5:
            raise TrackingError(f"roi_size must be at least 5 px, got {self.roi_size}")


def _detect(ref: np.ndarray, center: np.ndarray, s: TrackingSettings, label: str,
            roi: tuple | None = None) -> np.ndarray:
    """Features (n, 2) as (u, v) inside the ROI centred on ``center`` (or inside the
    rectangle ``roi`` = (u0, v0, u1, v1) [px], the user's own)."""
    H, W = ref.shape
    if roi is None:
        half = s.roi_size // 2
        u0, v0 = int(round(center[0])) - half, int(round(center[1])) - half
        u1, v1 = u0 + s.roi_size, v0 + s.roi_size
        what = f"{s.roi_size}×{s.roi_size} px ROI"
    else:
        u0, v0, u1, v1 = (int(round(x)) for x in roi)
        what = f"ROI ({u0}, {v0})–({u1}, {v1})"
        if u1 - u0 < 5 or v1 - v0 < 5:
            raise TrackingError(f"the {what} of point {label} is smaller than 5×5 px")
    if not (0 <= center[0] <= W - 1 and 0 <= center[1] <= H - 1):
        raise TrackingError(f"point {label} at ({center[0]:.1f}, {center[1]:.1f}) is outside "
                            f"the {W}×{H} frame")
    if u0 < 0 or v0 < 0 or u1 > W or v1 > H:
        raise TrackingError(f"the {what} of point {label} is partly outside the {W}×{H} "
                            f"frame")
    # detect on the ROI with a 3 px border of context (the corner measure's
    # 5 × 5 block), keep the features inside the ROI, then refine on the frame
    pad = 3
    cu0, cv0 = max(u0 - pad, 0), max(v0 - pad, 0)
    crop = np.ascontiguousarray(ref[cv0:min(v1 + pad, H), cu0:min(u1 + pad, W)])
    mask = np.zeros_like(crop)
    mask[v0 - cv0:v1 - cv0, u0 - cu0:u1 - cu0] = 255
    pts = cv2.goodFeaturesToTrack(crop, s.max_features, s.quality_level, s.min_distance,
                                  mask=mask, blockSize=5, useHarrisDetector=s.detector == "HA",
                                  k=0.04)
    if pts is None:
        return np.zeros((0, 2), np.float32)
    pts = pts.reshape(-1, 2) + np.float32([cu0, cv0])
    pts = cv2.cornerSubPix(ref, pts.reshape(-1, 1, 2).astype(np.float32), (3, 3), (-1, -1),
                           (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 30, 0.001))
    return pts.reshape(-1, 2)


class _Prefetch:
    """Decode ahead in a thread (OpenCV releases the GIL) while KLT runs.

    A context manager: on exit the thread is stopped and joined *before*
    the caller releases the video, even when the loop ends early.
    """

    def __init__(self, frames, depth: int = 4):
        import queue
        import threading

        self._q: queue.Queue = queue.Queue(maxsize=depth)
        self._stop = threading.Event()
        self._done = object()
        self._frames = frames
        self._t = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        import queue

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
        import queue

        self._stop.set()
        while self._t.is_alive():
            try:
                self._q.get(timeout=0.1)
            except queue.Empty:
                pass
        self._t.join()


def rmse_band_filter(d: np.ndarray, *, two_sided: bool = False) -> np.ndarray:
    """Eq. 6–7 keep mask for the tracks of one ROI.

    R_i (Eq. 6) is the RMS distance of track i from the ROI's mean track.
    ``two_sided=True`` is Eq. 7 as printed, E[R] − σ_R < R_i < E[R] + σ_R;
    its lower bound drops the tracks *closest* to the mean, which are the
    best ones whenever the outliers are few and far (they inflate E[R] and
    σ_R), so by default only the upper bound is applied. With fewer than
    three tracks all are kept.

    Parameters
    ----------
    d : ndarray, shape (t, N, 2)
        Tracks d_i(t) of the ROI's N features [px], (u column, v row), e.g.
        their displacements relative to frame 0.
    two_sided : bool, optional
        Apply Eq. 7's lower bound too.

    Returns
    -------
    keep : ndarray of bool, shape (N,)
        True for the tracks kept.
    """
    mean = d.mean(axis=1, keepdims=True)
    R = np.sqrt(np.mean(np.sum((d - mean) ** 2, axis=2), axis=0))
    if len(R) < 3:
        return np.ones(len(R), bool)
    ER, sR = R.mean(), R.std(ddof=1)
    keep = R < ER + sR
    if two_sided:
        keep &= R > ER - sR
    return keep


def svd_similarity(d: np.ndarray) -> np.ndarray:
    """Eq. 8–9: Γ_i of tracks d (t, N, 2); both axes stacked in time.

    Parameters
    ----------
    d : ndarray, shape (t, N, 2)
        Displacements of the ROI's N tracks [px], (u column, v row).

    Returns
    -------
    gamma : ndarray, shape (N,)
        Γ_i = d_iᵀ U_m / ‖d_i‖ [1], in [−1, 1] (0 for a track that does not
        move); its sign is that of U_m, which the SVD leaves open.
    """
    t, n, _ = d.shape
    D = np.concatenate([d[:, :, 0], d[:, :, 1]], axis=0)  # (2t, N)
    U, _, _ = np.linalg.svd(D, full_matrices=False)
    um = U[:, 0]
    norm = np.linalg.norm(D, axis=0)
    return np.where(norm > 0, (D.T @ um) / np.maximum(norm, 1e-300), 0.0)


def rotation_factor(bottom_uv: np.ndarray, top_uv: np.ndarray) -> np.ndarray:
    """Eq. 1's y′/y per frame from a bottom and a top point of one station.

    The image height of the member between them in each frame over its
    height in the first frame (≈ 1 − H tanθ / Z); divide a measured pixel
    response by it to remove the out-of-plane rotation.

    Parameters
    ----------
    bottom_uv, top_uv : array_like, shape (t, 2)
        Tracked pixel positions of the bottom and the top point [px],
        (u column, v row).

    Returns
    -------
    factor : ndarray, shape (t,)
        The factor y′/y [1], 1 in the first frame.
    """
    h = np.linalg.norm(np.asarray(top_uv) - np.asarray(bottom_uv), axis=1)
    return h / h[0]


def track_video(video: str | Path, points_uv: np.ndarray, labels: list[str], *,
                settings: TrackingSettings, progress: bool = True,
                max_frames: int | None = None, allow_short: bool = False,
                rois: dict | None = None) -> xr.Dataset:
    """Track ROIs around ``points_uv`` through ``video`` (§2.2, Eq. 6–9).

    Frames are streamed (one in memory besides the reference); the result
    grows only by the tracks themselves. A video that decodes fewer frames
    than its container declares (a truncated or damaged file) is refused
    unless ``allow_short``; the tolerance, 2 frames or 1 %, covers
    containers whose count is an estimate from the duration (some MP4). The
    counts are kept as the attributes ``frames_declared`` and
    ``frames_decoded``.

    Parameters
    ----------
    video : str or Path
        The video file.
    points_uv : array_like, shape (n, 2)
        ROI centres in the first frame [px], (u column, v row).
    labels : list of str, length n
        The points' names.
    settings : TrackingSettings
        KLT and filter settings, in px of this video.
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
                            "trussnb.method.dic.track_subsets (the stages choose for you)")
    pts = np.asarray(points_uv, float).reshape(-1, 2)
    labels = [str(x) for x in labels]
    if len(labels) != len(pts):
        raise TrackingError(f"{len(pts)} points but {len(labels)} labels")
    reader = VideoReader(video)
    frames = iter(reader)
    ref = next(frames, None)
    if ref is None:
        raise VideoError(f"{video}: the video has no frame")
    feats, owner = [], []
    for k, (c, lab) in enumerate(zip(pts, labels)):
        f = _detect(ref, c, s, lab, (rois or {}).get(lab))
        if len(f) == 0:
            warnings.warn(f"no feature found in the ROI of point {lab}; its displacement "
                          f"is NaN", stacklevel=2)
        feats.append(f)
        owner += [k] * len(f)
    p0 = np.concatenate(feats).astype(np.float32).reshape(-1, 1, 2) if owner else \
        np.zeros((0, 1, 2), np.float32)
    owner = np.asarray(owner, int)
    lk = dict(winSize=(s.win_size, s.win_size), maxLevel=s.levels,
              criteria=(cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 40, 0.001))
    n_total = reader.n_frames if max_frames is None else min(reader.n_frames, max_frames)
    tracks = [p0.reshape(-1, 2).copy()]
    alive = np.ones(len(p0), bool)
    bar = progress_bar(total=n_total, initial=1, desc=f"track {Path(video).name}",
                       unit="frame", progress=progress)
    with _Prefetch(frames) as ahead:
        for i, frame in enumerate(ahead, start=1):
            if max_frames is not None and i >= max_frames:
                break
            if len(p0):
                p1, st, _ = cv2.calcOpticalFlowPyrLK(ref, frame, p0, None, **lk)
                pb, stb, _ = cv2.calcOpticalFlowPyrLK(frame, ref, p1, None, **lk)
                fb = np.linalg.norm((pb - p0).reshape(-1, 2), axis=1)
                alive &= (st.ravel() == 1) & (stb.ravel() == 1) & (fb <= s.fb_max_px)
                tracks.append(p1.reshape(-1, 2).copy())
            else:
                tracks.append(np.zeros((0, 2), np.float32))
            bar.update(1)
    bar.close()
    reader.close()
    if len(tracks) < 2:
        raise VideoError(f"{video}: the video has one frame; tracking needs at least two")
    declared, decoded = reader.n_frames, len(tracks)
    if max_frames is None and declared - decoded > max(2, 0.01 * declared):
        msg = (f"{video}: {decoded} frames decode but the container declares {declared}; "
               f"the file may be truncated or damaged")
        if not allow_short:
            raise VideoError(msg + f"; to track the {decoded} that exist: allow_short=True "
                                   f"(track_video, track_points_file), --allow-short (the "
                                   f"track command), or the parameter video.allow_short "
                                   f"(a case's YAML, or --set video.allow_short=true for a "
                                   f"batch)")
        warnings.warn(msg + f"; tracking the {decoded} that exist", stacklevel=2)
    T = np.stack(tracks).astype(np.float64)                     # (time, feature, 2)
    dropped = np.where(alive, "", "lost").astype(object)
    gamma = np.full(len(owner), np.nan)
    disp = np.full((len(T), len(pts), 2), np.nan)
    for k, lab in enumerate(labels):
        idx = np.flatnonzero((owner == k) & alive)
        if len(idx):
            d = T[:, idx] - T[0, idx]
            keep = np.ones(len(idx), bool)
            if s.rmse_filter:
                band = rmse_band_filter(d, two_sided=s.rmse_two_sided)
                dropped[idx[~band]] = "rmse"
                keep &= band
            g = svd_similarity(d) if len(idx) else np.zeros(0)
            gamma[idx] = g
            if s.svd_filter:
                sim = np.abs(g) >= s.svd_min
                dropped[idx[keep & ~sim]] = "svd"
                keep &= sim
            idx = idx[keep]
        if len(idx):
            disp[:, k] = np.mean(T[:, idx] - T[0, idx], axis=1)
        elif np.any(owner == k):
            warnings.warn(f"every track of point {lab} was lost or filtered out; its "
                          f"displacement is NaN", stacklevel=2)
    kept = dropped == ""
    time = np.arange(len(T)) / reader.fps
    return xr.Dataset(
        {"track": (("time", "feature", "axis"), T.astype(np.float32),
                   cv.attrs("px", "feature position (u column, v row)")),
         "feature_point": ("feature", np.asarray(labels, dtype=object)[owner] if len(owner)
                           else np.zeros(0, object), cv.attrs("1", "point whose ROI holds it")),
         "kept": ("feature", kept, cv.attrs("1", "used in the point's mean")),
         "dropped_by": ("feature", dropped.astype(str), cv.attrs("1", "why it was dropped")),
         "similarity": ("feature", gamma, cv.attrs("1", "SVD similarity index (Eq. 9)")),
         "reference_uv": (("point", "axis"), pts, cv.attrs("px", "ROI centre (frame 0)")),
         "displacement_px": (("time", "point", "axis"), disp,
                             cv.attrs("px", "mean displacement of the kept tracks"))},
        coords={"time": ("time", time, cv.attrs("s", "time from the video's frame rate")),
                "feature": ("feature", np.arange(len(owner)), cv.attrs("1", "feature number")),
                "point": ("point", labels, cv.attrs("1", "tracked point")),
                "axis": ("axis", ["u", "v"], cv.attrs("1", "pixel axis (u column, v row)"))},
        attrs={"video": str(video), "fps": reader.fps, "frames_declared": declared,
               "frames_decoded": decoded,
               "tracking_settings": json.dumps(asdict(s)),
               **({"rois": json.dumps({k: [float(x) for x in v] for k, v in rois.items()})}
                  if rois else {})})


def apply_rotation_factor(ds: xr.Dataset, pairs: list[tuple[str, str]]) -> xr.Dataset:
    """Eq. 1: divide each point's pixel response by its station's y′/y factor.

    The factor is :func:`rotation_factor` of the tracked positions of a
    station's bottom and top point and applies to both. The measured
    response is kept as ``displacement_px_measured``; ``rotation_factor``
    (time, point) is added.

    Parameters
    ----------
    ds : xarray.Dataset
        Output of :func:`track_video` (``reference_uv`` and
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
