"""Stage 00 in the field world: the truth, the camera and the reference sensors.

Called by :func:`trussnb.synth.pbgm.generate_case` when ``truth.engine`` is
``opensees``:

* :func:`field_truth` — the OpenSeesPy truth
  (:func:`trussnb.synth.opensees_truth.field_response`, an independent and
  richer model than the pipeline's, integrated by Newmark), read at the
  frames' capture instants (:func:`trussnb.synth.site.frame_times`: jitter
  and dropped frames);
* :func:`field_renderer` — the :class:`~trussnb.synth.field_render.SiteRenderer`
  with the ``site.*`` effects switched on as the parameters say;
* :func:`field_reference` — the undamaged case's reference from contact
  sensors (:func:`trussnb.synth.sensors.record_reference`) on their own clock.
"""
from __future__ import annotations

import numpy as np
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.model.structure import node_number
from trussnb.synth import site
from trussnb.synth.field_render import SampledMotion, SiteEffects, SiteRenderer
from trussnb.synth.render import TEXEL
from trussnb.synth.world import CaseModel

__all__ = ["field_truth", "field_renderer", "field_reference", "capture_times",
           "reference_nodes"]

#: The site background's resolution over the frame's (see :func:`field_renderer`).
BG_SCALE = 4

_TIMING, _EGO, _LIGHT, _NOISE, _SCENE, _SENSORS = range(6)  # independent seed streams


def _stream(params, k: int) -> int:
    """Seed of stream ``k`` of this case's site effects (independent of the truth's)."""
    return int(np.random.SeedSequence([params.seed, 15, k]).generate_state(1)[0])


def capture_times(params) -> np.ndarray:
    """Capture instants [s] of the stored frames: k / fps with the ``site.*`` timing
    (jitter, dropped frames) of a variable-frame-rate phone video.

    Parameters
    ----------
    params : Params
        The case's parameters (``video.fps``, ``video.duration_s``, ``site.*``).

    Returns
    -------
    ndarray, shape (n_frames,)
        The true capture instant of each stored frame [s].
    """
    fps = float(params["video.fps"])
    n = int(round(float(params["video.duration_s"]) * fps))
    t, _ = site.frame_times(n, fps, seed=_stream(params, _TIMING),
                            jitter_std_s=params["site.frame_jitter_s"],
                            drop_rate=params["site.frame_drop_rate"])
    return np.asarray(t, float)


def field_truth(params, built: CaseModel) -> tuple[xr.Dataset, SampledMotion, xr.Dataset]:
    """The truth at the frames' capture instants, its motion function and the record.

    Parameters
    ----------
    params : Params
        The case's parameters (``excitation.*``, ``video.*``, ``site.*``).
    built : CaseModel
        The as-built, damaged case model (its damage and material).

    Returns
    -------
    truth : xarray.Dataset
        ``displacement`` and ``rotation_angle`` (time, node, …) at the capture
        instants (``time`` [s], the true clock: evaluation only).
    motion : SampledMotion
        The record, readable at any instant (rolling-shutter rows, exposure).
    record : xarray.Dataset
        :func:`~trussnb.synth.opensees_truth.field_response` at the
        integration rate (the reference sensors sample it).
    """
    from trussnb.synth.opensees_truth import FieldModelOptions, field_response

    times = capture_times(params)
    fps = float(params["video.fps"])
    rate = fps * int(params["excitation.substeps"])
    span = float(times[-1]) + params["site.readout_s"] + params["site.exposure_s"] + 4.0 / rate
    ex = params.section("excitation")
    kw = dict(e_factors=built.e_factors, duration_s=span, rate_hz=rate, seed=params.seed,
              rms_vertical_m=ex["rms_vertical_m"], band_hz=ex["band_hz"],
              options=FieldModelOptions(youngs_modulus=built.E, shear_modulus=built.G,
                                        density=built.density))
    # when the imperfect truss's vertical load alone sways it more than the lateral
    # target, no lateral forces are added and its own ratio is kept (amplitude_lateral 0)
    record = field_response(built.model.truss, lateral_ratio=ex["lateral_ratio"], **kw)
    chain = record["member_displacement"].values if "member_displacement" in record else None
    motion = SampledMotion(rate, record["displacement"].values,
                           record["rotation_angle"].values, chain)
    u = np.empty((len(times),) + motion.displacement.shape[1:])
    rot = np.empty_like(u)
    for i, t in enumerate(times):
        idx, w = motion._weights(t)
        u[i] = np.tensordot(w, motion.displacement[idx], axes=1)
        rot[i] = np.tensordot(w, motion.rotation[idx], axes=1)
    node = record["node"].values
    truth = xr.Dataset(
        {"displacement": (("time", "node", "component"), u,
                          cv.attrs("m", "nodal displacement at the capture instant")),
         "rotation_angle": (("time", "node", "rotation"), rot,
                            cv.attrs("rad", "nodal rotation (small-angle vector)"))},
        coords={"time": ("time", times, cv.attrs("s", "true capture instant of the frame "
                                                  "(first row, mid-exposure)")),
                "node": ("node", node, cv.attrs("1", "node number")),
                "component": ("component", list(cv.COMPONENTS),
                              cv.attrs("1", "displacement component")),
                "rotation": ("rotation", ["rx", "ry", "rz"],
                             cv.attrs("1", "rotation component"))},
        attrs={"seed": params.seed, "fps": fps, "integration_rate_hz": rate,
               "lateral_forces": int(record.attrs.get("amplitude_lateral", 1.0) != 0.0),
               "method": record.attrs.get("method", "OpenSeesPy"),
               "frames_dropped": int(np.sum(np.round(np.diff(times) * fps) > 1)),
               "world": "field"})
    return truth, motion, record


