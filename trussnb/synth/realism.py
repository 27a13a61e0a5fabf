"""Realism checks of the field world's camera, for notebook 00.

:func:`realism_checks` gathers, for one field-world case, what a reader should
look at to judge the site effects (drawn by :func:`trussnb.plots.plot_realism`):

* ``frames``: frame 0 of the field video beside the paper world's frame 0 of
  the same case (same camera pose);
* ``distortion``: a grid of image points and where the lens puts them;
* ``ego``: the power spectra of the camera's ego-motion (as the image motion
  it causes, in metres at the structure's distance) and of the structure's
  mid-span vertical motion;
* ``row_time``: each row's delay against the first (the rolling shutter);
* ``noise``: the histogram of the sensor noise (a frame less its noise-free
  render) at the image's mean grey level;
* ``compression``: a crop of the decoded H.264 frame and of the noise-free
  render, for a 4× zoom.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.signal as sg

from trussnb.io.case import case_file
from trussnb.io.video import VideoReader
from trussnb.model.structure import node_number
from trussnb.synth.camera import camera_from_params
from trussnb.synth.field_render import distort_pixels
from trussnb.synth.world import case_model

__all__ = ["realism_checks"]


def realism_checks(params, folder: str | Path) -> dict:
    """The arrays of the six realism checks of a field-world case (see the module).

    Parameters
    ----------
    params : Params
        The field-world case's parameters.
    folder : path
        Its case folder (stage 00's ``truth`` and video).

    Returns
    -------
    dict
        ``frames``, ``distortion``, ``ego``, ``row_time``, ``noise`` and
        ``compression``, each a tuple of arrays (:func:`trussnb.plots.plot_realism`).
    """
    from trussnb.io import conventions as cv
    from trussnb.synth import field, pbgm, site

    folder = Path(folder)
    cam = camera_from_params(params)
    built = case_model(params)
    truth = cv.open_dataset(case_file(folder, "truth"))
    with VideoReader(case_file(folder, "video")) as vid:
        frame0 = vid.read(0)
    paper = pbgm.first_frames(params.profile, [params.case], world="paper")[params.case]
    out = {"frames": (frame0, paper)}
    # the lens
    gu, gv = np.meshgrid(np.linspace(0, cam.width - 1, 17), np.linspace(0, cam.height - 1, 10))
    grid = np.c_[gu.ravel(), gv.ravel()]
    lens = params["site.lens"]
    k = site.lens_distortion_presets()[lens]["k"] if lens != "none" else np.zeros(5)
    out["distortion"] = (grid, distort_pixels(grid, cam.K, k), lens)
    # ego-motion against the structure, as motion at the structure [m]
    fs = 1.0 / float(np.median(np.diff(truth.time.values)))
    t = np.arange(0.0, float(truth.time.values[-1]), 1.0 / 480.0)
    dist = float(np.linalg.norm(built.model.truss.xyz.mean(0) - cam.center))
    if params["site.ego_motion"]:
        om = field._effects(params, cam, float(t[-1]) + 0.01).ego(t)
        ego_m = om[:, 0] * dist          # about the camera's x axis: vertical image motion
    else:
        ego_m = np.zeros_like(t)
    z = truth.displacement.sel(node=node_number("bottom", "near", 7), component="z").values
    n_seg = int(min(512, len(z) // 2))
    f_e, p_e = sg.welch(ego_m - ego_m.mean(), fs=480.0, nperseg=min(2048, len(t) // 2))
    f_s, p_s = sg.welch(z - z.mean(), fs=fs, nperseg=n_seg)
    out["ego"] = ((f_e, p_e), (f_s, p_s), dist)
    # the rolling shutter's row delays
    rows = np.arange(cam.height)
    out["row_time"] = (rows, params["site.readout_s"] * rows / cam.height)
    # noise and compression: frame 1 against its noise-free render (the truth at the
    # frames, members drawn straight between the joints: a picture, not a measurement)
    from trussnb.synth.field_render import SampledMotion

    motion = SampledMotion(fs, truth.displacement.values, truth.rotation_angle.values)
    r = field.field_renderer(params, built.model.truss, cam, motion)
    t1 = 1.0 / fs
    clean = r.render_float_at(t1, motion)
    noisy = r.render_at(t1, motion, rng=np.random.default_rng(1))
    out["noise"] = (noisy.astype(np.float32) - clean).ravel(), float(clean.mean())
    with VideoReader(case_file(folder, "video")) as vid:
        frame1 = vid.read(1)
    h, w = cam.height // 8, cam.width // 8
    v0, u0 = cam.height // 2 - h // 2, cam.width // 2 - w // 2
    out["compression"] = (frame1[v0:v0 + h, u0:u0 + w], clean[v0:v0 + h, u0:u0 + w],
                          params["video.codec"])
    return out
