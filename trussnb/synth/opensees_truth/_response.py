"""The field world's ground truth (:func:`field_response`): the two force sets
integrated, scaled to the RMS targets and assembled into one dataset."""
from __future__ import annotations

import json
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.signal as sg
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.model.structure import Truss
from trussnb.synth._opensees import ops
from trussnb.synth.opensees_truth._forces import (FILTER_ORDER, LONGITUDINAL_SHARE,
                                                  PLANE_CORRELATION, _force_sets)
from trussnb.synth.opensees_truth._model import (DOFS, MIDSPAN_NODE, TOP_MIDSPAN_NODE, FieldModel,
                                                 build_field_model)
from trussnb.synth.opensees_truth._newmark import _ROW_DTYPE, _run_parallel, _run_set
from trussnb.synth.opensees_truth._options import FieldModelOptions

__all__ = ["field_response"]


def _amplitudes(z_v, z_l, y_v, y_l, target_z: float, ratio: float) -> tuple[float, float]:
    """Scales (a, b) with RMS(a z_v + b z_l) = target_z and RMS(a y_v + b y_l) = ratio · target_z.

    With ρ = b / a the ratio condition is a quadratic in ρ (cross terms
    included); its smallest positive root is taken, then a follows. When the
    vertical set alone already moves the lateral target node by more than
    ``ratio`` (the imperfect truss's torsion), no root exists: the lateral set
    is left out (b = 0, the dataset's ``amplitude_lateral``) and the ratio is
    the structure's own, kept rather than forced down.
    """
    ms = lambda u, v: float(np.mean(u * v))  # noqa: E731
    rho = 0.0
    if ratio > 0:
        r2 = ratio**2
        A = ms(y_l, y_l) - r2 * ms(z_l, z_l)
        B = ms(y_v, y_l) - r2 * ms(z_v, z_l)
        C = ms(y_v, y_v) - r2 * ms(z_v, z_v)
        roots = np.roots([A, 2 * B, C])
        roots = np.sort(roots[np.isreal(roots)].real)
        roots = roots[roots > 0]
        if len(roots):
            rho = float(roots[0])
    a = target_z / np.sqrt(ms(z_v, z_v) + 2 * rho * ms(z_v, z_l) + rho**2 * ms(z_l, z_l))
    return float(a), float(rho * a)


