"""Pixels to metres: TR, OPTTR, INV and the optimised INV (the paper's Eq. 4, 10, 11).

Error measure (used for every table and figure)
-----------------------------------------------
For each sensor node, the standard deviation over time of (estimated − true)
displacement, separately for the longitudinal (x) and the vertical (z)
component; a case's figure is the mean of these 2 × 16 values [m]
(:func:`error_std`).

Methods
-------
TR
    The tutorial's coordinate transformation: a homography rectifies the
    near truss plane (y = 0, from the picked near-plane points and their
    nominal (x, z)) to a fronto-parallel view, and one pixel-to-metre factor
    — the nominal span of the captured region over its length in rectified
    pixels — converts to metres. Out-of-plane motion is read as in-plane.
OPTTR
    TR's factor times one correction c fitted to the undamaged case's
    reference displacements (least squares, closed form), then used unchanged
    for every case.
INV
    The inverse projection of Eq. 4 from the refined calibration: the node's
    pixel position at time t with the node's own projective depth w,
    X(t) = S⁻¹ (w u(t), w v(t), w, 1)ᵀ; displacement X(t) − X(0).
Optimised INV (proposed)
    The DLT redone on the nominal coordinates scaled by (l_long, l_lat,
    l_ver) ∈ [0.5, 1.5]³ and with N_int depth-interpolation points along two
    transverse bars (Eq. 11, pixel points interpolated the same way), the
    four found by a mixed-integer GA minimising Eq. 10 — the RMS difference
    from the undamaged case's reference displacements — and frozen for
    the other ten cases.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.signal as sg
from pymoo.core.mixed import MixedVariableGA
from pymoo.core.problem import ElementwiseProblem
from pymoo.core.callback import Callback
from pymoo.core.variable import Integer, Real
from pymoo.optimize import minimize
from trussnb.io.progress import bar as progress_bar

from trussnb.method.calibration import Calibration, dlt

__all__ = ["ReferenceClock", "fit_reference_clock", "reference_clock_offset", "align_reference",
           "resample_reference", "error_std", "pixel_to_metre_jacobian", "tracking_floor",
           "homography_tr", "tr_displacement", "correction_factors",
           "inv_displacement", "depth_interpolated_calibration", "eq10_objective",
           "optimise_inverse_projection", "GeometryOptimum"]
EVAL_COMPONENTS = (0, 2)  # x (longitudinal) and z (vertical)


def error_std(est: np.ndarray, true: np.ndarray) -> tuple[float, np.ndarray]:
    """The error measure: the case figure and the per-node std of x and z [m].

    For each node, the standard deviation over time of (estimated − true)
    displacement in x and in z; the case figure is the mean of these values.
    A node without a measurement (NaN) is left out.

    Parameters
    ----------
    est, true : array_like, shape (time, node, 3)
        Estimated and true displacements [m], components (x, y, z).

    Returns
    -------
    figure : float
        Mean of the per-node standard deviations [m].
    per_node : ndarray, shape (node, 2)
        Standard deviation over time of the x and the z error [m] (NaN for a
        node without a measurement).
    """
    e = np.asarray(est)[..., EVAL_COMPONENTS] - np.asarray(true)[..., EVAL_COMPONENTS]
    with warnings.catch_warnings():  # a sensor without a measurement is NaN, by design
        warnings.filterwarnings("ignore", "Degrees of freedom", RuntimeWarning)
        per = np.nanstd(e, axis=0)
    return float(np.nanmean(per)), per  # a node without a measurement is left out


# ----- TR / OPTTR -------------------------------------------------------------
def pixel_to_metre_jacobian(calibration: Calibration, xyz: np.ndarray) -> np.ndarray:
    """Metres per pixel at each point: the derivative of Eq. 4's inverse projection.

    With the point's projective depth w held at its nominal value (as INV
    does), X = S⁻¹ (w u, w v, w, 1)ᵀ is linear in (u, v): ∂X/∂u = w S⁻¹[:3, 0],
    ∂X/∂v = w S⁻¹[:3, 1].

    Parameters
    ----------
    calibration : Calibration
        The DLT (Eq. 2–3).
    xyz : array_like, shape (n, 3)
        The points' nominal coordinates [m].

    Returns
    -------
    ndarray, shape (n, 3, 2)
        ∂(X, Y, Z)/∂(u, v) [m/px] per point.

    Examples
    --------
    A camera 4 m in front of the plane y = 0 with a 2000 px focal length sees
    2 mm per pixel there:

    >>> import numpy as np
    >>> K = np.array([[2000.0, 0, 960], [0, 2000.0, 540], [0, 0, 1]])
    >>> R = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])   # looks along +y, z up
    >>> P = K @ np.hstack([R, -R @ np.array([[0.0], [-4.0], [0.0]])])
    >>> J = pixel_to_metre_jacobian(Calibration(P), np.zeros((1, 3)))
    >>> np.round(J[0] * 1e3, 6) + 0.0    # mm per px: x with u, z against v
    array([[ 2.,  0.],
           [ 0.,  0.],
           [ 0., -2.]])
    """
    xyz = np.atleast_2d(np.asarray(xyz, float))
    w = calibration.projective_depth(xyz)
    return w[:, None, None] * calibration.S_inv[None, :3, :2]


def tracking_floor(calibration: Calibration, xyz: np.ndarray, sigma_uv: np.ndarray
                   ) -> tuple[float, np.ndarray]:
    """The error a conversion of one point cannot beat: white tracking noise in metres.

    A white tracking error of standard deviation σ_u, σ_v [px] at a point
    becomes, through Eq. 4's inverse projection at the point's depth
    (:func:`pixel_to_metre_jacobian`), an error of covariance J diag(σ²) Jᵀ
    in metres. Its x and z standard deviations, averaged as
    :func:`error_std` averages the errors, are the floor of any conversion
    that maps each point's own pixels to metres (TR, INV, the proposed
    method); a conversion that combines points (the modal expansion) can go
    below it.

    Parameters
    ----------
    calibration : Calibration
        The DLT (Eq. 2–3).
    xyz : array_like, shape (n, 3)
        The points' nominal coordinates [m].
    sigma_uv : array_like, shape (n, 2)
        Tracking error standard deviation per point and image axis (u, v) [px];
        NaN for a point without a measurement (left out).

    Returns
    -------
    figure : float
        Mean over the points and the x and z components [m].
    per_node : ndarray, shape (n, 2)
        The x and z floor per point [m].
    """
    J = pixel_to_metre_jacobian(calibration, xyz)
    sig = np.asarray(sigma_uv, float)
    var = np.einsum("nij,nj->ni", J**2, sig**2)          # diag of J diag(σ²) Jᵀ
    per = np.sqrt(var[:, list(EVAL_COMPONENTS)])
    return float(np.nanmean(per)), per


def homography_tr(uv: np.ndarray, xz: np.ndarray, span_m: float) -> tuple[np.ndarray, float]:
    """The tutorial's rectification: homography and pixel-to-metre factor.

    The rectified view keeps the image's scale at the points' centroid; the
    factor is ``span_m`` over the span's length in rectified pixels, measured
    between the points at the smallest and the largest x.

    Parameters
    ----------
    uv : ndarray, shape (n, 2)
        Near-plane picked points [px], (u column, v row).
    xz : ndarray, shape (n, 2)
        Their nominal (x, z) [m].
    span_m : float
        Nominal distance in x between the extreme points [m].

    Returns
    -------
    H : ndarray, shape (3, 3)
        Homography mapping image px → rectified px.
    factor : float
        Pixel-to-metre factor [m/px] of the rectified view.

    Raises
    ------
    ValueError
        The extreme near-plane points are not ``span_m`` apart in x.
    """
    import cv2

    spread = np.ptp(uv, axis=0).max() / np.ptp(xz, axis=0).max()  # px per m, roughly
    target = (xz - xz.mean(0)) * spread * [1.0, -1.0]               # z up → rows down
    H, _ = cv2.findHomography(uv.astype(np.float64), target.astype(np.float64), 0)
    # the span measured in the rectified image, between the extreme stations, which
    # must be ``span_m`` apart on the drawing
    lo, hi = np.argmin(xz[:, 0]), np.argmax(xz[:, 0])
    if not np.isclose(xz[hi, 0] - xz[lo, 0], span_m, rtol=1e-6):
        raise ValueError(f"the extreme near-plane points are {xz[hi, 0] - xz[lo, 0]:.4f} m "
                         f"apart, not the span {span_m:.4f} m")
    r = _apply_h(H, uv[[lo, hi]])
    factor = span_m / np.linalg.norm(r[1] - r[0])
    return H, float(factor)


def _apply_h(H: np.ndarray, uv: np.ndarray) -> np.ndarray:
    h = np.c_[uv.reshape(-1, 2), np.ones(uv.size // 2)] @ H.T
    return (h[:, :2] / h[:, 2:]).reshape(uv.shape)


def tr_displacement(H: np.ndarray, factor: float, uv0: np.ndarray, d_px: np.ndarray
                    ) -> np.ndarray:
    """TR: displacement from the rectified pixel motion; y (out of plane) is zero.

    Parameters
    ----------
    H : ndarray, shape (3, 3)
        Homography image px → rectified px (:func:`homography_tr`).
    factor : float
        Pixel-to-metre factor [m/px] (:func:`homography_tr`).
    uv0 : ndarray, shape (node, 2)
        Reference pixel positions [px], (u column, v row).
    d_px : ndarray, shape (time, node, 2)
        Pixel displacements relative to ``uv0`` [px].

    Returns
    -------
    displacement : ndarray, shape (time, node, 3)
        (x, y, z) displacement [m] relative to frame 0; y is zero, z is up
        (rectified rows down).
    """
    pos = uv0[None] + d_px
    r = _apply_h(H, pos)
    d = (r - r[:1]) * factor
    out = np.zeros(d.shape[:-1] + (3,))
    out[..., 0] = d[..., 0]
    out[..., 2] = -d[..., 1]
    return out


def correction_factors(est: np.ndarray, ref: np.ndarray, components=EVAL_COMPONENTS, *,
                       joint: bool = False) -> np.ndarray:
    """Least-squares factors c minimising Σ (c·est − ref)² about the time means.

    OPTTR's correction (§3.3, ``joint=True``: one factor over x and z
    together) and the modal expansion's per-axis factors (``joint=False``:
    one factor per component), fitted on the undamaged case's measured
    displacements and frozen for the other cases.

    Parameters
    ----------
    est, ref : array_like, shape (time, node, 3)
        Estimated and reference displacements [m]; NaN entries are left out.
    components : sequence of int, optional
        Components fitted (0 x, 1 y, 2 z); default x and z.
    joint : bool, optional
        One factor for all ``components`` together (the sum runs over them
        all) instead of one per component.

    Returns
    -------
    factors : ndarray, shape (3,)
        The factors [1], 1 for components not fitted or that no reference
        sample measures (with ``joint`` the one factor repeated on each
        fitted component).

    Raises
    ------
    ValueError
        Shapes differ or are not (time, node, 3); no motion to fit.
    """
    e = np.asarray(est, float)
    r = np.asarray(ref, float)
    if e.shape != r.shape or e.ndim != 3 or e.shape[-1] != 3:
        raise ValueError(f"est and ref must both be (time, node, 3), got {e.shape}, {r.shape}")
    e, r = _demean(e), _demean(r)
    groups = [list(components)] if joint else [[c] for c in components]
    out = np.ones(3)
    fitted = 0
    for g in groups:
        a, b = e[..., g].ravel(), r[..., g].ravel()
        ok = np.isfinite(a) & np.isfinite(b)
        if not ok.any():      # no reference measures it (e.g. vertical LVDTs only): stays 1
            continue
        if a[ok] @ a[ok] == 0:
            raise ValueError(f"component(s) {g}: no motion to fit a factor to")
        out[g] = a[ok] @ b[ok] / (a[ok] @ a[ok])
        fitted += 1
    if not fitted:
        raise ValueError(f"component(s) {list(components)}: the reference measures none of them")
    return out


# ----- the reference's clock --------------------------------------------------
def reference_clock_offset(est: np.ndarray, ref: np.ndarray, fs: float, *,
                           max_lag_s: float = 0.5) -> tuple[float, float]:
    """Clock offset of a reference record against the video, by cross-correlation.

    A reference sensor (contact accelerometer, LVDT, total station) keeps its
    own clock; Eq. 10 fits the video's displacements to it sample by sample,
    so an offset of even a few milliseconds biases the fit. The offset is the
    lag that maximises the correlation of the demeaned records, summed over
    sensors and components (to one sample).

    Parameters
    ----------
    est : ndarray, shape (time, node, 3)
        A displacement estimate from the video [m] (e.g. plain INV), on the
        video's clock.
    ref : ndarray, shape (time, node, 3)
        The reference record [m] on the same nominal sample times; NaN for
        components the sensors do not measure.
    fs : float
        Sampling rate [Hz] of both.
    max_lag_s : float
        Largest offset searched [s].

    Returns
    -------
    offset_s : float
        Time [s] to add to the reference's clock to put it on the video's
        (a positive offset: the reference is late).
    correlation : float
        Normalised correlation at that lag, in [-1, 1].
    """
    e, r = np.asarray(est, float), np.asarray(ref, float)
    if e.shape != r.shape:
        raise ValueError(f"est and ref must have one shape, got {e.shape} and {r.shape}")
    ok = np.isfinite(e).any(0) & np.isfinite(r).any(0)     # channels with data
    if not ok.any():
        raise ValueError("no channel has both a video estimate and a reference")
    e = np.nan_to_num(_demean(e[:, ok]))                     # a missing sample counts 0
    r = np.nan_to_num(_demean(r[:, ok]))
    n = len(e)
    max_lag = int(min(round(max_lag_s * fs), n // 2))
    best, best_c = 0, -np.inf
    for lag in range(-max_lag, max_lag + 1):   # ref(t + lag) against est(t)
        a = e[max(0, -lag):n - max(0, lag)]
        b = r[max(0, lag):n - max(0, -lag)]
        norm = np.sqrt(np.sum(a * a) * np.sum(b * b))
        c = float(np.sum(a * b) / norm) if norm > 0 else -np.inf
        if c > best_c:
            best, best_c = lag, c
    return best / fs, best_c


#: The largest clock drift believed [ppm]: a data logger's crystal is good to ~±100 ppm;
#: a larger estimate is the noise of a short record, not a clock.
MAX_DRIFT_PPM = 1000.0


@dataclass(frozen=True)
class ReferenceClock:
    """The reference sensors' clock against the video's: t_sensor = (t_video + offset) · (1 + drift).

    ``offset_s`` [s] (positive: the reference is late), ``drift_ppm``,
    their standard errors, the correlation reached and whether the drift was
    applied (only when it is at least three times its standard error and
    within :data:`MAX_DRIFT_PPM`: a short record cannot tell 20 ppm from 0)."""

    offset_s: float
    drift_ppm: float
    offset_se_s: float
    drift_se_ppm: float
    correlation: float
    drift_applied: bool
    coarse_offset_s: float

    @property
    def drift_used_ppm(self) -> float:
        """The drift the reference is read with: the estimate if applied, else 0."""
        return float(self.drift_ppm) if self.drift_applied else 0.0


def _correlation(e: np.ndarray, r: np.ndarray) -> float:
    """Normalised correlation of two demeaned records over their common finite samples."""
    ok = np.isfinite(e) & np.isfinite(r)
    if ok.sum() < 8:
        return -np.inf
    a = e[ok] - e[ok].mean()
    b = r[ok] - r[ok].mean()
    norm = np.sqrt(np.sum(a * a) * np.sum(b * b))
    return float(np.sum(a * b) / norm) if norm > 0 else -np.inf


def fit_reference_clock(est: np.ndarray, reference_at, time: np.ndarray, *,
                        max_lag_s: float = 0.5, windows: int = 4) -> ReferenceClock:
    """The reference's clock offset to a fraction of a frame, and its drift.

    1. **Coarse**: :func:`reference_clock_offset` on the reference read with
       both clocks taken to start together — the lag of the best
       correlation, to one video sample.
    2. **Fine**: the offset that maximises the correlation when the
       reference is read *from its own record* at the shifted instants
       (``reference_at(offset, 0)``: a contact sensor samples faster than
       the video, so a sub-frame shift is an interpolation of its record,
       not of the video-rate one), searched within ±1.5 samples of the
       coarse lag (bounded Brent).
    3. **Drift**: the fine offset in ``windows`` consecutive windows; a
       straight line through them (offset + drift · t) gives the drift and
       the standard errors. The drift is applied only when it is at least
       three times its standard error and within :data:`MAX_DRIFT_PPM` (a
       2 s record's four windows once gave 12,000 ± 4,000 ppm).

    Parameters
    ----------
    est : ndarray, shape (time, node, 3)
        A displacement estimate from the video (e.g. plain INV), at the
        frames' stamps [m].
    reference_at : callable
        ``reference_at(offset_s, drift_ppm) → (time, node, 3)``: the reference
        read at t_sensor = (time + offset)(1 + drift), NaN where it has no
        channel or no sample.
    time : ndarray, shape (time,)
        The video's sample times [s].
    max_lag_s : float
        Largest offset searched [s].
    windows : int
        Windows of the drift fit (≥ 2).

    Returns
    -------
    ReferenceClock
    """
    from scipy.optimize import minimize_scalar

    t = np.asarray(time, float)
    fs = 1.0 / float(np.median(np.diff(t)))
    e = np.asarray(est, float)
    coarse, _ = reference_clock_offset(e, reference_at(0.0, 0.0), fs, max_lag_s=max_lag_s)

    def corr(offset, sl=slice(None)):
        r = reference_at(float(offset), 0.0)
        return _correlation(e[sl].ravel(), r[sl].ravel())

    def fine(sl=slice(None), centre=coarse):
        res = minimize_scalar(lambda o: -corr(o, sl), bounds=(centre - 1.5 / fs,
                                                             centre + 1.5 / fs),
                              method="bounded", options={"xatol": 1e-5})
        return float(res.x), -float(res.fun)

    offset, c = fine()
    n = len(t)
    edges = np.linspace(0, n, max(2, int(windows)) + 1).astype(int)
    mids, offs = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        if b - a < 16:
            continue
        o_w, _ = fine(slice(a, b), offset)
        mids.append(0.5 * (t[a] + t[b - 1]))
        offs.append(o_w)
    drift = drift_se = offset_se = np.nan
    applied = False
    if len(offs) >= 3:
        A = np.c_[np.ones(len(mids)), mids]
        coef, *_ = np.linalg.lstsq(A, np.asarray(offs), rcond=None)
        resid = np.asarray(offs) - A @ coef
        s2 = float(resid @ resid) / max(len(offs) - 2, 1)
        cov = s2 * np.linalg.inv(A.T @ A)
        drift, drift_se = float(coef[1]) * 1e6, float(np.sqrt(cov[1, 1])) * 1e6
        offset_se = float(np.sqrt(s2 / len(offs)))
        if drift_se > 0 and abs(drift) >= 3 * drift_se and abs(drift) <= MAX_DRIFT_PPM:
            applied = True
            offset = float(coef[0])
            c = _correlation(e.ravel(), reference_at(offset, drift).ravel())
    return ReferenceClock(offset_s=offset, drift_ppm=drift,
                          offset_se_s=offset_se, drift_se_ppm=drift_se, correlation=c,
                          drift_applied=applied, coarse_offset_s=coarse)


def align_reference(ref: np.ndarray, fs: float, offset_s: float) -> np.ndarray:
    """The reference record moved onto the video's clock by ``offset_s`` [s].

    Linear interpolation per channel; samples outside the reference's span
    are NaN (left out of the fits). An offset of 0 returns ``ref`` unchanged.

    Parameters
    ----------
    ref : ndarray, shape (time, node, 3)
        Reference displacements [m].
    fs : float
        Sampling rate [Hz].
    offset_s : float
        From :func:`reference_clock_offset`.

    Returns
    -------
    ndarray, shape (time, node, 3) [m]
    """
    ref = np.asarray(ref, float)
    if offset_s == 0:
        return ref
    t = np.arange(len(ref)) / fs
    flat = ref.reshape(len(ref), -1)
    out = np.stack([np.interp(t + offset_s, t, flat[:, k], left=np.nan, right=np.nan)
                    for k in range(flat.shape[1])], axis=1)
    return out.reshape(ref.shape)


def resample_reference(t_sensor: np.ndarray, x: np.ndarray, t_video: np.ndarray,
                       fs_video: float, *, order: int = 4) -> np.ndarray:
    """A contact sensor's record put on the video's sample times.

    The sensor samples faster than the video (e.g. an LVDT at 500 Hz against
    120 fps), so its record is first low-passed below the video's Nyquist
    frequency (zero-phase Butterworth at 0.8 · fs_video / 2, ``filtfilt``:
    no delay is added) and then linearly interpolated at ``t_video`` on the
    sensor's own clock, as a user would, taking both clocks to start
    together; what is left of their offset is found by
    :func:`reference_clock_offset`. Times outside the record are NaN.

    Parameters
    ----------
    t_sensor : ndarray, shape (n,)
        The sensor's sample times on its own clock [s], increasing.
    x : ndarray, shape (n,)
        Its record [m].
    t_video : ndarray, shape (m,)
        The video's nominal sample times [s].
    fs_video : float
        The video's frame rate [Hz].
    order : int, optional
        The Butterworth low-pass's order.

    Returns
    -------
    ndarray, shape (m,) [m]
    """
    t = np.asarray(t_sensor, float)
    x = np.asarray(x, float)
    if t.ndim != 1 or t.shape != x.shape or len(t) < 16 or np.any(np.diff(t) <= 0):
        raise ValueError("the sensor record needs increasing times and as many values, at "
                         "least 16")
    fs = 1.0 / float(np.median(np.diff(t)))
    cut = 0.8 * fs_video / 2
    if cut < fs / 2:
        sos = sg.butter(order, cut, fs=fs, output="sos")
        x = sg.sosfiltfilt(sos, x - x.mean()) + x.mean()
    return np.interp(np.asarray(t_video, float), t, x, left=np.nan, right=np.nan)


# ----- INV --------------------------------------------------------------------
def inv_displacement(cal: Calibration, uv0: np.ndarray, xyz: np.ndarray, d_px: np.ndarray
                     ) -> np.ndarray:
    """INV (Eq. 4): displacement of nodes at nominal ``xyz`` by the inverse projection.

    Each node keeps its own projective depth w = third row of Proj · X.

    Parameters
    ----------
    cal : Calibration
        The calibration whose S⁻¹ is used.
    uv0 : ndarray, shape (node, 2)
        Reference pixel positions [px], (u column, v row).
    xyz : array_like, shape (node, 3)
        The nodes' nominal coordinates [m], which fix w.
    d_px : ndarray, shape (time, node, 2)
        Pixel displacements relative to ``uv0`` [px].

    Returns
    -------
    displacement : ndarray, shape (time, node, 3)
        (x, y, z) displacement [m] relative to frame 0.
    """
    w = cal.projective_depth(xyz)                       # (node,)
    pos = uv0[None] + d_px                              # (time, node, 2)
    X = cal.back_project(pos, np.broadcast_to(w, pos.shape[:-1]))
    return X - X[:1]


def depth_interpolated_calibration(uv: np.ndarray, xyz: np.ndarray, nodes, *,
                                   scale=(1.0, 1.0, 1.0), n_int: int = 2,
                                   bars) -> Calibration:
    """DLT on scaled nominal points plus depth-interpolation points (Eq. 11).

    Along each bar from its near node P_F to its far node P_B, N_int points
    in all (the two ends included, so N_int = 2 adds none — Table 2's
    "2 points (original selected)"): P_k = P_F + (P_B − P_F) k / (N_int − 1),
    k = 1 … N_int − 2, and their pixel points interpolated the same way.

    Parameters
    ----------
    uv : array_like, shape (n, 2)
        Calibration pixel points [px], (u column, v row).
    xyz : array_like, shape (n, 3)
        Their nominal coordinates [m].
    nodes : sequence of int, length n
        Node numbers of the points (to find the bars' ends).
    scale : sequence of float, length 3, optional
        (l_long, l_lat, l_ver) [1], multiplying x, y and z of ``xyz``.
    n_int : int, optional
        N_int [1], points along each bar, ends included; 2 or fewer add none.
    bars : sequence of tuple of int
        (near, far) node numbers of each bar (the SPEC truss's:
        :data:`trussnb.model.structure.DEPTH_BARS`).

    Returns
    -------
    calibration : Calibration
        DLT (unchecked) of the points and the interpolated points.

    Raises
    ------
    ValueError
        With N_int > 2, a bar's end node is not in ``nodes``.
    """
    nodes = [int(n) for n in nodes]
    X = np.asarray(xyz, float) * np.asarray(scale, float)
    uv = np.asarray(uv, float)
    U, P = [uv], [X]
    n_int = int(n_int)
    if n_int > 2:
        k = np.arange(1, n_int - 1)[:, None] / (n_int - 1)
        for f, b in bars:
            i, j = nodes.index(f), nodes.index(b)
            U.append(uv[i] + (uv[j] - uv[i]) * k)
            P.append(X[i] + (X[j] - X[i]) * k)
    return dlt(np.concatenate(U), np.concatenate(P), check=False)


def _demean(a: np.ndarray) -> np.ndarray:
    """``a`` less its mean over time; a channel with no finite sample (a sensor without a
    measurement) stays NaN, without numpy's empty-slice warning."""
    ok = np.isfinite(a)
    n = ok.sum(axis=0, keepdims=True)
    mean = np.where(n > 0, np.where(ok, a, 0.0).sum(axis=0, keepdims=True) / np.maximum(n, 1),
                    np.nan)
    return a - mean


def eq10_objective(cal: Calibration, uv0, xyz, d_px, ref, scale) -> float:
    """Eq. 10: RMS over nodes, time, x and z of (reference − estimate) [m].

    Both series are taken about their time means: a video measures motion
    relative to its first frame, the reference is absolute, and the error
    measure (a standard deviation) ignores the offset too.

    Parameters
    ----------
    cal : Calibration
        Calibration of the scaled geometry (:func:`depth_interpolated_calibration`).
    uv0 : ndarray, shape (node, 2)
        Sensors' reference pixel positions [px], (u column, v row).
    xyz : array_like, shape (node, 3)
        Sensors' nominal coordinates [m] (scaled here by ``scale``).
    d_px : ndarray, shape (time, node, 2)
        Tracked pixel displacements relative to ``uv0`` [px].
    ref : ndarray, shape (time, node, 3)
        Reference displacements [m] (exact, or contact sensors; NaN: not measured).
    scale : sequence of float, length 3
        (l_long, l_lat, l_ver) [1].

    Returns
    -------
    f : float
        The RMS difference [m] (NaN entries left out).
    """
    est = inv_displacement(cal, uv0, np.asarray(xyz) * np.asarray(scale), d_px)
    e = (_demean(est) - _demean(ref))[..., EVAL_COMPONENTS]
    return float(np.sqrt(np.nanmean(e**2)))


@dataclass(frozen=True)
class GeometryOptimum:
    """Result of the Eq. 10 GA: factors, N_int, objective record.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    l_long, l_lat, l_ver : float
        Scale factors of the nominal geometry in x, y and z [1].
    n_int : int
        N_int of Eq. 11 [1].
    initial : float
        Eq. 10 at the nominal geometry (factors 1, N_int = 2) [m].
    final : float
        Eq. 10 at the optimum [m].
    history : ndarray, shape (n_gen,)
        Best Eq. 10 value per generation [m].
    settings : dict
        The GA's settings.
    """

    l_long: float
    l_lat: float
    l_ver: float
    n_int: int
    initial: float
    final: float
    history: np.ndarray
    settings: dict

    @property
    def scale(self) -> tuple[float, float, float]:
        """The scale factors as one tuple.

        Returns
        -------
        scale : tuple of float
            (l_long, l_lat, l_ver) [1].
        """
        return (self.l_long, self.l_lat, self.l_ver)


class _Eq10(ElementwiseProblem):
    def __init__(self, cal_uv, cal_xyz, nodes, uv0, xyz0, d_px, ref, n_max, bars):
        vars_ = {"l_long": Real(bounds=(0.5, 1.5)), "l_lat": Real(bounds=(0.5, 1.5)),
                 "l_ver": Real(bounds=(0.5, 1.5)), "n_int": Integer(bounds=(2, n_max))}
        super().__init__(vars=vars_, n_obj=1)
        self.a = (cal_uv, cal_xyz, nodes)
        self.b = (uv0, xyz0, d_px, ref)
        self.bars = bars

    def value(self, x) -> float:
        scale = (x["l_long"], x["l_lat"], x["l_ver"])
        cal = depth_interpolated_calibration(*self.a[:2], self.a[2], scale=scale,
                                             n_int=int(x["n_int"]), bars=self.bars)
        return eq10_objective(cal, *self.b, scale)

    def _evaluate(self, x, out, *args, **kwargs):
        out["F"] = self.value(x)


class _Best(Callback):
    def __init__(self, bar):
        super().__init__()
        self.best, self.bar = [], bar

    def notify(self, algorithm):
        self.best.append(float(algorithm.opt.get("F").min()))
        self.bar.update(1)


def optimise_inverse_projection(cal_uv, cal_xyz, nodes, uv0, xyz0, d_px, ref, *,
                                pop_size: int, n_gen: int, n_int_max: int, bars,
                                seed: int = 0, progress: bool = True
                                ) -> GeometryOptimum:
    """The proposed optimisation: GA on Eq. 10 over (l_long, l_lat, l_ver, N_int).

    The scale factors range over [0.5, 1.5] and N_int over 2 … ``n_int_max``;
    the result is never worse than the nominal geometry (factors 1,
    N_int = 2).

    Parameters
    ----------
    cal_uv : array_like, shape (n, 2)
        The refined calibration point set [px], (u column, v row).
    cal_xyz : array_like, shape (n, 3)
        Its nominal coordinates [m].
    nodes : sequence of int, length n
        Its node numbers.
    uv0 : ndarray, shape (node, 2)
        The sensors' reference pixels [px].
    xyz0 : ndarray, shape (node, 3)
        The sensors' nominal coordinates [m].
    d_px : ndarray, shape (time, node, 2)
        Tracked pixel displacements of the sensors [px].
    ref : ndarray, shape (time, node, 3)
        The undamaged case's reference displacements [m].
    pop_size : int
        GA population size [1] (``conversion.ga_pop_size``).
    n_gen : int
        Number of GA generations [1] (``conversion.ga_generations``).
    n_int_max : int
        Largest N_int tried [1] (``conversion.n_int_max``).
    seed : int, optional
        The GA's seed.
    progress : bool, optional
        Show a progress bar over the generations.
    bars : sequence of tuple of int
        (near, far) node numbers of the bars Eq. 11 interpolates along (the
        SPEC truss's: :data:`trussnb.model.structure.DEPTH_BARS`); empty: scale factors
        alone (N_int has no effect).

    Returns
    -------
    optimum : GeometryOptimum
        The factors, N_int, Eq. 10 before and after [m] and its history.
    """
    problem = _Eq10(cal_uv, cal_xyz, nodes, uv0, xyz0, d_px, ref, n_int_max, tuple(bars))
    start = {"l_long": 1.0, "l_lat": 1.0, "l_ver": 1.0, "n_int": 2}
    initial = problem.value(start)
    algorithm = MixedVariableGA(pop_size=pop_size)
    with progress_bar(total=n_gen, desc="GA (Eq. 10)", unit="gen", progress=progress) as bar:
        rec = _Best(bar)
        res = minimize(problem, algorithm, ("n_gen", n_gen), seed=seed, callback=rec,
                       verbose=False)
    x = res.X
    final = float(res.F[0]) if np.ndim(res.F) else float(res.F)
    if final > initial:  # the GA never returns worse than the nominal geometry
        x, final = start, initial
    return GeometryOptimum(float(x["l_long"]), float(x["l_lat"]), float(x["l_ver"]),
                           int(x["n_int"]) if len(bars) else 2, initial, final,
                           np.array(rec.best),
                           {"pop_size": pop_size, "n_gen": n_gen, "n_int_max": n_int_max,
                            "seed": seed, "algorithm": "pymoo MixedVariableGA"})
