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

import collections
import warnings
from dataclasses import dataclass

import cv2
import numpy as np

from trussnb.io.method_params import DETECTORS, TrackingParams

__all__ = ["TrackingSettings", "TrackingError", "FeatureTracks", "track_frames",
           "detect_features", "follow_features", "FollowedFeatures", "filter_tracks", "rmse_band_filter",
           "roi_rectangle", "roi_directions", "screen_frame", "EdgeTrack",
           "svd_similarity", "rotation_factor", "lk_variance", "noise_level"]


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
    static_filter : bool
        Drop a ROI's features that do not move with its point (:func:`filter_tracks`).
    redetect : bool
        Detect new features where a point has lost most of its own, and join them
        (:func:`follow_features`).
    dic_shape : {"affine", "translation"}
        With ``detector="DIC"``: the subsets' shape function (:mod:`trussnb.method.dic`).
    weighted : bool
        A point's displacement is the inverse-variance weighted mean of its kept
        features (each feature's variance from its gradients and the video's noise:
        :func:`lk_variance`, :func:`noise_level`) instead of the plain mean.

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
    static_filter: bool
    redetect: bool
    dic_shape: str
    weighted: bool

    def __post_init__(self):
        if self.detector not in DETECTORS:
            raise TrackingError(f"detector must be one of {', '.join(map(repr, DETECTORS))}, "
                                f"not {self.detector!r}")
        if self.roi_size < 5:
            raise TrackingError(f"roi_size must be at least 5 px, got {self.roi_size}")

    @classmethod
    def scaled(cls, params: TrackingParams, k: float, **overrides) -> "TrackingSettings":
        """The settings of a case's ``tracking.*`` for an image ``k`` times 1920 px wide.

        Sizes in px of a 1920-wide image are scaled by ``k``, odd, with floors in
        pixels that a small frame does not go below (ROI :data:`ROI_FLOOR`, LK window
        :data:`WINDOW_FLOOR`: a 640×40 high-speed recording still gets a ROI that
        holds texture; the least feature distance: at least 1 px); the rest are taken
        as they are, under their names here.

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
        odd = lambda x, floor: max(floor, int(round(x * k)) | 1)  # noqa: E731
        kw = dict(roi_size=odd(params.roi_size_px, ROI_FLOOR), detector=params.detector,
                  max_features=params.max_features, quality_level=params.quality_level,
                  min_distance=max(1.0, params.min_distance_px * k),
                  win_size=odd(params.win_size_px, WINDOW_FLOOR), levels=params.levels,
                  fb_max_px=params.fb_max_px, rmse_filter=params.rmse_filter,
                  rmse_two_sided=params.rmse_two_sided, svd_filter=params.svd_filter,
                  svd_min=params.svd_min, static_filter=params.static_filter,
                  redetect=params.redetect, dic_shape=params.dic_shape,
                  weighted=params.weighted)
        return cls(**{**kw, **overrides})


#: Smallest ROI side [px]: an ROI clipped at the frame's edge to less is refused.
MIN_ROI = 9
#: The ROI and LK window [px] the schema's sizes (px of a 1920-wide image) are not
#: scaled below on a smaller frame (:meth:`TrackingSettings.scaled`).
ROI_FLOOR = 15
WINDOW_FLOOR = 9
#: A ROI whose structure tensor's eigenvalues differ by more than this factor
#: (λ₂ < ``EDGE_RATIO`` λ₁) is an edge: motion along it is not determined (the
#: aperture problem); a texture's ratio is 0.1–1, a straight edge's ≲ 0.01.
EDGE_RATIO = 0.03
#: A frame whose grey levels have less spread than this [8-bit levels] is blank (a
#: white, black or lens-cap frame). A frame is a repeat of the one before when it is
#: identical to it, or when the recording shows a hold pattern and the frame is on
#: its low side: the mean absolute differences of the last :data:`REPEAT_HISTORY`
#: frames from the ones before them (floored at :data:`REPEAT_FLOOR` levels) fall in
#: two groups, each at least :data:`REPEAT_SIDE` of them (split where the log
#: differences' between-group variance is largest), the upper group's 10th
#: percentile :data:`REPEAT_GAP` times the lower's 90th or more — a film digitised
#: at a higher rate than it was shot, as the Tacoma Narrows film: 0.05–0.7 levels of
#: compression noise between its copies, 4–16 between real frames, four copies in
#: six — and the frame's difference lies below the gap. Sensor noise and smooth
#: motion give one group. Judged once :data:`REPEAT_WARMUP` are known.
BLANK_STD = 1.0
REPEAT_FLOOR = 0.1
REPEAT_GAP = 5.0
REPEAT_SIDE = 0.2
REPEAT_HISTORY = 60
REPEAT_WARMUP = 12
#: A point with at least :data:`MIN_WHOLE_FEATURES` features valid in every frame
#: tracked uses only those (a feature that failed the forward–backward check once is
#: less reliable in the others too: on the rendered truss keeping them raised the
#: error from 0.0245 to 0.0289 px); a point with fewer keeps the features valid in at
#: least :data:`MIN_VALID_SHARE` of the frames, each in the frames where it is valid.
MIN_WHOLE_FEATURES = 3
MIN_VALID_SHARE = 0.5
#: A feature is static (a letterbox edge, an overlay, the background) when its RMS
#: motion is below this share of its point's median feature's, and that median
#: is above :data:`MOVING_PX`.
STATIC_SHARE = 0.1
MOVING_PX = 0.2


def roi_rectangle(center, settings: TrackingSettings, label: str, shape, roi=None
                  ) -> tuple[int, int, int, int]:
    """The ROI of one point as (u0, v0, u1, v1) [px], clipped to the frame.

    The ``settings.roi_size`` square centred on ``center`` (or the user's own
    rectangle ``roi``); a part outside the frame is cut off, with a warning, as
    long as at least :data:`MIN_ROI` px remain each way.

    Parameters
    ----------
    center : array_like, shape (2,)
        The point [px] (u column, v row).
    settings : TrackingSettings
        Its ``roi_size`` [px].
    label : str
        The point's name (for messages).
    shape : tuple of int
        The frame's (height, width) [px].
    roi : tuple of float, optional
        (u0, v0, u1, v1) [px]: the point's own rectangle.

    Returns
    -------
    tuple of int
        (u0, v0, u1, v1) [px], u1 and v1 exclusive.

    Raises
    ------
    TrackingError
        The point is outside the frame, or less than :data:`MIN_ROI` px of its ROI
        is inside it.

    Warns
    -----
    UserWarning
        The ROI was clipped at the frame's edge.
    """
    H, W = shape
    if roi is None:
        half = settings.roi_size // 2
        u0, v0 = int(round(center[0])) - half, int(round(center[1])) - half
        u1, v1 = u0 + settings.roi_size, v0 + settings.roi_size
        what = f"{settings.roi_size}×{settings.roi_size} px ROI"
    else:
        u0, v0, u1, v1 = (int(round(x)) for x in roi)
        what = f"ROI ({u0}, {v0})–({u1}, {v1})"
        if u1 - u0 < 5 or v1 - v0 < 5:
            raise TrackingError(f"the {what} of point {label} is smaller than 5×5 px")
    if not (0 <= center[0] <= W - 1 and 0 <= center[1] <= H - 1):
        raise TrackingError(f"point {label} at ({center[0]:.1f}, {center[1]:.1f}) is outside "
                            f"the {W}×{H} frame")
    c0, r0, c1, r1 = max(u0, 0), max(v0, 0), min(u1, W), min(v1, H)
    if (c0, r0, c1, r1) != (u0, v0, u1, v1):
        if c1 - c0 < MIN_ROI or r1 - r0 < MIN_ROI:
            raise TrackingError(
                f"the {what} of point {label} at ({center[0]:.1f}, {center[1]:.1f}) is "
                f"partly outside the {W}×{H} frame and only {c1 - c0}×{r1 - r0} px of it is "
                f"inside (at least {MIN_ROI}×{MIN_ROI}); move the point inward or make the "
                f"ROI smaller")
        warnings.warn(f"the {what} of point {label} reaches beyond the {W}×{H} frame; it is "
                      f"clipped to ({c0}, {r0})–({c1}, {r1}), {c1 - c0}×{r1 - r0} px",
                      stacklevel=4)
    return c0, r0, c1, r1


def roi_directions(ref: np.ndarray, rect) -> tuple[np.ndarray, float]:
    """Which image axes a ROI's texture determines (the structure tensor, the aperture problem).

    G = Σ ∇I ∇Iᵀ over the ROI (Sobel gradients). With eigenvalues λ₁ ≥ λ₂ and λ₂ <
    :data:`EDGE_RATIO` λ₁ the ROI is an edge: motion along the edge (the eigenvector
    of λ₂) is not determined. An edge within 30° of an image axis leaves that axis
    undetermined and the other determined; an oblique edge determines neither axis
    alone. A flat ROI (λ₁ = 0) determines nothing.

    Parameters
    ----------
    ref : ndarray, shape (height, width)
        The reference frame.
    rect : tuple of int
        (u0, v0, u1, v1) [px] (:func:`roi_rectangle`).

    Returns
    -------
    determined : ndarray of bool, shape (2,)
        (u, v) determined.
    ratio : float
        λ₂ / λ₁ [1] (0 for a flat ROI).
    """
    u0, v0, u1, v1 = rect
    crop = np.asarray(ref[v0:v1, u0:u1], np.float64)
    gx = cv2.Sobel(crop, cv2.CV_64F, 1, 0, ksize=3)[1:-1, 1:-1]
    gy = cv2.Sobel(crop, cv2.CV_64F, 0, 1, ksize=3)[1:-1, 1:-1]
    G = np.array([[np.sum(gx * gx), np.sum(gx * gy)], [np.sum(gx * gy), np.sum(gy * gy)]])
    lam, vec = np.linalg.eigh(G)                  # ascending: λ₂, λ₁
    if lam[1] <= 0:
        return np.zeros(2, bool), 0.0
    ratio = float(max(lam[0], 0.0) / lam[1])
    if ratio >= EDGE_RATIO:
        return np.ones(2, bool), ratio
    along = np.abs(vec[:, 0])                     # the undetermined direction (u, v)
    cos30 = np.cos(np.radians(30.0))
    if along[0] >= cos30:
        return np.array([False, True]), ratio      # a horizontal edge: u undetermined
    if along[1] >= cos30:
        return np.array([True, False]), ratio      # a vertical edge: v undetermined
    return np.zeros(2, bool), ratio


def _detect(ref: np.ndarray, rect, s: TrackingSettings, allowed: np.ndarray | None = None
            ) -> np.ndarray:
    """Features (n, 2) as (u, v) inside the rectangle ``rect`` = (u0, v0, u1, v1) [px]
    (and, with ``allowed``, a boolean mask of the frame, on its True pixels only)."""
    H, W = ref.shape
    u0, v0, u1, v1 = rect
    # detect on the ROI with a 3 px border of context (the corner measure's
    # 5 × 5 block), keep the features inside the ROI, then refine on the frame
    pad = 3
    cu0, cv0 = max(u0 - pad, 0), max(v0 - pad, 0)
    crop = np.ascontiguousarray(ref[cv0:min(v1 + pad, H), cu0:min(u1 + pad, W)])
    mask = np.zeros_like(crop)
    mask[v0 - cv0:v1 - cv0, u0 - cu0:u1 - cu0] = 255
    if allowed is not None:                       # a pixel mask (e.g. the members')
        mask[~np.asarray(allowed, bool)[cv0:cv0 + mask.shape[0], cu0:cu0 + mask.shape[1]]] = 0
    pts = cv2.goodFeaturesToTrack(crop, s.max_features, s.quality_level, s.min_distance,
                                  mask=mask, blockSize=5, useHarrisDetector=s.detector == "HA",
                                  k=0.04)
    if pts is None:
        return np.zeros((0, 2), np.float32)
    pts = pts.reshape(-1, 2) + np.float32([cu0, cv0])
    pts = cv2.cornerSubPix(ref, pts.reshape(-1, 1, 2).astype(np.float32), (3, 3), (-1, -1),
                           (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 30, 0.001))
    pts = pts.reshape(-1, 2)
    if allowed is not None and len(pts):          # refined off the mask: not its feature
        r = np.clip(np.rint(pts).astype(int), 0, [W - 1, H - 1])
        pts = pts[np.asarray(allowed, bool)[r[:, 1], r[:, 0]]]
    return pts


def screen_frame(frame: np.ndarray, previous: np.ndarray | None, history=None) -> str:
    """A frame the trackers should skip: '' (a good one), 'blank' or 'repeated'.

    Parameters
    ----------
    frame : ndarray, shape (height, width)
        The frame [8-bit levels].
    previous : ndarray or None
        The frame before it (None for the first).
    history : collections.deque, optional
        The mean absolute differences [8-bit levels] of the recent frames from the
        ones before them; this frame's is appended.

    Returns
    -------
    str
        'blank' (grey levels spread less than :data:`BLANK_STD`: a white, black or
        saturated frame), 'repeated' (identical to ``previous``, or below the gap of
        a hold pattern: :data:`REPEAT_GAP`), or ''.
    """
    f = np.asarray(frame)
    if float(cv2.meanStdDev(f)[1].ravel()[0]) < BLANK_STD:   # 50× numpy's std at 1080p
        return "blank"
    if previous is None or np.shape(previous) != f.shape:
        return ""
    change = float(cv2.norm(f, np.asarray(previous), cv2.NORM_L1)) / f.size
    if change == 0.0:
        return "repeated"
    if history is None:
        return ""
    history.append(change)
    if len(history) < REPEAT_WARMUP:
        return ""
    return "repeated" if change < _hold_threshold(history) else ""


def _hold_threshold(history) -> float:
    """The difference [8-bit levels] below which a frame is a hold's copy (0: the
    recording shows no hold pattern); see :data:`REPEAT_GAP`."""
    v = np.log(np.sort(np.maximum(np.asarray(history, float), REPEAT_FLOOR)))
    n = len(v)
    lo_k, hi_k = int(np.ceil(REPEAT_SIDE * n)), int(np.floor((1 - REPEAT_SIDE) * n))
    if hi_k <= lo_k:
        return 0.0
    ks = np.arange(lo_k, hi_k + 1)
    c = np.concatenate([[0.0], np.cumsum(v)])
    m1, m2 = c[ks] / ks, (c[n] - c[ks]) / (n - ks)
    k = int(ks[np.argmax(ks * (n - ks) * (m1 - m2) ** 2)])     # Otsu on the logs
    low, high = np.percentile(v[:k], 90), np.percentile(v[k:], 10)
    if high - low < np.log(REPEAT_GAP):
        return 0.0
    return float(np.exp(0.5 * (low + high)))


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
    valid : ndarray of bool, shape (time, feature)
        A feature's position is a measurement in that frame (OpenCV's status and
        the forward–backward check passed, the frame not skipped).
    feature_point : ndarray of int, shape (feature,)
        Index of the point whose ROI holds each feature.
    dropped_by : ndarray of str, shape (feature,)
        Why a feature was left out of its point's mean: '' (kept), 'lost' (valid in
        fewer than :data:`MIN_VALID_SHARE` of the frames), 'static' (it does not move
        with its point), 'rmse' (Eq. 6–7) or 'svd' (Eq. 8–9).
    similarity : ndarray, shape (feature,)
        Γ of Eq. 9 [1] (NaN for a lost feature).
    displacement : ndarray, shape (time, point, 2)
        Mean displacement of each point's kept tracks valid in that frame, relative to
        frame 0 [px] (NaN where a point has none, and along an undetermined axis).
    reference_uv : ndarray, shape (point, 2)
        The ROI centres in frame 0 [px].
    frame_status : ndarray of str, shape (time,)
        '' or why a frame was skipped ('blank', 'repeated'; :func:`screen_frame`).
    determined : ndarray of bool, shape (point, 2)
        The axes (u, v) each point's ROI texture determines (:func:`roi_directions`).
    reseeds : ndarray of int, shape (point,)
        Times a feature of the point was found again after frames where it was not
        (tracked from its last valid position, still against its key frame).
    keyframe : ndarray of int, shape (feature,)
        The frame each feature was detected in and tracked against (0, or the frame
        of a re-detection; :func:`follow_features`).
    redetections : ndarray of int, shape (point,)
        Times the point's features were detected anew.
    standard_error : ndarray, shape (time, point, 2)
        The displacement's predicted standard error [px] (from each feature's
        gradients and ``noise_level``; :func:`filter_tracks`).
    noise_level : float
        The video's temporal noise σ [8-bit levels] (:func:`noise_level`).
    """

    track: np.ndarray
    valid: np.ndarray
    feature_point: np.ndarray
    dropped_by: np.ndarray
    similarity: np.ndarray
    displacement: np.ndarray
    reference_uv: np.ndarray
    frame_status: np.ndarray
    determined: np.ndarray
    reseeds: np.ndarray
    keyframe: np.ndarray
    redetections: np.ndarray
    standard_error: np.ndarray
    noise_level: float

    @property
    def kept(self) -> np.ndarray:
        """Features used in their point's mean, shape (feature,) (bool)."""
        return self.dropped_by == ""

    @property
    def valid_fraction(self) -> np.ndarray:
        """Share of the frames tracked (after frame 0, not skipped) in which each point
        is measured, (point,).

        Returns
        -------
        ndarray, shape (point,)
            [1]; a point's frame counts if its determined axes are finite there (a
            point with no determined axis: 0).
        """
        use = self.frame_status[1:] == ""
        d = self.displacement[1:][use]
        if not len(d):
            return np.ones(d.shape[1])
        ok = np.array([np.isfinite(d[:, k][:, self.determined[k]]).all(-1)
                       if self.determined[k].any() else np.zeros(len(d), bool)
                       for k in range(d.shape[1])]).reshape(d.shape[1], len(d)).T
        return ok.mean(0)


