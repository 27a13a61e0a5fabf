"""Camera calibration by the DLT and the inverse projection (the paper's Eq. 2–5).

The projection matrix ``Proj`` (3×4) maps homogeneous physical coordinates
to pixels, w (u, v, 1)ᵀ = Proj (X, Y, Z, 1)ᵀ (Eq. 3). It is found by the
direct linear transformation (Abdel-Aziz & Karara 1971) with Hartley's
conditioning from at least six picked points that do not all lie on one
plane. Padding it with the row [0 0 0 1] gives the square S (Eq. 4), whose
inverse maps (w u, w v, w, 1)ᵀ back to (X, Y, Z, 1)ᵀ. The projective depth
w of each point is explicit in every function that needs it: a pixel alone
fixes a ray, not a point.

Scale convention: ``Proj`` is scaled so that its third row's first three
entries have unit norm and the picked points lie in front (w > 0); w is
then the point's depth along the optical axis in metres.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

__all__ = ["CalibrationError", "Calibration", "dlt", "backprojection_error",
           "check_points"]


class CalibrationError(ValueError):
    """The point set cannot give a projection matrix (the message says why)."""


def _labels(labels: Sequence[str] | None, n: int) -> list[str]:
    return list(labels) if labels is not None else [f"#{k}" for k in range(n)]


def check_points(uv: np.ndarray, xyz: np.ndarray, *, labels: Sequence[str] | None = None,
                 image_size: tuple[int, int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Validate a DLT point set.

    Parameters
    ----------
    uv : array_like, shape (n, 2)
        Picked pixel positions [px], (u column, v row).
    xyz : array_like, shape (n, 3)
        Their physical coordinates [m].
    labels : sequence of str, optional
        Point names for the error messages (default ``#0``, ``#1``, …).
    image_size : tuple of int, optional
        (width, height) of the image [px]; if given, a point outside the image
        (u outside [0, width − 1] or v outside [0, height − 1]) is an error.

    Returns
    -------
    uv : ndarray of float, shape (n, 2)
        The pixel positions [px].
    xyz : ndarray of float, shape (n, 3)
        The physical coordinates [m].

    Raises
    ------
    CalibrationError
        For fewer than six points, mismatched shapes, NaN or infinite values,
        duplicate points, points outside the image (when ``image_size`` =
        (width, height) is given), or all points on one plane (or a line).
    """
    uv = np.asarray(uv, dtype=float)
    xyz = np.asarray(xyz, dtype=float)
    if uv.ndim != 2 or uv.shape[1] != 2 or xyz.ndim != 2 or xyz.shape[1] != 3:
        raise CalibrationError(f"need uv of shape (n, 2) and xyz of shape (n, 3), got "
                               f"{uv.shape} and {xyz.shape}")
    if len(uv) != len(xyz):
        raise CalibrationError(f"{len(uv)} pixel points but {len(xyz)} physical points")
    names = _labels(labels, len(uv))
    if len(uv) < 6:
        raise CalibrationError(f"the DLT needs at least 6 points, got {len(uv)}")
    bad = ~(np.isfinite(uv).all(1) & np.isfinite(xyz).all(1))
    if bad.any():
        raise CalibrationError(f"NaN or infinite coordinates at points "
                               f"{', '.join(names[k] for k in np.flatnonzero(bad))}")
    for arr, what, tol in ((xyz, "physical", 1e-9), (uv, "pixel", 1e-6)):
        d = np.linalg.norm(arr[:, None] - arr[None], axis=-1)
        i, j = np.nonzero(np.triu(d < tol, 1))
        if len(i):
            raise CalibrationError(f"duplicate {what} points: {names[i[0]]} and {names[j[0]]}")
    if image_size is not None:
        w, h = image_size
        out = (uv[:, 0] < 0) | (uv[:, 0] > w - 1) | (uv[:, 1] < 0) | (uv[:, 1] > h - 1)
        if out.any():
            k = np.flatnonzero(out)[0]
            raise CalibrationError(f"point {names[k]} at (u, v) = ({uv[k, 0]:.1f}, "
                                   f"{uv[k, 1]:.1f}) is outside the {w}×{h} image")
    c = xyz - xyz.mean(0)
    s = np.linalg.svd(c, compute_uv=False)
    if s[2] < 1e-6 * s[0]:
        raise CalibrationError("all points lie on one plane (or a line): the DLT needs "
                               "points on at least two depth levels")
    return uv, xyz


