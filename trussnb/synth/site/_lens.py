"""Lens distortion (Brown–Conrady, OpenCV order): the presets, the distortion and its
inverse, and the checkerboard a user films to calibrate a lens."""
from __future__ import annotations

import numpy as np

__all__ = ["lens_distortion_presets", "distort_normalised", "undistort_normalised",
           "checkerboard_views"]


def lens_distortion_presets() -> dict[str, dict]:
    """Two published lens classes as OpenCV distortion vectors (k1, k2, p1, p2, k3).

    Returns
    -------
    dict
        name → {"k": ndarray (5,), "source": str}:

        * ``"action"`` (an action camera): strong barrel, k = (−0.26, 0.08, 0, 0, 0) —
          the GoPro HERO4 entries of the Argus camera-calibration database
          (Jackson, Evangelista, Ray & Hedrick 2016, "3D for the people:
          multi-camera motion capture in the field with consumer-grade
          cameras and open source software", Biology Open 5:1334–1342;
          argus.web.unc.edu), e.g. k1 = −0.258, k2 = 0.081 (2.7K, f ≈ 1788
          px); its 720p narrow modes reach k1 ≈ −0.31…−0.36, k2 ≈
          0.17…0.28. The wide (fisheye) modes are not fitted well by this
          model (Argus's own note) and are not covered.
        * ``"standard"``: a normal lens or a phone's main camera after the
          ISP's distortion correction, k = (−0.03, 0.01, 0, 0, 0) — an
          **engineering judgement** (residual |k1| of a few 1e-2).

        Both in normalised coordinates (x = X/Z, y = Y/Z), the model of
        Brown (1971, "Close-range camera calibration", Photogrammetric
        Engineering 37:855–866) after Conrady (1919), as OpenCV's
        ``projectPoints`` applies it.
    """
    return {
        "action": {
            "k": np.array([-0.26, 0.08, 0.0, 0.0, 0.0]),
            "source": "Argus calibration database (Jackson et al. 2016, Biology Open 5:1334), "
                      "GoPro HERO4: k1 -0.258, k2 0.081",
        },
        "standard": {
            "k": np.array([-0.03, 0.01, 0.0, 0.0, 0.0]),
            "source": "engineering judgement: a normal lens / a phone's ISP-corrected main "
                      "camera",
        },
    }


def _coeffs(k) -> tuple[float, float, float, float, float]:
    k = np.asarray(k, dtype=float).ravel()
    if k.size not in (4, 5):
        raise ValueError(f"distortion: 4 or 5 coefficients (k1, k2, p1, p2[, k3]), got {k.size}")
    k1, k2, p1, p2 = k[:4]
    k3 = k[4] if k.size == 5 else 0.0
    return float(k1), float(k2), float(p1), float(p2), float(k3)


def distort_normalised(xn, yn, k) -> tuple[np.ndarray, np.ndarray]:
    """Apply Brown–Conrady distortion to normalised coordinates (OpenCV's model).

    x_d = x R + 2 p1 x y + p2 (r² + 2x²),  y_d = y R + p1 (r² + 2y²) + 2 p2 x y,
    R = 1 + k1 r² + k2 r⁴ + k3 r⁶, r² = x² + y².

    Parameters
    ----------
    xn, yn : array_like
        Undistorted normalised coordinates (X/Z, Y/Z).
    k : array_like
        (k1, k2, p1, p2[, k3]).

    Returns
    -------
    (ndarray, ndarray)
        Distorted normalised coordinates.
    """
    k1, k2, p1, p2, k3 = _coeffs(k)
    x, y = np.asarray(xn, float), np.asarray(yn, float)
    r2 = x * x + y * y
    rad = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return xd, yd


