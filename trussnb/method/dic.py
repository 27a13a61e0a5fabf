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

Shape function. :class:`ReferenceSubset` and :func:`match_subset` take the
first-order (affine) warp above (``shape="affine"``, the default there) or its
translation alone (``shape="translation"``, zero-order: u and v, the gradients
held at 0). The tracker :func:`match_subsets` takes either (``shape``; "affine"
by default, the first tracker, whose tests pin its behaviour; the stages take the
schema's ``tracking.dic_shape``); the translation is the better choice for structural vibration: on real
photographs moved rigidly through H.264
(``benchmarks/bench_textures.py``, tune seeds) the affine warp's four gradients
trade against the translation wherever a subset's texture lies off its centre
(a brick's mortar line, a cup's rim at one side) — the centre's translation is
then an extrapolation, and IC-GN converges slowly along that direction: RMS
0.032 px (0.021 on the same frames before the codec), against 0.018 (0.007) with
the translation alone; the brick's worst point's mean error 0.18 px against 0.02. A bridge's
subsets translate: strains of 1e-4 and rotations of 1e-3 rad move a 41 px
subset's corners by less than 0.02 px.

Periodic textures. A subset whose texture repeats within the search's reach
has a twin: a second peak of its correlation surface that the integer search,
or IC-GN from a start past half a period, can lock on, and near which the
sub-pixel solution is pulled. :func:`subset_periodicity` measures the reference
subset's autocorrelation (its ZNCC against the reference frame at every integer
shift within the radius); a local maximum other than the centre scoring at
least :data:`PERIODIC_ZNCC` flags the subset: :func:`match_subsets` warns naming
it (the twin's offset and score) and gives it :data:`PERIODIC_WEIGHT` of its
weight (:attr:`SubsetTracks.weight`).

Through a video (:func:`match_subsets`) each frame's IC-GN starts from the
previous frame's warp; where that fails, or the subset moves more than a pixel,
an integer-pixel ZNCC search (:func:`search_subset`, ``cv2.matchTemplate``)
around the previous position finds it and IC-GN starts there: a motion of a few
pixels between frames, past IC-GN's capture range on fine texture, is caught. A
subset that reaches the frame's edge is clipped to the part inside
(:class:`ReferenceSubset`).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from trussnb.method.tracking import TrackingError

__all__ = ["SubsetMatch", "DICError", "ReferenceSubset", "match_subset", "match_subsets",
           "SubsetTracks", "local_coefficients", "search_subset", "default_search",
           "subset_periodicity", "Periodicity"]


#: Order of the B-spline interpolant the deformed frames are sampled with (3: bicubic).
SPLINE_ORDER = 3

#: The shape functions: the warp parameters each one solves for (indices into p).
SHAPES = {"affine": (0, 1, 2, 3, 4, 5), "translation": (0, 3)}

#: The shape function recommended for :func:`match_subsets` on structural vibration
#: (the module docstring says why): the schema's ``tracking.dic_shape`` default.
TRACK_SHAPE = "translation"

#: A secondary peak of a subset's autocorrelation [ZNCC] at or above this flags the
#: subset periodic. Chosen on the autocorrelations alone (tune seeds of
#: ``benchmarks/bench_textures.py``, no tracking error looked at): of the 94 subsets
#: of 41 px on eight photographs, 19 have a secondary peak (inside the ±10 px
#: shifts), scoring 0.09-0.83 (the highest on repeated detail in camera); a grating's
#: twins score 0.95-1.
PERIODIC_ZNCC = 0.9

#: Smallest radius [px] of the autocorrelation :func:`match_subsets` looks for twins in
#: (the search's half-width when larger: the reach of a twin).
PERIODIC_RADIUS = 2

#: The factor a periodic subset's weight is multiplied by: its error is not the noise's
#: (a periodic brick texture was tracked to 0.116 px where five others were at
#: 0.025-0.041 px: a variance about ten times larger).
PERIODIC_WEIGHT = 0.1


#: Fewest pixels a masked subset (:class:`ReferenceSubset`'s ``mask``) may hold.
MIN_MASK_PIXELS = 25
#: Smallest width and height [px] a subset clipped by the frame's edge may keep
#: (:class:`ReferenceSubset`'s ``min_size``).
MIN_CLIPPED_SUBSET = 11

#: Pixels a clipped subset keeps from the frame's edge: 1 for the bicubic spline's
#: support, 2 for motion towards the edge before the match is lost.
CLIP_MARGIN = 3


class DICError(TrackingError):
    """A subset cannot be matched (no texture, or it leaves the frame).

    A :class:`~trussnb.method.tracking.TrackingError` (so a ``ValueError``): the
    callers that report a tracking problem as one line report this one too.
    """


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

    A subset that does not fit in the frame (with the pixel the bicubic spline
    needs around it) is clipped to its part at least :data:`CLIP_MARGIN` px
    inside the frame, if that part is at least ``min_size`` px each way; its
    centre, the origin of the warp, stays at the point.

    Parameters
    ----------
    image : ndarray, shape (H, W)
        The reference frame (grey levels, any real dtype).
    center : (float, float)
        Subset centre (u column, v row) [px]; rounded to the nearest pixel.
    size : int
        Subset width and height [px] (odd).
    min_size : int, optional
        Smallest width and height [px] a subset clipped by the frame's edge may
        keep (default :data:`MIN_CLIPPED_SUBSET`, 11; at most ``size``).
    name : str, optional
        The point's name: messages then begin "point <name>: ".
    shape : {"affine", "translation"}, optional
        The shape function IC-GN solves for (default "affine"; "translation":
        u and v only, the gradients held at those of the start).
    mask : ndarray of bool, shape (H, W), optional
        The frame's pixels the subset may use (e.g. the members',
        :func:`trussnb.method.member_masks.sensor_masks`): ZNSSD, its mean, norm
        and Gauss-Newton Hessian over the subset's pixels where it is True (the
        ROI masks of DIC codes); the coarse search still takes the whole square.
        At least :data:`MIN_MASK_PIXELS` of them.

    Attributes
    ----------
    center : ndarray, shape (2,)
        The subset centre (the rounded ``center``) [px].
    offset : ndarray, shape (2,)
        ``center`` (the point) minus the subset centre [px].
    dx, dy : ndarray, shape (rows, columns), or (pixels,) with a mask
        The subset pixels' offsets from its centre [px] (with a mask: of the
        masked pixels, in row order).
    extent : tuple of int
        The subset square's (lo_x, hi_x, lo_y, hi_y) offsets from its centre [px].
    pixels : int
        The pixels ZNSSD runs over.
    shape : (int, int)
        The subset's (rows, columns): (``size``, ``size``) unless clipped.
    clipped : bool
        The frame's edge clipped the subset.
    half : int
        The subset's largest extent from its centre [px] (``size // 2``).
    shape_function : str
        The shape function (``shape``).
    translation_cov : ndarray, shape (2, 2)
        (JᵀJ)⁻¹ of the translation alone [px² per grey level²]: times the
        variance of the noise of both frames (2σ²), the covariance of (u, v).

    Raises
    ------
    DICError
        One line: the size is even or below 7; the image is not 2-D; the point
        lies outside the frame; the subset leaves the frame and the part inside
        is below ``min_size`` (naming the point, its position, the frame and
        subset sizes); the subset has no texture (flat) or texture in one
        direction only.

    Warns
    -----
    UserWarning
        The subset was clipped by the frame's edge (naming the point and the
        clipped size).
    """

    def __init__(self, image: np.ndarray, center, size: int, *,
                 min_size: int = MIN_CLIPPED_SUBSET, name: str | None = None,
                 shape: str = "affine", mask: np.ndarray | None = None):
        who = "" if name is None else f"point {name}: "
        if shape not in SHAPES:
            raise DICError(f"{who}unknown shape function {shape!r}; choose one of "
                           f"{', '.join(SHAPES)}")
        self.shape_function = shape
        if size % 2 == 0 or size < 7:
            raise DICError(f"{who}subset size must be odd and at least 7, got {size}")
        img = np.asarray(image, float)
        if img.ndim != 2:
            raise DICError(f"{who}the frame must be grey, 2-D (height, width); got shape "
                           f"{img.shape}")
        half = size // 2
        cu, cv = int(round(center[0])), int(round(center[1]))
        Hf, Wf = img.shape
        at_ = f"at ({center[0]:.1f}, {center[1]:.1f})"
        lo_x = lo_y = -half
        hi_x = hi_y = half
        if cu - half - 1 < 0 or cv - half - 1 < 0 or cu + half + 2 > Wf or cv + half + 2 > Hf:
            if not (0 <= cu < Wf and 0 <= cv < Hf):
                raise DICError(f"{who}the point {at_} lies outside the {Wf}×{Hf} frame")
            lo_x, hi_x = max(-half, CLIP_MARGIN - cu), min(half, Wf - 1 - CLIP_MARGIN - cu)
            lo_y, hi_y = max(-half, CLIP_MARGIN - cv), min(half, Hf - 1 - CLIP_MARGIN - cv)
            nx, ny = max(hi_x - lo_x + 1, 0), max(hi_y - lo_y + 1, 0)
            need = min(int(min_size), size)
            if nx < need or ny < need:
                raise DICError(f"{who}the {size}×{size} px subset {at_} leaves the {Wf}×{Hf} "
                               f"frame and its part inside ({nx}×{ny} px, {CLIP_MARGIN} px "
                               f"from the edge) is below the {need}×{need} px minimum: pick "
                               f"a point further from the edge or a smaller subset")
            warnings.warn(f"{who}the {size}×{size} px subset {at_} reaches the edge of the "
                          f"{Wf}×{Hf} frame; clipped to {nx}×{ny} px (width × height) "
                          f"inside it", stacklevel=2)
        self.clipped = (lo_x, hi_x, lo_y, hi_y) != (-half, half, -half, half)
        self.half = half
        self.center = np.array([cu, cv], float)
        self.offset = np.asarray(center, float) - self.center  # point inside the subset
        self.dx, self.dy = np.meshgrid(np.arange(lo_x, hi_x + 1, dtype=float),
                                       np.arange(lo_y, hi_y + 1, dtype=float))
        self.shape = self.dx.shape
        self.extent = (lo_x, hi_x, lo_y, hi_y)
        f = img[cv + lo_y:cv + hi_y + 1, cu + lo_x:cu + hi_x + 1]
        # the coarse search's template (ZNCC ignores the mean; OpenCV wants float32)
        self.template = np.ascontiguousarray(f, np.float32)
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
        if mask is not None:                    # ZNSSD over the mask's pixels only
            sel = np.asarray(mask, bool)[cv + lo_y:cv + hi_y + 1, cu + lo_x:cu + hi_x + 1]
            if sel.sum() < MIN_MASK_PIXELS:
                raise DICError(f"{who}the subset {at_} holds {int(sel.sum())} pixels of its "
                               f"mask, fewer than {MIN_MASK_PIXELS}")
            f, gx, gy, self.dx, self.dy = (a[sel] for a in (f, gx, gy, self.dx, self.dy))
        self.pixels = int(f.size)
        self.f = f - f.mean()
        self.f_norm = float(np.sqrt(np.sum(self.f ** 2)))
        if self.f_norm < 1e-6 * size:
            raise DICError(f"{who}the subset {at_} has no texture")
        # steepest-descent images ∇f · ∂W/∂p, and the constant Gauss-Newton Hessian
        self.J = np.stack([gx, gx * self.dx, gx * self.dy, gy, gy * self.dx, gy * self.dy],
                          axis=-1).reshape(-1, 6)
        JtJ = self.J.T @ self.J
        # textured subsets measure 1e2-1e5 (the columns' scales differ by the subset's
        # half-width); stripes or one edge (motion along them undetermined) ~1e26
        if not np.isfinite(JtJ).all() or np.linalg.cond(JtJ) > 1e10:
            raise DICError(f"{who}the subset {at_} has texture in one direction only (an "
                           f"edge or stripes): its motion along them is undetermined")
        self.H_inv = np.linalg.inv(JtJ)
        self.translation_cov = np.linalg.inv(JtJ[np.ix_([0, 3], [0, 3])])
        # the parameters solved for: their steepest-descent images and inverse Hessian
        self.active = np.array(SHAPES[shape])
        self.J_active = np.ascontiguousarray(self.J[:, self.active])
        self.H_inv_active = np.linalg.inv(JtJ[np.ix_(self.active, self.active)])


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
        dp = np.zeros(6)
        dp[ref.active] = -ref.H_inv_active @ (ref.J_active.T @ r)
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

    Parameters
    ----------
    frame : ndarray, shape (H, W)
        The deformed frame (grey levels).
    ref : ReferenceSubset
        The reference subset (its centre and size).
    p : ndarray, shape (6,)
        The current warp (u, u_x, u_y, v, v_x, v_y).
    margin : int, optional
        Pixels added on every side beyond the warped subset's reach [px].

    Returns
    -------
    coefficients : ndarray
        The window's spline coefficients (clipped to the frame).
    origin : tuple of int
        The window's first (column, row) in the frame [px].
    """
    half = ref.half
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


