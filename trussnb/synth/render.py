"""Renderer of the PBGM: shaded, textured, bending tubes through a pinhole camera.

SPEC §3. Every member is a circular tube of the section's outer radius
around its deflected axis. For each pixel a ray from the optical centre is
intersected analytically with the locally straight tube (the deflected axis
at the ray's closest approach, its tangent from the beam shape functions):

* **coverage** (anti-aliasing): α = ½ erfc((d − r) / (√2 σ p)), with d the
  ray-to-axis distance, r the radius, p the pixel footprint at that depth
  and σ = 0.6 px the optics' Gaussian point-spread function — a straight
  edge seen through that PSF, band-limited so that a sub-pixel motion of the
  scene moves the rendered edge by the same amount (no aliasing);
* **texture** fixed to the material: looked up at the surface point's
  material coordinates (arc length along the member, angle around it less
  the member's torsion), from a corner-rich speckle atlas low-pass filtered
  to the member's pixel footprint (no aliasing), bilinearly;
* **shading**: Lambert with ambient and a soft specular term;
* **compositing**: all member fragments of a pixel are blended front to
  back (``over``) onto a textured, blurred static background, in an order
  fixed once from the nominal depth (the far plane and the cross members
  sit behind the near plane).

The pixels a member can touch are found once per video from the nominal
geometry plus a motion margin, so a frame costs one compiled pass over those
fragments (:mod:`trussnb.synth._render_kernels`). Sensor noise and 8-bit quantisation are applied by
:meth:`Renderer.render` (``noise_sigma``); the codec by :mod:`trussnb.io.video`.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from trussnb.synth._render_kernels import add_noise_quantise, composite_frame
from trussnb.synth.camera import Camera
from trussnb.synth.response import member_deflection
from trussnb.model.structure import Truss

__all__ = ["Renderer", "speckle_texture", "background_image"]

TEXEL = 1.5e-3        # texture sample spacing on the tube surface [m]
SPECKLE = 4.0e-3      # speckle correlation length [m]
N_AXIS_SAMPLES = 33   # axis samples per member for the deflected shape
PSF_SIGMA = 0.6       # optical blur (Gaussian point-spread function) [px]
N_NOISE_FRAMES = 4    # frames of standard-normal sensor noise drawn once


def speckle_texture(shape: tuple[int, int], rng: np.random.Generator, *,
                    texel: float = TEXEL, speckle: float = SPECKLE) -> np.ndarray:
    """Corner-rich albedo pattern in [0.12, 0.88]: blurred noise, hard-thresholded
    into blobs, then softened (periodic in the second axis, the angle).

    Parameters
    ----------
    shape : tuple of int
        (rows, columns) of texels.
    rng : numpy.random.Generator
        The noise's generator.
    texel, speckle : float, optional
        Texel size and speckle size [m].

    Returns
    -------
    ndarray, shape ``shape``, float32
        The albedo [1].
    """
    noise = rng.standard_normal(shape).astype(np.float32)
    sig = speckle / texel / 2
    k = int(4 * sig) | 1
    pad = k
    wrap = np.concatenate([noise[:, -pad:], noise, noise[:, :pad]], axis=1)
    blobs = cv2.GaussianBlur(wrap, (k, k), sig)[:, pad:-pad]
    tex = (blobs > 0).astype(np.float32)
    # a second, finer level makes corners inside the blobs
    fine = cv2.GaussianBlur(rng.standard_normal(shape).astype(np.float32), (0, 0), sig / 2)
    tex = 0.65 * tex + 0.35 * (fine > 0.3)
    return 0.12 + 0.76 * tex


def background_image(width: int, height: int, rng: np.random.Generator) -> np.ndarray:
    """A textured, blurred background (float32, grey levels 0–255).

    Large soft shapes (out-of-focus scenery) plus a finer texture, blurred
    by about 2 px of a 1920-wide image; a darker 'ground' toward the bottom.

    Parameters
    ----------
    width, height : int
        Its size [px].
    rng : numpy.random.Generator
        The noise's generator.

    Returns
    -------
    ndarray, shape (height, width), float32
        The background [grey levels].
    """
    k = width / 1920.0
    out = np.zeros((height, width), np.float32)
    for scale, amp in ((120, 40.0), (40, 22.0), (12, 12.0), (4, 6.0)):
        s = max(scale * k, 0.8)
        n = rng.standard_normal((height, width)).astype(np.float32)
        n = cv2.GaussianBlur(n, (0, 0), s)
        out += amp * n / (n.std() + 1e-9)
    rows = np.linspace(0.0, 1.0, height, dtype=np.float32)[:, None]
    out += 150.0 - 45.0 * rows
    return cv2.GaussianBlur(out, (0, 0), max(2.0 * k, 0.6))


@dataclass(eq=False)
class _Fragments:
    pix: np.ndarray      # flat pixel index, sorted by pixel then front-to-back
    member: np.ndarray   # member of each fragment
    ray: np.ndarray      # unit ray direction (n, 3)
    s0: np.ndarray       # nominal axis parameter of closest approach [0, 1]
    starts: np.ndarray   # first fragment of each covered pixel
    pixels: np.ndarray   # the covered pixels (flat index), one per segment


class Renderer:
    """Renders frames of one truss seen by one camera.

    Parameters
    ----------
    truss : Truss
        The (as-built) structure, undeformed.
    camera : Camera
        The true camera.
    seed : int
        Seeds the textures and the background (the scene is fixed per seed).
    max_motion : float
        Largest displacement of any point of a member during the video [m];
        it sizes the pixel lists (a bigger one is slower, never wrong).
    background : bool or float
        True: the textured background; False: uniform grey 128; a number:
        uniform at that grey level (tests of the tubes alone).
    """

    def __init__(self, truss: Truss, camera: Camera, *, seed: int = 0,
                 max_motion: float = 0.01, background: bool | float = True,
                 light: tuple[float, float, float] = (-0.35, -0.6, 0.75)):
        self.truss, self.camera, self.seed = truss, camera, seed
        self._noise_bank = None
        rng = np.random.default_rng(seed)
        self.radius = truss.section.outer_radius
        conn = truss.connectivity - 1
        self.xi, self.xj = truss.xyz[conn[:, 0]], truss.xyz[conn[:, 1]]
        self.conn = conn
        axis = self.xj - self.xi
        self.length = np.linalg.norm(axis, axis=1)
        self.e1 = axis / self.length[:, None]
        ref = np.where(np.abs(self.e1[:, 2:3]) > 0.99, [[1.0, 0, 0]], [[0, 0, 1.0]])
        e2 = np.cross(ref, self.e1)
        self.e2 = e2 / np.linalg.norm(e2, axis=1)[:, None]
        self.e3 = np.cross(self.e1, self.e2)
        self.light = np.asarray(light, float) / np.linalg.norm(light)
        self.center = camera.center
        self.optical_axis = camera.R[2]
        W, H = camera.width, camera.height
        if background is True:
            self.background = background_image(W, H, rng)
        else:
            level = 128.0 if background is False else float(background)
            self.background = np.full((H, W), level, np.float32)
        self._build_textures(rng)
        self._build_fragments(max_motion)

    # ----- set-up ------------------------------------------------------------
    def _build_textures(self, rng: np.random.Generator) -> None:
        n_ang = int(np.ceil(2 * np.pi * self.radius / TEXEL))
        self.tex_pad = int(np.ceil(self.radius / TEXEL)) + 3  # rows beyond each end
        rows = np.ceil(self.length / TEXEL).astype(int) + 2 * self.tex_pad + 1
        mid = (self.xi + self.xj) / 2
        depth = (mid - self.center) @ self.optical_axis
        footprint = depth / self.camera.focal  # m per pixel at the member
        parts = []
        for m, (r, fp) in enumerate(zip(rows, footprint)):
            tex = self._texture((r, n_ang), m, rng)
            sigma = PSF_SIGMA * fp / TEXEL  # the optics' blur, in texels
            if sigma > 0.3:
                pad = int(3 * sigma) + 1
                wrap = np.concatenate([tex[:, -pad:], tex, tex[:, :pad]], axis=1)
                tex = cv2.GaussianBlur(wrap, (0, 0), sigma, borderType=cv2.BORDER_REFLECT)
                tex = tex[:, pad:-pad]
            parts.append(np.concatenate([tex, tex[:, :1]], axis=1))  # wrap column
        self.tex_rows = rows
        self.tex_rows_f = (rows - 1.001).astype(np.float32)
        self.tex_offset = np.concatenate([[0], np.cumsum(rows)[:-1]])
        self.atlas = np.concatenate(parts, axis=0).astype(np.float32)
        self.n_ang = n_ang

    def _texture(self, shape: tuple[int, int], member: int, rng: np.random.Generator
                 ) -> np.ndarray:
        """The albedo of one member's surface (rows: arc length, columns: angle)."""
        return speckle_texture(shape, rng)

    def _outline(self, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image points (n, 2) along a member's axis from ``ends`` (2, 3) and their depths."""
        return self.camera.project(ends)

    def _rays(self, uv: np.ndarray) -> np.ndarray:
        """Unit rays (world) through the image positions ``uv`` (n, 2)."""
        return self.camera.rays(uv)

    def _build_fragments(self, max_motion: float) -> None:
        cam = self.camera
        W, H = cam.width, cam.height
        pix_list, mem_list = [], []
        for m in range(len(self.length)):
            ends = np.stack([self.xi[m] - self.e1[m] * self.radius,
                             self.xj[m] + self.e1[m] * self.radius])
            uv, w = self._outline(ends)
            if np.any(w <= 0):
                continue
            reach = self.radius + max_motion
            half = reach * cam.focal / w.min() + 2.0
            lo = np.floor(uv.min(0) - half).astype(int)
            hi = np.ceil(uv.max(0) + half).astype(int)
            lo = np.maximum(lo, 0)
            hi = np.minimum(hi, [W - 1, H - 1])
            if np.any(hi < lo):
                continue
            mask = np.zeros((hi[1] - lo[1] + 1, hi[0] - lo[0] + 1), np.uint8)
            p = np.round((uv - lo) * 16).astype(int)
            if len(p) == 2:
                cv2.line(mask, tuple(p[0]), tuple(p[1]), 1, int(2 * np.ceil(half)) + 1,
                         lineType=cv2.LINE_8, shift=4)
            else:
                cv2.polylines(mask, [p.reshape(-1, 1, 2).astype(np.int32)], False, 1,
                              int(2 * np.ceil(half)) + 1, lineType=cv2.LINE_8, shift=4)
            rr, cc = np.nonzero(mask)
            pix_list.append((rr + lo[1]) * W + (cc + lo[0]))
            mem_list.append(np.full(len(rr), m))
        pix = np.concatenate(pix_list)
        mem = np.concatenate(mem_list)
        uv = np.stack([pix % W, pix // W], -1).astype(float)
        ray = self._rays(uv)
        s0, lam, dist = self._closest(ray, mem, self.xi[mem], self.e1[mem], self.length[mem])
        keep = dist < (self.radius + max_motion + 2.0 * lam / cam.focal)
        pix, mem, ray, s0, lam = pix[keep], mem[keep], ray[keep], s0[keep], lam[keep]
        order = np.lexsort((lam, pix))
        pix, mem, ray, s0 = pix[order], mem[order], ray[order], s0[order]
        starts = np.flatnonzero(np.r_[True, pix[1:] != pix[:-1]])
        fr = _Fragments(pix, mem, ray, s0, starts, pix[starts])
        n = N_AXIS_SAMPLES - 1
        x = s0 * n
        fr.k = np.minimum(x.astype(np.int32), n - 1)
        fr.f = (x - fr.k).astype(np.float32)
        fr.member = fr.member.astype(np.int32)
        fr.rx, fr.ry, fr.rz = (ray[:, i].astype(np.float32) for i in range(3))
        depth = np.linalg.norm(self.xi[mem] + s0[:, None] * (self.xj - self.xi)[mem]
                               - self.center, axis=1)
        fr.inv_footprint = (cam.focal / (depth * (ray @ self.optical_axis))).astype(np.float32)
        fr.e2 = self.e2[mem].astype(np.float32)
        fr.e3 = self.e3[mem].astype(np.float32)
        fr.len_texels = (self.length[mem] / TEXEL).astype(np.float32)
        fr.len_m = self.length[mem].astype(np.float32)
        self.frags = fr

    def _closest(self, ray, mem, a, t, length):
        """Closest approach of rays (from the centre) to axis lines a + μ t."""
        w0 = self.center - a
        b = np.einsum("ij,ij->i", ray, t)
        dd = np.einsum("ij,ij->i", ray, w0)
        e = np.einsum("ij,ij->i", t, w0)
        den = np.maximum(1.0 - b * b, 1e-12)
        lam = (b * e - dd) / den
        mu = (e - b * dd) / den
        diff = w0 + lam[:, None] * ray - mu[:, None] * t
        s = np.clip(mu / length, 0.0, 1.0)
        return s, lam, np.linalg.norm(diff, axis=1)

    # ----- per frame ---------------------------------------------------------
    def _axis_samples(self, u: np.ndarray | None, rot: np.ndarray | None):
        """Deflected axis at N_AXIS_SAMPLES points per member, and torsion.

        The FE's beam shape functions (:func:`trussnb.synth.response.member_deflection`):
        cubic Hermite for the transverse displacement, linear for the axial
        displacement and the torsion angle.
        """
        s = np.linspace(0.0, 1.0, N_AXIS_SAMPLES)
        if u is None:
            base = self.xi[:, None, :] + s[None, :, None] * (self.xj - self.xi)[:, None, :]
            return base, np.zeros((len(self.length), N_AXIS_SAMPLES))
        rot = np.zeros_like(u) if rot is None else rot
        i, j = self.conn[:, 0], self.conn[:, 1]
        return member_deflection(self.xi, self.xj, u[i], rot[i], u[j], rot[j], s)

    def render_float(self, u: np.ndarray | None = None, rot: np.ndarray | None = None
                     ) -> np.ndarray:
        """Noise-free frame, float32 grey levels (H, W).

        Parameters
        ----------
        u, rot : ndarrays of shape (n_nodes, 3), optional
            Node translations [m] and rotations [rad] (None: undeformed).

        Returns
        -------
        ndarray, shape (H, W), float32
            The tubes composited over the background [grey levels].
        """
        fr = self.frags
        P, twist = self._axis_samples(u, rot)
        P = np.ascontiguousarray(P - self.center, dtype=np.float32)  # relative to the centre
        img = self.background.copy().ravel()
        composite_frame(img, fr.pixels, fr.starts, fr.member, fr.k, fr.f, fr.s0, fr.rx,
                        fr.ry, fr.rz, fr.inv_footprint, fr.e2, fr.e3, fr.len_texels, fr.len_m,
                        P, np.ascontiguousarray(twist, dtype=np.float32), self.atlas.ravel(),
                        self.tex_offset, self.tex_rows_f, self.n_ang, self.tex_pad,
                        self.radius, self.light, PSF_SIGMA)
        return img.reshape(self.background.shape)

    def render(self, u: np.ndarray | None = None, rot: np.ndarray | None = None, *,
               noise_sigma: float = 0.0, rng: np.random.Generator | None = None
               ) -> np.ndarray:
        """A frame as uint8 (H, W): the float frame plus Gaussian sensor noise.

        The noise is drawn from a bank of standard-normal frames made once
        (seeded by the renderer's seed), picked and rolled by ``rng`` for
        every frame: spatially white, independent from frame to frame in
        every statistic that matters here, and cheap.

        Parameters
        ----------
        u, rot : ndarrays of shape (n_nodes, 3), optional
            Node translations [m] and rotations [rad] (None: undeformed).
        noise_sigma : float, optional
            Noise std [grey levels] (0: quantised only).
        rng : numpy.random.Generator, optional
            Picks and rolls the bank's frame (default: a fresh one).

        Returns
        -------
        ndarray of uint8, shape (H, W)
            The frame, rounded and clipped to 0 … 255.
        """
        img = self.render_float(u, rot)
        out = np.empty(img.shape, np.uint8)
        if noise_sigma > 0:
            rng = rng if rng is not None else np.random.default_rng()
            H, W = img.shape
            b, dy, dx = int(rng.integers(len(self.noise_bank))), int(rng.integers(H)), \
                int(rng.integers(W))
            add_noise_quantise(img, self.noise_bank, b, dy, dx, float(noise_sigma), out)
        else:
            add_noise_quantise(img, self.noise_bank[:1, :1, :1], 0, 0, 0, 0.0, out)
        return out

    @property
    def noise_bank(self) -> np.ndarray:
        if self._noise_bank is None:
            H, W = self.background.shape
            self._noise_bank = np.random.default_rng([self.seed, 11]).standard_normal(
                (N_NOISE_FRAMES, H, W), dtype=np.float32)
        return self._noise_bank
