"""Painted-steel member texture: near-uniform paint; bolts, welds, rust spots and
optional markers (:func:`painted_steel_texture`, its settings :class:`PaintedSteel`)."""
from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.special import erfc

__all__ = ["PaintedSteel", "painted_steel_texture"]


def _soft_step(d, sigma):
    """0 → 1 across d = 0 (Gaussian-blurred step, σ in the units of d)."""
    return 0.5 * erfc(-np.asarray(d) / (math.sqrt(2.0) * sigma))


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


@dataclasses.dataclass(frozen=True)
class PaintedSteel:
    """How a painted steel tube looks: the settings of :func:`painted_steel_texture`.

    The member's own geometry (length, radius, texel, padding) is passed to the
    function apart; these are the look of the coat and of its details, the same for
    every member of a truss. Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    paint_albedo, paint_variation, paint_scale_m, fine_variation : float
        The paint: albedo, relative std of its large-scale variation, that
        variation's correlation length [m], std of the fine "orange peel".
        Defaults 0.52, 0.012, 0.15 m, 0.004.
    end_features : bool
        Draw the end ring, bolts and welds. Default True.
    end_ring_m, bolt_s_m, bolt_radius_m, weld_s_m, weld_width_m : float
        End-zone geometry [m] (defaults 4, 15, 4, 26, 6 mm: within 1.5–3 cm of the
        ends).
    n_bolts : int or None
        Bolt heads per end; None (default): max(2, round(2πr / 50 mm)).
    rust_area_fraction : float
        Mean rusted fraction of the surface. Default 5e-4 (0.05 %).
    rust_radius_m : (float, float)
        Range of a spot's radius [m] (clamped to ≥ 1 texel). Default (1.5, 4) mm.
    markers : bool
        Add the quadrant targets. Default False.
    marker_size_m : float
        A target's length along the member (and a sticker's width) [m]. Default 2 cm.
    marker_positions_m : tuple of float or None
        Arc lengths of the targets' centres [m] (None, default: near both joints).
    marker_angle_rad : float or None
        None (default): wrap-around bands; else the angle of a sticker's centre [rad].
    """

    paint_albedo: float = 0.52
    paint_variation: float = 0.012
    paint_scale_m: float = 0.15
    fine_variation: float = 0.004
    end_features: bool = True
    end_ring_m: float = 0.004
    bolt_s_m: float = 0.015
    bolt_radius_m: float = 0.004
    n_bolts: int | None = None
    weld_s_m: float = 0.026
    weld_width_m: float = 0.006
    rust_area_fraction: float = 5.0e-4
    rust_radius_m: tuple[float, float] = (0.0015, 0.004)
    markers: bool = False
    marker_size_m: float = 0.02
    marker_positions_m: tuple[float, ...] | None = None
    marker_angle_rad: float | None = None


_SETTINGS = frozenset(f.name for f in dataclasses.fields(PaintedSteel))


