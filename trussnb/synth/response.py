"""Ambient response of the PBGM by modal superposition (SPEC §2): the ground truth.

Seeded, zero-mean random nodal forces act on every node in two independent
sets: a vertical one (z forces, near and far planes correlated, with a small
longitudinal x share) and a lateral one (y forces). Each is white noise through a Butterworth low-pass at
``excitation.band_hz`` (below the video's 60 Hz Nyquist frequency), sampled at
the integration rate ``video.fps · excitation.substeps``. All modes up to
``excitation.max_mode_hz`` are superposed; each mass-normalised modal
equation

    q̈ + 2 ζ ω q̇ + ω² q = φᵀ F(t)

is integrated exactly for a force that is linear between integration steps
(first-order hold), from rest, and a warm-up is discarded so the record is
stationary. The vertical and lateral force amplitudes are then solved for so
that the RMS vertical displacement at mid-span (near bottom node, s = 7) is
``excitation.rms_vertical_m`` and the RMS lateral displacement of the near top
chord at mid-span is ``excitation.lateral_ratio`` times that.

:func:`member_deflection` bends members between nodes with the Euler–Bernoulli
(cubic Hermite) shape functions of the FE's frame elements, for the renderer.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.signal as sg
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.synth.world import CaseModel
from trussnb.model.structure import node_number

__all__ = ["modal_damping", "modal_filters", "integrate_modal", "ambient_response",
           "member_deflection", "MIDSPAN_NODE", "TOP_MIDSPAN_NODE"]

MIDSPAN_NODE = node_number("bottom", "near", 7)    #: vertical RMS target node
TOP_MIDSPAN_NODE = node_number("top", "near", 7)   #: lateral RMS target node
LONGITUDINAL_SHARE = 0.2   #: x force std / z force std, within the vertical set
PLANE_CORRELATION = 0.8    #: near–far correlation of the vertical nodal forces
FILTER_ORDER = 8           #: Butterworth order of the force band limit
_STREAM = 2                #: spawn key of this module's random streams (SPEC §2)
_CHUNK = 1 << 14           #: integration steps per block (bounds the memory)


def modal_damping(n_modes: int, params, rng: np.random.Generator) -> np.ndarray:
    """Modal damping ratios, uniform in [damping_min, damping_max] (SPEC §2: 1–2 %).

    Parameters
    ----------
    n_modes : int
    params : Params
        Uses ``excitation.damping_min`` and ``excitation.damping_max``.
    rng : numpy.random.Generator
        Mode r gets the r-th draw, whatever ``n_modes`` is.

    Returns
    -------
    ndarray of shape (n_modes,)
    """
    return rng.uniform(params["excitation.damping_min"], params["excitation.damping_max"],
                       n_modes)


def modal_filters(omega, zeta, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact first-order-hold discretisation of q̈ + 2ζωq̇ + ω²q = p, per mode.

    The state [q, q̇ dt] is advanced over one step by the matrix exponential
    of the system augmented with a linear input (time in steps, so every
    block is of order one and the small input terms keep full precision):
    x_{k+1} = Φ x_k + Γ₀ p_k + Γ₁ p_{k+1}. Its transfer function from p to q
    is b(z⁻¹) / a(z⁻¹).

    Parameters
    ----------
    omega, zeta : array_like of shape (n,)
        Circular frequencies [rad/s] and damping ratios [1].
    dt : float
        Step [s].

    Returns
    -------
    b, a : ndarrays of shape (n, 3)
        Coefficients for :func:`scipy.signal.lfilter`: from a zero filter
        state, q_k is exact for p(t) linear between the samples p_k = p(k dt)
        and zero up to t = −dt.
    """
    w, z = np.broadcast_arrays(np.atleast_1d(np.asarray(omega, float)) * dt,
                               np.atleast_1d(np.asarray(zeta, float)))
    M = np.zeros((len(w), 4, 4))
    M[:, 0, 1] = 1.0
    M[:, 1, 0], M[:, 1, 1] = -w * w, -2.0 * z * w
    M[:, 1, 2] = M[:, 2, 3] = 1.0
    E = scipy.linalg.expm(M)
    P12, P22 = E[:, 0, 1], E[:, 1, 1]
    g1 = E[:, :2, 3]                       # Γ₁ (weight of p_{k+1})
    g0 = E[:, :2, 2] - g1                  # Γ₀ (weight of p_k)
    b = np.stack([g1[:, 0], g0[:, 0] - P22 * g1[:, 0] + P12 * g1[:, 1],
                  P12 * g0[:, 1] - P22 * g0[:, 0]], axis=1) * dt**2
    decay = np.exp(-z * w)
    a = np.stack([np.ones_like(w), -2.0 * decay * np.cos(w * np.sqrt(1.0 - z * z)),
                  decay**2], axis=1)
    return b, a