def detect_features(ref: np.ndarray, points_uv: np.ndarray, labels, settings: TrackingSettings,
                    *, rois: dict | None = None, masks: dict | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """Features in each point's ROI of the reference frame (§2.2's ME or HA detector).

    A ROI that is an edge along an image axis (:func:`roi_directions`) gets no
    features: :class:`EdgeTrack` follows it along the axis it determines.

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
    masks : dict, optional
        label → ndarray of bool, shape (height, width): a point's features only
        where its mask is True, inside its ROI (e.g. the members' pixels,
        :func:`trussnb.method.member_masks.sensor_masks`); a point without one
        takes its whole ROI.

    Returns
    -------
    p0 : ndarray, shape (feature, 1, 2), float32
        Feature positions [px], as OpenCV's LK takes them.
    owner : ndarray of int, shape (feature,)
        Index of each feature's point.
    determined : ndarray of bool, shape (point, 2)
        The axes (u, v) each ROI determines (:func:`roi_directions`).
    rects : list of tuple of int
        Each point's ROI (u0, v0, u1, v1) [px] (:func:`roi_rectangle`).

    Raises
    ------
    TrackingError
        A point is outside the frame, or too little of its ROI is inside
        (:func:`roi_rectangle`).

    Warns
    -----
    UserWarning
        A point's ROI has no feature; a ROI clipped at the frame's edge; a ROI that
        is an edge (one axis undetermined: NaN there).
    """
    feats, owner, determined, rects, edges = [], [], [], [], {}
    for k, (c, lab) in enumerate(zip(points_uv, labels)):
        rect = roi_rectangle(c, settings, lab, ref.shape, (rois or {}).get(lab))
        ok, ratio = roi_directions(ref, rect)
        flat = ratio == 0.0 and not ok.any()      # no gradient at all: no feature either
        f = (_detect(ref, rect, settings, (masks or {}).get(lab)) if ok.all()
             else np.zeros((0, 2), np.float32))
        if (ok.all() or flat) and len(f) == 0:
            warnings.warn(f"no feature found in the ROI of point {lab}; its displacement "
                          f"is NaN", stacklevel=3)
        elif not ok.all():
            what = ("u (along a horizontal edge; v is tracked along the edge's normal)"
                    if ok[1] else "v (along a vertical edge; u is tracked along the edge's "
                    "normal)" if ok[0] else "both axes (an oblique edge or no texture)")
            edges.setdefault(what, []).append((lab, ratio))
        feats.append(f)
        owner += [k] * len(f)
        determined.append(ok)
        rects.append(rect)
    for what, pts in edges.items():               # one line for all the edges of a kind
        names = ", ".join(lab for lab, _ in pts)
        worst = max(r for _, r in pts)
        one = len(pts) == 1
        warnings.warn(f"the ROI{'' if one else 's'} of point{'' if one else 's'} {names} "
                      f"{'is an edge' if one else 'are edges'} (structure tensor λ₂/λ₁ "
                      f"{'=' if one else '≤'} {worst:.3g} < {EDGE_RATIO}): "
                      f"{'its' if one else 'their'} motion along {what} is not determined "
                      f"and is NaN", stacklevel=3)
    p0 = np.concatenate(feats).astype(np.float32).reshape(-1, 1, 2) if owner else \
        np.zeros((0, 1, 2), np.float32)
    return p0, np.asarray(owner, int), np.array(determined, bool).reshape(-1, 2), rects


@dataclass(frozen=True)
class FollowedFeatures:
    """What :func:`follow_features` returns, as plain arrays.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    track : ndarray, shape (time, feature, 2), float64
        Positions [px], frame 0 first (NaN where a feature is not measured: before
        its key frame, after it was retired, in a skipped frame).
    valid : ndarray of bool, shape (time, feature)
        The position is a measurement (a feature's key frame: always).
    frame_status : ndarray of str, shape (time,)
        '' or why the frame was skipped (:func:`screen_frame`).
    reseeds : ndarray of int, shape (feature,)
        Times each feature was found again after invalid frames.
    edge_shift : ndarray, shape (time, edge)
        Each edge ROI's displacement along its axis relative to frame 0 [px].
    edge_valid : ndarray of bool, shape (time, edge)
        The edge's match holds there.
    feature_point : ndarray of int, shape (feature,)
        Index of each feature's point (the ``owner`` given, then the re-detected
        features' points).
    keyframe : ndarray of int, shape (feature,)
        The frame each feature was detected in and is tracked against (0, or the
        frame of its re-detection).
    last_frame : ndarray of int, shape (feature,)
        The last frame each feature was tracked in (a feature whose point was
        re-detected is followed :data:`REJOIN_OVERLAP` frames more, then retired).
    replaced : ndarray of int, shape (feature,)
        The last frame before its point's features were detected anew (the last
        frame: never).
    variance : ndarray, shape (feature, 2)
        Each feature's predicted variance of a frame's (u, v) [px²]
        (:func:`lk_variance` with ``noise_level``).
    noise_level : float
        The video's temporal noise σ [8-bit levels] (:func:`noise_level`).
    """

    track: np.ndarray
    valid: np.ndarray
    frame_status: np.ndarray
    reseeds: np.ndarray
    edge_shift: np.ndarray
    edge_valid: np.ndarray
    feature_point: np.ndarray
    keyframe: np.ndarray
    last_frame: np.ndarray
    replaced: np.ndarray
    variance: np.ndarray
    noise_level: float


def _lk_step(ref: np.ndarray, frame: np.ndarray, p0: np.ndarray, last: np.ndarray,
             was_valid: np.ndarray, lk: dict, s: TrackingSettings
             ) -> tuple[np.ndarray, np.ndarray]:
    """One frame of LK against ``ref`` for features ``p0`` (n, 1, 2): positions (n, 2)
    and validity (n,). A feature not valid in the frame before starts from its
    ``last`` valid position; one that fails is tried again from there with
    :data:`DEEPER_LEVELS` more pyramid levels."""
    p1, st, _ = cv2.calcOpticalFlowPyrLK(ref, frame, p0, None, **lk)
    retry = ~was_valid
    if retry.any():                          # from the last valid position instead
        guess = last[retry].reshape(-1, 1, 2).astype(np.float32)
        q1, qs, _ = cv2.calcOpticalFlowPyrLK(ref, frame, np.ascontiguousarray(p0[retry]),
                                             guess, flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **lk)
        p1, st = p1.copy(), st.copy()
        p1[retry], st[retry] = q1, qs
    pb, stb, _ = cv2.calcOpticalFlowPyrLK(frame, ref, p1, None, **lk)
    fb = np.linalg.norm((pb - p0).reshape(-1, 2), axis=1)
    ok = (st.ravel() == 1) & (stb.ravel() == 1) & (fb <= s.fb_max_px)
    bad = ~ok
    if bad.any():       # a jump beyond the pyramid's reach: two more levels, from the last
        deep = {**lk, "maxLevel": s.levels + DEEPER_LEVELS}
        q0 = np.ascontiguousarray(p0[bad])
        q1, qs, _ = cv2.calcOpticalFlowPyrLK(
            ref, frame, q0, last[bad].reshape(-1, 1, 2).astype(np.float32),
            flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **deep)
        qb, qbs, _ = cv2.calcOpticalFlowPyrLK(frame, ref, q1, None, **deep)
        qok = ((qs.ravel() == 1) & (qbs.ravel() == 1)
               & (np.linalg.norm((qb - q0).reshape(-1, 2), axis=1) <= s.fb_max_px))
        if qok.any():
            p1 = p1.copy()
            rows = np.flatnonzero(bad)[qok]
            p1[rows] = q1[qok]
            ok[rows] = True
    return p1.reshape(-1, 2), ok


def follow_features(ref: np.ndarray, frames, p0: np.ndarray, settings: TrackingSettings,
                    *, edges=(), owner=None, points_uv=None, labels=None
                    ) -> FollowedFeatures:
    """Pyramidal Lucas–Kanade from the reference frame to every later frame.

    Always against the feature's key frame — frame 0 (no drift from chaining). A
    feature is valid in a frame when OpenCV's status holds and its forward–backward
    error is within ``settings.fb_max_px``; a feature not valid in the frame before
    is tracked again from its last valid position as LK's starting point (a re-seed)
    — still against its key frame, so it rejoins without a step; one that fails in a
    frame is tried once more from its last valid position with
    :data:`DEEPER_LEVELS` more pyramid levels (a jump). A blank or repeated frame
    (:func:`screen_frame`) is skipped: no feature is valid there. The edge ROIs
    ``edges`` are followed in the same pass (:meth:`EdgeTrack.step`).

    **Re-detection** (``settings.redetect``, with ``owner`` and ``points_uv``): when
    fewer than :data:`REDETECT_SHARE` of a point's current features are valid in a
    frame (the texture changed: a film, a large rotation, light), new features are
    detected in the point's last frame where any of them was valid (this frame,
    if one still is), in the ROI moved by the point's displacement there, and
    tracked against that frame from then on; the old ones are followed
    :data:`REJOIN_OVERLAP` frames more, so the two overlap and
    :func:`filter_tracks` joins them without a step.

    Parameters
    ----------
    ref : ndarray, shape (height, width), uint8
        The reference frame.
    frames : iterable of ndarray, shape (height, width), uint8
        The later frames, in order.
    p0 : ndarray, shape (feature, 1, 2), float32
        Features in ``ref`` [px] (:func:`detect_features`).
    settings : TrackingSettings
        LK window, pyramid levels, the forward–backward limit; the detector's
        settings and ``redetect`` for re-detection.
    edges : sequence of EdgeTrack, optional
        Edge ROIs followed along the axis each determines.
    owner : ndarray of int, shape (feature,), optional
        Each feature's point (needed for re-detection).
    points_uv : ndarray, shape (point, 2), optional
        The points' ROI centres in ``ref`` [px] (needed for re-detection).
    labels : sequence of str, optional
        The points' names (for messages).

    Returns
    -------
    FollowedFeatures
        The tracks (the re-detected features after the given ones), where each is
        valid, the skipped frames, the edges' shifts, each feature's point and key
        frame.
    """
    s = settings
    lk = dict(winSize=(s.win_size, s.win_size), maxLevel=s.levels,
              criteria=(cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 40, 0.001))
    n = len(p0)
    edges = list(edges)
    own = np.zeros(n, int) if owner is None else np.asarray(owner, int).copy()
    redetect = bool(s.redetect and owner is not None and points_uv is not None and n)
    pts = None if points_uv is None else np.asarray(points_uv, float).reshape(-1, 2)
    shift, shift_ok = [np.zeros(len(edges))], [np.ones(len(edges), bool)]
    tracks = [p0.reshape(-1, 2).astype(np.float64)]
    valid = [np.ones(n, bool)]
    status = [""]
    base = p0.reshape(-1, 2).astype(np.float32)         # each feature in its key frame
    last = base.copy()                                  # each feature's last valid position
    was_valid = np.ones(n, bool)
    reseeds = np.zeros(n, int)
    keyframe = np.zeros(n, int)
    until = np.full(n, _ALWAYS, int)                    # the last frame each is followed
    replaced = np.full(n, _ALWAYS, int)                 # ... and is its point's current one
    images = {0: ref}
    gain = lk_variance(ref, base, s.win_size)           # (GᵀG)⁻¹ per feature
    diffs = []                                          # frame differences, for the noise
    n_pts = 0 if pts is None else len(pts)
    current = np.zeros(n_pts, int)                      # key frame of each point's features
    n_start = np.bincount(own, minlength=n_pts) if n_pts else np.zeros(0, int)
    good = [(0, ref, np.zeros(2))] * n_pts              # last good frame, image, shift
    shift_at_key = np.zeros((n_pts, 2))
    prev = ref
    history = collections.deque(maxlen=REPEAT_HISTORY)

    for t, frame in enumerate(frames, start=1):
        last_good = prev
        why = screen_frame(frame, prev, history)
        if not why and len(diffs) < NOISE_PAIRS:
            diffs.append(_frame_difference(frame, last_good))
        if why != "repeated":                   # a hold's next frame: compared with the hold
            prev = frame
        status.append(why)
        if edges:
            if why:
                shift.append(np.full(len(edges), np.nan))
                shift_ok.append(np.zeros(len(edges), bool))
            else:
                f32 = np.asarray(frame, np.float32)
                res = [e.step(f32) for e in edges]
                shift.append(np.array([r[0] for r in res]))
                shift_ok.append(np.array([r[1] for r in res], bool))
        m = len(base)
        p1 = np.full((m, 2), np.nan)
        ok = np.zeros(m, bool)
        active = until >= t
        if not m or why or not active.any():
            tracks.append(p1)
            valid.append(ok)
            continue
        for key in np.unique(keyframe[active]):
            idx = np.flatnonzero(active & (keyframe == key))
            q, qok = _lk_step(images[key], frame, np.ascontiguousarray(
                base[idx].reshape(-1, 1, 2)), last[idx], was_valid[idx], lk, s)
            p1[idx], ok[idx] = q, qok
        reseeds[active] += ok[active] & ~was_valid[active]
        was_valid[active] = ok[active]
        last[ok] = p1[ok]
        if redetect:
            new = []
            for k in range(n_pts):
                mine = active & (own == k) & (keyframe == current[k])
                if not n_start[k]:
                    continue
                live = mine & ok
                if live.any():                    # measured here: a frame to start again from
                    good[k] = (t, frame, shift_at_key[k] + np.mean(p1[live] - base[live], 0))
                if live.sum() >= REDETECT_SHARE * n_start[k]:
                    continue
                t_good, img, moved = good[k]
                if t_good <= current[k]:          # nothing measured since its key frame
                    continue
                f = _redetect(img, pts[k] + moved, s, labels[k] if labels else str(k))
                if not len(f):
                    continue
                until[mine] = t + REJOIN_OVERLAP
                replaced[mine] = t - 1
                current[k], n_start[k], shift_at_key[k] = t_good, len(f), moved
                images[t_good] = img
                new.append((k, t_good, img, f))
            for k, t_good, img, f in new:
                if t_good == t:                   # detected in this frame: there already
                    q, qok = f.astype(np.float64), np.ones(len(f), bool)
                else:
                    q, qok = _lk_step(img, frame, np.ascontiguousarray(f.reshape(-1, 1, 2)),
                                      f, np.ones(len(f), bool), lk, s)
                base = np.concatenate([base, f])
                gain = np.concatenate([gain, lk_variance(img, f, s.win_size)])
                last = np.concatenate([last, np.where(qok[:, None], q, f)])
                was_valid = np.concatenate([was_valid, qok])
                reseeds = np.concatenate([reseeds, np.zeros(len(f), int)])
                keyframe = np.concatenate([keyframe, np.full(len(f), t_good)])
                until = np.concatenate([until, np.full(len(f), _ALWAYS)])
                replaced = np.concatenate([replaced, np.full(len(f), _ALWAYS)])
                own = np.concatenate([own, np.full(len(f), k)])
                p1 = np.concatenate([p1, q])
                ok = np.concatenate([ok, qok])
                if qok.any() and t_good < t:
                    good[k] = (t, frame, shift_at_key[k] + np.mean(q[qok] - f[qok], axis=0))
            if new:                            # key frames no feature is tracked against
                images = {key: im for key, im in images.items()
                          if np.any((keyframe == key) & (until > t))}
        tracks.append(p1)
        valid.append(ok)
    T = len(status)
    F = len(base)
    track = np.full((T, F, 2), np.nan)
    ok_all = np.zeros((T, F), bool)
    for i, (p, v) in enumerate(zip(tracks, valid)):
        track[i, :len(p)] = p
        ok_all[i, :len(v)] = v
    track[keyframe, np.arange(F)] = base                # each feature in its key frame
    ok_all[keyframe, np.arange(F)] = True
    last_frame = np.minimum(until, T - 1)
    replaced = np.minimum(replaced, T - 1)
    sigma = noise_level(diffs)
    return FollowedFeatures(
        track=track, valid=ok_all, frame_status=np.asarray(status, str), reseeds=reseeds,
        edge_shift=np.stack(shift).reshape(T, len(edges)),
        edge_valid=np.stack(shift_ok).reshape(T, len(edges)), feature_point=own,
        keyframe=keyframe, last_frame=last_frame, replaced=replaced,
        variance=2.0 * sigma ** 2 * gain, noise_level=sigma)


def lk_variance(image: np.ndarray, points: np.ndarray, win: int) -> np.ndarray:
    """Each feature's (GᵀG)⁻¹ diagonal: its LK displacement's variance per unit noise.

    Lucas–Kanade solves G d = b with G = Σ ∇I ∇Iᵀ over the ``win`` × ``win``
    window (the image gradient's structure tensor); with white noise of variance
    σ² in each frame the residual's is 2σ² and cov(d) = 2σ² G⁻¹ (the Cramér–Rao
    bound of a translation, e.g. Robinson & Milanfar 2004). Gradients by central
    differences on the key frame.

    Parameters
    ----------
    image : ndarray, shape (height, width)
        The frame the features were detected in [levels].
    points : ndarray, shape (feature, 2)
        Feature positions [px] (u, v).
    win : int
        LK window [px].

    Returns
    -------
    ndarray, shape (feature, 2)
        diag(G⁻¹) for (u, v) [px² per level²]; inf where G is singular or the window
        leaves the frame.
    """
    pts = np.asarray(points, float).reshape(-1, 2)
    out = np.full((len(pts), 2), np.inf)
    H, W = image.shape
    h = int(win) // 2
    for i, (u, v) in enumerate(pts):
        c, r = int(round(u)), int(round(v))
        if r - h - 1 < 0 or c - h - 1 < 0 or r + h + 2 > H or c + h + 2 > W:
            continue
        patch = np.asarray(image[r - h - 1:r + h + 2, c - h - 1:c + h + 2], np.float64)
        gy, gx = np.gradient(patch)
        gx, gy = gx[1:-1, 1:-1], gy[1:-1, 1:-1]
        G = np.array([[np.sum(gx * gx), np.sum(gx * gy)], [np.sum(gx * gy), np.sum(gy * gy)]])
        det = G[0, 0] * G[1, 1] - G[0, 1] ** 2
        if det > 0:
            out[i] = G[1, 1] / det, G[0, 0] / det
    return out


def _frame_difference(frame: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """Every 4th pixel's difference between two frames [levels] (for :func:`noise_level`)."""
    return (np.asarray(frame[::4, ::4], np.float32)
            - np.asarray(previous[::4, ::4], np.float32)).ravel()


def noise_level(differences) -> float:
    """The video's temporal noise σ [levels] from differences of consecutive frames.

    σ = 1.4826 · median |Δ − median Δ| / √2 over the pixels of the first
    :data:`NOISE_PAIRS` frame pairs: a static pixel's difference is the noise of two
    frames; the pixels that move are fewer than half of a scene's and the median
    ignores them. Not below the 8-bit quantisation's 1/√12 levels.

    Parameters
    ----------
    differences : sequence of ndarray
        Frame differences (:func:`_frame_difference`).

    Returns
    -------
    float
        σ [levels].
    """
    q = 1.0 / np.sqrt(12.0)
    if not len(differences):
        return q
    d = np.concatenate(differences)
    return max(q, float(1.4826 * np.median(np.abs(d - np.median(d))) / np.sqrt(2.0)))


def _redetect(image: np.ndarray, centre, s: TrackingSettings, label: str) -> np.ndarray:
    """Features (n, 2) of a point's ROI centred on ``centre`` in ``image`` (none where the
    ROI leaves the frame or its texture is an edge)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")         # a clipped ROI: said at frame 0
            rect = roi_rectangle(centre, s, label, image.shape)
    except TrackingError:
        return np.zeros((0, 2), np.float32)
    if not roi_directions(image, rect)[0].all():
        return np.zeros((0, 2), np.float32)
    return _detect(image, rect, s).astype(np.float32)


def _fill(d: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """Tracks d (t, N, 2) with each invalid entry replaced by the mean of the valid
    tracks in that frame (0 where none is): for the filters, which need whole tracks,
    an invalid entry then says nothing about its track's deviation."""
    if ok.all():
        return d
    d = np.where(ok[:, :, None], d, np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # frames with no valid track
        m = np.nanmean(d, axis=1, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    return np.where(ok[:, :, None], d, m)


def filter_tracks(track: np.ndarray, owner: np.ndarray, valid: np.ndarray, labels,
                  settings: TrackingSettings, *, determined: np.ndarray | None = None,
                  skipped: np.ndarray | None = None, keyframe: np.ndarray | None = None,
                  last_frame: np.ndarray | None = None, replaced: np.ndarray | None = None,
                  variance: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Each point's displacement: the mean of its tracks that pass Eq. 6–9's filters.

    A point with :data:`MIN_WHOLE_FEATURES` features valid in every tracked frame uses
    those only; otherwise a feature valid in fewer than :data:`MIN_VALID_SHARE` of the
    tracked frames is 'lost'; with ``settings.static_filter``, one that does not move with its point
    (RMS motion below :data:`STATIC_SHARE` of the point's median feature's, the
    point moving by more than :data:`MOVING_PX`) is 'static' — a letterbox edge, an
    overlay, the static background in the ROI. The filters then act on the rest, each frame's mean
    taken over the kept features valid in it. The SVD filter is not applied to a point
    where it would drop every track (no common motion above the noise: the filter's
    premise fails), with a warning.

    Features re-detected in a later key frame (:func:`follow_features`) are filtered
    with the others of their key frame, over the frames they were tracked in, and
    their mean joined to the point's displacement so far: an offset, the mean
    difference over the frames both measure (the key frame and the old features'
    :data:`REJOIN_OVERLAP` frames more), is added, and after their key frame they
    take over. A key frame that overlaps nothing measured before is left out.

    Parameters
    ----------
    track : ndarray, shape (time, feature, 2)
        Feature positions [px] (:func:`follow_features`).
    owner : ndarray of int, shape (feature,)
        Index of each feature's point.
    valid : ndarray of bool, shape (time, feature) or (feature,)
        Where each feature is a measurement (a 1-D mask: valid in every frame or
        none).
    skipped : ndarray of bool, shape (time,), optional
        Frames skipped (blank, repeated): not counted in a feature's valid share.
    labels : sequence of str, length point
        The points' names (for warnings).
    settings : TrackingSettings
        Which filters, and the SVD threshold.
    determined : ndarray of bool, shape (point, 2), optional
        The axes each point's ROI determines (default: both); an undetermined axis
        takes no part in the filters and is NaN in the displacement.
    keyframe : ndarray of int, shape (feature,), optional
        The frame each feature is tracked against (default 0;
        :class:`FollowedFeatures`).
    last_frame : ndarray of int, shape (feature,), optional
        The last frame each feature was tracked in (default: the last).
    replaced : ndarray of int, shape (feature,), optional
        The last frame before its point's features were detected anew (default:
        ``last_frame``): a feature's valid share counts the frames up to it.
    variance : ndarray, shape (feature, 2), optional
        Each feature's predicted variance of a frame's (u, v) [px²]
        (:class:`FollowedFeatures`): with ``settings.weighted`` the point's mean is
        inverse-variance weighted, and the standard error is returned.

    Returns
    -------
    dropped_by : ndarray of str, shape (feature,)
        '' (kept), 'lost', 'static', 'rmse' or 'svd'.
    similarity : ndarray, shape (feature,)
        Γ of Eq. 9 [1] (NaN for a lost or static feature).
    displacement : ndarray, shape (time, point, 2)
        Mean of the kept tracks valid in each frame, relative to frame 0 [px] (NaN
        where none, and along an undetermined axis).
    standard_error : ndarray, shape (time, point, 2)
        Its predicted standard error [px] from ``variance`` (the weighted or the
        plain mean's; NaN without ``variance``; the joins' offsets not included).

    Warns
    -----
    UserWarning
        Every track of a point was lost or filtered out.
    """
    s = settings
    T = track
    valid = np.asarray(valid, bool)
    if valid.ndim == 1:
        valid = np.broadcast_to(valid, T.shape[:2])
    n_f = T.shape[1]
    keyframe = np.zeros(n_f, int) if keyframe is None else np.asarray(keyframe, int)
    last_frame = (np.full(n_f, len(T) - 1, int) if last_frame is None
                  else np.asarray(last_frame, int))
    replaced = last_frame if replaced is None else np.asarray(replaced, int)
    use = np.ones(len(T), bool) if skipped is None else ~np.asarray(skipped, bool)
    determined = (np.ones((len(labels), 2), bool) if determined is None
                  else np.asarray(determined, bool))
    dropped = np.full(n_f, "", object)
    gamma = np.full(n_f, np.nan)
    disp = np.full((len(T), len(labels), 2), np.nan)
    sem = np.full((len(T), len(labels), 2), np.nan)
    var = None if variance is None else np.asarray(variance, float)
    for k, lab in enumerate(labels):
        mine = np.flatnonzero(owner == k)
        axes = determined[k]
        joined = np.full((len(T), 2), np.nan)
        joined_se = np.full((len(T), 2), np.nan)
        offset, before = np.zeros(2), None           # the last key frame's offset, features
        for key in np.unique(keyframe[mine]):       # the point's features, key frame by key frame
            g = mine[keyframe[mine] == key]
            a, b = int(key), int(last_frame[g].max())
            w = use[a:b + 1].copy()
            w[0] = False                             # the key frame itself is no measurement
            w[int(replaced[g].max()) - a + 1:] = False   # the share: while they were current
            d, e = _point_mean(T[a:b + 1, g], valid[a:b + 1, g], w, axes, s, lab, g,
                               dropped, gamma, None if var is None else var[g])
            if before is not None:                   # a re-detection: join it
                offset = _join_offset(T, valid, before, a, d)
            before = (g, dropped[g] == "", a, offset)
            if d is None or offset is None:
                continue
            later = np.isfinite(d).all(1)
            if a:
                later[0] = False                     # after its key frame it takes over
            joined[a:b + 1][later] = d[later] + offset
            joined_se[a:b + 1][later] = e[later]
        if np.isfinite(joined).any():
            disp[:, k] = joined
            disp[:, k, ~axes] = np.nan
            sem[:, k] = np.where(np.isfinite(joined), joined_se, np.nan)
            sem[:, k, ~axes] = np.nan
        elif len(mine):
            warnings.warn(f"every track of point {lab} was lost or filtered out; its "
                          f"displacement is NaN", stacklevel=3)
    return dropped.astype(str), gamma, disp, sem


def _join_offset(T: np.ndarray, valid: np.ndarray, before, a: int, d: np.ndarray | None
                 ) -> np.ndarray | None:
    """The offset [px] (2,) that joins a point's features re-detected in key frame ``a``
    (their mean ``d`` from frame ``a`` on, None if the filters kept none) to its
    displacement so far.

    ``before`` = (the old features' indices, which of them the filters kept, their key
    frame, their offset). In each frame the old features were still followed in, the
    median of their displacements less the new mean (0 at the key frame, by
    definition); the offset is the median of those. The old features the filters kept
    are used if any was followed there, else all: a feature that still passes the
    forward–backward check where the texture changed under it can be far off, hence
    medians. None where nothing was measured to join to."""
    g0, kept, k0, off0 = before
    if off0 is None:
        return None
    for use in (g0[kept], g0):
        diffs = []
        for r in range(a, a + (1 if d is None else len(d))):
            seen = use[valid[r, use]]
            new = np.zeros(2) if r == a else d[r - a]
            if len(seen) and np.isfinite(new).all():
                diffs.append(off0 + np.median(T[r, seen] - T[k0, seen], axis=0) - new)
        if diffs:
            return np.median(diffs, axis=0)
    return None


def _point_mean(T: np.ndarray, valid: np.ndarray, use: np.ndarray, axes: np.ndarray,
                s: TrackingSettings, lab: str, g: np.ndarray, dropped: np.ndarray,
                gamma: np.ndarray, var: np.ndarray | None = None):
    """The filters and the mean of one point's features tracked against one key frame
    (T (time, feature, 2) from it, frame 0 of T the key frame): ((time, 2) relative to
    it, its standard error (time, 2) [px]), or None when nothing is kept. With
    ``settings.weighted`` and the features' variances ``var`` (feature, 2) the mean is
    inverse-variance weighted. Writes the features' ``dropped`` and ``gamma`` (indices
    ``g``)."""
    tracked = max(1, int(use.sum()))
    share = valid[use].sum(0) / tracked if use.any() else np.ones(T.shape[1])
    whole = share >= 1.0
    alive = share >= MIN_VALID_SHARE
    if np.count_nonzero(whole) >= MIN_WHOLE_FEATURES:
        alive = whole
    dropped[g[~alive]] = "lost"
    idx = np.flatnonzero(alive)
    if len(idx):
        ok = valid[:, idx]
        d = _fill(T[:, idx] - T[0, idx], ok)
        if not axes.all():
            d = np.where(axes, d, 0.0)       # the undetermined axis: no part in it
        rms = np.sqrt(np.mean(np.sum(d ** 2, axis=2), axis=0))
        moving = float(np.median(rms))
        if s.static_filter and moving > MOVING_PX:
            still = rms < STATIC_SHARE * moving
            if still.any() and not still.all():
                dropped[g[idx[still]]] = "static"
                idx, ok, d = idx[~still], ok[:, ~still], d[:, ~still]
        keep = np.ones(len(idx), bool)
        if s.rmse_filter:
            band = rmse_band_filter(d, two_sided=s.rmse_two_sided)
            dropped[g[idx[~band]]] = "rmse"
            keep &= band
        sim = svd_similarity(d) if len(idx) else np.zeros(0)
        gamma[g[idx]] = sim
        if s.svd_filter:
            high = np.abs(sim) >= s.svd_min
            if (keep & high).any():
                dropped[g[idx[keep & ~high]]] = "svd"
                keep &= high
            elif keep.any():   # no motion common to the tracks stands above their noise
                warnings.warn(f"point {lab}: no track shares a dominant motion (every "
                              f"|Γ| < {s.svd_min:g}: a motion at the noise level); the "
                              f"SVD filter (Eq. 8–9) is not applied to it", stacklevel=4)
        idx, ok = idx[keep], ok[:, keep]
    if not len(idx):
        return None, None
    d = T[:, idx] - T[0, idx]
    se = np.full((len(T), 2), np.nan)
    v = None if var is None else var[idx]
    w = None if v is None or not s.weighted else np.where(np.isfinite(v), 1.0 / v, 0.0)
    if w is not None and (w.sum(0) > 0).all():         # inverse-variance weighted
        W = np.where(ok[:, :, None], w[None], 0.0)
        sw = W.sum(1)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(sw > 0, np.sum(W * np.where(ok[:, :, None], d, 0.0), 1) / sw,
                            np.nan)
            se = np.where(sw > 0, 1.0 / np.sqrt(sw), np.nan)
        return mean, se
    if v is not None:                                   # the plain mean's standard error
        n_v = np.maximum(ok.sum(1), 1)[:, None]
        with np.errstate(invalid="ignore"):
            se = np.sqrt(np.sum(np.where(ok[:, :, None], v[None], 0.0), 1)) / n_v
        se[ok.sum(1) == 0] = np.nan
    if ok.all():
        return np.mean(d, axis=1), se
    n_ok = ok.sum(1)
    tot = np.where(ok[:, :, None], d, 0.0).sum(1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n_ok[:, None] > 0, tot / n_ok[:, None], np.nan), se


class EdgeTrack:
    """One-direction Lucas–Kanade of an edge ROI: its shift along the axis it determines.

    A ROI whose texture is an edge along an image axis (:func:`roi_directions`) has
    its motion along the edge undetermined; 2-D LK wanders along it (and OpenCV's
    refuses such features). Here the ROI is one template and only the shift s along
    the edge's normal axis is solved, by inverse-compositional Gauss–Newton on the
    zero-mean template, each frame from the last frame's s:
    s ← s − Σ ∂T (I(x + s) − T) / Σ ∂T². The frame is sampled by a cubic B-spline
    along the axis (the shift is the same for every pixel, so four weights do it,
    exactly; OpenCV's remap rounds positions to 1/32 px). Where that fails (a jump
    of more than the edge's width between frames), the best integer shift by ZNCC
    within ± the ROI's size along the axis starts it again. A match holds when it
    converges and its ZNCC is at least :data:`EDGE_MIN_ZNCC`.

    Parameters
    ----------
    ref : ndarray, shape (height, width)
        The reference frame.
    rect : tuple of int
        The ROI (u0, v0, u1, v1) [px].
    axis : {0, 1}
        The determined axis: 0 (u, a vertical edge) or 1 (v, a horizontal edge).
    """

    def __init__(self, ref: np.ndarray, rect, axis: int):
        self.rect, self.axis = tuple(int(x) for x in rect), int(axis)
        T = self._band(np.asarray(ref, np.float64), 0)
        self.T = T - T.mean()
        self.dT = np.gradient(self.T, axis=0)
        self.H = float(np.sum(self.dT ** 2))
        u0, v0, u1, v1 = self.rect
        self.reach = float((u1 - u0) if self.axis == 0 else (v1 - v0))
        self.margin = int(np.ceil(self.reach)) + 3
        self.s = 0.0

    def _band(self, frame: np.ndarray, margin: int) -> np.ndarray:
        """The ROI's pixels with ``margin`` more along the axis, the axis first (edge
        values repeated beyond the frame)."""
        u0, v0, u1, v1 = self.rect
        f = frame if self.axis == 1 else frame.T
        lo, hi = (v0, v1) if self.axis == 1 else (u0, u1)
        c0, c1 = (u0, u1) if self.axis == 1 else (v0, v1)
        rows = np.clip(np.arange(lo - margin, hi + margin), 0, f.shape[0] - 1)
        return f[rows][:, c0:c1]

    def step(self, frame: np.ndarray) -> tuple[float, bool]:
        """The shift [px] in ``frame`` along the axis, and whether it holds.

        Parameters
        ----------
        frame : ndarray, shape (height, width)
            A later frame.

        Returns
        -------
        shift : float
            Displacement along the axis relative to the reference [px] (NaN if the
            match fails).
        ok : bool
            Converged with ZNCC ≥ :data:`EDGE_MIN_ZNCC`.
        """
        if not self.H > 0:
            return float("nan"), False
        from scipy import ndimage                 # here: a second of the track command's start

        m = self.margin
        band = self._band(np.asarray(frame, np.float64), m)
        c = ndimage.spline_filter1d(band, order=3, axis=0, mode="mirror")
        s, ok, zncc = self._solve(c, self.s)
        if not ok:                                  # a jump: the best integer shift first
            n = self.T.shape[0]
            shifts = np.arange(-int(self.reach), int(self.reach) + 1)
            scores = []
            for k in shifts:
                win = band[m + k:m + k + n]
                win = win - win.mean()
                den = np.sqrt(np.sum(win ** 2) * np.sum(self.T ** 2))
                scores.append(float(np.sum(win * self.T) / den) if den > 0 else -1.0)
            s, ok, zncc = self._solve(c, float(shifts[int(np.argmax(scores))]))
        if ok:
            self.s = s
        return (s if ok else float("nan")), ok

    def _solve(self, c: np.ndarray, s: float) -> tuple[float, bool, float]:
        """Gauss–Newton from ``s`` on the B-spline coefficients ``c`` of the frame's band:
        (shift [px], holds, ZNCC)."""
        m, n = self.margin, self.T.shape[0]
        converged, W = False, None
        for _ in range(EDGE_MAX_ITER):
            k = int(np.floor(s))
            t = s - k
            w = ((1 - t) ** 3 / 6, (3 * t ** 3 - 6 * t ** 2 + 4) / 6,
                 (-3 * t ** 3 + 3 * t ** 2 + 3 * t + 1) / 6, t ** 3 / 6)
            base = m + k
            if base - 1 < 0 or base + n + 2 > c.shape[0]:
                break
            W = sum(wj * c[base - 1 + j:base - 1 + j + n] for j, wj in enumerate(w))
            W = W - W.mean()
            d = float(np.sum(self.dT * (W - self.T))) / self.H
            s -= d
            if abs(d) < EDGE_TOL_PX:
                converged = True
                break
            if abs(s) > self.reach:
                break
        if W is None:
            return float("nan"), False, 0.0
        den = float(np.sqrt(np.sum(W ** 2) * np.sum(self.T ** 2)))
        zncc = float(np.sum(W * self.T)) / den if den > 0 else 0.0
        return s, bool(converged and zncc >= EDGE_MIN_ZNCC and abs(s) <= self.reach), zncc


#: Re-detection (:func:`follow_features`): a point whose valid features fall below this
#: share of those it had at its key frame gets new ones in its last good frame; the old
#: ones are followed this many frames more, the overlap its offset is fitted on.
REDETECT_SHARE = 0.5
REJOIN_OVERLAP = 5
_ALWAYS = np.iinfo(np.int64).max
#: Frame pairs whose differences measure the video's noise (:func:`noise_level`).
NOISE_PAIRS = 8
#: Pyramid levels added for a feature LK lost in a frame (tried again from its last
#: valid position): a jump of the structure or the camera beyond the pyramid's reach.
DEEPER_LEVELS = 2
#: One-direction LK (:class:`EdgeTrack`): iterations, convergence [px], least ZNCC.
EDGE_MAX_ITER = 30
EDGE_TOL_PX = 1e-4
EDGE_MIN_ZNCC = 0.9


def track_frames(frames, points_uv: np.ndarray, labels, *, settings: TrackingSettings,
                 rois: dict | None = None, masks: dict | None = None) -> FeatureTracks:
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
    masks : dict, optional
        label → ndarray of bool, shape (height, width): where a point's features may
        be detected in its ROI (:func:`detect_features`).

    Returns
    -------
    FeatureTracks
        The tracks, where each is valid, what dropped each, the points'
        displacements [px], the skipped frames and the determined axes.

    Raises
    ------
    TrackingError
        No frame, ``labels`` and ``points_uv`` differ in length, the detector
        is DIC (subsets, not features), or a point or its ROI lies outside the
        frame (:func:`roi_rectangle`).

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
    ...     rmse_filter=False, rmse_two_sided=False, svd_filter=False, svd_min=0.0,
    ...     static_filter=False, redetect=True, dic_shape="translation", weighted=False)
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
    p0, owner, determined, rects = detect_features(ref, pts, labels, s, rois=rois,
                                                   masks=masks)
    edge_pts = [k for k, ok in enumerate(determined) if ok.sum() == 1]
    edges = [EdgeTrack(ref, rects[k], int(np.flatnonzero(determined[k])[0])) for k in edge_pts]
    f = follow_features(ref, frames, p0, s, edges=edges, owner=owner, points_uv=pts,
                        labels=labels)
    owner = f.feature_point
    dropped, gamma, disp, se = filter_tracks(
        f.track, owner, f.valid, labels, s, determined=determined,
        skipped=f.frame_status != "", keyframe=f.keyframe, last_frame=f.last_frame,
        replaced=f.replaced, variance=f.variance)
    for j, (k, e) in enumerate(zip(edge_pts, edges)):
        disp[:, k] = np.nan
        disp[:, k, e.axis] = np.where(f.edge_valid[:, j], f.edge_shift[:, j], np.nan)
        se[:, k] = np.nan                   # one-direction LK: 2σ² / Σ ∂T²
        se[:, k, e.axis] = np.where(f.edge_valid[:, j], np.sqrt(
            2.0 * f.noise_level ** 2 / e.H) if e.H > 0 else np.nan, np.nan)
    n = len(labels)
    per_point = np.bincount(owner, weights=f.reseeds, minlength=n).astype(int) \
        if len(owner) else np.zeros(n, int)
    redetections = np.array([len(np.unique(f.keyframe[owner == k])) - 1
                             if np.any(owner == k) else 0 for k in range(n)], int)
    return FeatureTracks(track=f.track, valid=f.valid, feature_point=owner,
                         dropped_by=dropped, similarity=gamma, displacement=disp,
                         reference_uv=pts, frame_status=f.frame_status,
                         determined=determined, reseeds=per_point, keyframe=f.keyframe,
                         redetections=redetections, standard_error=se,
                         noise_level=f.noise_level)
