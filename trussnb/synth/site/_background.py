"""The static site background: soft scenery, abutments, ground and a sign with
strong corners for camera-motion compensation (:func:`site_background`)."""
from __future__ import annotations

import math

import cv2
import numpy as np

__all__ = ["site_background"]


def _soft_background(width: int, height: int, rng: np.random.Generator) -> np.ndarray:
    """Out-of-focus scenery of the kind :func:`trussnb.synth.render.background_image`
    makes (not imported: the renderer is to import this module), its wide blurs done on
    coarse grids."""
    k = width / 1920.0
    out = np.zeros((height, width), np.float32)
    for scale, amp in ((120, 40.0), (40, 22.0), (12, 12.0), (4, 6.0)):
        s = max(scale * k, 0.8)
        f = max(s / 4.0, 1.0)      # a wide blur is done on a grid 4 samples per σ, upsampled
        h, w = max(int(round(height / f)), 2), max(int(round(width / f)), 2)
        n = cv2.GaussianBlur(rng.standard_normal((h, w)).astype(np.float32), (0, 0), s / f)
        if (h, w) != (height, width):
            n = cv2.resize(n, (width, height), interpolation=cv2.INTER_CUBIC)
        out += amp * n / (n.std() + 1e-9)
    out += 150.0 - 45.0 * np.linspace(0.0, 1.0, height, dtype=np.float32)[:, None]
    return cv2.GaussianBlur(out, (0, 0), max(2.0 * k, 0.6))


def _box(u, v, x0, y0, x1, y1):
    """Exact pixel coverage of the axis-aligned box [x0, x1] × [y0, y1] (pixel centres at
    integers, each pixel a unit square)."""
    cx = np.clip(np.minimum(u + 0.5, x1) - np.maximum(u - 0.5, x0), 0.0, 1.0)
    cy = np.clip(np.minimum(v + 0.5, y1) - np.maximum(v - 0.5, y0), 0.0, 1.0)
    return (cy * cx).astype(np.float32)


