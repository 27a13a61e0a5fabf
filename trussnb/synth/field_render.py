"""The field world's camera: the PBGM renderer with the effects of a real site.

:class:`SiteRenderer` is :class:`trussnb.synth.render.Renderer` (same tubes,
same anti-aliased coverage, shading and compositing) seen by a camera that
a real bridge site has:

* **ego-motion** — the camera's rotation ω(t) about its optical centre
  (:func:`trussnb.synth.site.ego_rotation`). Rendered exactly: with the
  camera rotated by ΔR = exp([ω]×) the scene point X is seen where the fixed
  camera sees C + Rᵀ ΔR R (X − C), so the deflected axis samples are rotated
  by Rᵀ ΔR R about the centre, and the background (at any depth, for a
  rotation about the centre) is resampled through K ΔRᵀ K⁻¹;
* **lens distortion** (Brown–Conrady, OpenCV's k1, k2, p1, p2, k3) — every
  output pixel's ray passes through its *undistorted* position, so the
  distortion is exact per pixel (no image warp), and members are outlined by
  distorted polylines when their pixels are listed;
* **rolling shutter** — row v is exposed at t + readout · v / H; the frame is
  rendered in ``rs_bands`` bands of rows, each at its centre row's instant
  (the approximation's error is measured by :func:`band_error_px`);
* **exposure** (motion blur) — the mean of ``exposure_samples`` renders at
  instants spread evenly over the exposure time;
* **illumination** — a gain g(t) on the whole image (cloud passes, auto-
  exposure steps: :func:`trussnb.synth.site.illumination_gain`);
* **sensor noise** — shot, read and fixed-pattern noise
  (:class:`trussnb.synth.site.SensorNoise`) or the paper world's Gaussian;
* **surfaces and background** — painted steel
  (:func:`trussnb.synth.site.painted_steel_texture`) and a site with static
  objects (:func:`trussnb.synth.site.site_background`).

The motion of the structure is given as a function of time
(:class:`SampledMotion`, interpolating the truth recorded at the integration
rate), so that every band and exposure sample is drawn at its own instant.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from trussnb.model.structure import Truss
from trussnb.synth import site
from trussnb.synth._render_kernels import (add_noise_quantise, chain_axis, composite_segments,
                                          sample_background)
from trussnb.synth.camera import Camera
from trussnb.synth.render import N_AXIS_SAMPLES, PSF_SIGMA, Renderer

__all__ = ["SampledMotion", "SiteEffects", "SiteRenderer", "distort_pixels",
           "undistort_pixels", "rotation_matrix", "band_error_px"]


def rotation_matrix(omega: np.ndarray) -> np.ndarray:
    """ΔR = exp([ω]×) of rotation vectors ``omega`` (…, 3) [rad] (Rodrigues).

    Parameters
    ----------
    omega : array_like, shape (..., 3)
        Rotation vectors [rad].

    Returns
    -------
    ndarray, shape (..., 3, 3)
        The rotation matrices.
    """
    w = np.asarray(omega, float)
    th = np.linalg.norm(w, axis=-1)[..., None, None]
    K = np.zeros(w.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    safe = np.where(th > 1e-12, th, 1.0)
    a = np.where(th > 1e-12, np.sin(safe) / safe, 1.0)
    b = np.where(th > 1e-12, (1 - np.cos(safe)) / safe**2, 0.5)
    return np.eye(3) + a * K + b * (K @ K)


def _normalised(uv: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    uv = np.asarray(uv, float)
    return (uv[..., 0] - K[0, 2]) / K[0, 0], (uv[..., 1] - K[1, 2]) / K[1, 1]


def distort_pixels(uv: np.ndarray, K: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Undistorted pixel positions (…, 2) to where the lens puts them (Brown–Conrady,
    :func:`trussnb.synth.site.distort_normalised` about the principal point of ``K``).

    Parameters
    ----------
    uv : ndarray, shape (..., 2)
        Undistorted pixel positions [px].
    K : ndarray, shape (3, 3)
        The camera matrix.
    k : array_like
        (k1, k2, p1, p2[, k3]).

    Returns
    -------
    ndarray, shape (..., 2)
        The distorted positions [px].
    """
    xd, yd = site.distort_normalised(*_normalised(uv, K), k)
    return np.stack([xd * K[0, 0] + K[0, 2], yd * K[1, 1] + K[1, 2]], -1)


