"""Lens distortion without a target: the DLT refined jointly with k1, k2, p1, p2.

The DLT (Eq. 2–3) is a linear pinhole model; a real lens bends straight lines,
most of all an action camera's. Starting from the DLT of the control points,
a nonlinear least-squares fit refines the projection matrix together with
Brown's radial (k1, k2) and tangential (p1, p2) coefficients, in OpenCV's
convention: with (x, y) the ideal image point in normalised coordinates
(about the principal point, in units of the focal length, both read from
the current projection matrix by an RQ decomposition) and r² = x² + y²,

    x_d = x (1 + k1 r² + k2 r⁴) + 2 p1 x y + p2 (r² + 2 x²)
    y_d = y (1 + k1 r² + k2 r⁴) + p1 (r² + 2 y²) + 2 p2 x y.

The standard error of every coefficient comes from the fit's Jacobian, so a
case whose control points are too few or too clustered to determine k1 says
so with numbers (:attr:`DistortedCalibration.k1_determined`).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import scipy.linalg
from scipy.optimize import least_squares

from trussnb.method.calibration import dlt

__all__ = ["DistortedCalibration", "intrinsics_of", "distort", "fit_distortion",
           "undistort_points", "LensCalibration", "LensCalibrationError", "calibrate_lens",
           "undistort_pixels", "distort_pixels"]


def intrinsics_of(P: np.ndarray) -> tuple[float, float, float]:
    """Focal length and principal point of a projection matrix (square pixels).

    Parameters
    ----------
    P : ndarray, shape (3, 4)

    Returns
    -------
    f : float
        Focal length [px] (the mean of K's two diagonal terms).
    cx, cy : float
        Principal point [px].
    """
    K, _ = scipy.linalg.rq(np.asarray(P, float)[:, :3])
    K = K * np.sign(np.diag(K))[None, :]   # positive diagonal (R absorbs the signs)
    K = K / K[2, 2]
    return 0.5 * (abs(K[0, 0]) + abs(K[1, 1])), float(K[0, 2]), float(K[1, 2])


def _project(P: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    h = np.c_[xyz, np.ones(len(xyz))] @ P.T
    return h[:, :2] / h[:, 2:]


def distort(uv: np.ndarray, f: float, cx: float, cy: float, coeffs) -> np.ndarray:
    """Brown's model applied to ideal pixel positions.

    Parameters
    ----------
    uv : ndarray, shape (n, 2)
        Ideal (pinhole) pixel positions [px].
    f, cx, cy : float
        Focal length and principal point [px].
    coeffs : sequence of 4 floats
        k1, k2 [1] and p1, p2 [1].

    Returns
    -------
    ndarray, shape (n, 2)
        Distorted pixel positions [px].
    """
    K = np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])
    return distort_pixels(np.asarray(uv, float), K, coeffs)


@dataclass(frozen=True)
class DistortedCalibration:
    """A projection matrix with the lens distortion fitted jointly.

    Parameters
    ----------
    projection_matrix : ndarray, shape (3, 4)
        The refined pinhole projection (Eq. 3), unit Frobenius norm.
    coeffs : ndarray, shape (4,)
        k1, k2, p1, p2 [1].
    stderr : ndarray, shape (4,)
        Their standard errors [1], from the fit's Jacobian.
    rms_px : float
        RMS reprojection residual of the control points [px].
    rms_dlt_px : float
        The same for the plain DLT [px] (the baseline).
    f, cx, cy : float
        Focal length and principal point [px] of the refined matrix.
    """

    projection_matrix: np.ndarray
    coeffs: np.ndarray
    stderr: np.ndarray
    rms_px: float
    rms_dlt_px: float
    f: float
    cx: float
    cy: float

    @property
    def k1_determined(self) -> bool:
        """Whether k1 is known to better than 10 % (its standard error below a tenth of it)."""
        return bool(abs(self.coeffs[0]) > 0 and self.stderr[0] < 0.1 * abs(self.coeffs[0]))


def fit_distortion(uv: np.ndarray, xyz: np.ndarray, *, tangential: bool = True
                   ) -> DistortedCalibration:
    """Refine the DLT of control points jointly with the lens distortion.

    Parameters
    ----------
    uv : ndarray, shape (n, 2)
        Observed (distorted) pixel positions [px] of the control points.
    xyz : ndarray, shape (n, 3)
        Their 3-D coordinates [m], on at least two depth levels (Eq. 2).
    tangential : bool
        Fit p1, p2 too (else they stay 0).

    Returns
    -------
    DistortedCalibration
        When :attr:`~DistortedCalibration.k1_determined` is False the
        coefficients are not to be used (the points cannot tell the lens
        from the projection): calibrate the lens from a target instead.

    Raises
    ------
    ValueError
        Fewer control points than unknowns (11 of the projection plus 2 or 4).
    """
    uv, xyz = np.asarray(uv, float), np.asarray(xyz, float)
    n_coef = 4 if tangential else 2
    if 2 * len(uv) < 11 + n_coef + 1:
        raise ValueError(f"{len(uv)} control points cannot determine the projection and "
                         f"{n_coef} distortion coefficients; at least "
                         f"{(11 + n_coef) // 2 + 1} are needed")
    P0 = dlt(uv, xyz, check=False).projection_matrix
    P0 = P0 / np.linalg.norm(P0)
    rms0 = float(np.sqrt(np.mean(np.sum((_project(P0, xyz) - uv) ** 2, axis=1))))

    def unpack(z):
        P = z[:12].reshape(3, 4)
        c = np.zeros(4)
        c[:n_coef] = z[12:]
        return P, c

    def residual(z):
        P, c = unpack(z)
        f, cx, cy = intrinsics_of(P)
        r = (distort(_project(P, xyz), f, cx, cy, c) - uv).ravel()
        return np.r_[r, 1e3 * (np.linalg.norm(z[:12]) - 1.0)]   # fixes P's scale

    z0 = np.r_[P0.ravel(), np.zeros(n_coef)]
    sol = least_squares(residual, z0, method="lm", x_scale="jac", max_nfev=2000)
    P, c = unpack(sol.x)
    res = sol.fun[:-1]
    dof = max(1, res.size - (12 + n_coef - 1))
    s2 = float(res @ res) / dof
    # How well the points determine the coefficients: the information they carry
    # about them at the DLT's start (no distortion), where a clustered set of points
    # leaves the coefficients confounded with the projection; the fit's own
    # Jacobian can look well-conditioned at a spurious far-off minimum.
    J = _jacobian(residual, z0)          # with the row that fixes P's scale (the gauge)
    cov = np.linalg.inv(J.T @ J) * max(s2, 1e-12)
    se = np.zeros(4)
    se[:n_coef] = np.sqrt(np.clip(np.diag(cov)[12:], 0, None))
    f, cx, cy = intrinsics_of(P)
    rms = float(np.sqrt(np.mean(res.reshape(-1, 2) ** 2) * 2))
    return DistortedCalibration(P / np.linalg.norm(P), c, se, rms, rms0, f, cx, cy)


def _jacobian(fun, z: np.ndarray) -> np.ndarray:
    """Central-difference Jacobian of ``fun`` at ``z``."""
    cols = []
    for k in range(len(z)):
        h = 1e-6 * max(1.0, abs(z[k])) if k >= 12 else 1e-7
        e = np.zeros_like(z)
        e[k] = h
        cols.append((fun(z + e) - fun(z - e)) / (2 * h))
    return np.stack(cols, axis=1)


def undistort_points(uv: np.ndarray, cal: DistortedCalibration) -> np.ndarray:
    """Pixel positions with the fitted lens distortion removed (OpenCV's iteration).

    Parameters
    ----------
    uv : ndarray, shape (..., 2)
        Observed pixel positions [px].
    cal : DistortedCalibration

    Returns
    -------
    ndarray, shape (..., 2)
        Ideal (pinhole) pixel positions [px], for the pixels-to-metres conversion.
    """
    uv = np.asarray(uv, float)
    K = np.array([[cal.f, 0, cal.cx], [0, cal.f, cal.cy], [0, 0, 1.0]])
    pts = cv2.undistortPoints(uv.reshape(-1, 1, 2), K, cal.coeffs, P=K,
                              criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS,
                                        50, 1e-9))
    return pts.reshape(uv.shape)


@dataclass(frozen=True)
class LensCalibration:
    """A camera's lens from views of a checkerboard.

    Parameters
    ----------
    K : ndarray (3, 3)
        Intrinsic matrix [px].
    coeffs : ndarray (5,)
        OpenCV's (k1, k2, p1, p2, k3) [1] (k3 held at 0: a normal or
        action-camera lens, not a fisheye).
    rms_px : float
        RMS reprojection error of the board corners [px].
    n_views : int
        Views in which the board was found.
    image_size : (int, int)
        (width, height) [px] of the views.
    """

    K: np.ndarray
    coeffs: np.ndarray
    rms_px: float
    n_views: int
    image_size: tuple[int, int]


class LensCalibrationError(ValueError):
    """The lens cannot be calibrated from the views given."""


def calibrate_lens(frames, *, pattern: tuple[int, int] = (9, 6), square_m: float = 0.03,
                   min_views: int = 6) -> LensCalibration:
    """Calibrate the lens from frames of a checkerboard (OpenCV; Zhang 2000).

    The board's inner corners are found (``findChessboardCorners``), refined
    to sub-pixel (``cornerSubPix``, a window of a third of the smallest square,
    at most 23 × 23) and the camera is fitted
    by ``calibrateCamera`` with k3 held at 0.

    Parameters
    ----------
    frames : iterable of ndarray (H, W) uint8
        Grey frames (e.g. a :class:`trussnb.io.video.VideoReader`).
    pattern : (int, int)
        Inner corners (columns, rows).
    square_m : float
        Square side [m] (sets the views' poses only; the lens does not depend on it).
    min_views : int
        Views with a found board needed.

    Returns
    -------
    LensCalibration
        K, the coefficients (k3 = 0), the RMS reprojection error and the views used.

    Raises
    ------
    LensCalibrationError
        Fewer views with the whole board than ``min_views``, or frames of different sizes.
    """
    obj = np.zeros((pattern[0] * pattern[1], 3), np.float32)
    obj[:, :2] = np.mgrid[0:pattern[0], 0:pattern[1]].T.reshape(-1, 2) * square_m
    objs, imgs, size, seen = [], [], None, 0
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)
    for im in frames:
        seen += 1
        im = np.asarray(im)
        if size is None:
            size = (im.shape[1], im.shape[0])
        elif (im.shape[1], im.shape[0]) != size:
            raise LensCalibrationError(f"the target frames differ in size: {size} and "
                                       f"{(im.shape[1], im.shape[0])}")
        ok, c = cv2.findChessboardCorners(im, pattern)
        if not ok:
            continue
        # the sub-pixel window's half-size: a third of the smallest square seen, at most
        # 11 (a window wider than a square converges to a neighbouring corner)
        grid = c.reshape(pattern[1], pattern[0], 2)
        side = min(np.linalg.norm(np.diff(grid, axis=0), axis=-1).min(),
                   np.linalg.norm(np.diff(grid, axis=1), axis=-1).min())
        half = int(np.clip(side / 3, 2, 11))
        objs.append(obj)
        imgs.append(cv2.cornerSubPix(im, c, (half, half), (-1, -1), crit))
    if len(imgs) < min_views:
        raise LensCalibrationError(f"the {pattern[0]}x{pattern[1]} checkerboard was found "
                                   f"in {len(imgs)} of {seen} frames; {min_views} are needed")
    rms, K, d, _, _ = cv2.calibrateCamera(objs, imgs, size, None, None,
                                          flags=cv2.CALIB_FIX_K3)
    return LensCalibration(np.asarray(K, float), np.asarray(d, float).ravel()[:5], float(rms),
                           len(imgs), size)


def distort_pixels(uv: np.ndarray, K: np.ndarray, coeffs) -> np.ndarray:
    """Ideal (pinhole) pixel positions (…, 2) to where the lens of OpenCV's ``coeffs``
    (k1, k2, p1, p2[, k3]) puts them, about ``K``'s principal point (focal lengths
    fx, fy); the one implementation of Brown's model here (:func:`distort` calls it).

    Parameters
    ----------
    uv : array_like, shape (..., 2)
        Pinhole pixel positions [px].
    K : ndarray, shape (3, 3)
        The intrinsic matrix [px].
    coeffs : array_like
        (k1, k2, p1, p2[, k3]) [1]; missing ones are 0.

    Returns
    -------
    ndarray, shape (..., 2)
        The distorted positions [px].
    """
    uv = np.asarray(uv, float)
    k = np.zeros(5)
    c = np.asarray(coeffs, float).ravel()
    k[:len(c)] = c[:5]
    x = (uv[..., 0] - K[0, 2]) / K[0, 0]
    y = (uv[..., 1] - K[1, 2]) / K[1, 1]
    r2 = x * x + y * y
    rad = 1 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]))
    xd = x * rad + 2 * k[2] * x * y + k[3] * (r2 + 2 * x * x)
    yd = y * rad + k[2] * (r2 + 2 * y * y) + 2 * k[3] * x * y
    return np.stack([xd * K[0, 0] + K[0, 2], yd * K[1, 1] + K[1, 2]], -1)


def undistort_pixels(uv: np.ndarray, K: np.ndarray, coeffs) -> np.ndarray:
    """Distorted pixel positions (…, 2) to where a pinhole camera of ``K`` sees them
    (OpenCV's iterative ``undistortPoints`` to 1e-12, NaN kept).

    Parameters
    ----------
    uv : array_like, shape (..., 2)
        Distorted pixel positions [px].
    K : ndarray, shape (3, 3)
        The intrinsic matrix [px].
    coeffs : array_like
        OpenCV's distortion coefficients [1].

    Returns
    -------
    ndarray, shape (..., 2)
        The pinhole positions [px] (NaN where ``uv`` is not finite).
    """
    uv = np.asarray(uv, float)
    flat = uv.reshape(-1, 2)
    out = np.full_like(flat, np.nan)
    ok = np.isfinite(flat).all(1)
    if ok.any():
        crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 100, 1e-12)
        und = cv2.undistortPoints(flat[ok].reshape(-1, 1, 2), np.asarray(K, float),
                                  np.asarray(coeffs, float), None, None,
                                  np.asarray(K, float), crit)
        out[ok] = und.reshape(-1, 2)
    return out.reshape(uv.shape)