def painted_steel_texture(shape: tuple[int, int], rng: np.random.Generator,
                          settings: PaintedSteel | None = None, *, texel_m: float = 1.5e-3,
                          length_m: float, radius_m: float, pad: int | None = None,
                          **overrides) -> np.ndarray:
    """Albedo of a painted steel tube: uniform paint, texture only where a truss has it.

    Same conventions as :func:`trussnb.synth.render.speckle_texture`: rows
    are arc length along the member at ``texel_m`` spacing, row r at s = (r
    − pad)·``texel_m`` from end i (so ``pad`` rows lie beyond each end);
    columns are the angle φ = 2π c / n_ang around the axis (periodic, the
    renderer's angle from e2 towards e3, less torsion). The look comes from
    ``settings`` (:class:`PaintedSteel`), any of whose fields may also be
    given as a keyword (``markers=True``), over ``settings`` or the defaults.

    * **Paint**: ``paint_albedo`` with a very low-contrast large-scale
      variation (std ``paint_variation``, correlation ``paint_scale_m``
      along, first harmonics around) and a faint fine "orange peel" (std
      ``fine_variation``, ~2 texels).
    * **End zones** (both ends, distance s_e from the nearer end): a dark
      ring s_e < ``end_ring_m`` (the end sleeve / joint line); ``n_bolts``
      bolt heads at s_e = ``bolt_s_m`` (dark heads of radius
      ``bolt_radius_m`` on bright washer rings of 2 texels); a weld band
      centred at s_e = ``weld_s_m``, ``weld_width_m`` wide: a darker bead
      with ripples (period ≥ 4 texels) and dark toe lines.
    * **Rust spots / paint chips**: small dark blobs (radius uniform in
      ``rust_radius_m``, slightly elliptical), covering on average
      ``rust_area_fraction`` of the surface.
    * **Markers** (``markers``): black/white quadrant targets of length
      ``marker_size_m`` along the member, centred at the arc lengths
      ``marker_positions_m`` (default: next to both joints, 5.5 cm from each
      end, just beyond the weld; one at mid-length on members shorter than
      15 cm). With ``marker_angle_rad`` None (default) each is a band
      wrapped round the tube, a checker of 2 (along) × 4 (around) fields,
      so an X-corner faces every viewing direction; with an angle, a square
      sticker (``marker_size_m`` wide, 2×2 quadrants) centred at that angle
      (the camera-facing angle is atan2(d·e3, d·e2), d the direction from
      the member to the camera).

    Every edge is a Gaussian-blurred step of σ = 0.7 texel and no feature is
    narrower than 2 texels, so the atlas is anti-alias friendly.

    Parameters
    ----------
    shape : (int, int)
        (rows, n_ang) of the texture.
    rng : numpy.random.Generator
        Draws the paint variation, the bolts' angular phase, the spots.
    settings : PaintedSteel, optional
        The look; None: ``PaintedSteel()``, the defaults.
    texel_m : float
        Texel size [m] (the renderer's TEXEL, 1.5 mm).
    length_m, radius_m : float
        Member length and outer radius [m].
    pad : int or None
        Rows beyond each end; None: (rows − 1 − ceil(L / texel)) / 2, the
        renderer's sizing.
    **overrides
        Fields of :class:`PaintedSteel` set over ``settings``.

    Returns
    -------
    ndarray (rows, n_ang), float32
        Albedo in [0, 1].

    Raises
    ------
    TypeError
        A keyword that is not a field of :class:`PaintedSteel`.

    Notes
    -----
    Rust density: ISO 4628-3 (*Paints and varnishes — Evaluation of
    degradation of coatings — Part 3: Assessment of degree of rusting*)
    grades Ri 0–5 by rusted area, Ri 1 = 0.05 %, Ri 2 = 0.5 %, Ri 3 = 1 %,
    Ri 4 = 8 %; the default is Ri 1, a well-kept coat (~5 spots on a 1.5 m,
    15.5 mm tube). Paint albedo ~0.5 (a mid-grey coat) and its variation,
    the end-zone geometry (bolted sleeves and a fillet weld within 1.5–3 cm
    of the ends) and the 2 cm target are an **engineering judgement**.
    """
    unknown = sorted(set(overrides) - _SETTINGS)
    if unknown:
        raise TypeError(f"painted_steel_texture() got unexpected keyword argument(s) "
                        f"{', '.join(map(repr, unknown))} (the settings are the fields of "
                        f"PaintedSteel)")
    st = dataclasses.replace(PaintedSteel() if settings is None else settings, **overrides)
    rows, n_ang = int(shape[0]), int(shape[1])
    T = float(texel_m)
    L, r = float(length_m), float(radius_m)
    if pad is None:
        pad = (rows - 1 - int(math.ceil(L / T))) // 2
    s = ((np.arange(rows) - pad) * T)[:, None]                    # (rows, 1) [m]
    phi = (2 * np.pi * np.arange(n_ang) / n_ang)[None, :]         # (1, n_ang) [rad]
    sig = 0.7 * T                                                 # edge blur [m]

    # --- paint: large-scale variation along (cubic through knots) and around
    n_knots = max(int(math.ceil((L + 2 * (pad + 2) * T) / st.paint_scale_m)) + 4, 4)
    knots_s = -(pad + 2) * T + st.paint_scale_m * (np.arange(n_knots) - 1)
    kv = rng.standard_normal(n_knots)
    along = np.interp(s[:, 0], knots_s, kv)
    along = gaussian_filter1d(along, max(st.paint_scale_m / T / 3, 1.0), mode="nearest")
    harm = rng.standard_normal(4) * 0.5
    around = harm[0] * np.cos(phi) + harm[1] * np.sin(phi) + \
        0.5 * (harm[2] * np.cos(2 * phi) + harm[3] * np.sin(2 * phi))
    large = along[:, None] + around
    large = (large - large.mean()) / (large.std() + 1e-12)
    fine = rng.standard_normal((rows, n_ang)).astype(np.float32)
    wrapc = np.concatenate([fine[:, -4:], fine, fine[:, :4]], axis=1)
    fine = cv2.GaussianBlur(wrapc, (0, 0), 1.0, borderType=cv2.BORDER_REFLECT)[:, 4:-4]
    fine /= fine.std() + 1e-12
    tex = st.paint_albedo * (1.0 + st.paint_variation * large) + st.fine_variation * fine

    def over(base, value, alpha):
        return base * (1.0 - alpha) + value * alpha

    arc = lambda dphi: r * _wrap(dphi)                         # noqa: E731  (arc offset [m])
    if st.end_features:
        se = np.minimum(s, L - s)                                  # to the nearer end [m]
        # end ring: the sleeve / joint line (dark)
        tex = over(tex, 0.28, _soft_step(st.end_ring_m - se, sig))
        # bolts: dark heads on bright washer rings, n per end, diametrically spread
        nb = st.n_bolts if st.n_bolts is not None else max(2, int(round(2 * np.pi * r / 0.05)))
        rb = max(st.bolt_radius_m, 1.5 * T)
        ring = 2.0 * T
        phase = rng.uniform(0, 2 * np.pi)
        for end_s in (st.bolt_s_m, L - st.bolt_s_m):
            for k in range(nb):
                d = np.hypot(s - end_s, arc(phi - phase - 2 * np.pi * k / nb))
                tex = over(tex, 0.72, _soft_step(rb + ring - d, sig))
                tex = over(tex, 0.20, _soft_step(rb - d, sig))
        # weld bead: darker, rippled around the circumference, dark toe lines
        lam = max(4 * T, 0.005)
        n_rip = max(int(round(2 * np.pi * r / lam)), 1)
        hw = max(st.weld_width_m / 2, 1.5 * T)
        for cen in (st.weld_s_m, L - st.weld_s_m):
            ds = np.abs(s - cen)
            bead = _soft_step(hw - ds, sig)
            ripple = 0.06 * np.cos(n_rip * phi + 2 * np.pi * (s - cen) / (2 * lam))
            tex = over(tex, 0.42 + ripple, bead)
            toe = np.exp(-0.5 * ((ds - hw) / (1.0 * T)) ** 2)       # 2-texel-wide dark lines
            tex = over(tex, 0.25, 0.8 * toe)
    # rust spots / paint chips
    if st.rust_area_fraction > 0:
        r_lo, r_hi = max(st.rust_radius_m[0], T), max(st.rust_radius_m[1], T)
        mean_area = np.pi * (r_lo ** 2 + r_lo * r_hi + r_hi ** 2) / 3
        n_spots = rng.poisson(st.rust_area_fraction * L * 2 * np.pi * r / mean_area)
        for _ in range(n_spots):
            s0, p0 = rng.uniform(0, L), rng.uniform(0, 2 * np.pi)
            rad = rng.uniform(r_lo, r_hi)
            ax, ang = rng.uniform(0.7, 1.3), rng.uniform(0, np.pi)
            ds, da = s - s0, arc(phi - p0)
            u = (ds * np.cos(ang) + da * np.sin(ang)) * ax
            v = (-ds * np.sin(ang) + da * np.cos(ang)) / ax
            d = np.hypot(u, v)
            tex = over(tex, rng.uniform(0.15, 0.28), _soft_step(rad - d, sig))
    if st.markers:
        half = st.marker_size_m / 2
        positions = st.marker_positions_m
        if positions is None:
            positions = (0.055, L - 0.055) if L >= 0.15 else (L / 2,)
        for sc in positions:
            ds = s - sc
            if st.marker_angle_rad is None:          # a band: 4 fields around, 2 along
                inside = _soft_step(half - np.abs(ds), sig) * np.ones_like(phi)
                ang = 0.5 * r * np.sin(2 * phi)    # ≈ signed arc to the nearest of the 4 borders
                qa = 2 * _soft_step(ang, sig) - 1
            else:                                  # a sticker facing marker_angle_rad
                da = arc(phi - st.marker_angle_rad)
                inside = _soft_step(half - np.abs(ds), sig) * _soft_step(half - np.abs(da), sig)
                qa = 2 * _soft_step(da, sig) - 1
            q = (2 * _soft_step(ds, sig) - 1) * qa                    # ±1 quadrants
            tex = over(tex, 0.485 - 0.435 * q, inside)
    return np.clip(tex, 0.0, 1.0).astype(np.float32)
