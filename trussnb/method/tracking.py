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

Everything here works on arrays (frames in, tracks out: :func:`track_frames`);
reading a video and building the dataset is
:func:`trussnb.stages.video_tracking.track_video`'s.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import cv2
import numpy as np

from trussnb.io.method_params import DETECTORS, TrackingParams

__all__ = ["TrackingSettings", "TrackingError", "FeatureTracks", "track_frames",
           "detect_features", "follow_features", "filter_tracks", "rmse_band_filter",
           "svd_similarity", "rotation_factor"]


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
        ``detector`` is not one of :data:`~trussnb.io.method_params.DETECTORS`, or
        ``roi_size`` is below 5 px.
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
        if self.detector not in DETECTORS:
            raise TrackingError(f"detector must be one of {', '.join(map(repr, DETECTORS))}, "
                                f"not {self.detector!r}")
        if self.roi_size < 5:
            raise TrackingError(f"roi_size must be at least 5 px, got {self.roi_size}")

    @classmethod
    def scaled(cls, params: TrackingParams, k: float, **overrides) -> "TrackingSettings":
        """The settings of a case's ``tracking.*`` for an image ``k`` times 1920 px wide.

        Sizes in px of a 1920-wide image (ROI, LK window: odd, at least 5 px; the
        least feature distance: at least 1 px) are scaled by ``k``; the rest are
        taken as they are, under their names here.

        Parameters
        ----------
        params : TrackingParams
            The schema section (:mod:`trussnb.io.method_params`).
        k : float
            Image width / 1920 [1].
        **overrides
            Fields of this class, in px of *this* image (not scaled).

        Returns
        -------
        TrackingSettings
        """
        odd = lambda x: max(5, int(round(x * k)) | 1)  # noqa: E731
        kw = dict(roi_size=odd(params.roi_size_px), detector=params.detector,
                  max_features=params.max_features, quality_level=params.quality_level,
                  min_distance=max(1.0, params.min_distance_px * k),
                  win_size=odd(params.win_size_px), levels=params.levels,
                  fb_max_px=params.fb_max_px, rmse_filter=params.rmse_filter,
                  rmse_two_sided=params.rmse_two_sided, svd_filter=params.svd_filter,
                  svd_min=params.svd_min)
        return cls(**{**kw, **overrides})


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


@dataclass(frozen=True)
class FeatureTracks:
    """The tracks of :func:`track_frames`, as plain arrays.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    track : ndarray, shape (time, feature, 2)
        Feature positions [px] (u column, v row), frame 0 first.
    feature_point : ndarray of int, shape (feature,)
        Index of the point whose ROI holds each feature.
    dropped_by : ndarray of str, shape (feature,)
        Why a feature was left out of its point's mean: '' (kept), 'lost',
        'rmse' (Eq. 6–7) or 'svd' (Eq. 8–9).
    similarity : ndarray, shape (feature,)
        Γ of Eq. 9 [1] (NaN for a lost feature).
    displacement : ndarray, shape (time, point, 2)
        Mean displacement of each point's kept tracks relative to frame 0 [px]
        (NaN where a point has none).
    reference_uv : ndarray, shape (point, 2)
        The ROI centres in frame 0 [px].
    """

    track: np.ndarray
    feature_point: np.ndarray
    dropped_by: np.ndarray
    similarity: np.ndarray
    displacement: np.ndarray
    reference_uv: np.ndarray

    @property
    def kept(self) -> np.ndarray:
        """Features used in their point's mean, shape (feature,) (bool)."""
        return self.dropped_by == ""