#: How much better [ZNCC] the coarse search's best match must be than the subset at the
#: previous warp for IC-GN to start from it instead; and a second start's match than
#: the first's to replace it.
SEARCH_MARGIN = 0.05


def default_search(subset: int) -> int:
    """The coarse search's default half-width [px] for a subset of ``subset`` px:
    ``max(3, subset // 4)`` (10 px for a 41 px subset).

    Parameters
    ----------
    subset : int
        Subset size [px].

    Returns
    -------
    int
        Search half-width [px].
    """
    return max(3, int(subset) // 4)


def search_subset(ref: ReferenceSubset, frame: np.ndarray, p: np.ndarray,
                  radius: int) -> tuple[float, float, float] | None:
    """Integer-pixel search for the reference subset in ``frame`` by ZNCC.

    The unwarped reference subset is correlated (``cv2.matchTemplate``,
    ``TM_CCOEFF_NORMED``) at every integer shift within ``radius`` px of the
    position the warp ``p`` predicts, over the part of that window inside the
    frame; the best shift is refined by a parabola through its neighbours
    (at most half a pixel each way).

    Parameters
    ----------
    ref : ReferenceSubset
        The reference subset.
    frame : ndarray, shape (H, W)
        The deformed frame (grey levels, any real dtype).
    p : ndarray, shape (6,)
        The predicted warp (e.g. the previous frame's); only its translation
        (``p[0]``, ``p[3]``) is used.
    radius : int
        Search half-width [px] around the prediction.

    Returns
    -------
    (float, float, float) or None
        The subset centre's translation (u, v) [px] at the best match, and the
        ZNCC there [1]; None when the window left inside the frame is smaller
        than the subset.
    """
    radius = int(radius)
    H, W = frame.shape
    lo_x, hi_x, lo_y, hi_y = ref.extent
    cu, cv = int(ref.center[0]), int(ref.center[1])
    pu, pv = cu + int(round(p[0])), cv + int(round(p[3]))
    x0, x1 = max(pu + lo_x - radius, 0), min(pu + hi_x + radius + 1, W)
    y0, y1 = max(pv + lo_y - radius, 0), min(pv + hi_y + radius + 1, H)
    ny, nx = ref.template.shape
    if x1 - x0 < nx or y1 - y0 < ny:
        return None
    win = frame[y0:y1, x0:x1]
    if win.dtype != np.float32:
        win = win.astype(np.float32)
    r = cv2.matchTemplate(win, ref.template, cv2.TM_CCOEFF_NORMED)
    # (kept lean: called for every subset in a fast frame.) OpenCV gives a flat window 0;
    # a non-finite score, should one appear, is never the best
    _, best, _, (j, i) = cv2.minMaxLoc(r)
    if not np.isfinite(r).all():
        r = np.nan_to_num(r, nan=-1.0, posinf=-1.0, neginf=-1.0)
        _, best, _, (j, i) = cv2.minMaxLoc(r)
    rows, cols = r.shape
    di = _vertex(float(r[i - 1, j]), best, float(r[i + 1, j])) if 0 < i < rows - 1 else 0.0
    dj = _vertex(float(r[i, j - 1]), best, float(r[i, j + 1])) if 0 < j < cols - 1 else 0.0
    return (x0 + j + dj - (cu + lo_x), y0 + i + di - (cv + lo_y), float(best))


def _vertex(a: float, b: float, c: float) -> float:
    """The vertex of the parabola through (-1, a), (0, b), (1, c), within ±0.5
    (0 unless b is a maximum's sample)."""
    den = a - 2.0 * b + c
    return min(max(0.5 * (a - c) / den, -0.5), 0.5) if den < 0 else 0.0


@dataclass(frozen=True)
class Periodicity:
    """What :func:`subset_periodicity` finds in a reference subset's autocorrelation.

    Parameters
    ----------
    periodic : bool
        A secondary peak scores at least the threshold: the texture repeats.
    twin_zncc : float
        ZNCC [1] of the highest secondary peak (a local maximum other than the
        centre) within the radius; -1 when there is none.
    twin_offset : (float, float)
        That peak's offset (du, dv) [px] from the subset (NaN when there is none).
    """

    periodic: bool
    twin_zncc: float
    twin_offset: tuple[float, float]


def subset_periodicity(ref: ReferenceSubset, image: np.ndarray, radius: int, *,
                       threshold: float = PERIODIC_ZNCC) -> Periodicity:
    """The reference subset's autocorrelation: is there a twin within ``radius`` px?

    The subset is correlated (ZNCC, ``cv2.matchTemplate``) with the reference
    frame at every integer shift within ``radius`` px of its own place (the part
    of that window inside the frame). The centre scores 1; a periodic texture has
    further local maxima (3 × 3) that score almost as much, a random or natural
    texture's correlation falls away from the centre with at most low ripples.
    A maximum on the border of the shifts is not a peak (a ridge along an edge
    rising out of reach).

    Parameters
    ----------
    ref : ReferenceSubset
        The subset, of ``image``.
    image : ndarray, shape (H, W)
        The reference frame the subset was cut from.
    radius : int
        Largest shift [px] each way (at least 2).
    threshold : float, optional
        The least ZNCC [1] of a secondary peak that makes the subset periodic
        (default :data:`PERIODIC_ZNCC`).

    Returns
    -------
    Periodicity
        Whether it is periodic, and the highest secondary peak's score and offset.

    Examples
    --------
    A grating repeating every 5 px across and 6 px down has twins 5 and 6 px
    away; a random speckle has none:

    >>> import numpy as np
    >>> from scipy import ndimage
    >>> y, x = np.mgrid[:120, :120]
    >>> grating = 128 + 60 * np.sin(2 * np.pi * x / 5) * np.sin(2 * np.pi * y / 6)
    >>> p = subset_periodicity(ReferenceSubset(grating, (60, 60), 31), grating, 8)
    >>> p.periodic, round(p.twin_zncc, 2)
    (True, 1.0)
    >>> sp = ndimage.gaussian_filter(np.random.default_rng(0).normal(size=(120, 120)), 1.5)
    >>> speckle = 128 + 40 * sp / sp.std()
    >>> subset_periodicity(ReferenceSubset(speckle, (60, 60), 31), speckle, 8).periodic
    False
    """
    radius = max(int(radius), 2)
    img = np.asarray(image)
    Hf, Wf = img.shape
    lo_x, hi_x, lo_y, hi_y = ref.extent
    cu, cv = int(ref.center[0]), int(ref.center[1])
    x0, x1 = max(cu + lo_x - radius, 0), min(cu + hi_x + radius + 1, Wf)
    y0, y1 = max(cv + lo_y - radius, 0), min(cv + hi_y + radius + 1, Hf)
    win = np.ascontiguousarray(img[y0:y1, x0:x1], np.float32)
    r = cv2.matchTemplate(win, ref.template, cv2.TM_CCOEFF_NORMED).astype(float)
    r = np.nan_to_num(r, nan=-1.0, posinf=-1.0, neginf=-1.0)
    ci, cj = cv + lo_y - y0, cu + lo_x - x0                 # the subset's own place in r
    # peaks: local maxima (3 x 3) inside the surface; one on its border is a ridge
    # (an edge's correlation along it) rising out of reach, not a twin
    peaks = r == ndimage.maximum_filter(r, size=3, mode="nearest")
    peaks[[0, -1], :] = False
    peaks[:, [0, -1]] = False
    ii, jj = np.nonzero(peaks)
    far = np.hypot(ii - ci, jj - cj) >= 1.5                 # not the centre's own peak
    if not far.any():
        return Periodicity(False, -1.0, (float("nan"), float("nan")))
    k = int(np.argmax(np.where(far, r[ii, jj], -np.inf)))
    z = float(r[ii[k], jj[k]])
    return Periodicity(z >= threshold, z, (float(jj[k] - cj), float(ii[k] - ci)))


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
    std_error : ndarray, shape (point, 2)
        Each subset's predicted standard error [px] of a frame's (u, v): the
        reference subset's gradients, (JᵀJ)⁻¹ of the translation, times twice
        the noise variance the matches' own residuals measure (their median
        over frames, ZNSSD: σ² = (1 - ZNCC) |f|² / N, the noise of both frames);
        NaN where no frame after the first was matched. A periodic subset's
        error is not the noise's, and is not in it: see ``weight``.
    periodic : ndarray of bool, shape (point,)
        The subset's texture repeats within the search's reach
        (:func:`subset_periodicity`, threshold :data:`PERIODIC_ZNCC`).
    twin_zncc : ndarray, shape (point,)
        Its autocorrelation's highest secondary peak [ZNCC] (-1: none).
    weight : ndarray, shape (point,)
        The subset's weight [1/px²] in an inverse-variance mean of subsets:
        1 / mean(``std_error``²) over the two axes, times
        :data:`PERIODIC_WEIGHT` for a periodic subset (0 where NaN).
    """

    displacement: np.ndarray
    zncc: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray
    std_error: np.ndarray | None = None
    periodic: np.ndarray | None = None
    twin_zncc: np.ndarray | None = None
    weight: np.ndarray | None = None


def _zncc_at(ref: ReferenceSubset, coeffs: np.ndarray, origin, p: np.ndarray) -> float:
    """ZNCC [1] of the reference subset and the frame warped by ``p`` (sub-pixel, the
    spline IC-GN samples); NaN where the warped subset leaves the coefficients or is flat."""
    x = ref.center[0] - origin[0] + p[0] + (1 + p[1]) * ref.dx + p[2] * ref.dy
    y = ref.center[1] - origin[1] + p[3] + p[4] * ref.dx + (1 + p[5]) * ref.dy
    H, W = coeffs.shape
    if x.min() < 1 or y.min() < 1 or x.max() > W - 2 or y.max() > H - 2:
        return float("nan")
    g = ndimage.map_coordinates(coeffs, [y, x], order=SPLINE_ORDER, prefilter=False)
    g = g - g.mean()
    g_norm = float(np.sqrt(np.sum(g ** 2)))
    if g_norm == 0:
        return float("nan")
    return float(np.sum(ref.f * g)) / (ref.f_norm * g_norm)


def _moved(a: np.ndarray, b: np.ndarray) -> float:
    """The larger of the two translations' differences between warps [px]."""
    return max(abs(a[0] - b[0]), abs(a[3] - b[3]))