def _tabled(fn, duration: float, rate: float = 4000.0):
    """``fn(times)`` tabled once on a grid at ``rate`` over [0, duration] and read by linear
    interpolation (the ego-motion's and the light's content is below 30 Hz: the
    interpolation error is below 1e-4 of their size at 4 kHz)."""
    grid = np.arange(0.0, duration + 2.0 / rate, 1.0 / rate)
    table = np.asarray(fn(grid), float)

    def read(times):
        t = np.atleast_1d(np.asarray(times, float))
        if table.ndim == 1:
            return np.interp(t, grid, table)
        return np.stack([np.interp(t, grid, table[:, k]) for k in range(table.shape[1])], 1)
    return read


def _effects(params, camera, duration: float) -> SiteEffects:
    s = params.section("site")
    W, H = camera.width, camera.height
    ego = gain = None
    if s["ego_motion"]:
        seed = _stream(params, _EGO)
        ego = _tabled(lambda t: site.ego_rotation(t, seed=seed,
                                                  jitter_rms_rad=s["ego_jitter_rms_rad"],
                                                  drift_rad_per_s=s["ego_drift_rad_per_s"]),
                      duration)
    if s["illumination"]:
        seed = _stream(params, _LIGHT)
        gain = _tabled(lambda t: site.illumination_gain(t, seed=seed), duration)
    dist = None
    if s["lens"] != "none":
        dist = tuple(float(c) for c in site.lens_distortion_presets()[s["lens"]]["k"])
    noise = site.SensorNoise(W, H, seed=_stream(params, _NOISE)) if s["noise"] == "emva" else None
    return SiteEffects(ego=ego, distortion=dist, readout_s=s["readout_s"],
                       rs_bands=s["rs_bands"], exposure_s=s["exposure_s"],
                       exposure_samples=s["exposure_samples"], gain=gain, noise=noise)


