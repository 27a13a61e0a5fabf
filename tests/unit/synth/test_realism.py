"""The field world's realism checks (trussnb.synth.realism) on a case folder made here.

The folder holds a truth of known motion (one node's 15 Hz sinusoid of 1 mm, nothing
else moves) and a two-frame lossless video of a known pattern, so each check is
compared with what it must show: the video's own frames, OpenCV's Brown–Conrady
distortion, the truth's power by Parseval, the tripod jitter's RMS, the rolling
shutter's readout, the EMVA 1288 photon-transfer noise and the centre crop.
"""
import inspect

import cv2
import numpy as np
import pytest
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.io.params import load_params
from trussnb.io.video import VideoWriter
from trussnb.model.structure import build_truss, node_number
from trussnb.synth import site
from trussnb.synth.camera import camera_from_params
from trussnb.synth.realism import realism_checks

W, H = 320, 180                     # a small field camera: the checks scale with the frame
FS, T, F0, A = 120.0, 4.0, 15.0, 1e-3


def _pattern(k):
    v, u = np.mgrid[0:H, 0:W]
    return ((u + 3 * v + 50 * k) % 256).astype(np.uint8)    # each pixel says where it is


@pytest.fixture(scope="module")
def checks(tmp_path_factory):
    p = load_params("undamaged", "quick", world="field").replace(
        **{"video.width": W, "video.height": H})
    folder = tmp_path_factory.mktemp("realism") / "undamaged"
    folder.mkdir()
    t = np.arange(int(T * FS)) / FS
    n = build_truss().n_nodes
    disp = np.zeros((len(t), n, 3))
    disp[:, node_number("bottom", "near", 7) - 1, 2] = A * np.sin(2 * np.pi * F0 * t)
    a = cv.attrs
    cv.write_dataset(xr.Dataset(
        {"displacement": (("time", "node", "component"), disp, a("m", "displacement")),
         "rotation_angle": (("time", "node", "rotation"), np.zeros_like(disp), a("rad", "rot"))},
        coords={"time": ("time", t, a("s", "time")),
                "node": ("node", np.arange(1, n + 1), a("1", "node")),
                "component": ("component", ["x", "y", "z"], a("1", "component")),
                "rotation": ("rotation", ["rx", "ry", "rz"], a("1", "rotation"))}),
        case_file(folder, "truth"))
    with VideoWriter(folder / "video.avi", FS, (W, H), codec="ffv1") as vw:   # lossless
        for k in range(2):
            vw.write(_pattern(k))
    return p, realism_checks(p, folder)


def test_the_frames_are_the_videos_and_the_paper_worlds(checks):
    p, out = checks
    field, paper = out["frames"]
    np.testing.assert_array_equal(field, _pattern(0))
    q = load_params("undamaged", "quick")                      # the paper world's camera
    assert paper.shape == (q["video.height"], q["video.width"])


def test_the_lens_moves_the_grid_as_opencv_distorts_it(checks):
    p, out = checks
    grid, moved, lens = out["distortion"]
    assert lens == p["site.lens"] == "standard"
    assert grid.shape == (170, 2) and grid.min(0).tolist() == [0, 0]
    np.testing.assert_allclose(grid.max(0), [W - 1, H - 1])
    K = camera_from_params(p).K
    rays = np.c_[(grid - K[:2, 2]) / np.diag(K)[:2], np.ones(len(grid))]
    want, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), K,
                                np.asarray(site.lens_distortion_presets()[lens]["k"], float))
    np.testing.assert_allclose(moved, want.reshape(-1, 2), atol=1e-9)
    assert np.abs(moved - grid).max() > 0.5            # the standard lens moves the corners


def test_the_structures_spectrum_holds_the_truths_sinusoid(checks):
    _, out = checks
    _, (f, psd), _ = out["ego"]
    assert f[np.argmax(psd)] == pytest.approx(F0)
    assert np.sum(psd) * (f[1] - f[0]) == pytest.approx(A ** 2 / 2, rel=0.02)   # Parseval


def test_the_ego_motion_has_the_tripod_jitters_rms_at_the_structure(checks):
    """The jitter's RMS per axis is ``site.ego_jitter_rms_rad``; at the structure's distance
    it moves the image as that angle times the distance. Over this 4-s record the RMS of
    one seed's rotation is within 0.87-1.18 of the parameter (20 seeds)."""
    p, out = checks
    (f, psd), _, dist = out["ego"]
    assert 3.5 < dist < 5.0                           # camera.distance_m 4 m, off-centre
    rms = np.sqrt(np.sum(psd) * (f[1] - f[0]))
    assert 0.75 < rms / (p["site.ego_jitter_rms_rad"] * dist) < 1.33


def test_rows_are_read_out_evenly_over_the_readout_time(checks):
    p, out = checks
    rows, delay = out["row_time"]
    np.testing.assert_array_equal(rows, np.arange(H))
    np.testing.assert_allclose(np.diff(delay), p["site.readout_s"] / H)
    assert delay[0] == 0 and delay[-1] == pytest.approx(p["site.readout_s"] * (H - 1) / H)


def test_the_noise_follows_the_emva_photon_transfer_line(checks):
    """EMVA 1288 (the site's ``noise: emva``, the sensor's defaults): a frame less its
    noise-free render has variance K μ + K² (σ_read² + σ_DSNU² + σ_col²) + PRNU² E[μ²] +
    1/12; E[μ²] lies between μ̄² and 255 μ̄ (grey levels 0-255), which bounds the std."""
    p, out = checks
    assert p["site.noise"] == "emva"
    noise, mu = out["noise"]
    d = {k: v.default for k, v in inspect.signature(site.SensorNoise).parameters.items()}
    K = 255.0 / d["full_well_e"]
    base = K * mu + K ** 2 * (d["read_noise_e"] ** 2 + d["dsnu_e"] ** 2
                              + d["column_fpn_e"] ** 2) + 1 / 12
    lo, hi = np.sqrt(base + d["prnu"] ** 2 * mu ** 2), np.sqrt(base + d["prnu"] ** 2 * 255 * mu)
    assert noise.size == W * H and 40 < mu < 215
    assert 0.98 * lo < noise.std() < 1.02 * hi
    assert abs(noise.mean()) < 0.05                 # zero-mean (5 standard errors)


def test_the_compression_crop_is_the_frames_centre(checks):
    p, out = checks
    decoded, clean, codec = out["compression"]
    h, w = H // 8, W // 8
    v0, u0 = H // 2 - h // 2, W // 2 - w // 2
    np.testing.assert_array_equal(decoded, _pattern(1)[v0:v0 + h, u0:u0 + w])
    assert clean.shape == (h, w) and codec == p["video.codec"] == "h264"
