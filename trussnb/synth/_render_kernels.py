"""Compiled per-fragment kernels of :mod:`trussnb.synth.render` (numba).

One pass over the tube fragments of a frame, pixel by pixel, front to back:
the maths is the one described in :mod:`trussnb.synth.render` — closest approach
of the pixel's ray to the deflected axis's tangent line, Gaussian-PSF edge
and end coverage, front surface point, material texture coordinates,
shading, ``over`` compositing onto the background. Written as explicit
loops so that no temporary array is made (the numpy form needed ~40 of
them, each the size of the fragment list).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["composite_frame", "composite_segments", "add_noise_quantise", "chain_axis",
           "sample_background"]


@njit(cache=True, nogil=True)
def composite_frame(out, pixels, starts, member, k_idx, frac, s0, rx, ry, rz, inv_fp,
                    e2, e3, len_texels, len_m, P, twist, atlas, tex_offset, tex_rows_f,
                    n_ang, tex_pad, radius, light, psf_sigma):
    """Shade and composite every covered pixel into ``out`` (flat, background).

    Parameters
    ----------
    out : ndarray, shape (H W,)
        The frame, flat, holding the background; the tubes are composited over it
        in place.
    pixels, starts : ndarray of int, shape (n_pixels,)
        Each covered pixel's flat index and its first fragment (the fragments are
        sorted by pixel, then front to back).
    member, k_idx, frac : ndarray, shape (n_fragments,)
        Each fragment's member, axis-sample segment and fraction [1] along it.
    s0 : ndarray, shape (n_fragments,)
        Its position along the undeformed member [1] (0 … 1).
    rx, ry, rz : ndarray, shape (n_fragments,)
        Its pixel's unit ray (world).
    inv_fp : ndarray, shape (n_fragments,)
        Pixels per metre across the ray at the member [px/m].
    e2, e3 : ndarray, shape (n_fragments, 3)
        The member's cross-section axes (the texture's angle origin).
    len_texels, len_m : ndarray, shape (n_fragments,)
        The member's length in texels and [m].
    P : ndarray, shape (n_members, n_samples, 3), float32
        Deflected axis samples relative to the optical centre [m].
    twist : ndarray, shape (n_members, n_samples), float32
        Torsion angles [rad].
    atlas : ndarray, float32
        Every member's albedo texture (rows: arc length, ``n_ang + 1`` columns with
        the wrap column), stacked and flat.
    tex_offset : ndarray of int, shape (n_members,)
        Each member's first row in the atlas.
    tex_rows_f : ndarray, shape (n_members,), float32
        Each member's last row that can be interpolated.
    n_ang, tex_pad : int
        Texels around a tube, and rows beyond each end.
    radius : float
        The tubes' outer radius [m].
    light : ndarray, shape (3,)
        Unit direction towards the light.
    psf_sigma : float
        The optics' Gaussian PSF std [px].
    """
    composite_segments(out, 0, starts.shape[0], pixels, starts, member, k_idx, frac, s0, rx,
                       ry, rz, inv_fp, e2, e3, len_texels, len_m, P, twist, atlas, tex_offset,
                       tex_rows_f, n_ang, tex_pad, radius, light, psf_sigma)


@njit(cache=True, nogil=True)
def composite_segments(out, g_start, g_stop, pixels, starts, member, k_idx, frac, s0, rx, ry,
                       rz, inv_fp, e2, e3, len_texels, len_m, P, twist, atlas, tex_offset,
                       tex_rows_f, n_ang, tex_pad, radius, light, psf_sigma):
    """:func:`composite_frame` for the covered pixels ``g_start`` … ``g_stop − 1`` only
    (a band of rows: the pixels are sorted, so a band is a contiguous range).

    Parameters
    ----------
    g_start, g_stop : int
        The covered pixels (indices into ``pixels``) composited.
    out, pixels, starts, member, k_idx, frac, s0, rx, ry, rz, inv_fp, e2, e3
        As for :func:`composite_frame`.
    len_texels, len_m, P, twist, atlas, tex_offset, tex_rows_f, n_ang, tex_pad
        As for :func:`composite_frame`.
    radius, light, psf_sigma
        As for :func:`composite_frame`.
    """
    n_seg = starts.shape[0]
    n_frag = member.shape[0]
    n = P.shape[1] - 1
    inv_sqrt2s = 1.0 / (math.sqrt(2.0) * psf_sigma)
    lx, ly, lz = light[0], light[1], light[2]
    ncol = n_ang + 1
    two_pi = 2.0 * math.pi
    r = radius
    for g in range(g_start, g_stop):
        a0 = starts[g]
        a1 = starts[g + 1] if g + 1 < n_seg else n_frag
        trans = 1.0
        acc = 0.0
        for q in range(a0, a1):
            m = member[q]
            k = k_idx[q]
            f = frac[q]
            p0x, p0y, p0z = P[m, k, 0], P[m, k, 1], P[m, k, 2]
            tx = P[m, k + 1, 0] - p0x
            ty = P[m, k + 1, 1] - p0y
            tz = P[m, k + 1, 2] - p0z
            seg = math.sqrt(tx * tx + ty * ty + tz * tz)
            ax, ay, az = p0x + f * tx, p0y + f * ty, p0z + f * tz
            tx /= seg
            ty /= seg
            tz /= seg
            dx, dy, dz = rx[q], ry[q], rz[q]
            b = dx * tx + dy * ty + dz * tz
            dd = -(dx * ax + dy * ay + dz * az)
            e = -(tx * ax + ty * ay + tz * az)
            den = max(1.0 - b * b, 1e-9)
            lam = (b * e - dd) / den
            mu = (e - b * dd) / den
            cx = lam * dx - ax - mu * tx
            cy = lam * dy - ay - mu * ty
            cz = lam * dz - az - mu * tz
            dist = math.sqrt(cx * cx + cy * cy + cz * cz)
            kedge = inv_fp[q] * inv_sqrt2s
            z = (dist - r) * kedge
            if z > 2.75:          # erfc(2.75)/2 < 1e-4: the ray misses the tube
                continue
            s_mat = s0[q] + mu / (seg * n)
            over = max(max(-s_mat, s_mat - 1.0), 0.0) * len_m[q]
            z2 = (over - r) * kedge
            if z2 > 2.75:
                continue
            alpha = 1.0 if z < -2.75 else 0.5 * math.erfc(z)
            if z2 > -2.75:
                alpha *= 0.5 * math.erfc(z2)
            inside = math.sqrt(max(r * r - dist * dist, 0.0) / den)
            hx, hy, hz = cx - inside * dx, cy - inside * dy, cz - inside * dz
            ht = hx * tx + hy * ty + hz * tz
            hx -= ht * tx
            hy -= ht * ty
            hz -= ht * tz
            hn = math.sqrt(hx * hx + hy * hy + hz * hz)
            if hn < 1e-12:
                hn = 1e-12
            nx, ny, nz = hx / hn, hy / hn, hz / hn
            s_mat -= inside * b / (seg * n)
            tw = twist[m, k] + f * (twist[m, k + 1] - twist[m, k])
            ang = math.atan2(nx * e3[q, 0] + ny * e3[q, 1] + nz * e3[q, 2],
                             nx * e2[q, 0] + ny * e2[q, 1] + nz * e2[q, 2]) - tw
            col = (ang / two_pi) % 1.0 * n_ang
            row = s_mat * len_texels[q] + tex_pad
            row = min(max(row, 0.0), tex_rows_f[m])
            r0 = int(row)
            c0 = int(col)
            if c0 >= n_ang:
                c0 = n_ang - 1
            fr = row - r0
            fc = col - c0
            base = (r0 + tex_offset[m]) * ncol + c0
            t00, t01 = atlas[base], atlas[base + 1]
            t10, t11 = atlas[base + ncol], atlas[base + ncol + 1]
            top = t00 + fc * (t01 - t00)
            bot = t10 + fc * (t11 - t10)
            albedo = top + fr * (bot - top)
            ldot = nx * lx + ny * ly + nz * lz
            h2x, h2y, h2z = lx - dx, ly - dy, lz - dz
            h2n = math.sqrt(h2x * h2x + h2y * h2y + h2z * h2z)
            c1 = max((nx * h2x + ny * h2y + nz * h2z) / h2n, 0.0)
            c2 = c1 * c1
            c4 = c2 * c2
            c8 = c4 * c4
            spec = c8 * c8 * c8          # cos^24
            view = min(max(-(nx * dx + ny * dy + nz * dz), 0.0), 1.0)
            shade = (0.30 + 0.75 * max(ldot, 0.0)) * (0.75 + 0.25 * view)
            colour = 255.0 * (albedo * shade + 0.18 * spec)
            if alpha > 0.9999:
                alpha = 0.9999
            acc += trans * alpha * colour
            trans *= 1.0 - alpha
            if trans < 1e-4:      # hidden behind what is in front
                break
        p = pixels[g]
        out[p] = acc + trans * out[p]


@njit(cache=True, nogil=True)
def add_noise_quantise(img, bank, b, dy, dx, sigma, out):
    """out = clip(rint(img + σ · bank[b] rolled by (dy, dx)), 0, 255) as uint8.

    A bank of standard-normal frames, indexed and rolled afresh for every
    frame: spatially white Gaussian noise at a fraction of the cost of
    drawing 2 million normals per frame.

    Parameters
    ----------
    img : ndarray, shape (H, W)
        The noise-free frame [grey levels].
    bank : ndarray, shape (n, H, W)
        Standard-normal frames.
    b, dy, dx : int
        The bank's frame and its roll (rows, columns).
    sigma : float
        Noise std [grey levels].
    out : ndarray of uint8, shape (H, W)
        Written.
    """
    H, W = img.shape
    for y in range(H):
        yy = (y + dy) % H
        for x in range(W):
            v = img[y, x] + sigma * bank[b, yy, (x + dx) % W]
            v = math.floor(v + 0.5)
            out[y, x] = 0 if v < 0 else (255 if v > 255 else np.uint8(v))


@njit(cache=True, nogil=True)
def chain_axis(ext, piece, loc, dof, P, twist):
    """Axis samples through a station chain: cubic Hermite on each piece.

    The same shape functions as :func:`trussnb.synth.response.member_deflection`.

    Parameters
    ----------
    ext : ndarray, shape (M, S, 3)
        Undeformed stations (joints first and last) relative to nothing in
        particular [m].
    piece, loc : ndarray, shape (M, N)
        The piece of every sample and its local coordinate [1] (0 … 1).
    dof : ndarray, shape (M, S, 6)
        The stations' translations [m] and rotations [rad].
    P : ndarray, shape (M, N, 3)
        Written: the deflected positions [m].
    twist : ndarray, shape (M, N)
        Written: the torsion angles [rad].
    """
    M, N = piece.shape
    for m in range(M):
        for q in range(N):
            e = piece[m, q]
            x = loc[m, q]
            ax, ay, az = ext[m, e, 0], ext[m, e, 1], ext[m, e, 2]
            dx, dy, dz = ext[m, e + 1, 0] - ax, ext[m, e + 1, 1] - ay, ext[m, e + 1, 2] - az
            L = math.sqrt(dx * dx + dy * dy + dz * dz)
            tx, ty, tz = dx / L, dy / L, dz / L
            h1 = 1 - 3 * x * x + 2 * x * x * x
            h2 = x - 2 * x * x + x * x * x
            h3 = 3 * x * x - 2 * x * x * x
            h4 = x * x * x - x * x
            ua0, ua1, ua2 = dof[m, e, 0], dof[m, e, 1], dof[m, e, 2]
            ra0, ra1, ra2 = dof[m, e, 3], dof[m, e, 4], dof[m, e, 5]
            ub0, ub1, ub2 = dof[m, e + 1, 0], dof[m, e + 1, 1], dof[m, e + 1, 2]
            rb0, rb1, rb2 = dof[m, e + 1, 3], dof[m, e + 1, 4], dof[m, e + 1, 5]
            pa = ua0 * tx + ua1 * ty + ua2 * tz
            pb = ub0 * tx + ub1 * ty + ub2 * tz
            axial = (1 - x) * pa + x * pb
            # transverse parts and L × end slopes (θ × t)
            wa0, wa1, wa2 = ua0 - pa * tx, ua1 - pa * ty, ua2 - pa * tz
            wb0, wb1, wb2 = ub0 - pb * tx, ub1 - pb * ty, ub2 - pb * tz
            sa0, sa1, sa2 = L * (ra1 * tz - ra2 * ty), L * (ra2 * tx - ra0 * tz), \
                L * (ra0 * ty - ra1 * tx)
            sb0, sb1, sb2 = L * (rb1 * tz - rb2 * ty), L * (rb2 * tx - rb0 * tz), \
                L * (rb0 * ty - rb1 * tx)
            P[m, q, 0] = ax + x * dx + axial * tx + h1 * wa0 + h2 * sa0 + h3 * wb0 + h4 * sb0
            P[m, q, 1] = ay + x * dy + axial * ty + h1 * wa1 + h2 * sa1 + h3 * wb1 + h4 * sb1
            P[m, q, 2] = az + x * dz + axial * tz + h1 * wa2 + h2 * sa2 + h3 * wb2 + h4 * sb2
            twist[m, q] = (1 - x) * (ra0 * tx + ra1 * ty + ra2 * tz) + \
                x * (rb0 * tx + rb1 * ty + rb2 * tz)


@njit(cache=True, nogil=True)
def sample_background(bg, scale, und, Hm, r0, r1, out):
    """out[r0:r1] = bg sampled bilinearly where the rows' pixels look through Hm.

    Positions are kept in float64 (OpenCV's remap places samples to 1/32 of a
    pixel only); outside the image the border is reflected.

    Parameters
    ----------
    bg : ndarray, shape (scale H, scale W), float32
        The background, pixel centres at integers (x_s = scale (x + 0.5) − 0.5).
    scale : float
        Its size over the frame's.
    und : ndarray, shape (H, W, 2), float32
        Undistorted pixel coordinates of the frame's pixels [px].
    Hm : ndarray, shape (3, 3)
        Homography from those to the (frame-scale) background plane.
    r0, r1 : int
        The frame's rows sampled.
    out : ndarray, shape ((r1 − r0) W,), float32
        Written, flat.
    """
    Hb, Wb = bg.shape
    W = und.shape[1]
    for y in range(r0, r1):
        for x in range(W):
            ux = und[y, x, 0]
            uy = und[y, x, 1]
            w = Hm[2, 0] * ux + Hm[2, 1] * uy + Hm[2, 2]
            px = scale * ((Hm[0, 0] * ux + Hm[0, 1] * uy + Hm[0, 2]) / w + 0.5) - 0.5
            py = scale * ((Hm[1, 0] * ux + Hm[1, 1] * uy + Hm[1, 2]) / w + 0.5) - 0.5
            if px < 0.0:
                px = -px
            if py < 0.0:
                py = -py
            if px > Wb - 1.0:
                px = 2.0 * (Wb - 1.0) - px
            if py > Hb - 1.0:
                py = 2.0 * (Hb - 1.0) - py
            ix = min(int(px), Wb - 2)
            iy = min(int(py), Hb - 2)
            fx = px - ix
            fy = py - iy
            top = bg[iy, ix] + fx * (bg[iy, ix + 1] - bg[iy, ix])
            bot = bg[iy + 1, ix] + fx * (bg[iy + 1, ix + 1] - bg[iy + 1, ix])
            out[(y - r0) * W + x] = top + fy * (bot - top)