def _normaliser(p: np.ndarray) -> np.ndarray:
    """Hartley's similarity: centroid to 0, mean distance √d."""
    d = p.shape[1]
    c = p.mean(0)
    scale = np.sqrt(d) / np.mean(np.linalg.norm(p - c, axis=1))
    T = np.eye(d + 1)
    T[:d, :d] *= scale
    T[:d, d] = -scale * c
    return T


@dataclass(frozen=True)
class Calibration:
    """A projection matrix and its inverse projection.

    Parameters
    ----------
    projection_matrix : ndarray, shape (3, 4)
        ``Proj`` of Eq. 3, scaled so that w is the depth in metres: it maps
        (X, Y, Z, 1)ᵀ with X, Y, Z [m] to w (u, v, 1)ᵀ with u, v [px] and
        w [m]. Kept as the attribute of the same name.
    """

    projection_matrix: np.ndarray

    @property
    def S(self) -> np.ndarray:
        """Eq. 4's square matrix: ``Proj`` with the row [0 0 0 1] appended.

        Returns
        -------
        S : ndarray, shape (4, 4)
            Maps (X, Y, Z, 1)ᵀ, X, Y, Z [m], to (w u, w v, w, 1)ᵀ, u, v [px], w [m].
        """
        return np.vstack([self.projection_matrix, [0.0, 0.0, 0.0, 1.0]])

    @property
    def S_inv(self) -> np.ndarray:
        """The inverse projection matrix S⁻¹ (Eq. 4).

        Returns
        -------
        S_inv : ndarray, shape (4, 4)
            Maps (w u, w v, w, 1)ᵀ, u, v [px], w [m], back to (X, Y, Z, 1)ᵀ [m].
        """
        return np.linalg.inv(self.S)

    def project(self, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Physical → pixel (Eq. 3).

        Parameters
        ----------
        xyz : array_like, shape (…, 3)
            Physical coordinates [m].

        Returns
        -------
        uv : ndarray, shape (…, 2)
            Pixel positions [px], (u column, v row).
        w : ndarray, shape (…)
            Projective depth [m] (the depth along the optical axis).
        """
        X = np.asarray(xyz, float)
        h = X @ self.projection_matrix[:, :3].T + self.projection_matrix[:, 3]
        return h[..., :2] / h[..., 2:3], h[..., 2]

    def projective_depth(self, xyz: np.ndarray) -> np.ndarray:
        """Projective depth w of known physical points (the third row of Proj applied to them).

        Parameters
        ----------
        xyz : array_like, shape (…, 3)
            Physical coordinates [m].

        Returns
        -------
        w : ndarray, shape (…)
            Projective depth [m].
        """
        return self.project(xyz)[1]

    def back_project(self, uv: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Pixel + projective depth → physical (Eq. 4): S⁻¹ (w u, w v, w, 1)ᵀ.

        Parameters
        ----------
        uv : array_like, shape (…, 2)
            Pixel positions [px], (u column, v row).
        w : array_like, shape (…)
            Projective depths [m], one per pixel position (the shape of
            ``uv[..., 0]``), e.g. from :meth:`projective_depth` of the point's
            nominal position.

        Returns
        -------
        xyz : ndarray, shape (…, 3)
            Physical coordinates [m].
        """
        uv = np.asarray(uv, float)
        w = np.asarray(w, float)
        h = np.stack([w * uv[..., 0], w * uv[..., 1], w, np.ones_like(w)], -1)
        return (h @ self.S_inv.T)[..., :3]

    def reprojection_error(self, uv: np.ndarray, xyz: np.ndarray) -> np.ndarray:
        """Pixel distance between ``uv`` and the projections of ``xyz``.

        Parameters
        ----------
        uv : array_like, shape (…, 2)
            Pixel positions [px], (u column, v row).
        xyz : array_like, shape (…, 3)
            Physical coordinates [m].

        Returns
        -------
        error : ndarray, shape (…)
            Euclidean distance [px].
        """
        return np.linalg.norm(self.project(xyz)[0] - np.asarray(uv, float), axis=-1)

    def camera_center(self) -> np.ndarray:
        """Optical centre: the null vector of Proj [m].

        Returns
        -------
        center : ndarray, shape (3,)
            (X, Y, Z) of the optical centre [m].
        """
        _, _, vt = np.linalg.svd(self.projection_matrix)
        c = vt[-1]
        return c[:3] / c[3]


def dlt(uv: np.ndarray, xyz: np.ndarray, *, labels: Sequence[str] | None = None,
        image_size: tuple[int, int] | None = None, check: bool = True) -> Calibration:
    """Projection matrix from ≥ 6 correspondences by the normalised DLT.

    Parameters
    ----------
    uv : array_like, shape (n, 2)
        Pixel coordinates [px] (u = column, v = row).
    xyz : array_like, shape (n, 3)
        Their physical coordinates [m], not all on one plane.
    labels : sequence of str, optional
        Point names for error messages.
    image_size : tuple of int, optional
        (width, height) [px]. If given, points outside the image are an error.
    check : bool, optional
        Validate the input (:func:`check_points`); the GA turns it off for
        speed, on perturbations of an already validated set.

    Returns
    -------
    calibration : Calibration
        ``Proj`` scaled so that its third row's first three entries have unit
        norm and the points lie in front (w > 0, w the depth [m]).

    Raises
    ------
    CalibrationError
        With ``check``: the point set fails :func:`check_points`, or the
        configuration is degenerate (the DLT has no unique solution).

    Notes
    -----
    Hartley's conditioning (translate to the centroid, scale to mean distance
    √2 in the image and √3 in space), the homogeneous system A p = 0 solved
    by SVD, then de-normalised: Proj = T⁻¹ P̃ U.
    """
    if check:
        uv, xyz = check_points(uv, xyz, labels=labels, image_size=image_size)
    T, U = _normaliser(uv), _normaliser(xyz)
    un = uv @ T[:2, :2].T + T[:2, 2]
    Xn = np.c_[xyz @ U[:3, :3].T + U[:3, 3], np.ones(len(xyz))]
    n = len(uv)
    A = np.zeros((2 * n, 12))
    A[0::2, 0:4] = Xn
    A[0::2, 8:12] = -un[:, :1] * Xn
    A[1::2, 4:8] = Xn
    A[1::2, 8:12] = -un[:, 1:2] * Xn
    _, s, vt = np.linalg.svd(A, full_matrices=False)
    if check and s[-2] < 1e-9 * s[0]:
        raise CalibrationError("degenerate point configuration: the DLT has no unique "
                               "solution")
    P = np.linalg.inv(T) @ vt[-1].reshape(3, 4) @ U
    P /= np.linalg.norm(P[2, :3])
    if np.mean(np.c_[xyz, np.ones(n)] @ P[2]) < 0:
        P = -P
    return Calibration(P)


def backprojection_error(uv: np.ndarray, xyz: np.ndarray, calibration: Calibration | None = None
                         ) -> np.ndarray:
    """Per-point physical error ‖P_i − P_est,i‖ of the inverse projection (Eq. 5).

    P_est,i = S⁻¹ (w_i u_i, w_i v_i, w_i, 1)ᵀ with w_i the projective depth of
    the known point P_i; S from ``calibration`` or, by default, from the DLT
    of (uv, xyz) themselves.

    Parameters
    ----------
    uv : array_like, shape (n, 2)
        Pixel positions [px], (u column, v row).
    xyz : array_like, shape (n, 3)
        The known physical points P_i [m].
    calibration : Calibration, optional
        The calibration whose S is used; default: ``dlt(uv, xyz, check=False)``.

    Returns
    -------
    error : ndarray, shape (n,)
        ‖P_i − P_est,i‖ [m].
    """
    cal = calibration if calibration is not None else dlt(uv, xyz, check=False)
    est = cal.back_project(uv, cal.projective_depth(xyz))
    return np.linalg.norm(est - np.asarray(xyz, float), axis=-1)