def _match_in_frame(ref: ReferenceSubset, frame: np.ndarray, prev: np.ndarray, *,
                    search: int, zncc_min: float, max_iter: int, tol: float,
                    search_first: bool) -> tuple[SubsetMatch | None, bool]:
    """One subset in one frame: IC-GN from the previous warp, or from the coarse
    search's position where the search finds the subset moved; (the match, or None
    when every start leaves the frame; whether the subset moved more than a pixel)."""
    tried = {}

    def attempt(key, p0):
        if key not in tried:
            c, origin = local_coefficients(frame, ref, p0)
            try:
                tried[key] = match_subset(ref, c, p0, max_iter=max_iter, tol=tol,
                                          origin=origin)
            except DICError:
                tried[key] = None
        return tried[key]

    def good(m):
        return m is not None and m.converged and m.zncc >= zncc_min

    # When to search. Always searching was measured at 10-17 % more time (cv2.matchTemplate
    # and its bookkeeping, 0.06-0.2 ms a subset and frame for 15-41 px subsets and ±3-10
    # px, against IC-GN's 0.9-2 ms; the rendered truss and the clean-targets videos), for
    # nothing in the sub-pixel motion of structural vibration. So IC-GN from the previous
    # warp goes first, exactly as before the search (those results are unchanged bit for
    # bit), and is kept when it converges to a ZNCC of zncc_min within a pixel of the
    # previous warp. Otherwise (lost, not converged, a low ZNCC, or a move of more than a
    # pixel), and first of all in the frame after one where the subset moved more than a
    # pixel (sustained fast motion then pays one search a frame, not a failed IC-GN of
    # max_iter iterations), the search runs.
    if search <= 0 or not search_first:
        m = attempt("prev", prev)
        if search <= 0 or (good(m) and _moved(m.p, prev) <= 1.0):
            return m, m is not None and _moved(m.p, prev) > 1.0
    found = search_subset(ref, frame, prev, search)
    if found is None:
        m = attempt("prev", prev)
        return m, m is not None and _moved(m.p, prev) > 1.0
    p_found = prev.copy()
    p_found[0], p_found[3] = found[0], found[1]
    m = tried.get("prev")
    if m is not None and _moved(m.p, p_found) <= 1.0:
        # the search confirms IC-GN from the previous warp (which followed a fast move, or
        # only scored below zncc_min, as a noisy subset does): starting again from the
        # search's position would end in the same place
        return m, _moved(m.p, prev) > 1.0
    # Where the search agrees with the previous warp to a pixel, IC-GN starts from the
    # previous warp. Where the search's best is further away, IC-GN starts from it only if
    # the subset at the previous warp (its ZNCC there, sub-pixel: the integer samples of
    # a fine texture are far below its peak) is clearly worse (by SEARCH_MARGIN): the
    # equal peaks of a periodic texture do not pull a subset that did not move.
    moved = False
    if _moved(p_found, prev) > 1.0:
        moved = not _zncc_at(ref, *local_coefficients(frame, ref, prev), prev) >= \
            found[2] - SEARCH_MARGIN                          # (a NaN there: moved)
    starts = [("found", p_found), ("prev", prev)] if moved else \
        [("prev", prev), ("found", p_found)]
    best = attempt(*starts[0])
    if not good(best):
        # the other start replaces the first only when clearly better: a periodic
        # texture's twin match scores the same, and must not win on noise
        m = attempt(*starts[1])
        if m is not None and (best is None or m.zncc > best.zncc + SEARCH_MARGIN):
            best = m
    return best, best is not None and _moved(best.p, prev) > 1.0