def detect_features(ref: np.ndarray, points_uv: np.ndarray, labels, settings: TrackingSettings,
                    *, rois: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Features in each point's ROI of the reference frame (§2.2's ME or HA detector).

    Parameters
    ----------
    ref : ndarray, shape (height, width), uint8
        The reference (first) frame.
    points_uv : ndarray, shape (point, 2)
        ROI centres [px] (u column, v row).
    labels : sequence of str, length point
        The points' names (for messages).
    settings : TrackingSettings
        ROI size, detector and its settings, in px of this frame.
    rois : dict, optional
        label → (u0, v0, u1, v1) [px]: a point's own ROI rectangle instead of
        the ``settings.roi_size`` square.

    Returns
    -------
    p0 : ndarray, shape (feature, 1, 2), float32
        Feature positions [px], as OpenCV's LK takes them.
    owner : ndarray of int, shape (feature,)
        Index of each feature's point.

    Raises
    ------
    TrackingError
        A point or its ROI lies (partly) outside the frame.

    Warns
    -----
    UserWarning
        A point's ROI has no feature.
    """
    feats, owner = [], []
    for k, (c, lab) in enumerate(zip(points_uv, labels)):
        f = _detect(ref, c, settings, lab, (rois or {}).get(lab))
        if len(f) == 0:
            warnings.warn(f"no feature found in the ROI of point {lab}; its displacement "
                          f"is NaN", stacklevel=3)
        feats.append(f)
        owner += [k] * len(f)
    p0 = np.concatenate(feats).astype(np.float32).reshape(-1, 1, 2) if owner else \
        np.zeros((0, 1, 2), np.float32)
    return p0, np.asarray(owner, int)


def follow_features(ref: np.ndarray, frames, p0: np.ndarray, settings: TrackingSettings
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Pyramidal Lucas–Kanade from the reference frame to every later frame.

    Always against the reference (no drift from chaining); a feature is lost
    for good when OpenCV's status drops or its forward–backward error exceeds
    ``settings.fb_max_px``.

    Parameters
    ----------
    ref : ndarray, shape (height, width), uint8
        The reference frame.
    frames : iterable of ndarray, shape (height, width), uint8
        The later frames, in order.
    p0 : ndarray, shape (feature, 1, 2), float32
        Features in ``ref`` [px] (:func:`detect_features`).
    settings : TrackingSettings
        LK window, pyramid levels and the forward–backward limit.

    Returns
    -------
    track : ndarray, shape (time, feature, 2), float64
        Positions [px], ``ref`` first (time = 1 + the frames given).
    alive : ndarray of bool, shape (feature,)
        Features never lost.
    """
    s = settings
    lk = dict(winSize=(s.win_size, s.win_size), maxLevel=s.levels,
              criteria=(cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 40, 0.001))
    tracks = [p0.reshape(-1, 2).copy()]
    alive = np.ones(len(p0), bool)
    for frame in frames:
        if len(p0):
            p1, st, _ = cv2.calcOpticalFlowPyrLK(ref, frame, p0, None, **lk)
            pb, stb, _ = cv2.calcOpticalFlowPyrLK(frame, ref, p1, None, **lk)
            fb = np.linalg.norm((pb - p0).reshape(-1, 2), axis=1)
            alive &= (st.ravel() == 1) & (stb.ravel() == 1) & (fb <= s.fb_max_px)
            tracks.append(p1.reshape(-1, 2).copy())
        else:
            tracks.append(np.zeros((0, 2), np.float32))
    return np.stack(tracks).astype(np.float64), alive