def undistort_pixels(uv: np.ndarray, K: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Inverse of :func:`distort_pixels` (:func:`trussnb.synth.site.undistort_normalised`).

    Parameters
    ----------
    uv : ndarray, shape (..., 2)
        Distorted pixel positions [px].
    K : ndarray, shape (3, 3)
        The camera matrix.
    k : array_like
        (k1, k2, p1, p2[, k3]).

    Returns
    -------
    ndarray, shape (..., 2)
        The undistorted positions [px].
    """
    x, y = site.undistort_normalised(*_normalised(uv, K), k)
    return np.stack([x * K[0, 0] + K[0, 2], y * K[1, 1] + K[1, 2]], -1)


@dataclass
class SampledMotion:
    """The structure's motion recorded at a uniform rate, read at any instant.

    Cubic (4-point Lagrange) interpolation between the records: the truth is
    integrated at ``rate`` (8 × the frame rate), far above its content, so the
    interpolation error is far below the rendering's (measured in the tests).

    Parameters
    ----------
    rate : float
        Record rate [Hz]; sample i is at t = i / rate.
    displacement, rotation : ndarray of shape (n, n_nodes, 3)
        Node translations [m] and rotation vectors [rad].
    chain : ndarray of shape (n, n_members, n_stations, 6), optional
        Translations and rotations of the stations along each member (their
        first and last are the member's ends), for members with internal
        nodes (the OpenSeesPy truth).
    """

    rate: float
    displacement: np.ndarray
    rotation: np.ndarray
    chain: np.ndarray | None = None

    @property
    def duration(self) -> float:
        return (len(self.displacement) - 1) / self.rate

    def _weights(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.displacement)
        x = float(t) * self.rate
        i = int(np.clip(np.floor(x), 1, n - 3))
        f = x - i
        idx = np.arange(i - 1, i + 3)
        w = np.array([-f * (f - 1) * (f - 2) / 6, (f + 1) * (f - 1) * (f - 2) / 2,
                      -(f + 1) * f * (f - 2) / 2, (f + 1) * f * (f - 1) / 6])
        return idx, w

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(u, rot, chain) at instant ``t`` [s] (chain None if there is none).

        Parameters
        ----------
        t : float
            The instant [s] (4-point Lagrange interpolation of the records).

        Returns
        -------
        u, rot : ndarray, shape (n_nodes, 3)
            Node translations [m] and rotation vectors [rad].
        chain : ndarray, shape (n_members, n_stations, 6) or None
            The members' stations, if recorded.
        """
        idx, w = self._weights(t)
        mix = lambda a: np.tensordot(w, a[idx].astype(np.float64), axes=1)  # noqa: E731
        return (mix(self.displacement), mix(self.rotation),
                None if self.chain is None else mix(self.chain))


@dataclass(frozen=True)
class SiteEffects:
    """The switchable camera effects of a site (``site.*`` parameters).

    Each field is one effect; its default is off (the paper world's camera).
    """

    ego: Callable[[np.ndarray], np.ndarray] | None = None  #: times → rotation vectors (n, 3)
    distortion: tuple[float, ...] | None = None            #: (k1, k2, p1, p2, k3)
    readout_s: float = 0.0
    rs_bands: int = 1
    exposure_s: float = 0.0
    exposure_samples: int = 1
    gain: Callable[[np.ndarray], np.ndarray] | None = None  #: times → illumination gain
    noise: object | None = None          #: a SensorNoise (apply(img, rng) → uint8) or None

    def instants(self, t: float, rows: tuple[int, int], height: int) -> np.ndarray:
        """The sub-frame instants [s] of the band of ``rows`` of a frame captured at ``t``.

        Parameters
        ----------
        t : float
            The frame's capture instant (its first row) [s].
        rows : tuple of int
            The band's first row and the row after its last.
        height : int
            The image's height [px].

        Returns
        -------
        ndarray, shape (exposure_samples,) or (1,)
            The band centre's row delay plus instants spread evenly over the
            exposure (one, mid-exposure, without one).
        """
        centre = 0.5 * (rows[0] + rows[1] - 1)
        tb = t + self.readout_s * centre / height
        n = self.exposure_samples if self.exposure_s > 0 else 1
        return tb + self.exposure_s * ((np.arange(n) + 0.5) / n - 0.5)


class SiteRenderer(Renderer):
    """A :class:`~trussnb.synth.render.Renderer` with the camera effects of a site.

    Parameters
    ----------
    truss, camera, seed, max_motion
        As for :class:`~trussnb.synth.render.Renderer`; ``max_motion`` must
        include the image-space reach of the ego-motion (see
        :func:`trussnb.synth.pbgm.field_renderer`).
    effects : SiteEffects
    background : ndarray of shape (s H, s W), optional
        The static scene behind the truss in *undistorted* pixel coordinates,
        at ``background_scale`` s times the frame's size (default: the paper
        world's blurred scenery, s = 1).
    texture : callable, optional
        ``texture(shape, member, rng) → albedo`` (default: speckle).
    stations : ndarray of shape (n_members, n_stations, 3), optional
        Undeformed positions of the stations of :attr:`SampledMotion.chain`
        (an imperfect member is not straight); default evenly along the axis.
    static_points : ndarray of shape (n, 2), optional
        Corners of the static scene in ``background``'s own pixels (as
        :func:`trussnb.synth.site.site_background` returns them), for
        :meth:`static_image_points`.
    """

    def __init__(self, truss: Truss, camera: Camera, *, seed: int = 0,
                 max_motion: float = 0.01, effects: SiteEffects = SiteEffects(),
                 background: np.ndarray | None = None, background_scale: int = 1,
                 texture=None, stations: np.ndarray | None = None,
                 static_points: np.ndarray | None = None):
        self.effects = effects
        # background pixel centres x_s = s (x + 0.5) − 0.5 (see sample_background)
        self.static_points = (None if static_points is None else
                              (np.asarray(static_points, float) + 0.5) / int(background_scale)
                              - 0.5)
        self._k = None if effects.distortion is None else np.asarray(effects.distortion, float)
        self._texture_fn = texture
        super().__init__(truss, camera, seed=seed, max_motion=max_motion,
                         background=True if background is None else 0.0)
        if background is not None:
            self.background = np.asarray(background, np.float32)
        self.stations = stations
        W, H = camera.width, camera.height
        gu, gv = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
        grid = np.stack([gu, gv], -1)
        und = grid if self._k is None else undistort_pixels(grid, camera.K, self._k)
        self.background_scale = int(background_scale)
        #: (H, W, 2) undistorted coordinates; sampled in a background of background_scale
        #: × the frame's size (a smoother image: its interpolation error is far smaller)
        self._undist = und.astype(np.float32)
        self._resample_scale = self.background_scale
        self._resample = self._k is not None or effects.ego is not None
        self._bg_static = (self._sample_background(None, 0, H)
                           if self._k is not None or self.background_scale != 1 else None)

    # ----- hooks of the base renderer ----------------------------------------
    def _texture(self, shape, member, rng):
        if self._texture_fn is None:
            return super()._texture(shape, member, rng)
        return self._texture_fn(shape, member, rng)

    def _outline(self, ends):
        if self._k is None:
            return self.camera.project(ends)
        s = np.linspace(0.0, 1.0, 17)[:, None]
        pts = ends[0] + s * (ends[1] - ends[0])
        uv, w = self.camera.project(pts)
        return distort_pixels(uv, self.camera.K, self._k), w

    def _rays(self, uv):
        if self._k is None:
            return self.camera.rays(uv)
        return self.camera.rays(undistort_pixels(uv, self.camera.K, self._k))

    # ----- per frame -----------------------------------------------------------
    def _sample_background(self, omega: np.ndarray | None, r0: int, r1: int) -> np.ndarray:
        """The background seen by rows r0…r1−1 with the camera rotated by ``omega``:
        sampled bilinearly (exact for a linear image) at float64 positions
        (:func:`trussnb.synth._render_kernels.sample_background`)."""
        K = self.camera.K
        Hm = np.eye(3) if omega is None else K @ rotation_matrix(omega).T @ np.linalg.inv(K)
        out = np.empty((r1 - r0) * self.camera.width, np.float32)
        sample_background(self.background, float(self._resample_scale), self._undist, Hm,
                          r0, r1, out)
        return out.reshape(r1 - r0, self.camera.width)

    def _axis(self, u, rot, chain, omega):
        """Deflected axis samples relative to the centre, rotated by the ego-motion."""
        if chain is None:
            P, twist = self._axis_samples(u, rot)
        else:
            P, twist = self._chain_samples(chain, u, rot)
        P = P - self.center
        if omega is not None:
            R = self.camera.R
            M = R.T @ rotation_matrix(omega) @ R
            P = P @ M.T
        return (np.ascontiguousarray(P, dtype=np.float32),
                np.ascontiguousarray(twist, dtype=np.float32))

    def _chain_setup(self, n_st: int) -> None:
        """Which piece of each member's station chain every axis sample lies on.

        The chain is extended by the member's two joints (a station next to a
        joint may sit at the inner end of a rigid end zone); a sample at
        fraction s of the member's length lies on the piece whose stations'
        arc-length fractions bracket s.
        """
        if self.stations is None:
            f = np.linspace(0.0, 1.0, n_st)[None, :, None]
            self.stations = self.xi[:, None] + f * (self.xj - self.xi)[:, None]
        ext = np.concatenate([self.xi[:, None], self.stations, self.xj[:, None]], axis=1)
        cum = np.concatenate([np.zeros((len(ext), 1)),
                              np.cumsum(np.linalg.norm(np.diff(ext, axis=1), axis=2), axis=1)],
                             axis=1)
        frac = cum / cum[:, -1:]
        s = np.linspace(0.0, 1.0, N_AXIS_SAMPLES)
        n_piece = ext.shape[1] - 1
        e = np.stack([np.clip(np.searchsorted(fr, s, side="right") - 1, 0, n_piece - 1)
                      for fr in frac])
        rows = np.arange(len(ext))[:, None]
        width = np.maximum(frac[rows, e + 1] - frac[rows, e], 1e-12)
        self._chain = (np.ascontiguousarray(ext), np.ascontiguousarray(e),
                       np.ascontiguousarray((s[None] - frac[rows, e]) / width))

    def _chain_samples(self, chain: np.ndarray, u: np.ndarray, rot: np.ndarray):
        """Axis samples through the stations of each member: cubic Hermite (the frame
        elements' shape functions) on each piece between consecutive stations,
        the member's joints (``u``, ``rot``) at its two ends."""
        if getattr(self, "_chain", None) is None:
            self._chain_setup(chain.shape[1])
        ext, e, loc = self._chain
        i, j = self.conn[:, 0], self.conn[:, 1]
        dof = np.concatenate([np.c_[u[i], rot[i]][:, None], chain,
                              np.c_[u[j], rot[j]][:, None]], axis=1)
        P = np.empty(e.shape + (3,))
        twist = np.empty(e.shape)
        chain_axis(ext, e, loc, np.ascontiguousarray(dof, dtype=np.float64), P, twist)
        return P, twist

    def image_points(self, X: np.ndarray, t: float) -> np.ndarray:
        """Where world points ``X`` (n, 3) appear in the frame at instant ``t`` [s]:
        the camera rotated by its ego-motion, then the lens (the rolling shutter's
        row delay is left out).

        Parameters
        ----------
        X : ndarray, shape (n, 3)
            World points [m].
        t : float
            The instant [s].

        Returns
        -------
        ndarray, shape (n, 2)
            Their (distorted) pixel positions [px].
        """
        X = np.asarray(X, float)
        if self.effects.ego is not None:
            om = np.asarray(self.effects.ego(np.array([t])), float)[0]
            R = self.camera.R
            X = self.center + (X - self.center) @ (R.T @ rotation_matrix(om) @ R).T
        uv, _ = self.camera.project(X)
        return uv if self._k is None else distort_pixels(uv, self.camera.K, self._k)

    def static_image_points(self, t: float, points: np.ndarray | None = None) -> np.ndarray:
        """Where the static scene's points appear in the frame at instant ``t`` [s].

        The background is a far plane (the camera's rotation moves it, the
        structure's motion does not): a point at undistorted position b seen
        with the camera rotated by ω appears at K R(ω) K⁻¹ b, then through the
        lens — the inverse of the mapping the background is sampled through.

        Parameters
        ----------
        t : float
            The instant [s].
        points : ndarray, shape (n, 2), optional
            Undistorted frame pixels of the unrotated view [px]; default
            :attr:`static_points`.

        Returns
        -------
        ndarray, shape (n, 2)
            Their pixel positions in the frame [px].

        Raises
        ------
        ValueError
            No ``points`` and the renderer has no static points.
        """
        b = self.static_points if points is None else np.asarray(points, float)
        if b is None:
            raise ValueError("this renderer has no static points (a site background)")
        K = self.camera.K
        Hm = np.eye(3)
        if self.effects.ego is not None:
            om = np.asarray(self.effects.ego(np.array([t])), float)[0]
            Hm = K @ rotation_matrix(om) @ np.linalg.inv(K)
        q = np.c_[b, np.ones(len(b))] @ Hm.T
        uv = q[:, :2] / q[:, 2:]
        return uv if self._k is None else distort_pixels(uv, K, self._k)

    def render_at(self, t: float, motion: SampledMotion, *, noise_sigma: float = 0.0,
                  rng: np.random.Generator | None = None) -> np.ndarray:
        """The uint8 frame (H, W) captured at instant ``t`` [s] (its first row's).

        Parameters
        ----------
        t : float
            The capture instant [s].
        motion : SampledMotion
            The structure's motion.
        noise_sigma : float, optional
            White noise std [grey levels], when the effects have no sensor model
            (0: quantised only).
        rng : numpy.random.Generator, optional
            The noise's generator (default: a fresh one).

        Returns
        -------
        ndarray of uint8, shape (H, W)
            The frame: :meth:`render_float_at` with the sensor's noise, quantised.
        """
        img = self.render_float_at(t, motion)
        fx = self.effects
        if fx.noise is not None:
            return fx.noise.apply(img, rng if rng is not None else np.random.default_rng())
        out = np.empty(img.shape, np.uint8)
        if noise_sigma > 0:
            rng = rng if rng is not None else np.random.default_rng()
            H, W = img.shape
            b, dy, dx = (int(rng.integers(len(self.noise_bank))), int(rng.integers(H)),
                         int(rng.integers(W)))
            add_noise_quantise(img, self.noise_bank, b, dy, dx, float(noise_sigma), out)
        else:
            add_noise_quantise(img, self.noise_bank[:1, :1, :1], 0, 0, 0, 0.0, out)
        return out

    def bands(self) -> list[tuple[int, int]]:
        """The row bands of the rolling shutter (one band: a global shutter).

        Returns
        -------
        list of tuple of int
            (first row, row after the last) of each band, top to bottom.
        """
        H = self.camera.height
        n = max(1, int(self.effects.rs_bands)) if self.effects.readout_s > 0 else 1
        edges = np.round(np.linspace(0, H, min(n, H) + 1)).astype(int)
        return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]

    def render_float_at(self, t: float, motion: SampledMotion) -> np.ndarray:
        """Noise-free float32 frame (H, W) captured at ``t``, every effect but the noise.

        Parameters
        ----------
        t : float
            The capture instant [s].
        motion : SampledMotion
            The structure's motion.

        Returns
        -------
        ndarray, shape (H, W), float32
            Each row band averaged over its exposure's instants, times the
            exposure's gain [grey levels].
        """
        fx = self.effects
        fr = self.frags
        W, H = self.camera.width, self.camera.height
        buf = np.empty(H * W, np.float32)
        out = np.zeros((H, W), np.float32)
        for r0, r1 in self.bands():
            g0, g1 = np.searchsorted(fr.pixels, [r0 * W, r1 * W])
            times = fx.instants(t, (r0, r1), H)
            omegas = fx.ego(times) if fx.ego is not None else [None] * len(times)
            # the static scene once per band, at its mean instant: the camera turns by
            # < 1e-5 rad within an exposure, < 0.01 px (the structure is drawn per sample)
            if fx.ego is not None:
                bg = self._sample_background(np.mean(omegas, axis=0), r0, r1)
            elif self._bg_static is not None:
                bg = self._bg_static[r0:r1]
            else:
                bg = self.background[r0:r1]
            for ts, om in zip(times, omegas):
                buf[r0 * W:r1 * W] = bg.ravel()
                u, rot, chain = motion.at(ts)
                P, twist = self._axis(u, rot, chain, om)
                composite_segments(buf, g0, g1, fr.pixels, fr.starts, fr.member, fr.k, fr.f,
                                   fr.s0, fr.rx, fr.ry, fr.rz, fr.inv_footprint, fr.e2, fr.e3,
                                   fr.len_texels, fr.len_m, P, twist, self.atlas.ravel(),
                                   self.tex_offset, self.tex_rows_f, self.n_ang, self.tex_pad,
                                   self.radius, self.light, PSF_SIGMA)
                out[r0:r1] += buf[r0 * W:r1 * W].reshape(r1 - r0, W)
            out[r0:r1] /= len(times)
            if fx.gain is not None:
                out[r0:r1] *= np.float32(np.mean(fx.gain(times)))
        return out


def band_error_px(camera: Camera, motion: SampledMotion, points: np.ndarray,
                  node_index: np.ndarray, *, readout_s: float, bands: int,
                  frames: np.ndarray) -> float:
    """Largest image-position error [px] of the rolling shutter's band approximation.

    For each frame instant, each point (its node's motion) is projected at the
    instant of its own image row (the exact rolling shutter) and at the instant
    of its band's centre row; the largest distance over points and frames is
    returned. ``points`` (n, 3) are the undeformed positions of the nodes
    ``node_index`` (0-based) of ``motion``.

    Parameters
    ----------
    camera : Camera
        The camera.
    motion : SampledMotion
        The structure's motion.
    points : ndarray, shape (n, 3)
        Undeformed positions [m].
    node_index : ndarray of int, shape (n,)
        Their nodes in ``motion`` (0-based).
    readout_s : float
        The rolling shutter's readout time [s].
    bands : int
        The number of row bands.
    frames : ndarray
        The frame instants [s].

    Returns
    -------
    float
        The largest error [px].
    """
    H = camera.height
    edges = np.round(np.linspace(0, H, min(bands, H) + 1)).astype(int)
    worst = 0.0
    for t in frames:
        u0, _, _ = motion.at(t)
        uv, _ = camera.project(points + u0[node_index])
        row = np.clip(uv[:, 1], 0, H - 1)
        b = np.clip(np.searchsorted(edges, row, side="right") - 1, 0, len(edges) - 2)
        centre = 0.5 * (edges[b] + edges[b + 1] - 1)
        for i in range(len(points)):
            ue, _, _ = motion.at(t + readout_s * row[i] / H)
            ub, _, _ = motion.at(t + readout_s * centre[i] / H)
            pe, _ = camera.project(points[i] + ue[node_index[i]])
            pb, _ = camera.project(points[i] + ub[node_index[i]])
            worst = max(worst, float(np.linalg.norm(pe - pb)))
    return worst
