"""Lens distortion without a target: the DLT refined jointly with k1, k2, p1, p2 (issue 16, item 2b).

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
           "undistort_points"]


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
    k1, k2, p1, p2 = coeffs
    x, y = (uv[:, 0] - cx) / f, (uv[:, 1] - cy) / f
    r2 = x * x + y * y
    rad = 1 + k1 * r2 + k2 * r2 * r2
    xd = x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.c_[cx + f * xd, cy + f * yd]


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