def integrate_modal(omega, zeta, p: np.ndarray, dt: float) -> np.ndarray:
    """Modal coordinates q (n_steps, n) from rest under modal forces p (n_steps, n).

    Exact for p linear between steps (see :func:`modal_filters`). A 1-D ``p``
    is one mode.

    Parameters
    ----------
    omega, zeta : array_like, shape (n,)
        Natural circular frequencies [rad/s] and damping ratios [1].
    p : ndarray, shape (n_steps, n) or (n_steps,)
        Modal forces (per unit modal mass) at each step.
    dt : float
        Time step [s].

    Returns
    -------
    ndarray, shape of ``p``
        The modal coordinates.
    """
    p = np.asarray(p, float)
    one = p.ndim == 1
    p = p[:, None] if one else p
    b, a = modal_filters(omega, zeta, dt)
    q = np.stack([sg.lfilter(b[r], a[r], p[:, r]) for r in range(p.shape[1])], axis=1)
    return q[:, 0] if one else q


def _modes_in_band(case_model: CaseModel, max_hz: float, n_start: int) -> xr.Dataset:
    """Modal analysis grown until it covers every mode below ``max_hz``."""
    n_free = int((~case_model.model.fixed).sum())
    n = n_start
    while True:
        modes = case_model.modes(n)
        if modes.frequency.values[-1] > max_hz or n >= n_free:
            return modes.isel(mode=modes.frequency.values < max_hz)
        n = min(2 * n, n_free)