def undistort_normalised(xd, yd, k, *, tol: float = 1e-13, max_iter: int = 50
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Invert :func:`distort_normalised` (Newton's method on the 2×2 Jacobian).

    Starts from OpenCV's fixed-point guess and iterates Newton steps until
    every point's residual |distort(x) − x_d| < ``tol`` (quadratic
    convergence: a few steps to ~1e-15). Points where it does not converge
    (beyond the radius where the distortion folds) come back as NaN.

    Parameters
    ----------
    xd, yd : array_like
        Distorted normalised coordinates.
    k : array_like
        (k1, k2, p1, p2[, k3]).
    tol : float
        Residual to reach (normalised units).
    max_iter : int
        Newton steps at most.

    Returns
    -------
    (ndarray, ndarray)
        Undistorted normalised coordinates.
    """
    k1, k2, p1, p2, k3 = _coeffs(k)
    xd, yd = np.broadcast_arrays(np.asarray(xd, float), np.asarray(yd, float))
    x, y = xd.copy(), yd.copy()
    for _ in range(5):                       # OpenCV's fixed-point start
        r2 = x * x + y * y
        rad = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        x, y = (xd - dx) / rad, (yd - dy) / rad
    done = np.zeros(x.shape, bool)
    for _ in range(max_iter):
        r2 = x * x + y * y
        rad = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        drad = k1 + r2 * (2 * k2 + 3 * k3 * r2)              # dR / d(r²)
        fx = x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) - xd
        fy = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y - yd
        done = np.hypot(fx, fy) < tol
        if done.all():
            break
        jxx = rad + 2 * x * x * drad + 2 * p1 * y + 6 * p2 * x
        jyy = rad + 2 * y * y * drad + 6 * p1 * y + 2 * p2 * x
        jxy = 2 * x * y * drad + 2 * p1 * x + 2 * p2 * y
        det = jxx * jyy - jxy * jxy
        with np.errstate(divide="ignore", invalid="ignore"):
            sx = (jyy * fx - jxy * fy) / det
            sy = (jxx * fy - jxy * fx) / det
        x = np.where(done, x, x - sx)
        y = np.where(done, y, y - sy)
    bad = ~done
    if bad.any():
        x, y = np.where(bad, np.nan, x), np.where(bad, np.nan, y)
    return x, y


def checkerboard_views(K: np.ndarray, k, size: tuple[int, int], *, n_views: int = 12,
                       pattern: tuple[int, int] = (9, 6), square_m: float = 0.03,
                       seed: int = 0, supersample: int = 2, noise_sigma: float
                       ) -> list[np.ndarray]:
    """Frames of a printed checkerboard held in front of the camera, seen through its lens.

    What a user films once to calibrate a camera's lens (OpenCV's
    ``calibrateCamera``; Zhang 2000, "A flexible new technique for camera
    calibration", IEEE TPAMI 22:1330): a flat board of (pattern + 1)
    squares with a white margin, 0.30–0.45 of the frame's height across, tilted up to ±35° and
    placed so that over the views it covers the frame to its corners,
    where the distortion is largest (each view in one cell of a 4 × 3 grid
    of the frame, the whole board and its margin inside the frame).

    Each pixel is the mean of ``supersample``² sub-pixel rays: a ray's
    distorted normalised position is undistorted (the lens of ``k``, the
    camera's own, :func:`undistort_normalised`), intersected with the
    board's plane and coloured; then the optics' blur (σ 0.6 px), grey
    noise and 8-bit rounding.

    Parameters
    ----------
    K : ndarray (3, 3)
        The camera's intrinsic matrix [px].
    k : array_like
        Its lens (k1, k2, p1, p2[, k3]).
    size : (int, int)
        (width, height) [px].
    n_views, pattern, square_m, seed, supersample, noise_sigma
        Views; inner corners (columns, rows); square side [m]; the poses'
        and noise's seed; sub-pixel rays per axis; noise std [grey levels].

    Returns
    -------
    list of ndarray (height, width) uint8
    """
    from scipy import ndimage

    W, H = int(size[0]), int(size[1])
    rng = np.random.default_rng([int(seed), 61])
    s = int(supersample)
    off = (np.arange(s) + 0.5) / s - 0.5
    gu = (np.arange(W)[None, :, None, None] + off[None, None, None, :])
    gv = (np.arange(H)[:, None, None, None] + off[None, None, :, None])
    gu, gv = np.broadcast_arrays(gu, gv)
    x, y = undistort_normalised((gu - K[0, 2]) / K[0, 0], (gv - K[1, 2]) / K[1, 1], k)
    nx, ny = pattern[0] + 1, pattern[1] + 1
    bw, bh = nx * square_m, ny * square_m
    f = float(K[0, 0])
    views = []
    # board centres spread over a 3 × 4 grid of the frame (then at random within a cell)
    cells = [(i, j) for j in range(3) for i in range(4)]
    for v in range(n_views):
        i, j = cells[v % len(cells)]
        for _ in range(200):                 # a pose whose board lies inside the frame
            span = rng.uniform(0.30, 0.45) * H          # the board's larger side [px]
            dist = max(bw, bh) * f / span
            cu = (i + rng.uniform(0.0, 1.0)) / 4 * W
            cv_ = (j + rng.uniform(0.0, 1.0)) / 3 * H
            centre = dist * np.array([(cu - K[0, 2]) / f, (cv_ - K[1, 2]) / K[1, 1], 1.0])
            ax, ay, az = np.radians(rng.uniform(-35, 35, 3) * np.array([1, 1, 0.5]))
            Rx = np.array([[1, 0, 0], [0, np.cos(ax), -np.sin(ax)],
                           [0, np.sin(ax), np.cos(ax)]])
            Ry = np.array([[np.cos(ay), 0, np.sin(ay)], [0, 1, 0],
                           [-np.sin(ay), 0, np.cos(ay)]])
            Rz = np.array([[np.cos(az), -np.sin(az), 0], [np.sin(az), np.cos(az), 0],
                           [0, 0, 1]])
            R = Rz @ Ry @ Rx
            ex, ey, n = R[:, 0], R[:, 1], R[:, 2]
            corners = np.array([centre + sa * (0.5 * bw + square_m) * ex +
                                sb * (0.5 * bh + square_m) * ey
                                for sa in (-1, 1) for sb in (-1, 1)])
            xd, yd = distort_normalised(corners[:, 0] / corners[:, 2],
                                        corners[:, 1] / corners[:, 2], k)
            uc, vc = xd * f + K[0, 2], yd * K[1, 1] + K[1, 2]
            if uc.min() > 8 and vc.min() > 8 and uc.max() < W - 9 and vc.max() < H - 9:
                break
        origin = centre - 0.5 * bw * ex - 0.5 * bh * ey
        img = np.empty((H, W))
        for r0 in range(0, H, 128):          # in row blocks: a few tens of MB at a time
            xs, ys = x[r0:r0 + 128], y[r0:r0 + 128]
            with np.errstate(invalid="ignore", divide="ignore"):
                t = (n @ origin) / (n[0] * xs + n[1] * ys + n[2])
                px, py, pz = t * xs - origin[0], t * ys - origin[1], t - origin[2]
                a = px * ex[0] + py * ex[1] + pz * ex[2]
                b = px * ey[0] + py * ey[1] + pz * ey[2]
                inside = (a >= 0) & (a < bw) & (b >= 0) & (b < bh) & (t > 0)
                margin = (a >= -square_m) & (a < bw + square_m) & (b >= -square_m) & \
                    (b < bh + square_m) & (t > 0)
                dark = (np.floor(a / square_m) + np.floor(b / square_m)) % 2 == 0
            val = np.where(margin, 225.0, 90.0)
            val = np.where(inside & dark, 25.0, val)
            img[r0:r0 + 128] = val.mean(axis=(2, 3))
        img = ndimage.gaussian_filter(img, 0.6)
        img = img + rng.normal(0.0, noise_sigma, img.shape)
        views.append(np.clip(np.rint(img), 0, 255).astype(np.uint8))
    return views