def match_subsets(frames, points_uv: np.ndarray, labels, *, subset: int, max_iter: int = 40,
                  tol: float = 1e-5, search: int | None = None, zncc_min: float = 0.9,
                  min_subset: int = MIN_CLIPPED_SUBSET, shape: str = "affine",
                  masks: dict | None = None) -> SubsetTracks:
    """Track points through grey frames by subset matching, always against frame 0.

    In each frame IC-GN starts from each subset's previous warp, and its match
    is kept if it converges to a ZNCC of at least ``zncc_min`` within a pixel
    of that warp (the sub-pixel motion of structural vibration: the results
    are those of the tracker without the search, bit for bit). Otherwise, and
    first of all in the frame after one where the subset moved more than a
    pixel, an integer-pixel ZNCC search (:func:`search_subset`) looks for it
    within ``search`` px of its previous position. Where the search agrees with
    the previous warp to a pixel, IC-GN starts from that warp; where its best
    match is further away and better than the subset's ZNCC at the previous
    warp by more than :data:`SEARCH_MARGIN`, IC-GN starts from the search's
    position (keeping the previous warp's gradients; a periodic texture's
    twins, no better matched, do not pull it). If that start does not converge
    to ``zncc_min``, the other start is tried too, and its match kept if better
    by more than :data:`SEARCH_MARGIN`. A subset that stops converging is
    reported per frame. A video file is tracked by
    :func:`trussnb.stages.video_tracking.track_subsets`.

    Each subset's texture is checked for twins within ``max(search,
    PERIODIC_RADIUS)`` px (:func:`subset_periodicity`): a periodic subset is
    named in a warning and down-weighted (``weight``); each subset's
    predicted standard error comes from its gradients and the noise its
    matches' residuals show (``std_error``).

    Parameters
    ----------
    frames : iterable of ndarray, shape (height, width)
        The frames in order, the reference first; any real dtype (uint8, or
        float32 of full bit depth in 8-bit-level units: the values are used as
        they are).
    points_uv : ndarray, shape (point, 2)
        Points [px] (u column, v row) in frame 0.
    labels : sequence of str, length point
        The points' names (for messages).
    subset : int
        Subset size [px] (odd).
    max_iter, tol : int, float
        As :func:`match_subset`'s.
    search : int, optional
        Half-width [px] of the coarse search around each subset's previous
        position; default ``max(3, subset // 4)`` (:func:`default_search`); 0
        turns it off (IC-GN always from the previous warp, the tracker before
        the search).
    zncc_min : float, optional
        A match from the previous warp with a lower ZNCC [1] (or not converged)
        has the search run, and one from either start the other start tried
        (default 0.9).
    min_subset : int, optional
        Smallest width and height [px] a subset clipped by the frame's edge
        may keep (:class:`ReferenceSubset`'s ``min_size``; default 11).
    shape : {"affine", "translation"}, optional
        The shape function (default "affine", the first-order warp;
        "translation", :data:`TRACK_SHAPE`, is recommended for rigid motion:
        the module docstring says why).
    masks : dict, optional
        label → ndarray of bool, shape (height, width): a point's subset matched
        over its mask's pixels only (:class:`ReferenceSubset`'s ``mask``); a point
        without one takes its whole square.

    Returns
    -------
    SubsetTracks
        Displacements [px], ZNCC, iterations and convergence per frame and point;
        per point the predicted standard error, the periodic flag and the weight.

    Raises
    ------
    DICError
        One line: no frame; a frame that is not 2-D or not the size of the
        first; a point outside the first frame, or whose subset leaves it with
        less than ``min_subset`` px inside; a subset with no texture (or
        texture in one direction only).

    Warns
    -----
    UserWarning
        A subset was clipped by the frame's edge (naming the point and the
        clipped size); a subset's texture is periodic (naming the point, its
        twin's offset and score); a subset was lost in some frames (NaN there).
    """
    pts = np.asarray(points_uv, float).reshape(-1, 2)
    labels = [str(x) for x in labels]
    search = default_search(subset) if search is None else int(search)
    frames = iter(frames)
    first = next(frames, None)
    if first is None:
        raise DICError("no frame to track")
    first = np.asarray(first)
    if first.ndim != 2:
        raise DICError(f"the frames must be grey, 2-D (height, width); frame 0 has shape "
                       f"{first.shape}")
    first = first.astype(float)
    refs = [ReferenceSubset(first, c, subset, min_size=min_subset, name=label, shape=shape,
                            mask=(masks or {}).get(label))
            for label, c in zip(labels, pts)]
    per = [subset_periodicity(ref, first, max(search, PERIODIC_RADIUS)) for ref in refs]
    twins = [f"{labels[k]} (a twin at ({q.twin_offset[0]:+.0f}, {q.twin_offset[1]:+.0f}) px, "
             f"ZNCC {q.twin_zncc:.2f})" for k, q in enumerate(per) if q.periodic]
    if twins:
        warnings.warn("periodic texture: the subset of " + ", ".join(twins) + " matches "
                      "itself shifted; its match may be pulled towards the twin, and its "
                      f"weight is {PERIODIC_WEIGHT:g} of its precision's", stacklevel=2)
    disp, zncc, its, conv = [np.zeros((len(pts), 2))], [np.ones(len(pts))], \
        [np.zeros(len(pts), int)], [np.ones(len(pts), bool)]
    prev = [np.zeros(6) for _ in pts]
    fast = [False for _ in pts]              # moved more than a pixel in the last frame
    for i, frame in enumerate(frames, start=1):
        frame = np.asarray(frame)
        if frame.shape != first.shape:
            raise DICError(f"frame {i} has shape {frame.shape}, frame 0 {first.shape}: the "
                           f"frames must all be the same size")
        d, z, n, c = (np.full((len(pts), 2), np.nan), np.full(len(pts), np.nan),
                      np.zeros(len(pts), int), np.zeros(len(pts), bool))
        for k, ref in enumerate(refs):
            m, fast[k] = _match_in_frame(ref, frame, prev[k], search=search,
                                         zncc_min=zncc_min, max_iter=max_iter, tol=tol,
                                         search_first=fast[k])
            if m is None:
                continue
            ox, oy = ref.offset
            d[k] = (m.p[0] + m.p[1] * ox + m.p[2] * oy, m.p[3] + m.p[4] * ox + m.p[5] * oy)
            z[k], n[k], c[k] = m.zncc, m.iterations, m.converged
            prev[k] = m.p
        disp.append(d)
        zncc.append(z)
        its.append(n)
        conv.append(c)
    D, Z = np.stack(disp), np.stack(zncc)
    # the noise both frames' residuals show, per subset: σ² = (1 - ZNCC)|f|²/N (median)
    std = np.full((len(pts), 2), np.nan)
    for k, ref in enumerate(refs):
        z = Z[1:, k][np.isfinite(Z[1:, k])]
        if len(z):
            var = max(1.0 - float(np.median(z)), 0.0) * ref.f_norm ** 2 / ref.f.size
            std[k] = np.sqrt(2.0 * var * np.diag(ref.translation_cov))
    periodic = np.array([q.periodic for q in per], bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        weight = 1.0 / np.mean(std ** 2, axis=1)
    weight = np.where(np.isfinite(weight), weight, 0.0) * np.where(periodic, PERIODIC_WEIGHT,
                                                                   1.0)
    lost = np.isnan(D[:, :, 0]).sum(0)
    if lost.any():
        warnings.warn("subset matching lost " + ", ".join(
            f"{labels[k]} in {int(n)} frames" for k, n in enumerate(lost) if n) +
            " (the warped subset left the frame or went flat); NaN there", stacklevel=2)
    return SubsetTracks(displacement=D, zncc=Z, iterations=np.stack(its),
                        converged=np.stack(conv), std_error=std, periodic=periodic,
                        twin_zncc=np.array([q.twin_zncc for q in per]), weight=weight)