def field_renderer(params, truss, camera, motion: SampledMotion,
                   record: xr.Dataset | None = None) -> SiteRenderer:
    """The site's renderer for this case (the ``site.*`` parameters).

    Parameters
    ----------
    params : Params
        The case's parameters.
    truss : Truss
        The as-built truss.
    camera : Camera
        The true camera.
    motion : SampledMotion
        The truth's motion (it sizes the fragment lists).
    record : xarray.Dataset, optional
        :func:`field_truth`'s record: its members' stations (bowed members).

    Returns
    -------
    SiteRenderer
        The renderer with the effects, background and texture the parameters ask for.
    """
    s = params.section("site")
    fx = _effects(params, camera, motion.duration)
    rng = np.random.default_rng(_stream(params, _SCENE))
    background = static = None
    if s["background"] == "site":
        # at 4 × the frame's size: OpenCV's remap places samples to 1/32 of a source
        # pixel, 1/128 of a frame pixel here (< 0.01 px, measured in the tests)
        background, static = site.site_background(BG_SCALE * camera.width, BG_SCALE * camera.height,
                                             rng, psf_sigma_px=BG_SCALE * 0.6)
    texture = None
    if s["surface"] == "painted":
        lengths = truss.lengths()
        radius = truss.section.outer_radius

        def texture(shape, member, rng_, _l=lengths, _r=radius, _m=s["markers"]):
            return site.painted_steel_texture(shape, rng_, texel_m=TEXEL, length_m=float(_l[member]),
                                              radius_m=_r, markers=_m)
    stations = None
    if record is not None and "member_station_xyz" in record:
        stations = record["member_station_xyz"].values
    # the fragment lists' reach: the structure's motion, the members' bow and the
    # ego-motion's sweep of the scene (its largest angle times the farthest distance)
    reach = float(np.abs(motion.displacement).max()) * 1.5 + 1e-3
    if stations is not None:   # the members' bow and eccentricity off their joint-to-joint line
        a = truss.xyz[truss.connectivity[:, 0] - 1][:, None]
        axis = truss.xyz[truss.connectivity[:, 1] - 1][:, None] - a
        axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
        rel = stations - a
        off = rel - np.sum(rel * axis, axis=-1, keepdims=True) * axis
        reach += float(np.linalg.norm(off, axis=-1).max())
    if fx.ego is not None:
        t = np.linspace(0.0, motion.duration, 200)
        ang = float(np.linalg.norm(fx.ego(t), axis=1).max()) * 1.5
        far = float(np.linalg.norm(truss.xyz - camera.center, axis=1).max())
        reach += ang * far
    return SiteRenderer(truss, camera, seed=params.seed, max_motion=reach, effects=fx,
                        background=background, background_scale=1 if background is None else BG_SCALE,
                        texture=texture, stations=stations, static_points=static)


def reference_nodes(params) -> np.ndarray:
    """Node numbers of the contact sensors (near bottom chord, ``reference.stations``).

    Parameters
    ----------
    params : Params
        The case's parameters (``reference.stations``: comma-separated 0 … 14).

    Returns
    -------
    ndarray of int
        The nodes, in the order given.

    Raises
    ------
    ValueError
        The stations are not numbers in 0 … 14, or none is given.
    """
    try:
        stations = [int(x) for x in str(params["reference.stations"]).split(",") if x.strip()]
    except ValueError:
        raise ValueError(f"reference.stations must be comma-separated station numbers, not "
                         f"{params['reference.stations']!r}") from None
    bad = [s for s in stations if not 0 <= s <= 14]
    if bad or not stations:
        raise ValueError(f"reference.stations {params['reference.stations']!r}: stations are "
                         f"0 … 14 of the near bottom chord")
    return np.array([node_number("bottom", "near", s) for s in stations])


def field_reference(params, record: xr.Dataset) -> xr.Dataset:
    """The undamaged case's reference from contact sensors, on their own clock.

    Parameters
    ----------
    params : Params
        The case's parameters (``reference.*``).
    record : xarray.Dataset
        :func:`field_truth`'s record (the truth at the integration rate).

    Returns
    -------
    xarray.Dataset
        :func:`trussnb.synth.sensors.record_reference` of the sensors' nodes.
    """
    from trussnb.synth.sensors import SensorLayout, record_reference

    nodes = reference_nodes(params)
    r = params.section("reference")
    layout = SensorLayout(kind=r["kind"], nodes=tuple(int(n) for n in nodes),
                          rate_hz=r["rate_hz"], noise=r["noise"],
                          clock_offset_s=r["clock_offset_s"],
                          clock_drift_ppm=r["clock_drift_ppm"])
    disp = record["displacement"].sel(node=nodes).values
    ds = record_reference(record["time"].values, disp, nodes, layout,
                          seed=_stream(params, _SENSORS))
    ds.attrs.update({"case": params.case, "kind": r["kind"],
                     "note": "contact sensors of the undamaged case (the reference of Eq. 10), "
                             "on their own clock"})
    return ds
