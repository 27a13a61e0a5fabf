"""Subset matching without KLT's gain bias: ZNSSD with inverse-compositional Gauss–Newton.

Digital image correlation's workhorse (Pan et al. 2013; the solver of DICe,
Ncorr and AL-DIC): a square subset of the reference frame is matched in a
later frame under a first-order (affine) shape function, minimising the
zero-normalised sum of squared differences (ZNSSD), which is insensitive to
a change of brightness and contrast. The inverse-compositional Gauss–Newton
(IC-GN) update keeps the Hessian of the *reference* subset constant, and the
deformed frame is sampled by a bicubic B-spline, whose sub-pixel
interpolation bias is far below a pyramidal KLT's on small windows — the
gain bias measured at 0.85–1.10 per sensor on the rendered truss
(``benchmarks/measure_dic_gain.py``).

Warp parameters p = (u, u_x, u_y, v, v_x, v_y): a reference pixel at offset
(dx, dy) from the subset centre maps to (x + u + u_x dx + u_y dy,
y + v + v_x dx + v_y dy).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

__all__ = ["SubsetMatch", "DICError", "ReferenceSubset", "match_subset", "match_subsets",
           "SubsetTracks", "local_coefficients"]


#: Order of the B-spline interpolant the deformed frames are sampled with (3: bicubic).
SPLINE_ORDER = 3


class DICError(ValueError):
    """A subset cannot be matched (no texture, or it leaves the frame)."""


def _warp_matrix(p: np.ndarray) -> np.ndarray:
    u, ux, uy, v, vx, vy = p
    return np.array([[1 + ux, uy, u], [vx, 1 + vy, v], [0.0, 0.0, 1.0]])


def _params(W: np.ndarray) -> np.ndarray:
    return np.array([W[0, 2], W[0, 0] - 1, W[0, 1], W[1, 2], W[1, 0], W[1, 1] - 1])


@dataclass(frozen=True)
class SubsetMatch:
    """One subset matched in one frame.

    Parameters
    ----------
    p : ndarray, shape (6,)
        Warp (u [px], u_x [1], u_y [1], v [px], v_x [1], v_y [1]).
    zncc : float
        Zero-normalised cross-correlation of the matched subsets, 1 - ZNSSD/2.
    iterations : int
    converged : bool
    """

    p: np.ndarray
    zncc: float
    iterations: int
    converged: bool


class ReferenceSubset:
    """The reference subset and everything IC-GN precomputes on it.

    Parameters
    ----------
    image : ndarray, shape (H, W)
        The reference frame (grey levels).
    center : (float, float)
        Subset centre (u column, v row) [px]; rounded to the nearest pixel.
    size : int
        Subset width and height [px] (odd).

    Raises
    ------
    DICError
        The subset leaves the frame, or has no texture (flat).
    """

    def __init__(self, image: np.ndarray, center, size: int):
        if size % 2 == 0 or size < 7:
            raise DICError(f"subset size must be odd and at least 7, got {size}")
        img = np.asarray(image, float)
        half = size // 2
        cu, cv = int(round(center[0])), int(round(center[1]))
        if cu - half - 1 < 0 or cv - half - 1 < 0 or cu + half + 2 > img.shape[1] \
                or cv + half + 2 > img.shape[0]:
            raise DICError(f"the {size}×{size} subset at ({center[0]:.1f}, {center[1]:.1f}) "
                           f"leaves the {img.shape[1]}×{img.shape[0]} frame")
        self.center = np.array([cu, cv], float)
        self.offset = np.asarray(center, float) - self.center  # point inside the subset
        d = np.arange(-half, half + 1, dtype=float)
        self.dx, self.dy = np.meshgrid(d, d)
        f = img[cv - half:cv + half + 1, cu - half:cu + half + 1]
        # gradients of the same bicubic B-spline the deformed frames are sampled with
        # (a finite difference of the interpolant, not of the pixels: accurate on fine
        # texture, which sets IC-GN's fixed point)
        pad = half + 4
        win = img[cv - pad:cv + pad + 1, cu - pad:cu + pad + 1] if (
            cv - pad >= 0 and cu - pad >= 0 and cv + pad < img.shape[0]
            and cu + pad < img.shape[1]) else None
        if win is None:
            win = np.pad(img, pad, mode="reflect")[cv:cv + 2 * pad + 1, cu:cu + 2 * pad + 1]
        cw = ndimage.spline_filter(win, order=SPLINE_ORDER)
        yy, xx = self.dy + pad, self.dx + pad
        h = 1e-3
        at = lambda y, x: ndimage.map_coordinates(cw, [y, x], order=SPLINE_ORDER,  # noqa: E731
                                                  prefilter=False)
        gx = (at(yy, xx + h) - at(yy, xx - h)) / (2 * h)
        gy = (at(yy + h, xx) - at(yy - h, xx)) / (2 * h)
        self.f = f - f.mean()
        self.f_norm = float(np.sqrt(np.sum(self.f ** 2)))
        if self.f_norm < 1e-6 * size:
            raise DICError(f"the subset at ({center[0]:.1f}, {center[1]:.1f}) has no texture")
        # steepest-descent images ∇f · ∂W/∂p, and the constant Gauss-Newton Hessian
        self.J = np.stack([gx, gx * self.dx, gx * self.dy, gy, gy * self.dx, gy * self.dy],
                          axis=-1).reshape(-1, 6)
        self.H_inv = np.linalg.inv(self.J.T @ self.J)


def match_subset(ref: ReferenceSubset, coeffs: np.ndarray, p0=None, *, max_iter: int = 40,
                 tol: float = 1e-5, origin: tuple[int, int] = (0, 0)) -> SubsetMatch:
    """Match a reference subset in a deformed frame by IC-GN on ZNSSD.

    Parameters
    ----------
    ref : ReferenceSubset
    coeffs : ndarray, shape (H, W)
        The deformed frame's bicubic B-spline coefficients
        (``scipy.ndimage.spline_filter(frame, order=3)``).
    p0 : ndarray, shape (6,), optional
        Initial warp (e.g. the previous frame's); zero by default.
    max_iter : int
    tol : float
        Convergence when the update's norm (translations [px] and gradients
        [1] alike) falls below it.
    origin : (int, int)
        Frame pixel (column, row) of ``coeffs[0, 0]``: the coefficients of a
        window of the frame (:func:`local_coefficients`) rather than of all of it.

    Returns
    -------
    SubsetMatch

    Raises
    ------
    DICError
        The warped subset leaves the frame.
    """
    p = np.zeros(6) if p0 is None else np.asarray(p0, float).copy()
    H, Wd = coeffs.shape
    converged = False
    k = 0
    cx, cy = ref.center[0] - origin[0], ref.center[1] - origin[1]
    for k in range(1, max_iter + 1):
        x = cx + p[0] + (1 + p[1]) * ref.dx + p[2] * ref.dy
        y = cy + p[3] + p[4] * ref.dx + (1 + p[5]) * ref.dy
        if x.min() < 1 or y.min() < 1 or x.max() > Wd - 2 or y.max() > H - 2:
            raise DICError("the warped subset leaves the frame")
        g = ndimage.map_coordinates(coeffs, [y, x], order=SPLINE_ORDER, prefilter=False)
        g = g - g.mean()
        g_norm = float(np.sqrt(np.sum(g ** 2)))
        if g_norm == 0:
            raise DICError("the deformed subset is flat")
        r = (ref.f - (ref.f_norm / g_norm) * g).ravel()
        dp = -ref.H_inv @ (ref.J.T @ r)
        # inverse composition: W(p) <- W(p) ∘ W(dp)^-1
        p = _params(_warp_matrix(p) @ np.linalg.inv(_warp_matrix(dp)))
        if np.linalg.norm(dp) < tol:
            converged = True
            break
    znssd = float(np.sum((ref.f / ref.f_norm - g / g_norm) ** 2))
    return SubsetMatch(p, 1 - znssd / 2, k, converged)


#: Pixels of frame kept around a subset's warped extent when its B-spline coefficients
#: are computed locally: a coefficient's dependence on a pixel k away decays as
#: (2 - √3)^k = 0.268^k, so 12 px leave < 2e-7 of a grey level's influence.
SPLINE_MARGIN = 12


def local_coefficients(frame: np.ndarray, ref: ReferenceSubset, p: np.ndarray,
                       margin: int = SPLINE_MARGIN) -> tuple[np.ndarray, tuple[int, int]]:
    """Bicubic B-spline coefficients of the window of ``frame`` the subset, warped by
    ``p`` (and a step), can reach, and the window's origin (column, row).

    Prefiltering a window instead of the whole frame costs (subset + 2 margin)² per
    point instead of the frame's 2 million pixels, and changes the coefficients
    inside by less than :data:`SPLINE_MARGIN`'s bound.
    """
    half = ref.dx.shape[0] // 2
    ext = half * (1 + np.abs(p[[1, 2, 4, 5]]).sum()) + 2   # the warped subset's half-extent
    H, W = frame.shape
    u = ref.center[0] + p[0]
    v = ref.center[1] + p[3]
    x0 = max(int(np.floor(u - ext)) - margin, 0)
    x1 = min(int(np.ceil(u + ext)) + margin + 1, W)
    y0 = max(int(np.floor(v - ext)) - margin, 0)
    y1 = min(int(np.ceil(v + ext)) + margin + 1, H)
    win = np.asarray(frame[y0:y1, x0:x1], float)
    return ndimage.spline_filter(win, order=SPLINE_ORDER), (x0, y0)


@dataclass(frozen=True)
class SubsetTracks:
    """What :func:`match_subsets` returns, as plain arrays (time, point, …).

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    displacement : ndarray, shape (time, point, 2)
        Each subset's displacement relative to frame 0 [px] (NaN where a match
        failed; 0 in frame 0).
    zncc : ndarray, shape (time, point)
        ZNCC of each match [1].
    iterations : ndarray of int, shape (time, point)
        IC-GN iterations.
    converged : ndarray of bool, shape (time, point)
        IC-GN converged.
    """

    displacement: np.ndarray
    zncc: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray


def match_subsets(frames, points_uv: np.ndarray, labels, *, subset: int, max_iter: int = 40,
                  tol: float = 1e-5) -> SubsetTracks:
    """Track points through grey frames by subset matching, always against frame 0.

    Each frame's warp starts from the previous frame's (the motion between
    frames is small), so no integer-pixel search is needed for structural
    vibration; a subset that stops converging is reported per frame. A video
    file is tracked by :func:`trussnb.stages.video_tracking.track_subsets`.

    Parameters
    ----------
    frames : iterable of ndarray, shape (height, width)
        The frames in order, the reference first.
    points_uv : ndarray, shape (point, 2)
        Points [px] (u column, v row) in frame 0.
    labels : sequence of str, length point
        The points' names (for messages).
    subset : int
        Subset size [px] (odd).
    max_iter, tol : int, float
        As :func:`match_subset`'s.

    Returns
    -------
    SubsetTracks
        Displacements [px], ZNCC, iterations and convergence per frame and point.

    Raises
    ------
    DICError
        No frame, or a subset has no texture or leaves the first frame.

    Warns
    -----
    UserWarning
        A subset was lost in some frames (NaN there).
    """
    pts = np.asarray(points_uv, float).reshape(-1, 2)
    labels = [str(x) for x in labels]
    frames = iter(frames)
    first = next(frames, None)
    if first is None:
        raise DICError("no frame to track")
    first = first.astype(float)
    refs = []
    for label, c in zip(labels, pts):
        try:
            refs.append(ReferenceSubset(first, c, subset))
        except DICError as exc:
            raise DICError(f"point {label}: {exc}") from None
    disp, zncc, its, conv = [np.zeros((len(pts), 2))], [np.ones(len(pts))], \
        [np.zeros(len(pts), int)], [np.ones(len(pts), bool)]
    prev = [np.zeros(6) for _ in pts]
    for frame in frames:
        d, z, n, c = (np.full((len(pts), 2), np.nan), np.full(len(pts), np.nan),
                      np.zeros(len(pts), int), np.zeros(len(pts), bool))
        for k, ref in enumerate(refs):
            coeffs, origin = local_coefficients(frame, ref, prev[k])
            try:
                m = match_subset(ref, coeffs, prev[k], max_iter=max_iter, tol=tol,
                                 origin=origin)
            except DICError:
                continue
            ox, oy = ref.offset
            d[k] = (m.p[0] + m.p[1] * ox + m.p[2] * oy, m.p[3] + m.p[4] * ox + m.p[5] * oy)
            z[k], n[k], c[k] = m.zncc, m.iterations, m.converged
            prev[k] = m.p
        disp.append(d)
        zncc.append(z)
        its.append(n)
        conv.append(c)
    lost = np.isnan(np.stack(disp)[:, :, 0]).sum(0)
    if lost.any():
        warnings.warn("subset matching lost " + ", ".join(
            f"{labels[k]} in {int(n)} frames" for k, n in enumerate(lost) if n) +
            " (the warped subset left the frame or went flat); NaN there", stacklevel=2)
    return SubsetTracks(displacement=np.stack(disp), zncc=np.stack(zncc),
                        iterations=np.stack(its), converged=np.stack(conv))