def field_response(truss: Truss | None = None, *, e_factors=None, duration_s: float = 12.0,
                   rate_hz: float = 960.0, seed: int = 0, rms_vertical_m: float,
                   lateral_ratio: float, band_hz: float = 150.0,
                   member_load_ratio: float = 1.0, member_load_patterns: int = 24,
                   options: FieldModelOptions | None = None, warmup_s: float | None = None,
                   fine_warmup_s: float = 0.5, warmup_coarsening: int = 4,
                   model: FieldModel | None = None, workers: int | None = None) -> xr.Dataset:
    """The field world's ground truth: OpenSees Newmark response to ambient forces.

    Parameters
    ----------
    truss : Truss, optional
        As-built geometry [m]; default :data:`AS_BUILT_SCALE`. Ignored when
        ``model`` is given.
    e_factors : array_like, shape (n_members,), optional
        Factors on E (damage) [1]. Ignored when ``model`` is given.
    duration_s : float, optional
        Record length [s] (after the warm-up).
    rate_hz : float, optional
        Integration and record rate [Hz] (960 = 120 fps × 8).
    seed : int, optional
        Seed of the forces. Same seed (and model), same output bit for bit.
    rms_vertical_m : float
        RMS vertical displacement of :data:`MIDSPAN_NODE` [m] (a case's
        ``excitation.rms_vertical_m``).
    lateral_ratio : float
        RMS lateral displacement of :data:`TOP_MIDSPAN_NODE` over
        ``rms_vertical_m`` [1].
    band_hz : float, optional
        Corner of the forces' Butterworth low-pass [Hz]; above the video's
        60 Hz Nyquist frequency so that the video aliases, below rate_hz / 2.
    member_load_ratio : float, optional
        Intensity of the distributed load on the members (wind, acoustic and
        air-borne excitation act along every member, not only at the joints)
        [1]: the force std at a member's middle node over that at a joint (1:
        every loaded node alike; 0: joint forces only). See
        :func:`_force_sets`.
    member_load_patterns : int, optional
        Independent time histories of the distributed load per force set
        (its spatial rank; each acts on a seeded random spatial pattern).
    options : FieldModelOptions, optional
        Model settings. Ignored when ``model`` is given.
    warmup_s : float, optional
        Integration time discarded before t = 0 [s]; default 7 / α (≈ 3.7 s):
        every mode's envelope decays at least at α / 2, so the start-up
        transient's variance has fallen by e⁻⁷ ≈ 1e-3.
    fine_warmup_s : float, optional
        The last part of the warm-up integrated at ``rate_hz`` [s]; before it
        Newmark runs at ``warmup_coarsening`` times the step (unconditionally
        stable; the modes that the coarse step would distort decay within
        this last part, the low modes are integrated accurately by both).
    warmup_coarsening : int, optional
        Step factor of the early warm-up (1: all at ``rate_hz``).
    model : FieldModel, optional
        A prebuilt model (:func:`build_field_model`).
    workers : int, optional
        Processes for the two force sets (default 2 if the machine has two
        cores; 1 runs both here, one after the other).

    Returns
    -------
    xarray.Dataset
        ``displacement`` (time, node, component) of the 56 joints [m] and
        ``rotation_angle`` (time, node, rotation) [rad], float32;
        ``member_displacement`` (time, member, station, dof) [m, rad], float32:
        the 6 DOF of each member's stations 0 … n_sub from its first to its
        second joint — the internal stations are the member's OpenSees nodes,
        stations 0 and n_sub the inner ends of its rigid end zones (the
        joint's rigid-body motion u + θ × offset, rotation θ);
        ``member_station_xyz`` (member, station, component) their undeformed
        positions [m]; ``force_std_*`` the nodal force standard deviations
        [N]. Coordinates ``time`` [s] from 0 after the warm-up, ``node``
        1..56, ``member`` 1..160, ``station``. Attributes: seed, rate,
        method, model options (JSON), warm-up, band, Rayleigh α and β,
        timings.

    Raises
    ------
    ValueError
        ``band_hz`` not below the Nyquist frequency, or a target that cannot
        be met.
    """
    t_start = time.perf_counter()
    rate_hz = float(rate_hz)
    if not 0 < band_hz < rate_hz / 2:
        raise ValueError(f"band_hz = {band_hz} must be in (0, {rate_hz / 2}) Hz")
    if duration_s <= 0 or rms_vertical_m <= 0 or lateral_ratio < 0:
        raise ValueError("duration_s and rms_vertical_m must be > 0, lateral_ratio ≥ 0")
    if model is None:
        model = build_field_model(truss, e_factors=e_factors, options=options)
    truss = model.truss
    alpha, beta = model.rayleigh
    dt = 1.0 / rate_hz
    if warmup_s is None:
        warmup_s = 7.0 / alpha
    n_rec = int(round(duration_s * rate_hz))
    coarse = max(1, int(warmup_coarsening))
    n_fine_warm = int(round(min(warmup_s, fine_warmup_s) * rate_hz))
    n_coarse = int(round((warmup_s - n_fine_warm * dt) * rate_hz / coarse))
    n_steps = n_coarse * coarse + n_fine_warm + n_rec + 2
    sets = _force_sets(model, n_steps, rate_hz, band_hz, seed, member_load_ratio,
                       member_load_patterns)
    if workers is None:
        workers = 2 if (os.cpu_count() or 1) >= 2 else 1
    with tempfile.TemporaryDirectory(prefix="trussnb-opensees-") as tmp:
        paths = [str(Path(tmp) / f"set{k}.bin") for k in range(2)]
        jobs = [(model, s, dt, n_coarse, coarse, n_fine_warm, n_rec, p)
                for s, p in zip(sets, paths)]
        if workers >= 2:
            info = _run_parallel(jobs, tmp)
        else:
            info = [_run_set(*j) for j in jobs]
        ds = _assemble(model, paths, n_rec, rate_hz, rms_vertical_m, lateral_ratio)
    gain = np.sqrt(np.sum(sg.sosfilt(sg.butter(FILTER_ORDER, band_hz, fs=rate_hz, output="sos"),
                                     np.r_[1.0, np.zeros(1 << 14)]) ** 2))
    a, b = ds.attrs["amplitude_vertical"], ds.attrs["amplitude_lateral"]
    scalar = lambda v, what: ((), v, cv.attrs("N", what))  # noqa: E731
    # each joint's z force mixes two unit noises with weights whose squares sum to 1
    ds["force_std_vertical"] = scalar(a * gain, "std of the vertical force at a joint")
    ds["force_std_lateral"] = scalar(b * gain, "std of the lateral force at a joint")
    ds["force_std_longitudinal"] = scalar(LONGITUDINAL_SHARE * a * gain,
                                          "std of the longitudinal force at a joint")
    ds["member_load_std_vertical"] = ((), member_load_ratio * a * gain,
                                      cv.attrs("N", "std of the vertical member load at a "
                                                    "member's middle node"))
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    ds.attrs.update({
        "seed": int(seed), "rate_hz": rate_hz, "integration_rate_hz": rate_hz,
        "method": "OpenSeesPy Newmark average acceleration (gamma 1/2, beta 1/4), "
                  f"Linear -factorOnce, {model.options.system}, Rayleigh damping",
        "opensees_version": str(ops().version()),
        "model_options_json": json.dumps(model.options.as_dict(), sort_keys=True),
        "truss_scale": list(map(float, truss.scale)),
        "rayleigh_alpha": float(alpha), "rayleigh_beta": float(beta),
        "warmup_s": float(n_coarse * coarse * dt + n_fine_warm * dt),
        "warmup_coarse_steps": int(n_coarse), "warmup_coarsening": int(coarse),
        "warmup_fine_steps": int(n_fine_warm), "band_hz": float(band_hz),
        "filter_order": FILTER_ORDER, "longitudinal_share": LONGITUDINAL_SHARE,
        "vertical_plane_correlation": PLANE_CORRELATION,
        "midspan_node": MIDSPAN_NODE, "top_midspan_node": TOP_MIDSPAN_NODE,
        "member_load_ratio": float(member_load_ratio),
        "member_load_patterns": int(member_load_patterns),
        "rms_vertical_m": float(rms_vertical_m), "lateral_ratio": float(lateral_ratio),
        "lateral_ratio_achieved": float(np.sqrt(np.mean(ds.displacement.sel(
            node=TOP_MIDSPAN_NODE, component="y").values.astype(float) ** 2)) / np.sqrt(np.mean(
            ds.displacement.sel(node=MIDSPAN_NODE, component="z").values.astype(float) ** 2))),
        "workers": int(workers),
        "integration_s": [float(i["integration_s"]) for i in info],
        "integration_cpu_s": [float(i["integration_cpu_s"]) for i in info],
        "setup_s": [float(i["setup_s"]) for i in info],
        "wall_s": float(time.perf_counter() - t_start),
        "peak_rss_mb": float(max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
                                 children, *[i["maxrss_kb"] for i in info]) / 1024),
    })
    return ds


