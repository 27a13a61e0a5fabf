"""Beyond the single-camera floor: plane-constrained back-projection and modal expansion.

A single camera sees two numbers per node, (u, v); a node moves in three,
(x, y, z). Every conversion of Table 3 — TR, OPTTR, INV of Eq. 4 and the
optimised INV of Eq. 10–11 — assumes the third (the out-of-plane y, or the
projective depth w) away, so the truss's lateral motion is read as in-plane
motion. This module holds two alternatives, both from the DLT projection
matrix of Eq. 3 (:mod:`trussnb.method.calibration`) and nothing else the user would
not have:

Plane-constrained back-projection (PC)
    Each pixel's ray is intersected with the near truss plane Y = y₀
    (nominal y₀ = 0) instead of Eq. 4's plane of constant projective depth
    w. On that plane Eq. 3 is a homography of the columns 1, 3 and 4 of Proj,
    so (X, Z, 1)ᵀ ∝ [p₁ p₃ y₀p₂+p₄]⁻¹ (u, v, 1)ᵀ. Exact for in-plane motion
    at any camera yaw and pitch, where Eq. 4 is not (it moves the point
    perpendicular to the optical axis, which for a yawed camera is not the
    truss plane: a systematic error in x).

Modal expansion (MX)
    The 16 near-plane sensors' 3-D displacement is written as a combination
    of K mode shapes of the *nominal* FE model, u(t) = Φ q(t) (Φ: 3n × K),
    and the modal coordinates q(t) are found from all 2n pixel observations
    of a frame through the linearised projection, d(t) ≈ J Φ q(t), with J
    the block-diagonal 2 × 3 Jacobians of Eq. 3 at the nodes (least squares,
    optionally ridge-regularised). Two pixel coordinates cannot separate
    three displacement components at one node, but the mode shapes couple
    the nodes: a lateral mode moves the top chord in y in a pattern that no
    combination of the in-plane (vertical-bending) modes reproduces, so with
    K < 2n the out-of-plane part becomes observable.

Modal out-of-plane correction (MX-PC)
    Only y is taken from the expansion; x and z of each node then come from
    its own two pixel coordinates by intersecting its ray with the plane
    Y = y₀ + ŷ(t) (PC on the displaced plane). The in-plane motion is thus
    not restricted to the span of the modes; the model only supplies what
    the camera cannot see.

None of these functions reads the truth or the true camera. The per-axis
factors (:func:`fit_expansion_factors`) are fitted, like OPTTR's factor and
Eq. 10's scale factors, on the undamaged case's reference displacements only.

Measured (full profile, 11 cases; ``benchmarks/measure_out_of_plane.py``):
mean Table 3 error 0.329e-4 m for MX with K = 11 nominal modes and fitted
factors, against 0.882e-4 (INV), 0.697e-4 (proposed); with exact pixel
motion 0.094e-4 against INV's 0.740e-4. PC alone reproduces TR (0.860e-4):
the near-plane homography of TR is the same intersection.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trussnb.method.calibration import Calibration
from trussnb.method.conversion import correction_factors

__all__ = ["pixel_jacobian", "plane_back_project", "plane_displacement",
           "ModalExpansion",
           "modal_expansion", "out_of_plane_corrected", 
           "expansion_displacement", "fit_expansion_factors", "IN_PLANE"]

#: How :func:`expansion_displacement` gets x and z: from the modes (MX) or
#: from each node's own pixels on the plane displaced by the modal y (MX-PC).
IN_PLANE = ("modal", "pixels")


def _proj(cal) -> np.ndarray:
    P = cal.projection_matrix if isinstance(cal, Calibration) else np.asarray(cal, float)
    if P.shape != (3, 4) or not np.isfinite(P).all():
        raise ValueError(f"need a finite 3×4 projection matrix, got shape {P.shape}")
    return P


def pixel_jacobian(cal: Calibration | np.ndarray, xyz: np.ndarray) -> np.ndarray:
    """Derivative of Eq. 3's pixel position with respect to the point [px/m].

    With h = Proj (X, Y, Z, 1)ᵀ, u = h₁/h₃ and v = h₂/h₃:
    ∂u/∂X_j = (P₁ⱼ − u P₃ⱼ)/h₃ and ∂v/∂X_j = (P₂ⱼ − v P₃ⱼ)/h₃.

    Parameters
    ----------
    cal : Calibration or ndarray, shape (3, 4)
        The calibration or its projection matrix Proj.
    xyz : array_like, shape (n, 3)
        Points [m] in the calibration's coordinates (in front of the camera).

    Returns
    -------
    J : ndarray, shape (n, 2, 3)
        ∂(u, v)/∂(X, Y, Z) at each point [px/m].

    Raises
    ------
    ValueError
        Proj is not a finite 3×4 matrix, ``xyz`` is not a finite (n, 3)
        array, or a point lies in the camera's focal plane (w = 0).
    """
    P = _proj(cal)
    X = np.asarray(xyz, float)
    if X.ndim != 2 or X.shape[1] != 3 or not np.isfinite(X).all():
        raise ValueError(f"xyz must be a finite (n, 3) array, got shape {X.shape}")
    h = X @ P[:, :3].T + P[:, 3]
    if np.any(np.abs(h[:, 2]) < 1e-12):
        raise ValueError("a point lies in the camera's focal plane (w = 0)")
    uv = h[:, :2] / h[:, 2:]
    J = (P[None, :2, :3] - uv[:, :, None] * P[None, 2:3, :3]) / h[:, 2, None, None]
    return J


def plane_back_project(cal: Calibration | np.ndarray, uv: np.ndarray,
                       plane_y: float | np.ndarray = 0.0) -> np.ndarray:
    """Intersect each pixel's ray with the plane Y = ``plane_y``.

    On Y = y₀ Eq. 3 reads w (u, v, 1)ᵀ = [p₁  p₃  y₀ p₂ + p₄] (X, Z, 1)ᵀ (pᵢ the
    columns of Proj), a homography, inverted exactly. Unlike Eq. 4's
    S⁻¹ (w u, w v, w, 1)ᵀ at a fixed w, which keeps the point at constant
    projective depth, this keeps it in the truss plane.

    Parameters
    ----------
    cal : Calibration or ndarray, shape (3, 4)
        The calibration or its projection matrix Proj.
    uv : array_like, shape (…, 2)
        Pixel positions [px], (u column, v row).
    plane_y : float or array_like, optional
        Y of the plane [m]: a scalar or an array broadcastable to
        ``uv[..., 0]`` (e.g. y₀ + an estimated out-of-plane motion per sample).

    Returns
    -------
    xyz : ndarray, shape (…, 3)
        The intersections (X, plane_y, Z) [m].

    Raises
    ------
    ValueError
        Proj is not a finite 3×4 matrix, ``uv``'s last axis is not of length
        2, or a ray is parallel to the plane (the camera looks along it).
    """
    P = _proj(cal)
    uv = np.asarray(uv, float)
    if uv.ndim < 1 or uv.shape[-1] != 2:
        raise ValueError(f"uv must have a last axis of length 2, got shape {uv.shape}")
    y = np.broadcast_to(np.asarray(plane_y, float), uv.shape[:-1])
    # Solve A (X, Z) = b per sample: u (P3·X̃) = P1·X̃ and v (P3·X̃) = P2·X̃
    u, v = uv[..., 0], uv[..., 1]
    a11 = P[0, 0] - u * P[2, 0]
    a12 = P[0, 2] - u * P[2, 2]
    a21 = P[1, 0] - v * P[2, 0]
    a22 = P[1, 2] - v * P[2, 2]
    b1 = u * (P[2, 1] * y + P[2, 3]) - (P[0, 1] * y + P[0, 3])
    b2 = v * (P[2, 1] * y + P[2, 3]) - (P[1, 1] * y + P[1, 3])
    det = a11 * a22 - a12 * a21
    if np.any(np.abs(det[np.isfinite(det)]) < 1e-12 * np.abs(P[:2, :3]).max() ** 2):
        raise ValueError("a ray is parallel to the plane Y = const (camera looks along it)")
    X = (b1 * a22 - a12 * b2) / det
    Z = (a11 * b2 - a21 * b1) / det
    return np.stack([X, np.broadcast_to(y, X.shape), Z], -1)


def plane_displacement(cal: Calibration | np.ndarray, uv0: np.ndarray, d_px: np.ndarray,
                       plane_y: float | np.ndarray = 0.0) -> np.ndarray:
    """PC displacement relative to frame 0; y is zero.

    Exact for motion within Y = plane_y.

    Parameters
    ----------
    cal : Calibration or ndarray, shape (3, 4)
        The calibration or its projection matrix Proj.
    uv0 : array_like, shape (node, 2)
        Reference pixels [px], (u column, v row).
    d_px : array_like, shape (time, node, 2)
        Pixel displacements relative to ``uv0`` [px].
    plane_y : float or array_like, optional
        Y of the plane [m], scalar or broadcastable to (time, node).

    Returns
    -------
    displacement : ndarray, shape (time, node, 3)
        (x, y, z) displacement [m] relative to frame 0.

    Raises
    ------
    ValueError
        ``uv0`` is not (node, 2) or ``d_px`` not (time, node, 2), or
        :func:`plane_back_project` fails.
    """
    uv0, d_px = _check_tracks(uv0, d_px)
    X = plane_back_project(cal, uv0[None] + d_px, plane_y)
    return X - X[:1]


def _check_tracks(uv0, d_px):
    uv0 = np.asarray(uv0, float)
    d_px = np.asarray(d_px, float)
    if uv0.ndim != 2 or uv0.shape[1] != 2:
        raise ValueError(f"uv0 must be (node, 2), got shape {uv0.shape}")
    if d_px.ndim != 3 or d_px.shape[1:] != uv0.shape:
        raise ValueError(f"d_px must be (time, {uv0.shape[0]}, 2), got shape {d_px.shape}")
    return uv0, d_px


# ----- the expansion ---------------------------------------------------------------
@dataclass(frozen=True)
class ModalExpansion:
    """Result of :func:`modal_expansion`.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    displacement : ndarray, shape (time, node, 3)
        Φ q(t) relative to frame 0 [m].
    q : ndarray, shape (time, K)
        Modal coordinates [m] of the unit-norm columns of Φ (NaN in a frame
        whose sensors cannot determine them).
    residual_px : ndarray, shape (time,)
        RMS pixel residual of the fit per frame [px].
    condition : float
        Condition number of the (regularised) design matrix J Φ [1], with all
        sensors (NaN if no frame has them all).
    """

    displacement: np.ndarray
    q: np.ndarray
    residual_px: np.ndarray
    condition: float


def modal_expansion(cal: Calibration | np.ndarray, xyz0: np.ndarray, d_px: np.ndarray,
                    phi: np.ndarray, *, ridge: float = 0.0) -> ModalExpansion:
    """Modal coordinates from all sensors' pixel motion; 3-D displacement Φ q.

    Solves, frame by frame, min_q ‖J Φ q − d(t)‖² + λ² ‖q‖² with J the
    linearised Eq. 3 (:func:`pixel_jacobian` at the nodes ``xyz0``, in the
    calibration's coordinates), Φ the mode shapes with columns scaled to
    unit norm and λ = ``ridge`` · σ_max(J Φ). A sensor with NaN pixels in a
    frame is left out of that frame's fit (its displacement still follows
    from q).

    Parameters
    ----------
    cal : Calibration or ndarray, shape (3, 4)
        The calibration or its projection matrix Proj.
    xyz0 : array_like, shape (node, 3)
        The sensors' nominal coordinates [m].
    d_px : array_like, shape (time, node, 2)
        Pixel displacements relative to the reference frame [px].
    phi : array_like, shape (node, 3, K)
        Mode shapes at the sensors (x, y, z), K ≤ 2·node, any unit (each
        mode is scaled to unit norm).
    ridge : float, optional
        Ridge factor [1], ≥ 0 (0: plain least squares).

    Returns
    -------
    expansion : ModalExpansion
        Displacement [m], modal coordinates, residuals [px] and condition.

    Raises
    ------
    ValueError
        Shapes do not match, K is not in 1 … 2·node, ``phi`` is not finite or
        has a mode that is zero at every sensor, ``ridge`` is negative or not
        finite, or Proj or ``xyz0`` fails :func:`pixel_jacobian`.
    """
    X0 = np.asarray(xyz0, float)
    d = np.asarray(d_px, float)
    phi = np.asarray(phi, float)
    if X0.ndim != 2 or X0.shape[1] != 3:
        raise ValueError(f"xyz0 must be (node, 3), got shape {X0.shape}")
    n = len(X0)
    if d.ndim != 3 or d.shape[1:] != (n, 2):
        raise ValueError(f"d_px must be (time, {n}, 2), got shape {d.shape}")
    if phi.ndim != 3 or phi.shape[:2] != (n, 3):
        raise ValueError(f"phi must be (node={n}, 3, K), got shape {phi.shape}")
    K = phi.shape[2]
    if K < 1 or K > 2 * n:
        raise ValueError(f"need 1 ≤ K ≤ 2·nodes = {2 * n} modes, got {K}")
    if not np.isfinite(phi).all():
        raise ValueError("mode shapes contain NaN or infinite values")
    if ridge < 0 or not np.isfinite(ridge):
        raise ValueError(f"ridge must be finite and ≥ 0, got {ridge}")
    norm = np.linalg.norm(phi.reshape(3 * n, K), axis=0)
    if np.any(norm == 0):
        raise ValueError("a mode shape is zero at every sensor: it cannot be observed")
    phin = phi / norm
    J = pixel_jacobian(cal, X0)                          # (n, 2, 3)
    A = np.einsum("nij,njk->nik", J, phin).reshape(2 * n, K)
    smax = np.linalg.svd(A, compute_uv=False)[0]
    lam = ridge * smax
    rows_ok = np.isfinite(d).all(-1)                     # (time, n)
    q = np.full((len(d), K), np.nan)
    res = np.full(len(d), np.nan)
    cond = np.nan
    patterns, inverse = np.unique(rows_ok, axis=0, return_inverse=True)
    for k, pat in enumerate(patterns):
        frames = np.flatnonzero(inverse.ravel() == k)
        r = np.repeat(pat, 2)
        Ak = A[r]
        if Ak.shape[0] + (K if lam > 0 else 0) < K:
            continue  # too few observations: leave NaN
        Aa = np.vstack([Ak, lam * np.eye(K)]) if lam > 0 else Ak
        s = np.linalg.svd(Aa, compute_uv=False)
        if s[-1] <= 1e-12 * s[0]:
            continue  # the remaining sensors cannot determine these modes
        if pat.all():
            cond = float(s[0] / s[-1])
        b = d[frames][:, pat].reshape(len(frames), -1)
        # the regularisation rows have zero data: only the pixel columns of the
        # pseudo-inverse act
        sol = b @ np.linalg.pinv(Aa)[:, :Ak.shape[0]].T
        q[frames] = sol
        res[frames] = np.sqrt(np.mean((b - sol @ Ak.T) ** 2, axis=1))
    u = np.einsum("njk,tk->tnj", phin, q)
    u0 = np.where(np.isfinite(u[:1]), u[:1], 0.0)
    return ModalExpansion(u - u0, q, res, cond)


def out_of_plane_corrected(cal: Calibration | np.ndarray, uv0: np.ndarray, d_px: np.ndarray,
                           y_est: np.ndarray, plane_y: float = 0.0) -> np.ndarray:
    """MX-PC: x, z of each node from its own pixels, given an estimated y(t).

    Each ray is intersected with the plane Y = plane_y + y_est(t, node)
    (:func:`plane_back_project`).

    Parameters
    ----------
    cal : Calibration or ndarray, shape (3, 4)
        The calibration or its projection matrix Proj.
    uv0 : array_like, shape (node, 2)
        Reference pixels [px], (u column, v row).
    d_px : array_like, shape (time, node, 2)
        Pixel displacements relative to ``uv0`` [px].
    y_est : array_like, shape (time, node)
        Out-of-plane displacement [m], e.g. the y component of
        :func:`modal_expansion`.
    plane_y : float or ndarray, shape (node,), optional
        The nodes' nominal Y [m].

    Returns
    -------
    displacement : ndarray, shape (time, node, 3)
        (x, y, z) displacement [m] relative to frame 0, with
        y = y_est − y_est(0).

    Raises
    ------
    ValueError
        ``uv0``, ``d_px`` or ``y_est`` has the wrong shape, or
        :func:`plane_back_project` fails.
    """
    uv0, d_px = _check_tracks(uv0, d_px)
    y = np.asarray(y_est, float)
    if y.shape != d_px.shape[:2]:
        raise ValueError(f"y_est must be (time, node) = {d_px.shape[:2]}, got {y.shape}")
    X = plane_back_project(cal, uv0[None] + d_px, plane_y + y)
    return X - X[:1]


def expansion_displacement(cal: Calibration | np.ndarray, uv0: np.ndarray, xyz0: np.ndarray,
                           d_px: np.ndarray, phi: np.ndarray, *, ridge: float = 0.0,
                           in_plane: str = "modal", factors=(1.0, 1.0, 1.0)) -> np.ndarray:
    """The out-of-plane-aware conversion: (time, node, 3) displacement [m].

    in_plane = "modal": MX, x, y, z all from Φ q (:func:`modal_expansion`);
    "pixels": MX-PC, y from Φ q, x and z from each node's pixels on the
    displaced plane (:func:`out_of_plane_corrected`). The result is
    multiplied by ``factors`` (x, y, z), e.g. :func:`fit_expansion_factors`
    on the undamaged case's reference displacements (as OPTTR's factor and
    Eq. 10's scale factors are fitted) and frozen; y is scaled before it
    enters the MX-PC correction. A node whose pixels are NaN in a frame
    gets NaN there (the fit uses the other sensors).

    Parameters
    ----------
    cal : Calibration or ndarray, shape (3, 4)
        The calibration or its projection matrix Proj.
    uv0 : array_like, shape (node, 2)
        Reference pixels [px], (u column, v row).
    xyz0 : array_like, shape (node, 3)
        The sensors' nominal coordinates [m].
    d_px : array_like, shape (time, node, 2)
        Pixel displacements relative to ``uv0`` [px].
    phi : array_like, shape (node, 3, K)
        Mode shapes at the sensors, any unit (see :func:`modal_expansion`).
    ridge : float, optional
        Ridge factor [1] of :func:`modal_expansion`.
    in_plane : {"modal", "pixels"}, optional
        Where x and z come from (:data:`IN_PLANE`).
    factors : sequence of float, length 3, optional
        Positive factors on x, y and z [1].

    Returns
    -------
    displacement : ndarray, shape (time, node, 3)
        (x, y, z) displacement [m] relative to frame 0.

    Raises
    ------
    ValueError
        ``in_plane`` is not one of :data:`IN_PLANE`, ``factors`` are not three
        positive numbers, or the shapes do not match (see
        :func:`modal_expansion`).
    """
    if in_plane not in IN_PLANE:
        raise ValueError(f"in_plane must be one of {IN_PLANE}, got {in_plane!r}")
    f = np.asarray(factors, float)
    if f.shape != (3,) or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ValueError(f"factors must be three positive numbers, got {factors}")
    uv0, d_px = _check_tracks(uv0, d_px)
    u = modal_expansion(cal, xyz0, d_px, phi, ridge=ridge).displacement * f
    if in_plane == "pixels":
        xyz0 = np.asarray(xyz0, float)
        u = out_of_plane_corrected(cal, uv0, d_px, u[..., 1], plane_y=xyz0[:, 1])
        u *= np.array([f[0], 1.0, f[2]])
    # like every other conversion: no estimate where the node was not measured
    u[~np.isfinite(d_px).all(-1)] = np.nan
    return u


def fit_expansion_factors(cal: Calibration | np.ndarray, uv0: np.ndarray, xyz0: np.ndarray,
                          d_px: np.ndarray, phi: np.ndarray, ref: np.ndarray, *,
                          ridge: float = 0.0, in_plane: str = "modal") -> np.ndarray:
    """Factors (x, y, z) for :func:`expansion_displacement`, fitted to measured motion.

    The analogue of OPTTR's correction and of Eq. 10's scale factors: on
    the undamaged case, whose sensors' displacements ``ref`` were measured,
    the factors minimising Σ (c·est − ref)² per component
    (:func:`trussnb.method.conversion.correction_factors`), then frozen for
    the other cases. They absorb what a per-axis scale can: the as-built
    versus nominal dimensions and the tracker's gain. For "pixels" (MX-PC)
    the y factor is fitted on the expansion first, then x and z on the
    corrected output.

    Parameters
    ----------
    cal : Calibration or ndarray, shape (3, 4)
        The calibration or its projection matrix Proj.
    uv0 : array_like, shape (node, 2)
        Reference pixels [px], (u column, v row).
    xyz0 : array_like, shape (node, 3)
        The sensors' nominal coordinates [m].
    d_px : array_like, shape (time, node, 2)
        Pixel displacements relative to ``uv0`` [px].
    phi : array_like, shape (node, 3, K)
        Mode shapes at the sensors, any unit (see :func:`modal_expansion`).
    ref : array_like, shape (time, node, 3)
        The sensors' reference displacements [m] (exact, or contact sensors; NaN: none).
    ridge : float, optional
        Ridge factor [1] of :func:`modal_expansion`.
    in_plane : {"modal", "pixels"}, optional
        The variant the factors are for (:data:`IN_PLANE`).

    Returns
    -------
    factors : ndarray, shape (3,)
        Factors on x, y and z [1].

    Raises
    ------
    ValueError
        ``in_plane`` is not one of :data:`IN_PLANE`, the shapes do not match,
        or a component has no motion to fit.
    """
    u = expansion_displacement(cal, uv0, xyz0, d_px, phi, ridge=ridge, in_plane="modal")
    c = correction_factors(u, ref, (0, 1, 2))
    if in_plane == "modal":
        return c
    if in_plane not in IN_PLANE:
        raise ValueError(f"in_plane must be one of {IN_PLANE}, got {in_plane!r}")
    v = expansion_displacement(cal, uv0, xyz0, d_px, phi, ridge=ridge, in_plane="pixels",
                               factors=(1.0, c[1], 1.0))
    cxz = correction_factors(v, ref, (0, 2))
    return np.array([cxz[0], c[1], cxz[2]])
