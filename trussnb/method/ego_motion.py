"""Camera-motion compensation from static scene points.

On a real site the camera moves too: wind on the tripod, a footbridge under
it, thermal drift. Every tracked pixel motion is then the structure's motion
plus the camera's. Points the user knows to be static (abutments, piers,
buildings behind) are tracked like the measurement points; their motion is
the camera's alone. Per frame, the image motion of the static scene is fitted
as a homography H_t that maps frame-t pixels to frame-0 pixels (exact for a
rotating camera, and for any camera motion of a planar or distant scene),
robustly (RANSAC, so a "static" point that is not static is outvoted and
reported), and every measurement point's position is mapped back through it:
its displacement is then relative to the static scene.

Three models of that image motion (``model``): the full homography (8
degrees of freedom, exact for a rotating camera), a similarity (rotation
about the optical axis, scale and shift: 4) and a shift (2). A tripod's
jitter is a rotation of ~1e-5 rad: its image motion is a shift and a roll
to within ~1e-4 px over the frame, so the smaller models lose nothing
exact and, with a few static points clustered at the image's edges (an
abutment, a sign), extrapolate far less noise into the measurement points
than the homography's perspective terms do.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["CameraMotion", "EgoMotionError", "estimate_camera_motion", "compensate"]


class EgoMotionError(ValueError):
    """Camera motion cannot be estimated (too few static points with a track)."""


@dataclass(frozen=True)
class CameraMotion:
    """Per-frame camera motion estimated from the static points.

    Parameters
    ----------
    homography : ndarray, shape (time, 3, 3)
        H_t mapping frame-t pixel positions to frame-0 ones (H_0 = I).
    residual_px : ndarray, shape (time, fixed)
        Distance [px] of each static point's mapped position from its frame-0
        position (NaN where its track is lost).
    inlier : ndarray of bool, shape (time, fixed)
        Whether RANSAC counted the point as static in that frame.
    moving : list of str
        Static points that are not: outliers in more than ``max_outlier_share``
        of the frames.
    """

    homography: np.ndarray
    residual_px: np.ndarray
    inlier: np.ndarray
    moving: list


def _apply(H: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Homographies H (..., 3, 3) applied to points xy (..., 2) [px] (broadcast)."""
    p = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1)
    q = np.einsum("...ij,...j->...i", H, p)
    return q[..., :2] / q[..., 2:]


#: Least static points per model (what it needs; a moving one is outvoted only with more).
MIN_POINTS = {"homography": 4, "similarity": 2, "translation": 1}


def _fit_model(src: np.ndarray, dst: np.ndarray, model: str, threshold_px: float):
    """One frame's map src → dst (3×3) and RANSAC's inlier mask, or (None, None)."""
    if model == "homography":
        H, mask = cv2.findHomography(src, dst, cv2.RANSAC, threshold_px)
        return H, None if mask is None else mask.ravel().astype(bool)
    if model == "similarity":
        A, mask = cv2.estimateAffinePartial2D(src, dst, method=cv2.RANSAC,
                                              ransacReprojThreshold=threshold_px,
                                              maxIters=2000, confidence=0.999,
                                              refineIters=20)
        if A is None:
            return None, None
        return np.vstack([A, [0.0, 0.0, 1.0]]), mask.ravel().astype(bool)
    # a shift: the median is its robust fit; the points within the threshold refine it
    shift = np.median(dst - src, axis=0)
    mask = np.linalg.norm(dst - src - shift, axis=1) <= threshold_px
    if mask.sum() >= 1:
        shift = np.mean((dst - src)[mask], axis=0)
    H = np.eye(3)
    H[:2, 2] = shift
    return H, mask


def estimate_camera_motion(fixed_uv: np.ndarray, labels, *, threshold_px: float = 0.3,
                           max_outlier_share: float = 0.2, model: str = "homography"
                           ) -> CameraMotion:
    """Fit the static scene's image motion, frame by frame (RANSAC homography).

    Parameters
    ----------
    fixed_uv : ndarray, shape (time, fixed, 2)
        Tracked positions [px] of the static points (NaN where lost).
    labels : sequence of str, (fixed,)
        Their names, for the report of a point that moves.
    threshold_px : float
        RANSAC's inlier distance [px].
    max_outlier_share : float
        A static point that is an outlier in more than this share of the
        frames is reported as moving (and never trusted).
    model : {"homography", "similarity", "translation"}
        The image motion fitted (see the module docstring).

    Returns
    -------
    CameraMotion

    Raises
    ------
    EgoMotionError
        Fewer static points than :data:`MIN_POINTS` of the model, or a frame
        in which fewer have a track.
    """
    if model not in MIN_POINTS:
        raise ValueError(f"model must be one of {', '.join(MIN_POINTS)}, not {model!r}")
    need = MIN_POINTS[model]
    uv = np.asarray(fixed_uv, float)
    if uv.ndim != 3 or uv.shape[2] != 2:
        raise EgoMotionError(f"fixed_uv must be (time, fixed, 2), got {uv.shape}")
    n_t, n_f, _ = uv.shape
    if n_f < need:
        raise EgoMotionError(f"camera motion ({model}) needs at least {need} static points, "
                             f"got {n_f}")
    ref = uv[0]
    H = np.repeat(np.eye(3)[None], n_t, axis=0)
    inlier = np.zeros((n_t, n_f), bool)
    inlier[0] = np.isfinite(ref).all(1)

    def fit(t, use):
        ok = use & np.isfinite(uv[t]).all(1) & np.isfinite(ref).all(1)
        if ok.sum() < need:
            raise EgoMotionError(f"frame {t}: only {int(ok.sum())} static points have a "
                                 f"track; camera motion ({model}) needs {need}")
        Ht, mask = _fit_model(uv[t, ok], ref[ok], model, threshold_px)
        if Ht is None:
            raise EgoMotionError(f"frame {t}: no {model} fits the static points")
        idx = np.flatnonzero(ok)
        m = np.zeros(n_f, bool)
        m[idx[mask]] = True
        return Ht, m

    for t in range(1, n_t):
        H[t], inlier[t] = fit(t, np.ones(n_f, bool))
    share_out = 1 - inlier[1:].mean(0) if n_t > 1 else np.zeros(n_f)
    moving = [str(labels[k]) for k in np.flatnonzero(share_out > max_outlier_share)]
    if moving:  # refit without them, so that they never pull the camera
        keep = share_out <= max_outlier_share
        for t in range(1, n_t):
            H[t], inlier[t] = fit(t, keep)
    resid = np.linalg.norm(_apply(H[:, None], uv) - ref[None], axis=-1)
    return CameraMotion(H, resid, inlier, moving)


def compensate(motion: CameraMotion, reference_uv: np.ndarray, displacement_px: np.ndarray
               ) -> np.ndarray:
    """Measurement points' displacement relative to the static scene.

    Parameters
    ----------
    motion : CameraMotion
    reference_uv : ndarray, shape (point, 2)
        The points' frame-0 positions [px].
    displacement_px : ndarray, shape (time, point, 2)
        Their tracked displacement [px], camera motion included.

    Returns
    -------
    ndarray, shape (time, point, 2)
        The displacement [px] with the camera's image motion removed.
    """
    pos = np.asarray(reference_uv, float)[None] + np.asarray(displacement_px, float)
    mapped = _apply(motion.homography[:, None], pos)
    return mapped - np.asarray(reference_uv, float)[None]