def filter_tracks(track: np.ndarray, owner: np.ndarray, alive: np.ndarray, labels,
                  settings: TrackingSettings) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each point's displacement: the mean of its tracks that pass Eq. 6–9's filters.

    Parameters
    ----------
    track : ndarray, shape (time, feature, 2)
        Feature positions [px] (:func:`follow_features`).
    owner : ndarray of int, shape (feature,)
        Index of each feature's point.
    alive : ndarray of bool, shape (feature,)
        Features never lost.
    labels : sequence of str, length point
        The points' names (for warnings).
    settings : TrackingSettings
        Which filters, and the SVD threshold.

    Returns
    -------
    dropped_by : ndarray of str, shape (feature,)
        '' (kept), 'lost', 'rmse' or 'svd'.
    similarity : ndarray, shape (feature,)
        Γ of Eq. 9 [1] (NaN for a lost feature).
    displacement : ndarray, shape (time, point, 2)
        Mean of the kept tracks relative to frame 0 [px] (NaN where none).

    Warns
    -----
    UserWarning
        Every track of a point was lost or filtered out.
    """
    s = settings
    T = track
    dropped = np.where(alive, "", "lost").astype(object)
    gamma = np.full(len(owner), np.nan)
    disp = np.full((len(T), len(labels), 2), np.nan)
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
                          f"displacement is NaN", stacklevel=3)
    return dropped.astype(str), gamma, disp


def track_frames(frames, points_uv: np.ndarray, labels, *, settings: TrackingSettings,
                 rois: dict | None = None) -> FeatureTracks:
    """Track ROIs around ``points_uv`` through grey frames (§2.2, Eq. 6–9), on arrays.

    :func:`detect_features` in the first frame, :func:`follow_features` through
    the rest, :func:`filter_tracks` on the result. A video file is tracked by
    :func:`trussnb.stages.video_tracking.track_video` (``trussnb.track_video``),
    which streams its frames through this function and builds the dataset.

    Parameters
    ----------
    frames : iterable of ndarray, shape (height, width), uint8
        The frames in order, the reference first (an array of shape
        (time, height, width) will do).
    points_uv : array_like, shape (point, 2)
        ROI centres in the first frame [px], (u column, v row).
    labels : sequence of str, length point
        The points' names.
    settings : TrackingSettings
        KLT and filter settings, in px of these frames.
    rois : dict, optional
        label → (u0, v0, u1, v1) [px]: a point's own ROI rectangle.

    Returns
    -------
    FeatureTracks
        The tracks, what dropped each, and the points' displacements [px].

    Raises
    ------
    TrackingError
        No frame, ``labels`` and ``points_uv`` differ in length, the detector
        is DIC (subsets, not features), or a point or its ROI lies (partly)
        outside the frame.

    Examples
    --------
    A bright square moved by (1.5, −0.5) px in the second frame:

    >>> import numpy as np
    >>> from scipy import ndimage
    >>> from trussnb.method.tracking import TrackingSettings, track_frames
    >>> rng = np.random.default_rng(0)
    >>> a = ndimage.gaussian_filter(rng.uniform(0, 255, (60, 60)), 2)
    >>> a = (255 * (a - a.min()) / np.ptp(a)).astype(np.uint8)
    >>> b = np.clip(ndimage.shift(a.astype(float), (-0.5, 1.5), order=3), 0, 255)
    >>> s = TrackingSettings(roi_size=21, detector="ME", max_features=20,
    ...     quality_level=0.01, min_distance=3, win_size=15, levels=2, fb_max_px=0.5,
    ...     rmse_filter=False, rmse_two_sided=False, svd_filter=False, svd_min=0.0)
    >>> t = track_frames([a, b.round().astype(np.uint8)], [[30, 30]], ["P"], settings=s)
    >>> np.round(t.displacement[1, 0], 1)
    array([ 1.5, -0.5])
    """
    s = settings
    if s.detector == "DIC":
        raise TrackingError("detector 'DIC' is subset matching, not features: use "
                            "trussnb.method.dic.match_subsets (the stages choose for you)")
    pts = np.asarray(points_uv, float).reshape(-1, 2)
    labels = [str(x) for x in labels]
    if len(labels) != len(pts):
        raise TrackingError(f"{len(pts)} points but {len(labels)} labels")
    frames = iter(frames)
    ref = next(frames, None)
    if ref is None:
        raise TrackingError("no frame to track")
    p0, owner = detect_features(ref, pts, labels, s, rois=rois)
    T, alive = follow_features(ref, frames, p0, s)
    dropped, gamma, disp = filter_tracks(T, owner, alive, labels, s)
    return FeatureTracks(track=T, feature_point=owner, dropped_by=dropped, similarity=gamma,
                         displacement=disp, reference_uv=pts)
