"""Camera-motion compensation from static scene points (issue 16, item 1).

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


def estimate_camera_motion(fixed_uv: np.ndarray, labels, *, threshold_px: float = 0.3,
                           max_outlier_share: float = 0.2) -> CameraMotion:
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

    Returns
    -------
    CameraMotion

    Raises
    ------
    EgoMotionError
        Fewer than 4 static points, or a frame in which fewer than 4 have a track.
    """
    uv = np.asarray(fixed_uv, float)
    if uv.ndim != 3 or uv.shape[2] != 2:
        raise EgoMotionError(f"fixed_uv must be (time, fixed, 2), got {uv.shape}")
    n_t, n_f, _ = uv.shape
    if n_f < 4:
        raise EgoMotionError(f"camera motion needs at least 4 static points, got {n_f}")
    ref = uv[0]
    H = np.repeat(np.eye(3)[None], n_t, axis=0)
    inlier = np.zeros((n_t, n_f), bool)
    inlier[0] = np.isfinite(ref).all(1)

    def fit(t, use):
        ok = use & np.isfinite(uv[t]).all(1) & np.isfinite(ref).all(1)
        if ok.sum() < 4:
            raise EgoMotionError(f"frame {t}: only {int(ok.sum())} static points have a "
                                 f"track; camera motion needs 4")
        Ht, mask = cv2.findHomography(uv[t, ok], ref[ok], cv2.RANSAC, threshold_px)
        if Ht is None:
            raise EgoMotionError(f"frame {t}: no homography fits the static points")
        idx = np.flatnonzero(ok)
        m = np.zeros(n_f, bool)
        m[idx[mask.ravel().astype(bool)]] = True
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