def site_background(width: int, height: int, rng: np.random.Generator, *,
                    base: np.ndarray | None = None,
                    abutments: tuple[str, ...] = ("left", "right"),
                    abutment_width_frac: float = 0.12, abutment_top_frac: float = 0.70,
                    ground: bool = True, ground_frac: float = 0.88, sign: bool = True,
                    sign_box_frac: tuple[float, float, float, float] = (0.03, 0.06, 0.15, 0.17),
                    psf_sigma_px: float = 0.6) -> tuple[np.ndarray, np.ndarray]:
    """A static site: soft scenery plus an abutment, ground and a sign with good corners.

    Drawn by exact pixel coverage of axis-aligned boxes (and a per-column
    soft edge for the ground line), then blurred by the optics' PSF, so the
    corners are sharp, anti-aliased and exactly where the returned points
    say.

    * **Abutments** (one per entry of ``abutments``, "left"/"right", at the
      image's bottom corners): a concrete front face (grey ~150, fine
      aggregate texture, a formwork panel joint, a grid of dark tie holes)
      from ``abutment_top_frac``·H down, ``abutment_width_frac``·W wide; a
      brighter bearing shelf above it (lit from above), a dark side face on
      its inner side and a bearing plinth on the shelf.
    * **Ground** (``ground``): dark, high-frequency vegetation below a
      wavy line around ``ground_frac``·H. (Real vegetation moves in the
      wind: no static point is put on it.)
    * **Sign** (``sign``): a white panel with a black border and black
      "letters" (bars) inside ``sign_box_frac`` = (u0, v0, u1, v1) as
      fractions of (W, H), on a thin grey post.

    Parameters
    ----------
    width, height : int
        Image size [px]. Sizes scale with width / 1920.
    rng : numpy.random.Generator
        Draws the scenery, the textures and the letters.
    base : ndarray (height, width) or None
        Soft scenery to draw on (e.g. the renderer's ``background_image``);
        None: the same kind, drawn here from ``rng``.
    abutments : tuple of str
        Which bottom corners get an abutment.
    abutment_width_frac, abutment_top_frac : float
        Front face width (fraction of W) and top (fraction of H).
    ground : bool
        Draw the ground/vegetation band.
    ground_frac : float
        Mean height of the ground line (fraction of H).
    sign : bool
        Draw the sign.
    sign_box_frac : (float, float, float, float)
        The sign panel (u0, v0, u1, v1), fractions of (W, H).
    psf_sigma_px : float
        Final Gaussian blur [px of a 1920-wide image].

    Returns
    -------
    image : ndarray (height, width), float32
        Grey levels (0–255).
    static_points : ndarray (n, 2)
        (u, v) [px] of strong static corners: the sign's four inner border
        corners and, per abutment, the shelf's inner corner (front face,
        shelf and side face meet) and the plinth's two bottom corners on the
        shelf.

    Notes
    -----
    Layout, sizes and grey levels are an **engineering judgement** (a site
    as seen from a tripod beside a short span); the points are corners of
    three-region junctions or of a high-contrast frame, so their minimum
    eigenvalue of the structure tensor (Shi & Tomasi 1994, "Good features
    to track", CVPR) is far above the scene's median.
    """
    W, H = int(width), int(height)
    k = W / 1920.0
    img = _soft_background(W, H, rng) if base is None else \
        np.array(base, dtype=np.float32, copy=True)
    if img.shape != (H, W):
        raise ValueError(f"base of shape {img.shape}, expected {(H, W)}")
    points = []

    def region(x0, y0, x1, y1):
        """Pixel window covering [x0, x1] × [y0, y1] (clipped) and its pixel centres."""
        c0, c1 = max(int(math.floor(x0)) - 1, 0), min(int(math.ceil(x1)) + 2, W)
        r0, r1 = max(int(math.floor(y0)) - 1, 0), min(int(math.ceil(y1)) + 2, H)
        u = np.arange(c0, c1, dtype=np.float64)[None, :]
        v = np.arange(r0, r1, dtype=np.float64)[:, None]
        return (slice(r0, r1), slice(c0, c1)), u, v

    def texture(shape, scale_px, amp):
        n = rng.standard_normal(shape).astype(np.float32)
        n = cv2.GaussianBlur(n, (0, 0), max(scale_px * k, 0.6))
        return amp * n / (n.std() + 1e-9)

    def box(x0, y0, x1, y1, value, tex=()):
        """Paint a box by its exact pixel coverage: value plus textures ((scale, amp), ...)."""
        win, u, v = region(x0, y0, x1, y1)
        if u.size == 0 or v.size == 0:
            return
        alpha = _box(u, v, x0, y0, x1, y1)
        val = np.float32(value)
        for scale, amp in tex:
            val = val + texture(alpha.shape, scale, amp)
        img[win] = img[win] * (1.0 - alpha) + val * alpha

    if ground:
        xs = np.arange(W)
        line = ground_frac * H + k * (6 * np.sin(2 * np.pi * xs / (W / 2.3) + rng.uniform(0, 6))
                                      + 4 * np.sin(2 * np.pi * xs / (W / 7.1) + rng.uniform(0, 6)))
        jag = cv2.GaussianBlur(rng.standard_normal((1, W)).astype(np.float32), (0, 0),
                               max(3 * k, 0.8))[0]
        line = line + 5 * k * jag / (jag.std() + 1e-9)
        r0 = max(int(line.min()) - 1, 0)
        v = np.arange(r0, H, dtype=np.float64)[:, None]
        alpha = np.clip(v - line[None, :] + 0.5, 0.0, 1.0).astype(np.float32)
        veg = 82.0 + texture(alpha.shape, 1.0, 14.0) + texture(alpha.shape, 6.0, 10.0) \
            + (10.0 * (v - H) / H).astype(np.float32)
        img[r0:] = img[r0:] * (1.0 - alpha) + veg * alpha
    if sign:
        u0, v0, u1, v1 = (sign_box_frac[0] * W, sign_box_frac[1] * H,
                          sign_box_frac[2] * W, sign_box_frac[3] * H)
        post_w = max(6 * k, 2.0)
        pc = 0.5 * (u0 + u1)
        box(pc - post_w / 2, v1, pc + post_w / 2, ground_frac * H + 10 * k, 105.0, ((1.0, 4.0),))
        box(u0, v0, u1, v1, 28.0)                                    # black border
        bw = max(0.07 * min(u1 - u0, v1 - v0), 3.0)
        iu0, iv0, iu1, iv1 = u0 + bw, v0 + bw, u1 - bw, v1 - bw
        box(iu0, iv0, iu1, iv1, 228.0)                               # white panel
        # two lines of "letters": black bars of random widths
        lh = (iv1 - iv0) / 5
        for line_top in (iv0 + lh, iv0 + 3 * lh):
            x = iu0 + 0.6 * lh
            while True:
                wl = rng.uniform(0.35, 0.9) * lh
                if x + wl > iu1 - 0.6 * lh:
                    break
                box(x, line_top, x + wl, line_top + lh, 28.0)
                x += wl + rng.uniform(0.3, 0.5) * lh
        points += [(iu0, iv0), (iu1, iv0), (iu0, iv1), (iu1, iv1)]
    for side in abutments:
        if side not in ("left", "right"):
            raise ValueError(f"abutments: 'left' or 'right', got {side!r}")
        aw, top = abutment_width_frac * W, abutment_top_frac * H
        shelf, side_w = 0.025 * H, 0.018 * W
        pw, ph = 0.35 * aw, 0.03 * H
        if side == "left":
            x0, x1 = -10.0, aw                                   # front face spans [x0, x1]
            sx0, sx1 = x1, x1 + side_w                           # side face, inner side
            px0 = x1 - 0.12 * aw - pw
        else:
            x0, x1 = W - aw, W + 10.0
            sx0, sx1 = x0 - side_w, x0
            px0 = x0 + 0.12 * aw
        box(x0, top, x1, H + 10, 150.0, ((0.8, 6.0), (12.0, 6.0)))   # concrete front face
        # formwork panel joint (a thin dark line) and tie holes in a grid
        jy = top + 0.45 * (H - top)
        box(x0, jy - 1.0 * k, x1, jy + 1.0 * k, 130.0)
        step = 0.33 * aw
        hr = max(2.5 * k, 1.2)
        for hx in np.arange(min(x0, x1) + 0.5 * step, max(x0, x1) - 0.3 * step, step):
            for hy in (top + 0.25 * (H - top), top + 0.7 * (H - top)):
                win, u, v = region(hx - hr, hy - hr, hx + hr, hy + hr)
                if u.size == 0 or v.size == 0:
                    continue
                alpha = np.clip(hr - np.hypot(u - hx, v - hy) + 0.5, 0.0, 1.0)
                img[win] = img[win] * (1.0 - alpha) + 70.0 * alpha
        box(x0, top - shelf, x1, top, 222.0, ((0.8, 3.0),))           # lit bearing shelf
        box(sx0, top - shelf, sx1, H + 10, 75.0, ((0.8, 3.0),))       # shaded side face
        # bearing plinth on the shelf: its front (dark) and its lit top
        ptop = top - shelf - ph
        box(px0, ptop, px0 + pw, top - 0.4 * shelf, 105.0)
        box(px0, ptop - 0.3 * ph, px0 + pw, ptop, 200.0)
        inner = x1 if side == "left" else x0
        points += [(inner, top), (px0, top - 0.4 * shelf), (px0 + pw, top - 0.4 * shelf)]
    img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), max(psf_sigma_px * k, 0.3))
    pts = np.array(points, dtype=float).reshape(-1, 2)
    return np.clip(img, 0.0, 255.0).astype(np.float32), pts