def _force_projections(shapes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Maps from unit nodal white noise to the modal forces of the two force sets.

    Vertical set: z forces whose near and far values at the same chord and
    station are correlated by :data:`PLANE_CORRELATION` (a deck load; fully
    independent planes would drive the torsion modes so hard that the
    lateral target could hardly be met), plus independent x forces of std
    :data:`LONGITUDINAL_SHARE`. Lateral set: independent y forces.

    Returns
    -------
    proj_v : ndarray of shape (2 n_nodes, n_modes)
        From the x then z noise of every node.
    proj_l : ndarray of shape (n_nodes, n_modes)
        From the y noise.
    """
    n_nodes = shapes.shape[1]
    c = PLANE_CORRELATION
    mix = np.eye(n_nodes) * (np.sqrt(1 + c) + np.sqrt(1 - c)) / 2
    for chord, stations in (("bottom", range(15)), ("top", range(1, 14))):
        for s in stations:
            i, j = node_number(chord, "near", s) - 1, node_number(chord, "far", s) - 1
            mix[i, j] = mix[j, i] = (np.sqrt(1 + c) - np.sqrt(1 - c)) / 2
    proj_v = np.concatenate([LONGITUDINAL_SHARE * shapes[:, :, 0].T, mix.T @ shapes[:, :, 2].T])
    return proj_v, shapes[:, :, 1].T.copy()


def _simulate(proj_v, proj_l, omega, zeta, sos, fs, n_steps, keep, rng):
    """Modal responses (len(keep), 2, n_modes) to the unit vertical and lateral sets.

    Nodal white noise of unit std per step (x, z, y of every node, one row a
    step) is drawn in fixed blocks, mapped to modal forces and band-limited;
    filter states carry across blocks, so the memory is bounded and the result
    does not depend on the block length.
    """
    n_v, n_modes = proj_v.shape
    b, a = modal_filters(np.tile(omega, 2), np.tile(zeta, 2), 1.0 / fs)
    zi_f = np.zeros((len(sos), 2 * n_modes, 2))
    zi_q = np.zeros((2 * n_modes, 2))
    out = np.empty((2 * n_modes, len(keep)))
    for start in range(0, n_steps, _CHUNK):
        m = min(_CHUNK, n_steps - start)
        w = rng.standard_normal((m, n_v + proj_l.shape[0]))
        p = np.concatenate([proj_v.T @ w[:, :n_v].T, proj_l.T @ w[:, n_v:].T])  # (set·mode, m)
        p, zi_f = sg.sosfilt(sos, p, axis=-1, zi=zi_f)
        sel = (keep >= start) & (keep < start + m)
        rows = keep[sel] - start
        for r in range(2 * n_modes):
            q, zi_q[r] = sg.lfilter(b[r], a[r], p[r], zi=zi_q[r])
            out[r, sel] = q[rows]
    return out.T.reshape(len(keep), 2, n_modes)


def _amplitudes(z_v, z_l, y_v, y_l, target_z: float, ratio: float) -> tuple[float, float]:
    """Force scales (a, b) with RMS(a z_v + b z_l) = target_z, RMS(a y_v + b y_l) = ratio·target_z.

    With ρ = b / a the ratio condition is a quadratic in ρ (cross terms
    included); the smallest positive root is taken, then a follows.
    """
    ms = lambda u, v: float(np.mean(u * v))  # noqa: E731
    if ratio == 0.0:
        rho = 0.0
    else:
        r2 = ratio**2
        A = ms(y_l, y_l) - r2 * ms(z_l, z_l)
        B = ms(y_v, y_l) - r2 * ms(z_v, z_l)
        C = ms(y_v, y_v) - r2 * ms(z_v, z_v)
        roots = np.roots([A, 2 * B, C])
        roots = np.sort(roots[np.isreal(roots)].real)
        roots = roots[roots > 0]
        if not len(roots):
            floor = np.sqrt(ms(y_v, y_v) / ms(z_v, z_v))
            raise ValueError(f"no lateral force scale reaches lateral_ratio = {ratio}: the "
                             f"vertical forces alone give {floor:.3f} (torsion modes)")
        rho = float(roots[0])
    a = target_z / np.sqrt(ms(z_v, z_v) + 2 * rho * ms(z_v, z_l) + rho**2 * ms(z_l, z_l))
    return float(a), float(rho * a)


def ambient_response(case_model: CaseModel, params, *, duration_s: float | None = None,
                     fps: float | None = None, seed: int | None = None,
                     n_frames: int | None = None, warmup_s: float | None = None
                     ) -> xr.Dataset:
    """Ground-truth ambient response of every node at every frame instant (SPEC §2).

    Parameters
    ----------
    case_model : CaseModel
        The as-built, damaged model of the case (:func:`trussnb.model.fe.case_model`).
    params : Params
        ``excitation.*``, ``video.fps``, ``video.duration_s``, ``Params.seed``,
        ``fe.n_modes`` (first size of the growing modal analysis).
    duration_s, fps : float, optional
        Record length [s] and frame rate [1/s]; default from ``video.*``.
    seed : int, optional
        Default ``Params.seed``. Same seed, same output, bit for bit.
    n_frames : int, optional
        Overrides ``duration_s`` (frames at t_k = k / fps, k = 0 … n_frames − 1).
    warmup_s : float, optional
        Integration time discarded before t = 0 [s]; default
        max(5 s, 5 max_r 1/(ζ_r ω_r)), i.e. the slowest modal envelope has
        decayed by e⁻⁵ (its variance transient by e⁻¹⁰).

    Returns
    -------
    xarray.Dataset
        ``displacement`` (time, node, component) [m], ``rotation_angle``
        (time, node, rotation) [rad], ``modal_coordinate`` (time, mode),
        ``modal_frequency`` and ``modal_damping`` (mode), the band-limited
        nodal force standard deviations ``force_std_vertical``,
        ``force_std_lateral``, ``force_std_longitudinal`` [N], and the
        integration settings as attributes.
    """
    ex = params.section("excitation")
    fps = float(params["video.fps"] if fps is None else fps)
    if n_frames is None:
        n_frames = int(round(float(params["video.duration_s"] if duration_s is None
                                   else duration_s) * fps))
    seed = int(params.seed if seed is None else seed)
    substeps = int(ex["substeps"])
    fs = fps * substeps
    if ex["band_hz"] >= fs / 2:
        raise ValueError(f"excitation.band_hz = {ex['band_hz']} is not below {fs / 2} Hz")

    modes = _modes_in_band(case_model, ex["max_mode_hz"], params["fe.n_modes"])
    shapes = modes.shape.values                                # (mode, node, dof)
    omega = 2 * np.pi * modes.frequency.values
    rng_damp, rng_force = (np.random.default_rng(s) for s in
                           np.random.SeedSequence(seed, spawn_key=(_STREAM,)).spawn(2))
    zeta = modal_damping(len(omega), params, rng_damp)
    if warmup_s is None:
        warmup_s = max(5.0, 5.0 / float(np.min(zeta * omega)))
    n_warm = int(np.ceil(warmup_s * fs))
    keep = n_warm + substeps * np.arange(n_frames)
    sos = sg.butter(FILTER_ORDER, ex["band_hz"], fs=fs, output="sos")
    q = _simulate(*_force_projections(shapes), omega, zeta, sos, fs, int(keep[-1]) + 1,
                  keep, rng_force)

    zn, yn = MIDSPAN_NODE - 1, TOP_MIDSPAN_NODE - 1
    resp = lambda k, node, dof: q[:, k] @ shapes[:, node, dof]  # noqa: E731
    a, b = _amplitudes(resp(0, zn, 2), resp(1, zn, 2), resp(0, yn, 1), resp(1, yn, 1),
                       ex["rms_vertical_m"], ex["lateral_ratio"])
    qt = a * q[:, 0] + b * q[:, 1]
    u = (qt @ shapes.reshape(len(omega), -1)).reshape(n_frames, -1, 6)
    gain = np.sqrt(np.sum(sg.sosfilt(sos, np.r_[1.0, np.zeros(1 << 13)]) ** 2))
    n_nodes = shapes.shape[1]
    scalar = lambda v, what: ((), v, cv.attrs("N", what))  # noqa: E731
    return xr.Dataset(
        {
            "displacement": (("time", "node", "component"), u[:, :, :3],
                             cv.attrs("m", "nodal displacement")),
            "rotation_angle": (("time", "node", "rotation"), u[:, :, 3:],
                               cv.attrs("rad", "nodal rotation (small-angle vector)")),
            "modal_coordinate": (("time", "mode"), qt,
                                 cv.attrs("m kg^0.5", "modal coordinate (mass-normalised)")),
            "modal_frequency": ("mode", modes.frequency.values,
                                cv.attrs("Hz", "natural frequency")),
            "modal_damping": ("mode", zeta, cv.attrs("1", "modal damping ratio")),
            "force_std_vertical": scalar(a * gain, "std of the vertical nodal force"),
            "force_std_lateral": scalar(b * gain, "std of the lateral nodal force"),
            "force_std_longitudinal": scalar(LONGITUDINAL_SHARE * a * gain,
                                             "std of the longitudinal nodal force"),
        },
        coords={
            "time": ("time", np.arange(n_frames) / fps, cv.attrs("s", "frame instant")),
            "node": ("node", np.arange(1, n_nodes + 1), cv.attrs("1", "node number")),
            "component": ("component", list(cv.COMPONENTS),
                          cv.attrs("1", "displacement component")),
            "rotation": ("rotation", ["rx", "ry", "rz"], cv.attrs("1", "rotation component")),
            "mode": ("mode", modes.mode.values, cv.attrs("1", "mode number")),
        },
        attrs={"seed": seed, "fps": fps, "substeps": substeps, "integration_rate_hz": fs,
               "warmup_s": n_warm / fs, "band_hz": float(ex["band_hz"]),
               "filter_order": FILTER_ORDER, "longitudinal_share": LONGITUDINAL_SHARE,
               "vertical_plane_correlation": PLANE_CORRELATION,
               "midspan_node": MIDSPAN_NODE, "top_midspan_node": TOP_MIDSPAN_NODE,
               "method": "modal superposition, exact first-order-hold modal integration"},
    )


def member_deflection(xyz_i, xyz_j, u_i, r_i, u_j, r_j, s) -> tuple[np.ndarray, np.ndarray]:
    """Deflected points along members from their end translations and rotations.

    Transverse displacement: cubic Hermite (Euler–Bernoulli) interpolation of
    the end displacements and slopes θ × e (e the unit axis); axial
    displacement and torsion angle: linear. The same shape functions as the
    FE's frame elements, so a node-exact FE displacement field is drawn with
    the FE's own member shape (small rotations, linear theory).

    Parameters
    ----------
    xyz_i, xyz_j : array_like of shape (n, 3)
        Undeformed end positions [m].
    u_i, r_i, u_j, r_j : array_like of shape (n, 3)
        End translations [m] and rotation vectors [rad], global axes.
    s : array_like of shape (n_s,)
        Fractions 0 … 1 from end i to end j.

    Returns
    -------
    points : ndarray of shape (n, n_s, 3)
        Deflected positions [m].
    torsion : ndarray of shape (n, n_s)
        Rotation about the member axis [rad].
    """
    xi, xj, ui, ri, uj, rj = (np.atleast_2d(np.asarray(v, float))
                              for v in (xyz_i, xyz_j, u_i, r_i, u_j, r_j))
    s = np.asarray(s, float)[None, :, None]
    d = xj - xi
    L = np.linalg.norm(d, axis=1)[:, None]
    e = d / L
    axial = lambda v: np.sum(v * e, axis=1, keepdims=True)  # noqa: E731
    wi, wj = ui - axial(ui) * e, uj - axial(uj) * e            # transverse parts
    ti, tj = L * np.cross(ri, e), L * np.cross(rj, e)            # L × end slopes
    h1, h2 = 1 - 3 * s**2 + 2 * s**3, s - 2 * s**2 + s**3
    h3, h4 = 3 * s**2 - 2 * s**3, s**3 - s**2
    ua = ((1 - s) * axial(ui)[:, None] + s * axial(uj)[:, None]) * e[:, None]
    w = h1 * wi[:, None] + h2 * ti[:, None] + h3 * wj[:, None] + h4 * tj[:, None]
    points = xi[:, None] + s * d[:, None] + ua + w
    torsion = (1 - s[..., 0]) * axial(ri) + s[..., 0] * axial(rj)
    return points, torsion