def _assemble(model: FieldModel, paths, n_rec: int, rate_hz: float, target: float,
              ratio: float) -> xr.Dataset:
    """Read the two sets' records, solve the scales and build the dataset (float32).

    The records are read in blocks (explicit reads, not a memory map, so that
    the float64 files never sit in this process's memory whole).
    """
    n_cols = 6 * model.n_nodes
    row = _ROW_DTYPE(n_cols)
    for p in paths:
        size = os.path.getsize(p)
        if size != n_rec * row.itemsize:
            raise RuntimeError(f"the OpenSees record {p} has {size} bytes, not {n_rec} rows of "
                               f"{n_cols} values")
    chunk = 1024

    def blocks():
        with open(paths[0], "rb") as f0, open(paths[1], "rb") as f1:
            for s0 in range(0, n_rec, chunk):
                m = min(chunk, n_rec - s0)
                yield s0, np.fromfile(f0, row, m)["v"], np.fromfile(f1, row, m)["v"]

    zc, yc = 6 * (MIDSPAN_NODE - 1) + 2, 6 * (TOP_MIDSPAN_NODE - 1) + 1
    cz, cy = [], []
    for _, v, l in blocks():
        cz.append(np.stack([v[:, zc], l[:, zc]]))
        cy.append(np.stack([v[:, yc], l[:, yc]]))
    cz, cy = np.concatenate(cz, axis=1), np.concatenate(cy, axis=1)
    a, b = _amplitudes(cz[0], cz[1], cy[0], cy[1], target, ratio)
    nj, n_mem = model.n_joints, len(model.station_nodes)
    n_st = model.station_nodes.shape[1]
    joints = np.empty((n_rec, nj, 6), np.float32)
    members = np.empty((n_rec, n_mem, n_st, 6), np.float32)
    cols = model.station_nodes - 1                             # (member, station) node rows
    for s0, v, l in blocks():
        u = (a * v + b * l).reshape(len(v), model.n_nodes, 6)
        joints[s0:s0 + len(v)] = u[:, :nj]
        m = u[:, cols]                                         # (t, member, station, 6)
        for end, st in ((0, 0), (1, n_st - 1)):                # rigid zones' inner ends
            ue = u[:, cols[:, st]]
            m[:, :, st, :3] = ue[..., :3] + np.cross(ue[..., 3:], model.offsets[None, :, end])
        members[s0:s0 + len(v)] = m
    return xr.Dataset(
        {"displacement": (("time", "node", "component"), joints[:, :, :3],
                          cv.attrs("m", "nodal displacement (OpenSees field model)")),
         "rotation_angle": (("time", "node", "rotation"), joints[:, :, 3:],
                            cv.attrs("rad", "nodal rotation (small-angle vector)")),
         "member_displacement": (("time", "member", "station", "dof"), members,
                                 cv.attrs("m or rad", "displacement and rotation of the member "
                                          "stations (0 and n_sub: rigid-zone ends)")),
         "member_station_xyz": (("member", "station", "component"), model.station_xyz,
                                cv.attrs("m", "undeformed station position (as built, bowed)"))},
        coords={"time": ("time", np.arange(n_rec) / rate_hz, cv.attrs("s", "time after the "
                                                                       "warm-up")),
                "node": ("node", np.arange(1, nj + 1), cv.attrs("1", "node number")),
                "component": ("component", list(cv.COMPONENTS),
                              cv.attrs("1", "displacement component")),
                "rotation": ("rotation", ["rx", "ry", "rz"],
                             cv.attrs("1", "rotation component")),
                "member": ("member", np.arange(1, n_mem + 1),
                           cv.attrs("1", "member number (position in Truss.members + 1)")),
                "station": ("station", np.arange(n_st),
                            cv.attrs("1", "station along the member, first to second joint")),
                "dof": ("dof", list(DOFS), cv.attrs("1", "degree of freedom"))},
        attrs={"amplitude_vertical": a, "amplitude_lateral": b})
